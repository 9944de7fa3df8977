"""Our MCAP output must decode in the Python ROS tooling (mcap-ros2-support, rosbags)."""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from conftest import run


def synth(eots_bin, out, seed=3):
    r = run([eots_bin, "synth", "--duration", "2", "--rate", "250", "--seed", seed,
             "--method", "random-phase", "--out", out, "--json"])
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_mcap_is_rosbag2_shaped_and_decodes_with_mcap_ros2(eots_bin, tmp_path):
    bag = tmp_path / "synth.mcap"
    report = synth(eots_bin, bag)
    assert report["samples"] == 500
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        (channel,) = summary.channels.values()
        assert channel.topic == "/imu"
        assert channel.message_encoding == "cdr"
        assert "offered_qos_profiles" in channel.metadata
        schema = summary.schemas[channel.schema_id]
        assert schema.name == "sensor_msgs/msg/Imu"
        assert schema.encoding == "ros2msg"
        assert b"MSG: std_msgs/Header" in schema.data
        rows = []
        for _, _, message, ros in reader.iter_decoded_messages():
            stamp = ros.header.stamp.sec * 10**9 + ros.header.stamp.nanosec
            assert stamp == message.log_time
            assert ros.orientation_covariance[0] == -1.0
            assert ros.header.frame_id == "base_link"
            rows.append([ros.angular_velocity.x, ros.angular_velocity.y, ros.angular_velocity.z])
    rows = np.array(rows)
    assert rows.shape == (500, 3)
    rms = np.sqrt((rows**2).mean(axis=0))
    for i, axis in enumerate(["roll", "pitch", "yaw"]):
        assert abs(rms[i] - report["axes"][axis]["rms_rad_s"]) < 1e-12


def test_mcap_decodes_with_rosbags_and_matches_csv_output(eots_bin, tmp_path):
    bag = tmp_path / "synth.mcap"
    csv = tmp_path / "synth.csv"
    synth(eots_bin, bag, seed=9)
    synth(eots_bin, csv, seed=9)
    ref = np.loadtxt(csv, delimiter=",", comments="#")
    with AnyReader([bag]) as reader:
        (conn,) = [c for c in reader.connections if c.topic == "/imu"]
        assert conn.msgtype == "sensor_msgs/msg/Imu"
        got = []
        for c, t, raw in reader.messages(connections=[conn]):
            msg = reader.deserialize(raw, c.msgtype)
            got.append([t, msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z])
    got = np.array(got)
    assert got.shape == (500, 4)
    assert np.array_equal(got[:, 0].astype(np.int64), ref[:, 0].astype(np.int64))
    # The CSV prints shortest round-trip decimals: the same doubles.
    assert np.array_equal(got[:, 1:], ref[:, 1:4])


@pytest.mark.slow
@pytest.mark.usefixtures("isolated_netns")
def test_lockstep_disturbance_batches_decode_with_mcap_ros2_and_rosbags(eots_bin, tmp_path,
                                                                          ros_domain_id):
    """The default launch's bag holds the drone's rate a control period per
    eots_msgs/msg/ImuBatch: both Python decoders read it from the schema in the bag alone, agree
    on every field of every sample, and find the stream whole (10 samples per batch, stamps
    100 us apart from 0, unit attitude quaternions); a batch is one datagram's worth (under
    1400 bytes: DDS need not fragment it on an Ethernet link)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    r = subprocess.run([str(eots_bin), "launch", "--duration", "2", "--out-dir",
                        str(tmp_path / "runs"), "--json"], env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    bag = pathlib.Path(json.loads(r.stdout)["bag"])
    topic = "/disturbance/imu_batch"

    def samples(batch):
        """(stamp ns, frame, qx, qy, qz, qw, wx, wy, wz) of each sample of a batch."""
        n = len(batch.stamp)
        assert len(batch.angular_velocity) == n and len(batch.orientation) == n
        return [(s.sec * 10**9 + s.nanosec, batch.header.frame_id, o.x, o.y, o.z, o.w,
                 w.x, w.y, w.z)
                for s, o, w in zip(batch.stamp, batch.orientation, batch.angular_velocity)]

    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id].name
                   for c in reader.get_summary().channels.values()}
        assert schemas[topic] == "eots_msgs/msg/ImuBatch", schemas
        decoded = list(reader.iter_decoded_messages(topics=[topic]))
        by_mcap = [samples(ros) for _, _, _, ros in decoded]
        largest = max(len(m.data) for _, _, m, _ in decoded)
        assert largest < 1400, f"a batch of {largest} bytes"
    with AnyReader([bag]) as reader:
        (conn,) = [c for c in reader.connections if c.topic == topic]
        by_rosbags = [samples(reader.deserialize(raw, c.msgtype))
                      for c, _, raw in reader.messages(connections=[conn])]
    assert by_mcap == by_rosbags, "the two decoders disagree"
    assert len(by_mcap) >= 2001 // 10, len(by_mcap)
    assert all(len(b) == 10 for b in by_mcap[:-1]), {len(b) for b in by_mcap}
    samples = [s for b in by_mcap for s in b]
    assert [s[0] for s in samples] == [100_000 * n for n in range(len(samples))]
    assert all(s[1] == "base_link" for s in samples)
    norms = np.array([np.linalg.norm(s[2:6]) for s in samples])
    assert np.all(np.abs(norms - 1.0) < 1e-12)
    rates = np.array([s[6:9] for s in samples])
    assert np.all(np.std(rates, axis=0) > 0), "the drone's rate moves on every axis"
    print(f"\n{len(by_mcap)} batches, {len(samples)} samples: mcap-ros2 and rosbags agree")
