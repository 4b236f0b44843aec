//! Motion without force control: holding, joint and linear moves, the guarded approach,
//! and the `press` experiment the validation tests use.

use super::{jv, Session, StepOutcome, StopReason, JOINT_KD, JOINT_KP, MOVE_SETTLE};
use crate::control::Target;
use crate::plan::profile::{Profile, APPROACH_RAMP, ROTATION_LENGTH};
use crate::plan::{Comparison, GuardSpec, Switching};
use crate::plant::{ContactReading, Plant};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};

/// One tick of a [`Session::press`] experiment.
#[derive(Clone, Copy, Debug)]
pub struct PressSample {
    /// Wrench the tool applies, task frame (from the sensor, weight and tare removed).
    pub applied: Vector6<f64>,
    /// The simulator's contact force and moment on the tool (world, about the TCP); empty
    /// on a plant without an observer.
    pub contact: ContactReading,
    /// The force loop's command `S F_fm`, task frame.
    pub command: Vector6<f64>,
}

/// How far from its goal a free motion may end (its profile and [`MOVE_SETTLE`] spent), m.
/// The bundled programs' moves end within 0.1 mm; a stall against a part is centimetres.
const ARRIVAL_POSITION: f64 = 0.003;
/// The same for the TCP's orientation, rad (1°).
const ARRIVAL_ROTATION: f64 = std::f64::consts::PI / 180.0;

impl<P: Plant> Session<'_, P> {
    /// Hold the TCP where it is (orientation `orientation` in the world) and control the
    /// selected axes of `frame` to `wrench_ref` (ramped over 0.2 s) for `duration` seconds.
    pub fn press(
        &mut self,
        frame: &UnitQuaternion<f64>,
        orientation: &UnitQuaternion<f64>,
        switching: Switching,
        wrench_ref: &Vector6<f64>,
        duration: f64,
    ) -> Result<Vec<PressSample>, StopReason> {
        self.ctrl.reset();
        self.ctrl.set_policy(self.policy);
        let s = crate::control::switching::s_vector(&switching);
        let here = self.current_pose();
        let start = here.translation.vector;
        let f0 = self.applied_wrench(frame);
        let dt = self.plant.period();
        let ticks = self.ticks(duration);
        let mut out = Vec::with_capacity(ticks);
        for k in 1..=ticks {
            let ramp = (k as f64 * dt / 0.2).min(1.0);
            let target = Target {
                task_frame: *frame,
                // The orientation turns over the ramp too: a step would whip the wrist
                // past its velocity limit.
                pose: Isometry3::from_parts(Translation3::from(start), here.rotation.slerp(orientation, ramp)),
                velocity: Vector6::zeros(),
                acceleration: Vector6::zeros(),
                switching,
                wrench: s.component_mul(&(f0 + (wrench_ref - f0) * ramp)),
                friction: Vector6::zeros(),
            };
            let cmd = self.task_tick(&target)?;
            out.push(PressSample {
                applied: self.applied_wrench(frame),
                contact: self.plant.observer().map(|o| o.contact()).unwrap_or_default(),
                command: cmd.force_command,
            });
        }
        self.hold = self.current_pose();
        Ok(out)
    }

    /// Hold the TCP at the pose the last step left it.
    pub(super) fn hold_for(&mut self, duration: f64) -> Result<(), StopReason> {
        let ticks = self.ticks(duration);
        let target = self.motion_target(self.hold, Vector6::zeros(), Vector6::zeros());
        for _ in 0..ticks {
            self.task_tick(&target)?;
        }
        Ok(())
    }

    /// Joint-space move with a trapezoidal profile and computed-torque control.
    pub(super) fn move_joint(&mut self, target: &[f64], speed: f64, accel: f64) -> Result<StepOutcome, StopReason> {
        let n = self.ctrl.model.dof();
        let q0 = self.state().q;
        let goal = jv(target);
        let delta = goal - q0;
        let span = (0..n).map(|i| delta[i].abs()).fold(0.0, f64::max);
        let profile = Profile::new(span, speed, accel);
        let dt = self.plant.period();
        let ticks = ((profile.duration() + MOVE_SETTLE) / dt).ceil() as usize;
        // The arc's own box is supervised region too: one sample a degree of the largest
        // joint's turn (at most 1,000), as the checker samples it for E076.
        let samples = ((span / 1f64.to_radians()).ceil() as usize).clamp(1, 1000);
        let arc: Vec<_> = (0..=samples)
            .map(|i| {
                let q = q0 + delta * (i as f64 / samples as f64);
                (self.ctrl.model.tip_pose(&q.as_slice()[..n]) * self.tcp)
                    .translation
                    .vector
            })
            .collect();
        self.guard.allow_arc(arc.into_iter());
        for k in 1..=ticks {
            let (s, v, a) = profile.at(k as f64 * dt);
            let scale = if span > 0.0 { 1.0 / span } else { 0.0 };
            let (q_ref, qd_ref, qdd_ref) = (q0 + delta * (s * scale), delta * (v * scale), delta * (a * scale));
            let state = self.state();
            let frames = self.measured_frames();
            let tau = self
                .ctrl
                .joint_tick_at(&frames, &state, &q_ref, &qd_ref, &qdd_ref, JOINT_KP, JOINT_KD)?;
            self.apply(&tau, &state, None)?;
        }
        let goal_pose = self.ctrl.model.tip_pose(target) * self.tcp;
        self.arrived(&goal_pose)?;
        self.hold = self.current_pose();
        Ok(StepOutcome::Done)
    }

    /// A free motion is done only where it was sent: after its profile and settling, the
    /// TCP within [`ARRIVAL_POSITION`] and [`ARRIVAL_ROTATION`] of the goal. A move that
    /// the tool or arm ran into something on (a workpiece the script placed in its way)
    /// stalls there pressing below the force limit; without this it was reported done.
    fn arrived(&mut self, goal: &Isometry3<f64>) -> Result<(), StopReason> {
        let here = self.current_pose();
        let distance = (here.translation.vector - goal.translation.vector).norm();
        let turn = here.rotation.angle_to(&goal.rotation);
        if distance <= ARRIVAL_POSITION && turn <= ARRIVAL_ROTATION {
            return Ok(());
        }
        let force = self
            .applied_wrench(&UnitQuaternion::identity())
            .fixed_rows::<3>(0)
            .norm();
        Err(StopReason::TargetNotReached {
            distance: distance.max(turn * ROTATION_LENGTH),
            force,
        })
    }

    /// Straight-line TCP move (position interpolated, orientation slerped), turning about
    /// `sense` where the plan states it (a turn of more than 90°, `StepKind::MoveLinear`'s
    /// `turn_axis`): the way the checker walked, even where the short way from where the
    /// tool really is would be the other.
    pub(super) fn move_linear(
        &mut self,
        goal: &Isometry3<f64>,
        speed: f64,
        accel: f64,
        sense: Option<Vector3<f64>>,
    ) -> Result<StepOutcome, StopReason> {
        let start = self.hold;
        let d = goal.translation.vector - start.translation.vector;
        let turn = Turn::new(&start.rotation, &goal.rotation, sense);
        // Rotation counts as distance at 0.1 m per rad so pure re-orientations take time too.
        let length = d.norm().max(turn.angle() * ROTATION_LENGTH);
        let profile = Profile::new(length, speed, accel);
        let dt = self.plant.period();
        let ticks = ((profile.duration() + MOVE_SETTLE) / dt).ceil() as usize;
        for k in 1..=ticks {
            let (s, v, a) = profile.at(k as f64 * dt);
            let f = if length > 0.0 { s / length } else { 1.0 };
            let pose = Isometry3::from_parts(Translation3::from(start.translation.vector + d * f), turn.at(f));
            let (lin, ang) = if length > 0.0 {
                (d / length, turn.scaled_axis() / length)
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            let vel = Vector6::new(lin.x * v, lin.y * v, lin.z * v, ang.x * v, ang.y * v, ang.z * v);
            let acc = Vector6::new(lin.x * a, lin.y * a, lin.z * a, ang.x * a, ang.y * a, ang.z * a);
            let target = self.motion_target(pose, vel, acc);
            self.task_tick(&target)?;
        }
        self.arrived(goal)?;
        self.hold = *goal;
        Ok(StepOutcome::Done)
    }

    /// Guarded approach: move along `dir` until the guard holds; fail after the timeout.
    pub(super) fn contact(
        &mut self,
        frame: &Isometry3<f64>,
        dir: &Vector3<f64>,
        speed: f64,
        guard: &GuardSpec,
        timeout: Option<f64>,
        force_limit: f64,
    ) -> Result<StepOutcome, StopReason> {
        let start = self.hold;
        let dt = self.plant.period();
        let bound = approach_bound(&start.translation.vector, frame, dir, guard);
        // Without `within`, the time to cover the distance bound (plus the 0.1 s of
        // acceleration): the bound then ends the approach first.
        let limit = timeout.unwrap_or(bound / speed + 0.1 + dt);
        let mut t = 0.0;
        while t < limit {
            t += dt;
            // Accelerate over APPROACH_RAMP to the approach speed.
            let v = speed * (t / APPROACH_RAMP).min(1.0);
            let travelled = if t < APPROACH_RAMP {
                0.5 * speed * t * t / APPROACH_RAMP
            } else {
                speed * (t - 0.5 * APPROACH_RAMP)
            };
            let pose = Isometry3::from_parts(
                Translation3::from(start.translation.vector + dir * travelled),
                start.rotation,
            );
            let vel = Vector6::new(dir.x * v, dir.y * v, dir.z * v, 0.0, 0.0, 0.0);
            let target = Target {
                task_frame: frame.rotation,
                ..self.motion_target(pose, vel, Vector6::zeros())
            };
            self.task_tick(&target)?;
            let w = self.applied_wrench(&frame.rotation);
            if w.fixed_rows::<3>(0).norm() > force_limit {
                return Err(StopReason::ForceLimit {
                    limit: force_limit,
                    measured: w.fixed_rows::<3>(0).norm(),
                    axis: super::stop::dominant_axis(&w.fixed_rows::<3>(0).into()),
                });
            }
            if let Some(which) = guard_fired(guard, &w, travelled, t) {
                self.hold = self.current_pose();
                if let Some(note) = overshoot_note(guard, &w, speed) {
                    self.notes.push(note);
                }
                self.press = Some(super::teach::Press::approach(
                    frame.rotation,
                    dir,
                    &w,
                    self.policy,
                    self.gains,
                ));
                return Ok(StepOutcome::GuardFired(which));
            }
            if travelled >= bound {
                return Err(StopReason::ApproachTooFar {
                    distance: bound,
                    force: w.fixed_rows::<3>(0).norm(),
                });
            }
        }
        // In contact or not decides what the timeout means: the simulator knows, a real arm
        // goes by the sensor.
        let force = self.applied_wrench(&frame.rotation).fixed_rows::<3>(0).norm();
        let touching = self.touching();
        Err(if touching {
            StopReason::GuardTimeout { within: limit, force }
        } else {
            StopReason::NoContact { within: limit }
        })
    }
}

/// How far a guarded approach from `start` along `dir` may go, m: to its frame's surface
/// plane as declared plus [`APPROACH_OVERTRAVEL`](super::guard::APPROACH_OVERTRAVEL), or
/// further when its guard waits for a longer `distance`.
pub fn approach_bound(start: &Vector3<f64>, frame: &Isometry3<f64>, dir: &Vector3<f64>, guard: &GuardSpec) -> f64 {
    let to_plane = (frame.translation.vector - start).dot(dir).max(0.0);
    // A guard's own distance ends the approach itself: the bound lies just beyond it.
    let own = super::guard::guard_distance(guard);
    (to_plane + super::guard::APPROACH_OVERTRAVEL).max(if own > 0.0 { own + 1e-3 } else { 0.0 })
}

/// Without a simulator's observer, a guarded approach counts as touching above this
/// contact force, N (well above the tared sensor's noise).
pub(super) const CONTACT_FORCE: f64 = 1.0;

/// A `>=` or `>` force guard counts as overshot when the force at its firing tick exceeds
/// the threshold by more than this fraction of it and by more than [`OVERSHOOT_MIN`] N: the
/// landing's impact, which a guard read once per tick cannot catch earlier.
pub const OVERSHOOT_FRACTION: f64 = 0.25;
pub const OVERSHOOT_MIN: f64 = 1.0;

/// How far a force term past its `>=`/`>` threshold is overshot, N (`None`: within
/// [`OVERSHOOT_FRACTION`]); `(threshold, measured)` of the first such term.
fn overshoot(g: &GuardSpec, w: &Vector6<f64>) -> Option<(f64, f64)> {
    match g {
        GuardSpec::Any { of } | GuardSpec::All { of } => of.iter().find_map(|x| overshoot(x, w)),
        GuardSpec::Force {
            axis,
            cmp: Comparison::Ge | Comparison::Gt,
            value,
        } => {
            let f = axis.map_or_else(|| w.fixed_rows::<3>(0).norm(), |a| w[a]);
            let excess = f - value;
            (*value > 0.0 && excess > OVERSHOOT_FRACTION * value && excess > OVERSHOOT_MIN).then_some((*value, f))
        }
        _ => None,
    }
}

/// The note a summary gives under a `contact` whose force guard overshot.
fn overshoot_note(g: &GuardSpec, w: &Vector6<f64>, speed: f64) -> Option<String> {
    let (value, f) = overshoot(g, w)?;
    Some(format!(
        "the guard's {value:.1} N was overshot: the force was {f:.2} N at the tick it fired ({:.0} % over); at {:.1} mm/s the landing's impact outruns a guard read once per tick — approach slower for a softer landing",
        100.0 * (f - value) / value,
        speed * 1e3
    ))
}

/// Which guard fired, if any. Forces are those applied by the tool, in the frame.
pub(super) fn guard_fired(g: &GuardSpec, w: &Vector6<f64>, distance: f64, time: f64) -> Option<String> {
    match g {
        GuardSpec::Any { of } => of.iter().find_map(|x| guard_fired(x, w, distance, time)),
        GuardSpec::All { of } => {
            let fired: Option<Vec<String>> = of.iter().map(|x| guard_fired(x, w, distance, time)).collect();
            fired.map(|v| v.join(" and "))
        }
        GuardSpec::Force { axis, cmp, value } => {
            let f = axis.map_or_else(|| w.fixed_rows::<3>(0).norm(), |a| w[a]);
            cmp.holds(f, *value).then(|| {
                let over = overshoot(g, w).map_or(String::new(), |(v, f)| format!(", overshot by {:.2} N", f - v));
                format!(
                    "force {}{} {:.1} N ({f:.2} N{over})",
                    axis.map_or(String::new(), |a| ["x ", "y ", "z "][a].to_string()),
                    cmp.symbol(),
                    value
                )
            })
        }
        GuardSpec::Moment { axis, cmp, value } => {
            let m = axis.map_or_else(|| w.fixed_rows::<3>(3).norm(), |a| w[3 + a]);
            cmp.holds(m, *value)
                .then(|| format!("moment {} {:.2} Nm", cmp.symbol(), value))
        }
        GuardSpec::Distance { cmp, value } => cmp
            .holds(distance, *value)
            .then(|| format!("distance {} {:.1} mm", cmp.symbol(), value * 1e3)),
        GuardSpec::Time { cmp, value } => cmp
            .holds(time, *value)
            .then(|| format!("time {} {:.2} s", cmp.symbol(), value)),
    }
}

/// A free motion's turn from `start` to `goal`: the short way (nalgebra's slerp), or the
/// long way round where the plan's sense (the axis the checker turned about) points
/// against the short way's axis, as it can only near a 180° turn.
struct Turn {
    start: UnitQuaternion<f64>,
    goal: UnitQuaternion<f64>,
    short: UnitQuaternion<f64>,
    /// The long way's axis and angle (2π minus the short way's), when it is the way.
    long: Option<(nalgebra::Unit<Vector3<f64>>, f64)>,
}

impl Turn {
    fn new(start: &UnitQuaternion<f64>, goal: &UnitQuaternion<f64>, sense: Option<Vector3<f64>>) -> Turn {
        let short = goal * start.inverse();
        let long = match (sense, short.axis()) {
            (Some(sense), Some(axis)) if sense.dot(&axis) < 0.0 => Some((-axis, std::f64::consts::TAU - short.angle())),
            _ => None,
        };
        Turn {
            start: *start,
            goal: *goal,
            short,
            long,
        }
    }

    fn angle(&self) -> f64 {
        self.long.map_or_else(|| self.short.angle(), |(_, angle)| angle)
    }

    /// The rotation vector of the whole turn (axis × angle), world.
    fn scaled_axis(&self) -> Vector3<f64> {
        self.long
            .map_or_else(|| self.short.scaled_axis(), |(axis, angle)| axis.into_inner() * angle)
    }

    /// The orientation a fraction `f` of the way.
    fn at(&self, f: f64) -> UnitQuaternion<f64> {
        match self.long {
            None => self.start.slerp(&self.goal, f),
            Some(_) if f >= 1.0 => self.goal,
            Some((axis, angle)) => UnitQuaternion::from_axis_angle(&axis, f * angle) * self.start,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Near 180° the short way depends on rounding (or on where the tool really stopped):
    /// the plan's sense decides, and far from 180° it changes nothing.
    #[test]
    fn a_turn_goes_the_way_the_plan_walked() {
        let start = UnitQuaternion::identity();
        let z = Vector3::z();
        // Just over 180° about +z: the short way is 179.99° about −z.
        let goal = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI + 1e-4);
        let short = Turn::new(&start, &goal, None);
        assert!(short.scaled_axis().dot(&z) < 0.0);
        let planned = Turn::new(&start, &goal, Some(z));
        assert!((planned.angle() - (PI + 1e-4)).abs() < 1e-9, "{}", planned.angle());
        assert!(planned.scaled_axis().dot(&z) > 0.0);
        // Halfway is a quarter turn about +z, and the end is the goal.
        let half = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5 * (PI + 1e-4));
        assert!(planned.at(0.5).angle_to(&half) < 1e-12);
        assert!(short.at(0.5).angle_to(&half) > 3.0);
        assert!(planned.at(1.0).angle_to(&goal) < 1e-12);
        assert!(planned.at(1.0 - 1e-9).angle_to(&goal) < 1e-8);
        // A sense that agrees with the short way is the short way, bit for bit.
        let agreeing = Turn::new(&start, &goal, Some(-z));
        for f in [0.0, 0.3, 0.5, 1.0] {
            assert_eq!(agreeing.at(f), short.at(f));
        }
        assert_eq!(agreeing.scaled_axis(), short.scaled_axis());
        // No turn at all: no axis, the short way.
        let none = Turn::new(&start, &start, Some(z));
        assert_eq!(none.angle(), 0.0);
    }
}
