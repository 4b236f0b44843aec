//! The kinematic walk of one motion: the IK of eq. (6) (docs/method.md §4) at samples
//! along each straight stretch, warm-started from the sample before, as the arm itself goes
//! there — continuously, on the branch it starts on. Pure: the diagnostics are in `reach`.
//!
//! At each sample the walk checks what the run's always-on supervision would stop on
//! (`robot::limits`): the joint range with [`JOINT_RANGE_MARGIN`], and the joint speeds
//! `q̇ = J⁻¹ Ẋ` of the time-parametrised motion (the runtime's own trapezoidal
//! [`Profile`]), both at the sample and as the secant `Δq / Δt` between two samples, so a
//! wrist that turns over between them is not missed. A pose the warm-started IK cannot
//! hold but a cold one can is on another branch: the arm would have to turn over to get
//! there ([`Failure::TurnOver`]), which is not the same fix as a pose out of reach.
//!
//! With the arm's dynamics ([`Arm::load`]) it also computes, at every sample, the joint
//! accelerations `q̈ = J⁻¹ (Ẍ − J̇ q̇)` of the profile and the torque the motion needs
//! (`super::effort`), which the run would stop on when a joint stays at its effort limit.

// Joint-indexed loops read several per-joint vectors at once (q, q̇, the step, the limits).
#![allow(clippy::needless_range_loop)]

use super::effort::{self, Heaviest, Load};
use crate::plan::profile::Profile;
use crate::robot::condition::manipulability;
use crate::robot::dynamics::{Jacobian, JointVector, MAX_DOF};
use crate::robot::ik::{dls_step, pose_error, IkError, IkOptions};
use crate::robot::RobotModel;
use nalgebra::{Isometry3, Vector6};

/// Longest straight stretch between two IK samples, m.
pub(super) const REACH_STEP: f64 = 0.02;
/// Largest turn of the tool between two IK samples, rad (about 6°).
pub(super) const REACH_TURN: f64 = 0.1;
/// Jacobian condition number up to which the walk takes the cheap bound of
/// [`condition_number`] and above which it computes the exact one (an SVD).
pub(super) const SINGULAR_CONDITION: f64 = 1e4;
/// How close to its URDF range a planned motion may take a joint, rad (2°: four times
/// the run's [`crate::robot::limits::JOINT_LIMIT_TOLERANCE`], room for the tracking error).
pub const JOINT_RANGE_MARGIN: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// The share of a joint's URDF velocity limit a planned motion may ask for: the run stops
/// at [`crate::robot::limits::VELOCITY_TOLERANCE`] times the limit, and the arm overshoots
/// its reference where the wrist turns fast.
pub const VELOCITY_SHARE: f64 = 0.8;
/// Jacobian condition number above which a planned motion is refused: a tenth of where
/// the controller stops the arm, room for the arm's deviation from the planned path.
pub const STOP_CONDITION: f64 = crate::robot::limits::SINGULAR_STOP_CONDITION / 10.0;
/// A joint that moves more than this between two samples a few millimetres apart has left
/// its branch (a turn-over through a singularity), rad.
const BRANCH_JUMP: f64 = 0.5;

/// How the tool is timed along a stretch: the motion's speed profile and the distance
/// along it where the stretch starts, m (rotation counted as the runtime counts it,
/// [`crate::plan::profile::ROTATION_LENGTH`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Pace {
    pub profile: Profile,
    pub from: f64,
}

/// A straight stretch of a motion: where it ends (world), and how fast it is run (`None`:
/// not timed, such as the settling before a path).
#[derive(Clone, Copy, Debug)]
pub(super) struct Stretch {
    pub to: Isometry3<f64>,
    pub pace: Option<Pace>,
}

/// The arm the walk solves for.
#[derive(Clone, Copy)]
pub(super) struct Arm<'m> {
    pub model: &'m RobotModel,
    pub tcp: Isometry3<f64>,
    /// What it carries and presses with, for the torques (`None`: kinematics only).
    pub load: Option<Load<'m>>,
    /// The IK solutions found so far for this arm and tool (`None`: solve every sample).
    pub ik: Option<&'m IkMemo>,
}

/// The IK solutions of a check, by the bits of the pose, the tool's TCP, the warm start and
/// whether it was solved cold. [`solve`] is a pure function of those, so a hit is the
/// solution bit for bit. A script that runs the same poses at another speed or force (a
/// path wiped again harder, the same approach slower) walks them again, and the walk's own
/// memo (by the whole motion, pace and load included) cannot help: measured on `tactus bench
/// parse --statements distinct`, 191 distinct solves of 5,000.
#[derive(Default)]
pub(super) struct IkMemo {
    solved: std::cell::RefCell<std::collections::HashMap<IkKey, (JointVector, Jacobian), foldhash::fast::RandomState>>,
}

type IkKey = [u64; 3 + 4 + 3 + 4 + MAX_DOF + 1];

/// At most this many solutions are kept (about 500 bytes each): a script has fewer distinct
/// poses than its 1 MiB allows steps.
const MAX_IK_MEMO: usize = 100_000;

impl IkMemo {
    fn key(at: &Isometry3<f64>, tcp: &Isometry3<f64>, warm: &[f64], cold: bool) -> IkKey {
        let mut k = [0u64; 3 + 4 + 3 + 4 + MAX_DOF + 1];
        let parts = at.translation.vector.iter().chain(at.rotation.coords.iter());
        let tool = tcp.translation.vector.iter().chain(tcp.rotation.coords.iter());
        for (slot, v) in k.iter_mut().zip(parts.chain(tool).chain(warm.iter())) {
            *slot = v.to_bits();
        }
        k[3 + 4 + 3 + 4 + MAX_DOF] = u64::from(cold) | (warm.len() as u64) << 1;
        k
    }
}

/// Where on the motion a sample is: its stretch, the fraction of it, the pose.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sampled {
    pub stretch: usize,
    pub t: f64,
    pub at: Isometry3<f64>,
}

/// Why a motion cannot be run.
#[derive(Clone, Debug)]
pub(super) enum Failure {
    /// No configuration within the joint limits puts the tool there; the IK's best stays
    /// this far away (m, rad).
    OutOfReach { position: f64, rotation: f64 },
    /// The arm, coming continuously from the start, is stopped by joint `joint`'s limit
    /// here (or would jump to another branch); the pose itself is reachable as `other`.
    TurnOver { joint: usize, other: JointVector },
    /// Joint `joint` at `value` (rad) comes within [`JOINT_RANGE_MARGIN`] of its range.
    NearLimit { joint: usize, value: f64 },
    /// The motion passes through a singularity (the Jacobian's determinant changes sign
    /// between two samples), or so close to one that the controller stops
    /// ([`crate::robot::limits::SINGULAR_STOP_CONDITION`]); `condition` is the worst seen.
    Singular { condition: f64, crossed: bool },
    /// The walk ran out of the samples it may compute ([`super::reach::MAX_REACH_SAMPLES`]).
    Budget,
}

/// The fastest joint relative to its limit, over a motion.
#[derive(Clone, Copy, Debug)]
pub(super) struct Fastest {
    /// Allowed over needed speed (< 1: too fast): the factor every speed of the motion
    /// must be scaled by to pass.
    pub ratio: f64,
    pub joint: usize,
    /// The joint speed the motion asks for there, rad/s (m/s).
    pub speed: f64,
    pub at: Sampled,
}

/// What the walk found.
#[derive(Clone, Debug)]
pub(super) struct Walked {
    /// The joint solution at the last sample reached.
    pub end: JointVector,
    pub failure: Option<(Failure, Sampled)>,
    /// The sample where a joint comes closest to (or goes beyond) its speed limit.
    pub fastest: Option<Fastest>,
    /// The sample where a joint's torque comes closest to (or goes beyond) its share of
    /// the effort limit (with [`Arm::load`]).
    pub heaviest: Option<Heaviest>,
    pub samples: usize,
}

impl Walked {
    /// Runs as planned: no failure, no joint too fast, none short of torque.
    pub fn clean(&self) -> bool {
        self.failure.is_none()
            && self.fastest.is_none_or(|f| f.ratio >= 1.0)
            && self.heaviest.is_none_or(|h| h.ratio >= 1.0)
    }
}

/// Walk `stretches` from the pose `from` with the joints at `q` (`None`: not known, the
/// first sample is solved cold). At most `budget` samples.
pub(super) fn walk(
    arm: Arm,
    (from, q): (Isometry3<f64>, Option<JointVector>),
    stretches: &[Stretch],
    budget: usize,
) -> Walked {
    let model = arm.model;
    let n = model.dof().min(MAX_DOF);
    let mut out = Walked {
        end: q.unwrap_or_else(|| neutral(model)),
        failure: None,
        fastest: None,
        heaviest: None,
        samples: 0,
    };
    let mut cold = q.is_none();
    let mut last_det: Option<f64> = None;
    let mut here = from;
    for (index, stretch) in stretches.iter().enumerate() {
        let to = stretch.to;
        let d = to.translation.vector - here.translation.vector;
        let rotation = to.rotation * here.rotation.inverse();
        let turned = rotation.angle();
        let length = d.norm().max(turned * crate::plan::profile::ROTATION_LENGTH);
        // The tool's twist per metre of the profile's distance (eq. 1's 6-vector).
        let per_metre = if length > 0.0 {
            let w = rotation.scaled_axis();
            Vector6::new(d.x, d.y, d.z, w.x, w.y, w.z) / length
        } else {
            Vector6::zeros()
        };
        let samples = ((d.norm() / REACH_STEP).max(turned / REACH_TURN).ceil() as usize).max(1);
        let mut last_speed = stretch.pace.map_or(0.0, |p| p.profile.speed_at_distance(p.from));
        for k in 1..=samples {
            if out.samples >= budget {
                out.failure = Some((
                    Failure::Budget,
                    Sampled {
                        stretch: index,
                        t: 0.0,
                        at: here,
                    },
                ));
                return out;
            }
            out.samples += 1;
            let t = k as f64 / samples as f64;
            let at = interpolate(&here, &to, t);
            let sampled = Sampled { stretch: index, t, at };
            let warm = out.end;
            let solved = solve(arm, &at, &warm.as_slice()[..n], cold);
            let was_cold = std::mem::replace(&mut cold, false);
            let (next, jac) = match solved {
                Ok(s) => s,
                Err(failure) => {
                    out.failure = Some((failure, sampled));
                    return out;
                }
            };
            out.end = next;
            if let Some((joint, value)) = near_limit(model, &next) {
                out.failure = Some((Failure::NearLimit { joint, value }, sampled));
                return out;
            }
            // A big joint step between two close samples: look closer. A continuous turn
            // (fast near a singularity) shrinks with the step; a jump to another branch
            // does not. `step` is the largest joint step per sample interval.
            let mut step = match was_cold {
                true => JointVector::zeros(),
                false => JointVector::from_fn(|i, _| (next[i] - warm[i]).abs()),
            };
            if step.amax() > BRANCH_JUMP && !was_cold {
                let previous = interpolate(&here, &to, (k - 1) as f64 / samples as f64);
                match refine(arm, (&previous, &warm), (&at, &next), n) {
                    Some(finest) => step = finest,
                    None => {
                        let joint = step.iamax();
                        out.failure = Some((Failure::TurnOver { joint, other: next }, sampled));
                        return out;
                    }
                }
            }
            // Between two samples on either side of a singular configuration det J changes
            // sign, however close to it the samples fall (a square Jacobian only).
            let det = (n == 6).then(|| jac.fixed_view::<6, 6>(0, 0).determinant());
            let crossed = matches!((last_det, det), (Some(a), Some(b)) if a * b < 0.0) && !was_cold;
            last_det = det;
            let c = condition_number(&jac, n);
            if crossed || c > STOP_CONDITION {
                out.failure = Some((Failure::Singular { condition: c, crossed }, sampled));
                return out;
            }
            // Not timed (the landing before a path, a hold): at rest, the static torque.
            let (mut qd, mut xdd) = (JointVector::zeros(), Vector6::zeros());
            if let Some(pace) = stretch.pace {
                let s = pace.from + t * length;
                let v = pace.profile.speed_at_distance(s);
                xdd = per_metre * pace.profile.accel_at_distance(s);
                // At the sample: q̇ = J⁻¹ Ẋ; between samples: the secant Δq / Δt.
                qd = dls_step(&jac, &(per_metre * v), 1e-12).unwrap_or_else(JointVector::zeros);
                let mean = 0.5 * (v + last_speed);
                let dt = if mean > 1e-9 {
                    length / samples as f64 / mean
                } else {
                    f64::INFINITY
                };
                last_speed = v;
                for i in 0..n {
                    let limit = model.joints[i].velocity * VELOCITY_SHARE;
                    if limit <= 0.0 || !limit.is_finite() {
                        continue;
                    }
                    let speed = qd[i].abs().max(step[i] / dt);
                    let ratio = limit / speed.max(1e-300);
                    if out.fastest.is_none_or(|f| ratio < f.ratio) {
                        out.fastest = Some(Fastest {
                            ratio,
                            joint: i,
                            speed,
                            at: sampled,
                        });
                    }
                }
            }
            if let Some(load) = arm.load {
                let mut worst = effort::at_sample(&load, (&next, &qd, &xdd), (&jac, &at), sampled);
                // Where the motion starts or comes to rest the arm holds there, with no
                // acceleration helping or hindering: the torque at rest too.
                if qd.amax() == 0.0 && xdd.amax() > 0.0 {
                    let rest = effort::at_sample(&load, (&next, &qd, &Vector6::zeros()), (&jac, &at), sampled);
                    if rest.is_some_and(|r| worst.is_none_or(|w| r.ratio < w.ratio)) {
                        worst = rest;
                    }
                }
                if let Some(w) = worst.filter(|w| out.heaviest.is_none_or(|h| w.ratio < h.ratio)) {
                    out.heaviest = Some(w);
                }
            }
        }
        here = to;
    }
    out
}

/// IK at `at` from `warm`, warm-started only (the arm moves continuously), or cold with
/// restarts. A warm start that fails where a cold one succeeds is a turn-over.
fn solve(arm: Arm, at: &Isometry3<f64>, warm: &[f64], cold: bool) -> Result<(JointVector, Jacobian), Failure> {
    let Some(memo) = arm.ik else {
        return solve_now(arm, at, warm, cold);
    };
    let key = IkMemo::key(at, &arm.tcp, warm, cold);
    if let Some(hit) = memo.solved.borrow().get(&key) {
        return Ok(*hit);
    }
    let solved = solve_now(arm, at, warm, cold)?;
    let mut kept = memo.solved.borrow_mut();
    if kept.len() < MAX_IK_MEMO {
        kept.insert(key, solved);
    }
    Ok(solved)
}

/// [`solve`] without the memo.
fn solve_now(arm: Arm, at: &Isometry3<f64>, warm: &[f64], cold: bool) -> Result<(JointVector, Jacobian), Failure> {
    let model = arm.model;
    let continuous = IkOptions {
        restarts: if cold { IkOptions::default().restarts } else { 0 },
        ..IkOptions::default()
    };
    let best = match model.inverse_kinematics(at, &arm.tcp, warm, &continuous) {
        Ok(sol) => return Ok((joint_vector(&sol.q), sol.jacobian)),
        Err(IkError::NoConvergence { best_q, .. }) => best_q,
        Err(IkError::TooManyJoints { .. }) => {
            return Err(Failure::OutOfReach {
                position: f64::INFINITY,
                rotation: f64::INFINITY,
            })
        }
    };
    if !cold {
        if let Ok(sol) = model.inverse_kinematics(at, &arm.tcp, warm, &IkOptions::default()) {
            // The joint the continuous solution is held at: the one at its limit.
            let joint = (0..best.len())
                .min_by(|&a, &b| limit_gap(model, a, best[a]).total_cmp(&limit_gap(model, b, best[b])))
                .unwrap_or(0);
            return Err(Failure::TurnOver {
                joint,
                other: joint_vector(&sol.q),
            });
        }
    }
    let f = model.frames(&best);
    let e = pose_error(at, &model.jacobian(&f, &arm.tcp).1);
    Err(Failure::OutOfReach {
        position: e.fixed_rows::<3>(0).norm(),
        rotation: e.fixed_rows::<3>(3).norm(),
    })
}

/// Sub-samples between two samples `a` and `b` (poses and joints) whose joints moved far:
/// the largest joint steps scaled back to one sample interval (`step × REFINE`, so the
/// secant speed stays per interval), or `None` when a sub-step still jumps (another branch).
fn refine(
    arm: Arm,
    (a, qa): (&Isometry3<f64>, &JointVector),
    (b, qb): (&Isometry3<f64>, &JointVector),
    n: usize,
) -> Option<JointVector> {
    const REFINE: usize = 8;
    let mut q = *qa;
    let mut worst = JointVector::zeros();
    for k in 1..=REFINE {
        let at = interpolate(a, b, k as f64 / REFINE as f64);
        let next = if k == REFINE {
            *qb
        } else {
            solve(arm, &at, &q.as_slice()[..n], false).ok()?.0
        };
        for i in 0..n {
            worst[i] = worst[i].max((next[i] - q[i]).abs());
        }
        q = next;
    }
    (worst.amax() <= 0.5 * BRANCH_JUMP).then(|| worst * REFINE as f64)
}

/// How far joint `i` at `q` is from the nearer end of its range, rad (∞ if unlimited).
fn limit_gap(model: &RobotModel, i: usize, q: f64) -> f64 {
    let j = &model.joints[i];
    (q - j.lower).min(j.upper - q)
}

/// The first joint within [`JOINT_RANGE_MARGIN`] of its range, and its position.
pub(super) fn near_limit(model: &RobotModel, q: &JointVector) -> Option<(usize, f64)> {
    (0..model.dof().min(MAX_DOF)).find_map(|i| {
        let gap = limit_gap(model, i, q[i]);
        (gap.is_finite() && gap < JOINT_RANGE_MARGIN).then_some((i, q[i]))
    })
}

/// The Jacobian's condition number where it may exceed [`SINGULAR_CONDITION`], else a
/// bound below it. An SVD per sample would cost more than the IK; the bound
/// `κ ≤ √(tr A · tr A⁻¹)` of `A = JJᵀ` (or `JᵀJ` for fewer than six joints, the unused
/// diagonal set to 1, which only raises it) is a Cholesky ([`condition_bound`](crate::robot::condition::condition_bound)), and the SVD
/// ([`manipulability`]) runs only when the bound exceeds the threshold.
pub(super) fn condition_number(jac: &Jacobian, n: usize) -> f64 {
    match crate::robot::condition::condition_bound(jac, n) {
        Some(b) if b <= SINGULAR_CONDITION => b,
        _ => manipulability(jac, n).1,
    }
}

pub(super) fn neutral(model: &RobotModel) -> JointVector {
    joint_vector(model.neutral_q().as_slice())
}

/// A joint configuration as the cursor carries it.
pub(super) fn joint_vector(q: &[f64]) -> JointVector {
    JointVector::from_fn(|i, _| q.get(i).copied().unwrap_or(0.0))
}

/// The pose a fraction `t` of the straight way from `a` to `b`.
pub(super) fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, t: f64) -> Isometry3<f64> {
    if t >= 1.0 {
        return *b;
    }
    let p = a.translation.vector.lerp(&b.translation.vector, t);
    let r = a
        .rotation
        .try_slerp(&b.rotation, t, 1e-9)
        .unwrap_or(if t < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(p.into(), r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_cheap_condition_number_never_hides_a_singularity() {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf");
        let model = RobotModel::from_urdf_file(&urdf, None).unwrap();
        let tcp = Isometry3::translation(0.0, 0.0, 0.045);
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        let mut qs: Vec<Vec<f64>> = (0..200).map(|_| model.random_q(&mut rng)).collect();
        // The wrist lined up (q5 = 0): singular.
        qs.push(vec![0.0, 0.7, 1.4, 0.0, 0.0, 0.0]);
        for q in &qs {
            let jac = model.jacobian(&model.frames(q), &tcp).0;
            let exact = manipulability(&jac, 6).1;
            let cheap = condition_number(&jac, 6);
            assert!(cheap >= exact * (1.0 - 1e-9), "{q:?}: {cheap} < {exact}");
            if exact > SINGULAR_CONDITION {
                assert_eq!(cheap, exact);
            }
        }
        let last = model.jacobian(&model.frames(&qs[200]), &tcp).0;
        assert!(condition_number(&last, 6) > SINGULAR_CONDITION);
    }

    /// A straight line past the wrist singularity (q5 through 0): joint 4 turns round.
    #[test]
    fn a_wrist_turning_over_is_too_fast_and_runs_into_its_range() {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf");
        let model = RobotModel::from_urdf_file(&urdf, None).unwrap();
        let arm = Arm {
            model: &model,
            tcp: Isometry3::translation(0.0, 0.0, 0.045),
            load: None,
            ik: None,
        };
        let q0 = joint_vector(&[0.3, 0.6, 1.2, 0.0, 0.05, 0.0]);
        let q1 = joint_vector(&[-0.3, 0.6, 1.2, 0.0, -0.05, 0.0]);
        let from = model.tip_pose(&q0.as_slice()[..6]) * arm.tcp;
        let to = model.tip_pose(&q1.as_slice()[..6]) * arm.tcp;
        let length = (to.translation.vector - from.translation.vector).norm();
        let pace = |v: f64| Pace {
            profile: Profile::new(length, v, 1.0),
            from: 0.0,
        };
        let fast = walk(
            arm,
            (from, Some(q0)),
            &[Stretch {
                to,
                pace: Some(pace(0.25)),
            }],
            usize::MAX,
        );
        let slow = walk(
            arm,
            (from, Some(q0)),
            &[Stretch {
                to,
                pace: Some(pace(0.001)),
            }],
            usize::MAX,
        );
        // Joint 4 swings round (to its range, where the walk stops): at 0.25 m/s far
        // beyond its speed limit, at 1 mm/s not.
        let (f, g) = (fast.fastest.unwrap(), slow.fastest.unwrap());
        assert_eq!(f.joint, 3, "{f:?}");
        assert!(f.ratio < 0.5, "{f:?}");
        assert!(g.ratio > 1.0, "{g:?}");
        assert!(
            matches!(fast.failure, Some((Failure::NearLimit { joint: 3, .. }, _))),
            "{:?}",
            fast.failure
        );
    }
}
