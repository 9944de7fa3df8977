"""What a ROS 2 tool sees of the suite's graph, from real rclpy (issue 11): one type per topic,
only named endpoints, and `/clock` subscribed only by nodes on sim time, as rclcpp and rclpy do.
"""
import pytest

from nodes_helpers import Nodes, rclpy_session, spin_until, wait_for_nodes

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
            # Every topic the suite is on has one type.
            many = {t: ty for t, ty in node.get_topic_names_and_types() if len(ty) > 1}
            assert not many, f"topics with several types: {many}"
