//! The MCAP file sink: chunked (uncompressed unless asked otherwise), with the summary section and indexes so
//! Foxglove and the `mcap` tools can seek in it without reading the whole file.

use super::LogError;
use foxglove::{Context, FoxgloveError, McapCompression, McapWriteOptions, McapWriterHandle};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An MCAP file being written from the run's context, in place: a log is a flight
/// recorder, so what reached the disk before a crash or a SIGKILL must be readable at the
/// path the user gave (every complete chunk; `tests/it/signals.rs`). The output rules (never
/// over an input, an existing file only with `--force`) are checked before it is created
/// ([`crate::io::check_output`]); scripts, plots and summaries are staged instead.
pub struct McapFile {
    handle: McapWriterHandle<BufWriter<File>>,
    path: PathBuf,
}

/// How the file's chunks are compressed (`tactus run --log-compression`). All three are
/// MCAP's own and read by Foxglove, the `mcap` tools and `tactus plot`. Measured on the
/// whiteboard run (callgrind; docs/performance.md, logging on one core), logging's
/// instructions over the plain run's, and the file: none +9.0 %, 9.3 MB (7.5 MB and +8.7 % since
/// `/tick` leaves its zeros out); lz4 +17.5 %,
/// 4.3 MB; zstd +20.8 %, 3.6 MB. Only uncompressed chunks keep logging within 10 % of a
/// run when the writer shares the control loop's core, so they are the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Compression {
    /// zstd at level 1 (the smallest files, 2.6 times smaller than none; the lowest level
    /// the writer accepts). Only in a build with the `zstd` feature (Cargo.toml): without
    /// it, asking for zstd is refused before any file is made ([`LogError::NoZstd`]).
    Zstd,
    /// lz4 (fast mode): 2.2 times smaller than none.
    Lz4,
    /// Uncompressed chunks: the least work.
    #[default]
    None,
}

impl Compression {
    /// As `--log-compression` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
            Compression::None => "none",
        }
    }
}

/// A chunk is closed when it holds this many bytes of messages: 512 KiB, about half a
/// second of simulated time at one `/tick` a millisecond (a SIGKILL loses at most that,
/// `tests/it/signals.rs`), and a buffer that stays in the cache the control loop shares
/// on one core.
pub const CHUNK_BYTES: u64 = 512 * 1024;

/// The file's write buffer: mcap writes an uncompressed chunk's records straight through it
/// (and seeks back to finish each chunk's header, which writes the buffer out), so this is
/// bytes per `write` call: 64 KiB makes 8 times fewer system calls than `BufWriter`'s
/// default 8 KiB and still stays in the cache between the copy in and the kernel's copy
/// out. What a SIGKILL loses does not change: a chunk is written out whole when it closes.
const WRITE_BYTES: usize = 64 * 1024;

/// Chunks of [`CHUNK_BYTES`] compressed as asked on the writer thread itself (no compression
/// threads: the control loop has the other core), every index and the summary section.
pub fn write_options(compression: Compression) -> McapWriteOptions {
    let compression = match compression {
        #[cfg(feature = "zstd")]
        Compression::Zstd => Some(McapCompression::Zstd),
        // Refused by `McapFile::create` before it asks for these options.
        #[cfg(not(feature = "zstd"))]
        Compression::Zstd => None,
        // The `lz4` feature of the `mcap` crate (Cargo.toml), which `tactus plot` also reads with.
        Compression::Lz4 => Some(McapCompression::Lz4),
        Compression::None => None,
    };
    let options = McapWriteOptions::new().compression(compression).compression_level(1);
    // zstd's own worker threads (only zstd has them) would compete with the control loop.
    #[cfg(feature = "zstd")]
    let options = options.compression_threads(0);
    options
        .use_chunks(true)
        .chunk_size(Some(CHUNK_BYTES))
        .emit_statistics(true)
        .emit_summary_records(true)
        .emit_summary_offsets(true)
        .emit_message_indexes(true)
        .emit_chunk_indexes(true)
}

impl McapFile {
    /// Start `path` (replacing a file there only as `overwrite` allows, never an input) and
    /// record every channel of `ctx`, its chunks compressed as `compression` says.
    pub fn create(
        ctx: &Arc<Context>,
        path: &Path,
        overwrite: crate::io::Overwrite,
        compression: Compression,
    ) -> Result<McapFile, LogError> {
        if compression == Compression::Zstd && !cfg!(feature = "zstd") {
            return Err(LogError::NoZstd);
        }
        let output = |source| LogError::Output {
            path: path.to_path_buf(),
            source,
        };
        crate::io::check_output(path, overwrite).map_err(|e| match (e.kind, overwrite) {
            (crate::io::FileErrorKind::Exists, crate::io::Overwrite::Refuse { hint }) => LogError::Exists {
                path: path.to_path_buf(),
                hint,
            },
            _ => output(e),
        })?;
        let mut open = std::fs::OpenOptions::new();
        open.write(true);
        match overwrite {
            // The check above found no file; one that appeared since is not replaced.
            crate::io::Overwrite::Refuse { .. } => open.create_new(true),
            crate::io::Overwrite::Replace => open.create(true).truncate(true),
        };
        let file = open.open(path).map_err(|e| output(crate::io::FileError::io(&e)))?;
        crate::io::open_output(&file, path);
        let handle = ctx
            .mcap_writer_with_options(write_options(compression))
            .create(BufWriter::with_capacity(WRITE_BYTES, file))
            .map_err(|source| LogError::Create {
                path: path.to_path_buf(),
                source,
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
        crate::io::closed_output(&self.path);
        let writer = self.handle.close().map_err(closed)?;
        let file = writer
            .into_inner()
            .map_err(|e| closed(FoxgloveError::IoError(e.into_error())))?;
        file.sync_all().map_err(|e| closed(FoxgloveError::IoError(e)))?;
        let bytes = file.metadata().map_or(0, |m| m.len());
        Ok(bytes)
    }
}
