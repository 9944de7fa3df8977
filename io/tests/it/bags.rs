//! `bag_info` on real rosbag2 files, split bags, and metadata.yaml in all its versions.

use crate::common;

use std::fs;

use common::{
    assert_bit_identical, info, info_error, metadata_yaml, read, read_default, read_error, scratch,
    test_series, with_topic, write_simple_mcap,
};
use eots_io::{ImuMcapWriter, InputFormat};
use eots_testkit::{shared_data, shared_file};

#[test]
fn every_rosbag2_written_mcap_is_listed_except_the_wrong_serialization_one() {
    let Some(data) =
        shared_data("every_rosbag2_written_mcap_is_listed_except_the_wrong_serialization_one")
    else {
        return;
    };
    let mut names: Vec<_> = fs::read_dir(data.join("rosbag2-mcap"))
        .expect("rosbag2-mcap folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    names.sort();
    assert_eq!(names.len(), 7);
    for path in names {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.contains("wrong_rmw_test") {
            let err = info_error(&path);
            assert!(err.contains("serialization format 'wrong_format'"), "{err}");
            let err = read_error(&path, &Default::default());
            assert!(err.contains("wrong_format"), "{err}");
            continue;
        }
        let info = info(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(info.format, InputFormat::Mcap);
        assert_eq!(info.files.len(), 1);
        assert_eq!(info.files[0], path);
        let sum: u64 = info.topics.iter().map(|t| t.message_count).sum();
        assert_eq!(sum, info.message_count, "{name}");
        assert!(info.message_count > 0, "{name}");
        assert!(info.start_ns <= info.end_ns);
        assert!(info.topics.iter().all(|t| t.serialization_format == "cdr"));
    }
}

#[test]
fn talker_bag_counts_match_ros2_bag_info() {
    let Some(path) = shared_file(
        "talker_bag_counts_match_ros2_bag_info",
        "rosbag2-mcap/rosbag2_py_test_resources_mcap_talker_talker.mcap",
    ) else {
        return;
    };
    let info = info(&path).expect("talker");
    let counts: Vec<(&str, &str, u64)> = info
        .topics
        .iter()
        .map(|t| (t.name.as_str(), t.type_name.as_str(), t.message_count))
        .collect();
    // As in the bag's own metadata.yaml (a channel without messages is still listed).
    assert_eq!(
        counts,
        [
            ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", 0),
            ("/rosout", "rcl_interfaces/msg/Log", 10),
            ("/topic", "std_msgs/msg/String", 10),
        ]
    );
    assert_eq!(info.start_ns, Some(1_585_866_235_112_411_371));
    assert_eq!(info.end_ns, Some(1_585_866_239_643_508_139));
}

#[test]
fn split_bag_parts_each_read_and_join_in_order() {
    let Some(data) = shared_data("split_bag_parts_each_read_and_join_in_order") else {
        return;
    };
    let dir = scratch("split-chatter");
    let mut files = Vec::new();
    let mut last_end = None;
    for (i, expected) in [1324_u64, 1324, 529].into_iter().enumerate() {
        let name = format!(
            "rosbag2_py_test_resources_mcap_reindex_test_bags_multiple_files_multiple_files_{i}.mcap"
        );
        let part = data.join("rosbag2-mcap").join(&name);
        let info = info(&part).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(info.message_count, expected);
        assert_eq!(info.topics[0].name, "/chatter");
        if let Some(end) = last_end {
            assert!(info.start_ns > Some(end), "parts are in time order");
        }
        last_end = info.end_ns;
        fs::copy(&part, dir.join(&name)).expect("copy part");
        files.push(name);
    }
    let listed: Vec<&str> = files.iter().map(String::as_str).collect();
    fs::write(
        dir.join("metadata.yaml"),
        metadata_yaml(5, "mcap", &listed, false),
    )
    .unwrap();
    let joined = info(&dir).expect("split bag");
    assert_eq!(joined.format, InputFormat::Rosbag2Dir);
    assert_eq!(joined.files.len(), 3);
    assert_eq!(joined.message_count, 1324 + 1324 + 529);
    assert_eq!(joined.topics.len(), 1);
    assert_eq!(joined.topics[0].message_count, 3177);
    let err = read_error(&dir, &Default::default());
    assert!(err.contains("/chatter (std_msgs/msg/String)"), "{err}");
}

#[test]
fn split_imu_bag_reads_as_one_series_in_file_order() {
    let dir = scratch("split-imu");
    let whole = test_series(3000, 2_000_000_000);
    let mut names = Vec::new();
    for (part, range) in [(0, 0..1200), (1, 1200..2400), (2, 2400..3000)] {
        let name = format!("split_{part}.mcap");
        let mut writer = ImuMcapWriter::new(&dir.join(&name), "/imu", "base_link").unwrap();
        for i in range {
            let xyz = [0, 1, 2].map(|a| whole.rate_rad_s[a][i]);
            writer.write(whole.t_ns[i], xyz).unwrap();
        }
        writer.finish().unwrap();
        names.push(name);
    }
    let listed: Vec<&str> = names.iter().map(String::as_str).collect();
    fs::write(
        dir.join("metadata.yaml"),
        metadata_yaml(9, "mcap", &listed, true),
    )
    .unwrap();
    let log = read_default(&dir).expect("split bag");
    assert_eq!(log.source, "/imu");
    assert_bit_identical(&log.series, &whole, "split bag");
    let info = info(&dir).expect("info");
    assert_eq!(info.message_count, 3000);
    assert_eq!(info.start_ns, Some(whole.t_ns[0]));
    assert_eq!(info.end_ns, Some(whole.t_ns[2999]));
}

#[test]
fn metadata_yaml_versions_2_to_9_all_parse() {
    let dir = scratch("metadata-versions");
    write_simple_mcap(&dir.join("bag_0.mcap"), 50, true);
    for version in 2..=9 {
        for qos_as_list in [false, true] {
            // Versions below 4 listed files with the bag folder's name in front.
            let listed = if version < 4 {
                "metadata-versions/bag_0.mcap"
            } else {
                "bag_0.mcap"
            };
            fs::write(
                dir.join("metadata.yaml"),
                metadata_yaml(version, "mcap", &[listed], qos_as_list),
            )
            .unwrap();
            let log = read_default(&dir)
                .unwrap_or_else(|e| panic!("version {version}, qos list {qos_as_list}: {e}"));
            assert_eq!(log.series.len(), 50);
        }
    }
    // Only what we need is required: a minimal metadata.yaml is enough.
    fs::write(
        dir.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  relative_file_paths: [bag_0.mcap]\n",
    )
    .unwrap();
    assert_eq!(read_default(&dir).expect("minimal").series.len(), 50);
}

#[test]
fn real_bag_directories_are_listed() {
    let Some(data) = shared_data("real_bag_directories_are_listed") else {
        return;
    };
    for (rel, count, imu) in [
        ("euroc-v1-01-easy-rosbag2-mcap", 29_120, 29_120),
        ("euroc-v1-01-easy-rosbag2-sqlite3", 29_120, 29_120),
        ("rosbag2-db3-imu", 4_695, 1_565),
        ("rosbags-testbag/test_bag_mcap", 188, 2),
        ("rosbags-testbag/test_bag_sqlite3", 188, 2),
    ] {
        let info = info(&data.join(rel)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(info.format, InputFormat::Rosbag2Dir, "{rel}");
        assert_eq!(info.message_count, count, "{rel}");
        let imu_count: u64 = info
            .topics
            .iter()
            .filter(|t| t.type_name == "sensor_msgs/msg/Imu")
            .map(|t| t.message_count)
            .sum();
        assert_eq!(imu_count, imu, "{rel}");
        assert!(
            info.topics.windows(2).all(|w| w[0].name < w[1].name),
            "sorted"
        );
    }
    let json = serialized(&info(&data.join("rosbag2-db3-imu")).unwrap());
    assert!(json.contains("rosbag2_dir"), "{json}");
}

/// BagInfo is Serialize; check it through serde_yaml_ng (already a dependency).
fn serialized(info: &eots_io::BagInfo) -> String {
    serde_yaml_ng::to_string(info).expect("BagInfo serializes")
}

#[test]
fn a_second_imu_topic_is_chosen_by_name() {
    let dir = scratch("two-imu-topics");
    let a = test_series(100, 1_000_000_000);
    let b = test_series(80, 3_000_000_000);
    for (name, topic, series) in [("a.mcap", "/imu", &a), ("b.mcap", "/imu2", &b)] {
        let mut w = ImuMcapWriter::new(&dir.join(name), topic, "imu").unwrap();
        for i in 0..series.len() {
            w.write(series.t_ns[i], [0, 1, 2].map(|k| series.rate_rad_s[k][i]))
                .unwrap();
        }
        w.finish().unwrap();
    }
    fs::write(
        dir.join("metadata.yaml"),
        metadata_yaml(9, "mcap", &["a.mcap", "b.mcap"], true),
    )
    .unwrap();
    let err = read_error(&dir, &Default::default());
    assert!(
        err.contains("several sensor_msgs/msg/Imu topics (/imu, /imu2)"),
        "{err}"
    );
    let log = read(&dir, &with_topic("/imu2")).expect("chosen topic");
    assert_eq!(log.source, "/imu2");
    assert_bit_identical(&log.series, &b, "/imu2");
}
