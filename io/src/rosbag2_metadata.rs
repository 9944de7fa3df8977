//! rosbag2's `metadata.yaml`: which storage files make up a bag, in order.
//!
//! Only the fields we need are parsed, and leniently: metadata versions 1 to 9 differ in many
//! fields we ignore (`offered_qos_profiles` is a YAML string before version 9 and a list from
//! 9 on, `type_description_hash` appeared in 7, `files` in 5...), so unknown or differently
//! shaped fields must not make a bag unreadable. The topics are read from the storage files
//! themselves, which are the truth when the two disagree.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::detect::{MCAP_MAGIC, SQLITE_MAGIC, io_error};
use crate::{ReadError, ReadErrorKind, StorageFile, StorageKind};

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
