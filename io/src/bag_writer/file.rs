//! One storage file of a bag while it is written: `<name>.partial`, counted as it grows,
//! completed (synced, renamed) or given up on for salvage.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use mcap::{Compression, WriteOptions};

use super::{ChunkCompression, FileSummary, Topic, TypeSchema};
use crate::WriteError;
use crate::partial::partial_path;

/// The storage file being written.
pub(super) struct OpenFile {
    pub(super) path: PathBuf,
    pub(super) partial: PathBuf,
    pub(super) writer: mcap::Writer<CountingFile>,
    /// Bytes handed to the file so far: what a size split is judged by.
    pub(super) written: Arc<AtomicU64>,
    /// This file's schema id per type name, channel id per topic index.
    pub(super) schema_ids: BTreeMap<String, u16>,
    pub(super) channel_ids: Vec<u16>,
    /// Messages per topic index in this file.
    pub(super) counts: Vec<u64>,
    pub(super) start_ns: Option<i64>,
    pub(super) end_ns: Option<i64>,
}

/// A storage file whose writing failed: what is needed to close it where it stands.
pub(super) struct BrokenFile {
    pub(super) path: PathBuf,
    pub(super) partial: PathBuf,
    pub(super) channel_ids: Vec<u16>,
    pub(super) counts: Vec<u64>,
    pub(super) cause: String,
}

/// The file under the MCAP writer, counting how far it reached.
pub(super) struct CountingFile {
    pub(super) inner: BufWriter<File>,
    pub(super) position: u64,
    pub(super) written: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.position += n as u64;
        self.written.fetch_max(self.position, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.position = self.inner.seek(pos)?;
        Ok(self.position)
    }
}

/// An error and its sources on one line: the mcap crate's I/O error hides which one it was
/// (a full disk, a file-size limit) in its source.
pub(super) fn with_causes(err: &dyn std::error::Error) -> String {
    let mut text = err.to_string();
    let mut source = err.source();
    while let Some(cause) = source {
        let more = cause.to_string();
        if !text.contains(&more) {
            text = format!("{text}: {more}");
        }
        source = cause.source();
    }
    text
}

impl OpenFile {
    /// Gives up on this file after a failed write. The MCAP writer is dropped (it cannot
    /// complete the file); what reached the disk is sealed later by `finish`.
    pub(super) fn abandon(self, cause: String) -> BrokenFile {
        let OpenFile {
            path,
            partial,
            writer,
            channel_ids,
            counts,
            ..
        } = self;
        drop(writer);
        BrokenFile {
            path,
            partial,
            channel_ids,
            counts,
            cause,
        }
    }

    /// Declares `topic` (the next topic index) in this file: its type's schema once, then its
    /// channel.
    pub(super) fn declare(
        &mut self,
        topic: &Topic,
        types: &BTreeMap<String, TypeSchema>,
    ) -> Result<(), WriteError> {
        // The I/O error inside (a full disk, a file-size limit) is only in its source.
        let mcap_err = |err: mcap::McapError| match err {
            mcap::McapError::Io(_) => WriteError::Failed {
                path: self.path.clone(),
                cause: with_causes(&err),
            },
            _ => WriteError::Mcap {
                path: self.path.clone(),
                message: with_causes(&err),
            },
        };
        let schema_id = match self.schema_ids.get(&topic.type_name) {
            Some(&id) => id,
            None => {
                let schema = &types[&topic.type_name].schema;
                let id = self
                    .writer
                    .add_schema(&topic.type_name, "ros2msg", schema.as_bytes())
                    .map_err(mcap_err)?;
                self.schema_ids.insert(topic.type_name.clone(), id);
                id
            }
        };
        let metadata = BTreeMap::from([
            ("offered_qos_profiles".to_string(), topic.qos.to_yaml()),
            ("topic_type_hash".to_string(), topic.type_hash.clone()),
        ]);
        let channel_id = self
            .writer
            .add_channel(schema_id, &topic.name, "cdr", &metadata)
            .map_err(mcap_err)?;
        self.channel_ids.push(channel_id);
        self.counts.push(0);
        Ok(())
    }

    /// Summary and footer, synced, renamed to the final path. On error the file is left as
    /// `.partial` (the error says why), for the caller to salvage.
    pub(super) fn complete(self) -> Result<FileSummary, String> {
        let OpenFile {
            path,
            partial,
            mut writer,
            start_ns,
            end_ns,
            counts,
            ..
        } = self;
        writer.finish().map_err(|err| with_causes(&err))?;
        let file = writer
            .into_inner()
            .inner
            .into_inner()
            .map_err(|err| err.into_error().to_string())?;
        file.sync_all().map_err(|err| err.to_string())?;
        let bytes = file.metadata().map_err(|err| err.to_string())?.len();
        drop(file);
        std::fs::rename(&partial, &path).map_err(|err| err.to_string())?;
        sync_parent_dir(&path);
        Ok(FileSummary {
            path,
            message_count: counts.iter().sum(),
            start_ns,
            end_ns,
            bytes,
        })
    }
}

/// Makes the rename that published `path` durable. Best effort: the file itself is already
/// synced, and not every platform can open a directory to sync it.
pub(super) fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let parent = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent,
            _ => Path::new("."),
        };
        if let Ok(dir) = File::open(parent) {
            let _ = dir.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

impl super::BagWriter {
    /// Opens storage file `path` and declares every topic known so far in it.
    pub(super) fn open_file(&self, path: PathBuf) -> Result<OpenFile, WriteError> {
        let partial = partial_path(&path);
        let file = File::create(&partial).map_err(|source| WriteError::Io {
            path: path.clone(),
            source,
        })?;
        let compression = match self.options.compression {
            ChunkCompression::None => None,
            ChunkCompression::Zstd => Some(Compression::Zstd),
            ChunkCompression::Lz4 => Some(Compression::Lz4),
        };
        let mcap_options = WriteOptions::new()
            .profile("ros2")
            .library(format!(
                "eots-io/{} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .compression(compression)
            .chunk_size(Some(self.options.chunk_size))
            .compression_threads(0)
            .calculate_chunk_crcs(true);
        let written = Arc::new(AtomicU64::new(0));
        let counting = CountingFile {
            inner: BufWriter::new(file),
            position: 0,
            written: written.clone(),
        };
        let writer = match mcap_options.create(counting) {
            Ok(writer) => writer,
            Err(err) => {
                let _ = std::fs::remove_file(&partial);
                return Err(WriteError::Mcap {
                    path,
                    message: with_causes(&err),
                });
            }
        };
        let mut file = OpenFile {
            path,
            partial,
            writer,
            written,
            schema_ids: BTreeMap::new(),
            channel_ids: Vec::new(),
            counts: Vec::new(),
            start_ns: None,
            end_ns: None,
        };
        for index in 0..self.topics.len() {
            if let Err(err) = file.declare(&self.topics[index], &self.types) {
                drop(file); // removes the partial file
                return Err(err);
            }
        }
        Ok(file)
    }
}
