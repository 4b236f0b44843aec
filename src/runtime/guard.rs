//! The always-on protective limits: checked after every tick of every command (`move`,
//! `move linear`, `retreat`, `contact`, `wait`, `zero sensor`, `wipe`, `follow edge`), in
//! the spirit of UR's protective stops and Franka's reflexes. A step's own `limit force`
//! may lower the contact-force limit, never raise it. docs/errors.md (E060) lists them.

use super::StopReason;
use crate::control::Command;
use crate::plan::{from_pose, Plan, StepKind};
use crate::plant::ArmReading;
use crate::robot::dynamics::MAX_DOF;
use crate::robot::RobotModel;
use nalgebra::{Isometry3, Point3, Vector3};

/// Contact force no command may exceed, N (UR's default protective-stop force).
pub const DEFAULT_FORCE_LIMIT: f64 = 100.0;
pub use crate::robot::limits::{JOINT_LIMIT_TOLERANCE, VELOCITY_TOLERANCE};
/// A joint's torque may sit at its URDF effort limit this long, s.
pub const EFFORT_HOLD: f64 = 0.25;
/// Consecutive control cycles that may miss their deadline (Franka stops after a few).
pub const DEADLINE_MISSES: usize = 3;
/// Ticks the wrist sensor's sequence counter may stand still (stale readings).
pub const SENSOR_STALE_TICKS: usize = 5;
/// How far the TCP may leave the box around every place the plan goes, m.
pub const WORKSPACE_MARGIN: f64 = 0.3;
/// How far the TCP may go below the lowest of the workpieces' bottoms and the plan's own
/// points (the table the parts stand on; the robot's base plane in a scene without
/// workpieces), m.
pub const FLOOR_MARGIN: f64 = 0.02;
/// How far a guarded approach may go past its frame's surface plane (as declared) when its
/// guard has not held, m: a part lower than declared is found, a missing one is not
/// searched for further (a guarded move's maximum distance on a UR or ABB controller).
pub const APPROACH_OVERTRAVEL: f64 = 0.02;
/// The controller's inverse kinematics may miss its virtual target by this much (largest
/// component, m or rad) for [`IK_HOLD`] s before the target counts as out of reach.
pub const IK_RESIDUAL_LIMIT: f64 = 0.05;
pub const IK_HOLD: f64 = 0.005;
/// Most the sensor's offset may change between two `zero sensor`s, N (drift).
pub const SENSOR_DRIFT_LIMIT: f64 = 10.0;
/// The run's simulated-time bound is this multiple of the plan's estimate plus
/// [`TIME_BOUND_SLACK`] s, unless `--max-time` gives it.
pub const TIME_BOUND_FACTOR: f64 = 2.0;
pub const TIME_BOUND_SLACK: f64 = 10.0;

/// The contact-force limit that supervises a step whose own `limit force` is `step_limit`
/// (`None`: none given), N: a step's limit may lower the always-on one, never raise it.
/// The checker refuses a force target or guard above it with this same function
/// (plan/check/supervision.rs), so the two cannot disagree.
pub fn effective_force_limit(step_limit: Option<f64>) -> f64 {
    step_limit.map_or(DEFAULT_FORCE_LIMIT, |l| l.min(DEFAULT_FORCE_LIMIT))
}

/// The contact-force limit the runtime supervises a step with, N: the step's own (a
/// `contact`'s or a hybrid step's `limit force`, under [`DEFAULT_FORCE_LIMIT`]), the
/// always-on one for every other command.
pub fn step_force_limit(kind: &StepKind) -> f64 {
    effective_force_limit(match kind {
        StepKind::Contact { limits, .. } => Some(limits.force),
        StepKind::Hybrid(h) => Some(h.limits.force),
        _ => None,
    })
}

/// The monitors' state across ticks.
pub(super) struct Guard {
    /// The contact-force limit of the step running now, N.
    pub force_limit: f64,
    /// Simulated time the session may run, s, counted from `start` (a REPL resumes a
    /// session on a plant whose clock already runs).
    pub max_time: f64,
    start: f64,
    saturated_for: [usize; MAX_DOF],
    late_in_row: usize,
    late_total: u64,
    last_sequence: Option<u64>,
    stale_for: usize,
    unreachable_for: usize,
    workspace: (Vector3<f64>, Vector3<f64>),
    /// The box a joint move's own arc sweeps, grown as the workspace is, for that step:
    /// the arc is planned motion, not a runaway ([`Guard::allow_arc`]).
    arc: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl Guard {
    pub fn new(plan: &Plan, max_time: f64, start: f64) -> Self {
        Guard {
            force_limit: DEFAULT_FORCE_LIMIT,
            max_time,
            start,
            saturated_for: [0; MAX_DOF],
            late_in_row: 0,
            late_total: 0,
            last_sequence: None,
            stale_for: 0,
            unreachable_for: 0,
            workspace: workspace(plan),
            arc: None,
        }
    }

    /// Supervise the next step with its effective force limit ([`step_force_limit`]).
    pub fn limit_force(&mut self, kind: &StepKind) {
        self.force_limit = step_force_limit(kind);
        self.arc = None;
    }

    /// For this step, also the box around `tcps` (a joint move's arc, sampled): a joint
    /// move between two poses inside the workspace can swing the tool outside the box of
    /// the points the plan names (tester round 12: a 180° turn of joint 1 stopped on "the
    /// tool left the workspace" after a clean check).
    pub fn allow_arc(&mut self, tcps: impl Iterator<Item = Vector3<f64>>) {
        let (lo, hi) = tcps.fold(
            (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(&p), hi.sup(&p)),
        );
        if lo.iter().chain(hi.iter()).all(|x| x.is_finite()) {
            self.arc = Some((lo.add_scalar(-WORKSPACE_MARGIN), hi.add_scalar(WORKSPACE_MARGIN)));
        }
    }

    /// Check the sensor before its reading is used: NaN and stale readings.
    pub fn sensor(&mut self, reading: &ArmReading, sequence: Option<u64>) -> Result<(), StopReason> {
        if reading.wrench.iter().any(|v| !v.is_finite()) {
            return Err(StopReason::SensorFault {
                fault: SensorFault::NonFinite,
            });
        }
        if let Some(seq) = sequence {
            self.stale_for = if self.last_sequence == Some(seq) {
                self.stale_for + 1
            } else {
                0
            };
            self.last_sequence = Some(seq);
            if self.stale_for >= SENSOR_STALE_TICKS {
                return Err(StopReason::SensorFault {
                    fault: SensorFault::Stale { ticks: self.stale_for },
                });
            }
        }
        Ok(())
    }

    /// Every other limit, after the tick `cmd` was applied: `force` is the contact force
    /// the sensor measures now (N), `tcp` the TCP position (world), `cycle` the last cycle's
    /// compute time if the plant tells it.
    pub fn tick(&mut self, t: &TickFacts<'_>) -> Result<(), StopReason> {
        if t.time - self.start > self.max_time {
            return Err(StopReason::RunTooLong { limit: self.max_time });
        }
        if let Some(cycle) = t.cycle {
            if cycle > t.period {
                self.late_in_row += 1;
                self.late_total += 1;
            } else {
                self.late_in_row = 0;
            }
            if self.late_in_row >= DEADLINE_MISSES {
                return Err(StopReason::DeadlineMissed {
                    consecutive: self.late_in_row,
                    late: self.late_total,
                    cycle,
                    period: t.period,
                });
            }
        }
        if t.force.norm() > self.force_limit {
            return Err(StopReason::ForceLimit {
                limit: self.force_limit,
                measured: t.force.norm(),
                axis: super::stop::dominant_axis(&t.force),
            });
        }
        // The always-on limit also holds on the reading without the tare: a `zero sensor`
        // taken while pressing would otherwise hide that force from every later check.
        if t.untared_force.norm() > DEFAULT_FORCE_LIMIT {
            return Err(StopReason::ForceLimit {
                limit: DEFAULT_FORCE_LIMIT,
                measured: t.untared_force.norm(),
                axis: super::stop::dominant_axis(&t.untared_force),
            });
        }
        self.joints(t)?;
        self.reach(t)?;
        let p = t.tcp;
        let inside = |(lo, hi): &(Vector3<f64>, Vector3<f64>)| (0..3).all(|i| p[i] >= lo[i] && p[i] <= hi[i]);
        if !inside(&self.workspace) && !self.arc.as_ref().is_some_and(inside) {
            return Err(StopReason::Workspace {
                tcp: [p.x, p.y, p.z],
                margin: WORKSPACE_MARGIN,
            });
        }
        Ok(())
    }

    /// Joint position, velocity and effort limits (URDF), naming the joint that is furthest
    /// past its limit (a non-finite reading the furthest of all), not merely the first.
    fn joints(&mut self, t: &TickFacts<'_>) -> Result<(), StopReason> {
        let hold = (EFFORT_HOLD / t.period).round() as usize;
        if let Some(stop) = joint_stop(t.model, t.reading) {
            return Err(stop);
        }
        let joints = &t.model.joints;
        for (i, j) in joints.iter().enumerate() {
            self.saturated_for[i] = if t.cmd.saturated[i] {
                self.saturated_for[i] + 1
            } else {
                0
            };
            if self.saturated_for[i] >= hold {
                return Err(StopReason::EffortSaturated {
                    joint: j.name.clone(),
                    effort: j.effort,
                    held: self.saturated_for[i] as f64 * t.period,
                });
            }
        }
        Ok(())
    }

    /// The controller's inverse kinematics keeps missing its target: out of reach.
    fn reach(&mut self, t: &TickFacts<'_>) -> Result<(), StopReason> {
        self.unreachable_for = if t.cmd.ik_residual > IK_RESIDUAL_LIMIT {
            self.unreachable_for + 1
        } else {
            0
        };
        if self.unreachable_for as f64 * t.period >= IK_HOLD {
            return Err(StopReason::OutOfReach {
                residual: t.cmd.ik_residual,
            });
        }
        Ok(())
    }
}

/// What one tick tells the monitors.
pub(super) struct TickFacts<'a> {
    pub time: f64,
    pub period: f64,
    pub cycle: Option<f64>,
    /// The contact force on the tool (tool frame), N.
    pub force: Vector3<f64>,
    /// The same without the tare of `zero sensor` (the tool's weight still removed), N.
    pub untared_force: Vector3<f64>,
    pub tcp: Vector3<f64>,
    pub reading: &'a ArmReading,
    pub cmd: &'a Command,
    pub model: &'a RobotModel,
}

/// What is wrong with the wrist sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// A channel read NaN or infinity.
    NonFinite,
    /// The sequence counter stood still for `ticks` ticks: the readings are stale.
    Stale { ticks: usize },
    /// `zero sensor` found the offset `change` N away from the previous `zero sensor`.
    Drift { change: f64, limit: f64 },
}

impl std::fmt::Display for SensorFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SensorFault::NonFinite => write!(f, "the force sensor reads NaN or infinity"),
            SensorFault::Stale { ticks } => {
                write!(f, "the force sensor's readings are stale ({ticks} ticks unchanged)")
            }
            SensorFault::Drift { change, limit } => write!(
                f,
                "the force sensor drifted {:.1} N since the last `zero sensor` (at most {:.0} N)",
                crate::number::Num(*change),
                crate::number::Num(*limit)
            ),
        }
    }
}

/// The box around every position the plan names (the start, frames, the workpieces' whole
/// bounding boxes, move targets, path points), grown by [`WORKSPACE_MARGIN`] and the
/// longest retreat or approach, its bottom raised to the floor: [`FLOOR_MARGIN`] below the
/// lowest of them.
pub(super) fn workspace(plan: &Plan) -> (Vector3<f64>, Vector3<f64>) {
    let model = &plan.robot.model;
    let tcp = from_pose(&plan.tool.tcp);
    let at = |q: &[f64]| (model.tip_pose(q) * tcp).translation.vector;
    let mut points = vec![Vector3::zeros(), at(&super::initial_q(plan, model))];
    points.extend(plan.frames.iter().map(|f| from_pose(&f.pose).translation.vector));
    // The workpieces as declared, whole: the corners of their bounding boxes.
    for w in &plan.workpieces {
        let solid = from_pose(&w.nominal) * w.shape_in_frame();
        let half = w.shape.world_half_extents(&solid.rotation);
        points.push(solid.translation.vector - half);
        points.push(solid.translation.vector + half);
    }
    let mut retreat: f64 = 0.0;
    for step in &plan.steps {
        match &step.kind {
            StepKind::MoveJoint { target, .. } if target.len() == model.dof() => points.push(at(target)),
            StepKind::MoveLinear { target, .. } => points.push(from_pose(target).translation.vector),
            StepKind::Retreat { distance, .. } => retreat = retreat.max(distance.abs()),
            StepKind::Contact { guard, .. } => {
                retreat = retreat.max(APPROACH_OVERTRAVEL.max(guard_distance(guard)));
            }
            StepKind::Hybrid(h) => {
                let frame: Isometry3<f64> = from_pose(&h.frame_pose);
                points.extend(h.path.waypoints.iter().map(|p| (frame * Point3::from(*p)).coords));
            }
            _ => {}
        }
    }
    let grow = WORKSPACE_MARGIN + retreat;
    let lo = points.iter().fold(Vector3::repeat(f64::INFINITY), |a, p| a.inf(p));
    let hi = points.iter().fold(Vector3::repeat(f64::NEG_INFINITY), |a, p| a.sup(p));
    let mut lo = lo.add_scalar(-grow);
    // The floor: nothing the plan names lies below it. The robot base's origin counts only
    // in a scene without workpieces (the base plane), so that a part on a table puts the
    // floor at the table, not at the base.
    let from = usize::from(!plan.workpieces.is_empty());
    let floor = points[from..].iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - FLOOR_MARGIN;
    lo.z = lo.z.max(floor);
    (lo, hi.add_scalar(grow))
}

/// The longest `distance` a guard may wait for (0 without a distance condition), m.
pub(super) fn guard_distance(g: &crate::plan::GuardSpec) -> f64 {
    use crate::plan::GuardSpec;
    match g {
        GuardSpec::Any { of } | GuardSpec::All { of } => of.iter().map(guard_distance).fold(0.0, f64::max),
        GuardSpec::Distance { value, .. } => *value,
        _ => 0.0,
    }
}

/// An upper estimate of the plan's simulated duration, s, from its speeds, distances,
/// waits and timeouts (`repeat` is unrolled already); `speed` overrides every hybrid
/// step's cruise speed (`--speed`).
pub fn estimate_duration(plan: &Plan, speed: Option<f64>) -> f64 {
    use super::MOVE_SETTLE;
    use crate::plan::profile::Profile;
    let model = &plan.robot.model;
    let joint_span = model.joints.iter().map(|j| j.upper - j.lower).fold(0.0, f64::max);
    let (lo, hi) = workspace(plan);
    let diagonal = (hi - lo).norm() + std::f64::consts::PI * 0.1;
    // The re-approach speed of `on contact_lost retry`: the last `contact` before the step.
    let mut approach = super::recovery::DEFAULT_REAPPROACH_SPEED;
    let footprint = super::recovery::footprint(&plan.tool.shape);
    plan.steps
        .iter()
        .map(|step| match &step.kind {
            StepKind::MoveJoint { speed, accel, .. } => {
                Profile::new(joint_span, *speed, *accel).duration() + MOVE_SETTLE
            }
            StepKind::MoveLinear { speed, accel, .. } => {
                Profile::new(diagonal, *speed, *accel).duration() + MOVE_SETTLE
            }
            // Without `within`, an approach ends at its distance bound (the runtime's
            // `approach_bound`), which lies inside the workspace box: its extent along the
            // approach, at the approach speed.
            StepKind::Contact {
                timeout,
                speed,
                direction,
                guard,
                ..
            } => {
                approach = *speed;
                timeout.unwrap_or_else(|| {
                    let extent = (hi - lo).dot(&Vector3::from(*direction).abs());
                    (extent.max(guard_distance(guard)) + APPROACH_OVERTRAVEL) / speed + 0.1
                })
            }
            StepKind::Hybrid(h) => {
                let w = &h.path.waypoints;
                let length: f64 = w
                    .windows(2)
                    .map(|p| (Vector3::from(p[1]) - Vector3::from(p[0])).norm())
                    .sum();
                let v = speed.unwrap_or(h.speed);
                let retries = match h.on_contact_lost {
                    crate::plan::OnContactLost::Retry { times } => times as f64,
                    _ => 0.0,
                };
                let attempt = super::recovery::attempt_time(h.ramp, h.settle, approach, footprint);
                h.settle
                    + h.ramp
                    + Profile::new(length + diagonal, v, h.accel).duration()
                    + MOVE_SETTLE
                    + retries * attempt
            }
            StepKind::Retreat { distance, speed, .. } => {
                Profile::new(distance.abs(), *speed, crate::plan::DEFAULT_LINEAR_ACCEL).duration() + MOVE_SETTLE
            }
            StepKind::Wait { duration } => *duration,
            StepKind::ZeroSensor => 0.05,
            StepKind::SetPolicy { .. } | StepKind::SetGains { .. } | StepKind::SetFriction { .. } => 0.0,
        })
        .filter(|d| d.is_finite())
        .sum()
}

/// The joint position or velocity stop of a reading, if any: the joint furthest past its
/// range (a non-finite position the furthest of all), else the one most over its velocity
/// limit (as a ratio; a non-finite velocity the most), never merely the first in order.
fn joint_stop(model: &RobotModel, reading: &ArmReading) -> Option<StopReason> {
    let joints = &model.joints;
    let excess = |i: usize| {
        let (q, j) = (reading.q[i], &joints[i]);
        if !q.is_finite() {
            return f64::INFINITY;
        }
        (j.lower - JOINT_LIMIT_TOLERANCE - q).max(q - j.upper - JOINT_LIMIT_TOLERANCE)
    };
    let over = |i: usize| {
        let (qd, j) = (reading.qd[i], &joints[i]);
        match (j.velocity > 0.0, qd.is_finite()) {
            (false, _) => 0.0,
            (true, false) => f64::INFINITY,
            (true, true) => qd.abs() / (j.velocity * VELOCITY_TOLERANCE),
        }
    };
    let worst = |f: &dyn Fn(usize) -> f64| (0..joints.len()).map(|i| (i, f(i))).max_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((i, _)) = worst(&excess).filter(|&(_, e)| e > 0.0) {
        let j = &joints[i];
        return Some(StopReason::JointLimit {
            joint: j.name.clone(),
            position: reading.q[i],
            lower: j.lower,
            upper: j.upper,
        });
    }
    let (i, _) = worst(&over).filter(|&(_, r)| r > 1.0)?;
    let j = &joints[i];
    Some(StopReason::JointVelocity {
        joint: j.name.clone(),
        measured: reading.qd[i].abs(),
        limit: j.velocity,
        unit: if j.kind == crate::robot::JointKind::Prismatic {
            "m/s"
        } else {
            "rad/s"
        },
    })
}

/// The run's bound on simulated time, s: `max_time` when given, else
/// [`TIME_BOUND_FACTOR`] × the estimate + [`TIME_BOUND_SLACK`].
pub fn time_bound(plan: &Plan, speed: Option<f64>, max_time: Option<f64>) -> f64 {
    max_time.unwrap_or_else(|| TIME_BOUND_FACTOR * estimate_duration(plan, speed) + TIME_BOUND_SLACK)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_limit_lowers_the_default_force_limit_never_raises_it() {
        let mut g = Guard {
            force_limit: 0.0,
            max_time: 1.0,
            start: 0.0,
            saturated_for: [0; MAX_DOF],
            late_in_row: 0,
            late_total: 0,
            last_sequence: None,
            stale_for: 0,
            unreachable_for: 0,
            workspace: (Vector3::zeros(), Vector3::zeros()),
            arc: None,
        };
        for (step, effective) in [(None, 100.0), (Some(40.0), 40.0), (Some(150.0), 100.0)] {
            assert_eq!(effective_force_limit(step), effective, "{step:?}");
            g.limit_force(&StepKind::ZeroSensor);
            assert_eq!(g.force_limit, DEFAULT_FORCE_LIMIT);
        }
    }

    fn reading(q: &[f64], qd: &[f64]) -> ArmReading {
        let mut r = ArmReading {
            q: crate::robot::dynamics::JointVector::zeros(),
            qd: crate::robot::dynamics::JointVector::zeros(),
            wrench: nalgebra::Vector6::zeros(),
            time: 0.0,
        };
        r.q.as_mut_slice()[..q.len()].copy_from_slice(q);
        r.qd.as_mut_slice()[..qd.len()].copy_from_slice(qd);
        r
    }

    /// Issue 19.4: a stop names the joint furthest past its limit, and a NaN or a 1e308
    /// reading prints short; the old loop named the first joint over in index order.
    #[test]
    fn joint_stops_name_the_worst_joint_and_print_extremes_short() {
        let m = RobotModel::from_urdf_str(crate::bundled::RPY6_URDF, None).unwrap();
        let name = |i: usize| m.joints[i].name.clone();
        let home = [0.0, 0.7, 1.5, 0.0, -0.6, 0.0];
        let mut q = home;
        q[0] = m.joints[0].upper + 0.01 + JOINT_LIMIT_TOLERANCE; // just past
        q[3] = m.joints[3].upper + 1.0 + JOINT_LIMIT_TOLERANCE; // far past
        match joint_stop(&m, &reading(&q, &[0.0; 6])) {
            Some(StopReason::JointLimit { joint, .. }) => assert_eq!(joint, name(3)),
            other => panic!("{other:?}"),
        }
        let mut qd = [0.0; 6];
        qd[1] = m.joints[1].velocity * 1.2;
        qd[4] = m.joints[4].velocity * 5.0;
        match joint_stop(&m, &reading(&home, &qd)) {
            Some(StopReason::JointVelocity { joint, .. }) => assert_eq!(joint, name(4)),
            other => panic!("{other:?}"),
        }
        for bad in [f64::NAN, 1e308, -1e308, f64::INFINITY] {
            let mut q = home;
            q[0] = m.joints[0].upper + 0.1;
            q[2] = bad;
            let stop = joint_stop(&m, &reading(&q, &[0.0; 6])).unwrap();
            let text = stop.to_string();
            assert!(text.contains(&name(2)), "{bad}: {text}");
            assert!(text.len() < 120, "{bad}: {text}");
            let mut qd = [0.0; 6];
            qd[0] = m.joints[0].velocity * 2.0;
            qd[5] = bad;
            let text = joint_stop(&m, &reading(&home, &qd)).unwrap().to_string();
            assert!(text.contains(&name(5)) && text.len() < 120, "{bad}: {text}");
        }
        // Subnormal readings are in range: no stop.
        assert_eq!(joint_stop(&m, &reading(&[5e-324; 6], &[5e-324; 6])), None);
    }
}
