"""The node binaries seen from real rclpy (ROS 2 Jazzy, Fast DDS): graph names and types, the
gyro stream with default and sensor-data QoS, the relay driving the loop, run-time parameters
through the standard parameter services, and the lockstep node loop against `eots simulate`.

Each test starts the real node processes in its own ROS domain and stops them in `finally`
(the Nodes context manager); a failure carries every node's stderr.
"""
import math
import pathlib
import time

import numpy as np
import pytest
import rclpy.qos
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from nodes_helpers import (
    NODE_NAMES, Nodes, assert_rms_equal, describe_topic, eots_simulate, rclpy_session,
    run_lockstep, spin_for, spin_until, wait_for_endpoints, wait_for_nodes,
)

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("isolated_netns")]

EXPECTED_TOPICS = {
    "/disturbance/imu": ["sensor_msgs/msg/Imu"],
    "/gimbal/effort_command": ["std_msgs/msg/Float64MultiArray"],
    "/gimbal/gyro": ["sensor_msgs/msg/Imu"],
    "/gimbal/joint_states": ["sensor_msgs/msg/JointState"],
    "/gimbal/los_error": ["eots_msgs/msg/LosError"],
    "/los/statistics": ["eots_msgs/msg/LosStatistics"],
    "/los/psd": ["eots_msgs/msg/PsdFrame"],
    "/rosout": ["rcl_interfaces/msg/Log"],
}

# Publisher and offered durability in real time: the loop streams are volatile (a node that
# starts late, or restarts, must get no history to act on; lockstep makes them transient local).
OFFERED_QOS = {
    "/disturbance/imu": ("disturbance_source", "volatile"),
    "/gimbal/gyro": ("gimbal_plant", "volatile"),
    "/gimbal/effort_command": ("stabilization_controller", "volatile"),
    "/gimbal/los_error": ("gimbal_plant", "volatile"),
    "/gimbal/joint_states": ("gimbal_plant", "volatile"),
    "/los/statistics": ("los_analyzer", "volatile"),
    "/los/psd": ("los_analyzer", "volatile"),
}


ALL_NODES = (*NODE_NAMES, "recorder")
ROBUST_CONFIG = pathlib.Path(__file__).resolve().parent / "data" / "robust_gimbal.yaml"


def start_realtime_loop(nodes, source_args=()):
    """Plant (real time), controller, disturbance source: the closed loop on the wall clock, with
    gains that ride out the late commands of a loaded test machine (data/robust_gimbal.yaml)."""
    # SCHED_FIFO, as such a loop runs on a gimbal computer (the tests run as root in their
    # namespace); the source stays at normal priority, as a drone stack would.
    rt = ("-p", f"config_file:={ROBUST_CONFIG}", "-p", "realtime_priority:=50")
    nodes.start("gimbal_plant", *rt)
    nodes.start("stabilization_controller", *rt)
    nodes.start("disturbance_source", *source_args)


def future_result(executor, future, timeout, nodes, what):
    if not spin_until(executor, future.done, timeout, nodes):
        raise AssertionError(f"{what}: no response within {timeout} s")
    return future.result()


# ---- 1. graph ----

def test_graph_has_the_five_nodes_and_typed_topics(tmp_path, ros_domain_id):
    with Nodes(tmp_path, ros_domain_id) as nodes:
        start_realtime_loop(nodes)
        nodes.start("los_analyzer")
        nodes.start("recorder", "-p", f"path:={tmp_path / 'graph.mcap'}")
        with rclpy_session(ros_domain_id) as (node, executor):
            wait_for_nodes(node, executor, ALL_NODES, 15.0, nodes)
            topics = {}

            def all_topics():
                topics.clear()
                topics.update({n: sorted(t) for n, t in node.get_topic_names_and_types()})
                return all(topics.get(n) == t for n, t in EXPECTED_TOPICS.items())

            if not spin_until(executor, all_topics, 15.0, nodes):
                wrong = {n: topics.get(n) for n, t in EXPECTED_TOPICS.items()
                         if topics.get(n) != t}
                raise AssertionError(f"topics missing or of the wrong type: {wrong}; "
                                     f"the graph has {topics}")
            namespaces = {n: ns for n, ns in node.get_node_names_and_namespaces()}
            for n in ALL_NODES:
                assert namespaces[n] == "/", f"{n} in namespace {namespaces[n]!r}"
            # Offered QoS as discovered (history depth is not part of DDS discovery).
            wrong_qos = []
            for topic, (publisher, durability) in OFFERED_QOS.items():
                infos = node.get_publishers_info_by_topic(topic)
                got = sorted((i.node_name, i.qos_profile.reliability.name.lower(),
                              i.qos_profile.durability.name.lower()) for i in infos)
                if got != [(publisher, "reliable", durability)]:
                    wrong_qos.append(f"{topic}: {got}, expected "
                                     f"[{(publisher, 'reliable', durability)}]")
            assert not wrong_qos, "offered QoS:\n  " + "\n  ".join(wrong_qos)
        nodes.assert_running("after the graph check")
        codes = nodes.stop_all()
        assert all(rc == 0 for rc in codes.values()), f"exit codes on SIGINT: {codes}"
        # The recorder finished its file on SIGINT.
        assert (tmp_path / "graph.mcap").is_file()
        assert (tmp_path / "metadata.yaml").is_file()


# ---- 2. gyro stream, default and sensor-data QoS ----

def test_gyro_stream_reaches_default_and_sensor_data_subscribers(tmp_path, ros_domain_id):
    duration = 3.0
    with Nodes(tmp_path, ros_domain_id) as nodes:
        # The disturbance at the loop rate rather than the plant's 10 kHz: the same closed loop
        # for what this test looks at, a tenth of the DDS traffic for the real-time plant's CPU.
        start_realtime_loop(nodes, ("-p", "rate_hz:=1000"))
        with rclpy_session(ros_domain_id) as (node, executor):
            got = {"default": [], "sensor_data": []}

            def keep(key):
                def cb(msg):
                    av = msg.angular_velocity
                    got[key].append((time.monotonic(),
                                     msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                                     av.x, av.y, av.z, msg.header.frame_id))
                return cb

            node.create_subscription(Imu, "/gimbal/gyro", keep("default"), 10)
            node.create_subscription(Imu, "/gimbal/gyro", keep("sensor_data"),
                                     rclpy.qos.qos_profile_sensor_data)
            if not spin_until(executor, lambda: all(got.values()), 15.0, nodes):
                raise AssertionError("no /gimbal/gyro within 15 s: received "
                                     f"{ {k: len(v) for k, v in got.items()} }; "
                                     + describe_topic(node, "/gimbal/gyro"))
            # Measure from a clean start: drop what arrived while discovery settled.
            for v in got.values():
                v.clear()
            spin_for(executor, duration, nodes)
        nodes.assert_running("after the gyro capture")
        nodes.stop_all()  # their last log lines (periods, missed) go with a failure
        for key, rows in got.items():
            check_gyro_capture(key, rows, duration)


def check_gyro_capture(key, rows, duration):
    assert len(rows) > 100, f"{key}: only {len(rows)} gyro messages in {duration} s"
    wall = np.array([r[0] for r in rows])
    stamp = np.array([r[1] for r in rows])
    rates = np.array([r[2:5] for r in rows])
    frames = {r[5] for r in rows}
    stamp_rate = (len(rows) - 1) / (stamp[-1] - stamp[0])
    wall_rate = (len(rows) - 1) / (wall[-1] - wall[0])
    assert abs(stamp_rate - 1000.0) <= 100.0, (
        f"{key}: {len(rows)} messages over {stamp[-1] - stamp[0]:.3f} s of header stamps "
        f"= {stamp_rate:.1f} Hz, not 1000 Hz within 10 % (largest stamp gap "
        f"{1e3 * np.max(np.diff(stamp)):.1f} ms)")
    assert abs(wall_rate - 1000.0) <= 100.0, (
        f"{key}: {len(rows)} messages over {wall[-1] - wall[0]:.3f} s of wall time "
        f"= {wall_rate:.1f} Hz, not 1000 Hz within 10 %")
    assert np.all(np.diff(stamp) > 0), f"{key}: header stamps not increasing"
    assert np.all(np.isfinite(rates)), f"{key}: non-finite angular velocity"
    big = np.max(np.abs(rates), axis=1) >= 1.0
    if big.any():
        t = stamp[big] - stamp[0]
        raise AssertionError(
            f"{key}: implausible payload rate, up to {np.max(np.abs(rates)):.3g} rad/s, in "
            f"{big.sum()} of {len(rows)} samples between {t[0]:.3f} s and {t[-1]:.3f} s of the "
            "capture: the loop is not holding the payload")
    assert np.max(np.abs(rates)) > 0.0, f"{key}: gyro all zero under the disturbance"
    assert frames == {"gimbal_payload"}, f"{key}: frame_id {frames}"


# ---- 3. relay drives the loop ----

def test_relay_of_drone_imu_drives_the_loop(tmp_path, ros_domain_id):
    rate_hz, amp, freq = 200.0, 0.2, 2.0
    t_zero, t_sine = 1.0, 2.0
    with Nodes(tmp_path, ros_domain_id) as nodes:
        start_realtime_loop(nodes, ("-p", "mode:=relay", "-p", "input_type:=imu",
                                    "-p", "input_topic:=/drone/imu"))
        with rclpy_session(ros_domain_id) as (node, executor):
            joints, efforts, relayed, gyro = [], [], [], []
            deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

            def on_joint(msg):
                i = list(msg.name).index("pan")
                joints.append((time.monotonic(), msg.position[i]))

            node.create_subscription(JointState, "/gimbal/joint_states", on_joint, deep)
            node.create_subscription(
                Float64MultiArray, "/gimbal/effort_command",
                lambda m: efforts.append((time.monotonic(), m.data[0], m.data[1])), deep)
            node.create_subscription(
                Imu, "/disturbance/imu",
                lambda m: relayed.append((time.monotonic(), m.angular_velocity.z)), deep)
            node.create_subscription(
                Imu, "/gimbal/gyro",
                lambda m: gyro.append((time.monotonic(), m.angular_velocity.z)), deep)
            pub = node.create_publisher(Imu, "/drone/imu", 10)

            def relay_matched():
                return (pub.get_subscription_count() > 0 and len(joints) > 0
                        and len(efforts) > 0)

            if not spin_until(executor, relay_matched, 15.0, nodes):
                raise AssertionError(
                    f"relay never matched /drone/imu (subscribers {pub.get_subscription_count()})"
                    f" or no joint states ({len(joints)}) / efforts ({len(efforts)}) in 15 s; "
                    + "; ".join(describe_topic(node, t) for t in (
                        "/drone/imu", "/gimbal/joint_states", "/gimbal/effort_command")))

            # Let the loop run a moment before the schedule starts (start-up transient).
            spin_for(executor, 0.5, nodes)
            t0 = time.monotonic()
            next_pub = t0
            k = 0
            while k < int((t_zero + t_sine) * rate_hz):
                now = time.monotonic()
                if now >= next_pub:
                    t = k / rate_hz
                    msg = Imu()
                    msg.header.stamp = node.get_clock().now().to_msg()
                    msg.header.frame_id = "base_link"
                    msg.orientation_covariance[0] = -1.0
                    msg.angular_velocity.z = (0.0 if t < t_zero else
                                              amp * math.sin(2 * math.pi * freq * (t - t_zero)))
                    pub.publish(msg)
                    k += 1
                    next_pub = t0 + k / rate_hz
                    nodes.assert_running("while publishing /drone/imu")
                executor.spin_once(timeout_sec=max(0.0, min(0.002, next_pub - time.monotonic())))
            spin_for(executor, 0.2, nodes)
        nodes.assert_running("after the relay run")
        nodes.stop_all()

        def window(rows, a, b, col=1):
            return np.array([r[col] for r in rows if t0 + a <= r[0] < t0 + b])

        # Zero phase after the loop settled; sine phase after the first half period.
        zero, sine = (0.3, t_zero), (t_zero + 0.25, t_zero + t_sine)
        pos_zero, pos_sine = window(joints, *zero), window(joints, *sine)
        eff_zero, eff_sine = window(efforts, *zero), window(efforts, *sine)
        relay_sine = window(relayed, *sine)
        assert len(relay_sine) > 100, f"relay republished only {len(relay_sine)} sine samples"
        peak_relayed = np.max(np.abs(relay_sine))
        assert 0.95 * amp <= peak_relayed <= amp * (1 + 1e-9), (
            f"relayed yaw rate peak {peak_relayed:.4g} rad/s, the input's is {amp}")
        for name, arr in (("joint states (zero phase)", pos_zero),
                          ("joint states (sine)", pos_sine),
                          ("effort commands (zero phase)", eff_zero),
                          ("effort commands (sine)", eff_sine)):
            assert len(arr) > 100, f"only {len(arr)} {name}"
            assert np.all(np.isfinite(arr)), f"non-finite {name}"
        state = (f"[zero phase: pan p-p {np.ptp(pos_zero):.3g} rad, |effort| peak "
                 f"{np.max(np.abs(eff_zero)):.3g} N·m; sine: pan p-p {np.ptp(pos_sine):.3g} rad,"
                 f" |effort| peak {np.max(np.abs(eff_sine)):.3g} N·m]")
        # Base yaw angle amplitude amp / (2 pi f) ~ 16 mrad: the pan joint must follow it (the
        # payload stays put), so its p-p is ~32 mrad against ~nothing with the base at rest.
        expect_pp = 2 * amp / (2 * math.pi * freq)
        pp_zero, pp_sine = np.ptp(pos_zero), np.ptp(pos_sine)
        assert pp_sine > 0.5 * expect_pp, (
            f"pan joint p-p {pp_sine:.4g} rad under the yaw sine, expected about "
            f"{expect_pp:.4g} {state}")
        assert pp_sine > 10 * pp_zero, (
            f"pan joint p-p {pp_sine:.4g} rad (sine) is not clearly above {pp_zero:.4g} rad "
            f"(base at rest) {state}")
        # And the payload stays put in inertial space: its gyro (pan rate) is a small part of the
        # base's rate. Without the loop the bearing's friction (up to its 1.44 mN·m breakaway
        # against the 4 mN·m the base's acceleration asks) would drag it along at a large part
        # of the base rate.
        gyro_sine = window(gyro, *sine)
        assert len(gyro_sine) > 100, f"only {len(gyro_sine)} gyro samples under the sine"
        rms = lambda x: float(np.sqrt(np.mean(np.square(x))))
        assert rms(gyro_sine) < 0.1 * rms(relay_sine), (
            f"payload pan rate {rms(gyro_sine):.3g} rad/s rms under a base yaw rate of "
            f"{rms(relay_sine):.3g} rad/s rms: the loop does not hold it {state}")
        # The effort it takes is small against the gyro noise that the lead filter passes
        # (~4 mN·m rms at rest), so it is only checked to be live and unsaturated.
        assert np.any(eff_sine != 0.0), "pan effort commands all zero under the yaw sine"
        assert np.max(np.abs(eff_sine)) < 0.5, f"pan effort saturated {state}"


# ---- 4. parameters through the standard services ----

def _double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))


def _string(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                     string_value=value))


def test_controller_parameters_set_get_and_refuse(tmp_path, ros_domain_id):
    kp = "pan.kp_nm_s_per_rad"
    with Nodes(tmp_path, ros_domain_id) as nodes:
        nodes.start("stabilization_controller")
        with rclpy_session(ros_domain_id) as (node, executor):
            set_cli = node.create_client(SetParameters, "/stabilization_controller/set_parameters")
            get_cli = node.create_client(GetParameters, "/stabilization_controller/get_parameters")
            for cli in (set_cli, get_cli):
                if not spin_until(executor, cli.service_is_ready, 15.0, nodes):
                    raise AssertionError(f"service {cli.srv_name} not available within 15 s")

            def set_one(param):
                res = future_result(executor, set_cli.call_async(
                    SetParameters.Request(parameters=[param])), 10.0, nodes,
                    f"set_parameters {param.name}")
                assert len(res.results) == 1, f"set_parameters answered {res.results}"
                return res.results[0]

            def get_kp():
                res = future_result(executor, get_cli.call_async(
                    GetParameters.Request(names=[kp])), 10.0, nodes, f"get_parameters {kp}")
                assert len(res.values) == 1, f"get_parameters answered {res.values}"
                v = res.values[0]
                assert v.type == ParameterType.PARAMETER_DOUBLE, f"{kp} has type {v.type}"
                return v.double_value

            # Every case is tried, and all that went wrong is reported at once.
            problems = []

            def expect(ok, what):
                if not ok:
                    problems.append(what)

            expect(get_kp() == 0.27, f"default {kp} reads back {get_kp()!r}, not 0.27")
            r = set_one(_double(kp, 0.2))
            expect(r.successful, f"{kp}=0.2 refused: {r.reason!r}")
            expect(get_kp() == 0.2, f"{kp} reads back {get_kp()!r} after setting 0.2")

            r = set_one(_double(kp, -1.0))
            expect(not r.successful, f"{kp}=-1.0 accepted")
            expect(not r.successful and "kp" in r.reason,
                   f"{kp}=-1.0: reason {r.reason!r} empty or not naming the field")

            r = set_one(_double(kp, 1000.0))
            expect(not r.successful, f"{kp}=1000.0 (an unstable loop) accepted "
                                     f"(reason {r.reason!r})")
            expect(not r.successful and "unstable" in r.reason.lower(),
                   f"{kp}=1000.0: reason {r.reason!r} does not say 'unstable'")

            r = set_one(_string("pan.shape", "bogus"))
            expect(not r.successful, "pan.shape='bogus' accepted")
            expect(not r.successful and r.reason.strip(),
                   f"pan.shape='bogus': no reason given ({r.reason!r})")

            after = get_kp()
            expect(after == 0.2, f"after the refused values {kp} reads back {after!r}, not 0.2")
            assert not problems, "parameter services:\n  " + "\n  ".join(problems)
        nodes.assert_running("after the parameter calls")


# ---- 5. lockstep node loop == in-process simulation ----

def test_lockstep_node_loop_equals_in_process_simulate(tmp_path, ros_domain_id):
    duration = 8
    ref = eots_simulate(duration)
    with Nodes(tmp_path, ros_domain_id) as nodes:
        with rclpy_session(ros_domain_id) as (node, executor):
            def ready():
                # Analyzer, controller and source discovered (and on /clock) before the plant.
                wait_for_endpoints(node, executor, {
                    "/gimbal/los_error": (0, 1), "/gimbal/gyro": (0, 1),
                    "/gimbal/effort_command": (1, 0), "/disturbance/imu_batch": (1, 0),
                    "/clock": (0, 3)}, 15.0, nodes)
                spin_for(executor, 0.5, nodes)

            summary = run_lockstep(nodes, tmp_path / "summary.json", duration, ready=ready)
        for axis in ("pan", "tilt"):
            n = summary["axes"][axis]["samples"]
            assert n == duration * 1000, f"{axis}: analyzer counted {n} samples"
        assert summary.get("gaps") == 0, f"analyzer saw gaps: {summary.get('gaps')}"
        assert_rms_equal(summary, ref, what="lockstep node loop vs eots simulate")
