//! What a run shows of itself, tick by tick and step by step, to whoever records it (the
//! MCAP log, the live view, plots). Plain data handed to a [`Recorder`]; recording never
//! changes what the run computes.

use super::{StepOutcome, Stop};
use crate::plan::{Policy, SourceRef, Switching};
use crate::plant::ContactReading;
use crate::robot::dynamics::{JointVector, MAX_DOF};
use nalgebra::{Isometry3, UnitQuaternion, Vector6};

/// One control tick: the state the command was computed from, the command, and the
/// controller's internals. Frames: poses in the world; wrenches in the task frame.
#[derive(Clone, Copy, Debug)]
pub struct TickRecord {
    /// Simulated (or arm) time after the tick, s.
    pub time: f64,
    /// Index of the executing step in execution order (repeats unrolled), from 0.
    pub step: usize,
    pub dof: usize,
    pub q: JointVector,
    pub qd: JointVector,
    pub tau: JointVector,
    pub saturated: [bool; MAX_DOF],
    /// The control law in effect (`None` during joint-space moves).
    pub policy: Option<Policy>,
    pub switching: Switching,
    /// Axes of the task frame in the world.
    pub task_frame: UnitQuaternion<f64>,
    /// The wrench the tool applies as the sensor measures it after this tick (the reading
    /// the limits judge; the next tick's input), in `task_frame`.
    pub measured: Vector6<f64>,
    /// The force loop's command `S F_fm` and the control wrench `F` of eq. (9)/(10).
    pub force_command: Vector6<f64>,
    pub control_wrench: Vector6<f64>,
    /// The force/moment target of this tick (ramped), and the force loop's integral.
    pub wrench_ref: Vector6<f64>,
    pub force_integral: Vector6<f64>,
    /// The motion loop's impedance acceleration `Ẍ_po` (eq. 10, line 5).
    pub xdd_po: Vector6<f64>,
    pub tcp: Isometry3<f64>,
    pub reference: Isometry3<f64>,
    pub virtual_target: Isometry3<f64>,
    /// Jacobian condition number (exact when the recorder [needs it](Recorder::needs_condition))
    /// and the eq. (6) step's residual.
    pub condition: f64,
    pub ik_residual: f64,
    /// Ground truth after the tick, when the plant is a simulator.
    pub contact: Option<ContactReading>,
    pub tool_face: Option<Isometry3<f64>>,
}

/// Something that happened between ticks.
#[derive(Clone, Debug)]
pub enum RunEvent {
    StepStarted {
        step: usize,
        command: &'static str,
        source: SourceRef,
        time: f64,
    },
    StepEnded {
        step: usize,
        command: &'static str,
        source: SourceRef,
        outcome: StepOutcome,
        time: f64,
    },
    Stopped(Stop),
    /// `on contact_lost retry`: one re-approach of step `step`, made or failed.
    Recovery {
        step: usize,
        recovery: super::Recovery,
    },
}

/// What a hybrid step (`wipe`, `follow edge`) measured at one tick, after the plant moved:
/// the very values its supervision and its [`super::HybridMetrics`] see. The tilt here is
/// against the real surface when a simulator can tell, which no [`TickRecord`] carries, and
/// `counted` says whether the metrics took the tick (only the moving phase), so whoever
/// plots a step can reproduce the summary's figures exactly.
#[derive(Clone, Copy, Debug)]
pub struct StepSample {
    /// Simulated (or arm) time after the tick, s: the same as the tick's [`TickRecord::time`].
    pub time: f64,
    /// Index of the step, as in [`TickRecord::step`].
    pub step: usize,
    /// The wrench the tool applies, task frame, after the tick.
    pub applied: Vector6<f64>,
    /// Tilt of the tool face against the surface, rad.
    pub tilt: f64,
    pub touching: bool,
    /// Distance of the TCP from the path on the position-controlled axes, m.
    pub deviation: f64,
    /// The step's metrics counted this tick (the moving phase, within the limits).
    pub counted: bool,
    /// The step's cruise speed in effect (the script's, or `--speed`), m/s.
    pub speed: f64,
}

/// Receives a run as it happens.
pub trait Recorder {
    fn tick(&mut self, record: &TickRecord);
    fn event(&mut self, event: &RunEvent);
    /// Called after [`Recorder::tick`] on every tick of a hybrid step; most recorders need
    /// only the tick.
    fn sample(&mut self, _sample: &StepSample) {}
    /// Whether the ticks' exact Jacobian condition number matters here (it costs an SVD per
    /// tick; a progress bar or a pacer needs only the time). Otherwise
    /// [`TickRecord::condition`] may be an upper bound below the singularity threshold.
    fn needs_condition(&self) -> bool {
        true
    }
    /// Whether [`Recorder::tick`] is wanted at all: a progress bar that is not drawn (a
    /// quiet run, no terminal) needs none, and building a tick's record costs about 3k
    /// instructions (the wrench as the sensor reads it, the contact, the tool's face).
    fn needs_ticks(&self) -> bool {
        true
    }
}

/// Several recorders watching one run (a log, the live view, plots, a progress bar).
#[derive(Default)]
pub struct Fanout<'a>(pub Vec<&'a mut dyn Recorder>);

impl Recorder for Fanout<'_> {
    fn tick(&mut self, record: &TickRecord) {
        for r in &mut self.0 {
            r.tick(record);
        }
    }
    fn event(&mut self, event: &RunEvent) {
        for r in &mut self.0 {
            r.event(event);
        }
    }
    fn sample(&mut self, sample: &StepSample) {
        for r in &mut self.0 {
            r.sample(sample);
        }
    }
    fn needs_condition(&self) -> bool {
        self.0.iter().any(|r| r.needs_condition())
    }
    fn needs_ticks(&self) -> bool {
        self.0.iter().any(|r| r.needs_ticks())
    }
}
