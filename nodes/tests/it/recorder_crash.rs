//! A recorder killed with SIGKILL (or a power cut) leaves `<path>.partial`; `recover_mcap` turns
//! every complete chunk of it into a valid bag, and a recorder stopped by SIGINT finishes its
//! file itself. Opens DDS: runs only inside tests/run's network namespace.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

fn start(exe: &str, args: &[&str], domain: &str) -> Child {
    Command::new(exe)
        .arg("--ros-args")
        .args(args)
        .env("ROS_DOMAIN_ID", domain)
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Wait until `path` exists and holds at least `bytes`, for at most 20 s.
fn wait_for_size(path: &std::path::Path, bytes: u64) {
    let until = Instant::now() + Duration::from_secs(20);
    while Instant::now() < until {
        if std::fs::metadata(path).is_ok_and(|m| m.len() >= bytes) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("{} did not reach {bytes} bytes in 20 s", path.display());
}

#[test]
fn a_killed_recording_is_recovered_and_an_interrupted_one_is_finished() {
    if !eots_testkit::dds_allowed(
        "a_killed_recording_is_recovered_and_an_interrupted_one_is_finished",
    ) {
        return;
    }
    let domain = "80";
    let dir = eots_testkit::scratch_dir("nodes_recorder_crash");
    let killed = dir.join("killed.mcap");
    let stopped = dir.join("stopped.mcap");
    // The standardized disturbance at 10 kHz on the wall clock: ~1 MiB of chunk data in a second.
    let mut source = start(env!("CARGO_BIN_EXE_disturbance_source"), &[], domain);
    let topics = "topics:=[/disturbance/imu]";
    let mut rec_killed = start(
        env!("CARGO_BIN_EXE_recorder"),
        &[
            "-p",
            &format!("path:={}", killed.display()),
            "-p",
            topics,
            "-r",
            "__node:=rec_killed",
        ],
        domain,
    );
    let mut rec_stopped = start(
        env!("CARGO_BIN_EXE_recorder"),
        &[
            "-p",
            &format!("path:={}", stopped.display()),
            "-p",
            topics,
            "-r",
            "__node:=rec_stopped",
        ],
        domain,
    );
    let partial = dir.join("killed.mcap.partial");
    wait_for_size(&partial, 3 << 20); // a few complete chunks on disk
    signal(&rec_killed, "-KILL");
    let _ = rec_killed.wait();
    signal(&rec_stopped, "-INT");
    let status = rec_stopped.wait().unwrap();
    signal(&source, "-INT");
    let _ = source.wait();

    // SIGINT: the recorder completed its file and metadata.yaml, no partial left.
    assert!(status.success());
    assert!(stopped.is_file() && !dir.join("stopped.mcap.partial").exists());
    let info = eots_io::bag_info(&stopped).unwrap();
    assert!(info.message_count > 10_000, "{info:?}");

    // SIGKILL: only the partial file; recovery gives a valid bag of its complete chunks.
    assert!(!killed.exists() && partial.is_file());
    let fixed = dir.join("recovered.mcap");
    let report = eots_io::recover_mcap(&partial, &fixed).unwrap();
    assert!(!report.input_was_complete);
    assert!(report.message_count > 10_000, "{report:?}");
    let log = eots_io::read_flight_log(&fixed, &Default::default(), &mut |_, _| {}).unwrap();
    assert_eq!(log.series.t_ns.len() as u64, report.message_count);
    assert!(
        log.series.t_ns.windows(2).all(|w| w[0] < w[1]),
        "recovered stamps in order"
    );
}
