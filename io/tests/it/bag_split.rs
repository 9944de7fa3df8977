//! Split bags (`--max-bag-size`/`--max-bag-duration` in rosbag2's terms) and writing that
//! fails part way (a full disk, a file-size limit): every file is a complete MCAP, metadata.yaml
//! lists them in order with their counts, and a failed bag stays readable up to its last chunk.

use crate::common;

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{info, python, scratch};
use eots_io::{BagWriter, BagWriterOptions, OfferedQos, SplitPolicy, WriteError};
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::decode_cdr;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;

/// `/imu` at 1 kHz and `/beat` at 10 Hz from t = 1 s; the Imu payload carries its index, so
/// loss and order are checked message by message.
fn imu(i: u64) -> Imu {
    let t_ns = t_ns(i);
    Imu::angular_rate_only(
        Header {
            stamp: Time::from_nanos(t_ns).unwrap(),
            frame_id: format!("seq{i}"),
        },
        [i as f64, (i as f64).sin(), 0.5],
    )
}

fn t_ns(i: u64) -> i64 {
    1_000_000_000 + 1_000_000 * i as i64
}

/// Writes `n` Imu and n/100 heartbeats through `bag`, stopping at the first error.
fn write_until(bag: &mut BagWriter, n: u64) -> Result<(), WriteError> {
    let imu_id = bag.add_topic::<Imu>("/imu", OfferedQos::reliable(1000))?;
    let beat = bag.add_topic::<Header>("/beat", OfferedQos::default())?;
    for i in 0..n {
        bag.write(imu_id, t_ns(i), t_ns(i), &imu(i))?;
        if i % 100 == 0 {
            let h = Header {
                stamp: Time::from_nanos(t_ns(i)).unwrap(),
                frame_id: "beat".into(),
            };
            bag.write(beat, t_ns(i), t_ns(i), &h)?;
        }
    }
    Ok(())
}

/// Every message of every MCAP file, in file then log-time order: (topic, sequence, data).
fn messages_of(files: &[PathBuf]) -> Vec<(String, u32, Vec<u8>)> {
    let mut all = Vec::new();
    for file in files {
        let bytes = fs::read(file).unwrap();
        let mut in_file: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap_or_else(|e| panic!("{}: {e}", file.display()));
                (
                    m.log_time,
                    m.channel.topic.clone(),
                    m.sequence,
                    m.data.to_vec(),
                )
            })
            .collect();
        in_file.sort_by_key(|m| m.0);
        all.extend(in_file.into_iter().map(|(_, t, s, d)| (t, s, d)));
    }
    all
}

/// The storage files of a finished bag, in order.
fn file_paths(summary: &eots_io::BagSummary) -> Vec<PathBuf> {
    summary.files.iter().map(|f| f.path.clone()).collect()
}

/// The Imu indices found, in order.
fn imu_indices(messages: &[(String, u32, Vec<u8>)]) -> Vec<u64> {
    messages
        .iter()
        .filter(|m| m.0 == "/imu")
        .map(|m| {
            let imu: Imu = decode_cdr(&m.2).unwrap();
            imu.angular_velocity.x as u64
        })
        .collect()
}

#[derive(Debug, serde::Deserialize)]
struct Meta {
    rosbag2_bagfile_information: Info,
}
#[derive(Debug, serde::Deserialize)]
struct Info {
    message_count: u64,
    relative_file_paths: Vec<String>,
    files: Vec<FileMeta>,
    topics_with_message_count: Vec<TopicCount>,
}
#[derive(Debug, serde::Deserialize)]
struct FileMeta {
    path: String,
    message_count: u64,
    starting_time: Nanos,
    duration: Nanos2,
}
#[derive(Debug, serde::Deserialize)]
struct Nanos {
    nanoseconds_since_epoch: i64,
}
#[derive(Debug, serde::Deserialize)]
struct Nanos2 {
    nanoseconds: i64,
}
#[derive(Debug, serde::Deserialize)]
struct TopicCount {
    topic_metadata: TopicName,
    message_count: u64,
}
#[derive(Debug, serde::Deserialize)]
struct TopicName {
    name: String,
}

fn metadata(dir: &Path) -> Info {
    let text = fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    serde_yaml_ng::from_str::<Meta>(&text)
        .unwrap()
        .rosbag2_bagfile_information
}

fn split_options(dir: &Path, split: SplitPolicy) -> BagWriterOptions {
    BagWriterOptions {
        chunk_size: 32 * 1024,
        rosbag2_metadata_dir: Some(dir.to_path_buf()),
        split,
        ..Default::default()
    }
}

#[test]
fn duration_split_makes_numbered_complete_files_listed_in_order() {
    let dir = scratch("split-duration");
    let split = SplitPolicy {
        max_file_duration_ns: Some(2_000_000_000),
        ..Default::default()
    };
    let mut bag = BagWriter::create(&dir.join("run.mcap"), split_options(&dir, split)).unwrap();
    write_until(&mut bag, 10_000).unwrap();
    let summary = bag.finish().unwrap();

    let names: Vec<String> = summary
        .files
        .iter()
        .map(|f| f.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "run_0.mcap",
            "run_1.mcap",
            "run_2.mcap",
            "run_3.mcap",
            "run_4.mcap"
        ]
    );
    assert!(!dir.join("run.mcap").exists());
    assert_eq!(summary.path, dir.join("run_0.mcap"));
    assert_eq!(summary.message_count, 10_100);
    for file in &summary.files {
        // 2 s of 1 kHz, plus 20 heartbeats: each file starts with the message that is due.
        assert_eq!(file.message_count, 2_020, "{}", file.path.display());
        let span = file.end_ns.unwrap() - file.start_ns.unwrap();
        assert!(span < 2_000_000_000, "{}: {span} ns", file.path.display());
        let bytes = fs::read(&file.path).unwrap();
        assert_eq!(file.bytes, bytes.len() as u64);
        let s = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("complete file has a summary");
        let topics: Vec<_> = s.channels.values().map(|c| c.topic.as_str()).collect();
        assert_eq!(
            topics.len(),
            2,
            "every file declares every topic: {topics:?}"
        );
    }

    let meta = metadata(&dir);
    assert_eq!(meta.relative_file_paths, names);
    assert_eq!(meta.message_count, 10_100);
    let per_file: Vec<u64> = meta.files.iter().map(|f| f.message_count).collect();
    assert_eq!(per_file, [2_020; 5]);
    for (i, f) in meta.files.iter().enumerate() {
        assert_eq!(f.path, names[i]);
        assert_eq!(
            f.starting_time.nanoseconds_since_epoch,
            t_ns(2_000 * i as u64)
        );
        assert_eq!(f.duration.nanoseconds, t_ns(1_999) - t_ns(0));
    }
    let counts: BTreeMap<String, u64> = meta
        .topics_with_message_count
        .iter()
        .map(|t| (t.topic_metadata.name.clone(), t.message_count))
        .collect();
    assert_eq!(
        counts,
        BTreeMap::from([("/beat".into(), 100), ("/imu".into(), 10_000)])
    );

    // Nothing lost, nothing repeated, sequence numbers running on across files.
    let messages = messages_of(&file_paths(&summary));
    assert_eq!(imu_indices(&messages), (0..10_000).collect::<Vec<_>>());
    let imu_seq: Vec<u32> = messages
        .iter()
        .filter(|m| m.0 == "/imu")
        .map(|m| m.1)
        .collect();
    assert_eq!(imu_seq, (0..10_000).collect::<Vec<u32>>());

    // Our reader takes the directory as one bag.
    let bag_info = info(&dir).unwrap();
    assert_eq!(bag_info.files.len(), 5);
    assert_eq!(bag_info.message_count, 10_100);
}

#[test]
fn size_split_keeps_files_near_the_limit() {
    let dir = scratch("split-size");
    let max = 100 * 1024;
    let split = SplitPolicy {
        max_file_bytes: Some(max),
        ..Default::default()
    };
    let mut bag = BagWriter::create(&dir.join("b.mcap"), split_options(&dir, split)).unwrap();
    write_until(&mut bag, 20_000).unwrap();
    let summary = bag.finish().unwrap();
    assert!(summary.files.len() >= 3, "{} files", summary.files.len());
    let last = summary.files.len() - 1;
    for (i, file) in summary.files.iter().enumerate() {
        let bytes = fs::metadata(&file.path).unwrap().len();
        // At most one compressed 32 KiB chunk, index and summary past the limit.
        assert!(
            bytes < max + 40 * 1024,
            "{}: {bytes} bytes",
            file.path.display()
        );
        if i < last {
            assert!(
                bytes >= max,
                "{}: split early at {bytes}",
                file.path.display()
            );
        }
    }
    let meta = metadata(&dir);
    assert_eq!(
        meta.files.iter().map(|f| f.message_count).sum::<u64>(),
        20_200
    );
    let messages = messages_of(&file_paths(&summary));
    assert_eq!(imu_indices(&messages), (0..20_000).collect::<Vec<_>>());
}

#[test]
fn python_readers_take_a_split_bag_as_one() {
    let Some(python) = python() else {
        eots_testkit::skipped(
            "python_readers_take_a_split_bag_as_one",
            "no Python with rosbags (set EOTS_PYTHON)",
        );
        return;
    };
    let dir = scratch("split-python");
    let split = SplitPolicy {
        max_file_duration_ns: Some(1_000_000_000),
        ..Default::default()
    };
    let mut bag = BagWriter::create(&dir.join("p.mcap"), split_options(&dir, split)).unwrap();
    write_until(&mut bag, 3_500).unwrap();
    bag.finish().unwrap();
    let script = r#"
import sys
from pathlib import Path
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
ts = get_typestore(Stores.ROS2_JAZZY)
with Reader(Path(sys.argv[1])) as r:
    xs = [ts.deserialize_cdr(raw, c.msgtype).angular_velocity.x
          for c, t, raw in r.messages() if c.topic == '/imu']
    print(r.message_count, len(xs), xs == [float(i) for i in range(3500)])
"#;
    let out = Command::new(&python)
        .arg("-c")
        .arg(script)
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.trim(), "3535 3500 True");
}

/// Name of the child test that writes under a limit (see below).
const LIMITED_CHILD: &str = "bag_split::child_writes_until_the_disk_is_full";

/// Runs [`LIMITED_CHILD`] with `command` (this test binary re-run on that one test), writing
/// into `dir` as the child sees it, and returns its `ERROR ...` line.
fn run_limited_child(mut command: Command, dir: &Path, split: bool) -> String {
    command
        .env("EOTS_LIMITED_DIR", dir)
        .env("EOTS_LIMITED_SPLIT", if split { "1" } else { "0" });
    let out = command.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("ERROR "))
        .unwrap_or_else(|| panic!("child printed no error: {stdout}"))
        .to_string()
}

fn child_args() -> [&'static str; 4] {
    [LIMITED_CHILD, "--exact", "--nocapture", "--include-ignored"]
}

/// Checks a bag whose writing failed: every file on disk readable, none left `.partial`, the
/// messages the first ones in order, and metadata.yaml and the error agreeing with them.
fn check_stopped_bag(dir: &Path, error: &str) {
    assert!(
        error.contains("writing failed") && error.contains("is readable"),
        "{error}"
    );
    let kept: u64 = error
        .split("is readable: ")
        .nth(1)
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no kept count in {error}"));
    let mut files: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort_by_key(|p| {
        let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
        stem.rsplit('_')
            .next()
            .and_then(|n| n.parse::<u32>().ok())
            .unwrap_or(0)
    });
    assert!(!files.is_empty());
    for entry in fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".partial"), "left behind: {name}");
    }
    let messages = messages_of(&files);
    let imu = imu_indices(&messages);
    assert!(imu.len() > 1_000, "{} Imu kept", imu.len());
    assert_eq!(imu, (0..imu.len() as u64).collect::<Vec<_>>());
    let last = files.last().unwrap();
    assert_eq!(
        messages_of(std::slice::from_ref(last)).len() as u64,
        kept,
        "{error}"
    );

    // Even on a full disk, metadata.yaml is brought up to date (in place, in its reserve).
    assert!(!error.contains("metadata.yaml not updated"), "{error}");
    let meta = metadata(dir);
    let listed: Vec<PathBuf> = meta
        .relative_file_paths
        .iter()
        .map(|p| dir.join(p))
        .collect();
    assert_eq!(listed, files, "{error}");
    assert_eq!(messages.len() as u64, meta.message_count);
    assert_eq!(info(dir).unwrap().message_count, meta.message_count);
    if let Some(python) = python() {
        let script = "import sys\nfrom pathlib import Path\nfrom rosbags.rosbag2 import Reader\nwith Reader(Path(sys.argv[1])) as r:\n    print(sum(1 for _ in r.messages()))\n";
        let out = Command::new(&python)
            .arg("-c")
            .arg(script)
            .arg(dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout).trim(),
            meta.message_count.to_string()
        );
    }
}

/// A file-size limit (RLIMIT_FSIZE, what `ulimit -f` sets) makes a write fail with EFBIG:
/// the bag is closed at its last complete chunk, readable by every reader, and the error says
/// how many messages it kept. The limit applies to a child process only.
#[test]
fn file_size_limit_leaves_a_readable_bag_up_to_its_last_chunk() {
    let dir = scratch("limited-fsize");
    let mut child = Command::new(std::env::current_exe().unwrap());
    child.args(child_args());
    // SAFETY: setrlimit and signal are async-signal-safe; nothing else runs between fork and
    // exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        child.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 300 * 1024,
                rlim_max: 300 * 1024,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN); // EFBIG instead of death
            Ok(())
        });
    }
    let error = run_limited_child(child, &dir, false);
    eprintln!("file-size limit: {error}");
    assert!(error.contains("File too large"), "{error}");
    check_stopped_bag(&dir, &error);
}

/// A full disk (a 512 KiB tmpfs in a private mount namespace) under a split bag: the files
/// before are complete, the last is closed at its last chunk, metadata.yaml says what is there.
#[test]
fn full_disk_under_a_split_bag_keeps_every_file_readable() {
    let dir = scratch("limited-tmpfs");
    fs::create_dir_all(dir.join("disk")).unwrap();
    fs::create_dir_all(dir.join("out")).unwrap();
    let probe = Command::new("unshare").args(["-rm", "true"]).output();
    if !probe.is_ok_and(|o| o.status.success()) {
        eots_testkit::skipped(
            "full_disk_under_a_split_bag_keeps_every_file_readable",
            "`unshare -rm` (user and mount namespaces) is not available here",
        );
        return;
    }
    // The tmpfs exists only inside the namespace: the child copies what it wrote to out/.
    let mut child = Command::new("unshare");
    child
        .args(["-rm", "sh", "-c"])
        .arg(
            "mount -t tmpfs -o size=512k tmpfs \"$1/disk\" || exit 97; shift; \
             \"$@\"; rc=$?; cp -a \"$EOTS_LIMITED_DIR/.\" \"$EOTS_LIMITED_OUT/\"; exit $rc",
        )
        .arg("sh")
        .arg(&dir)
        .arg(std::env::current_exe().unwrap())
        .args(child_args())
        .env("EOTS_LIMITED_OUT", dir.join("out"));
    let error = run_limited_child(child, &dir.join("disk"), true);
    eprintln!("full disk: {error}");
    let out = dir.join("out");
    assert!(
        error.contains("No space left on device") && !error.contains("cannot write"),
        "a full disk, not another failure: {error}"
    );
    // metadata.yaml names files relative to the bag, so the copy is the same bag.
    check_stopped_bag(&out, &error);
    assert!(
        fs::read_dir(&out).unwrap().count() > 3,
        "several files before the disk filled"
    );
}

/// Run by the two tests above in a child process under a limit; ignored on its own.
#[test]
#[ignore = "run by the file-size-limit and full-disk tests"]
fn child_writes_until_the_disk_is_full() {
    let Some(dir) = std::env::var_os("EOTS_LIMITED_DIR") else {
        return;
    };
    let dir = PathBuf::from(dir);
    let split = std::env::var("EOTS_LIMITED_SPLIT").as_deref() == Ok("1");
    let policy = SplitPolicy {
        max_file_duration_ns: split.then_some(1_000_000_000),
        ..Default::default()
    };
    let mut bag = BagWriter::create(&dir.join("full.mcap"), split_options(&dir, policy)).unwrap();
    let err = write_until(&mut bag, 1_000_000).expect_err("the limit stops a 1M-message bag");
    assert!(matches!(err, WriteError::Failed { .. }), "{err}");
    // Later writes are refused the same way.
    let again = bag
        .add_topic::<Imu>("/late", OfferedQos::default())
        .unwrap_err();
    assert!(matches!(again, WriteError::Failed { .. }), "{again}");
    let err = bag.finish().expect_err("a failed bag reports it");
    assert!(matches!(err, WriteError::StoppedEarly { .. }), "{err}");
    let text = err.to_string();
    assert!(!text.contains('\n'));
    println!("ERROR {text}");
}
