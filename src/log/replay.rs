//! Reading a `tactus run --log` file back: the plan from `/plan`, and each hybrid step's
//! series from `/tick` (its `sample` for what the step measured, `wrench_ref` and
//! `force_command` for the target and the force loop's command, `joints.torque`) and the
//! step events (`/events`), so that `tactus plot LOG` draws the figures `tactus run
//! --plot` draws, from the log alone (docs/log.md).
//!
//! `/tick` is decoded with `prost` messages that mirror the derived schema of
//! [`super::schema::Tick`] field by field (the derive numbers fields 1, 2, … in declaration
//! order; a test encodes with the writer's encoder and decodes here). Logs written before
//! `/tick` (with `/controller`, `/joints` and `/hybrid/sample`) have no `/tick`: their
//! steps read back without rows.

use super::plot::StepInfo;
use super::series::{Row, RowBudget, StepSeries, StopMark};
use crate::plan::{Plan, Policy, StepKind};
use crate::robot::dynamics::MAX_DOF;
use foxglove::Decode;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// What a log holds for the plots.
#[derive(Clone, Debug)]
pub struct Replay {
    pub plan: Plan,
    /// Each hybrid step that ran, in execution order, with what its header says.
    pub steps: Vec<(StepSeries, StepInfo)>,
    /// `Some` when the file ends early, without its summary section (a run killed before
    /// it closed its log, or a copy cut short): the log time, s, of the last message read
    /// from its complete chunks, which is all it was read up to.
    pub ends_early: Option<f64>,
}

#[derive(Debug, Error)]
pub enum ReplayError {
    #[error("cannot read `{}`: {source}", path.display())]
    Read {
        path: PathBuf,
        source: crate::io::FileError,
    },
    #[error("`{}` is not an MCAP file (it does not start with MCAP's magic bytes)", path.display())]
    NotMcap { path: PathBuf },
    #[error("`{}` is truncated or damaged: {source}", path.display())]
    Mcap { path: PathBuf, source: ::mcap::McapError },
    #[error(
        "`{}` has {compression}-compressed chunks, which this tactus cannot read{hint}",
        path.display(),
        hint = if compression == "zstd" { " (rebuild it with `cargo build --release --features zstd`)" } else { "" }
    )]
    Compression { path: PathBuf, compression: String },
    #[error(
        "`{}` ends early, before its first complete chunk (was its run killed at the start, or the copy cut short?): \
         there is nothing to draw",
        path.display()
    )]
    EndsBeforeItsFirstChunk { path: PathBuf },
    #[error("`{}` has no tactus channels (no `/plan` message): is it a `tactus run --log` file?", path.display())]
    NotTactus { path: PathBuf },
    #[error("`{}`: the `/plan` message is not a plan: {source}", path.display())]
    Plan { path: PathBuf, source: serde_json::Error },
    #[error("`{}`: a `{topic}` message at t = {time:.3} s cannot be decoded: {message}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        time: f64,
        message: String,
    },
    #[error("`{}`: a `{topic}` message names step {step}, which the plan does not have", path.display())]
    UnknownStep { path: PathBuf, topic: String, step: usize },
}

/// A `Wrench` or `Twist` of `/tick`, as decoded.
#[derive(Clone, Copy, PartialEq, prost::Message)]
struct Vec3Msg {
    #[prost(double, tag = "1")]
    x: f64,
    #[prost(double, tag = "2")]
    y: f64,
    #[prost(double, tag = "3")]
    z: f64,
}

#[derive(Clone, Copy, PartialEq, prost::Message)]
struct WrenchMsg {
    #[prost(message, optional, tag = "1")]
    force: Option<Vec3Msg>,
    #[prost(message, optional, tag = "2")]
    moment: Option<Vec3Msg>,
}

impl WrenchMsg {
    fn array(&self) -> [f64; 6] {
        let (f, m) = (self.force.unwrap_or_default(), self.moment.unwrap_or_default());
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }
}

/// `/tick`'s `joints`: only the torques are plotted.
#[derive(Clone, PartialEq, prost::Message)]
struct JointsMsg {
    #[prost(double, repeated, tag = "3")]
    torque: Vec<f64>,
}

/// `/tick`'s `sample`.
#[derive(Clone, Copy, PartialEq, prost::Message)]
struct SampleMsg {
    #[prost(uint32, tag = "1")]
    step: u32,
    #[prost(message, optional, tag = "2")]
    applied: Option<WrenchMsg>,
    #[prost(double, tag = "3")]
    tilt: f64,
    #[prost(bool, tag = "4")]
    touching: bool,
    #[prost(double, tag = "5")]
    deviation: f64,
    #[prost(bool, tag = "6")]
    counted: bool,
    #[prost(double, tag = "7")]
    speed: f64,
}

/// `/tick`: the fields a figure shows (the rest are skipped by their tags).
#[derive(Clone, PartialEq, prost::Message)]
struct TickMsg {
    #[prost(uint32, tag = "1")]
    step: u32,
    #[prost(string, tag = "2")]
    policy: String,
    #[prost(message, optional, tag = "3")]
    joints: Option<JointsMsg>,
    #[prost(message, optional, tag = "8")]
    wrench_ref: Option<WrenchMsg>,
    #[prost(message, optional, tag = "9")]
    force_command: Option<WrenchMsg>,
    #[prost(message, optional, tag = "18")]
    sample: Option<SampleMsg>,
}

/// A step event, as `/events` words it (see `writer::describe`).
#[derive(Debug, PartialEq)]
enum Event {
    Started {
        step: usize,
    },
    Ended {
        step: usize,
    },
    /// The stop's own text: `tilt limit 5.0° exceeded (5.03°) at t = 4.612 s`.
    Stopped {
        text: String,
    },
}

/// Read an event back from its `/events` text; `None` for a line that is none of them.
fn parse_event(message: &str) -> Option<Event> {
    if let Some(rest) = message.strip_prefix("protective stop during ") {
        let (_, text) = rest.split_once("): ")?;
        return Some(Event::Stopped { text: text.to_string() });
    }
    let rest = message.strip_prefix("step ")?;
    let (number, rest) = rest.split_once(": `")?;
    let step = number.parse::<usize>().ok()?.checked_sub(1)?;
    let (_, how) = rest.split_once("` ")?;
    if how.starts_with("started (line ") {
        Some(Event::Started { step })
    } else {
        Some(Event::Ended { step })
    }
}

fn seconds(log_time: u64) -> f64 {
    log_time as f64 * 1e-9
}

/// The series under construction and what the latest tick said.
struct Reader<'a> {
    path: &'a Path,
    plan: Option<Plan>,
    steps: Vec<(StepSeries, StepInfo)>,
    budget: RowBudget,
}

/// Runs of hybrid steps a log read back keeps at most (a plan has at most 100,000 steps);
/// later step starts are not plotted.
const MAX_SERIES: usize = 100_000;

impl Reader<'_> {
    fn decode<M: prost::Message + Default>(&self, topic: &str, time: u64, data: &[u8]) -> Result<M, ReplayError> {
        M::decode(data).map_err(|e| ReplayError::Decode {
            path: self.path.to_path_buf(),
            topic: topic.to_string(),
            time: seconds(time),
            message: e.to_string(),
        })
    }

    fn plan(&self) -> Result<&Plan, ReplayError> {
        self.plan.as_ref().ok_or_else(|| ReplayError::NotTactus {
            path: self.path.to_path_buf(),
        })
    }

    fn message(&mut self, topic: &str, time: u64, data: &[u8]) -> Result<(), ReplayError> {
        match topic {
            "/plan" => {
                let plan = serde_json::from_slice(data).map_err(|source| ReplayError::Plan {
                    path: self.path.to_path_buf(),
                    source,
                })?;
                self.plan = Some(plan);
            }
            "/tick" => {
                let tick: TickMsg = self.decode(topic, time, data)?;
                self.tick(time, &tick);
            }
            "/events" => {
                let log = foxglove::messages::Log::decode(data).map_err(|e| ReplayError::Decode {
                    path: self.path.to_path_buf(),
                    topic: topic.to_string(),
                    time: seconds(time),
                    message: e.to_string(),
                })?;
                if let Some(event) = parse_event(&log.message) {
                    self.event(time, event)?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn event(&mut self, time: u64, event: Event) -> Result<(), ReplayError> {
        match event {
            Event::Started { step } => {
                let plan = self.plan()?;
                let s = plan.steps.get(step).ok_or_else(|| ReplayError::UnknownStep {
                    path: self.path.to_path_buf(),
                    topic: "/events".into(),
                    step,
                })?;
                if let StepKind::Hybrid(h) = &s.kind {
                    if self.steps.len() >= MAX_SERIES {
                        return Ok(());
                    }
                    let mut series = StepSeries::new(
                        step,
                        h.kind.command(),
                        s.span,
                        seconds(time),
                        h.switching,
                        plan.robot.joints.len().min(MAX_DOF),
                        Some(h.limits),
                        h.speed,
                    );
                    let target = (0..3)
                        .filter(|&i| h.switching.s_f[i] == 1)
                        .map(|i| h.force_ref[i].powi(2))
                        .sum::<f64>()
                        .sqrt();
                    let info = StepInfo {
                        policy: h.policy,
                        speed: h.speed,
                        speed_unit: h.speed_unit,
                        target,
                    };
                    series.rows_kept = self.budget.admit(series.source);
                    self.steps.push((series, info));
                }
            }
            Event::Ended { step } => {
                if let Some((s, _)) = self.steps.last_mut().filter(|(s, _)| s.step == step) {
                    s.end = seconds(time);
                }
            }
            Event::Stopped { text } => {
                // The stop is logged at the time the limit was hit, within its step (whose end
                // comes after the arm has been braked to rest).
                let t = seconds(time);
                if let Some((s, _)) = self.steps.last_mut().filter(|(s, _)| s.start <= t && t <= s.end) {
                    s.stop = Some(StopMark {
                        time: seconds(time),
                        text,
                    });
                }
            }
        }
        Ok(())
    }

    /// A tick with its step's sample is a row of the step's series.
    fn tick(&mut self, time: u64, tick: &TickMsg) {
        let Some(sample) = &tick.sample else {
            return;
        };
        let step = sample.step as usize;
        let Some((series, info)) = self.steps.last_mut().filter(|(s, _)| s.step == step) else {
            return;
        };
        let mut tau = [0.0; MAX_DOF];
        let torque = tick.joints.as_ref().map_or(&[][..], |j| &j.torque[..]);
        for (t, v) in tau.iter_mut().zip(torque) {
            *t = *v;
        }
        if let Some(p) = Policy::from_name(&tick.policy) {
            info.policy = p;
        }
        info.speed = sample.speed;
        series.speed = sample.speed;
        let kept = series.push(Row {
            time: seconds(time),
            applied: sample.applied.unwrap_or_default().array(),
            target: tick.wrench_ref.unwrap_or_default().array(),
            tilt: sample.tilt,
            force_command: tick.force_command.unwrap_or_default().array(),
            tau,
            counted: sample.counted,
        });
        if kept {
            self.budget.pushed(&mut self.steps, |(s, _)| s);
        }
    }
}

/// Read `path`, a `tactus run --log` file, through the guarded open (a regular file of at
/// most [`crate::io::MAX_LOG_BYTES`]): its plan and every hybrid step's series.
pub fn read(path: &Path) -> Result<Replay, ReplayError> {
    let bytes = crate::io::read(path, crate::io::Input::Log).map_err(|e| ReplayError::Read {
        path: path.to_path_buf(),
        source: e,
    })?;
    from_bytes(path, &bytes)
}

/// Largest record the reader accepts (a chunk's or a message's length, compressed or
/// not): 64 MiB, far above the writer's 1 MiB chunks, so a damaged length is an error and
/// not an allocation.
const MAX_RECORD_BYTES: usize = 64 << 20;

/// [`read`] on the file's bytes (`path` names it in messages).
///
/// The `/plan` message is read first, wherever it lies; then every message in log-time
/// order (from the chunk indexes; a file without them in file order), so a writer that
/// interleaves topics, or a plan logged at the same time as the first event, reads the same.
pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Replay, ReplayError> {
    let mcap_error = |source| mcap_error(path, source);
    if !bytes.starts_with(::mcap::MAGIC) {
        return Err(ReplayError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    // A complete file ends with its summary section and magic. One that does not was cut
    // short (a killed run): its complete chunks are read in file order up to the first
    // record that is not whole, so that what the run logged before it died is still drawn.
    let truncated = !bytes.ends_with(::mcap::MAGIC) || bytes.len() < 2 * ::mcap::MAGIC.len();
    let summary = if truncated {
        None
    } else {
        ::mcap::Summary::read(bytes).map_err(mcap_error)?
    };
    let mut last_time = None;
    let mut reader = Reader {
        path,
        plan: None,
        steps: Vec::new(),
        budget: RowBudget::default(),
    };
    let indexed = summary.as_ref().filter(|s| !s.chunk_indexes.is_empty());
    match indexed {
        Some(summary) => {
            let plan_only = ::mcap::sans_io::IndexedReaderOptions::new().include_topics(["/plan"]);
            indexed_messages(bytes, summary, plan_only, &mut |topic, time, data| {
                if reader.plan.is_none() {
                    reader.message(topic, time, data)?;
                }
                Ok(())
            })
            .map_err(|e| e.into_replay(path))?;
            reader.plan()?;
            let all = ::mcap::sans_io::IndexedReaderOptions::new();
            // Every `/plan` in its turn: a REPL session's log announces a longer plan as
            // steps are added, and an event names a step of the latest `/plan` before it
            // (`log::writer`). Reading the first only, a tester's REPL log was refused.
            indexed_messages(bytes, summary, all, &mut |topic, time, data| {
                reader.message(topic, time, data)
            })
            .map_err(|e| e.into_replay(path))?;
        }
        None => {
            for pass in [true, false] {
                let options = if truncated {
                    ::mcap::read::Options::IgnoreEndMagic.into()
                } else {
                    Default::default()
                };
                for message in ::mcap::MessageStream::new_with_options(bytes, options).map_err(mcap_error)? {
                    let m = match message {
                        Ok(m) => m,
                        // The end of what a cut-short file holds whole.
                        Err(_) if truncated => break,
                        Err(e) => return Err(mcap_error(e)),
                    };
                    last_time = Some(m.log_time);
                    let is_plan = m.channel.topic == "/plan";
                    // The first `/plan`, then every message in its turn (as above).
                    if !pass || (is_plan && reader.plan.is_none()) {
                        reader.message(&m.channel.topic, m.log_time, &m.data)?;
                    }
                }
                if pass && truncated && reader.plan.is_none() {
                    return Err(ReplayError::EndsBeforeItsFirstChunk {
                        path: path.to_path_buf(),
                    });
                }
                if pass {
                    reader.plan()?;
                }
            }
        }
    }
    let plan = reader.plan.ok_or_else(|| ReplayError::NotTactus {
        path: path.to_path_buf(),
    })?;
    Ok(Replay {
        plan,
        steps: reader.steps,
        ends_early: truncated.then(|| last_time.map_or(0.0, |t| t as f64 * 1e-9)),
    })
}

/// What [`indexed_messages`] calls with each message: topic, log time, data.
type EachMessage<'a> = dyn FnMut(&str, u64, &[u8]) -> Result<(), ReplayError> + 'a;

/// What stopped [`indexed_messages`]: the file, or what a message said.
enum Stop {
    Mcap(::mcap::McapError),
    Replay(ReplayError),
}

/// What the `mcap` reader's error means for `path`: a compression this build leaves out
/// (zstd without the `zstd` feature) is not damage, and says how to read the file.
fn mcap_error(path: &Path, source: ::mcap::McapError) -> ReplayError {
    match source {
        ::mcap::McapError::UnsupportedCompression(compression) => ReplayError::Compression {
            path: path.to_path_buf(),
            compression,
        },
        source => ReplayError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    }
}

impl From<ReplayError> for Stop {
    fn from(e: ReplayError) -> Self {
        Stop::Replay(e)
    }
}

impl Stop {
    fn into_replay(self, path: &Path) -> ReplayError {
        match self {
            Stop::Mcap(source) => mcap_error(path, source),
            Stop::Replay(e) => e,
        }
    }
}

/// Hand every message `options` selects to `each` (topic, log time, data), in log-time
/// order (equal times in file order), reading chunks out of `bytes` as the indexes say.
fn indexed_messages(
    bytes: &[u8],
    summary: &::mcap::Summary,
    options: ::mcap::sans_io::IndexedReaderOptions,
    each: &mut EachMessage<'_>,
) -> Result<(), Stop> {
    use ::mcap::sans_io::IndexedReadEvent;
    let options = options
        .with_order(::mcap::sans_io::indexed_reader::ReadOrder::LogTime)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = ::mcap::sans_io::IndexedReader::new_with_options(summary, options).map_err(Stop::Mcap)?;
    while let Some(event) = reader.next_event() {
        match event.map_err(Stop::Mcap)? {
            IndexedReadEvent::ReadChunkRequest { offset, length } => {
                let chunk = usize::try_from(offset)
                    .ok()
                    .and_then(|start| bytes.get(start..start.checked_add(length)?))
                    .ok_or(Stop::Mcap(::mcap::McapError::UnexpectedEof))?;
                reader.insert_chunk_record_data(offset, chunk).map_err(Stop::Mcap)?;
            }
            IndexedReadEvent::Message { header, data } => {
                // A message on a channel the summary does not have is not one of ours.
                if let Some(channel) = summary.channels.get(&header.channel_id) {
                    each(&channel.topic, header.log_time, data)?;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::log::schema::encode_tick;
    use crate::log::writer::describe;
    use crate::plan::SourceRef;
    use crate::runtime::{RunEvent, StepOutcome, StepSample, StopReason};
    use prost::Message;

    /// The mirror decodes what the writer encodes, field by field, with and without a sample.
    #[test]
    fn the_mirror_decodes_the_tick_encoding() {
        let sample = StepSample {
            time: 1.0,
            step: 4,
            applied: nalgebra::Vector6::new(1.5, -3.0, 3.5, 0.25, -1.5, 1e-9),
            tilt: 0.0123,
            touching: true,
            deviation: 2e-4,
            counted: true,
            speed: 0.05,
        };
        let mut r = crate::runtime::TickRecord::zeroed(6);
        r.step = 4;
        r.policy = Some(Policy::Case3);
        r.wrench_ref[1] = -4.0;
        r.force_command[0] = -1.0;
        r.tau = crate::robot::dynamics::JointVector::from_fn(|i, _| i as f64 - 2.0);
        r.condition = 12.5;
        let mut buf = Vec::new();
        encode_tick(&mut buf, &r, Some(&sample));
        let t = TickMsg::decode(&buf[..]).unwrap();
        assert_eq!((t.step, t.policy.as_str()), (4, "case3"));
        assert_eq!(t.wrench_ref.unwrap().array()[1], -4.0);
        assert_eq!(t.force_command.unwrap().array()[0], -1.0);
        assert_eq!(t.joints.unwrap().torque, [-2.0, -1.0, 0.0, 1.0, 2.0, 3.0]);
        let d = t.sample.unwrap();
        assert_eq!(
            (d.step, d.tilt, d.touching, d.deviation, d.counted, d.speed),
            (4, 0.0123, true, 2e-4, true, 0.05)
        );
        assert_eq!(d.applied.unwrap().array(), [1.5, -3.0, 3.5, 0.25, -1.5, 1e-9]);
        encode_tick(&mut buf, &r, None);
        assert_eq!(TickMsg::decode(&buf[..]).unwrap().sample, None);
    }

    /// Each step event reads back as the event it was written from.
    #[test]
    fn events_read_back() {
        let source = SourceRef {
            start: 10,
            end: 20,
            line: 56,
            column: 1,
        };
        let started = RunEvent::StepStarted {
            step: 4,
            command: "follow edge",
            source,
            time: 1.0,
        };
        let ended = RunEvent::StepEnded {
            step: 4,
            command: "wipe",
            source,
            outcome: StepOutcome::Stopped(StopReason::ContactLost),
            time: 2.0,
        };
        assert_eq!(parse_event(&describe(&started).2), Some(Event::Started { step: 4 }));
        assert_eq!(parse_event(&describe(&ended).2), Some(Event::Ended { step: 4 }));
        let text = "force limit 9 N exceeded (9.0 N, mostly along z) at t = 4.331 s";
        let stopped = format!("protective stop during `wipe` (line 56): {text}");
        assert_eq!(parse_event(&stopped), Some(Event::Stopped { text: text.into() }));
        assert_eq!(parse_event("something else"), None);
    }
}
