"""Helpers for the node tests: start the real node binaries, stop them, report their stderr,
an rclpy session in a fresh context, private network namespaces for the two-host test.

Every DDS process these helpers start runs in the caller's network namespace (which tests/run
or /work/shared/tools/isolated makes private, loopback only) or in a namespace created here;
`require_isolated_netns()` refuses to go on in a namespace with any interface besides `lo`.
"""
import contextlib
import itertools
import json
import math
import os
import pathlib
import shutil
import signal
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
NODE_NAMES = ("disturbance_source", "gimbal_plant", "stabilization_controller", "los_analyzer")

# Each test gets its own DDS domain so that nodes of one test (or a straggler that would not
# die) cannot be seen by the next one. 0..232 are valid; stay well inside.
_DOMAINS = itertools.count(int(os.environ.get("EOTS_TEST_DOMAIN_BASE", "60")))


# A node outlives nothing: if pytest dies, the kernel sends the node SIGTERM (setpriv sets the
# parent-death signal, then execs; preexec_fn is unsafe once rclpy has started threads).
_DIE_WITH_US = ("setpriv", "--pdeathsig", "TERM", "--") if shutil.which("setpriv") else ()
_DIE_WITH_US_KILL = ("setpriv", "--pdeathsig", "KILL", "--") if shutil.which("setpriv") else ()


def next_domain_id():
    d = next(_DOMAINS)
    assert 0 <= d <= 232, f"ran out of ROS domain ids ({d})"
    return d


def node_bin(name):
    d = pathlib.Path(os.environ.get("EOTS_NODES_DIR", ROOT / "target" / "debug"))
    p = d / name
    if not p.is_file():
        pytest.fail(f"node binary {p} not found: run `cargo build -p eots-nodes` (tests/run does)")
    return p


def eots_bin():
    p = pathlib.Path(os.environ.get("EOTS_BIN", ROOT / "target" / "debug" / "eots"))
    if not p.is_file():
        pytest.fail(f"eots binary not found at {p}: run tests/run (it builds it)")
    return p


def netns_interfaces():
    """Interfaces of the calling process's network namespace (/proc/self/net reflects it;
    /sys/class/net would show the namespace sysfs was mounted in)."""
    with open("/proc/self/net/dev") as f:
        lines = f.read().splitlines()[2:]
    return sorted(line.split(":", 1)[0].strip() for line in lines)


def require_isolated_netns():
    ifaces = netns_interfaces()
    if ifaces != ["lo"]:
        pytest.fail(
            "refusing to open DDS outside a private network namespace: this namespace has "
            f"interfaces {ifaces}. Run through tests/run, or "
            "`/work/shared/tools/isolated target/test-venv/bin/python -m pytest tests/python`"
        )


def _tail(path, lines=60):
    try:
        text = pathlib.Path(path).read_text(errors="replace")
    except FileNotFoundError:
        return "(no output file)"
    rows = text.splitlines()
    if len(rows) > lines:
        rows = [f"... ({len(rows) - lines} earlier lines in {path})"] + rows[-lines:]
    return "\n".join(rows) if rows else "(empty)"


class NodeProcess:
    """One node binary, stdout/stderr to files in log_dir. `prefix` runs it through e.g.
    nsenter (which execs, so the pid is the node's)."""

    def __init__(self, exe, ros_args, env, log_dir, label=None, prefix=(), cwd=None):
        self.exe = pathlib.Path(exe)
        self.label = label or self.exe.name
        self.argv = [*_DIE_WITH_US, *map(str, prefix), str(self.exe), "--ros-args",
                     *map(str, ros_args)]
        log_dir = pathlib.Path(log_dir)
        log_dir.mkdir(parents=True, exist_ok=True)
        self.stdout_path = log_dir / f"{self.label}.stdout"
        self.stderr_path = log_dir / f"{self.label}.stderr"
        with open(self.stdout_path, "wb") as out, open(self.stderr_path, "wb") as err:
            self.proc = subprocess.Popen(
                self.argv, stdin=subprocess.DEVNULL, stdout=out, stderr=err, env=env,
                cwd=cwd, start_new_session=True,
            )
        self.started = time.monotonic()
        self.stopped_by_us = False

    @property
    def pid(self):
        return self.proc.pid

    def alive(self):
        return self.proc.poll() is None

    @property
    def returncode(self):
        return self.proc.poll()

    def wait(self, timeout):
        """Exit code, or None if still running after timeout s."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, grace=10.0):
        """SIGINT (what a node is asked to stop with), then SIGTERM, then SIGKILL; by pid."""
        if not self.alive():
            return self.proc.returncode
        self.stopped_by_us = True
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)):
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                break
            rc = self.wait(wait)
            if rc is not None:
                return rc
        return self.proc.poll()

    def stderr(self):
        return pathlib.Path(self.stderr_path).read_text(errors="replace")

    def report(self, lines=60):
        rc = self.proc.poll()
        state = "running" if rc is None else f"exit code {rc}"
        if self.stopped_by_us:
            state += " (stopped by the test)"
        return (f"---- {self.label}: {state}; argv: {' '.join(self.argv)}\n"
                f"stderr:\n{_tail(self.stderr_path, lines)}")


class Nodes:
    """The node processes of one test. Use as a context manager: everything is stopped on the
    way out, and an assertion failure inside gets every node's stderr appended."""

    def __init__(self, log_dir, domain_id, env=None):
        self.log_dir = pathlib.Path(log_dir)
        self.domain_id = domain_id
        self.base_env = dict(os.environ if env is None else env)
        self.base_env["ROS_DOMAIN_ID"] = str(domain_id)
        self.base_env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.base_env.pop("ROS_LOCALHOST_ONLY", None)
        self.procs = []

    def start(self, name, *ros_args, label=None, env=None, prefix=(), cwd=None):
        e = dict(self.base_env)
        e.update(env or {})
        label = label or name
        if any(p.label == label for p in self.procs):
            label = f"{label}.{len(self.procs)}"
        p = NodeProcess(node_bin(name), ros_args, e, self.log_dir, label=label, prefix=prefix,
                        cwd=cwd)
        self.procs.append(p)
        return p

    def dead(self):
        return [p for p in self.procs if not p.alive() and not p.stopped_by_us]

    def assert_running(self, what=""):
        dead = self.dead()
        if dead:
            names = ", ".join(f"{p.label} (exit {p.returncode})" for p in dead)
            when = f" {what}" if what else ""
            raise AssertionError(f"node(s) exited unexpectedly{when}: {names}")

    def stop_all(self):
        # Reverse start order; each by its own pid.
        return {p.label: p.stop() for p in reversed(self.procs)}

    def report(self, lines=60):
        return "\n".join(p.report(lines) for p in self.procs)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.stop_all()
        if exc is not None and isinstance(exc, (AssertionError, TimeoutError,
                                                 pytest.fail.Exception)):
            msg = str(exc.msg if isinstance(exc, pytest.fail.Exception) else exc)
            raise AssertionError(f"{msg}\n\n==== node output (domain {self.domain_id}) ====\n"
                                 f"{self.report()}") from exc
        return False


@contextlib.contextmanager
def rclpy_session(domain_id, node_name="eots_test_probe"):
    """A fresh rclpy Context on `domain_id`, one node and an executor; always shut down."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    require_isolated_netns()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = executor = None
    try:
        node = rclpy.create_node(node_name, context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        yield node, executor
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, predicate, timeout, nodes=None, step=0.02):
    """Spin until predicate() is true (returns True) or timeout s pass (returns False). With
    `nodes`, a node that dies fails at once (checked every 0.1 s: the spin itself must stay
    cheap, the loop streams run at 1 kHz)."""
    deadline = time.monotonic() + timeout
    next_check = 0.0
    while True:
        if predicate():
            return True
        now = time.monotonic()
        if now >= deadline:
            return False
        if nodes is not None and now >= next_check:
            nodes.assert_running("while waiting")
            next_check = now + 0.1
        executor.spin_once(timeout_sec=step)


def spin_for(executor, seconds, nodes=None, step=0.01):
    deadline = time.monotonic() + seconds
    next_check = 0.0
    while True:
        now = time.monotonic()
        if now >= deadline:
            break
        if nodes is not None and now >= next_check:
            nodes.assert_running()
            next_check = now + 0.1
        executor.spin_once(timeout_sec=min(step, deadline - now))


def wait_for_nodes(node, executor, names, timeout, nodes=None):
    """Spin until the graph holds every node name in `names`; returns the names seen. (Node
    names come from the ros_discovery_info topic; a failure lists which nodes the publishers
    are attributed to, to tell a lost graph update from a node that is not there.)"""
    seen = set()

    def ok():
        seen.clear()
        seen.update(n for n, _ in node.get_node_names_and_namespaces())
        return set(names) <= seen

    if not spin_until(executor, ok, timeout, nodes):
        owners = {}
        for topic, _ in node.get_topic_names_and_types():
            owners[topic] = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                   for i in node.get_publishers_info_by_topic(topic))
        raise AssertionError(f"after {timeout} s the graph has nodes {sorted(seen)}, "
                             f"missing {sorted(set(names) - seen)}; publishers by topic: "
                             f"{owners}")
    return seen


def describe_topic(node, topic):
    """Who the rclpy graph thinks publishes and subscribes `topic`, with QoS: for messages."""
    def fmt(infos):
        return [f"{i.node_namespace.rstrip('/')}/{i.node_name or '?'} "
                f"{i.qos_profile.reliability.name.lower()}/{i.qos_profile.durability.name.lower()}"
                for i in infos]
    return (f"{topic}: publishers {fmt(node.get_publishers_info_by_topic(topic))}, "
            f"subscriptions {fmt(node.get_subscriptions_info_by_topic(topic))}")


def wait_for_endpoints(node, executor, wanted, timeout, nodes=None):
    """Spin until every topic in `wanted` = {topic: (publishers, subscriptions)} has at least
    that many endpoints (DDS endpoint discovery; no node names needed)."""
    counts = {}

    def ok():
        for topic in wanted:
            counts[topic] = (node.count_publishers(topic), node.count_subscribers(topic))
        return all(counts[t][0] >= p and counts[t][1] >= s for t, (p, s) in wanted.items())

    if not spin_until(executor, ok, timeout, nodes):
        raise AssertionError(f"after {timeout} s endpoints (publishers, subscriptions) are "
                             f"{counts}, wanted at least {wanted}")


def rel_diff(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def assert_rms_equal(got, ref, rtol=1e-9, what="node loop"):
    """Compare axes.{pan,tilt}.los_rms_urad of two summaries."""
    for axis in ("pan", "tilt"):
        g = got["axes"][axis]["los_rms_urad"]
        r = ref["axes"][axis]["los_rms_urad"]
        assert math.isfinite(g) and g > 0, f"{what}: {axis} los_rms_urad = {g}"
        assert rel_diff(g, r) <= rtol, (
            f"{what}: {axis} los_rms_urad {g!r} vs reference {r!r} "
            f"(relative difference {rel_diff(g, r):.3g} > {rtol})")


def eots_simulate(duration_s):
    r = subprocess.run([str(eots_bin()), "simulate", "--duration", str(duration_s), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"eots simulate failed ({r.returncode}):\n{r.stderr}"
    return json.loads(r.stdout)


def run_lockstep(nodes, summary_path, duration_s, placement=None, plant_timeout=180.0,
                 ready=None):
    """The lockstep set of /tmp/ls1/run.sh: analyzer, controller, source on sim time, then the
    plant in lockstep for duration_s. `placement` maps a node name to an nsenter prefix (for
    the two-host test). `ready()` is called after the three sim-time nodes started and must
    return once they can be expected to be discovered. Returns the analyzer's summary."""
    placement = placement or {}
    analyzer = nodes.start("los_analyzer", "-p", f"duration_s:={duration_s}",
                           "-p", f"summary_path:={summary_path}", "-p", "use_sim_time:=true",
                           prefix=placement.get("los_analyzer", ()))
    controller = nodes.start("stabilization_controller", "-p", "use_sim_time:=true",
                             prefix=placement.get("stabilization_controller", ()))
    source = nodes.start("disturbance_source", "-p", "use_sim_time:=true",
                         prefix=placement.get("disturbance_source", ()))
    if ready is not None:
        ready()
    else:
        time.sleep(1.0)
    nodes.assert_running("before the plant started")
    plant = nodes.start("gimbal_plant", "-p", "lockstep:=true", "-p", f"duration_s:={duration_s}",
                        prefix=placement.get("gimbal_plant", ()))
    rc = plant.wait(plant_timeout)
    assert rc is not None, f"lockstep plant still running after {plant_timeout} s"
    assert rc == 0, f"lockstep plant exited with {rc}"
    rc = analyzer.wait(60)
    assert rc is not None, "analyzer did not exit by itself 60 s after the plant finished"
    assert rc == 0, f"analyzer exited with {rc}"
    for p in (controller, source):
        rc = p.stop()
        assert rc == 0, f"{p.label} exited with {rc} on SIGINT"
    assert pathlib.Path(summary_path).is_file(), f"analyzer wrote no summary at {summary_path}"
    return json.loads(pathlib.Path(summary_path).read_text())


# ---- private network namespaces (two-host test) ----

class NetNs:
    """A network namespace held by an `unshare --net sleep` child; commands enter it with
    nsenter. Nothing is created in the caller's namespace."""

    def __init__(self, label):
        self.label = label
        self.proc = subprocess.Popen([*_DIE_WITH_US_KILL, "unshare", "--net", "--", "sleep",
                                      "100000"],
                                     stdin=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     start_new_session=True)
        path = f"/proc/{self.proc.pid}/ns/net"
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise OSError(f"unshare --net failed ({self.proc.returncode}): "
                              f"{self.proc.stderr.read().decode(errors='replace').strip()}")
            try:
                if os.readlink(path) != os.readlink("/proc/self/ns/net"):
                    break
            except OSError:
                pass
            time.sleep(0.01)
        else:
            raise OSError(f"namespace of unshare child {self.proc.pid} never appeared")
        self.path = path

    @property
    def pid(self):
        return self.proc.pid

    @property
    def prefix(self):
        return ("nsenter", f"--net={self.path}", "--")

    def run(self, *cmd, check=True):
        r = subprocess.run([*self.prefix, *map(str, cmd)], capture_output=True, text=True,
                           timeout=30)
        if check and r.returncode != 0:
            raise OSError(f"[{self.label}] {' '.join(map(str, cmd))} -> {r.returncode}: "
                          f"{(r.stderr or r.stdout).strip()}")
        return r

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        if self.proc.stderr:
            self.proc.stderr.close()


def veth_pair(a, b, addr_a, addr_b, name_a="eots0", name_b="eots1"):
    """Join namespaces a and b by a veth pair (created inside a, peer moved straight to b):
    addresses, multicast, the 224.0.0.0/4 route on the veth, lo up. No default route."""
    a.run("ip", "link", "add", name_a, "type", "veth", "peer", "name", name_b,
          "netns", str(b.pid))
    for ns, dev, addr in ((a, name_a, addr_a), (b, name_b, addr_b)):
        ns.run("ip", "link", "set", "lo", "up")
        ns.run("ip", "addr", "add", addr, "dev", dev)
        ns.run("ip", "link", "set", dev, "multicast", "on")
        ns.run("ip", "link", "set", dev, "up")
        ns.run("ip", "route", "add", "224.0.0.0/4", "dev", dev)
