//! Writers under a file-size limit (RLIMIT_FSIZE, in a child process, SIGXFSZ ignored so a
//! write fails with EFBIG): the error keeps the OS's reason, a file that holds nothing usable is
//! not left behind, and one that holds recorded chunks is never deleted.

use std::path::{Path, PathBuf};
use std::process::Command;

use eots_io::{BagWriter, BagWriterOptions, ImuMcapWriter, OfferedQos, WriteError, recover_mcap};
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::std_msgs::Header;
use eots_testkit::scratch_dir;

/// Runs case `case` of [`child_writes_under_a_file_size_limit`] in `dir` with a file-size
/// limit of `limit` bytes; returns its `ERROR` line.
fn run_limited(case: &str, dir: &Path, limit: u64) -> String {
    let mut child = Command::new(std::env::current_exe().unwrap());
    child
        .args([
            "--ignored",
            "--exact",
            "write_failures::child_writes_under_a_file_size_limit",
            "--nocapture",
        ])
        .env("EOTS_WF_CASE", case)
        .env("EOTS_WF_DIR", dir);
    // SAFETY: setrlimit and signal are async-signal-safe; nothing else runs between fork and
    // exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        child.pre_exec(move || {
            let rl = libc::rlimit {
                rlim_cur: limit,
                rlim_max: limit,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &rl) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let out = child.output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{case}: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .find_map(|l| l.find("ERROR ").map(|i| l[i + 6..].to_string()))
        .unwrap_or_else(|| panic!("{case}: no ERROR line in {stdout}"))
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn imu(i: usize) -> Imu {
    let t = i as f64 * 1e-3;
    Imu::angular_rate_only(
        Header {
            stamp: Default::default(),
            frame_id: "imu0".into(),
        },
        [t.sin(), t.cos(), t],
    )
}

/// Writes until a write fails; returns its error.
fn write_until_it_fails(bag: &mut BagWriter) -> WriteError {
    let topic = bag.add_topic::<Imu>("/imu", OfferedQos::default()).unwrap();
    for i in 0..1_000_000 {
        if let Err(err) = bag.write(topic, i as i64, i as i64, &imu(i)) {
            return err;
        }
    }
    panic!("the limit never stopped the writer");
}

#[test]
fn a_bag_that_kept_nothing_is_removed_and_says_why() {
    let dir = scratch_dir("wf_nothing");
    let error = run_limited("finish", &dir, 2_000);
    assert!(error.contains("File too large"), "{error}");
    assert!(
        error.contains("before any message reached the file"),
        "{error}"
    );
    assert_eq!(files_in(&dir), Vec::<String>::new(), "{error}");
    // Dropped after the failure, without finish: nothing recoverable is left either.
    let error = run_limited("drop", &dir, 2_000);
    assert!(error.contains("File too large"), "{error}");
    assert_eq!(files_in(&dir), Vec::<String>::new(), "{error}");
}

#[test]
fn a_dropped_bag_that_holds_chunks_stays_for_recovery() {
    let dir = scratch_dir("wf_chunks");
    let error = run_limited("drop", &dir, 400_000);
    assert!(error.contains("File too large"), "{error}");
    assert_eq!(files_in(&dir), ["bag.mcap.partial"], "{error}");
    let partial = dir.join("bag.mcap.partial");
    let r = recover_mcap(&partial, &dir.join("fixed.mcap")).unwrap();
    assert!(r.message_count > 1_000, "{} messages", r.message_count);
}

#[test]
fn an_imu_writer_that_failed_leaves_nothing() {
    let dir = scratch_dir("wf_imu");
    for limit in [0, 2_000, 400_000] {
        let error = run_limited("imu", &dir, limit);
        assert!(error.contains("File too large"), "{limit}: {error}");
        assert_eq!(files_in(&dir), Vec::<String>::new(), "{limit}: {error}");
    }
}

/// Run by the tests above in a child process under a limit; ignored on its own.
#[test]
#[ignore = "run by the file-size-limit tests"]
fn child_writes_under_a_file_size_limit() {
    let (Some(case), Some(dir)) = (
        std::env::var_os("EOTS_WF_CASE"),
        std::env::var_os("EOTS_WF_DIR"),
    ) else {
        return;
    };
    let dir = PathBuf::from(dir);
    let path = dir.join("bag.mcap");
    let error = match case.to_str() {
        Some("finish") => {
            let mut bag = BagWriter::create(&path, BagWriterOptions::default()).unwrap();
            let failed = write_until_it_fails(&mut bag);
            assert!(matches!(failed, WriteError::Failed { .. }), "{failed}");
            let err = bag.finish().expect_err("the failed bag reports it");
            assert!(matches!(err, WriteError::NothingWritten { .. }), "{err}");
            err.to_string()
        }
        Some("drop") => {
            let mut bag = BagWriter::create(&path, BagWriterOptions::default()).unwrap();
            let failed = write_until_it_fails(&mut bag);
            drop(bag);
            failed.to_string()
        }
        Some("imu") => {
            // Under the tightest limit the first chunk cannot even start.
            let mut w = match ImuMcapWriter::new(&path, "/imu", "imu0") {
                Ok(w) => w,
                Err(e) => {
                    println!("ERROR {e}");
                    return;
                }
            };
            let mut error = None;
            for i in 0..1_000_000 {
                if let Err(e) = w.write(i * 1_000_000, [0.1, 0.2, 0.3]) {
                    error = Some(e.to_string());
                    break;
                }
            }
            error.expect("the limit stops the writer")
        }
        other => panic!("unknown case {other:?}"),
    };
    assert!(!error.contains('\n'));
    println!("ERROR {error}");
}
