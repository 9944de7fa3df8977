//! What every node of the suite does the same way: read its ROS arguments, join the DDS domain
//! as rclpy would (`ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`), declare its parameters with
//! the standard parameter services, resolve and remap topic names, log to stderr and `/rosout`,
//! and stop cleanly on SIGINT/SIGTERM.

use std::collections::BTreeMap;
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, channel};

use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    QosProfile, Subscription, dds::rustdds::DomainParticipantBuilder, ros2::LogLevel,
};
use serde::{Serialize, de::DeserializeOwned};

use crate::params::{self, ParamSpec, Validator};
use crate::ros_args::{self, RosArgs};

/// A node's failure to start or run: one line for the user, exit code 2.
#[derive(Debug)]
pub struct NodeError(pub String);

impl<E: std::fmt::Display> From<E> for NodeError {
    fn from(e: E) -> Self {
        NodeError(e.to_string())
    }
}

/// How far DDS discovery reaches, from `ROS_AUTOMATIC_DISCOVERY_RANGE` (Iron and later) or the
/// older `ROS_LOCALHOST_ONLY=1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Only this host: multicast and unicast locators on loopback.
    Localhost,
    /// The default: every interface.
    Subnet,
}

/// The domain id and discovery range the environment asks for, as rcl reads them.
pub fn dds_environment() -> Result<(u16, DiscoveryRange), NodeError> {
    let var = |k: &str| std::env::var(k).ok();
    parse_dds_environment(
        var("ROS_DOMAIN_ID").as_deref(),
        var("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref(),
        var("ROS_LOCALHOST_ONLY").as_deref(),
    )
}

/// [`dds_environment`] from the variables' values.
pub fn parse_dds_environment(
    domain_id: Option<&str>,
    discovery_range: Option<&str>,
    localhost_only: Option<&str>,
) -> Result<(u16, DiscoveryRange), NodeError> {
    let domain = match domain_id.map(str::trim) {
        Some(v) if !v.is_empty() => {
            v.parse::<u16>().ok().filter(|d| *d <= 232).ok_or_else(|| {
                NodeError(format!("ROS_DOMAIN_ID={v:?}: must be an integer 0..232"))
            })?
        }
        _ => 0,
    };
    let range = match discovery_range
        .unwrap_or_default()
        .to_ascii_uppercase()
        .as_str()
    {
        "LOCALHOST" | "OFF" => DiscoveryRange::Localhost,
        "" | "SUBNET" | "SYSTEM_DEFAULT" => {
            if localhost_only == Some("1") {
                DiscoveryRange::Localhost
            } else {
                DiscoveryRange::Subnet
            }
        }
        other => {
            return Err(NodeError(format!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE={other:?}: expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT"
            )));
        }
    };
    Ok((domain, range))
}

/// A DDS context honouring the environment. `Context::new()` would always join domain 0 on every
/// interface.
pub fn dds_context() -> Result<Context, NodeError> {
    let (domain, range) = dds_environment()?;
    let participant = match range {
        DiscoveryRange::Localhost => DomainParticipantBuilder::new(domain)
            .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
            .build()?,
        DiscoveryRange::Subnet => DomainParticipantBuilder::new(domain).build()?,
    };
    Ok(Context::from_domain_participant(participant)?)
}

/// Run this process's threads under SCHED_FIFO at `priority` (1-99), as a gimbal loop on
/// hardware would run: a loaded computer then delays it far less. Needs CAP_SYS_NICE (root).
pub fn set_realtime_priority(priority: i32) -> Result<(), NodeError> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: plain syscall on this thread (pid 0) with a valid, initialized parameter.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(NodeError(format!(
            "realtime_priority {priority}: SCHED_FIFO refused ({}); run as root or grant CAP_SYS_NICE",
            std::io::Error::last_os_error()
        )));
    }
    Ok(())
}

/// Set by SIGINT/SIGTERM; every node loop checks it.
pub fn shutdown_flag() -> Result<Arc<AtomicBool>, NodeError> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&flag))?;
    }
    Ok(flag)
}

/// A running node: the ros2-client node with its spinner thread, its parameters and names.
pub struct RosNode {
    pub node: Node,
    /// The DDS participant, for what discovery knows (the QoS a remote publisher offers).
    participant: ros2_client::dds::rustdds::DomainParticipant,
    pub args: RosArgs,
    namespace: String,
    name: String,
    /// Parameter changes accepted at run time through the parameter services.
    pub parameter_changes: Receiver<(String, ParameterValue)>,
    pub shutdown: Arc<AtomicBool>,
    min_level: LogLevel,
}

impl RosNode {
    /// Start node `default_name` (unless `__node:=` renames it) with its declared parameters.
    /// Values from `--params-file`/`-p` replace the defaults after passing `validate`; unknown
    /// names are refused, so a typo cannot silently leave a default in place.
    pub fn start(
        default_name: &str,
        specs: &[ParamSpec],
        validate: Validator,
    ) -> Result<RosNode, NodeError> {
        let argv: Vec<String> = std::env::args().skip(1).collect();
        let args = match ros_args::parse(&argv, default_name) {
            Ok(a) => a,
            Err(e) if e == "help" => {
                print_help(default_name, specs);
                std::process::exit(0);
            }
            Err(e) => return Err(NodeError(e)),
        };
        let name = args.node_name.clone().unwrap_or(default_name.into());
        let namespace = args.namespace.clone().unwrap_or("/".into());
        let specs: Vec<ParamSpec> = specs.iter().cloned().chain(params::common()).collect();
        let mut values: BTreeMap<String, ParameterValue> = specs
            .iter()
            .map(|s| (s.name.clone(), s.default.clone()))
            .collect();
        for (k, v) in &args.parameters {
            let Some(spec) = specs.iter().find(|s| &s.name == k) else {
                return Err(NodeError(format!(
                    "parameter {k:?} is not a parameter of {name} (see --help)"
                )));
            };
            let v = params::coerce(&spec.default, v)
                .map_err(|reason| NodeError(format!("parameter '{k}': {reason}")))?;
            spec.descriptor().check_range(&v).map_err(NodeError)?;
            if !params::common().iter().any(|c| &c.name == k) {
                validate(k, &v).map_err(NodeError)?;
            }
            values.insert(k.clone(), v);
        }
        // Before any thread exists, so the DDS threads created next inherit the policy.
        if let Some(ParameterValue::Integer(p)) = values.get("realtime_priority")
            && *p > 0
        {
            set_realtime_priority(*p as i32)?;
        }
        let context = dds_context()?;
        let (tx, rx) = channel();
        let validate_at_runtime = Arc::clone(&validate);
        let mut options = NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(true)
            .parameter_validator(Box::new(move |name, value| {
                validate_at_runtime(name, value)
            }))
            .parameter_set_action(Box::new(move |name, value| {
                let _ = tx.send((name.to_string(), value.clone()));
                Ok(())
            }));
        for spec in &specs {
            options =
                options.declare_parameter_described(values[&spec.name].clone(), spec.descriptor());
        }
        let node_name = NodeName::new(&namespace, &name)
            .map_err(|e| NodeError(format!("node name {namespace}/{name}: {e:?}")))?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| NodeError(format!("cannot create node {name}: {e:?}")))?;
        let spinner = node
            .spinner()
            .map_err(|e| NodeError(format!("cannot start the node's spinner: {e:?}")))?;
        std::thread::Builder::new()
            .name("ros-spinner".into())
            .spawn(move || {
                let _ = futures::executor::block_on(spinner.spin());
            })?;
        let min_level = match args.log_level.as_deref() {
            Some("debug") => LogLevel::Debug,
            Some("warn") => LogLevel::Warn,
            Some("error") => LogLevel::Error,
            Some("fatal") => LogLevel::Fatal,
            _ => LogLevel::Info,
        };
        Ok(RosNode {
            participant: context.domain_participant(),
            node,
            args,
            namespace,
            name,
            parameter_changes: rx,
            shutdown: shutdown_flag()?,
            min_level,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The node's DDS participant (a handle: cheap to clone, shared with the node).
    pub fn domain_participant(&self) -> ros2_client::dds::rustdds::DomainParticipant {
        self.participant.clone()
    }

    pub fn running(&self) -> bool {
        !self.shutdown.load(Ordering::Relaxed)
    }

    /// The current value of a declared parameter.
    pub fn param(&self, name: &str) -> ParameterValue {
        // Reading a parameter the node never declared is a bug in the node, not a user error.
        debug_assert!(
            self.node.has_parameter(name),
            "parameter {name} is not declared"
        );
        self.node
            .get_parameter(name)
            .unwrap_or(ParameterValue::NotSet)
    }

    pub fn param_f64(&self, name: &str) -> f64 {
        match self.param(name) {
            ParameterValue::Double(v) => v,
            ParameterValue::Integer(v) => v as f64,
            _ => f64::NAN,
        }
    }

    pub fn param_i64(&self, name: &str) -> i64 {
        match self.param(name) {
            ParameterValue::Integer(v) => v,
            _ => 0,
        }
    }

    pub fn param_bool(&self, name: &str) -> bool {
        matches!(self.param(name), ParameterValue::Boolean(true))
    }

    pub fn param_string(&self, name: &str) -> String {
        match self.param(name) {
            ParameterValue::String(s) => s,
            _ => String::new(),
        }
    }

    pub fn param_strings(&self, name: &str) -> Vec<String> {
        match self.param(name) {
            ParameterValue::StringArray(v) => v,
            _ => Vec::new(),
        }
    }

    pub fn use_sim_time(&self) -> bool {
        self.param_bool("use_sim_time")
    }

    /// `name` resolved as rcl does (relative to the namespace, `~/` to the node) and then
    /// remapped by the first matching `-r FROM:=TO`.
    pub fn resolve(&self, name: &str) -> String {
        let resolved = resolve_name(&self.namespace, &self.name, name);
        for (from, to) in &self.args.remaps {
            if from == name || resolve_name(&self.namespace, &self.name, from) == resolved {
                return resolve_name(&self.namespace, &self.name, to);
            }
        }
        resolved
    }

    fn topic(
        &self,
        name: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        let full = self.resolve(name);
        let ros_name =
            Name::parse(&full).map_err(|e| NodeError(format!("topic name {full:?}: {e:?}")))?;
        let (package, rest) = type_name
            .split_once("/msg/")
            .ok_or_else(|| NodeError(format!("type name {type_name:?} is not pkg/msg/Type")))?;
        // Every endpoint announces its type's RIHS01 hash in discovery, as Jazzy's do (`ros2
        // topic info -v`); a type eots-msgs does not know gets none.
        let mut ros_type = MessageTypeName::new(package, rest);
        if let Some(hash) = eots_msgs::type_hash(type_name) {
            ros_type = ros_type.with_type_hash(hash);
        }
        self.node
            .create_topic(&ros_name, ros_type, qos)
            .map_err(|e| NodeError(format!("topic {full}: {e:?}")))
    }

    pub fn publisher<M: eots_msgs::RosMessage>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, NodeError> {
        let topic = self.topic(name, M::TYPE_NAME, &qos)?;
        self.node
            .create_publisher(&topic, Some(qos))
            .map_err(|e| NodeError(format!("publisher {name}: {e:?}")))
    }

    pub fn subscription<M: Serialize + DeserializeOwned + 'static>(
        &mut self,
        name: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, NodeError> {
        let topic = self.topic(name, type_name, &qos)?;
        self.node
            .create_subscription(&topic, Some(qos))
            .map_err(|e| NodeError(format!("subscription {name}: {e:?}")))
    }

    /// Wait up to `timeout` until `publisher` has a matched subscription; false when none
    /// came (or on shutdown). A reader merely discovered may not be matched yet, and what is
    /// published before the match reaches it only while the writer's history still holds it.
    pub fn wait_for_subscriber<M: Serialize>(
        &self,
        publisher: &Publisher<M>,
        timeout: std::time::Duration,
    ) -> bool {
        let until = std::time::Instant::now() + timeout;
        while self.running() && std::time::Instant::now() < until {
            if publisher.get_subscription_count(&self.node) > 0 {
                return true;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        false
    }

    /// Log to stderr (rcl's console format) and to `/rosout`.
    pub fn log(&self, level: LogLevel, msg: &str) {
        if (level as u8) < (self.min_level as u8) {
            return;
        }
        let tag = match level {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        };
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default()
            .as_secs_f64();
        // Not eprintln!, which panics when stderr is gone (a launcher that died with our pipe):
        // a node must outlive its log reader long enough to finish its files.
        let _ = writeln!(
            std::io::stderr(),
            "[{tag}] [{now:.6}] [{}]: {msg}",
            self.name
        );
        ros2_client::rosout!(self.node, level, "{}", msg);
    }

    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg);
    }

    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg);
    }

    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg);
    }
}

/// rcl's name resolution: absolute names stay, `~/x` is under the node, others under the
/// namespace.
pub fn resolve_name(namespace: &str, node: &str, name: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else if name == "~" {
        format!("{ns}/{node}")
    } else {
        format!("{ns}/{name}")
    }
}

fn print_help(name: &str, specs: &[ParamSpec]) {
    // Not println!, which panics when the reader went away (`--help | head`).
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{name}: a node of the eots suite. Usage: {name} [--ros-args [-r __node:=NAME] [-r __ns:=/NS] [-r FROM:=TO] [-p NAME:=VALUE] [--params-file FILE]]\n\nParameters ([live]: applied when set at run time; [start-up]: read-only once running):"
    );
    for s in specs.iter().chain(&params::common()) {
        let _ = writeln!(
            out,
            "  {:<28} {:<14} {}{}",
            s.name,
            params::show(&s.default),
            s.doc,
            s.help_suffix()
        );
    }
}

/// Writes a node's end-of-run figures as pretty JSON to `path` (what `stats_path` names).
/// Atomically (beside it, then renamed), so a reader never sees half a file and a node killed
/// while writing leaves the previous version.
pub fn write_stats(path: &str, stats: &impl serde::Serialize) -> Result<(), NodeError> {
    let text = serde_json::to_string_pretty(stats).map_err(|e| NodeError(e.to_string()))?;
    replace_file(path, &(text + "\n")).map_err(|e| NodeError(format!("{path}: {e}")))
}

/// `text` into `path` beside it, then renamed over it: a reader never sees half a file.
fn replace_file(path: &str, text: &str) -> std::io::Result<()> {
    let partial = format!("{path}.partial");
    std::fs::write(&partial, text).and_then(|()| std::fs::rename(&partial, path))
}

/// Writes stats files on a thread of its own, so a real-time loop never waits for the disk (a
/// rename on a busy disk can take 100 ms). Each write hands over the newest text; a failure is
/// one line on stderr.
pub struct BackgroundStats {
    tx: std::sync::mpsc::Sender<(String, String)>,
}

impl BackgroundStats {
    pub fn new(node_name: &str) -> Result<Self, NodeError> {
        let (tx, rx) = channel::<(String, String)>();
        let name = node_name.to_string();
        std::thread::Builder::new()
            .name("stats-writer".into())
            .spawn(move || {
                while let Ok(mut job) = rx.recv() {
                    // Only the newest version of each file matters.
                    while let Ok(newer) = rx.try_recv() {
                        job = newer;
                    }
                    let (path, text) = job;
                    if let Err(e) = replace_file(&path, &text) {
                        let _ = writeln!(std::io::stderr(), "[WARN] [{name}]: {path}: {e}");
                    }
                }
            })?;
        Ok(BackgroundStats { tx })
    }

    pub fn write(&self, path: &str, stats: &impl serde::Serialize) {
        if let Ok(text) = serde_json::to_string_pretty(stats) {
            let _ = self.tx.send((path.to_string(), text + "\n"));
        }
    }
}

/// The most memory this process has held resident so far, KiB (`getrusage`'s `ru_maxrss`).
pub fn peak_rss_kib() -> Option<u64> {
    use nix::sys::resource::{UsageWho, getrusage};
    let usage = getrusage(UsageWho::RUSAGE_SELF).ok()?;
    Some(usage.max_rss().max(0) as u64)
}

/// Run a node's main function: any error is one line on stderr and exit code 2.
pub fn run_node(name: &str, main: impl FnOnce() -> Result<(), NodeError>) -> ! {
    match main() {
        Ok(()) => std::process::exit(0),
        Err(NodeError(msg)) => {
            // One line whatever the message quotes (a path with a line break, say).
            let _ = writeln!(
                std::io::stderr(),
                "{name}: error: {}",
                msg.replace('\n', "\\n").replace('\r', "\\r")
            );
            std::process::exit(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_environment_is_read_as_rcl_reads_it() {
        use DiscoveryRange::*;
        let env = |d, r, l| parse_dds_environment(d, r, l).map_err(|e| e.0);
        assert_eq!(env(None, None, None), Ok((0, Subnet)));
        assert_eq!(
            env(Some("42"), Some("localhost"), None),
            Ok((42, Localhost))
        );
        assert_eq!(
            env(Some(" 7 "), Some("SUBNET"), Some("1")),
            Ok((7, Localhost))
        );
        assert_eq!(env(Some(""), Some("OFF"), None), Ok((0, Localhost)));
        assert!(
            env(Some("233"), None, None)
                .unwrap_err()
                .contains("ROS_DOMAIN_ID")
        );
        assert!(env(Some("x"), None, None).unwrap_err().contains("0..232"));
        assert!(
            env(None, Some("LAN"), None)
                .unwrap_err()
                .contains("ROS_AUTOMATIC_DISCOVERY_RANGE")
        );
    }

    #[test]
    fn names_resolve_like_rcl() {
        assert_eq!(resolve_name("/", "plant", "gimbal/gyro"), "/gimbal/gyro");
        assert_eq!(
            resolve_name("/rig", "plant", "gimbal/gyro"),
            "/rig/gimbal/gyro"
        );
        assert_eq!(resolve_name("/rig", "plant", "/clock"), "/clock");
        assert_eq!(
            resolve_name("/rig/", "plant", "~/status"),
            "/rig/plant/status"
        );
    }
}
