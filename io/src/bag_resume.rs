//! Going on with a bag another writer left: a recorder that restarted after a crash, a SIGKILL
//! or a full disk. Nothing already in the bag is overwritten or cut: every file the bag has
//! stays, an unfinished one (`*.mcap.partial`) is first saved into its final name by recovery,
//! and the new writer's files are numbered after the last (`stem_N.mcap`). `metadata.yaml` then
//! lists the earlier files first and counts their messages.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::bag_writer::{EarlierFile, EarlierTopic, FileSummary, Resumption};
use crate::guard::guarded;
use crate::partial::partial_path;
use crate::qos::OfferedQos;
use crate::recover::recover_mcap;
use crate::{ReadErrorKind, WriteError};

/// The storage files of the bag `path` names (`dir/stem.mcap`): `stem.mcap` and `stem_N.mcap`,
/// each finished or `.partial`, with the index it sorts by (`None` for the unsplit name).
fn bag_files(path: &Path) -> Result<Vec<(Option<usize>, PathBuf)>, WriteError> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let stem = path
        .file_stem()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => {
            return Err(WriteError::Io {
                path: dir.to_path_buf(),
                source,
            });
        }
    };
    let mut found = BTreeMap::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        let name = name.strip_suffix(".partial").unwrap_or(&name);
        let Some(base) = name.strip_suffix(&ext) else {
            continue;
        };
        let index = if base == stem {
            None
        } else {
            match base
                .strip_prefix(&stem)
                .and_then(|rest| rest.strip_prefix('_'))
                .and_then(|n| n.parse::<usize>().ok())
            {
                Some(n) => Some(n),
                None => continue,
            }
        };
        found.insert(index, dir.join(name));
    }
    Ok(found.into_iter().collect())
}

/// Prepares going on with the bag at `path`: saves each unfinished file into its final name
/// (the `.partial` is removed only once its recovered copy is complete and synced), reads the
/// summary of every complete file, and picks the index of the next file. An empty
/// [`Resumption`] when the bag has no files yet.
pub fn earlier_files(path: &Path) -> Result<Resumption, WriteError> {
    let mut out = Resumption::default();
    for (index, final_path) in bag_files(path)? {
        let partial = partial_path(&final_path);
        if !final_path.exists() && partial.exists() {
            let report = recover_mcap(&partial, &final_path).map_err(|e| WriteError::Io {
                path: partial.clone(),
                source: std::io::Error::other(format!("cannot save the unfinished file: {e}")),
            })?;
            let io_err = |path: &Path| {
                let path = path.to_path_buf();
                move |source| WriteError::Io { path, source }
            };
            std::fs::remove_file(&partial).map_err(io_err(&partial))?;
            out.recovered
                .push((partial, report.message_count, report.dropped_message_count));
        }
        if final_path.exists() {
            out.files.push(read_earlier(&final_path)?);
        }
        out.next_index = out.next_index.max(index.map_or(1, |i| i + 1));
    }
    Ok(out)
}

/// What a complete MCAP of ours (or rosbag2's) holds: per-topic counts and time bounds, from
/// its summary section, or by reading it through when it has none (a file closed at its last
/// complete chunk on a full disk ends with its footer alone).
fn read_earlier(path: &Path) -> Result<EarlierFile, WriteError> {
    let unreadable = |why: String| WriteError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(format!("an earlier file of the bag is unreadable: {why}")),
    };
    let bytes = std::fs::read(path).map_err(|source| WriteError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let summary = guarded("mcap", || mcap::Summary::read(&bytes))
        .map_err(|e: ReadErrorKind| unreadable(e.to_string()))?
        .map_err(|e| unreadable(e.to_string()))?;
    // topic -> (type, hash, qos yaml, count); time bounds.
    let mut topics: BTreeMap<String, (String, String, Option<String>, u64)> = BTreeMap::new();
    let mut bounds: Option<(i64, i64)> = None;
    let mut widen = |start: i64, end: i64| {
        bounds = Some(bounds.map_or((start, end), |(s, e)| (s.min(start), e.max(end))));
    };
    let describe = |channel: &mcap::Channel<'_>| {
        (
            channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            channel
                .metadata
                .get("topic_type_hash")
                .cloned()
                .unwrap_or_default(),
            channel.metadata.get("offered_qos_profiles").cloned(),
        )
    };
    match summary
        .as_ref()
        .and_then(|s| s.stats.as_ref().map(|st| (s, st)))
    {
        Some((summary, stats)) => {
            for (id, channel) in &summary.channels {
                let (ty, hash, qos) = describe(channel);
                let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                topics
                    .entry(channel.topic.clone())
                    .or_insert((ty, hash, qos, 0))
                    .3 += n;
            }
            if stats.message_count > 0 {
                widen(
                    stats.message_start_time as i64,
                    stats.message_end_time as i64,
                );
            }
        }
        None => {
            let scanned = guarded("mcap", || -> Result<(), mcap::McapError> {
                for message in mcap::MessageStream::new(&bytes)? {
                    let message = message?;
                    let (ty, hash, qos) = describe(&message.channel);
                    topics
                        .entry(message.channel.topic.clone())
                        .or_insert((ty, hash, qos, 0))
                        .3 += 1;
                    widen(message.log_time as i64, message.log_time as i64);
                }
                Ok(())
            });
            scanned
                .map_err(|e: ReadErrorKind| unreadable(e.to_string()))?
                .map_err(|e| unreadable(e.to_string()))?;
        }
    }
    let topics: Vec<EarlierTopic> = topics
        .into_iter()
        .map(
            |(name, (type_name, type_hash, qos, message_count))| EarlierTopic {
                name,
                type_name,
                type_hash,
                qos: qos
                    .as_deref()
                    .map(OfferedQos::from_rosbag2_yaml)
                    .unwrap_or_default(),
                message_count,
            },
        )
        .collect();
    Ok(EarlierFile {
        file: FileSummary {
            path: path.to_path_buf(),
            message_count: topics.iter().map(|t| t.message_count).sum(),
            start_ns: bounds.map(|b| b.0),
            end_ns: bounds.map(|b| b.1),
            bytes: bytes.len() as u64,
        },
        topics,
    })
}
