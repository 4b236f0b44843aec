//! The run summary as stable JSON (`tactus run --summary out.json`): the printed summary's
//! facts and figures, in SI units like the plan (s, N, N·m, rad, m), with the figures the
//! text derives (RMS error, sensed friction) spelled out so that no reader has to redo them.
//!
//! The shape is built from small view structs with derived `Serialize`, so the field order is
//! the declaration order and a renamed field is a visible diff in `tests/golden/runs`.

use super::{ExpectationResult, HybridMetrics, RunSummary, Status, StepOutcome, Verdict};
use crate::plan::{Comparison, Metric, Policy, SourceRef, Statistic, Switching};
use crate::runtime::stats::Stats;
use crate::runtime::{Stop, StopReason};
use serde::{Serialize, Serializer};

impl Serialize for RunSummary {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        SummaryJson {
            task: &self.task,
            status: self.status(),
            status_text: self.status_text(),
            duration: self.duration,
            saturated_ticks: self.saturated_ticks,
            steps: &self.steps,
            stop: self.stop.as_ref().map(StopJson::from),
            expectations: self
                .expectations
                .iter()
                .map(|e| ExpectationJson::new(e, self))
                .collect(),
        }
        .serialize(s)
    }
}

#[derive(Serialize)]
struct SummaryJson<'a> {
    task: &'a str,
    /// `completed`, `stopped`, `held_back` (a step's tool fell behind its path) or
    /// `expectation_failed`.
    status: Status,
    /// The summary's last line.
    status_text: String,
    /// Simulated time of the whole run, s.
    duration: f64,
    saturated_ticks: usize,
    steps: &'a [super::StepReport],
    stop: Option<StopJson<'a>>,
    expectations: Vec<ExpectationJson>,
}

/// A protective stop: `E060`, its message as the diagnostic prints it, when, and the step's
/// place in the script.
#[derive(Serialize)]
struct StopJson<'a> {
    code: &'static str,
    message: String,
    reason: ReasonJson<'a>,
    /// Time since the start of the run, s.
    time: f64,
    command: &'static str,
    span: SourceRef,
    /// Joint positions (rad, m) and the TCP position (world, m) at the stop.
    q: &'a [f64],
    tcp: [f64; 3],
}

impl<'a> From<&'a Stop> for StopJson<'a> {
    fn from(stop: &'a Stop) -> Self {
        StopJson {
            code: crate::diag::Code::E060.as_str(),
            message: stop.to_string(),
            reason: ReasonJson::from(&stop.reason),
            time: stop.time,
            command: stop.command,
            span: stop.source,
            q: &stop.arm.q,
            tcp: stop.arm.tcp,
        }
    }
}

/// A stop reason: its kind, its text, and its numbers (SI).
#[derive(Serialize)]
struct ReasonJson<'a> {
    #[serde(flatten)]
    kind: ReasonKind<'a>,
    text: String,
}

#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum ReasonKind<'a> {
    ForceLimit {
        limit: f64,
        measured: f64,
        axis: char,
    },
    MomentLimit {
        limit: f64,
        measured: f64,
        axis: char,
    },
    TiltLimit {
        limit: f64,
        measured: f64,
        axis: char,
    },
    PathDeviation {
        limit: f64,
        measured: f64,
    },
    ContactLost,
    ContactLostTooOften {
        losses: u64,
        retries: u64,
    },
    NoContact {
        within: f64,
    },
    GuardTimeout {
        within: f64,
        force: f64,
    },
    ApproachTooFar {
        distance: f64,
        force: f64,
    },
    TargetNotReached {
        distance: f64,
        force: f64,
    },
    Control,
    Interrupted,
    Plant {
        message: &'a str,
    },
    JointLimit {
        joint: &'a str,
        position: f64,
        lower: f64,
        upper: f64,
    },
    JointVelocity {
        joint: &'a str,
        measured: f64,
        limit: f64,
        unit: &'a str,
    },
    EffortSaturated {
        joint: &'a str,
        effort: f64,
        held: f64,
    },
    Workspace {
        tcp: [f64; 3],
        margin: f64,
    },
    OutOfReach {
        residual: f64,
    },
    /// `fault`: `non_finite`, `stale` or `drift`.
    SensorFault {
        fault: &'static str,
    },
    DeadlineMissed {
        consecutive: usize,
        late: u64,
    },
    RunTooLong {
        limit: f64,
    },
}

impl<'a> From<&'a StopReason> for ReasonJson<'a> {
    fn from(r: &'a StopReason) -> Self {
        let kind = match r {
            StopReason::ForceLimit { limit, measured, axis } => ReasonKind::ForceLimit {
                limit: *limit,
                measured: *measured,
                axis: *axis,
            },
            StopReason::MomentLimit { limit, measured, axis } => ReasonKind::MomentLimit {
                limit: *limit,
                measured: *measured,
                axis: *axis,
            },
            StopReason::TiltLimit { limit, measured, axis } => ReasonKind::TiltLimit {
                limit: *limit,
                measured: *measured,
                axis: *axis,
            },
            StopReason::PathDeviation { limit, measured } => ReasonKind::PathDeviation {
                limit: *limit,
                measured: *measured,
            },
            StopReason::ContactLost => ReasonKind::ContactLost,
            StopReason::ContactLostTooOften { losses, retries } => ReasonKind::ContactLostTooOften {
                losses: *losses,
                retries: *retries,
            },
            StopReason::NoContact { within } => ReasonKind::NoContact { within: *within },
            StopReason::GuardTimeout { within, force } => ReasonKind::GuardTimeout {
                within: *within,
                force: *force,
            },
            StopReason::ApproachTooFar { distance, force } => ReasonKind::ApproachTooFar {
                distance: *distance,
                force: *force,
            },
            StopReason::TargetNotReached { distance, force } => ReasonKind::TargetNotReached {
                distance: *distance,
                force: *force,
            },
            StopReason::Control(_) => ReasonKind::Control,
            StopReason::Interrupted => ReasonKind::Interrupted,
            StopReason::Plant { message } => ReasonKind::Plant { message },
            StopReason::JointLimit {
                joint,
                position,
                lower,
                upper,
            } => ReasonKind::JointLimit {
                joint,
                position: *position,
                lower: *lower,
                upper: *upper,
            },
            StopReason::JointVelocity {
                joint,
                measured,
                limit,
                unit,
            } => ReasonKind::JointVelocity {
                joint,
                measured: *measured,
                limit: *limit,
                unit,
            },
            StopReason::EffortSaturated { joint, effort, held } => ReasonKind::EffortSaturated {
                joint,
                effort: *effort,
                held: *held,
            },
            StopReason::Workspace { tcp, margin } => ReasonKind::Workspace {
                tcp: *tcp,
                margin: *margin,
            },
            StopReason::OutOfReach { residual } => ReasonKind::OutOfReach { residual: *residual },
            StopReason::SensorFault { fault } => ReasonKind::SensorFault {
                fault: match fault {
                    crate::runtime::SensorFault::NonFinite => "non_finite",
                    crate::runtime::SensorFault::Stale { .. } => "stale",
                    crate::runtime::SensorFault::Drift { .. } => "drift",
                },
            },
            StopReason::DeadlineMissed { consecutive, late, .. } => ReasonKind::DeadlineMissed {
                consecutive: *consecutive,
                late: *late,
            },
            StopReason::RunTooLong { limit } => ReasonKind::RunTooLong { limit: *limit },
        };
        ReasonJson {
            kind,
            text: r.to_string(),
        }
    }
}

/// `{"kind": "done" | "guard_fired" | "skipped" | "stopped", "text": …}` with the guard, the
/// reason for skipping, or the stop reason.
impl Serialize for StepOutcome {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        #[serde(tag = "kind", rename_all = "snake_case")]
        enum Kind<'a> {
            Done,
            GuardFired { guard: &'a str },
            Skipped { reason: &'a str },
            Stopped { reason: ReasonJson<'a> },
        }
        #[derive(Serialize)]
        struct OutcomeJson<'a> {
            #[serde(flatten)]
            kind: Kind<'a>,
            text: String,
        }
        let kind = match self {
            StepOutcome::Done => Kind::Done,
            StepOutcome::GuardFired(g) => Kind::GuardFired { guard: g },
            StepOutcome::Skipped(r) => Kind::Skipped { reason: r },
            StepOutcome::Stopped(r) => Kind::Stopped {
                reason: ReasonJson::from(r),
            },
        };
        OutcomeJson {
            kind,
            text: self.text(),
        }
        .serialize(s)
    }
}

/// A hybrid step's figures over its moving phase: each signal's statistics and what the
/// summary derives from them.
impl Serialize for HybridMetrics {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let target = self.target();
        MetricsJson {
            policy: self.policy,
            speed: self.speed,
            force_ref: self.force_ref,
            switching: self.switching,
            samples: self.samples,
            target_force: target,
            rms_error_percent: 100.0 * self.rms_error() / target.max(1e-9),
            force: (&self.force).into(),
            force_error: (&self.force_error).into(),
            moment: (&self.moment).into(),
            tilt: (&self.tilt).into(),
            path_error: (&self.path_error).into(),
            path_length: self.path_length,
            held_back: self.held_back(),
            contact_loss: self.contact_loss,
            min_corners: self.min_corners.filter(|_| self.face_tool),
            contact_points: self.contact_points,
            axis_error: std::array::from_fn(|i| (self.switching.s_f[i] == 1).then(|| (&self.axis_error[i]).into())),
            sensed_friction: self.friction_ratio(),
            friction_tangential: self.friction_tangential,
            friction_normal: self.friction_normal,
        }
        .serialize(s)
    }
}

#[derive(Serialize)]
struct MetricsJson {
    policy: Policy,
    /// Cruise speed, m/s.
    speed: f64,
    force_ref: [f64; 3],
    switching: Switching,
    /// Ticks of the moving phase the figures are over.
    samples: usize,
    /// Magnitude of the force target on the force-controlled axes, N.
    target_force: f64,
    /// RMS force error as a percentage of the target.
    rms_error_percent: f64,
    /// Normal force (N), its error (N), the moment's magnitude (N·m), the tilt (rad) and the
    /// path deviation (m), per tick.
    force: StatsJson,
    force_error: StatsJson,
    moment: StatsJson,
    tilt: StatsJson,
    path_error: StatsJson,
    /// The path's length, m (0 for a `hold`).
    path_length: f64,
    /// The tool fell behind its path by a quarter of the path's length or more (and 1 mm): the step did not do
    /// its path (the run ends `held_back`, exit status 4).
    held_back: bool,
    /// s.
    contact_loss: f64,
    /// Fewest face corners in contact at one tick (`null`: the plant cannot tell, or the
    /// tool is round).
    min_corners: Option<u32>,
    /// Fewest and most contact points at one tick while touching (`null`: not observed).
    contact_points: Option<(usize, usize)>,
    /// The force error on each task axis, N (`null` on position-controlled axes).
    axis_error: [Option<StatsJson>; 3],
    /// Tangential over normal force while cruising (`null`: no cruise sample).
    sensed_friction: Option<f64>,
    /// Σ of the tangential and the normal contact force while cruising, N.
    friction_tangential: f64,
    friction_normal: f64,
}

/// One signal's statistics; `null` where the series is empty. The sums let a reader merge
/// steps as the expectations do.
#[derive(Serialize)]
struct StatsJson {
    count: usize,
    sum: f64,
    sum_sq: f64,
    min: Option<f64>,
    max: Option<f64>,
    mean: Option<f64>,
    rms: Option<f64>,
    #[serde(rename = "final")]
    last: Option<f64>,
}

impl From<&Stats> for StatsJson {
    fn from(s: &Stats) -> Self {
        StatsJson {
            count: s.count,
            sum: s.sum,
            sum_sq: s.sum_sq,
            min: s.get(Statistic::Min),
            max: s.get(Statistic::Max),
            mean: s.get(Statistic::Mean),
            rms: s.get(Statistic::Rms),
            last: s.get(Statistic::Final),
        }
    }
}

/// One `expect`: the clause as written (SI), the measured value, and the verdict.
#[derive(Serialize)]
struct ExpectationJson {
    statistic: Statistic,
    metric: Metric,
    cmp: Comparison,
    value: f64,
    span: SourceRef,
    /// The clause in display units, as the summary prints it.
    text: String,
    /// SI; `null` when the run had nothing to measure it on.
    measured: Option<f64>,
    verdict: Verdict,
}

impl ExpectationJson {
    fn new(e: &ExpectationResult, summary: &RunSummary) -> Self {
        ExpectationJson {
            statistic: e.spec.statistic,
            metric: e.spec.metric,
            cmp: e.spec.cmp,
            value: e.spec.value,
            span: e.spec.span,
            text: e.spec_text(),
            measured: e.measured,
            verdict: summary.verdict(e),
        }
    }
}
