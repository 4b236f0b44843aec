//! The checked plan: plain serde data, all values in SI units and world frame where a frame
//! matters. It is what `tactus compile` prints and what the runtime executes.

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

pub use super::law::{Law, Space};
pub use super::shape::{MeshShape, ShapeSpec};
pub use super::speed::SpeedUnit;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// Where a step came from in the script, so run-time reports can point at the text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct SourceRef {
    pub start: usize,
    pub end: usize,
    pub line: usize,
    pub column: usize,
}

/// A rigid transform: position in m and orientation as a unit quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: [f64; 3],
    pub quaternion: [f64; 4],
}

/// The plan's form of a pose (canonical quaternion sign, floating-point dust removed).
pub fn to_pose(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.coords; // [x, y, z, w]
                               // Canonical sign (w ≥ 0) so that equal rotations print equally.
    let s = if q[3] < 0.0 { -1.0 } else { 1.0 };
    Pose {
        position: [clean(t.x), clean(t.y), clean(t.z)],
        quaternion: [q[0], q[1], q[2], q[3]].map(|v| clean(s * v)),
    }
}

/// The turn above which a `move linear` states its sense ([`StepKind::MoveLinear`]'s
/// `turn_axis`): below it, only a start more than 90° from the plan's could make the short
/// way the other one, and no motion ends that far from where it was sent.
pub const TURN_SENSE_FROM: f64 = std::f64::consts::FRAC_PI_2;

/// The sense of the turn from `from` to `to` as [`StepKind::MoveLinear`] states it: the
/// short way's axis when the turn exceeds [`TURN_SENSE_FROM`].
pub fn turn_axis(from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>) -> Option<[f64; 3]> {
    let turn = to * from.inverse();
    if turn.angle() <= TURN_SENSE_FROM {
        return None;
    }
    turn.axis().map(|a| [a.x, a.y, a.z].map(clean))
}

/// A plan pose as a rigid transform.
pub fn from_pose(p: &Pose) -> Isometry3<f64> {
    let [x, y, z, w] = p.quaternion;
    Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
    )
}

/// Round away floating-point dust (1e-17 → 0) so plans print stably.
pub(crate) fn clean(v: f64) -> f64 {
    let r = (v * 1e12).round() / 1e12;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// Defaults a step gets when the script does not say (all stated in the README).
pub const DEFAULT_JOINT_SPEED: f64 = 0.5; // rad/s
pub const DEFAULT_JOINT_ACCEL: f64 = 2.0; // rad/s²
pub const DEFAULT_LINEAR_SPEED: f64 = 0.1; // m/s
pub const DEFAULT_LINEAR_ACCEL: f64 = 1.0; // m/s²
pub const DEFAULT_PATH_ACCEL: f64 = 2.0; // m/s²
pub const DEFAULT_RAMP: f64 = 0.2; // s
pub const DEFAULT_SETTLE: f64 = 0.5; // s
pub const DEFAULT_RETREAT_SPEED: f64 = 0.05; // m/s
/// Most re-approaches `on contact_lost retry N` may ask for (E062 beyond): each takes seconds.
pub const MAX_RETRIES: u64 = 10;
pub const DEFAULT_COMPLIANCE: Compliance = Compliance {
    stiffness: 2.0e4,
    damping: 200.0,
};
pub const DEFAULT_FRICTION: f64 = 0.3;
/// Most steps a plan may hold once `repeat` is unrolled.
pub const MAX_PLAN_STEPS: usize = 100_000;
/// Most path waypoints a plan may hold once `repeat` is unrolled (one path holds at most
/// [`crate::plan::path::MAX_WAYPOINTS`]).
pub const MAX_PLAN_WAYPOINTS: usize = 1_000_000;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub task: String,
    pub source: String,
    pub robot: RobotSpec,
    pub tool: ToolSpec,
    pub frames: Vec<NamedFrame>,
    pub workpieces: Vec<WorkpieceSpec>,
    /// Joint positions the arm starts at (rad, m for a prismatic joint): the script's
    /// `start`, else the target of its first motion, a joint move, else (a script that
    /// never moves the arm) mid-range.
    pub start: Vec<f64>,
    /// What runs, in order. `repeat` is unrolled: each pass has its own steps, and a
    /// step carries every setting (policy, gains, friction) in effect where it stands.
    pub steps: Vec<Step>,
    pub expectations: Vec<ExpectationSpec>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotSpec {
    pub name: String,
    /// Path as written in the script, relative to the script's directory.
    pub urdf: String,
    /// Tip link of the chain; the URDF's last link of the longest chain when not given.
    pub tip: String,
    pub joints: Vec<String>,
    /// Reflected rotor inertia per joint, kg·m² (the simulator integrates the same values).
    pub armature: Vec<f64>,
    /// Viscous joint damping per joint, N·m·s/rad.
    pub damping: Vec<f64>,
    /// The kinematic and dynamic model as checked, with `armature` and `damping` applied:
    /// what the runtime executes, so nothing after `check` reads the URDF again.
    pub model: crate::robot::RobotModel,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ToolSpec {
    pub name: String,
    pub mass: f64,
    /// Tool centre point in the flange (tip link) frame.
    pub tcp: Pose,
    pub shape: ShapeSpec,
    /// Contact compliance of the tool's working face (felt, pad), N/m and N·s/m.
    pub compliance: Compliance,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compliance {
    pub stiffness: f64,
    pub damping: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedFrame {
    pub name: String,
    /// Pose in the world (robot base) frame.
    pub pose: Pose,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkpieceSpec {
    pub name: String,
    pub shape: ShapeSpec,
    pub frame: String,
    /// Where the program believes the part is: its surface at the frame origin, frame z
    /// pointing into the part. The collider's centre lies half a thickness along +z.
    pub nominal: Pose,
    /// Where the part really is (nominal with the stated deviation). Only the simulator
    /// sees this; the controller works from `nominal`.
    pub actual: Pose,
    pub friction: f64,
    pub deviation: DeviationSpec,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DeviationSpec {
    /// Tilt angles about the frame's x, y, z axes, rad.
    pub tilt: [f64; 3],
    /// Offset along the frame's x, y, z axes, m.
    pub offset: [f64; 3],
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum FrictionModel {
    /// Pre-measured Coulomb coefficient (patent [0081], docs/method.md §11.10).
    Fixed { mu: f64 },
    /// Friction force measured by the sensor.
    Sensor,
}

/// The control laws: the four decoupling policies of eq. (10), the baselines they are
/// compared with (docs/method.md §8, §11.5, §11.6) and any other point of the ablation
/// space (§11.14): case 1 and the baselines are named points of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    Case1,
    Case2,
    Case3,
    Case4,
    /// Eq. (9) on the raw reference: the virtual targets off (an ablation of eqs. 4–5).
    NoSeparation,
    /// The patent's architecture without its decoupling: IK of the virtual target, a
    /// joint-space PD towards it, the force command through `Jᵀ` (eq. 7).
    JointHybrid,
    /// Kinematic hybrid position/force control (Raibert & Craig 1981), what `conventional`
    /// names.
    RaibertCraig,
    /// The patent's Fig. 5 with the model: joint-hybrid with the computed-torque
    /// feed-forward and gains tracked every tick.
    ComputedTorque,
    /// An industrial arm's decentralised (diagonal) joint PD towards the IK targets.
    JointPd,
    /// Any other point of the ablation space, by its switches.
    Law(Law),
}

impl Policy {
    /// The named laws.
    pub const ALL: [Policy; 9] = [
        Policy::Case1,
        Policy::Case2,
        Policy::Case3,
        Policy::Case4,
        Policy::NoSeparation,
        Policy::JointHybrid,
        Policy::RaibertCraig,
        Policy::ComputedTorque,
        Policy::JointPd,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Policy::Case1 => "case1",
            Policy::Case2 => "case2",
            Policy::Case3 => "case3",
            Policy::Case4 => "case4",
            Policy::NoSeparation => "no_separation",
            Policy::JointHybrid => "joint_hybrid",
            Policy::RaibertCraig => "raibert_craig",
            Policy::ComputedTorque => "computed_torque",
            Policy::JointPd => "joint_pd",
            Policy::Law(l) => l.static_name(),
        }
    }

    /// The name in a script; `conventional` is the textbook hybrid law, Raibert–Craig;
    /// `law_…` names a point of the ablation space (a named point's own name is preferred).
    pub fn from_name(s: &str) -> Option<Policy> {
        match s {
            "conventional" => Some(Policy::RaibertCraig),
            _ => Policy::ALL
                .into_iter()
                .find(|p| p.name() == s)
                .or_else(|| Law::from_systematic_name(s).map(Policy::from_law)),
        }
    }

    /// The four decoupling policies of eq. (10) work in task space with `Λ`.
    pub fn is_decoupling(self) -> bool {
        matches!(self, Policy::Case1 | Policy::Case2 | Policy::Case3 | Policy::Case4)
    }

    /// The law's ingredients; `None` for cases 2–4, which decouple otherwise (eq. 10).
    pub fn law(self) -> Option<Law> {
        match self {
            Policy::Case1 => Some(Law::CASE1),
            Policy::NoSeparation => Some(Law::NO_SEPARATION),
            Policy::RaibertCraig => Some(Law::RAIBERT_CRAIG),
            Policy::JointHybrid => Some(Law::JOINT_HYBRID),
            Policy::ComputedTorque => Some(Law::COMPUTED_TORQUE),
            Policy::JointPd => Some(Law::JOINT_PD),
            Policy::Law(l) => Some(l),
            Policy::Case2 | Policy::Case3 | Policy::Case4 => None,
        }
    }

    /// The policy of a point of the ablation space: its named law when it has one.
    pub fn from_law(l: Law) -> Policy {
        Policy::ALL
            .into_iter()
            .find(|p| p.law() == Some(l))
            .unwrap_or(Policy::Law(l))
    }
}

/// Diagonals of the switching matrices (docs/method.md §3): 1 selects the axis. For each axis
/// exactly one of `s_p`/`s_f` and one of `s_o`/`s_m` is 1 — the plan guarantees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Switching {
    #[serde(rename = "S_p")]
    pub s_p: [u8; 3],
    #[serde(rename = "S_o")]
    pub s_o: [u8; 3],
    #[serde(rename = "S_f")]
    pub s_f: [u8; 3],
    #[serde(rename = "S_m")]
    pub s_m: [u8; 3],
}

impl Switching {
    /// From the force- and moment-controlled axes.
    pub fn from_selected(force: [bool; 3], moment: [bool; 3]) -> Self {
        let f = force.map(u8::from);
        let m = moment.map(u8::from);
        Switching {
            s_p: f.map(|v| 1 - v),
            s_f: f,
            s_o: m.map(|v| 1 - v),
            s_m: m,
        }
    }

    /// Pure motion control (`S = 0`).
    pub fn motion_only() -> Self {
        Switching::from_selected([false; 3], [false; 3])
    }

    /// Diagonal of the 6×6 `S = diag(S_f, S_m)` of eq. (7).
    pub fn s_diagonal(&self) -> [f64; 6] {
        let f = self.s_f;
        let m = self.s_m;
        [f[0], f[1], f[2], m[0], m[1], m[2]].map(f64::from)
    }
}

/// Gains of the motion loop (impedance, eq. 10 line 5) and the force loop (line 6).
/// Six components: x, y, z translations then rotations about x, y, z of the task frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// `K`: N/m ×3, N·m/rad ×3.
    pub stiffness: [f64; 6],
    /// `C`: N·s/m ×3, N·m·s/rad ×3.
    pub damping: [f64; 6],
    /// `M`: kg ×3, kg·m² ×3.
    pub inertia: [f64; 6],
    /// `K_fm`: integral gain of the force loop, s⁻¹ (the integral is over time, so the loop
    /// does not depend on the control rate; docs/method.md §10).
    pub force_integral: f64,
    /// `D_f`: velocity damping on the force/moment axes (docs/method.md §11.3, our addition).
    pub force_damping: [f64; 6],
    pub force_loop: ForceLoop,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceLoop {
    /// `F_fm = F_ref + K_fm Σ(F_ref − F) − D_f Ẋ_S` (default; docs/method.md §10).
    Damped,
    /// The patent's integral-only loop without `D_f`: `F_fm = F_ref + K_fm Σ(F_ref − F)` (sign: docs/method.md §11.2).
    Literal,
}

impl Default for Gains {
    fn default() -> Self {
        let stiffness = [3000.0, 3000.0, 3000.0, 300.0, 300.0, 300.0];
        let inertia = [2.0, 2.0, 2.0, 0.05, 0.05, 0.05];
        Gains {
            stiffness,
            damping: critical_damping(stiffness, inertia),
            inertia,
            force_integral: 2.0,
            force_damping: [40.0, 40.0, 40.0, 1.0, 1.0, 1.0],
            force_loop: ForceLoop::Damped,
        }
    }
}

/// The moment loop's rotational damping `D_f` for a tool of this inertia on this felt
/// (docs/method.md §11.13): the default 1 N·m·s/rad, scaled up by the tool's inertia
/// about the TCP over [`MOMENT_DAMPING_INERTIA`] and by `√(k₀ / k)` for a felt softer
/// than the default pad's `k₀`, never down. The bundled tools all stay at 1 N·m·s/rad.
pub const MOMENT_DAMPING_INERTIA: f64 = 0.005; // kg·m²

impl Gains {
    /// The default gains for `tool`: [`Gains::default`] with the rotational `D_f` scaled
    /// by [`ToolSpec::moment_damping_scale`].
    pub fn for_tool(tool: &ToolSpec) -> Gains {
        let mut g = Gains::default();
        let scale = tool.moment_damping_scale();
        for d in &mut g.force_damping[3..] {
            *d *= scale;
        }
        g
    }
}

/// `C = 2 √(K M)`: the damping that makes each impedance axis critically damped.
pub fn critical_damping(k: [f64; 6], m: [f64; 6]) -> [f64; 6] {
    let mut c = [0.0; 6];
    for i in 0..6 {
        c[i] = 2.0 * (k[i] * m[i]).sqrt();
    }
    c
}

/// Gains changed by `set gains` or a step's `gains` block: only the named ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GainsOverride {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_integral: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_damping: Option<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_loop: Option<ForceLoop>,
}

impl GainsOverride {
    /// Apply to `base`. When stiffness or inertia change but damping is not given, damping
    /// follows so that the axis stays critically damped.
    pub fn apply(&self, base: &Gains) -> Gains {
        let mut g = *base;
        if let Some(v) = self.stiffness {
            g.stiffness = v;
        }
        if let Some(v) = self.inertia {
            g.inertia = v;
        }
        g.damping = match self.damping {
            Some(v) => v,
            None if self.stiffness.is_some() || self.inertia.is_some() => critical_damping(g.stiffness, g.inertia),
            None => base.damping,
        };
        if let Some(v) = self.force_integral {
            g.force_integral = v;
        }
        if let Some(v) = self.force_damping {
            g.force_damping = v;
        }
        if let Some(v) = self.force_loop {
            g.force_loop = v;
        }
        g
    }
}

/// Supervision limits; violating one is a protective stop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Largest contact force magnitude, N.
    pub force: f64,
    /// Largest contact moment magnitude about the TCP, N·m.
    pub moment: f64,
    /// Largest tilt of the tool face against the surface, rad.
    pub tilt: f64,
    /// Largest deviation of the TCP from the path in the motion-controlled directions, m.
    pub deviation: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            force: 100.0,
            moment: 10.0,
            tilt: 10f64.to_radians(),
            deviation: 0.02,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Comparison {
    Ge,
    Gt,
    Le,
    Lt,
}

impl Comparison {
    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Comparison::Ge => a >= b,
            Comparison::Gt => a > b,
            Comparison::Le => a <= b,
            Comparison::Lt => a < b,
        }
    }
    pub fn symbol(self) -> &'static str {
        match self {
            Comparison::Ge => ">=",
            Comparison::Gt => ">",
            Comparison::Le => "<=",
            Comparison::Lt => "<",
        }
    }
}

/// A stop condition of a guarded motion. Forces and moments are measured in the step's frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum GuardSpec {
    Any {
        of: Vec<GuardSpec>,
    },
    All {
        of: Vec<GuardSpec>,
    },
    /// `axis` 0..2, or the magnitude when absent.
    Force {
        axis: Option<usize>,
        cmp: Comparison,
        value: f64,
    },
    Moment {
        axis: Option<usize>,
        cmp: Comparison,
        value: f64,
    },
    Distance {
        cmp: Comparison,
        value: f64,
    },
    Time {
        cmp: Comparison,
        value: f64,
    },
}

impl GuardSpec {
    /// The least contact force the guard needs to hold, N, when only force can make it
    /// hold: `force … >= v` needs v; `or` the least of its branches (none when a branch
    /// needs no force), `and` the most. What a `contact` that held leaves the tool pressing
    /// with, for the checker and the runtime alike.
    pub fn force_needed(&self) -> Option<f64> {
        match self {
            GuardSpec::Force {
                cmp: Comparison::Ge | Comparison::Gt,
                value,
                ..
            } => Some(value.abs()),
            GuardSpec::Any { of } => of
                .iter()
                .map(GuardSpec::force_needed)
                .collect::<Option<Vec<f64>>>()?
                .into_iter()
                .reduce(f64::min),
            GuardSpec::All { of } => of.iter().filter_map(GuardSpec::force_needed).reduce(f64::max),
            _ => None,
        }
    }

    /// The least force at which a touch can end the guard, N: its force term, or the
    /// smallest of an `or`'s, whatever its other terms would do without a touch. Unlike
    /// [`GuardSpec::force_needed`], `force z >= 12 N or distance >= 75 mm` gives 12 N:
    /// where the tool meets the part before the distance, it strikes it with its momentum
    /// on top of that (E115; tester round 12: a 6 kg tool stopped on the force limit at
    /// 57 N after a clean check, while the same guard without the `or` was warned about).
    pub fn force_on_touch(&self) -> Option<f64> {
        match self {
            GuardSpec::Any { of } => of.iter().filter_map(GuardSpec::force_on_touch).reduce(f64::min),
            GuardSpec::All { of } => of.iter().filter_map(GuardSpec::force_on_touch).reduce(f64::max),
            _ => self.force_needed(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum OnContactLost {
    Abort,
    Skip,
    Retry { times: u64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HybridKind {
    Wipe,
    FollowEdge,
    /// `hold`: press where the tool is, without a path, for a time.
    Hold,
}

impl HybridKind {
    /// The command's name in a script.
    pub fn command(self) -> &'static str {
        match self {
            HybridKind::Wipe => "wipe",
            HybridKind::FollowEdge => "follow edge",
            HybridKind::Hold => "hold",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "pattern", rename_all = "snake_case")]
pub enum PathPattern {
    Line,
    Zigzag {
        width: f64,
        pitch: f64,
    },
    Spiral {
        radius: f64,
        pitch: f64,
    },
    Raster {
        size: [f64; 2],
        pitch: f64,
        angle: f64,
    },
    Edge,
    /// `hold`: no path; the tool stays where it is for `duration` s (one waypoint, where
    /// the previous command left it).
    Hold {
        duration: f64,
    },
}

/// A path in the step's frame, expanded to waypoints (frame coordinates, m) so that the
/// runtime only interpolates straight segments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPlan {
    #[serde(flatten)]
    pub pattern: PathPattern,
    pub waypoints: Vec<[f64; 3]>,
    /// Total length, m.
    pub length: f64,
    /// On a mesh face (`wipe on casting.face(near …)`), per waypoint: the face's smoothed
    /// normal into the part, step frame. The task frame turns along the path so that its z
    /// stays on it (plan/surface.rs). Empty for a path in the frame's plane.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub normals: Vec<[f64; 3]>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HybridStep {
    pub kind: HybridKind,
    pub frame: String,
    /// The task (constrained-space) frame in the world at the start of the step.
    pub frame_pose: Pose,
    pub switching: Switching,
    /// Force targets along the frame's x, y, z (N); zero on position-controlled axes.
    pub force_ref: [f64; 3],
    /// Moment targets about the frame's x, y, z (N·m); zero on orientation-controlled axes.
    pub moment_ref: [f64; 3],
    /// Target orientation of the tool in the frame for the orientation-controlled rotations.
    pub orientation: [f64; 4],
    pub path: PathPlan,
    /// Cruise speed along the path, m/s.
    pub speed: f64,
    /// The unit the script wrote `speed` in, so that reports say `20.0 mm/s` where the
    /// script did (absent: m/s).
    #[serde(default, skip_serializing_if = "SpeedUnit::is_si")]
    pub speed_unit: SpeedUnit,
    /// Acceleration limit of the path profile, m/s².
    pub accel: f64,
    pub policy: Policy,
    pub gains: Gains,
    /// Friction model the controller compensates with (`F̂_d` of eq. 10): the script's
    /// `friction`, or the last `set friction` before this step.
    pub friction: FrictionModel,
    pub limits: Limits,
    /// Force ramp in and out, s.
    pub ramp: f64,
    /// Time to settle on the surface before the tool moves, s (kept out of the metrics).
    pub settle: f64,
    pub on_contact_lost: OnContactLost,
}

impl HybridStep {
    /// The force the step presses with, task frame, N: the force targets on the
    /// force-controlled axes (zero elsewhere).
    pub fn pressing_force(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from(self.force_ref)
            .component_mul(&nalgebra::Vector3::from(self.switching.s_f.map(f64::from)))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    pub span: SourceRef,
    #[serde(flatten)]
    pub kind: StepKind,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "command", rename_all = "snake_case")]
pub enum StepKind {
    /// Joint-space move; `speed` is the largest joint speed, rad/s. `pose`: the TCP pose
    /// (world) a `move to pose …` asked for, whose joints (IK at check time, from where the
    /// arm is then) are `target`.
    MoveJoint {
        target: Vec<f64>,
        speed: f64,
        accel: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pose: Option<Pose>,
    },
    /// Straight-line TCP move to a world pose; `speed` m/s.
    MoveLinear {
        target: Pose,
        speed: f64,
        accel: f64,
        /// The world axis (unit) the checker turned the tool about, the short way from
        /// where it had the tool to `target`, when that turn exceeds 90°
        /// ([`TURN_SENSE_FROM`]). Near 180° the short way from where the tool really is
        /// can be the other way round (at 180° either way is as short), and that way the
        /// checker never walked: a tester's `follow edge` lead-in turned joint 4 past its
        /// limit after a clean check. The runtime turns about this axis.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        turn_axis: Option<[f64; 3]>,
    },
    ZeroSensor,
    /// Guarded approach along `direction` (world unit vector) until `guard` holds.
    Contact {
        frame: String,
        direction: [f64; 3],
        speed: f64,
        guard: GuardSpec,
        timeout: Option<f64>,
        limits: Limits,
    },
    Hybrid(Box<HybridStep>),
    /// Move the TCP `distance` along `direction` (world unit vector).
    Retreat {
        direction: [f64; 3],
        distance: f64,
        speed: f64,
    },
    Wait {
        duration: f64,
    },
    /// `set policy`: the policy of the hybrid steps after it (each carries its own). At run
    /// time it is the policy of the session's own experiments (`Session::press`).
    SetPolicy {
        policy: Policy,
    },
    /// `set gains`: the gains of every later step. Hybrid steps carry theirs; the motion
    /// steps after it (move, contact, retreat, wait) run with these over the defaults.
    SetGains {
        gains: GainsOverride,
    },
    /// `set friction`: the friction of the hybrid steps after it, which each carry theirs;
    /// nothing to do at run time.
    SetFriction {
        friction: FrictionModel,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    Max,
    Min,
    Mean,
    Rms,
    Final,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Tilt of the tool face against the surface, rad.
    Tilt,
    /// Normal force error against the target during hybrid steps, N.
    ForceError,
    /// Contact force magnitude, N.
    Force,
    /// Contact moment magnitude about the TCP, N·m.
    Moment,
    /// Time without contact during hybrid steps, s.
    ContactLoss,
    /// Deviation of the TCP from the path, m.
    PathError,
    /// Duration of the run, s.
    Duration,
}

impl Metric {
    /// The name a script uses.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Tilt => "tilt",
            Metric::ForceError => "force_error",
            Metric::Force => "force",
            Metric::Moment => "moment",
            Metric::ContactLoss => "contact_loss",
            Metric::PathError => "path_error",
            Metric::Duration => "duration",
        }
    }
}

impl Statistic {
    pub fn name(self) -> &'static str {
        match self {
            Statistic::Max => "max",
            Statistic::Min => "min",
            Statistic::Mean => "mean",
            Statistic::Rms => "rms",
            Statistic::Final => "final",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExpectationSpec {
    pub statistic: Statistic,
    pub metric: Metric,
    pub cmp: Comparison,
    pub value: f64,
    pub span: SourceRef,
}
