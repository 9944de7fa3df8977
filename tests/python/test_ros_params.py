"""The suite's parameters as a ROS 2 user meets them, from real rclpy (issue 11): every
parameter described (description, read-only, range, the text `--help` prints), start-up-only
parameters refused live with a reason naming the ROS parameter, and the parameter services
answering a fresh client at once, as an rclpy node does.
"""
import json
import math
import re
import subprocess
import sys
import textwrap
import time

import pytest

from nodes_helpers import (NODE_NAMES, Nodes, node_bin, rclpy_session, spin_until,
                           wait_for_nodes)

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("isolated_netns")]

ALL_NODES = NODE_NAMES + ("recorder",)
DESCRIPTION_MISSING = "(description missing, not implemented)"


def _start_suite(nodes, tmp_path):
    """The five nodes in real time, as next to a drone stack."""
    nodes.start("gimbal_plant")
    nodes.start("stabilization_controller")
    nodes.start("disturbance_source")
    nodes.start("los_analyzer")
    nodes.start("recorder", "-p", f"path:={tmp_path / 'run.mcap'}")


def _help_lines(name):
    """{parameter: the rest of its `--help` line after the default}."""
    out = subprocess.run([node_bin(name), "--help"], capture_output=True, text=True,
                         timeout=30, check=True).stdout
    lines = {}
    for line in out.split("Parameters", 1)[1].splitlines()[1:]:
        m = re.match(r"  (\S+)\s+(\"[^\"]*\"|\[[^\]]*\]|\S+)\s+(.*)$", line)
        if m:
            lines[m.group(1)] = m.group(3)
    assert lines, f"{name} --help lists no parameters:\n{out}"
    return lines


def _call(executor, client, request, timeout, nodes, what):
    future = client.call_async(request)
    if not spin_until(executor, future.done, timeout, nodes, step=0.002):
        raise AssertionError(f"{what}: no answer within {timeout} s")
    return future.result()


def _ready(executor, client, nodes, timeout=20.0):
    if not spin_until(executor, client.service_is_ready, timeout, nodes):
        raise AssertionError(f"service {client.srv_name} not available within {timeout} s")


# ---- item 1: described, read-only where start-up only, refusals naming the parameter ----

def test_every_parameter_is_described_and_start_up_ones_are_read_only(tmp_path, ros_domain_id):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters

    helps = {name: _help_lines(name) for name in ALL_NODES}
    problems = []

    def expect(ok, what):
        if not ok:
            problems.append(what)

    with Nodes(tmp_path, ros_domain_id) as nodes:
        _start_suite(nodes, tmp_path)
        with rclpy_session(ros_domain_id) as (node, executor):
            wait_for_nodes(node, executor, ALL_NODES, 30.0, nodes)
            for name in ALL_NODES:
                lst = node.create_client(ListParameters, f"/{name}/list_parameters")
                desc = node.create_client(DescribeParameters, f"/{name}/describe_parameters")
                setp = node.create_client(SetParameters, f"/{name}/set_parameters")
                for c in (lst, desc, setp):
                    _ready(executor, c, nodes)
                names = list(_call(executor, lst, ListParameters.Request(), 10.0, nodes,
                                   f"{name} list_parameters").result.names)
                expect(set(names) == set(helps[name]),
                       f"{name}: list_parameters {sorted(names)} != --help "
                       f"{sorted(helps[name])}")
                descriptors = _call(executor, desc, DescribeParameters.Request(names=names),
                                    10.0, nodes, f"{name} describe_parameters").descriptors
                for d in descriptors:
                    line = helps[name].get(d.name, "")
                    where = f"{name}.{d.name}"
                    expect(d.description and d.description != DESCRIPTION_MISSING,
                           f"{where}: description {d.description!r}")
                    expect(line.startswith(d.description),
                           f"{where}: description {d.description!r} is not what --help says "
                           f"({line!r})")
                    live = line.endswith("[live]")
                    expect(line.endswith("[live]") or line.endswith("[start-up]"),
                           f"{where}: --help does not say live or start-up: {line!r}")
                    expect(d.read_only == (not live),
                           f"{where}: read_only {d.read_only}, --help {line!r}")
                    m = re.search(r" \[(-?[\d.e+-]+), (-?[\d.e+-]+)\]", line)
                    if m:
                        lo, hi = float(m.group(1)), float(m.group(2))
                        ranges = list(d.floating_point_range) + list(d.integer_range)
                        expect(len(ranges) == 1 and math.isclose(ranges[0].from_value, lo)
                               and math.isclose(ranges[0].to_value, hi),
                               f"{where}: --help range [{lo}, {hi}], descriptor {ranges}")
                    else:
                        expect(not d.floating_point_range and not d.integer_range,
                               f"{where}: a descriptor range --help does not show")
                # Every start-up parameter refuses a live set, with a reason naming it; the
                # value stays.
                for d in descriptors:
                    if not d.read_only:
                        continue
                    value = _same_type_value(d.type)
                    if value is None:
                        continue
                    r = _call(executor, setp, SetParameters.Request(
                        parameters=[Parameter(name=d.name, value=value)]), 10.0, nodes,
                        f"{name} set {d.name}").results[0]
                    expect(not r.successful and d.name in r.reason and "read-only" in r.reason,
                           f"{name}.{d.name} (start-up only) set live: successful="
                           f"{r.successful} reason={r.reason!r}")
            # Refusals of the controller's gains name the ROS parameter, not the config path,
            # and never print an unbounded range's 309 digits.
            setp = node.create_client(SetParameters, "/stabilization_controller/set_parameters")
            _ready(executor, setp, nodes)
            for pname, value in (("pan.kp_nm_s_per_rad", -1.0),
                                 ("pan.kp_nm_s_per_rad", math.nan),
                                 ("tilt.lead_pole_hz", 1.0),
                                 ("pan.torque_limit_nm", -math.inf),
                                 ("stale_timeout_s", 1e300)):
                r = _call(executor, setp, SetParameters.Request(parameters=[Parameter(
                    name=pname, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))]),
                    10.0, nodes, f"set {pname}").results[0]
                expect(not r.successful, f"{pname}={value} accepted")
                expect(f"'{pname}'" in r.reason,
                       f"{pname}={value}: reason {r.reason!r} does not name '{pname}'")
                expect(".controller." not in r.reason and ".actuator." not in r.reason,
                       f"{pname}={value}: reason {r.reason!r} names the config path")
                expect(not re.search(r"\d{25}", r.reason),
                       f"{pname}={value}: reason {r.reason!r} prints a huge number")
        nodes.assert_running("after the parameter calls")
    assert not problems, "parameters:\n  " + "\n  ".join(problems)


def _same_type_value(ptype):
    """A value of the parameter's own type (so only read-only-ness can refuse it)."""
    from rcl_interfaces.msg import ParameterType, ParameterValue
    T = ParameterType
    return {
        T.PARAMETER_BOOL: ParameterValue(type=T.PARAMETER_BOOL, bool_value=True),
        T.PARAMETER_INTEGER: ParameterValue(type=T.PARAMETER_INTEGER, integer_value=1),
        T.PARAMETER_DOUBLE: ParameterValue(type=T.PARAMETER_DOUBLE, double_value=1.0),
        T.PARAMETER_STRING: ParameterValue(type=T.PARAMETER_STRING, string_value="x.mcap"),
        T.PARAMETER_STRING_ARRAY: ParameterValue(type=T.PARAMETER_STRING_ARRAY,
                                                 string_array_value=["/x"]),
    }.get(ptype)


# ---- item 2: a fresh parameter client is answered at once ----

CLIENTS = 50
LATENCY_LIMIT_S = 0.200

# An rclpy parameter server in its own process, to compare in the same run.
RCLPY_SERVER = textwrap.dedent("""
    import rclpy, sys
    from rclpy.node import Node
    rclpy.init(domain_id=int(sys.argv[1]))
    node = Node("rclpy_param_server")
    node.declare_parameter("gain", 1.0)
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except Exception:
        pass
""")


def _first_call_latencies(node, executor, nodes, server, count):
    """`count` fresh SetParameters clients in a row, each as `ros2 param set` makes one: wait
    for the service, then the time of the first call until its answer, s."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    name, value = server
    out = []
    for i in range(count):
        cli = node.create_client(SetParameters, f"/{name[0]}/set_parameters")
        try:
            _ready(executor, cli, nodes)
            req = SetParameters.Request(parameters=[Parameter(
                name=name[1], value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                   double_value=value(i)))])
            t0 = time.monotonic()
            res = _call(executor, cli, req, 10.0, nodes, f"{name[0]} set {name[1]} #{i}")
            out.append(time.monotonic() - t0)

            assert res.results[0].successful, res.results[0].reason
        finally:
            node.destroy_client(cli)
    return out


def _stats_ms(latencies):
    s = sorted(latencies)
    pick = lambda q: s[min(len(s) - 1, int(math.ceil(q * len(s))) - 1)] * 1e3  # noqa: E731
    return {"p50_ms": round(pick(0.5), 1), "p99_ms": round(pick(0.99), 1),
            "max_ms": round(s[-1] * 1e3, 1)}


def test_fresh_parameter_clients_are_answered_at_once(tmp_path, ros_domain_id):
    with Nodes(tmp_path, ros_domain_id) as nodes:
        _start_suite(nodes, tmp_path)
        server = subprocess.Popen([sys.executable, "-c", RCLPY_SERVER, str(ros_domain_id)],
                                  stdout=subprocess.PIPE, text=True)
        try:
            assert server.stdout.readline().strip() == "ready"
            with rclpy_session(ros_domain_id) as (node, executor):
                wait_for_nodes(node, executor, ALL_NODES + ("rclpy_param_server",), 30.0,
                               nodes)
                ours = _first_call_latencies(
                    node, executor, nodes,
                    (("stabilization_controller", "pan.kp_nm_s_per_rad"),
                     lambda i: 0.27 if i % 2 else 0.26), CLIENTS)
                theirs = _first_call_latencies(
                    node, executor, nodes, (("rclpy_param_server", "gain"),
                                            lambda i: float(i)), CLIENTS)
            nodes.assert_running("after the parameter calls")
        finally:
            server.terminate()
            server.wait(10)
    figures = {"clients": CLIENTS, "eots stabilization_controller": _stats_ms(ours),
               "rclpy node": _stats_ms(theirs)}
    print("\nfirst call of a fresh parameter client:", json.dumps(figures))
    slow = [round(x * 1e3, 1) for x in ours if x >= LATENCY_LIMIT_S]
    assert not slow, (f"{len(slow)} of {CLIENTS} first calls took >= "
                      f"{LATENCY_LIMIT_S * 1e3:.0f} ms: {slow}; {figures}")


# ---- a fresh participant's first call gets its reply ----

PARTICIPANTS = 40


def test_a_fresh_participants_first_call_is_answered(tmp_path, ros_domain_id):
    """`ros2 param get` as a new process makes it, many times: a new rclpy participant, a
    client, the service ready, one call. The client sees the service ready once *its* side has
    matched both topics; our response writer may not have matched the client's response reader
    yet, and a VOLATILE writer never sends a reader what it wrote before matching it. Before the
    server waited for that reader (vendor/ros2-client/PATCHES.md 5), 3 of 60 such first calls
    here got no reply at all (one CI run failed on it)."""
    from rcl_interfaces.srv import GetParameters
    latencies = []
    with Nodes(tmp_path, ros_domain_id) as nodes:
        nodes.start("stabilization_controller")
        for i in range(PARTICIPANTS):
            with rclpy_session(ros_domain_id, node_name=f"eots_param_get_{i}") as (node, ex):
                cli = node.create_client(GetParameters,
                                         "/stabilization_controller/get_parameters")
                _ready(ex, cli, nodes)
                t0 = time.monotonic()
                res = _call(ex, cli, GetParameters.Request(names=["pan.kp_nm_s_per_rad"]), 5.0,
                            nodes, f"participant {i}: the first get_parameters")
                latencies.append(time.monotonic() - t0)
                assert len(res.values) == 1 and res.values[0].double_value == 0.27, res.values
        nodes.assert_running("after the calls")
    figures = {"participants": PARTICIPANTS, **_stats_ms(latencies)}
    print("\nfirst call of a fresh participant:", json.dumps(figures))
    slow = [round(x * 1e3, 1) for x in latencies if x >= LATENCY_LIMIT_S]
    assert not slow, f"{len(slow)} first calls took >= {LATENCY_LIMIT_S * 1e3:.0f} ms: {slow}"
