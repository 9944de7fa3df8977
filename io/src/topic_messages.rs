//! Every message of one topic of a bag, decoded as its type: what a tool needs that reads a
//! suite topic other than the Imu streams (`eots identify EXPERIMENT.mcap` reads
//! `identification/samples`).

use std::path::Path;

use eots_msgs::decode_cdr;
use serde::de::DeserializeOwned;

use crate::progress::Progress;
use crate::storage::check_format;
use crate::storage_open::{StorageBytes, open_storage};
use crate::{InputFormat, ReadError, ReadErrorKind, detect_format, storage_files};

/// The messages of `topic` (of type `type_name`, `pkg/msg/Type`) in the MCAP file, rosbag2
/// sqlite3 file or bag directory at `path`: (log time ns, message), in storage order.
pub fn read_topic<M: DeserializeOwned>(
    path: &Path,
    topic: &str,
    type_name: &str,
) -> Result<Vec<(i64, M)>, ReadError> {
    let format = detect_format(path)?;
    if matches!(format, InputFormat::EurocCsv | InputFormat::Ulog) {
        return Err(ReadError::new(path, ReadErrorKind::NotABag { format }));
    }
    let wanted_name = if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("/{topic}")
    };
    let mut quiet = |_: u64, _: u64| {};
    let mut progress = Progress::new(&mut quiet);
    let mut out: Vec<(i64, M)> = Vec::new();
    let mut seen = Vec::new();
    for f in storage_files(path, format)? {
        let mut storage = open_storage(f.kind, StorageBytes::File(&f.path))?;
        let mut on_message = |desc: &crate::storage::TopicDesc, log_time_ns: i64, data: &[u8]| {
            if desc.type_name != type_name {
                return Err(ReadErrorKind::TopicType {
                    topic: desc.name.clone(),
                    found: desc.type_name.clone(),
                    expected: type_name.to_string(),
                });
            }
            check_format(desc)?;
            let m = decode_cdr(data).map_err(|error| ReadErrorKind::DecodeAs {
                topic: desc.name.clone(),
                type_name: type_name.to_string(),
                index: out.len() as u64,
                error,
            })?;
            out.push((log_time_ns, m));
            Ok(())
        };
        let topics =
            storage.read_messages(&|d| d.name == wanted_name, &mut progress, &mut on_message)?;
        for t in topics {
            let shown = format!("{} ({})", t.name, t.type_name);
            if !seen.contains(&shown) {
                seen.push(shown);
            }
        }
    }
    if out.is_empty() {
        return Err(ReadError::new(
            path,
            ReadErrorKind::TopicMissing {
                topic: wanted_name,
                type_name: type_name.to_string(),
                topics: seen,
            },
        ));
    }
    Ok(out)
}
