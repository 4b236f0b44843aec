//! The torque a motion needs (E054): what the run's effort supervision
//! ([`crate::runtime::guard::EFFORT_HOLD`]) stops on, foreseen along the walk.
//!
//! At every sample of a motion, timed by the runtime's own profile, the joint accelerations
//! are `q̈ = J⁻¹ (Ẍ − J̇ q̇)` (eq. 1 differentiated; `J̇ q̇` is
//! [`RobotModel::bias_acceleration`]), and the torque is the controller's computed torque
//! without its feedback: `τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + Jᵀ F` (RNEA, [`RobotModel::rnea`])
//! plus the armature's `I_a q̈` and the joint damping's `D q̇` (the controller's
//! `joint_dynamics`), on the arm with the tool's mass on its last body (as the runtime builds
//! its controller), `F` the wrench a hybrid step commands (its force and moment targets,
//! world axes), zero in free motion. A joint move is sampled along its own joint-space
//! profile. The URDF gives no joint acceleration limit: what acceleration costs is torque,
//! and torque is what the run stops on.
//!
//! A joint asked for more than [`EFFORT_SHARE`] of its effort limit is refused: the run
//! clips the commanded torque at the limit and stops when a joint stays there for
//! 0.25 s (a saturated arm also falls behind its path, and a wrist then runs past its
//! speed limit); the rest is room for the feedback terms (tracking error, the force loop)
//! that the estimate leaves out. Where a motion comes to rest the arm holds its weight
//! there: the torque at rest is checked too. The fix offered (a lower acceleration, or speed and
//! acceleration) is walked again before it is offered.

// Joint-indexed loops read several per-joint vectors at once (q, q̇, q̈, the limits).
#![allow(clippy::needless_range_loop)]

use super::reach::{Fix, Leg, MAX_REACH_SAMPLES};
use super::walk::{self, Pace, Sampled, Stretch};
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::profile::{Profile, APPROACH_RAMP};
use crate::plan::ToolSpec;
use crate::robot::dynamics::{Frames, Jacobian, JointVector, GRAVITY, MAX_DOF};
use crate::robot::ik::dls_step;
use crate::robot::{JointKind, RobotModel};
use crate::syntax::ast::{HybridClause, HybridCmd};
use nalgebra::{Isometry3, UnitQuaternion, Vector3, Vector6};

/// The share of a joint's URDF effort limit a planned motion may ask for: the run stops at
/// the limit held for 0.25 s; 5 % is left for the feedback the estimate does not include.
pub const EFFORT_SHARE: f64 = 0.95;
/// Largest joint step between two effort samples of a joint move, rad (or m).
const JOINT_MOVE_STEP: f64 = 0.05;
/// Most effort samples of one joint move.
const JOINT_MOVE_SAMPLES: usize = 400;

/// What the arm carries and presses with along a motion.
#[derive(Clone, Copy)]
pub(super) struct Load<'m> {
    /// The arm as its controller models it: the checked model (armature and damping as
    /// executed) with the tool's mass on its last body ([`loaded_model`]).
    pub model: &'m RobotModel,
    /// The wrench the tool applies to the part, world axes, at the TCP: a hybrid step's
    /// force and moment targets; zero in free motion.
    pub wrench: Vector6<f64>,
    /// The loaded arm's frames found so far (`None`: computed at every sample).
    pub frames: Option<&'m FramesMemo>,
}

/// The loaded arm's frames (with the masses: what RNEA needs) by the bits of the joints.
/// [`RobotModel::frames`] is a pure function of them, so a hit is the frames bit for bit.
/// The torque checks meet the same configurations again and again: a path walked at
/// another speed or force (its IK solutions come from [`super::walk::IkMemo`], bit for
/// bit), a joint move between the same two configurations at another pace (its samples
/// fall at the same fractions of the way). Kept for the one loaded model of a script
/// ([`super::Checker::loaded`]).
#[derive(Default)]
pub(super) struct FramesMemo {
    at: std::cell::RefCell<std::collections::HashMap<[u64; MAX_DOF], Frames, foldhash::fast::RandomState>>,
}

/// At most this many frames are kept (about 1.4 kB each).
const MAX_FRAMES_MEMO: usize = 8192;

impl FramesMemo {
    /// `model.frames(q)`, from the memo when `q` was met before.
    pub(super) fn frames(&self, model: &RobotModel, q: &[f64]) -> Frames {
        let mut key = [0u64; MAX_DOF];
        for (k, v) in key.iter_mut().zip(q) {
            *k = v.to_bits();
        }
        if let Some(f) = self.at.borrow().get(&key) {
            return *f;
        }
        let f = model.frames(q);
        let mut at = self.at.borrow_mut();
        if at.len() < MAX_FRAMES_MEMO {
            at.insert(key, f);
        }
        f
    }
}

/// `model.frames(q)`, through `memo` when there is one.
fn frames_at(memo: Option<&FramesMemo>, model: &RobotModel, q: &[f64]) -> Frames {
    match memo {
        Some(m) => m.frames(model, q),
        None => model.frames(q),
    }
}

/// The joint whose torque comes closest to (or beyond) its share of the effort limit.
#[derive(Clone, Copy, Debug)]
pub(super) struct Heaviest {
    /// Allowed over needed torque (< 1: too much).
    pub ratio: f64,
    pub joint: usize,
    /// The torque the motion asks of it there, N·m (N).
    pub torque: f64,
    /// The part of it that no speed changes: weight, joint damping aside, and the
    /// step's force (`g(q) + Jᵀ F`).
    pub standing: f64,
    pub at: Sampled,
}

/// How a command's acceleration follows from what the script gives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) enum AccelKnob {
    /// An `accel` clause (`move linear`, `wipe`, `follow edge`): m/s².
    Clause,
    /// A guarded approach reaches its speed in [`APPROACH_RAMP`]: a lower speed is a lower
    /// acceleration.
    WithSpeed,
    /// Fixed (`retreat`: the default linear acceleration).
    #[default]
    Fixed,
}

/// What a command knows of its motion that its legs do not, handed to the next
/// [`Checker::reach_motion`] (the hybrid commands' path is walked in `hybrid`, which takes
/// the legs only).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct MotionContext {
    pub wrench: Vector6<f64>,
    pub accel: AccelKnob,
}

impl MotionContext {
    pub fn free(accel: AccelKnob) -> Self {
        MotionContext {
            wrench: Vector6::zeros(),
            accel,
        }
    }
}

/// The arm's model as the runtime's controller has it: `executed` with the tool attached
/// ([`ToolSpec::payload`]).
pub(super) fn loaded_model(executed: &RobotModel, tool: &ToolSpec) -> RobotModel {
    let mut m = executed.clone();
    let (mass, com, inertia) = tool.payload();
    m.attach_payload(mass, com, inertia);
    m
}

/// Joint torques for `q̇`, `q̈` at `frames`: RNEA with gravity, the armature's and the
/// damping's share (no contact wrench).
fn inverse_dynamics(model: &RobotModel, f: &Frames, qd: &JointVector, qdd: &JointVector) -> JointVector {
    let n = f.n;
    let mut tau = model.rnea(f, &qd.as_slice()[..n], &qdd.as_slice()[..n], &GRAVITY);
    for i in 0..n {
        let j = &model.joints[i];
        tau[i] += j.armature * qdd[i] + j.damping * qd[i];
    }
    tau
}

/// The joint furthest over its share of the effort limit in `tau` (allowed over needed).
fn worst_joint(model: &RobotModel, tau: &JointVector) -> Option<(f64, usize)> {
    let mut worst: Option<(f64, usize)> = None;
    for i in 0..model.dof().min(MAX_DOF) {
        let limit = model.joints[i].effort * EFFORT_SHARE;
        if limit <= 0.0 || !limit.is_finite() {
            continue;
        }
        let ratio = limit / tau[i].abs().max(1e-300);
        if worst.is_none_or(|w| ratio < w.0) {
            worst = Some((ratio, i));
        }
    }
    worst
}

/// The torque at one sample of a walk: joints `q` moving at `q̇`, the tool accelerating at
/// `Ẍ` (world twist rate), `jac` and `at` the Jacobian and the TCP pose there.
pub(super) fn at_sample(
    load: &Load,
    (q, qd, xdd): (&JointVector, &JointVector, &Vector6<f64>),
    (jac, at): (&Jacobian, &Isometry3<f64>),
    sampled: Sampled,
) -> Option<Heaviest> {
    let model = load.model;
    let n = model.dof().min(MAX_DOF);
    let f = frames_at(load.frames, model, &q.as_slice()[..n]);
    let qdd = if qd.amax() > 0.0 || xdd.amax() > 0.0 {
        let bias = model.bias_acceleration(&f, &qd.as_slice()[..n], &at.translation.vector);
        dls_step(jac, &(xdd - bias), 1e-12).unwrap_or_else(JointVector::zeros)
    } else {
        JointVector::zeros()
    };
    let press = jac.transpose() * load.wrench;
    let tau = inverse_dynamics(model, &f, qd, &qdd) + press;
    let (ratio, joint) = worst_joint(model, &tau)?;
    // What stays at rest: computed for the joint reported only when it matters.
    let standing = if ratio < 1.0 {
        let zero = JointVector::zeros();
        (inverse_dynamics(model, &f, &zero, &zero) + press)[joint]
    } else {
        0.0
    };
    Some(Heaviest {
        ratio,
        joint,
        torque: tau[joint],
        standing,
        at: sampled,
    })
}

/// The worst sample of a joint move from `q0` to `q1` on the runtime's joint profile
/// (`runtime::motion::move_joint`: every joint a share of the largest joint step), with
/// the fraction of the way where it is and the joints there.
fn joint_move_worst(
    (model, memo): (&RobotModel, &FramesMemo),
    q0: &JointVector,
    q1: &JointVector,
    profile: &Profile,
) -> Option<(Heaviest, JointVector)> {
    let n = model.dof().min(MAX_DOF);
    let delta = q1 - q0;
    let span = profile.length();
    if span <= 0.0 {
        return None;
    }
    let samples = ((span / JOINT_MOVE_STEP).ceil() as usize).clamp(1, JOINT_MOVE_SAMPLES);
    let mut worst: Option<(Heaviest, JointVector)> = None;
    // Every sample, and the end once more at rest (the arm then holds there).
    for k in 0..=samples + 1 {
        let s = span * (k.min(samples)) as f64 / samples as f64;
        let q = q0 + delta * (s / span);
        let qd = delta * (profile.speed_at_distance(s) / span);
        let rest = if k > samples { 0.0 } else { 1.0 };
        let qdd = delta * (rest * profile.accel_at_distance(s) / span);
        let f = memo.frames(model, &q.as_slice()[..n]);
        let tau = inverse_dynamics(model, &f, &qd, &qdd);
        let Some((ratio, joint)) = worst_joint(model, &tau) else {
            continue;
        };
        if worst.as_ref().is_none_or(|(w, _)| ratio < w.ratio) {
            let zero = JointVector::zeros();
            let standing = inverse_dynamics(model, &f, &zero, &zero)[joint];
            let at = Sampled {
                stretch: 0,
                t: s / span,
                at: Isometry3::identity(),
            };
            worst = Some((
                Heaviest {
                    ratio,
                    joint,
                    torque: tau[joint],
                    standing,
                    at,
                },
                q,
            ));
        }
    }
    worst
}

/// The scale the speed-dependent part of the torque must take for the joint to pass
/// (`≤ 0`: the standing part alone is too much).
fn dynamic_room(h: &Heaviest, limit: f64) -> f64 {
    let moving = (h.torque - h.standing).abs();
    if moving <= 1e-12 {
        return 0.0;
    }
    (EFFORT_SHARE * limit - h.standing.abs()) / moving
}

/// The largest acceleration, then speed and acceleration (two figures in degrees), with
/// which a joint move from `q0` to `q1` stays within every joint's share (sampled again);
/// `None` when the standing torque alone is too much or nothing tried passes.
fn joint_move_pace(
    (model, memo): (&RobotModel, &FramesMemo),
    (q0, q1): (&JointVector, &JointVector),
    profile: &Profile,
    h: &Heaviest,
    (speed, accel): (f64, f64),
) -> Option<(f64, f64)> {
    let worst_at = |v: f64, a: f64| {
        joint_move_worst((model, memo), q0, q1, &profile.with_pace(v, a))
            .map(|(w, _)| w)
            .filter(|w| w.ratio < 1.0)
    };
    let to_deg = |x: f64| round_down(x.to_degrees()).to_radians();
    let first = joint_room(model, h)?;
    let mut k = first;
    for _ in 0..4 {
        let a = to_deg(accel * k);
        if a <= 0.0 {
            break;
        }
        match worst_at(speed, a) {
            None => return Some((speed, a)),
            Some(w) => k *= joint_room(model, &w)?,
        }
    }
    let mut k = first;
    for _ in 0..4 {
        let (v, a) = (to_deg(speed * k.sqrt()), to_deg(accel * k));
        if v <= 0.0 || a <= 0.0 {
            return None;
        }
        match worst_at(v, a) {
            None => return Some((v, a)),
            Some(w) => k *= joint_room(model, &w)?,
        }
    }
    None
}

/// The scale (≤ 0.95) the speed-dependent torque of `h`'s joint must take to pass; `None`
/// when the standing torque alone is too much.
fn joint_room(model: &RobotModel, h: &Heaviest) -> Option<f64> {
    let r = dynamic_room(h, model.joints.get(h.joint)?.effort);
    (r > 0.0).then(|| r.min(1.0) * 0.95)
}

/// Two significant figures, rounded down.
fn round_down(v: f64) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return 0.0;
    }
    let scale = 10f64.powf(v.log10().floor() - 1.0);
    (v / scale).floor() * scale
}

fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn torque_unit(model: &RobotModel, joint: usize) -> &'static str {
    match model.joints.get(joint).map(|j| j.kind) {
        Some(JointKind::Prismatic) => "N",
        _ => "N·m",
    }
}

impl Fix<'_> {
    /// The motion timed at speed `v` and acceleration `a` (a guarded approach's follows its
    /// speed).
    pub(super) fn paced(&self, v: f64, a: f64) -> Vec<Stretch> {
        self.stretches
            .iter()
            .map(|s| Stretch {
                to: s.to,
                pace: s.pace.map(|p| Pace {
                    profile: p.profile.with_pace(v, a),
                    from: p.from,
                }),
            })
            .collect()
    }

    /// The speed and acceleration the motion asks for (its first timed stretch's profile).
    fn pace(&self) -> Option<(f64, f64)> {
        self.stretches
            .iter()
            .find_map(|s| s.pace)
            .map(|p| (p.profile.asked_speed(), p.profile.accel()))
    }

    /// The largest acceleration (alone, where the command has an `accel` clause), or speed
    /// and acceleration, two figures rounded down, at which the motion walks clean. `Err`:
    /// `true` when the standing torque alone is too much, `false` when no pace tried passes.
    fn passing_pace(&self, h: &Heaviest) -> Result<(f64, f64), bool> {
        let Some((v0, a0)) = self.pace() else { return Err(true) };
        let first = self.room(h).ok_or(true)?;
        let walked = |v: f64, a: f64| walk::walk(self.arm, (self.from, self.q), &self.paced(v, a), MAX_REACH_SAMPLES);
        // The further scale a walk that still asks too much needs, if torque is all it fails on.
        let next = |w: &walk::Walked| {
            let heavy = w.heaviest.filter(|x| x.ratio < 1.0)?;
            let quick = w.fastest.is_none_or(|f| f.ratio >= 1.0);
            (w.failure.is_none() && quick).then(|| self.room(&heavy)).flatten()
        };
        if self.accel == AccelKnob::Clause {
            let mut k = first;
            for _ in 0..4 {
                let a = round_down(a0 * k);
                if a <= 0.0 {
                    break;
                }
                let w = walked(v0, a);
                if w.clean() {
                    return Ok((v0, a));
                }
                match next(&w) {
                    Some(r) => k *= r,
                    None => break,
                }
            }
        }
        // Time stretched by 1/β: speeds scale by β, accelerations and the q̇² terms by β².
        let mut k = first;
        for _ in 0..4 {
            let beta = k.sqrt();
            let v = round_down(v0 * beta);
            let a = match self.accel {
                AccelKnob::Clause => round_down(a0 * k),
                AccelKnob::WithSpeed => v / APPROACH_RAMP,
                AccelKnob::Fixed => a0,
            };
            if v < 0.05 * v0 || a <= 0.0 {
                return Err(false);
            }
            let w = walked(v, a);
            if w.clean() {
                return Ok((v, a));
            }
            k *= next(&w).ok_or(false)?;
        }
        Err(false)
    }

    /// The scale (≤ 0.95) the speed-dependent torque of `h`'s joint must take to pass;
    /// `None` when the standing torque alone is too much.
    fn room(&self, h: &Heaviest) -> Option<f64> {
        joint_room(self.arm.model, h)
    }
}

impl Checker<'_> {
    /// E054: a joint of a walked motion asked for more than its share of the effort limit,
    /// with a lower acceleration (or speed) the whole motion passes with, walked again.
    pub(super) fn too_heavy(
        &mut self,
        h: &Heaviest,
        fix: &Fix,
        leg: &Leg,
        (what, way, point): (&str, &str, &str),
        speed_span: Span,
    ) -> Diagnostic {
        let model = fix.arm.model;
        let j = &model.joints[h.joint];
        let unit = torque_unit(model, h.joint);
        let pressing = fix.arm.load.is_some_and(|l| l.wrench.norm() > 0.0);
        let d = Diagnostic::error(
            Code::E054,
            leg.place.span,
            format!("{what} asks `{}` for more torque than it has", j.name),
        )
        .label(format!(
            "at {point}{way}: `{}` needs {:.1} {unit}, more than {:.0} % of its effort limit {:.0} {unit} \
             ({:.1} {unit} of it to hold the arm's and the tool's weight{})",
            j.name,
            h.torque.abs(),
            EFFORT_SHARE * 100.0,
            j.effort,
            h.standing.abs(),
            if pressing {
                " and press with the step's force"
            } else {
                ""
            }
        ));
        // A motion at rest (a `hold`, the landing before a path) has no speed to point at.
        let d = match fix.pace() {
            Some(_) => d.with_secondary(speed_span, "the motion's speed"),
            None => d,
        };
        let stop = "the run stops when a joint's torque stays at its limit for 0.25 s";
        let help = match fix.passing_pace(h) {
            Ok((v, a)) => {
                let (v0, a0) = fix.pace().unwrap_or((v, a));
                let accel = format!("`accel {} m/s^2`", trim(a));
                if v >= v0 {
                    format!(
                        "lower the acceleration to {accel} (it asks for {} m/s²): the whole motion then stays \
                         within {:.0} % of every joint's effort limit; {stop}",
                        trim(a0),
                        EFFORT_SHARE * 100.0
                    )
                } else if fix.accel == AccelKnob::Clause {
                    format!(
                        "lower the speed to {} m/s and the acceleration to {accel} (it asks for {} m/s and {} m/s²): \
                         the whole motion then stays within {:.0} % of every joint's effort limit; {stop}",
                        trim(v),
                        trim(v0),
                        trim(a0),
                        EFFORT_SHARE * 100.0
                    )
                } else {
                    format!(
                        "lower the speed to {} m/s (it asks for {} m/s): the whole motion then stays within {:.0} % \
                         of every joint's effort limit; {stop}",
                        trim(v),
                        trim(v0),
                        EFFORT_SHARE * 100.0
                    )
                }
            }
            Err(true) => format!(
                "no speed helps: {} too much of `{}` here; use a lighter tool{}, or bring the work nearer the \
                 robot's base or its shoulder; {stop}",
                if pressing {
                    "the weight and the force alone ask"
                } else {
                    "the weight alone asks"
                },
                j.name,
                if pressing { ", press with less force" } else { "" }
            ),
            Err(false) => format!(
                "lower the acceleration and the speed (the checker found no pace of two figures with which the \
                 whole motion passes), or use a lighter tool; {stop}"
            ),
        };
        d.help(help)
    }

    /// A joint move from the cursor's joints to `to` at `speed` and `accel` (rad/s, rad/s²):
    /// E054 when a joint needs more than its share of the effort limit on the way. Walked
    /// once per start, target and pace.
    pub(super) fn joint_move_effort(
        &mut self,
        to: &[f64],
        (speed, accel): (f64, f64),
        (span, speed_span): (Span, Span),
    ) -> Checked<()> {
        let Some(q0) = self.cursor.and_then(|c| c.q) else {
            return Ok(());
        };
        let Some(model) = self.loaded() else { return Ok(()) };
        let q1 = walk::joint_vector(to);
        let n = model.dof().min(MAX_DOF);
        let mut key: Vec<u64> = q0.iter().chain(q1.iter()).map(|v| v.to_bits()).collect();
        key.extend([speed.to_bits(), accel.to_bits()]);
        if self.memo.joint_moves.contains(&key) {
            return Ok(());
        }
        self.joint_move_regular(&q0, &q1, span)?;
        let length = (0..n).map(|i| (q1[i] - q0[i]).abs()).fold(0.0, f64::max);
        let profile = Profile::new(length, speed, accel);
        let memo = &self.memo.frames;
        let worst = joint_move_worst((&model, memo), &q0, &q1, &profile);
        let Some((h, q)) = worst.filter(|(h, _)| h.ratio < 1.0) else {
            self.memo.joint_moves.insert(key);
            return Ok(());
        };
        let j = &model.joints[h.joint];
        let unit = torque_unit(&model, h.joint);
        let limit = j.effort;
        // Shown as found: the values are two figures in degrees already.
        let deg = |x: f64| trim(x.to_degrees());
        let fix = joint_move_pace((&model, memo), (&q0, &q1), &profile, &h, (speed, accel));
        let stop = "the run stops when a joint's torque stays at its limit for 0.25 s";
        let help = match fix {
            Some((v, a)) if v >= speed => format!(
                "lower the acceleration to `accel {} deg/s^2` (it asks for {} deg/s²): the whole move then stays \
                 within {:.0} % of every joint's effort limit; {stop}",
                deg(a),
                deg(accel),
                EFFORT_SHARE * 100.0
            ),
            Some((v, a)) => format!(
                "lower the speed to `speed {} deg/s` and the acceleration to `accel {} deg/s^2` (it asks for {} deg/s \
                 and {} deg/s²): the whole move then stays within {:.0} % of every joint's effort limit; {stop}",
                deg(v),
                deg(a),
                deg(speed),
                deg(accel),
                EFFORT_SHARE * 100.0
            ),
            None if joint_room(&model, &h).is_none() => format!(
                "no speed helps: the weight alone asks too much of `{}` on the way; use a lighter tool, or move \
                 through joints where the arm is less stretched out; {stop}",
                j.name
            ),
            None => format!(
                "lower the acceleration and the speed (the checker found no pace of two figures with which the \
                 whole move passes), or use a lighter tool; {stop}"
            ),
        };
        let joints = (0..n)
            .map(|i| format!("{:.1}", q[i].to_degrees()))
            .collect::<Vec<_>>()
            .join(", ");
        let d = Diagnostic::error(
            Code::E054,
            span,
            format!("the joint move asks `{}` for more torque than it has", j.name),
        )
        .label(format!(
            "{:.0} % of the way, at joints ({joints}) deg: `{}` needs {:.1} {unit}, more than {:.0} % of its effort \
             limit {:.0} {unit} ({:.1} {unit} of it to hold the arm's and the tool's weight)",
            100.0 * h.at.t,
            j.name,
            h.torque.abs(),
            EFFORT_SHARE * 100.0,
            limit,
            h.standing.abs()
        ))
        .with_secondary(speed_span, "the move's speed")
        .help(help);
        Err(self.error(d))
    }

    /// The arm with the tool attached, built once per script (`None` before both are known).
    pub(super) fn loaded(&mut self) -> Option<std::rc::Rc<RobotModel>> {
        if self.memo.loaded.is_none() {
            let (Some(robot), Some(tool)) = (&self.robot, &self.tool) else {
                return None;
            };
            self.memo.loaded = Some(std::rc::Rc::new(loaded_model(&robot.spec.model, tool)));
        }
        self.memo.loaded.clone()
    }

    /// What a `wipe`, `follow edge` or `hold` presses with, read from its clauses before
    /// `hybrid` checks them (a value it refuses is left out here: the step fails there).
    pub(super) fn hybrid_context(&self, h: &HybridCmd) -> MotionContext {
        let mut local = [0.0; 6];
        for cl in &h.clauses {
            let (list, offset) = match &cl.node {
                HybridClause::Force(list) => (list, 0),
                HybridClause::Moment(list) => (list, 3),
                _ => continue,
            };
            for av in list {
                let q = &av.value;
                if q.unit.as_ref().is_some_and(|u| u.def.is_some()) && q.value.is_finite() {
                    local[offset + av.axis.node.index()] = q.value;
                }
            }
        }
        let r = self
            .frames
            .get(&h.frame.node)
            .map_or(UnitQuaternion::identity(), |(p, _)| p.rotation);
        let f = r * Vector3::new(local[0], local[1], local[2]);
        let m = r * Vector3::new(local[3], local[4], local[5]);
        MotionContext {
            wrench: Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z),
            accel: AccelKnob::Clause,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A configuration met again gets the frames computed for it, bit for bit; another one
    /// (even −0.0 for 0.0, which may round a pose differently) gets its own; and the memo
    /// stops growing at its bound.
    #[test]
    fn the_frames_memo_gives_each_configuration_its_own_frames() {
        let Ok(model) = RobotModel::from_urdf_str(crate::bundled::RPY6_URDF, None) else {
            panic!("the bundled rpy6 URDF does not load");
        };
        let memo = FramesMemo::default();
        let bits = |f: &Frames| format!("{f:?}");
        let q = [0.1, -0.4, 0.9, 0.0, 0.3, -1.2];
        let first = memo.frames(&model, &q);
        assert_eq!(bits(&first), bits(&model.frames(&q)));
        let other = [0.1, -0.4, 0.9, 0.0, 0.3, -1.1];
        assert_eq!(bits(&memo.frames(&model, &other)), bits(&model.frames(&other)));
        let signed = [0.1, -0.4, 0.9, -0.0, 0.3, -1.2];
        memo.frames(&model, &signed);
        assert_eq!(memo.at.borrow().len(), 3, "−0.0 is a configuration of its own");
        assert_eq!(bits(&memo.frames(&model, &q)), bits(&first));
        assert_eq!(memo.at.borrow().len(), 3);
        for k in 0..MAX_FRAMES_MEMO + 10 {
            memo.frames(&model, &[k as f64 * 1e-4, 0.0, 0.0, 0.0, 0.0, 0.0]);
        }
        assert_eq!(memo.at.borrow().len(), MAX_FRAMES_MEMO);
    }
}
