"""What a bag says each publisher offered (issue 11): the recorder records the QoS discovery
reports for the topic's publisher, as rosbag2 does (reliability and durability; DDS discovery
carries no history, so `history: unknown`, depth 0), and for a topic it never saw a publisher of,
the QoS the suite's topic table gives that publisher. `ros2 bag play` re-offers what is recorded.
"""
import time

import pytest
import yaml
from mcap.reader import make_reader

from nodes_helpers import Nodes, rclpy_session, spin_for, spin_until

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("isolated_netns")]


def _recorded_profiles(bag_dir):
    """{topic: first offered QoS profile} from metadata.yaml, and the same from the MCAP
    channels' `offered_qos_profiles` metadata."""
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    def first(profiles):  # a YAML list, or (rosbag2 before Jazzy) its text
        return (yaml.safe_load(profiles) if isinstance(profiles, str) else profiles)[0]

    from_meta = {t["topic_metadata"]["name"]: first(t["topic_metadata"]["offered_qos_profiles"])
                 for t in meta["topics_with_message_count"]}
    from_mcap = {}
    for f in meta["relative_file_paths"]:
        with open(bag_dir / f, "rb") as fh:
            for ch in make_reader(fh).get_summary().channels.values():
                from_mcap[ch.topic] = yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]
    return from_meta, from_mcap


def test_the_bag_records_what_each_publisher_offered(tmp_path, ros_domain_id):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    bag_dir = tmp_path / "bag"
    with Nodes(tmp_path, ros_domain_id) as nodes:
        with rclpy_session(ros_domain_id) as (node, executor):
            # An rclpy publisher offering what no default of ours would: transient local, depth 7.
            # (Reliable: the recorder subscribes reliable, so a best-effort publisher would not
            # match it; rosbag2 adapts its subscription, we do not yet.)
            probe = node.create_publisher(Imu, "/probe", QoSProfile(
                depth=7, history=HistoryPolicy.KEEP_LAST,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL))
            nodes.start("recorder", "-p", f"path:={bag_dir / 'run.mcap'}", "-p",
                        "topics:=[/probe:sensor_msgs/msg/Imu,/gimbal/gyro,/los/psd]")
            # The real-time plant publishes gimbal/gyro (reliable, volatile, keep last 10000);
            # nothing publishes los/psd.
            nodes.start("gimbal_plant")
            if not spin_until(executor, lambda: probe.get_subscription_count() > 0, 20.0, nodes):
                raise AssertionError("the recorder never subscribed /probe")
            for i in range(20):
                msg = Imu()
                msg.header.stamp.sec = int(time.time())
                msg.angular_velocity.z = 0.01 * i
                probe.publish(msg)
                spin_for(executor, 0.02, nodes)
            spin_for(executor, 1.0, nodes)
            nodes.assert_running("while recording")
        stopped = nodes.stop_all()
    assert stopped.get("recorder") == 0, f"recorder exit {stopped}"
    from_meta, from_mcap = _recorded_profiles(bag_dir)
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts["/probe"] == 20 and counts["/gimbal/gyro"] > 1000 and counts["/los/psd"] == 0, counts
    assert from_meta == from_mcap, (from_meta, from_mcap)
    print("\nrecorded offered QoS:", {t: (p["reliability"], p["durability"], p["history"],
                                        p["depth"]) for t, p in from_meta.items()})
    probe_qos = from_meta["/probe"]
    assert (probe_qos["reliability"], probe_qos["durability"]) == ("reliable",
                                                                   "transient_local"), probe_qos
    # Discovery carries no history: rosbag2 records a discovered publisher so.
    assert (probe_qos["history"], probe_qos["depth"]) == ("unknown", 0), probe_qos
    gyro = from_meta["/gimbal/gyro"]
    assert (gyro["reliability"], gyro["durability"], gyro["history"]) == (
        "reliable", "volatile", "unknown"), gyro
    # No publisher seen: what the suite's table says its publisher offers.
    psd = from_meta["/los/psd"]
    assert (psd["reliability"], psd["durability"], psd["history"], psd["depth"]) == (
        "reliable", "volatile", "keep_last", 100), psd
