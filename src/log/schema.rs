//! Tactus's own message types for the signal topics (`/wrench/*`, `/joints`, `/controller`).
//!
//! They derive [`foxglove::Encode`]: the SDK generates a protobuf schema from the struct
//! (schema name `<lowercase type>.<Type>`, e.g. `wrench.Wrench`) and encodes without a
//! `.proto` file. Protobuf rather than JSON because it is what the derive supports, it is
//! several times smaller and faster to encode at 1 kHz, and Foxglove plots it by field path
//! (`/wrench/measured.force.z`). The derived schema does not support evolution: reordering,
//! inserting or removing a field silently breaks reading older logs (docs/log.md).

use crate::runtime::{StepSample, TickRecord};
use nalgebra::Vector6;

/// A 3-vector (x, y, z).
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vec3 {
    fn of(v: &[f64]) -> Vec3 {
        Vec3 {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// Force (N) and moment (N·m, about the TCP), in the task frame of the tick.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force: Vec3,
    pub moment: Vec3,
}

impl Wrench {
    pub fn of(w: &Vector6<f64>) -> Wrench {
        Wrench {
            force: Vec3::of(&w.as_slice()[..3]),
            moment: Vec3::of(&w.as_slice()[3..]),
        }
    }
}

/// A spatial acceleration (or velocity): translational and rotational halves, task frame.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist {
    pub linear: Vec3,
    pub angular: Vec3,
}

impl Twist {
    fn of(v: &Vector6<f64>) -> Twist {
        Twist {
            linear: Vec3::of(&v.as_slice()[..3]),
            angular: Vec3::of(&v.as_slice()[3..]),
        }
    }
}

/// Joint state and command, one entry per joint of the chain, base first.
#[derive(foxglove::Encode, Clone, Debug, Default, PartialEq)]
pub struct Joints {
    /// rad (m for prismatic joints).
    pub position: Vec<f64>,
    /// rad/s.
    pub velocity: Vec<f64>,
    /// Commanded torque after saturation, N·m.
    pub torque: Vec<f64>,
    /// The commanded torque hit the joint's effort limit.
    pub saturated: Vec<bool>,
}

impl Joints {
    pub fn new(r: &TickRecord) -> Joints {
        let n = r.dof;
        Joints {
            position: r.q.as_slice()[..n].to_vec(),
            velocity: r.qd.as_slice()[..n].to_vec(),
            torque: r.tau.as_slice()[..n].to_vec(),
            saturated: r.saturated[..n].to_vec(),
        }
    }
}

/// The controller's internals of one tick (docs/method.md names each quantity).
#[derive(foxglove::Encode, Clone, Debug, Default, PartialEq)]
pub struct Controller<'a> {
    /// Index of the executing step (repeats unrolled), from 0.
    pub step: u32,
    /// `case1` … `case4`, `conventional`, or `joint` during joint-space moves.
    pub policy: &'a str,
    /// Diagonal of `S = diag(S_f, S_m)` (eq. 7): 1 on force/moment-controlled axes.
    pub s: Vec<f64>,
    /// The force/moment target of the tick (ramped), task frame.
    pub wrench_ref: Wrench,
    /// The force loop's command `S F_fm`.
    pub force_command: Wrench,
    /// The control wrench `F` of eq. (9)/(10).
    pub control_wrench: Wrench,
    /// The force loop's integral `Σ(F_ref − F)`.
    pub force_integral: Wrench,
    /// The motion loop's impedance acceleration `Ẍ_po` (eq. 10, line 5).
    pub xdd_po: Twist,
    /// Condition number of the Jacobian.
    pub condition: f64,
    /// Residual of the eq. (6) IK step.
    pub ik_residual: f64,
    /// Contact points carrying load and the loaded face quadrants (bits 0–3), from the
    /// simulator's ground truth; 0 on a real arm.
    pub contact_points: u32,
    pub contact_corners: u32,
}

impl Controller<'static> {
    pub fn new(r: &TickRecord) -> Controller<'static> {
        let contact = r.contact.unwrap_or_default();
        Controller {
            step: u32::try_from(r.step).unwrap_or(u32::MAX),
            policy: r.policy.map_or("joint", |p| p.name()),
            s: r.switching.s_diagonal().to_vec(),
            wrench_ref: Wrench::of(&r.wrench_ref),
            force_command: Wrench::of(&r.force_command),
            control_wrench: Wrench::of(&r.control_wrench),
            force_integral: Wrench::of(&r.force_integral),
            xdd_po: Twist::of(&r.xdd_po),
            condition: r.condition,
            ik_residual: r.ik_residual,
            contact_points: u32::try_from(contact.points).unwrap_or(u32::MAX),
            contact_corners: u32::from(contact.corners),
        }
    }
}

/// What a hybrid step measured at one tick (`/hybrid/sample`), after the plant moved: the
/// very values its supervision and its metrics saw, so that `tactus plot LOG` reproduces
/// the run summary's figures from the log alone.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct HybridSample {
    /// Index of the step, as in `/controller`.
    pub step: u32,
    /// The wrench the tool applies after the tick, task frame.
    pub applied: Wrench,
    /// Tilt of the tool face against the (real) surface, rad.
    pub tilt: f64,
    pub touching: bool,
    /// Distance of the TCP from the path on the position-controlled axes, m.
    pub deviation: f64,
    /// The step's metrics counted this tick (its moving phase).
    pub counted: bool,
    /// The step's cruise speed in effect, m/s.
    pub speed: f64,
}

impl HybridSample {
    pub fn new(s: &StepSample) -> HybridSample {
        HybridSample {
            step: u32::try_from(s.step).unwrap_or(u32::MAX),
            applied: Wrench::of(&s.applied),
            tilt: s.tilt,
            touching: s.touching,
            deviation: s.deviation,
            counted: s.counted,
            speed: s.speed,
        }
    }
}
