"""What a ROS 2 tool sees of the suite's graph, from real rclpy (issue 11): one type per topic,
only named endpoints, and `/clock` subscribed only by nodes on sim time, as rclcpp and rclpy do.
"""
import os
import signal
import subprocess
import time

import pytest

from nodes_helpers import (ROOT, Nodes, eots_bin, next_domain_id, rclpy_session, spin_until,
                           wait_for_nodes)

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("isolated_netns")]


def test_clock_has_one_type_and_only_named_endpoints(tmp_path, ros_domain_id):
    with Nodes(tmp_path, ros_domain_id) as nodes:
        # On sim time: the controller and the source; the plant publishes /clock in lockstep
        # (it waits there for commands and repeats /clock meanwhile). The analyzer on the wall
        # clock must not subscribe /clock at all.
        nodes.start("stabilization_controller", "-p", "use_sim_time:=true")
        nodes.start("disturbance_source", "-p", "use_sim_time:=true")
        nodes.start("los_analyzer")
        nodes.start("gimbal_plant", "-p", "lockstep:=true", "-p", "duration_s:=600")
        with rclpy_session(ros_domain_id) as (node, executor):
            names = ("stabilization_controller", "disturbance_source", "los_analyzer",
                     "gimbal_plant")
            wait_for_nodes(node, executor, names, 20.0, nodes)
            seen = {}

            def clock_graph():
                seen["types"] = dict(node.get_topic_names_and_types()).get("/clock")
                seen["subs"] = node.get_subscriptions_info_by_topic("/clock")
                seen["pubs"] = node.get_publishers_info_by_topic("/clock")
                subscribers = sorted(i.node_name for i in seen["subs"])
                return (seen["types"] is not None and len(seen["pubs"]) >= 1
                        and "stabilization_controller" in subscribers
                        and "disturbance_source" in subscribers)

            spin_until(executor, clock_graph, 20.0, nodes)
            # Let any other endpoint the suite would add be discovered too.
            spin_until(executor, lambda: False, 2.0, nodes)
            clock_graph()
            describe = [(i.node_name or "(unnamed)", i.topic_type) for i in seen["subs"]]
            print(f"\n/clock types {seen['types']}; subscribers {describe}; publishers "
                  f"{[(i.node_name, i.topic_type) for i in seen['pubs']]}")
            assert seen["types"] == ["rosgraph_msgs/msg/Clock"], seen["types"]
            assert all(i.node_name for i in seen["subs"] + seen["pubs"]), describe
            assert "los_analyzer" not in {i.node_name for i in seen["subs"]}, describe
            assert {i.node_name for i in seen["pubs"]} == {"gimbal_plant"}, seen["pubs"]
            # One /clock reader per node, as an rclcpp node's TimeSource has.
            per_node = {}
            for i in seen["subs"]:
                per_node[i.node_name] = per_node.get(i.node_name, 0) + 1
            assert per_node == {"stabilization_controller": 1, "disturbance_source": 1}, per_node
            # Every topic the suite is on has one type.
            many = {t: ty for t, ty in node.get_topic_names_and_types() if len(ty) > 1}
            assert not many, f"topics with several types: {many}"


SUITE = ("disturbance_source", "gimbal_plant", "stabilization_controller", "los_analyzer",
         "recorder")
# rclcpp/rclpy nodes are in an observer's graph within ~0.3 s here; the suite's are too (0.25 to
# 0.37 s measured). Before the fix: 1.7 s, 2.4 s, 5.5 s and never in four tries.
SEEN_WITHIN_S = 3.0


@pytest.mark.parametrize("observer_starts,tries", [("before", 4), ("during", 2), ("after", 2)])
def test_every_node_is_seen_whatever_the_start_order(tmp_path, ros_domain_id, observer_starts,
                                                     tries):
    """An rclpy node that is up before `eots launch` starts the suite, that joins while it
    starts, or that comes after it, learns all five node names (`ros2 node list`) at once, as
    it would of rclcpp nodes."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    late = []
    for attempt in range(tries):
        domain = ros_domain_id if attempt == 0 else next_domain_id()
        env["ROS_DOMAIN_ID"] = str(domain)
        cmd = [str(eots_bin()), "launch", str(ROOT / "launch_configs" / "realtime_launch.yaml"),
               "--out-dir", str(tmp_path / f"try{attempt}")]
        launch = None
        try:
            if observer_starts == "after":
                launch = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.PIPE, text=True)
                time.sleep(3.0)
            with rclpy_session(domain) as (node, executor):
                if observer_starts == "before":
                    spin_until(executor, lambda: False, 2.0)
                if launch is None:
                    launch = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                              stderr=subprocess.PIPE, text=True)
                t0 = time.monotonic()
                seen = set()

                def all_seen():
                    seen.clear()
                    seen.update(n for n, _ in node.get_node_names_and_namespaces())
                    return set(SUITE) <= seen

                ok = spin_until(executor, all_seen, 15.0)
                took = time.monotonic() - t0
                print(f"\nobserver {observer_starts}, try {attempt}: "
                      + (f"all five nodes seen after {took:.2f} s" if ok else
                         f"missing {sorted(set(SUITE) - seen)} after {took:.1f} s"))
                if not ok or took > SEEN_WITHIN_S:
                    late.append((attempt, round(took, 2), sorted(set(SUITE) - seen)))
                assert launch.poll() is None, f"eots launch exited: {launch.stderr.read()}"
        finally:
            if launch is not None:
                launch.send_signal(signal.SIGINT)
                launch.wait(30)
    assert not late, (f"observer {observer_starts}: tries (attempt, s, still missing) where "
                      f"the suite's nodes took over {SEEN_WITHIN_S} s to appear: {late}")


def _msgs_type_hashes():
    """{TYPE_NAME: TYPE_HASH} of every message type in the eots-msgs crate (msgs/src/*.rs)."""
    import re
    table = {}
    for path in sorted((ROOT / "msgs" / "src").glob("*.rs")):
        text = path.read_text()
        for m in re.finditer(r'const TYPE_NAME: &\'static str = "([^"]+)";(.*?)'
                             r'const TYPE_HASH: &\'static str =\s*"(RIHS01_[0-9a-f]{64})"',
                             text, re.S):
            if "const TYPE_NAME" not in m.group(2):
                table[m.group(1)] = m.group(3)
    return table


def test_every_endpoint_announces_its_type_hash(tmp_path, ros_domain_id):
    """`ros2 topic info -v` shows each endpoint's `topic_type_hash` (RIHS01, from the
    endpoint's USER_DATA in discovery, as Jazzy's rmw announces it). Every publisher and
    subscription of the suite's nodes carries its type's hash: the one in eots-msgs (which
    the bags carry), and, for the types rclpy has, the one rclpy's own endpoints announce."""
    from rcl_interfaces.msg import Log, ParameterEvent
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray

    ours = _msgs_type_hashes()
    assert len(ours) >= 10, ours
    loop_topics = ["/disturbance/imu", "/disturbance/imu_batch", "/gimbal/gyro", "/gimbal/joint_states",
                   "/gimbal/effort_command", "/gimbal/los_error", "/los/statistics",
                   "/los/psd", "/clock"]
    with Nodes(tmp_path, ros_domain_id) as nodes:
        nodes.start("stabilization_controller", "-p", "use_sim_time:=true")
        nodes.start("disturbance_source", "-p", "use_sim_time:=true")
        nodes.start("los_analyzer")
        nodes.start("gimbal_plant", "-p", "lockstep:=true", "-p", "duration_s:=600")
        nodes.start("recorder", "-p", f"path:={tmp_path / 'hash.mcap'}",
                    "-p", f"topics:=[{', '.join(loop_topics)}]")
        with rclpy_session(ros_domain_id) as (node, executor):
            # rclpy's own endpoints of the same types: what Jazzy announces for them.
            probe_types = {"/probe/imu": Imu, "/probe/joint_states": JointState,
                           "/probe/effort": Float64MultiArray, "/probe/clock": Clock}
            keep = [node.create_publisher(t, name, QoSProfile(depth=1))
                    for name, t in probe_types.items()]
            wait_for_nodes(node, executor, SUITE, 20.0, nodes)
            # Let every endpoint of the suite be discovered.
            spin_until(executor, lambda: False, 3.0, nodes)

            def hashes_on(topic, who):
                infos = (node.get_publishers_info_by_topic(topic)
                         + node.get_subscriptions_info_by_topic(topic))
                return [(i.node_name, i.endpoint_type.name, i.topic_type,
                         str(i.topic_type_hash)) for i in infos if who(i.node_name)]

            # What rclpy (Jazzy) announces: its probe publishers, and its own /rosout and
            # /parameter_events endpoints.
            jazzy = {}
            for topic in [*probe_types, "/rosout", "/parameter_events"]:
                for _, _, ty, h in hashes_on(topic, lambda n: n == node.get_name()):
                    jazzy[ty] = h
            print(f"\nrclpy announces: {jazzy}")
            for ty in ("sensor_msgs/msg/Imu", "sensor_msgs/msg/JointState",
                       "std_msgs/msg/Float64MultiArray", "rosgraph_msgs/msg/Clock"):
                assert jazzy.get(ty, "").startswith("RIHS01_"), jazzy
                assert ours[ty] == jazzy[ty], (ty, ours[ty], jazzy[ty])
            for ty in ("rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent"):
                assert jazzy.get(ty, "").startswith("RIHS01_"), jazzy
            expected = {**ours, **jazzy}

            wrong, checked = [], {}
            for topic, _ in node.get_topic_names_and_types():
                for name, kind, ty, h in hashes_on(topic, lambda n: n in SUITE):
                    checked.setdefault(topic, []).append(f"{name} {kind.lower()}")
                    if h != expected.get(ty):
                        wrong.append((topic, name, kind, ty, h, expected.get(ty)))
            for topic, lines in sorted(checked.items()):
                print(f"{topic}: {len(lines)} endpoints of the suite")
            assert not wrong, ("endpoints of the suite without their type's hash (topic, "
                               f"node, kind, type, announced, expected): {wrong}")
            missing = [t for t in [*loop_topics, "/rosout", "/parameter_events"]
                       if t not in checked]
            assert not missing, f"no endpoint of the suite seen on {missing}"
            del keep
