//! The layer above the storage readers: which Imu topic to read, decoding its messages and
//! choosing the time stamps. Shared by MCAP and sqlite3 storage, single files and bags.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use eots_core::series::RateSeries;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::{CdrError, decode_cdr};

use crate::progress::Progress;
use crate::storage::{CDR, TopicDesc, check_format, log_time_ns};
use crate::{
    ReadError, ReadErrorKind, ReadOptions, ReadSeries, StampSource, StorageFile, StorageKind,
    mcap_storage, sqlite_storage,
};

/// Picks the topic to read: the one asked for, which must be an Imu topic in CDR, or else the
/// only Imu topic there is.
pub(crate) fn choose<'a>(
    topics: &'a [TopicDesc],
    wanted: Option<&str>,
) -> Result<&'a TopicDesc, ReadErrorKind> {
    let mut imu_topics: Vec<String> = topics
        .iter()
        .filter(|t| t.is_imu())
        .map(|t| t.name.clone())
        .collect();
    imu_topics.sort();
    imu_topics.dedup();
    let chosen = match wanted {
        Some(wanted) => match topics.iter().find(|t| t.name == wanted) {
            Some(topic) if topic.is_imu() => topic,
            Some(topic) => {
                return Err(ReadErrorKind::WrongType {
                    topic: topic.name.clone(),
                    type_name: if topic.type_name.is_empty() {
                        "of unknown type (no schema)".to_string()
                    } else {
                        topic.type_name.clone()
                    },
                });
            }
            None => {
                return Err(ReadErrorKind::UnknownTopic {
                    topic: wanted.to_string(),
                    imu_topics,
                });
            }
        },
        None => match imu_topics.as_slice() {
            [] => {
                let mut listed: Vec<String> = topics
                    .iter()
                    .map(|t| format!("{} ({})", t.name, type_label(t)))
                    .collect();
                listed.sort();
                listed.dedup();
                return Err(ReadErrorKind::NoImuTopic { topics: listed });
            }
            [only] => topics
                .iter()
                .find(|t| &t.name == only)
                .ok_or(ReadErrorKind::NoImuTopic { topics: Vec::new() })?,
            _ => return Err(ReadErrorKind::AmbiguousTopic { imu_topics }),
        },
    };
    check_format(chosen)?;
    Ok(chosen)
}

fn type_label(topic: &TopicDesc) -> String {
    let type_name = if topic.type_name.is_empty() {
        "no schema"
    } else {
        &topic.type_name
    };
    if topic.serialization_format == CDR {
        type_name.to_string()
    } else {
        format!("{type_name}, {}", topic.serialization_format)
    }
}

/// Angular rates and both clocks of one Imu topic, in storage order.
pub(crate) struct ImuSamples {
    topic: String,
    header_ns: Vec<i64>,
    log_ns: Vec<i64>,
    rates_rad_s: [Vec<f64>; 3],
    any_header_stamp: bool,
    /// First problem met; later messages of the topic are then skipped.
    error: Option<ReadErrorKind>,
    /// The messages themselves, when asked for.
    messages: Option<Vec<Vec<u8>>>,
}

impl ImuSamples {
    pub fn new(topic: &str, keep_messages: bool) -> Self {
        ImuSamples {
            topic: topic.to_string(),
            header_ns: Vec::new(),
            log_ns: Vec::new(),
            rates_rad_s: [Vec::new(), Vec::new(), Vec::new()],
            any_header_stamp: false,
            error: None,
            messages: keep_messages.then(Vec::new),
        }
    }

    pub fn len(&self) -> usize {
        self.header_ns.len()
    }

    /// Decodes one CDR message received at `log_time_ns`.
    pub fn push(&mut self, log_time_ns: i64, data: &[u8]) -> Result<(), ReadErrorKind> {
        let imu: Imu = decode_cdr(data).map_err(|error: CdrError| ReadErrorKind::Decode {
            topic: self.topic.clone(),
            index: self.len() as u64,
            error,
        })?;
        let stamp = imu.header.stamp;
        self.any_header_stamp |= !stamp.is_zero();
        self.header_ns.push(stamp.to_nanos());
        self.log_ns.push(log_time_ns);
        let v = imu.angular_velocity;
        for (axis, value) in self.rates_rad_s.iter_mut().zip([v.x, v.y, v.z]) {
            axis.push(value);
        }
        if let Some(messages) = self.messages.as_mut() {
            messages.push(data.to_vec());
        }
        Ok(())
    }

    /// Like [`Self::push`], but keeps the first problem for later instead of returning it: for
    /// topics read before we know which one will be chosen.
    pub fn push_or_keep_error(&mut self, log_time_ns: i64, data: &[u8]) {
        if self.error.is_none()
            && let Err(err) = self.push(log_time_ns, data)
        {
            self.error = Some(err);
        }
    }

    pub fn keep_error(&mut self, err: ReadErrorKind) {
        if self.error.is_none() {
            self.error = Some(err);
        }
    }

    /// The series with the stamps asked for, notes on any fallback, and the messages if kept.
    pub fn into_series(self, stamp: StampSource) -> Result<ReadSeries, ReadErrorKind> {
        if let Some(err) = self.error {
            return Err(err);
        }
        if self.header_ns.is_empty() {
            return Err(ReadErrorKind::NoSamples {
                what: format!("topic '{}'", self.topic),
            });
        }
        let mut notes = Vec::new();
        let t_ns = match stamp {
            StampSource::Log => self.log_ns,
            StampSource::Header if self.any_header_stamp => self.header_ns,
            StampSource::Header => {
                notes.push(format!(
                    "every header.stamp on {} is zero; using the bag's log (receive) time instead",
                    self.topic
                ));
                self.log_ns
            }
        };
        Ok(ReadSeries {
            source: self.topic,
            series: RateSeries {
                t_ns,
                rate_rad_s: self.rates_rad_s,
            },
            notes,
            messages: self.messages.unwrap_or_default(),
        })
    }
}

/// Reads the chosen Imu topic from the storage files of a bag (or a single file), in order.
///
/// The topic is chosen before reading any message when every file lists its topics cheaply
/// (sqlite3 always, MCAP when it has a summary), so a wrong `--topic` fails at once. Otherwise
/// every Imu topic is collected while streaming and the choice is made at the end.
pub(crate) fn read_bag(
    bag_path: &Path,
    files: &[StorageFile],
    opts: &ReadOptions,
    progress: &mut Progress,
) -> Result<ReadSeries, ReadError> {
    let mut listed = Some(Vec::new());
    for file in files {
        let topics = match file.kind {
            StorageKind::Mcap => mcap_storage::summary_topics(&file.path),
            StorageKind::Sqlite3 => Some(sqlite_storage::topics(&file.path)?),
        };
        match (topics, listed.as_mut()) {
            (Some(topics), Some(all)) => all.extend(topics),
            _ => listed = None,
        }
    }
    let wanted = opts.topic.as_deref();
    let chosen = match &listed {
        Some(topics) => Some(
            choose(topics, wanted)
                .map_err(|kind| ReadError::new(bag_path, kind))?
                .name
                .clone(),
        ),
        None => None,
    };

    let total: u64 = files
        .iter()
        .map(|f| std::fs::metadata(&f.path).map_or(0, |m| m.len()))
        .sum();
    progress.set_total(total);

    // With the topic known there is one accumulator; otherwise one per Imu topic met.
    let keep = opts.keep_messages;
    let mut chosen_samples = chosen.as_deref().map(|t| ImuSamples::new(t, keep));
    let mut candidates: BTreeMap<String, ImuSamples> = BTreeMap::new();
    let mut seen: Vec<TopicDesc> = Vec::new();
    for file in files {
        match file.kind {
            StorageKind::Mcap => {
                let mut seen_channels = HashSet::new();
                mcap_storage::stream(&file.path, progress, &mut |channel, log_time, data| {
                    if seen_channels.insert(channel.id) {
                        seen.push(mcap_storage::topic_desc(channel));
                    }
                    let topic = channel.topic.as_str();
                    let not_cdr = || ReadErrorKind::UnsupportedSerialization {
                        topic: topic.to_string(),
                        format: channel.message_encoding.clone(),
                    };
                    match chosen_samples.as_mut() {
                        Some(acc) if acc.topic == topic => {
                            if channel.message_encoding != CDR {
                                return Err(not_cdr());
                            }
                            // The name was chosen from every file; in this one it may carry
                            // another type (a split bag recorded across a change).
                            let type_name = mcap_storage::schema_name(channel);
                            if !type_name.is_empty() && type_name != Imu::TYPE_NAME {
                                return Err(ReadErrorKind::WrongType {
                                    topic: topic.to_string(),
                                    type_name: type_name.to_string(),
                                });
                            }
                            let t = log_time_ns(topic, acc.len(), log_time)?;
                            acc.push(t, data)
                        }
                        Some(_) => Ok(()),
                        None if mcap_storage::schema_name(channel) != Imu::TYPE_NAME => Ok(()),
                        None => {
                            if !candidates.contains_key(topic) {
                                candidates.insert(topic.to_string(), ImuSamples::new(topic, keep));
                            }
                            if let Some(acc) = candidates.get_mut(topic) {
                                if channel.message_encoding != CDR {
                                    acc.keep_error(not_cdr());
                                }
                                match log_time_ns(topic, acc.len(), log_time) {
                                    Ok(t) => acc.push_or_keep_error(t, data),
                                    Err(err) => acc.keep_error(err),
                                }
                            }
                            Ok(())
                        }
                    }
                })?;
            }
            StorageKind::Sqlite3 => {
                let topics = sqlite_storage::topics(&file.path)?;
                seen.extend(topics.iter().cloned());
                // `stream` reads every row of a name; a name listed twice is read once.
                let mut done = HashSet::new();
                for topic in &topics {
                    if !done.insert(topic.name.as_str()) {
                        continue;
                    }
                    let acc = match chosen_samples.as_mut() {
                        Some(_) if !topic.is_imu() && chosen.as_deref() == Some(&topic.name) => {
                            return Err(ReadError::new(
                                &file.path,
                                ReadErrorKind::WrongType {
                                    topic: topic.name.clone(),
                                    type_name: topic.type_name.clone(),
                                },
                            ));
                        }
                        Some(acc) if acc.topic == topic.name => acc,
                        Some(_) => continue,
                        None if !topic.is_imu() => continue,
                        None => candidates
                            .entry(topic.name.clone())
                            .or_insert_with(|| ImuSamples::new(&topic.name, keep)),
                    };
                    sqlite_storage::stream(&file.path, &topic.name, progress, &mut |t, data| {
                        acc.push(t, data)
                    })?;
                }
            }
        }
        progress.next_file();
    }

    let acc = match chosen_samples {
        Some(acc) => acc,
        None => {
            let name = choose(&seen, wanted)
                .map_err(|kind| ReadError::new(bag_path, kind))?
                .name
                .clone();
            candidates
                .remove(&name)
                .unwrap_or_else(|| ImuSamples::new(&name, keep))
        }
    };
    acc.into_series(opts.stamp)
        .map_err(|kind| ReadError::new(bag_path, kind))
}
