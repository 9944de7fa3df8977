//! The command line every ROS 2 executable accepts after `--ros-args`, as `rcl` parses it:
//! `-r`/`--remap FROM:=TO` (with `__node:=` and `__ns:=`), `-p`/`--param NAME:=VALUE`,
//! `--params-file FILE` (the ROS 2 parameters YAML) and `--log-level LEVEL`; so these nodes start
//! like any other from `ros2 run`, `ros2 launch` or a shell.

use std::collections::BTreeMap;
use std::path::Path;

use ros2_client::ParameterValue;
use serde_yaml_ng::Value;

/// What the arguments asked for.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `__node:=NAME`.
    pub node_name: Option<String>,
    /// `__ns:=/NAMESPACE`.
    pub namespace: Option<String>,
    /// Topic remappings `FROM:=TO`, in the order given (the first match wins, as in rcl).
    pub remaps: Vec<(String, String)>,
    /// Parameter values from files then `-p`, later ones overriding earlier ones.
    pub parameters: BTreeMap<String, ParameterValue>,
    /// `--log-level` (`debug`, `info`, `warn`, `error`, `fatal`).
    pub log_level: Option<String>,
}

/// Parse the process arguments (without the program name). Arguments outside `--ros-args …
/// [--]` are refused: every setting of these nodes is a ROS parameter. `node_name` is the name
/// the node would have without `__node:=`, used to pick its section of a parameters file.
pub fn parse(args: &[String], default_node_name: &str) -> Result<RosArgs, String> {
    parse_args(args, default_node_name).map_err(|e| one_line(&e))
}

/// An error that quotes an argument or path holding a line break stays one line.
fn one_line(error: &str) -> String {
    error.replace('\n', "\\n").replace('\r', "\\r")
}

fn parse_args(args: &[String], default_node_name: &str) -> Result<RosArgs, String> {
    let mut out = RosArgs::default();
    let mut files = Vec::new();
    let mut cli_params = Vec::new();
    let mut in_ros = false;
    let mut it = args.iter();
    while let Some(arg) = it.next() {
        if !in_ros {
            match arg.as_str() {
                "--ros-args" => in_ros = true,
                "-h" | "--help" => return Err("help".into()),
                other => {
                    return Err(format!(
                        "unexpected argument {other:?}: settings are ROS parameters, e.g. `--ros-args -p name:=value`"
                    ));
                }
            }
            continue;
        }
        let mut value_of = |flag: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{flag} needs a value"))
        };
        match arg.as_str() {
            "--" => in_ros = false,
            "--ros-args" => {}
            "-r" | "--remap" => {
                let rule = value_of(arg)?;
                let (from, to) = split_assignment(&rule, "remap")?;
                match from {
                    "__node" | "__name" => out.node_name = Some(to.to_string()),
                    "__ns" => out.namespace = Some(to.to_string()),
                    _ => out.remaps.push((from.to_string(), to.to_string())),
                }
            }
            "-p" | "--param" => {
                let rule = value_of(arg)?;
                let (name, value) = split_assignment(&rule, "parameter")?;
                let yaml: Value = serde_yaml_ng::from_str(value)
                    .map_err(|e| format!("parameter {name}: {value:?} is not a YAML value: {e}"))?;
                cli_params.push((name.to_string(), to_parameter(name, &yaml)?));
            }
            "--params-file" => files.push(value_of(arg)?),
            "--log-level" => out.log_level = Some(value_of(arg)?.to_ascii_lowercase()),
            "-e" | "--enclave" => {
                value_of(arg)?;
            }
            "--enable-rosout-logs"
            | "--disable-rosout-logs"
            | "--enable-stdout-logs"
            | "--disable-stdout-logs" => {}
            other => return Err(format!("unknown ROS argument {other:?}")),
        }
    }
    let node_name = out.node_name.clone().unwrap_or(default_node_name.into());
    let full_name = match out.namespace.as_deref() {
        Some(ns) if ns != "/" => format!("{}/{node_name}", ns.trim_end_matches('/')),
        _ => format!("/{node_name}"),
    };
    for file in files {
        let params = read_params_file(Path::new(&file), &full_name)?;
        out.parameters.extend(params);
    }
    out.parameters.extend(cli_params);
    Ok(out)
}

fn split_assignment<'a>(rule: &'a str, what: &str) -> Result<(&'a str, &'a str), String> {
    match rule.split_once(":=") {
        Some((a, b)) if !a.is_empty() => Ok((a, b)),
        _ => Err(format!("{what} {rule:?} must be NAME:=VALUE")),
    }
}

/// The parameters a ROS 2 params YAML gives node `full_name` (`/ns/name`): sections keyed by the
/// node's full name, its bare name, or the wildcards `/**` and `**`, each holding
/// `ros__parameters`; nested maps become dotted names as in rcl. Wildcard sections apply first
/// so that a node's own section overrides them.
pub fn read_params_file(
    path: &Path,
    full_name: &str,
) -> Result<BTreeMap<String, ParameterValue>, String> {
    params_of_file(path, full_name).map_err(|e| one_line(&e))
}

fn params_of_file(
    path: &Path,
    full_name: &str,
) -> Result<BTreeMap<String, ParameterValue>, String> {
    let where_ = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{where_}: {e}"))?;
    let doc: Value =
        serde_yaml_ng::from_str(&text).map_err(|e| format!("{where_}: not YAML: {e}"))?;
    let Value::Mapping(sections) = doc else {
        return Err(format!(
            "{where_}: a parameters file is a map of node names"
        ));
    };
    let bare = full_name.rsplit('/').next().unwrap_or(full_name);
    let mut wildcard = BTreeMap::new();
    let mut own = BTreeMap::new();
    for (key, section) in &sections {
        let key = key.as_str().unwrap_or_default();
        let target = match key {
            "/**" | "**" => &mut wildcard,
            k if k == full_name
                || k == bare
                || k.trim_start_matches('/') == full_name.trim_start_matches('/') =>
            {
                &mut own
            }
            _ => continue,
        };
        let params = section
            .get("ros__parameters")
            .ok_or_else(|| format!("{where_}: section {key:?} has no ros__parameters"))?;
        flatten("", params, target).map_err(|e| format!("{where_}: {e}"))?;
    }
    wildcard.extend(own);
    Ok(wildcard)
}

fn flatten(
    prefix: &str,
    value: &Value,
    out: &mut BTreeMap<String, ParameterValue>,
) -> Result<(), String> {
    let Value::Mapping(map) = value else {
        return Err("ros__parameters must be a map".into());
    };
    for (key, v) in map {
        let key = key
            .as_str()
            .ok_or_else(|| format!("parameter name {key:?} is not a string"))?;
        let name = if prefix.is_empty() {
            key.to_string()
        } else {
            format!("{prefix}.{key}")
        };
        match v {
            Value::Mapping(_) => flatten(&name, v, out)?,
            _ => {
                out.insert(name.clone(), to_parameter(&name, v)?);
            }
        }
    }
    Ok(())
}

/// A YAML value as a ROS parameter value: bool, integer, double, string or a homogeneous list of
/// one of these (integers in a list of doubles are taken as doubles).
pub fn to_parameter(name: &str, v: &Value) -> Result<ParameterValue, String> {
    Ok(match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_i64() => ParameterValue::Integer(n.as_i64().unwrap_or_default()),
        Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.iter().all(Value::is_bool) {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(Value::is_i64) {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if items.iter().all(Value::is_number) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else if items.iter().all(Value::is_string) {
                ParameterValue::StringArray(
                    items
                        .iter()
                        .filter_map(|s| s.as_str().map(String::from))
                        .collect(),
                )
            } else {
                return Err(format!("parameter {name}: a list must hold one type"));
            }
        }
        Value::Null => return Err(format!("parameter {name}: no value")),
        _ => return Err(format!("parameter {name}: unsupported value {v:?}")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn ros_args_give_name_namespace_remaps_and_typed_parameters() {
        let a = parse(
            &args("--ros-args -r __node:=plant -r __ns:=/rig -r gyro:=/imu/gyro -p kp:=0.3 -p n:=4 -p on:=true -p axes:=[pan,tilt] --log-level WARN"),
            "gimbal_plant",
        )
        .unwrap();
        assert_eq!(a.node_name.as_deref(), Some("plant"));
        assert_eq!(a.namespace.as_deref(), Some("/rig"));
        assert_eq!(a.remaps, [("gyro".to_string(), "/imu/gyro".to_string())]);
        assert_eq!(a.parameters["kp"], ParameterValue::Double(0.3));
        assert_eq!(a.parameters["n"], ParameterValue::Integer(4));
        assert_eq!(a.parameters["on"], ParameterValue::Boolean(true));
        assert_eq!(
            a.parameters["axes"],
            ParameterValue::StringArray(vec!["pan".into(), "tilt".into()])
        );
        assert_eq!(a.log_level.as_deref(), Some("warn"));
    }

    #[test]
    fn params_file_sections_wildcards_nesting_and_cli_override() {
        let dir = std::env::temp_dir().join(format!("eots-ros-args-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("p.yaml");
        std::fs::write(
            &file,
            "/**:\n  ros__parameters:\n    use_sim_time: true\n    kp: 1.0\n\
             /rig/plant:\n  ros__parameters:\n    kp: 2.0\n    pan:\n      inertia_kg_m2: 0.00167\n\
             other:\n  ros__parameters:\n    kp: 9.0\n",
        )
        .unwrap();
        let a = parse(
            &args(&format!(
                "--ros-args -r __node:=plant -r __ns:=/rig --params-file {} -p use_sim_time:=false",
                file.display()
            )),
            "gimbal_plant",
        )
        .unwrap();
        assert_eq!(a.parameters["kp"], ParameterValue::Double(2.0));
        assert_eq!(
            a.parameters["pan.inertia_kg_m2"],
            ParameterValue::Double(0.00167)
        );
        assert_eq!(a.parameters["use_sim_time"], ParameterValue::Boolean(false));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_arguments_are_refused_with_a_reason() {
        for (line, needle) in [
            ("--speed 3", "unexpected argument"),
            ("--ros-args -p kp", "NAME:=VALUE"),
            ("--ros-args -p", "needs a value"),
            ("--ros-args --frobnicate", "unknown ROS argument"),
            (
                "--ros-args --params-file /nonexistent/x.yaml",
                "/nonexistent/x.yaml",
            ),
            ("--ros-args -p a:=[1,x]", "one type"),
        ] {
            let err = parse(&args(line), "n").unwrap_err();
            assert!(err.contains(needle), "{line}: {err}");
        }
    }
}
