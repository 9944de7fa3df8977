//! Splitting a bag into files by size or duration, as `ros2 bag record --max-bag-size /
//! --max-bag-duration`: which file comes next, and when.

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use super::{BagWriter, BrokenFile};
use crate::WriteError;

impl BagWriter {
    /// Path of storage file `index`: the bag's path, or `stem_index.ext` beside it when split.
    pub(super) fn file_path(&self, index: usize) -> PathBuf {
        let earlier = &self.options.earlier;
        let resuming = !earlier.files.is_empty() || earlier.next_index > 0;
        if !self.options.split.splits() && !resuming {
            return self.path.clone();
        }
        let index = index + earlier.next_index;
        let stem = self.path.file_stem().unwrap_or_default().to_string_lossy();
        let name = match self.path.extension() {
            Some(ext) => format!("{stem}_{index}.{}", ext.to_string_lossy()),
            None => format!("{stem}_{index}"),
        };
        self.path.with_file_name(name)
    }

    /// Whether a message logged at `log_time_ns` belongs in a new file.
    pub(super) fn split_due(&self, log_time_ns: i64) -> bool {
        let Some(file) = &self.file else { return false };
        let Some(start_ns) = file.start_ns else {
            return false; // every file holds at least one message
        };
        let split = self.options.split;
        split
            .max_file_bytes
            .is_some_and(|max| file.written.load(Ordering::Relaxed) >= max)
            || split
                .max_file_duration_ns
                .is_some_and(|max| log_time_ns.saturating_sub(start_ns) >= max)
    }

    /// Completes the current file, describes the bag so far in `metadata.yaml`, and opens
    /// the next file.
    pub(super) fn next_file(&mut self) -> Result<(), WriteError> {
        let Some(file) = self.file.take() else {
            return Err(WriteError::Finished {
                path: self.path.clone(),
            });
        };
        let (path, partial) = (file.path.clone(), file.partial.clone());
        let (channel_ids, counts) = (file.channel_ids.clone(), file.counts.clone());
        match file.complete() {
            Ok(summary) => self.done.push(summary),
            Err(cause) => {
                // What the file holds is saved by `finish`, as after a failed write.
                self.broken = Some(BrokenFile {
                    path: path.clone(),
                    partial,
                    channel_ids,
                    counts,
                    cause: cause.clone(),
                });
                return Err(WriteError::Failed { path, cause });
            }
        }
        self.write_metadata()?;
        let next = self.file_path(self.done.len());
        self.file = Some(self.open_file(next)?);
        Ok(())
    }
}
