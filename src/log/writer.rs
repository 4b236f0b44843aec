//! The writer thread: it owns the SDK channels, turns each record into messages and logs
//! them with the simulated time as log time. It consumes records in the order the run
//! produced them, so two runs of one plan give the same messages, byte for byte.
//!
//! A tick is one `/tick` message (with its step's sample, which the run hands over right
//! after the tick), and the 3D topics (`/tf`, `/scene`, `/pose/*`) at [`super::RATE_3D`]:
//! about 1.25 messages a tick, where eight a tick cost 3,000 instructions each in the SDK
//! and mcap alone (docs/performance.md, logging on one core).

use super::scene::{nanos, pose, timestamp, Scene, WORLD};
use super::schema::encode_tick;
use super::schema::Tick;
use crate::plan::Plan;
use crate::runtime::{RunEvent, StepOutcome, StepSample, TickRecord};
use foxglove::messages::log::Level;
use foxglove::messages::{FrameTransforms, Log, PoseInFrame, SceneUpdate};
use foxglove::{Context, Encode, FoxgloveError, PartialMetadata, RawChannel, Schema};
use nalgebra::Isometry3;
use std::marker::PhantomData;
use std::sync::mpsc::{Receiver, Sender};
use std::sync::Arc;

/// What the control thread hands over: a tick (plain `Copy` data, no allocation) or an event.
// Ticks are nearly every record; boxing them would allocate on the control thread each tick.
#[allow(clippy::large_enum_variant)]
pub enum Record {
    Tick(TickRecord),
    Event(RunEvent),
    /// A hybrid step's measurement, right after its tick.
    Sample(StepSample),
    /// The plan changed (a REPL session grows its plan as commands are typed): logged on
    /// `/plan` at this simulated time, so that every step a later event names is in the
    /// latest `/plan` before it. The plan's JSON and its script.
    Plan {
        time: f64,
        json: Arc<Vec<u8>>,
        source: String,
    },
}

/// Topics, in the order docs/log.md lists them (indexed by [`Topic`]).
pub const TOPICS: [&str; 9] = [
    "/tick",
    "/tf",
    "/scene",
    "/pose/tcp",
    "/pose/reference",
    "/pose/virtual_target",
    "/events",
    "/plan",
    "/parts",
];

/// Index of a topic in [`TOPICS`].
#[derive(Clone, Copy)]
enum Topic {
    Tick,
    Tf,
    Scene,
    Tcp,
    Reference,
    VirtualTarget,
    Events,
    Plan,
    Parts,
}

/// The JSON schema `/plan` is announced with: an object, the plan as `tactus compile`
/// prints it (its fields are documented in `src/plan/step.rs`).
const PLAN_SCHEMA: &str =
    r#"{"title":"tactus.Plan","description":"The compiled step plan, as `tactus compile` prints it","type":"object"}"#;

/// A channel of `T` messages: announced exactly as the SDK's `Channel<T>` announces it
/// (`T`'s schema and message encoding), but logged from bytes the writer encodes into its
/// own reused buffer ([`log`]). The SDK's `Channel<T>::log` encodes every message
/// into a fresh small-vector buffer that checks its capacity on each byte it puts: a third
/// of the writer's instructions (docs/performance.md, logging). The bytes are `T::encode`'s
/// either way, so the file is the same.
struct Typed<T> {
    raw: Arc<RawChannel>,
    _message: PhantomData<fn(&T)>,
}

impl<T: Encode> Typed<T> {
    fn new(ctx: &Arc<Context>, topic: &str) -> Result<Typed<T>, FoxgloveError> {
        let raw = ctx
            .channel_builder(topic)
            .message_encoding(T::get_message_encoding())
            .schema(T::get_schema())
            .build_raw()?;
        Ok(Typed {
            raw,
            _message: PhantomData,
        })
    }
}

/// `/parts`'s one message, encoded (no entities for a plan without mesh parts: every
/// topic has its message).
fn parts_message(scene: &Scene) -> Arc<Vec<u8>> {
    Arc::new(prost::Message::encode_to_vec(&scene.parts_update()))
}

/// One channel per topic, on the run's own context.
pub struct Channels {
    tick: Typed<Tick>,
    tf: Typed<FrameTransforms>,
    scene: Typed<SceneUpdate>,
    tcp: Typed<PoseInFrame>,
    reference: Typed<PoseInFrame>,
    virtual_target: Typed<PoseInFrame>,
    events: Typed<Log>,
    pub plan: Arc<RawChannel>,
    /// `/parts`: the mesh workpieces, once (see `Scene::parts_update`).
    pub parts: Arc<RawChannel>,
}

impl Channels {
    pub fn new(ctx: &Arc<Context>) -> Result<Channels, FoxgloveError> {
        let plan = ctx
            .channel_builder("/plan")
            .message_encoding("json")
            .schema(Schema::new("tactus.Plan", "jsonschema", PLAN_SCHEMA.as_bytes()))
            .build_raw()?;
        // The order of creation fixes the channel ids in the file.
        Ok(Channels {
            tick: Typed::new(ctx, "/tick")?,
            tf: Typed::new(ctx, "/tf")?,
            scene: Typed::new(ctx, "/scene")?,
            tcp: Typed::new(ctx, "/pose/tcp")?,
            reference: Typed::new(ctx, "/pose/reference")?,
            virtual_target: Typed::new(ctx, "/pose/virtual_target")?,
            events: Typed::new(ctx, "/events")?,
            plan,
            // After `/plan`: the other channels keep the ids they had before it came.
            parts: Typed::<SceneUpdate>::new(ctx, "/parts")?.raw,
        })
    }
}

/// What the writer logged.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WriterStats {
    /// Messages per topic, indexed like [`TOPICS`].
    pub per_topic: [u64; TOPICS.len()],
    /// Simulated time of the last record, s.
    pub duration: f64,
    /// CPU time the writer thread used, s (see [`super::thread_cpu_time`]); `None` when
    /// the control thread wrote the log itself ([`super::WriterMode::Inline`]).
    pub cpu: Option<f64>,
    /// Batches of records the control thread handed to a writer thread: each is one
    /// wake-up of the writer (0 when the control thread wrote the log itself).
    pub handovers: u64,
}

impl WriterStats {
    pub fn messages(&self) -> u64 {
        self.per_topic.iter().sum()
    }
}

pub struct Writer {
    channels: Channels,
    scene: Scene,
    plan_json: Arc<Vec<u8>>,
    /// `/parts`'s message.
    parts: Arc<Vec<u8>>,
    /// The script, for the `file` field of `/events`.
    source: String,
    /// Period of the 3D topics, ns; the slot of the last one logged.
    period_3d: u64,
    last_slot: Option<u64>,
    stats: WriterStats,
    /// Every message is encoded here, then handed to the sinks as bytes (see [`Typed`]).
    buf: Vec<u8>,
    /// The 3D topics' pose message, refilled each time.
    pose: PoseInFrame,
    /// The tick waiting for its step's sample, which the run hands over right after the
    /// tick (a hybrid step's), or for the next record (any other tick).
    pending: Option<TickRecord>,
}

impl Writer {
    /// `rate_3d`: messages per simulated second on `/tf` and `/scene`.
    pub fn new(plan: &Plan, channels: Channels, plan_json: Arc<Vec<u8>>, rate_3d: f64) -> Writer {
        let scene = Scene::new(plan);
        Writer {
            channels,
            parts: parts_message(&scene),
            scene,
            plan_json,
            source: plan.source.clone(),
            period_3d: (1e9 / rate_3d.max(1e-3)).round().max(1.0) as u64,
            last_slot: None,
            stats: WriterStats::default(),
            buf: Vec::with_capacity(4096),
            pose: PoseInFrame {
                timestamp: None,
                frame_id: WORLD.into(),
                pose: None,
            },
            pending: None,
        }
    }

    /// Log `/plan` at time 0, the first message of every log, then `/parts`.
    pub fn begin(&mut self) {
        self.channels
            .plan
            .log_with_meta(&self.plan_json, PartialMetadata::with_log_time(0u64));
        self.count(Topic::Plan);
        self.channels
            .parts
            .log_with_meta(&self.parts, PartialMetadata::with_log_time(0u64));
        self.count(Topic::Parts);
    }

    /// Log one record's messages (a tick waits for its sample, see [`Writer::tick`]).
    pub fn record(&mut self, record: Record) {
        match record {
            Record::Tick(r) => self.tick(&r),
            // An event between a tick and its sample leaves the tick waiting.
            Record::Event(e) => self.event(&e),
            Record::Sample(s) => self.sample(&s),
            Record::Plan { time, json, source } => self.plan(time, &json, source),
        }
    }

    /// Log the waiting tick; what was logged. `cpu` is left to the caller.
    pub fn end(mut self) -> WriterStats {
        self.flush_tick(None);
        self.stats
    }

    /// The writer thread: log every record until the run drops its sender; hand each
    /// emptied batch back.
    pub fn run(mut self, batches: Receiver<Vec<Record>>, recycle: Sender<Vec<Record>>) -> WriterStats {
        self.begin();
        for mut batch in batches {
            self.stats.handovers += 1;
            for record in batch.drain(..) {
                self.record(record);
            }
            // The run may have finished and dropped its end: then the batch is just freed.
            let _ = recycle.send(batch);
        }
        let mut stats = self.end();
        stats.cpu = super::thread_cpu_time();
        stats
    }

    /// A new plan on `/plan` at simulated time `time`, s (the REPL's session grew it).
    pub fn plan(&mut self, time: f64, json: &[u8], source: String) {
        self.flush_tick(None);
        self.channels
            .plan
            .log_with_meta(json, PartialMetadata::with_log_time(nanos(time)));
        self.count(Topic::Plan);
        self.source = source;
    }

    /// `/parts`'s message, for a live view to send each client that subscribes.
    pub fn parts(&self) -> Arc<Vec<u8>> {
        self.parts.clone()
    }

    fn count(&mut self, topic: Topic) {
        self.stats.per_topic[topic as usize] += 1;
    }

    /// A tick: the 3D topics on the first tick of each of their periods; its `/tick`
    /// message once it is known whether a sample follows.
    pub fn tick(&mut self, r: &TickRecord) {
        self.flush_tick(None);
        let t = nanos(r.time);
        self.stats.duration = r.time;
        let slot = t / self.period_3d;
        if self.last_slot != Some(slot) {
            self.last_slot = Some(slot);
            let (c, buf, pose) = (&self.channels, &mut self.buf, &mut self.pose);
            log(buf, &c.tf, &self.scene.transforms(r), t);
            if c.scene.raw.has_sinks() {
                self.scene.encode_update(r, buf);
                c.scene.raw.log_with_meta(buf, PartialMetadata::with_log_time(t));
            }
            log(buf, &c.tcp, in_world(pose, r.time, &r.tcp), t);
            log(buf, &c.reference, in_world(pose, r.time, &r.reference), t);
            log(buf, &c.virtual_target, in_world(pose, r.time, &r.virtual_target), t);
            for topic in [
                Topic::Tf,
                Topic::Scene,
                Topic::Tcp,
                Topic::Reference,
                Topic::VirtualTarget,
            ] {
                self.count(topic);
            }
        }
        self.pending = Some(*r);
    }

    /// A hybrid step's sample: logged in its tick's message (the tick just before it).
    pub fn sample(&mut self, s: &StepSample) {
        // The run samples only right after a tick; a sample without one has no message.
        if self.pending.is_some_and(|r| r.time == s.time && r.step == s.step) {
            self.flush_tick(Some(s));
        }
    }

    /// Log the waiting tick's `/tick` message, with `sample` if it has one.
    fn flush_tick(&mut self, sample: Option<&StepSample>) {
        let Some(r) = self.pending.take() else {
            return;
        };
        if self.channels.tick.raw.has_sinks() {
            encode_tick(&mut self.buf, &r, sample);
            let meta = PartialMetadata::with_log_time(nanos(r.time));
            self.channels.tick.raw.log_with_meta(&self.buf, meta);
        }
        self.count(Topic::Tick);
    }

    pub fn event(&mut self, e: &RunEvent) {
        let (time, level, message, line) = describe(e);
        let log = Log {
            timestamp: Some(timestamp(time)),
            level: level as i32,
            message,
            name: "tactus".into(),
            file: self.source.clone(),
            line: u32::try_from(line).unwrap_or(u32::MAX),
        };
        self::log(&mut self.buf, &self.channels.events, &log, nanos(time));
        self.count(Topic::Events);
    }
}

/// Encode `msg` into `buf` (emptied first, its capacity kept) and log the bytes on
/// `channel` at log time `nanos`, as `Channel<T>::log_with_time` would.
fn log<T: Encode>(buf: &mut Vec<u8>, channel: &Typed<T>, msg: &T, nanos: u64) {
    if !channel.raw.has_sinks() {
        return;
    }
    buf.clear();
    if let Some(len) = msg.encoded_len() {
        buf.reserve(len);
    }
    // Encoding fails only on a buffer that cannot grow; a `Vec` grows.
    if msg.encode(buf).is_ok() {
        channel.raw.log_with_meta(buf, PartialMetadata::with_log_time(nanos));
    }
}

/// `msg` (whose frame is [`WORLD`]) set to pose `p` at `time`.
fn in_world<'a>(msg: &'a mut PoseInFrame, time: f64, p: &Isometry3<f64>) -> &'a PoseInFrame {
    msg.timestamp = Some(timestamp(time));
    msg.pose = Some(pose(p));
    msg
}

/// An event as a log line: time, level, text and the script line it points at.
pub(super) fn describe(e: &RunEvent) -> (f64, Level, String, usize) {
    match e {
        RunEvent::StepStarted {
            step,
            command,
            source,
            time,
        } => (
            *time,
            Level::Info,
            format!("step {}: `{command}` started (line {})", step + 1, source.line),
            source.line,
        ),
        RunEvent::StepEnded {
            step,
            command,
            source,
            outcome,
            time,
        } => {
            let (level, how) = match outcome {
                StepOutcome::Done => (Level::Info, "done".to_string()),
                StepOutcome::GuardFired(g) => (Level::Info, format!("done, guard fired: {g}")),
                StepOutcome::Skipped(why) => (Level::Warning, format!("skipped: {why}")),
                StepOutcome::Stopped(reason) => (Level::Error, format!("stopped: {reason}")),
            };
            (
                *time,
                level,
                format!("step {}: `{command}` {how} (line {})", step + 1, source.line),
                source.line,
            )
        }
        RunEvent::Recovery { step, recovery } => (
            recovery.ended_at,
            if recovery.regained.is_some() {
                Level::Warning
            } else {
                Level::Error
            },
            format!("step {}: contact lost; {}", step + 1, recovery.text()),
            0,
        ),
        RunEvent::Stopped(stop) => (
            stop.time,
            Level::Error,
            format!(
                "protective stop during `{}` (line {}): {} at t = {:.3} s",
                stop.command, stop.source.line, stop.reason, stop.time
            ),
            stop.source.line,
        ),
    }
}
