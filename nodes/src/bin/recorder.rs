//! Records topics of the suite to a rosbag2-compatible MCAP (zstd chunks, `metadata.yaml` beside
//! it): `ros2 bag info/play`, Foxglove and the Python bag readers open it. SIGINT/SIGTERM
//! finish the file; until then it is `<path>.partial`. With `max_bag_size_bytes` or
//! `max_bag_duration_s` the bag is split like `ros2 bag record --max-bag-size/--max-bag-duration`.
//! A full disk ends the recording with one error line; the file is closed at its last complete
//! chunk and stays readable. A recorder started on a bag that already has files (it restarted
//! after a crash or a kill) goes on in a new file of the same bag: an unfinished file is saved
//! by recovery first, nothing is overwritten, and `metadata.yaml` lists every file.
//!
//! Messages are taken typed and re-encoded: our CDR is byte-identical to ROS's (tested against
//! rclpy), and every recorded type is checked on the way in. Every sample's DDS sequence number
//! is checked per publisher, so a lost sample shows as a gap in the counts it reports (and in
//! the `stats_path` JSON, with its peak memory).

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use eots_io::{
    BagWriter, BagWriterOptions, Durability, History, OfferedQos, Reliability, SplitPolicy, TopicId,
};
use eots_msgs::RosMessage;
use eots_msgs::eots_msgs::{IdentificationSample, ImuBatch, LosError, LosStatistics, PsdFrame};
use eots_msgs::geometry_msgs::Vector3Stamped;
use eots_msgs::rosgraph_msgs::Clock;
use eots_msgs::sensor_msgs::{Imu, JointState};
use eots_msgs::std_msgs::Float64MultiArray;
use eots_nodes::contract::reports::{RecorderStats, TopicReport};
use eots_nodes::contract::topics;
use eots_nodes::params::{self, ParamSpec};
use eots_nodes::runtime::{NodeError, RosNode, peak_rss_kib, run_node, write_stats};
use eots_nodes::sim_time::wall_ns;
use eots_nodes::wait::Waiter;
use ros2_client::dds::rustdds::DomainParticipant;
use ros2_client::ros2::QosPolicies;
use ros2_client::{Gid, MessageInfo, ParameterValue, QosProfile};

const NAME: &str = "recorder";

/// The suite's topic that `name` resolves to in this node's namespace, if any.
fn suite_topic_of(node: &RosNode, name: &str) -> Option<&'static topics::SuiteTopic> {
    let resolved = node.resolve(name);
    topics::SUITE
        .iter()
        .find(|t| node.resolve(t.name) == resolved)
}

/// rosbag2's smallest `--max-bag-size`.
const MIN_SPLIT_BYTES: i64 = 86_016;

fn specs() -> Vec<ParamSpec> {
    vec![
        params::string(
            "path",
            "bags/recording.mcap",
            "MCAP file to write (its folder gets metadata.yaml); split bags number it name_0.mcap, name_1.mcap, ...",
        ),
        params::strings(
            "topics",
            &[],
            "topics to record, NAME or NAME:pkg/msg/Type (empty: the suite's loop topics)",
        ),
        params::integer(
            "max_bag_size_bytes",
            0,
            "start a new file once one holds this many bytes (0: no size split; else at least 86016, as rosbag2)",
        )
        .constraints("0 or at least 86016"),
        params::double(
            "max_bag_duration_s",
            0.0,
            "start a new file once one spans this many seconds (0: no duration split; else at least 1)",
        )
        .range(0.0, 1e9)
        .constraints("0 or at least 1"),
        params::string(
            "stats_path",
            "",
            "JSON file written at exit: per-topic counts and DDS sequence gaps, files, peak RSS",
        ),
    ]
}

fn validate(name: &str, value: &ParameterValue) -> Result<(), String> {
    match (name, value) {
        ("path", ParameterValue::String(p)) if !p.ends_with(".mcap") => {
            Err(format!("parameter 'path' must end in .mcap, got {p:?}"))
        }
        ("max_bag_size_bytes", ParameterValue::Integer(n)) if *n != 0 && *n < MIN_SPLIT_BYTES => {
            Err(format!(
                "parameter 'max_bag_size_bytes' must be 0 (no split) or at least {MIN_SPLIT_BYTES}, got {n}"
            ))
        }
        ("max_bag_duration_s", ParameterValue::Double(s)) if !(*s == 0.0 || *s >= 1.0) => Err(
            format!("parameter 'max_bag_duration_s' must be 0 (no split) or at least 1 s, got {s}"),
        ),
        _ => Ok(()),
    }
}

/// What one topic received ([`TopicReport`]), and the last DDS sequence number of each of its
/// publishers, which tells what it missed.
#[derive(Debug, Default)]
struct TopicTally {
    report: TopicReport,
    last_sequence: HashMap<Gid, i64>,
}

impl TopicTally {
    fn note(&mut self, info: &MessageInfo) {
        let r = &mut self.report;
        r.received += 1;
        let seq = info.sequence_number();
        match self.last_sequence.insert(info.publisher_gid(), seq) {
            Some(last) if seq > last + 1 => r.dds_sequence_gaps += (seq - last - 1) as u64,
            Some(_) => {}
            None => r.publishers = self.last_sequence.len(),
        }
    }
}

/// One recorded topic: drains its subscription into the bag. With `closing`, a topic that got no
/// sample is still added to the bag, so `metadata.yaml` lists every recorded topic.
type Drain = Box<dyn FnMut(&mut BagWriter, &mut TopicTally, bool) -> Result<(), NodeError>>;

/// What a recorded topic's channel says its publisher offered, as rosbag2 records it: the QoS
/// discovery reports for the topic's first publisher (reliability and durability; DDS discovery
/// carries no history, so `history: unknown`, depth 0, as rosbag2 writes for a discovered
/// publisher), else, for a topic no publisher was seen on, the QoS the suite's table says its
/// publisher offers (`fallback`).
struct OfferLookup {
    participant: DomainParticipant,
    dds_topic: String,
    fallback: OfferedQos,
}

impl OfferLookup {
    fn offered(&self) -> OfferedQos {
        self.participant
            .discovered_writers()
            .iter()
            .find(|w| w.publication_topic_data.topic_name == self.dds_topic)
            .map(|w| offered_from_discovery(&w.publication_topic_data.qos()))
            .unwrap_or(self.fallback)
    }
}

fn offered_from_discovery(q: &QosPolicies) -> OfferedQos {
    use ros2_client::ros2::policy;
    OfferedQos {
        // A writer that announces no reliability is reliable (DDS default for writers).
        reliability: match q.reliability() {
            Some(policy::Reliability::BestEffort) => Reliability::BestEffort,
            _ => Reliability::Reliable,
        },
        durability: match q.durability() {
            None | Some(policy::Durability::Volatile) => Durability::Volatile,
            // rosbag2 has no transient or persistent: both keep history for late joiners.
            Some(_) => Durability::TransientLocal,
        },
        history: match q.history() {
            Some(policy::History::KeepLast { depth }) => History::KeepLast {
                depth: depth.max(0) as u32,
            },
            Some(policy::History::KeepAll) => History::KeepAll,
            None => History::Unknown,
        },
    }
}

/// How many samples of a topic the recorder's reader holds between two drains.
const READER_DEPTH: usize = 10_000;

/// A topic to record and how.
struct Recorded<'a> {
    name: &'a str,
    /// The subscription's QoS.
    reader: QosProfile,
    /// What the suite's publisher of the topic offers (rclcpp's default for a topic that is not
    /// the suite's), for the bag when no publisher was discovered.
    fallback: OfferedQos,
}

fn recorder_for<M: RosMessage + 'static>(
    node: &mut RosNode,
    waiter: &mut Waiter,
    rec: &Recorded,
) -> Result<Drain, NodeError> {
    let mut sub = node.subscription::<M>(rec.name, M::TYPE_NAME, rec.reader.clone())?;
    waiter.watch(&mut sub)?;
    let resolved = node.resolve(rec.name);
    let offer = OfferLookup {
        participant: node.domain_participant(),
        dds_topic: format!("rt{resolved}"),
        fallback: rec.fallback,
    };
    // The channel is made at the first sample, once its publisher has been discovered.
    let mut id: Option<TopicId> = None;
    Ok(Box::new(
        move |bag: &mut BagWriter, tally: &mut TopicTally, closing: bool| {
            loop {
                match sub.take() {
                    Ok(Some((msg, info))) => {
                        let log_ns = wall_ns();
                        // rosbag2 records the publisher's send time as publish time.
                        let publish_ns = info
                            .source_timestamp()
                            .map(|t| t.to_nanos())
                            .filter(|t| *t >= 0)
                            .unwrap_or(log_ns);
                        tally.note(&info);
                        let topic = match id {
                            Some(id) => id,
                            None => *id.insert(bag.add_topic::<M>(&resolved, offer.offered())?),
                        };
                        bag.write(topic, log_ns, publish_ns, &msg)?;
                    }
                    Ok(None) => break,
                    Err(e) => {
                        return Err(NodeError(format!("cannot take a sample: {e:?}")));
                    }
                }
            }
            if closing && id.is_none() {
                id = Some(bag.add_topic::<M>(&resolved, offer.offered())?);
            }
            Ok(())
        },
    ))
}

/// Drains every topic into the bag; the first failure, named by its topic.
fn drain_all(
    drains: &mut [(Drain, TopicTally)],
    bag: &mut BagWriter,
    closing: bool,
) -> Option<String> {
    for (drain, tally) in drains.iter_mut() {
        if let Err(e) = drain(bag, tally, closing) {
            return Some(format!("{}: {}", tally.report.name, e.0));
        }
    }
    None
}

fn main() {
    run_node(NAME, run)
}

fn run() -> Result<(), NodeError> {
    // A file-size limit must fail the write (and seal the bag), not kill the process.
    // (Any handler does: the write then fails with EFBIG. signal-hook's is safe code.)
    signal_hook::flag::register(
        signal_hook::consts::SIGXFSZ,
        Arc::new(std::sync::atomic::AtomicBool::new(false)),
    )
    .map_err(|e| NodeError(format!("cannot handle SIGXFSZ: {e}")))?;
    let mut node = RosNode::start(NAME, &specs(), Arc::new(validate))?;
    let path = node.param_string("path");
    let mut wanted = node.param_strings("topics");
    if wanted.is_empty() {
        wanted = topics::LOOP_TOPICS.map(str::to_string).to_vec();
    }
    let file = Path::new(&path);
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| NodeError(format!("{}: {e}", dir.display())))?;
    }
    let max_bytes = node.param_i64("max_bag_size_bytes");
    let max_s = node.param_f64("max_bag_duration_s");
    // Never over an earlier writer's files: a restarted recorder goes on after them.
    let earlier = eots_io::earlier_files(file)?;
    for (partial, kept, lost) in &earlier.recovered {
        node.warn(&format!(
            "{} was left unfinished (its recorder was killed): {kept} messages saved into the bag, {lost} lost with it",
            partial.display()
        ));
    }
    if !earlier.files.is_empty() {
        node.warn(&format!(
            "the bag already holds {} file(s) ({} messages): going on in a new file after them",
            earlier.files.len(),
            earlier
                .files
                .iter()
                .map(|f| f.file.message_count)
                .sum::<u64>()
        ));
    }
    let mut bag = BagWriter::create(
        file,
        BagWriterOptions {
            rosbag2_metadata_dir: file.parent().map(Path::to_path_buf),
            split: SplitPolicy {
                max_file_bytes: (max_bytes > 0).then_some(max_bytes as u64),
                max_file_duration_ns: (max_s > 0.0).then_some((max_s * 1e9) as i64),
            },
            earlier,
            ..Default::default()
        },
    )?;
    let mut waiter = Waiter::new()?;
    let mut drains: Vec<(Drain, TopicTally)> = Vec::new();
    for entry in &wanted {
        let (name, type_name) = match entry.split_once(':') {
            Some((n, t)) => (n.to_string(), t.to_string()),
            None => {
                let t = suite_topic_of(&node, entry)
                    .map(|t| t.type_name.to_string())
                    .ok_or_else(|| NodeError(format!("topic {entry}: not a topic of the suite; give its type as {entry}:pkg/msg/Type")))?;
                (entry.clone(), t)
            }
        };
        // What the suite's publisher offers on this time base: the reader asks for all of it,
        // and the bag names it for a topic whose publisher the recorder never sees. Any other
        // topic: a volatile reader, and rclcpp's default publisher QoS.
        let offered = suite_topic_of(&node, &name)
            .filter(|t| t.type_name == type_name)
            .map(|t| (t.offered)(node.use_sim_time()));
        let (fallback, reader) = match &offered {
            Some(q) => (topics::bag_qos(q), topics::reader_of(q, READER_DEPTH)),
            None => (OfferedQos::default(), topics::reliable_reader(READER_DEPTH)),
        };
        let rec = Recorded {
            name: &name,
            reader,
            fallback,
        };
        let drain = match type_name.as_str() {
            Imu::TYPE_NAME => recorder_for::<Imu>(&mut node, &mut waiter, &rec)?,
            ImuBatch::TYPE_NAME => recorder_for::<ImuBatch>(&mut node, &mut waiter, &rec)?,
            JointState::TYPE_NAME => recorder_for::<JointState>(&mut node, &mut waiter, &rec)?,
            Float64MultiArray::TYPE_NAME => {
                recorder_for::<Float64MultiArray>(&mut node, &mut waiter, &rec)?
            }
            LosError::TYPE_NAME => recorder_for::<LosError>(&mut node, &mut waiter, &rec)?,
            Vector3Stamped::TYPE_NAME => {
                recorder_for::<Vector3Stamped>(&mut node, &mut waiter, &rec)?
            }
            LosStatistics::TYPE_NAME => {
                recorder_for::<LosStatistics>(&mut node, &mut waiter, &rec)?
            }
            PsdFrame::TYPE_NAME => recorder_for::<PsdFrame>(&mut node, &mut waiter, &rec)?,
            IdentificationSample::TYPE_NAME => {
                recorder_for::<IdentificationSample>(&mut node, &mut waiter, &rec)?
            }
            Clock::TYPE_NAME => recorder_for::<Clock>(&mut node, &mut waiter, &rec)?,
            other => {
                return Err(NodeError(format!(
                    "topic {name}: type {other} cannot be recorded (known: {})",
                    topics::SUITE
                        .iter()
                        .map(|t| t.type_name)
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        };
        let tally = TopicTally {
            report: TopicReport {
                name: node.resolve(&name),
                type_name,
                ..Default::default()
            },
            ..Default::default()
        };
        drains.push((drain, tally));
    }
    node.info(&format!("recording {} topics to {path}", drains.len()));
    let started = Instant::now();
    let mut failed = None;
    while node.running() && failed.is_none() {
        waiter.wait(Duration::from_millis(50));
        failed = drain_all(&mut drains, &mut bag, false);
    }
    // Whatever arrived while stopping is still written, then the file is completed.
    if failed.is_none() {
        std::thread::sleep(Duration::from_millis(100));
        failed = drain_all(&mut drains, &mut bag, true);
    }
    let finished = bag.finish();
    let tallies: Vec<TopicReport> = drains.into_iter().map(|(_, t)| t.report).collect();
    let gaps: u64 = tallies.iter().map(|t| t.dds_sequence_gaps).sum();
    // A failed write is reported by `finish`, which says what the file kept.
    let error = match (&finished, failed) {
        (Err(e), _) => Some(e.to_string()),
        (Ok(_), Some(e)) => Some(e),
        (Ok(_), None) => None,
    };
    let counts: Vec<String> = tallies
        .iter()
        .map(|t| format!("{} {} ({} gaps)", t.name, t.received, t.dds_sequence_gaps))
        .collect();
    let stats = RecorderStats {
        topics: tallies,
        message_count: finished.as_ref().map_or(0, |s| s.message_count),
        files: finished.as_ref().map_or_else(
            |_| Vec::new(),
            |s| {
                s.files
                    .iter()
                    .map(|f| f.path.display().to_string())
                    .collect()
            },
        ),
        bytes: finished.as_ref().map_or(0, |s| s.bytes),
        wall_s: started.elapsed().as_secs_f64(),
        peak_rss_kib: peak_rss_kib(),
        error: error.clone(),
    };
    if let Ok(summary) = &finished {
        node.info(&format!(
            "wrote {} in {} file(s) ({} messages, {} bytes, peak RSS {} KiB): {}",
            path,
            summary.files.len(),
            summary.message_count,
            summary.bytes,
            stats.peak_rss_kib.unwrap_or(0),
            counts.join(", ")
        ));
    }
    if gaps > 0 {
        node.warn(&format!(
            "{gaps} samples never arrived (DDS sequence gaps): {}",
            counts.join(", ")
        ));
    }
    let stats_path = node.param_string("stats_path");
    if !stats_path.is_empty() {
        write_stats(&stats_path, &stats)?;
    }
    match error {
        Some(e) => Err(NodeError(format!("recording stopped: {e}"))),
        None => Ok(()),
    }
}
