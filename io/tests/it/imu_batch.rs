//! A topic of `eots_msgs/msg/ImuBatch` (the suite's lockstep disturbance, a control period per
//! message) reads as the IMU stream it carries: every sample in order with its own stamp and
//! rate, its receive time the batch's moved by the sample's place in it, and, kept, each
//! sample's message as the `sensor_msgs/msg/Imu` it stands for (what a replay publishes); a
//! malformed batch is refused.

use crate::common;

use common::scratch;
use eots_io::{BagWriter, BagWriterOptions, OfferedQos, ReadOptions, StampSource, read_flight_log};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::ImuBatch;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_msgs::{decode_cdr, encode_cdr};

/// Sample `n` of a 10 kHz stream, stamped from 1 s.
fn sample(n: u64) -> Imu {
    let stamp_ns = 1_000_000_000 + 100_000 * n as i64;
    let header = Header {
        stamp: Time::from_nanos(stamp_ns).unwrap(),
        frame_id: "base_link".into(),
    };
    Imu::attitude_and_rate(header, [0.0, 0.0, 0.0, 1.0], [n as f64, -(n as f64), 0.25])
}

#[test]
fn an_imu_batch_topic_reads_as_its_samples() {
    let path = scratch("imu_batch").join("batches.mcap");
    let mut bag = BagWriter::create(&path, BagWriterOptions::default()).unwrap();
    let id = bag
        .add_topic::<ImuBatch>("/disturbance/imu_batch", OfferedQos::reliable(1000))
        .unwrap();
    // 25 samples in batches of 10, 10 and 5, each received 3 ms after its first stamp.
    for first in [0u64, 10, 20] {
        let mut batch = ImuBatch::default();
        for n in first..(first + 10).min(25) {
            assert!(batch.push(&sample(n)));
        }
        let log_ns = batch.stamp[0].to_nanos() + 3_000_000;
        bag.write(id, log_ns, log_ns, &batch).unwrap();
    }
    bag.finish().unwrap();
    // A batch whose arrays disagree is refused with its position, not read as a stream.
    let bad_path = path.with_file_name("bad.mcap");
    let mut bad = BagWriter::create(&bad_path, BagWriterOptions::default()).unwrap();
    let bad_id = bad
        .add_topic::<ImuBatch>("/disturbance/imu_batch", OfferedQos::reliable(1000))
        .unwrap();
    let mut batch = ImuBatch::default();
    assert!(batch.push(&sample(0)) && batch.push(&sample(1)));
    batch.angular_velocity.pop();
    bad.write(bad_id, 1, 1, &batch).unwrap();
    bad.finish().unwrap();
    let err = read_flight_log(&bad_path, &ReadOptions::default(), &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("arrays differ in length"), "{err}");

    let read = |stamp: StampSource| {
        let opts = ReadOptions {
            topic: Some("/disturbance/imu_batch".into()),
            stamp,
            keep_messages: true,
            ..Default::default()
        };
        read_flight_log(&path, &opts, &mut |_, _| {}).unwrap()
    };
    let by_header = read(StampSource::Header);
    let want: Vec<Imu> = (0..25).map(sample).collect();
    assert_eq!(by_header.series.t_ns.len(), 25);
    for (i, imu) in want.iter().enumerate() {
        assert_eq!(by_header.series.t_ns[i], imu.header.stamp.to_nanos());
        let v = &imu.angular_velocity;
        let got = [0, 1, 2].map(|a| by_header.series.rate_rad_s[a][i]);
        assert_eq!(got, [v.x, v.y, v.z], "sample {i}");
        assert_eq!(
            by_header.messages[i],
            encode_cdr(imu),
            "sample {i}'s message"
        );
        assert_eq!(decode_cdr::<Imu>(&by_header.messages[i]).unwrap(), *imu);
    }
    let by_log = read(StampSource::Log);
    let want_log: Vec<i64> = want
        .iter()
        .map(|s| s.header.stamp.to_nanos() + 3_000_000)
        .collect();
    assert_eq!(by_log.series.t_ns, want_log);
}
