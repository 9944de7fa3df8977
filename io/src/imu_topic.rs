//! The layer above the storage readers: which Imu topic to read, decoding its messages and
//! choosing the time stamps. Shared by MCAP and sqlite3 storage, single files and bags.

use std::collections::BTreeMap;
use std::path::Path;

use eots_core::series::RateSeries;
use eots_msgs::builtin_interfaces::Time;
use eots_msgs::eots_msgs::ImuBatch;
use eots_msgs::sensor_msgs::Imu;
use eots_msgs::{CdrError, decode_cdr, encode_cdr};

use crate::progress::Progress;
use crate::storage::{CDR, StorageReader, TopicDesc, check_format};
use crate::{ReadError, ReadErrorKind, ReadOptions, ReadSeries, StampSource};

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

    /// Decodes one CDR message of `topic` received at `log_time_ns`: an Imu, or each sample
    /// of an ImuBatch in turn.
    pub fn push(
        &mut self,
        topic: &TopicDesc,
        log_time_ns: i64,
        data: &[u8],
    ) -> Result<(), ReadErrorKind> {
        if !topic.is_imu_batch() {
            return self.push_imu(log_time_ns, data);
        }
        let index = self.len() as u64;
        let batch: ImuBatch = decode_cdr(data).map_err(|error| ReadErrorKind::DecodeAs {
            topic: self.topic.clone(),
            type_name: ImuBatch::TYPE_NAME.into(),
            index,
            error,
        })?;
        let samples = batch.samples().ok_or_else(|| ReadErrorKind::BadBatch {
            topic: self.topic.clone(),
            index,
        })?;
        // One receive time for the batch: each sample's is that one moved by the sample's
        // place in the batch (its stamp less the first's), so log times stay apart and in order.
        let first_ns = samples.first().map(|s| s.header.stamp.to_nanos());
        for imu in &samples {
            let offset_ns = imu.header.stamp.to_nanos() - first_ns.unwrap_or(0);
            let v = &imu.angular_velocity;
            self.add(imu.header.stamp, log_time_ns + offset_ns, [v.x, v.y, v.z]);
            if let Some(messages) = self.messages.as_mut() {
                messages.push(encode_cdr(imu));
            }
        }
        Ok(())
    }

    /// One sample: its stamp, receive time and rate.
    fn add(&mut self, stamp: Time, log_time_ns: i64, rate: [f64; 3]) {
        self.any_header_stamp |= !stamp.is_zero();
        self.header_ns.push(stamp.to_nanos());
        self.log_ns.push(log_time_ns);
        for (axis, value) in self.rates_rad_s.iter_mut().zip(rate) {
            axis.push(value);
        }
    }

    /// One Imu: the stamp and the rate read from their places where the message is well
    /// formed, else the full decoder (and its error).
    fn push_imu(&mut self, log_time_ns: i64, data: &[u8]) -> Result<(), ReadErrorKind> {
        let (stamp, rate) = match Imu::stamp_and_rate_from_cdr(data) {
            Some(read) => read,
            None => {
                let imu: Imu =
                    decode_cdr(data).map_err(|error: CdrError| ReadErrorKind::Decode {
                        topic: self.topic.clone(),
                        index: self.len() as u64,
                        error,
                    })?;
                let v = imu.angular_velocity;
                (imu.header.stamp, [v.x, v.y, v.z])
            }
        };
        self.add(stamp, log_time_ns, rate);
        if let Some(messages) = self.messages.as_mut() {
            messages.push(data.to_vec());
        }
        Ok(())
    }

    /// Like [`Self::push`], but keeps the first problem for later instead of returning it: for
    /// topics read before we know which one will be chosen.
    pub fn push_or_keep_error(&mut self, topic: &TopicDesc, log_time_ns: i64, data: &[u8]) {
        if self.error.is_none()
            && let Err(err) = self.push(topic, log_time_ns, data)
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
    files: &mut [Box<dyn StorageReader + '_>],
    opts: &ReadOptions,
    progress: &mut Progress,
) -> Result<ReadSeries, ReadError> {
    let mut declared = Vec::with_capacity(files.len());
    for file in files.iter_mut() {
        declared.push(file.declared_topics()?);
    }
    let listed: Option<Vec<TopicDesc>> = declared
        .iter()
        .cloned()
        .collect::<Option<Vec<_>>>()
        .map(|all| all.into_iter().flatten().collect());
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
    // The name was chosen from every file; one of them may declare it with another type (a
    // split bag recorded across a change).
    if let Some(name) = &chosen {
        for (file, topics) in files.iter().zip(&declared) {
            if let Some(other) = topics
                .iter()
                .flatten()
                .find(|t| &t.name == name && !t.type_name.is_empty() && !t.is_imu())
            {
                return Err(ReadError::new(file.name(), wrong_type(other)));
            }
        }
    }
    progress.set_total(files.iter().map(|f| f.len_bytes()).sum());

    // With the topic known there is one accumulator; otherwise one per Imu topic met.
    let keep = opts.keep_messages;
    let mut chosen_samples = chosen.as_deref().map(|t| ImuSamples::new(t, keep));
    let mut candidates: BTreeMap<String, ImuSamples> = BTreeMap::new();
    let mut seen: Vec<TopicDesc> = Vec::new();
    for file in files.iter_mut() {
        let read_it = |t: &TopicDesc| match chosen.as_deref() {
            Some(name) => t.name == name,
            None => t.is_imu(),
        };
        let met = file.read_messages(
            &read_it,
            progress,
            &mut |topic, t, data| match chosen_samples.as_mut() {
                Some(acc) => {
                    check_format(topic)?;
                    if !topic.type_name.is_empty() && !topic.is_imu() {
                        return Err(wrong_type(topic));
                    }
                    acc.push(topic, t, data)
                }
                None => {
                    let acc = candidates
                        .entry(topic.name.clone())
                        .or_insert_with(|| ImuSamples::new(&topic.name, keep));
                    if let Err(err) = check_format(topic) {
                        acc.keep_error(err);
                    }
                    acc.push_or_keep_error(topic, t, data);
                    Ok(())
                }
            },
        )?;
        seen.extend(met);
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

fn wrong_type(topic: &TopicDesc) -> ReadErrorKind {
    ReadErrorKind::WrongType {
        topic: topic.name.clone(),
        type_name: topic.type_name.clone(),
    }
}
