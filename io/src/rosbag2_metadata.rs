//! rosbag2's `metadata.yaml`: which storage files make up a bag, in order, when reading; the
//! whole file, as rosbag2 Jazzy writes it (version 9), when writing.
//!
//! Only the fields we need are parsed, and leniently: metadata versions 1 to 9 differ in many
//! fields we ignore (`offered_qos_profiles` is a YAML string before version 9 and a list from
//! 9 on, `type_description_hash` appeared in 7, `files` in 5...), so unknown or differently
//! shaped fields must not make a bag unreadable. The topics are read from the storage files
//! themselves, which are the truth when the two disagree.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::detect::{MCAP_MAGIC, SQLITE_MAGIC, io_error};
use crate::partial::write_file_atomically;
use crate::qos::{OfferedQos, QosProfile};
use crate::{ReadError, ReadErrorKind, StorageFile, StorageKind, WriteError};

#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagfileInformation,
}

#[derive(Debug, Deserialize)]
struct BagfileInformation {
    #[serde(default)]
    version: Option<u32>,
    #[serde(default)]
    storage_identifier: Option<String>,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: Option<String>,
    #[serde(default)]
    compression_mode: Option<String>,
}

/// The storage files of the bag in `dir`, in the order metadata.yaml lists them.
pub(crate) fn storage_files(dir: &Path) -> Result<Vec<StorageFile>, ReadError> {
    let meta_path = dir.join("metadata.yaml");
    let text = std::fs::read_to_string(&meta_path).map_err(|err| io_error(&meta_path, err))?;
    let bad = |problem: String| ReadError::new(&meta_path, ReadErrorKind::Metadata(problem));
    let info = serde_yaml_ng::from_str::<MetadataFile>(&text)
        .map_err(|err| bad(err.to_string()))?
        .rosbag2_bagfile_information;

    let mode = info.compression_mode.unwrap_or_default();
    let compression = info.compression_format.unwrap_or_default();
    if !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
        return Err(ReadError::new(
            &meta_path,
            ReadErrorKind::CompressedBag {
                what: format!("{compression} compression per {mode}"),
            },
        ));
    }
    if info.relative_file_paths.is_empty() {
        return Err(bad("relative_file_paths lists no storage file".to_string()));
    }
    let version = info.version.unwrap_or(0);
    let storage = info.storage_identifier.unwrap_or_default();

    info.relative_file_paths
        .iter()
        .map(|listed| {
            let path = resolve(dir, listed, version).ok_or_else(|| {
                ReadError::new(
                    &meta_path,
                    ReadErrorKind::MissingBagFile {
                        listed: listed.clone(),
                    },
                )
            })?;
            let kind = storage_kind(&path, &storage)?;
            Ok(StorageFile { path, kind })
        })
        .collect()
}

/// Where a listed file is. rosbag2 before metadata version 4 listed paths relative to the
/// bag's parent (`bag/bag_0.db3`), later ones relative to the bag; a renamed or moved bag
/// breaks the former, so like rosbag2's reader we also look for the bare file name in the bag.
fn resolve(dir: &Path, listed: &str, version: u32) -> Option<PathBuf> {
    let listed_path = Path::new(listed);
    let mut candidates = Vec::new();
    if listed_path.is_absolute() {
        candidates.push(listed_path.to_path_buf());
    } else {
        if version < 4
            && let Some(parent) = dir.parent()
        {
            candidates.push(parent.join(listed_path));
        }
        candidates.push(dir.join(listed_path));
    }
    if let Some(name) = listed_path.file_name() {
        candidates.push(dir.join(name));
    }
    candidates.into_iter().find(|p| p.is_file())
}

/// Storage plugin for a file: by magic bytes, so a wrong or missing `storage_identifier` does
/// not matter.
fn storage_kind(path: &Path, storage_identifier: &str) -> Result<StorageKind, ReadError> {
    let mut head = Vec::with_capacity(16);
    std::fs::File::open(path)
        .and_then(|file| std::io::Read::read_to_end(&mut std::io::Read::take(file, 16), &mut head))
        .map_err(|err| io_error(path, err))?;
    if head.is_empty() {
        Err(ReadError::new(path, ReadErrorKind::Empty))
    } else if head.starts_with(MCAP_MAGIC) {
        Ok(StorageKind::Mcap)
    } else if head.starts_with(SQLITE_MAGIC) {
        Ok(StorageKind::Sqlite3)
    } else {
        let expected = match storage_identifier {
            "mcap" => "MCAP",
            "sqlite3" => "rosbag2 sqlite3 database",
            _ => "MCAP or sqlite3 storage file",
        };
        let kind = if expected == "MCAP" {
            ReadErrorKind::Mcap("no MCAP magic at the start".to_string())
        } else if expected.starts_with("rosbag2") {
            ReadErrorKind::Sqlite("no SQLite header at the start".to_string())
        } else {
            ReadErrorKind::UnknownFormat
        };
        Err(ReadError::new(path, kind))
    }
}

/// One topic of a bag being described, in the order it should be listed.
pub(crate) struct TopicEntry<'a> {
    pub name: &'a str,
    pub type_name: &'a str,
    pub type_hash: &'a str,
    pub qos: OfferedQos,
    pub message_count: u64,
}

/// One storage file of a bag being described.
pub(crate) struct FileEntry<'a> {
    pub path: &'a Path,
    pub message_count: u64,
    /// Earliest and latest log time in the file, ns; `None` without messages.
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
}

/// What [`write`] describes: the bag's MCAP storage files, in order, and its topics.
pub(crate) struct BagDescription<'a> {
    pub files: Vec<FileEntry<'a>>,
    pub topics: Vec<TopicEntry<'a>>,
    /// Earliest and latest log time, ns; `None` without messages.
    pub start_ns: Option<i64>,
    pub end_ns: Option<i64>,
}

/// Writes `dir/metadata.yaml` describing `bag` (files that are already complete and in place),
/// atomically (a temporary file beside it, synced, then renamed). Returns the path written.
pub(crate) fn write(dir: &Path, bag: &BagDescription<'_>) -> Result<PathBuf, WriteError> {
    let meta_path = dir.join("metadata.yaml");
    let io = |source| WriteError::Io {
        path: meta_path.clone(),
        source,
    };
    let file_refs = bag
        .files
        .iter()
        .map(|f| relative_to(f.path, dir))
        .collect::<std::io::Result<Vec<_>>>()
        .map_err(io)?;
    let text = serde_yaml_ng::to_string(&yaml::metadata(&file_refs, bag)).map_err(|err| {
        WriteError::Mcap {
            path: meta_path.clone(),
            message: err.to_string(),
        }
    })?;
    let text = format!("{text}{RESERVE_LINE}");
    if let Err(err) = write_file_atomically(&meta_path, text.as_bytes()) {
        match &err {
            // A full disk: the file there already has its blocks, so overwrite it in place.
            // Not atomic, but the alternative is a bag whose last file no listing names.
            WriteError::Io { source, .. } if is_out_of_space(source) => {
                rewrite_in_place(&meta_path, &text).map_err(|_| err)?;
            }
            _ => return Err(err),
        }
    }
    Ok(meta_path)
}

/// Written at the end of every metadata.yaml: room for the next update (another file, larger
/// counts) to be written over the old one in place when the disk is full.
const RESERVE_LINE: &str = concat!(
    "# room to update this file in place on a full disk",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "                                                                                    ",
    "\n"
);

fn is_out_of_space(err: &std::io::Error) -> bool {
    err.kind() == std::io::ErrorKind::StorageFull
        || err.kind() == std::io::ErrorKind::FileTooLarge
        || err.kind() == std::io::ErrorKind::QuotaExceeded
}

/// Writes `text` over `path` without growing it: the new text, less its own reserve, must fit
/// in the old file; what is left of the old file is blanked as a comment.
fn rewrite_in_place(path: &Path, text: &str) -> std::io::Result<()> {
    use std::io::{Seek, Write};
    let body = text.strip_suffix(RESERVE_LINE).unwrap_or(text);
    let mut file = std::fs::OpenOptions::new().write(true).open(path)?;
    let old_len = file.metadata()?.len() as usize;
    if body.len() + 2 > old_len {
        return Err(std::io::Error::new(
            std::io::ErrorKind::StorageFull,
            "no room to update in place",
        ));
    }
    let mut bytes = body.as_bytes().to_vec();
    bytes.push(b'#');
    bytes.resize(old_len - 1, b' ');
    bytes.push(b'\n');
    file.seek(std::io::SeekFrom::Start(0))?;
    file.write_all(&bytes)?;
    file.sync_all()
}

/// `file`'s path as metadata.yaml should list it: relative to the bag directory when inside it.
fn relative_to(file: &Path, dir: &Path) -> std::io::Result<String> {
    let file = file.canonicalize()?;
    let dir = dir.canonicalize()?;
    Ok(match file.strip_prefix(&dir) {
        Ok(relative) => relative.to_string_lossy().into_owned(),
        Err(_) => file.to_string_lossy().into_owned(),
    })
}

/// The parts of rosbag2's metadata.yaml (version 9) for an MCAP bag, with the field
/// names and order of rosbag2's `convert<BagMetadata>::encode`.
mod yaml {
    use super::*;

    #[derive(Serialize)]
    pub struct Metadata {
        rosbag2_bagfile_information: Information,
    }

    #[derive(Serialize)]
    struct Information {
        version: u32,
        storage_identifier: &'static str,
        duration: Duration,
        starting_time: StartingTime,
        message_count: u64,
        topics_with_message_count: Vec<TopicWithCount>,
        compression_format: &'static str,
        compression_mode: &'static str,
        relative_file_paths: Vec<String>,
        files: Vec<FileInformation>,
        custom_data: Option<BTreeMap<String, String>>,
        ros_distro: &'static str,
    }

    #[derive(Serialize)]
    struct Duration {
        nanoseconds: i64,
    }

    #[derive(Serialize)]
    struct StartingTime {
        nanoseconds_since_epoch: i64,
    }

    #[derive(Serialize)]
    struct TopicWithCount {
        topic_metadata: TopicMetadata,
        message_count: u64,
    }

    #[derive(Serialize)]
    struct TopicMetadata {
        name: String,
        #[serde(rename = "type")]
        type_name: String,
        serialization_format: &'static str,
        /// A YAML list from version 9 on (a string holding YAML before).
        offered_qos_profiles: Vec<QosProfile>,
        type_description_hash: String,
    }

    #[derive(Serialize)]
    struct FileInformation {
        path: String,
        starting_time: StartingTime,
        duration: Duration,
        message_count: u64,
    }

    /// `file_refs[i]` is how the listing names `bag.files[i]`.
    pub fn metadata(file_refs: &[String], bag: &BagDescription<'_>) -> Metadata {
        let start_ns = bag.start_ns.unwrap_or(0);
        let duration_ns = bag.end_ns.unwrap_or(start_ns) - start_ns;
        let count = bag.topics.iter().map(|t| t.message_count).sum();
        Metadata {
            rosbag2_bagfile_information: Information {
                version: 9,
                storage_identifier: "mcap",
                duration: Duration {
                    nanoseconds: duration_ns,
                },
                starting_time: StartingTime {
                    nanoseconds_since_epoch: start_ns,
                },
                message_count: count,
                topics_with_message_count: bag
                    .topics
                    .iter()
                    .map(|topic| TopicWithCount {
                        topic_metadata: TopicMetadata {
                            name: topic.name.to_string(),
                            type_name: topic.type_name.to_string(),
                            serialization_format: "cdr",
                            offered_qos_profiles: vec![topic.qos.profile()],
                            type_description_hash: topic.type_hash.to_string(),
                        },
                        message_count: topic.message_count,
                    })
                    .collect(),
                compression_format: "",
                compression_mode: "",
                relative_file_paths: file_refs.to_vec(),
                files: file_refs
                    .iter()
                    .zip(&bag.files)
                    .map(|(file_ref, file)| {
                        let file_start_ns = file.start_ns.unwrap_or(start_ns);
                        FileInformation {
                            path: file_ref.clone(),
                            starting_time: StartingTime {
                                nanoseconds_since_epoch: file_start_ns,
                            },
                            duration: Duration {
                                nanoseconds: file.end_ns.unwrap_or(file_start_ns) - file_start_ns,
                            },
                            message_count: file.message_count,
                        }
                    })
                    .collect(),
                custom_data: None,
                // What rosbag2 writes from ROS_DISTRO; the messages' CDR and hashes are Jazzy's.
                ros_distro: "jazzy",
            },
        }
    }
}
