//! `recover_mcap`: an MCAP cut short anywhere (SIGKILL, power loss) gives back every complete
//! chunk as a valid file; a complete one comes back whole.

mod common;

use eots_io::{BagWriter, BagWriterOptions, ImuMcapWriter, OfferedQos, RecoverError, recover_mcap};
use eots_msgs::std_msgs::Header;
use eots_testkit::scratch_dir;

fn bag(path: &std::path::Path, n: usize) {
    let mut w = ImuMcapWriter::new(path, "/imu", "imu0").unwrap();
    for i in 0..n {
        w.write(i as i64 * 1_000_000, [i as f64, 0.5, -1.0])
            .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_complete_file_comes_back_whole() {
    let dir = scratch_dir("recover_complete");
    let (input, output) = (dir.join("a.mcap"), dir.join("b.mcap"));
    bag(&input, 50_000);
    let r = recover_mcap(&input, &output).unwrap();
    assert!(r.input_was_complete);
    assert_eq!(r.stopped_because, None);
    assert_eq!(r.message_count, 50_000);
    let a = common::read_default(&input).unwrap().series;
    let b = common::read_default(&output).unwrap().series;
    common::assert_bit_identical(&a, &b, "recovered");
}

#[test]
fn a_file_cut_anywhere_gives_back_its_complete_chunks() {
    let dir = scratch_dir("recover_cut");
    let input = dir.join("full.mcap");
    bag(&input, 50_000); // several 1 MiB chunks
    let bytes = std::fs::read(&input).unwrap();
    let original = common::read_default(&input).unwrap().series;
    let mut last = 0;
    for percent in [5, 30, 55, 80, 99] {
        let cut = dir.join(format!("cut{percent}.mcap.partial"));
        std::fs::write(&cut, &bytes[..bytes.len() * percent / 100]).unwrap();
        let fixed = dir.join(format!("fixed{percent}.mcap"));
        let r = recover_mcap(&cut, &fixed).unwrap();
        assert!(!r.input_was_complete);
        assert!(r.stopped_because.is_some());
        assert!(
            r.message_count >= last,
            "{percent} %: fewer messages than a shorter cut"
        );
        last = r.message_count;
        // A valid file holding exactly the first messages of the original.
        let got = common::read_default(&fixed).unwrap().series;
        assert_eq!(got.t_ns.len() as u64, r.message_count);
        assert_eq!(got.t_ns[..], original.t_ns[..got.t_ns.len()]);
        assert_eq!(
            got.rate_rad_s[0][..],
            original.rate_rad_s[0][..got.t_ns.len()]
        );
    }
    assert!(
        last > 40_000,
        "99 % of the file should keep most messages, kept {last}"
    );
}

#[test]
fn several_topics_and_their_qos_survive() {
    let dir = scratch_dir("recover_topics");
    let input = dir.join("multi.mcap");
    let mut w = BagWriter::create(&input, BagWriterOptions::default()).unwrap();
    let a = w
        .add_topic::<Header>("/a", OfferedQos::reliable(7).transient_local())
        .unwrap();
    let b = w
        .add_topic::<Header>("/b", OfferedQos::SENSOR_DATA)
        .unwrap();
    for i in 0..1000 {
        let h = Header {
            stamp: Default::default(),
            frame_id: format!("f{i}"),
        };
        w.write(a, i, i, &h).unwrap();
        w.write(b, i, i, &h).unwrap();
    }
    w.finish().unwrap();
    let output = dir.join("out.mcap");
    let r = recover_mcap(&input, &output).unwrap();
    assert_eq!(r.messages.get("/a"), Some(&1000));
    assert_eq!(r.messages.get("/b"), Some(&1000));
    let original = std::fs::read(&input).unwrap();
    let copy = std::fs::read(&output).unwrap();
    // Same records (schemas, channels with QoS metadata, messages) in the same layout.
    assert_eq!(original, copy);
}

#[test]
fn what_is_not_an_mcap_is_refused_in_one_line() {
    let dir = scratch_dir("recover_bad");
    let out = dir.join("out.mcap");
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap at all").unwrap();
    let e = recover_mcap(&garbage, &out).unwrap_err();
    assert!(matches!(e, RecoverError::NotMcap { .. }), "{e}");
    let only_magic = dir.join("magic.mcap");
    std::fs::write(&only_magic, mcap::MAGIC).unwrap();
    let e = recover_mcap(&only_magic, &out).unwrap_err().to_string();
    assert!(
        e.contains("nothing recoverable") && !e.contains('\n'),
        "{e}"
    );
    let e = recover_mcap(&dir.join("missing.mcap"), &out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no such file"), "{e}");
    assert!(!out.exists() && !dir.join("out.mcap.partial").exists());
}
