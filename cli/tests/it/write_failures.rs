//! A write that fails (a full disk, a file-size limit) ends in one line that keeps the OS's
//! reason, and leaves no empty or half-written output behind: `eots synth`, `eots bag recover`
//! and `eots standardize --out` under a file-size limit (RLIMIT_FSIZE, what `ulimit -f` sets,
//! in the child process only; SIGXFSZ ignored so the write fails with EFBIG instead).

use crate::common;

use std::path::Path;
use std::process::{Command, Output};

use common::write_csv;
use eots_io::ImuMcapWriter;
use eots_testkit::scratch_dir;

/// `eots args` with a file-size limit of `limit_bytes`. Its stdout and stderr are pipes, which
/// the limit does not touch.
fn eots_limited(args: &[&std::ffi::OsStr], limit_bytes: u64) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_eots"));
    child.args(args);
    // SAFETY: setrlimit and signal are async-signal-safe; nothing else runs between fork and
    // exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        child.pre_exec(move || {
            let limit = libc::rlimit {
                rlim_cur: limit_bytes,
                rlim_max: limit_bytes,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    child.output().expect("run eots")
}

/// Names of the files in `dir` that start with `stem`.
fn left_behind(dir: &Path, stem: &str) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(stem))
        .collect();
    names.sort();
    names
}

/// Exit 2, one line naming `file` with the OS's reason.
fn assert_failed_for_the_limit(out: &Output, file: &str) -> String {
    common::assert_one_error_line(out, "eots: error: ", &[file, "File too large"])
}

fn imu_bag(path: &Path, n: usize) {
    let mut w = ImuMcapWriter::new(path, "/imu", "imu0").unwrap();
    for i in 0..n {
        let t = i as f64 * 2.5e-3;
        w.write(
            1_000_000_000 + i as i64 * 2_500_000,
            [t.sin(), t.cos(), 0.1],
        )
        .unwrap();
    }
    w.finish().unwrap();
}

/// Limits: nothing at all, less than the file header and first chunk, and one chunk's worth
/// (a zstd chunk of these Imu messages is about 60 KiB) but less than the whole file.
const LIMITS: [u64; 3] = [0, 2_000, 150_000];

#[test]
fn synth_that_cannot_write_leaves_no_file() {
    let dir = scratch_dir("write_fail_synth");
    for limit in LIMITS {
        for ext in ["mcap", "csv"] {
            let stem = format!("synth_{limit}");
            let out = dir.join(format!("{stem}.{ext}"));
            let run = eots_limited(
                &[
                    "synth".as_ref(),
                    "--duration".as_ref(),
                    "60".as_ref(),
                    "--rate".as_ref(),
                    "400".as_ref(),
                    "--seed".as_ref(),
                    "1".as_ref(),
                    "--out".as_ref(),
                    out.as_os_str(),
                ],
                limit,
            );
            let line = assert_failed_for_the_limit(&run, &format!("{stem}.{ext}"));
            eprintln!("limit {limit} B: {}", line.trim());
            assert_eq!(left_behind(&dir, &stem), Vec::<String>::new(), "{line}");
        }
    }
    // Without a limit the same command writes the file (the limit is what failed above).
    let out = dir.join("synth_free.mcap");
    let run = eots_limited(
        &[
            "synth".as_ref(),
            "--duration".as_ref(),
            "60".as_ref(),
            "--rate".as_ref(),
            "400".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        libc::RLIM_INFINITY,
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let size = std::fs::metadata(&out).unwrap().len();
    assert!(
        size > LIMITS[2],
        "{size} bytes: the largest limit must cut it"
    );
}

#[test]
fn recover_that_cannot_write_removes_its_output() {
    let dir = scratch_dir("write_fail_recover");
    let input = dir.join("input.mcap");
    imu_bag(&input, 24_000);
    assert!(std::fs::metadata(&input).unwrap().len() > LIMITS[2]);
    for limit in LIMITS {
        let stem = format!("recovered_{limit}");
        let out = dir.join(format!("{stem}.mcap"));
        let run = eots_limited(
            &[
                "bag".as_ref(),
                "recover".as_ref(),
                input.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            limit,
        );
        let line = assert_failed_for_the_limit(&run, &format!("{stem}.mcap"));
        eprintln!("limit {limit} B: {}", line.trim());
        assert!(line.contains("removed"), "{line}");
        assert_eq!(left_behind(&dir, &stem), Vec::<String>::new(), "{line}");
    }
}

#[test]
fn profile_that_cannot_be_written_leaves_no_file() {
    let dir = scratch_dir("write_fail_profile");
    let csv = dir.join("flight.csv");
    write_csv(&csv, 200.0, 120.0, |_, _, _| {});
    // The profile YAML is a few KiB: 0 and 1000 bytes both cut it.
    for limit in [0, 1_000] {
        let stem = format!("profile_{limit}");
        let out = dir.join(format!("{stem}.yaml"));
        let run = eots_limited(
            &[
                "standardize".as_ref(),
                csv.as_os_str(),
                "--json".as_ref(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            limit,
        );
        let line = assert_failed_for_the_limit(&run, &format!("{stem}.yaml"));
        assert_eq!(left_behind(&dir, &stem), Vec::<String>::new(), "{line}");
    }
}
