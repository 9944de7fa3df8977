//! `eots launch --check --json`: the nodes a run would start and every parameter each gets,
//! marked by origin, from the same code that writes the run's parameter files (the reference
//! tests/python/test_launch_xml.py compares the ROS 2 launch XML files with). No node runs and
//! no DDS is opened.

use crate::common;

use std::path::{Path, PathBuf};

use common::json;
use eots_testkit::{scratch_dir, workspace_root};
use serde_json::{Value, json};

fn fake_nodes(name: &str) -> PathBuf {
    let dir = scratch_dir(name);
    common::write_fake_nodes(&dir);
    dir
}

fn check_json(cfg: Option<&Path>, nodes: &Path, extra: &[&str]) -> Value {
    let mut args: Vec<String> = vec!["launch".into()];
    if let Some(c) = cfg {
        args.push(c.display().to_string());
    }
    args.extend(["--check", "--json", "--node-dir"].map(String::from));
    args.push(nodes.display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    json(&args)
}

fn names(report: &Value) -> Vec<&str> {
    report["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap())
        .collect()
}

fn node<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == name)
        .unwrap_or_else(|| panic!("no node {name} in {report}"))
}

#[test]
fn check_json_lists_the_shipped_runs_with_every_parameter_and_its_origin() {
    let nodes = fake_nodes("check_json_shipped");
    let root = workspace_root();
    let paper_yaml = root
        .join("launch_configs/paper.yaml")
        .canonicalize()
        .unwrap();
    for (cfg, lockstep, duration, topics) in [
        ("paper_launch.yaml", true, 20.0, 8),
        ("realtime_launch.yaml", false, 15.0, 5),
    ] {
        let r = check_json(Some(&root.join("launch_configs").join(cfg)), &nodes, &[]);
        assert_eq!(r["ok"], true);
        assert_eq!(r["duration_s"], duration);
        assert_eq!(r["run_dir"], "{run_dir}");
        // Start order: the recorder eots launch adds first, the source last.
        assert_eq!(
            names(&r),
            [
                "recorder",
                "los_analyzer",
                "stabilization_controller",
                "gimbal_plant",
                "disturbance_source"
            ],
            "{cfg}"
        );
        let rec = node(&r, "recorder");
        assert_eq!(rec["implicit"], true);
        assert_eq!(rec["restart"], "on-failure");
        let p = &rec["parameters"];
        assert_eq!(p["topics"]["origin"], "launcher");
        assert_eq!(p["topics"]["value"].as_array().unwrap().len(), topics);
        assert_eq!(
            p["path"],
            json!({"value": "{run_dir}/run.mcap", "origin": "run_folder", "implicit": true})
        );
        assert_eq!(p["stats_path"]["value"], "{run_dir}/recorder.stats.json");
        for n in r["nodes"].as_array().unwrap() {
            assert_eq!(
                n["parameters"]["use_sim_time"],
                json!({"value": lockstep, "origin": "launcher", "implicit": true}),
                "{cfg} {n}"
            );
            if n["executable"] != "recorder" {
                assert_eq!(n["implicit"], false);
                assert_eq!(
                    n["parameters"]["config_file"]["value"],
                    paper_yaml.display().to_string()
                );
            }
        }
        let plant = &node(&r, "gimbal_plant")["parameters"];
        assert_eq!(plant["lockstep"]["value"], lockstep);
        assert_eq!(plant["duration_s"]["value"], duration);
        let analyzer = &node(&r, "los_analyzer")["parameters"];
        assert_eq!(analyzer["summary_path"]["value"], "{run_dir}/summary.json");
        assert_eq!(analyzer["summary_path"]["origin"], "run_folder");
        let source = &node(&r, "disturbance_source")["parameters"];
        assert_eq!(
            source["mode"],
            json!({"value": "synth", "origin": "config", "implicit": false})
        );
        let keys: Vec<&String> = source.as_object().unwrap().keys().collect();
        let expected: &[&str] = if lockstep {
            &["config_file", "mode", "use_sim_time"]
        } else {
            &[
                "config_file",
                "input_topic",
                "input_type",
                "mode",
                "use_sim_time",
            ]
        };
        assert_eq!(keys, expected, "{cfg}");
    }
}

#[test]
fn check_json_follows_overrides_the_embedded_default_and_the_options() {
    let nodes = fake_nodes("check_json_options");
    // The embedded default: the embedded gimbal config, "" to the nodes.
    let r = check_json(None, &nodes, &["--duration", "3", "--no-record"]);
    assert_eq!(r["gimbal_config"], "");
    assert_eq!(r["record"], false);
    assert!(!names(&r).contains(&"recorder"), "{r}");
    assert_eq!(
        node(&r, "gimbal_plant")["parameters"]["duration_s"]["value"],
        3.0
    );
    assert_eq!(
        node(&r, "los_analyzer")["parameters"]["config_file"]["value"],
        ""
    );

    // A parameter the file sets wins over the launcher's, and says so; a bag_dir moves the bag.
    let dir = scratch_dir("check_json_overrides");
    let root = workspace_root();
    let text = std::fs::read_to_string(root.join("launch_configs/paper_launch.yaml"))
        .unwrap()
        .replace(
            "gimbal_config: paper.yaml",
            &format!(
                "gimbal_config: {}",
                root.join("launch_configs/paper.yaml").display()
            ),
        )
        .replace(
            "  - executable: gimbal_plant\n    restart: never\n",
            "  - executable: gimbal_plant\n    name: plant2\n    restart: never\n    parameters:\n      duration_s: 5.0\n      use_sim_time: true\n",
        )
        .replace(
            "record:\n  enabled: true\n",
            "record:\n  enabled: true\n  bag_dir: /data/bags\n",
        );
    assert!(text.contains("plant2") && text.contains("bag_dir"));
    let cfg = dir.join("launch.yaml");
    std::fs::write(&cfg, text).unwrap();
    let r = check_json(Some(&cfg), &nodes, &[]);
    let plant = node(&r, "plant2");
    assert_eq!(plant["executable"], "gimbal_plant");
    assert_eq!(
        plant["parameters"]["duration_s"],
        json!({"value": 5.0, "origin": "config", "implicit": false})
    );
    assert_eq!(plant["parameters"]["use_sim_time"]["origin"], "config");
    assert_eq!(
        plant["parameters"]["stats_path"]["value"],
        "{run_dir}/plant2.stats.json"
    );
    assert_eq!(
        node(&r, "los_analyzer")["parameters"]["duration_s"]["origin"],
        "launcher"
    );
    assert_eq!(
        node(&r, "recorder")["parameters"]["path"]["value"],
        "/data/bags/{run_name}/run.mcap"
    );
}

/// What `eots launch` writes as the nodes' parameter files is what `--check --json` printed,
/// `{run_dir}` being the run folder. The fake node executables cannot be started, so the run
/// ends right after writing them, before any DDS.
#[test]
fn a_run_gives_the_nodes_exactly_the_parameters_check_json_lists() {
    let nodes = fake_nodes("check_json_vs_run_nodes");
    let out_dir = scratch_dir("check_json_vs_run");
    let cfg = workspace_root().join("launch_configs/realtime_launch.yaml");
    let checked = check_json(Some(&cfg), &nodes, &[]);
    let out = common::eots(&[
        "launch".as_ref(),
        cfg.as_os_str(),
        "--node-dir".as_ref(),
        nodes.as_os_str(),
        "--out-dir".as_ref(),
        out_dir.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("cannot start"), "{stderr}");
    let runs: Vec<PathBuf> = std::fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    let run_dir = runs[0].canonicalize().unwrap().display().to_string();
    for n in checked["nodes"].as_array().unwrap() {
        let name = n["name"].as_str().unwrap();
        let file = runs[0].join(format!("{name}.params.yaml"));
        let text = std::fs::read_to_string(&file).unwrap();
        let written: Value = serde_yaml_ng::from_str(&text).unwrap();
        let expected: serde_json::Map<String, Value> = n["parameters"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, p)| {
                let v = match &p["value"] {
                    Value::String(s) => Value::String(s.replace("{run_dir}", &run_dir)),
                    v => v.clone(),
                };
                (k.clone(), v)
            })
            .collect();
        assert_eq!(
            written,
            json!({ format!("/{name}"): {"ros__parameters": expected} }),
            "{}",
            file.display()
        );
    }
}
