//! Test helpers shared by the workspace's crates.
//!
//! Real third-party files live in `../shared/data` beside the checkout (or wherever
//! `EOTS_SHARED_DATA` points). They are not ours to redistribute, so a user's clone may lack
//! them: tests that need them call [`shared_data`] and skip *loudly* when it returns `None`.
//! CI sets `EOTS_REQUIRE_SHARED_DATA=1`, which turns a missing folder into a test failure so
//! that the real-data tests can never be skipped silently there.

pub mod ulog;

use std::path::PathBuf;

/// The workspace root (the folder holding the top-level `Cargo.toml`).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("testkit sits two levels under the workspace root")
}

/// The folder of real third-party test files, if present.
///
/// Reports the test as [`skipped`] when absent, and panics instead when
/// `EOTS_REQUIRE_SHARED_DATA=1`.
pub fn shared_data(test_name: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("EOTS_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("../shared/data"));
    if dir.join("README.md").is_file() {
        return Some(dir);
    }
    if std::env::var("EOTS_REQUIRE_SHARED_DATA").as_deref() == Ok("1") {
        panic!(
            "EOTS_REQUIRE_SHARED_DATA=1 but the shared test data is missing at {}",
            dir.display()
        );
    }
    skipped(
        test_name,
        &format!(
            "third-party test data not found at {} (set EOTS_SHARED_DATA)",
            dir.display()
        ),
    );
    None
}

/// Reports test `test_name` as skipped for `reason`: a loud line on stderr, and a line in the
/// file `EOTS_SKIP_LOG` names (`tests/run` sets it), which the runner's closing line counts, so
/// a test that returns early is never counted as a pass.
pub fn skipped(test_name: &str, reason: &str) {
    eprintln!("!!!! SKIPPED {test_name}: {reason} !!!!");
    if let Some(log) = std::env::var_os("EOTS_SKIP_LOG") {
        use std::io::Write;
        // One short append per line: lines of tests running in parallel do not interleave.
        let line = format!("{test_name}: {reason}\n");
        let written = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log)
            .and_then(|mut f| f.write_all(line.as_bytes()));
        if let Err(e) = written {
            panic!(
                "cannot note the skip of {test_name} in {}: {e}",
                PathBuf::from(log).display()
            );
        }
    }
}

/// Like [`shared_data`] but returns a file or folder inside it.
pub fn shared_file(test_name: &str, relative: &str) -> Option<PathBuf> {
    shared_data(test_name).map(|d| d.join(relative))
}

/// `launch_configs/paper.yaml` as text with its profile path made absolute: the base of a
/// test's config variant written anywhere (a section added or a value replaced).
pub fn paper_config_text() -> String {
    config_text("paper.yaml")
}

/// `launch_configs/<file>` with its (relative) profile path made absolute, for a copy
/// elsewhere.
pub fn config_text(file: &str) -> String {
    let root = workspace_root();
    std::fs::read_to_string(root.join("launch_configs").join(file))
        .unwrap_or_else(|e| panic!("launch_configs/{file}: {e}"))
        .replace(
            "profile: profiles/paper.yaml",
            &format!(
                "profile: {}",
                root.join("launch_configs/profiles/paper.yaml").display()
            ),
        )
}

/// A gimbal config's text without its `pointing_loop` section: the rate loops alone.
pub fn without_pointing_loop(text: &str) -> String {
    let mut out = String::new();
    let mut inside = false;
    for line in text.lines() {
        if line.starts_with("pointing_loop:") {
            inside = true;
            continue;
        }
        if inside && (line.starts_with(' ') || line.is_empty()) {
            continue;
        }
        inside = false;
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// A fresh scratch directory under the workspace `target/`, removed and re-created per call.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = workspace_root().join("target/test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir under target/");
    dir
}

/// Whether a test may open DDS: only inside the private loopback-only network namespace that
/// `tests/run` sets up (it exports `EOTS_IN_NETNS=1`), so no test traffic can reach a real
/// network. Elsewhere the test is skipped loudly.
pub fn dds_allowed(test_name: &str) -> bool {
    if std::env::var("EOTS_IN_NETNS").as_deref() == Ok("1") {
        return true;
    }
    skipped(
        test_name,
        "it opens DDS, which runs only inside tests/run's private network namespace",
    );
    false
}
