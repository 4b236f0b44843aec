//! The MCAP file sink: chunked, zstd-compressed, with the summary section and indexes so
//! Foxglove and the `mcap` tools can seek in it without reading the whole file.

use super::LogError;
use foxglove::{Context, FoxgloveError, McapCompression, McapWriteOptions, McapWriterHandle};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An MCAP file being written from the run's context.
pub struct McapFile {
    handle: McapWriterHandle<BufWriter<File>>,
    path: PathBuf,
}

/// Chunks of 1 MiB compressed with zstd on the writer thread itself (no compression
/// threads: the control loop has the other core), every index and the summary section.
pub fn write_options() -> McapWriteOptions {
    McapWriteOptions::new()
        .compression(Some(McapCompression::Zstd))
        .compression_level(1)
        .compression_threads(0)
        .use_chunks(true)
        .chunk_size(Some(McapWriteOptions::DEFAULT_CHUNK_SIZE))
        .emit_statistics(true)
        .emit_summary_records(true)
        .emit_summary_offsets(true)
        .emit_message_indexes(true)
        .emit_chunk_indexes(true)
}

impl McapFile {
    /// Create `path` (never overwriting it) and start recording every channel of `ctx`.
    pub fn create(ctx: &Arc<Context>, path: &Path) -> Result<McapFile, LogError> {
        let handle = ctx
            .mcap_writer_with_options(write_options())
            .create_new_buffered_file(path)
            .map_err(|e| match e {
                FoxgloveError::IoError(io) if io.kind() == std::io::ErrorKind::AlreadyExists => {
                    LogError::Exists(path.to_path_buf())
                }
                source => LogError::Create {
                    path: path.to_path_buf(),
                    source,
                },
            })?;
        Ok(McapFile {
            handle,
            path: path.to_path_buf(),
        })
    }

    /// Write the summary and indexes and flush; the file's size in bytes.
    pub fn close(self) -> Result<u64, LogError> {
        let closed = |source| LogError::Close {
            path: self.path.clone(),
            source,
        };
        let writer = self.handle.close().map_err(closed)?;
        let file = writer
            .into_inner()
            .map_err(|e| closed(FoxgloveError::IoError(e.into_error())))?;
        file.sync_all().map_err(|e| closed(FoxgloveError::IoError(e)))?;
        Ok(file.metadata().map_or(0, |m| m.len()))
    }
}
