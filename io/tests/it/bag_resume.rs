//! A writer started on a bag that already has files (a recorder restarted after a kill) goes on
//! after them: the unfinished file is saved by recovery, nothing is overwritten or truncated,
//! and metadata.yaml lists every file with the counts of all of them.

use crate::common;

use std::fs;
use std::path::{Path, PathBuf};

use common::scratch;
use eots_io::{BagWriter, BagWriterOptions, OfferedQos, SplitPolicy, earlier_files};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;

fn imu(i: u64) -> Imu {
    Imu::angular_rate_only(
        Header {
            stamp: Time::from_nanos(t_ns(i)).unwrap(),
            frame_id: format!("seq{i}"),
        },
        [i as f64, 0.0, 0.5],
    )
}

fn t_ns(i: u64) -> i64 {
    1_000_000_000 + 1_000_000 * i as i64
}

/// Writes Imu `range` into a bag at `path` with `options`, finished.
fn record(path: &Path, options: BagWriterOptions, range: std::ops::Range<u64>) -> Vec<PathBuf> {
    let mut bag = BagWriter::create(path, options).unwrap();
    let id = bag
        .add_topic::<Imu>("/imu", OfferedQos::reliable(1000))
        .unwrap();
    for i in range {
        bag.write(id, t_ns(i), t_ns(i), &imu(i)).unwrap();
    }
    bag.finish()
        .unwrap()
        .files
        .iter()
        .map(|f| f.path.clone())
        .collect()
}

fn options(dir: &Path) -> BagWriterOptions {
    BagWriterOptions {
        rosbag2_metadata_dir: Some(dir.to_path_buf()),
        chunk_size: 16 << 10,
        ..Default::default()
    }
}

/// (log time, data) of every message in `files`.
fn messages(files: &[PathBuf]) -> Vec<(u64, Vec<u8>)> {
    let mut out = Vec::new();
    for f in files {
        let bytes = fs::read(f).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            out.push((m.log_time, m.data.to_vec()));
        }
    }
    out.sort();
    out
}

fn metadata(dir: &Path) -> serde_yaml_ng::Value {
    serde_yaml_ng::from_str::<serde_yaml_ng::Value>(
        &fs::read_to_string(dir.join("metadata.yaml")).unwrap(),
    )
    .unwrap()["rosbag2_bagfile_information"]
        .clone()
}

#[test]
fn a_killed_recording_is_saved_and_the_bag_goes_on_in_a_new_file() {
    let dir = scratch("resume-killed");
    let path = dir.join("run.mcap");
    // What a SIGKILL leaves: the first writer's file, cut mid-chunk, still `.partial`.
    let first = record(&path, options(&dir), 0..5000);
    let full = fs::read(&first[0]).unwrap();
    let cut = full.len() * 2 / 3;
    fs::remove_file(&first[0]).unwrap();
    fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let partial = dir.join("run.mcap.partial");
    fs::write(&partial, &full[..cut]).unwrap();
    let in_complete_chunks = {
        let scratch_out = dir.join("probe.mcap");
        let r = eots_io::recover_mcap(&partial, &scratch_out).unwrap();
        fs::remove_file(scratch_out).unwrap();
        r.message_count
    };
    assert!(in_complete_chunks > 1000, "{in_complete_chunks}");

    let earlier = earlier_files(&path).unwrap();
    assert_eq!(earlier.files.len(), 1);
    assert_eq!(
        earlier.files[0].file.path, path,
        "saved under its final name"
    );
    assert_eq!(earlier.files[0].file.message_count, in_complete_chunks);
    assert_eq!(earlier.next_index, 1);
    assert_eq!(earlier.recovered.len(), 1);
    assert!(!partial.exists());
    let saved = messages(std::slice::from_ref(&path));

    // The restarted writer: its file is run_1.mcap, run.mcap is untouched.
    let second = record(
        &path,
        BagWriterOptions {
            earlier,
            ..options(&dir)
        },
        5000..8000,
    );
    assert_eq!(second, vec![dir.join("run_1.mcap")]);
    assert_eq!(
        messages(std::slice::from_ref(&path)),
        saved,
        "the earlier file changed"
    );
    let meta = metadata(&dir);
    assert_eq!(
        meta["relative_file_paths"],
        serde_yaml_ng::to_value(["run.mcap", "run_1.mcap"]).unwrap()
    );
    let total = in_complete_chunks + 3000;
    assert_eq!(meta["message_count"].as_u64(), Some(total));
    assert_eq!(
        meta["topics_with_message_count"][0]["message_count"].as_u64(),
        Some(total)
    );
    // The folder reads as one bag: every saved message, then the new ones.
    let all = messages(&[path.clone(), dir.join("run_1.mcap")]);
    assert_eq!(all.len() as u64, total);
    let info = eots_io::bag_info(&dir).unwrap();
    assert_eq!(info.topics[0].message_count, total);
}

#[test]
fn a_split_bag_goes_on_after_its_last_file_and_a_third_start_after_that() {
    let dir = scratch("resume-split");
    let path = dir.join("rec.mcap");
    let split = BagWriterOptions {
        split: SplitPolicy {
            max_file_bytes: None,
            max_file_duration_ns: Some(1_000_000_000),
        },
        ..options(&dir)
    };
    let first = record(&path, split.clone(), 0..2500);
    assert_eq!(first.len(), 3, "{first:?}");
    let before: Vec<Vec<u8>> = first.iter().map(|f| fs::read(f).unwrap()).collect();
    let earlier = earlier_files(&path).unwrap();
    assert_eq!(earlier.next_index, 3);
    assert!(earlier.recovered.is_empty());
    let second = record(
        &path,
        BagWriterOptions {
            earlier,
            ..split.clone()
        },
        2500..2600,
    );
    assert_eq!(second, vec![dir.join("rec_3.mcap")]);
    // Not one byte of the earlier files changed.
    for (f, b) in first.iter().zip(&before) {
        assert_eq!(&fs::read(f).unwrap(), b, "{}", f.display());
    }
    // A third writer: after rec_3 (and a fresh bag path without files starts at its own name).
    let third = earlier_files(&path).unwrap();
    assert_eq!(third.next_index, 4);
    assert_eq!(third.files.len(), 4);
    let fresh = earlier_files(&dir.join("other.mcap")).unwrap();
    assert!(fresh.files.is_empty() && fresh.next_index == 0);
    assert_eq!(metadata(&dir)["message_count"].as_u64(), Some(2600));
}

/// A file closed at its last complete chunk (a full disk) has a footer but no summary: its
/// messages are counted by reading it through.
#[test]
fn an_earlier_file_without_a_summary_is_counted_by_reading_it() {
    let dir = scratch("resume-no-summary");
    let path = dir.join("run.mcap");
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .emit_summary_records(false)
        .emit_summary_offsets(false)
        .emit_statistics(false)
        .create(std::io::BufWriter::new(fs::File::create(&path).unwrap()))
        .unwrap();
    let schema = w.add_schema("sensor_msgs/msg/Imu", "ros2msg", b"").unwrap();
    let meta = std::collections::BTreeMap::from([(
        "offered_qos_profiles".to_string(),
        OfferedQos::reliable(7).to_yaml(),
    )]);
    let ch = w.add_channel(schema, "/imu", "cdr", &meta).unwrap();
    for i in 0..300u64 {
        let data = eots_msgs::encode_cdr(&imu(i));
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: t_ns(i) as u64,
                publish_time: t_ns(i) as u64,
            },
            &data,
        )
        .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let earlier = earlier_files(&path).unwrap();
    let f = &earlier.files[0];
    assert_eq!(f.file.message_count, 300);
    assert_eq!(f.file.start_ns, Some(t_ns(0)));
    assert_eq!(f.file.end_ns, Some(t_ns(299)));
    assert_eq!(f.topics[0].name, "/imu");
    assert_eq!(f.topics[0].type_name, "sensor_msgs/msg/Imu");
    assert_eq!(f.topics[0].qos, OfferedQos::reliable(7));
    assert_eq!(earlier.next_index, 1);
}
