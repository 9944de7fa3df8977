//! Salvage of a file whose writing failed (a full disk, a file-size limit): cut back to its
//! last complete record, closed there, the counts corrected to what it kept.

use super::{BagSummary, BagWriter, BrokenFile, FileSummary, sync_parent_dir};
use crate::WriteError;
use crate::mcap_file::seal_in_place;

impl BagWriter {
    /// Closes a file whose writing failed at its last complete record, corrects the counts to
    /// what it kept, and describes the bag as it now is.
    pub(super) fn salvage(&mut self, broken: BrokenFile) -> Result<BagSummary, WriteError> {
        let BrokenFile {
            path,
            partial,
            channel_ids,
            counts,
            cause,
        } = broken;
        let (path, partial) = (path.as_path(), partial.as_path());
        let written: u64 = counts.iter().sum();
        let sealed = seal_in_place(partial).and_then(|sealed| {
            std::fs::rename(partial, path)?;
            sync_parent_dir(path);
            Ok(sealed)
        });
        let sealed = match sealed {
            Ok(sealed) => sealed,
            Err(seal_error) => {
                return Err(WriteError::Unsealed {
                    partial: partial.to_path_buf(),
                    cause,
                    seal_error: seal_error.to_string(),
                });
            }
        };
        let kept_in_file: u64 = sealed.messages.values().sum();
        if kept_in_file == 0 {
            // Nothing usable reached the file: leave no empty bag behind.
            let _ = std::fs::remove_file(path);
            sync_parent_dir(path);
            for (index, topic) in self.topics.iter_mut().enumerate() {
                let lost = counts.get(index).copied().unwrap_or(0);
                topic.message_count = topic.message_count.saturating_sub(lost);
            }
            let metadata = if self.done.is_empty() {
                None
            } else {
                self.write_metadata().err().map(|e| e.to_string())
            };
            return Err(WriteError::NothingWritten {
                path: path.to_path_buf(),
                cause,
                lost: written,
                earlier_files: self.done.len(),
                metadata_error: metadata,
            });
        }
        let mut kept = 0;
        for (index, topic) in self.topics.iter_mut().enumerate() {
            let Some(&channel_id) = channel_ids.get(index) else {
                continue;
            };
            let in_file = sealed.messages.get(&channel_id).copied().unwrap_or(0);
            let lost = counts
                .get(index)
                .copied()
                .unwrap_or(0)
                .saturating_sub(in_file);
            topic.message_count = topic.message_count.saturating_sub(lost);
            kept += in_file;
        }
        self.done.push(FileSummary {
            path: path.to_path_buf(),
            message_count: kept,
            start_ns: sealed.start_ns,
            end_ns: sealed.end_ns,
            bytes: sealed.bytes,
        });
        // Best effort: on a full disk even this small file may not fit.
        let metadata = self.write_metadata().err().map(|e| e.to_string());
        Err(WriteError::StoppedEarly {
            path: path.to_path_buf(),
            cause,
            kept,
            lost: written.saturating_sub(kept),
            metadata_error: metadata,
        })
    }
}
