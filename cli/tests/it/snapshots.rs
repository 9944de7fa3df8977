//! Snapshot tests: the whole `--json` output of `simulate`, `bode` and `standardize` on the
//! shipped configs and profile, compared number for number with `tests/it/snapshots/*.json`,
//! and the figures the README quotes recomputed from the same output.
//!
//! The numerics are deterministic (seeded, one thread per axis, no time-dependent input), so any
//! difference is a change of behaviour. An intended one is taken with
//! `EOTS_UPDATE_SNAPSHOTS=1 cargo nextest run -E 'test(snapshots::)'`; review the diff of the
//! snapshot files and of the README before committing it.

use std::path::{Path, PathBuf};

use eots_testkit::{scratch_dir, workspace_root};
use serde_json::Value;

use crate::common::json;

fn snapshot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/it/snapshots")
}

/// Every leaf where `got` and `want` differ, as `path: want -> got` (at most 10).
fn differences(path: &str, want: &Value, got: &Value, out: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(w), Value::Object(g)) => {
            for key in w.keys().chain(g.keys().filter(|k| !w.contains_key(*k))) {
                let (a, b) = (w.get(key), g.get(key));
                match (a, b) {
                    (Some(a), Some(b)) => differences(&format!("{path}.{key}"), a, b, out),
                    _ => out.push(format!("{path}.{key}: {a:?} -> {b:?}")),
                }
            }
        }
        (Value::Array(w), Value::Array(g)) if w.len() == g.len() => {
            for (i, (a, b)) in w.iter().zip(g).enumerate() {
                differences(&format!("{path}[{i}]"), a, b, out);
            }
        }
        _ if want != got => out.push(format!("{path}: {want} -> {got}")),
        _ => {}
    }
    out.truncate(10);
}

/// `v` with the workspace's absolute path written as `{workspace}`: where the checkout lives is
/// not part of the behaviour.
fn without_workspace_path(v: &mut Value) {
    let root = workspace_root().display().to_string();
    match v {
        Value::String(s) => *s = s.replace(&root, "{workspace}"),
        Value::Array(a) => a.iter_mut().for_each(without_workspace_path),
        Value::Object(o) => o.values_mut().for_each(without_workspace_path),
        _ => {}
    }
}

/// `got` equals the stored snapshot `name` exactly (floats compared as written: shortest
/// round-trip form, so bit for bit), or the snapshot is rewritten under
/// `EOTS_UPDATE_SNAPSHOTS=1`.
fn assert_snapshot(name: &str, got: &Value) {
    let mut got = got.clone();
    without_workspace_path(&mut got);
    let got = &got;
    let path = snapshot_dir().join(format!("{name}.json"));
    let text = serde_json::to_string_pretty(got).unwrap() + "\n";
    if std::env::var("EOTS_UPDATE_SNAPSHOTS").as_deref() == Ok("1") {
        std::fs::create_dir_all(snapshot_dir()).unwrap();
        std::fs::write(&path, text).unwrap();
        eprintln!("snapshot {} written", path.display());
        return;
    }
    let stored = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (EOTS_UPDATE_SNAPSHOTS=1 writes it)",
            path.display()
        )
    });
    let want: Value = serde_json::from_str(&stored).unwrap();
    let mut diff = Vec::new();
    differences(name, &want, got, &mut diff);
    if !diff.is_empty() {
        let new = path.with_extension("new.json");
        std::fs::write(&new, text).unwrap();
        panic!(
            "{name}: output differs from {} (new output in {}):\n  {}",
            path.display(),
            new.display(),
            diff.join("\n  ")
        );
    }
}

fn readme() -> String {
    std::fs::read_to_string(workspace_root().join("README.md")).unwrap()
}

fn config(name: &str) -> PathBuf {
    workspace_root().join("launch_configs").join(name)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn simulate_on_the_paper_config_matches_its_snapshot_and_the_readme() {
    let paper = config("paper.yaml");
    let r = json(&[
        "simulate".as_ref(),
        "--config".as_ref(),
        paper.as_os_str(),
        "--json".as_ref(),
    ]);
    assert_snapshot("simulate_paper", &r);
    // The README's sentence on paper.yaml, from this output.
    let axes = &r["axes"];
    let line = format!(
        "PI(LPF) LEAD gives pan {:.1} µrad,\ntilt {:.1} µrad whole pointing error (Table 5: 46, 107), gain margins {:.1} / {:.1} dB, phase margins {:.0}° / {:.0}°",
        f(&axes["pan"]["los_rms_urad"]),
        f(&axes["tilt"]["los_rms_urad"]),
        f(&axes["pan"]["gain_margin_db"]),
        f(&axes["tilt"]["gain_margin_db"]),
        f(&axes["pan"]["phase_margin_deg"]),
        f(&axes["tilt"]["phase_margin_deg"]),
    );
    assert!(
        readme().contains(&line),
        "the README does not say what `eots simulate --config paper.yaml` gives:\n{line}"
    );
}

#[test]
fn simulate_of_the_default_launch_duration_matches_the_readme() {
    // The README's lockstep figure: 20 s of the embedded paper config.
    let r = json(&["simulate", "--duration", "20", "--json"]);
    assert_snapshot("simulate_paper_20s", &r);
    let line = format!(
        "pan {:.4},\n  tilt {:.4} µrad both ways",
        f(&r["axes"]["pan"]["los_rms_urad"]),
        f(&r["axes"]["tilt"]["los_rms_urad"])
    );
    assert!(readme().contains(&line), "README lacks: {line}");
}

#[test]
fn bode_of_both_axes_matches_its_snapshot() {
    let paper = config("paper.yaml");
    for axis in ["pan", "tilt"] {
        let r = json(&[
            "bode".as_ref(),
            "--config".as_ref(),
            paper.as_os_str(),
            "--axis".as_ref(),
            axis.as_ref(),
            "--json".as_ref(),
        ]);
        assert_snapshot(&format!("bode_{axis}"), &r);
    }
}

/// A seeded synthesis of the shipped profile, written as a bag, standardized back.
fn standardize_synthesized(dir: &Path, method: &str) -> Value {
    let bag = dir.join(format!("{method}.mcap"));
    let profile = config("profiles/paper.yaml");
    json(&[
        "synth".as_ref(),
        "--profile".as_ref(),
        profile.as_os_str(),
        "--duration".as_ref(),
        "60".as_ref(),
        "--rate".as_ref(),
        "400".as_ref(),
        "--seed".as_ref(),
        "5".as_ref(),
        "--method".as_ref(),
        method.as_ref(),
        "--out".as_ref(),
        bag.as_os_str(),
        "--json".as_ref(),
    ]);
    let mut r = json(&["standardize".as_ref(), bag.as_os_str(), "--json".as_ref()]);
    // The input's path is the scratch folder's: not part of the behaviour.
    r["sources"] = Value::Null;
    r
}

#[test]
fn standardize_of_the_shipped_profile_matches_its_snapshot() {
    let dir = scratch_dir("snapshot_standardize");
    for method in ["sines", "random-phase"] {
        let r = standardize_synthesized(&dir, method);
        assert_snapshot(&format!("standardize_synth_{method}"), &r);
    }
}

#[test]
fn standardize_of_the_real_euroc_flight_matches_its_snapshot() {
    let Some(csv) = eots_testkit::shared_file(
        "standardize_of_the_real_euroc_flight",
        "euroc-v1-01-easy/imu0.csv",
    ) else {
        return;
    };
    let mut r = json(&["standardize".as_ref(), csv.as_os_str(), "--json".as_ref()]);
    r["sources"] = Value::Null;
    assert_snapshot("standardize_euroc", &r);
}
