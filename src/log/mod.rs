//! Stage after runtime: records a run as Foxglove messages, to an MCAP file and the live view.
//!
//! With a second core, the control thread only copies each tick's record into a batch
//! handed to a writer thread, which owns the Foxglove channels and encodes and writes on
//! the other core; on a single core the control thread writes the log itself, with no
//! hand-over at all ([`WriterMode`]). Topics, schemas and rates: docs/log.md.

pub mod live;
pub mod mcap;
/// Plots of each hybrid step (`tactus run --plot`); not part of the log's messages.
pub mod plot;
/// Reading a `tactus run --log` file back (`tactus plot LOG`).
pub mod replay;
mod scene;
pub mod schema;
pub mod series;
mod writer;

use crate::plan::Plan;
use crate::runtime::{Recorder, RunEvent, StepSample, TickRecord};
use foxglove::{Context, FoxgloveError};
use std::path::PathBuf;
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;
use thiserror::Error;
pub use writer::{WriterStats, TOPICS};

/// Rate of the 3D topics (`/tf`, `/scene`) per simulated second; the signal topics are
/// logged every control tick (1 kHz).
pub const RATE_3D: f64 = 50.0;
/// Records handed over at once: one wake-up of the writer per batch, not per tick (a
/// wake-up is a system call of a few µs). 64 ticks is 64 ms of lag at real time.
pub const BATCH: usize = 64;
/// Batches the control thread may be ahead of the writer before it waits (about 1 KB a record).
const QUEUE: usize = 64;

/// Where a run's messages go.
#[derive(Clone, Debug)]
pub struct LogOptions {
    /// Write an MCAP file here (through [`crate::io::Staged`]: in place when finished).
    pub file: Option<PathBuf>,
    /// Whether the file may replace an existing one (never an input).
    pub overwrite: crate::io::Overwrite,
    /// Serve the live view on this loopback port (0: any free port).
    pub live_port: Option<u16>,
    /// How the file's chunks are compressed.
    pub compression: mcap::Compression,
    /// Who encodes and writes the messages.
    pub writer: WriterMode,
}

/// Who encodes and writes the log's messages. The messages, and so the file, are the same
/// either way (`tests/it/log.rs`); only the cost differs (docs/performance.md, logging on
/// one core, fourth pass).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WriterMode {
    /// [`WriterMode::Thread`] when the run may use more than one core (its CPU affinity,
    /// as `std::thread::available_parallelism` tells), [`WriterMode::Inline`] on one.
    #[default]
    Auto,
    /// A writer thread, handed [`BATCH`] records at a time: the control loop pays only the
    /// copies, while the writer has a core of its own.
    Thread,
    /// The control thread encodes and writes each record as it comes. On a single core
    /// the writer thread's work would run there anyway, plus a hand-over (two context
    /// switches and the caches refilled) every [`BATCH`] ticks: inline costs less.
    Inline,
}

impl WriterMode {
    /// The mode a run started now on this thread gets.
    pub fn resolve(self) -> WriterMode {
        match self {
            WriterMode::Auto => {
                let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
                if cores > 1 {
                    WriterMode::Thread
                } else {
                    WriterMode::Inline
                }
            }
            mode => mode,
        }
    }
}

#[derive(Debug, Error)]
pub enum LogError {
    #[error("`{}` already exists; {hint}", path.display())]
    Exists { path: PathBuf, hint: &'static str },
    #[error("cannot write `{}`: {source}", path.display())]
    Output {
        path: PathBuf,
        source: crate::io::FileError,
    },
    #[error("cannot create `{}`: {source}", path.display())]
    Create { path: PathBuf, source: FoxgloveError },
    #[error("cannot finish writing `{}`: {source}", path.display())]
    Close { path: PathBuf, source: FoxgloveError },
    #[error("cannot serve the live view on {host}:{port}: {source}", host = live::HOST)]
    Serve { port: u16, source: FoxgloveError },
    #[error("cannot set up the log: {0}")]
    Setup(FoxgloveError),
    #[error("cannot serialise the plan for /plan: {0}")]
    Plan(#[from] serde_json::Error),
    #[error("the log writer thread failed; the log is incomplete")]
    Writer,
    #[error(
        "--log-compression zstd needs a tactus built with zstd (`cargo build --release --features zstd`); \
         lz4 is in every build (`--log-compression lz4`, 2.2 times smaller than none)"
    )]
    NoZstd,
}

/// CPU time the calling thread has used so far, s (`None` where the OS cannot tell). With
/// it `tactus bench sim` tells the control thread's share of logging's cost from the
/// writer's, which the wall clock alone cannot when another process has the second core.
pub fn thread_cpu_time() -> Option<f64> {
    cpu_time(false)
}

/// CPU time the whole process (every thread) has used so far, s: what `tactus bench parse`
/// reports beside the wall time when the parse runs on two threads.
pub fn process_cpu_time() -> Option<f64> {
    cpu_time(true)
}

fn cpu_time(whole_process: bool) -> Option<f64> {
    #[cfg(unix)]
    {
        let clock = if whole_process {
            libc::CLOCK_PROCESS_CPUTIME_ID
        } else {
            libc::CLOCK_THREAD_CPUTIME_ID
        };
        let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: clock_gettime only writes the timespec it is handed, which lives here.
        let ok = unsafe { libc::clock_gettime(clock, &mut t) } == 0;
        ok.then_some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
    }
    #[cfg(not(unix))]
    {
        let _ = whole_process;
        None
    }
}

/// What a finished log holds.
#[derive(Clone, Debug, PartialEq)]
pub struct LogReport {
    pub stats: WriterStats,
    /// Size of the MCAP file, bytes (0 without a file).
    pub bytes: u64,
}

/// The run's recorder: hands every tick and event to the writer, in order.
pub struct RunLog {
    sink: Sink,
    file: Option<mcap::McapFile>,
    live: Option<live::LiveServer>,
    /// Owns the channels and sinks of this run only (not the SDK's global context).
    _context: Arc<Context>,
}

/// Where the records go: a writer thread, or the writer itself on this thread.
enum Sink {
    Thread {
        /// The batch being filled, the way to the writer, and emptied batches coming back.
        batch: Vec<writer::Record>,
        records: Option<SyncSender<Vec<writer::Record>>>,
        spare: Receiver<Vec<writer::Record>>,
        writer: Option<JoinHandle<WriterStats>>,
    },
    Inline(Option<Box<writer::Writer>>),
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions {
            file: None,
            overwrite: crate::io::Overwrite::Refuse {
                hint: "remove it or choose another log file",
            },
            live_port: None,
            compression: mcap::Compression::default(),
            writer: WriterMode::Auto,
        }
    }
}

impl RunLog {
    /// Open the sinks `options` name and start the writer thread for `plan`.
    pub fn start(plan: &Plan, options: &LogOptions) -> Result<RunLog, LogError> {
        let context = Context::new();
        let channels = writer::Channels::new(&context).map_err(LogError::Setup)?;
        let plan_json = Arc::new(serde_json::to_vec(plan)?);
        let file = match &options.file {
            Some(path) => Some(mcap::McapFile::create(
                &context,
                path,
                options.overwrite,
                options.compression,
            )?),
            None => None,
        };
        let latched = (channels.plan.clone(), channels.parts.clone());
        let mut writer = writer::Writer::new(plan, channels, plan_json.clone(), RATE_3D);
        let live = match options.live_port {
            Some(port) => {
                let latches = vec![(latched.0, plan_json), (latched.1, writer.parts())];
                Some(live::LiveServer::start(&context, port, latches)?)
            }
            None => None,
        };
        let sink = match options.writer.resolve() {
            WriterMode::Inline => {
                writer.begin();
                Sink::Inline(Some(Box::new(writer)))
            }
            _ => {
                let (records, received) = sync_channel(QUEUE);
                let (recycle, spare) = channel();
                let thread = std::thread::Builder::new()
                    .name("tactus-log".into())
                    .spawn(move || writer.run(received, recycle))
                    .map_err(|e| LogError::Setup(FoxgloveError::IoError(e)))?;
                Sink::Thread {
                    batch: Vec::with_capacity(BATCH),
                    records: Some(records),
                    spare,
                    writer: Some(thread),
                }
            }
        };
        Ok(RunLog {
            sink,
            file,
            live,
            _context: context,
        })
    }

    /// Log `plan` on `/plan` at simulated time `time` (s): the plan has grown since the log
    /// started (the REPL's session), and the steps the log names next are in it.
    pub fn set_plan(&mut self, plan: &Plan, time: f64) -> Result<(), LogError> {
        let json = Arc::new(serde_json::to_vec(plan)?);
        self.push(writer::Record::Plan {
            time,
            json,
            source: plan.source.clone(),
        });
        Ok(())
    }

    /// The live view's port (the one chosen when asked for port 0).
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(live::LiveServer::port)
    }

    /// Wait for the writer to log everything, finish the file, stop the server.
    pub fn finish(mut self) -> Result<LogReport, LogError> {
        self.sink_flush();
        let stats = match &mut self.sink {
            Sink::Thread { records, writer, .. } => {
                *records = None;
                writer.take().and_then(|w| w.join().ok())
            }
            Sink::Inline(writer) => writer.take().map(|w| w.end()),
        };
        let bytes = match self.file.take() {
            Some(f) => f.close()?,
            None => 0,
        };
        if let Some(live) = self.live.take() {
            live.stop();
        }
        match stats {
            Some(stats) => Ok(LogReport { stats, bytes }),
            None => Err(LogError::Writer),
        }
    }

    fn push(&mut self, record: writer::Record) {
        match &mut self.sink {
            Sink::Thread { batch, .. } => {
                batch.push(record);
                if batch.len() >= BATCH {
                    self.sink_flush();
                }
            }
            Sink::Inline(Some(w)) => w.record(record),
            Sink::Inline(None) => {}
        }
    }

    /// Hand the batch to the writer thread (waiting while it is `QUEUE` batches behind).
    fn sink_flush(&mut self) {
        let Sink::Thread {
            batch, records, spare, ..
        } = &mut self.sink
        else {
            return;
        };
        let next = spare.try_recv().unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let full = std::mem::replace(batch, next);
        // A writer that is gone has failed; `finish` says so. The run goes on regardless.
        if let Some(tx) = records {
            if tx.send(full).is_err() {
                *records = None;
            }
        }
    }
}

impl Recorder for RunLog {
    fn tick(&mut self, record: &TickRecord) {
        match &mut self.sink {
            // Inline, no copy into a record: the writer reads the run's own.
            Sink::Inline(Some(w)) => w.tick(record),
            _ => self.push(writer::Record::Tick(*record)),
        }
    }

    fn event(&mut self, event: &RunEvent) {
        match &mut self.sink {
            Sink::Inline(Some(w)) => w.event(event),
            _ => self.push(writer::Record::Event(event.clone())),
        }
    }

    fn sample(&mut self, sample: &StepSample) {
        match &mut self.sink {
            Sink::Inline(Some(w)) => w.sample(sample),
            _ => self.push(writer::Record::Sample(*sample)),
        }
    }
}
