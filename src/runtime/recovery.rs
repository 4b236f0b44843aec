//! `on contact_lost retry N`: getting a lost contact back. When a hybrid step's tool has
//! been off the surface for the debounce time, one *re-approach* is made: the path waits,
//! the tool backs off along the contact normal to [`BACKOFF`] above where it last touched
//! (undoing whatever the force loop drove it into the void), then approaches along the
//! normal at the last `contact` step's speed under that step's force guard, for at most
//! [`BACKOFF`] + [`REAPPROACH_DEPTH`]. If the guard holds, the step resumes its path there
//! with the force ramp and the settle time, as at its start. If no surface is found within
//! the bound (a gap, a part much lower than declared) the attempt failed; the next one is
//! made one tool footprint further along the path (a seam is crossed, a hole is not
//! grooved). At most N attempts per step; then the typed stop `contact_lost_too_often`.
//! Every attempt is in the step's report (summary text and JSON) and in the log
//! (`/events`, a warning line per attempt). docs/method.md §12 states the rule.

use super::motion::guard_fired;
use super::{RunEvent, Session, StopReason};
use crate::control::Target;
use crate::plan::{Comparison, GuardSpec, ShapeSpec, DEFAULT_LINEAR_ACCEL, DEFAULT_RETREAT_SPEED};
use crate::plant::Plant;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3, Vector6};

/// How far above the last contact the tool backs off before it re-approaches, m.
pub const BACKOFF: f64 = 0.010;
/// How much higher than the back-off height the tool moves sideways to the next attempt's
/// point, m.
pub const SIDESTEP_LIFT: f64 = 0.02;
/// How far beyond the height of the last contact a re-approach may go, m: a part up to
/// this much lower than where the tool last touched is found again.
pub const REAPPROACH_DEPTH: f64 = 0.010;
/// Approach speed without a `contact` step before the hybrid step, m/s.
pub const DEFAULT_REAPPROACH_SPEED: f64 = 0.01;
/// Without a force term in the `contact` step's guard, the re-approach holds when the
/// normal force reaches this fraction of the step's target.
pub const DEFAULT_GUARD_FRACTION: f64 = 0.5;
/// Speed of the back-off and of the move to the next attempt's point, m/s.
const RECOVERY_SPEED: f64 = DEFAULT_RETREAT_SPEED;

/// How the last `contact` step approached: the re-approach repeats it.
#[derive(Clone, Debug, PartialEq)]
pub struct Approach {
    /// m/s.
    pub speed: f64,
    pub guard: GuardSpec,
}

/// One re-approach, as the run summary and the log report it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Recovery {
    /// 1 for the step's first re-approach.
    pub attempt: u64,
    /// The `N` of `retry N`.
    pub of: u64,
    /// Run time when the contact counted as lost (or the previous attempt failed), s.
    pub lost_at: f64,
    /// Distance along the step's path where the re-approach was made, m (where the path
    /// resumes).
    pub path_at: f64,
    /// How far the tool backed off along the normal, m (away from the surface).
    pub backed_off: f64,
    /// How far the re-approach went along the normal, m.
    pub approached: f64,
    /// The guard that held (the contact is back), or `None`: no surface within the bound.
    pub regained: Option<String>,
    /// Run time the attempt ended, s.
    pub ended_at: f64,
}

impl Recovery {
    /// `re-approach 1 of 2 at t = 3.412 s, 0.153 m along the path: backed off 12.3 mm,
    /// approached 9.8 mm, contact regained (force z >= 8.0 N (8.12 N))`.
    pub fn text(&self) -> String {
        let how = match &self.regained {
            Some(g) => format!("contact regained ({g}), path resumed"),
            None => format!("no surface within {:.1} mm", (BACKOFF + REAPPROACH_DEPTH) * 1e3),
        };
        format!(
            "re-approach {} of {} at t = {:.3} s, {:.3} m along the path: backed off {:.1} mm, approached {:.1} mm, {how}",
            self.attempt,
            self.of,
            self.lost_at,
            self.path_at,
            self.backed_off * 1e3,
            self.approached * 1e3
        )
    }
}

/// Where and how one re-approach is made: all in the world but `frame`, the step's task
/// frame the guard's forces are read in.
pub(super) struct Reapproach {
    pub frame: UnitQuaternion<f64>,
    /// Unit contact normal, pointing into the surface (the direction the tool presses).
    pub normal: Vector3<f64>,
    /// The path point to re-approach at (only its position off the normal matters).
    pub point: Vector3<f64>,
    /// Where the TCP last touched (or where the step started): the surface's height.
    pub touched: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
    /// Index of the force axis along the normal (task frame), if there is one.
    pub axis: Option<usize>,
    /// The step's normal force target, N (for the default guard).
    pub target: f64,
    pub attempt: u64,
    pub of: u64,
    pub path_at: f64,
}

impl<P: Plant> Session<'_, P> {
    /// One re-approach: back off, go to the point, approach under the guard. `Ok` with the
    /// attempt's record whether or not the contact is back (see [`Recovery::regained`]); a
    /// protective stop during it is an `Err`. The event is shown to the recorder.
    pub(super) fn reapproach(&mut self, r: &Reapproach) -> Result<Recovery, StopReason> {
        let lost_at = self.plant.time();
        let n = r.normal;
        let here = self.current_pose().translation.vector;
        // 1. Back off along the normal to BACKOFF above the last contact's height.
        let height = n.dot(&r.touched) - BACKOFF;
        let lifted = here + n * (height - n.dot(&here));
        self.recovery_move(lifted, r.orientation)?;
        // 2. Over to the attempt's point, lifted by SIDESTEP_LIFT (nothing moves sideways
        //    low over an edge), then down to the back-off height.
        let over = r.point + n * (height - n.dot(&r.point));
        if (over - lifted).norm() > 1e-4 {
            self.recovery_move(lifted - n * SIDESTEP_LIFT, r.orientation)?;
            self.recovery_move(over - n * SIDESTEP_LIFT, r.orientation)?;
            self.recovery_move(over, r.orientation)?;
        }
        // 3. Approach along the normal under the guard, bounded.
        let guard = self.reapproach_guard(r);
        let speed = self.approach.as_ref().map_or(DEFAULT_REAPPROACH_SPEED, |a| a.speed);
        let (approached, regained) = self.guarded_descent(&r.frame, &n, speed, &guard, BACKOFF + REAPPROACH_DEPTH)?;
        let record = Recovery {
            attempt: r.attempt,
            of: r.of,
            lost_at,
            path_at: r.path_at,
            backed_off: n.dot(&(here - lifted)),
            approached,
            regained,
            ended_at: self.plant.time(),
        };
        self.event(RunEvent::Recovery {
            step: self.step_index.saturating_sub(1),
            recovery: record.clone(),
        });
        self.recoveries.push(record.clone());
        Ok(record)
    }

    /// A position-controlled straight move of the TCP to `to` (orientation `rotation`).
    fn recovery_move(&mut self, to: Vector3<f64>, rotation: UnitQuaternion<f64>) -> Result<(), StopReason> {
        self.hold = self.current_pose();
        let goal = Isometry3::from_parts(Translation3::from(to), rotation);
        self.move_linear(&goal, RECOVERY_SPEED, DEFAULT_LINEAR_ACCEL, None)
            .map(|_| ())
    }

    /// The `contact` step's guard without its distance and time terms (they measured that
    /// approach, not this one); without a force or moment term, the normal force at
    /// [`DEFAULT_GUARD_FRACTION`] of the step's target.
    fn reapproach_guard(&self, r: &Reapproach) -> GuardSpec {
        self.approach
            .as_ref()
            .and_then(|a| force_terms(&a.guard))
            .unwrap_or(GuardSpec::Force {
                axis: r.axis,
                cmp: Comparison::Ge,
                value: DEFAULT_GUARD_FRACTION * r.target,
            })
    }

    /// Move along `dir` at `speed` (accelerating over 0.1 s, as `contact` does) until the
    /// guard holds or `bound` m are covered: how far it went, and the guard's text.
    fn guarded_descent(
        &mut self,
        frame: &UnitQuaternion<f64>,
        dir: &Vector3<f64>,
        speed: f64,
        guard: &GuardSpec,
        bound: f64,
    ) -> Result<(f64, Option<String>), StopReason> {
        let start = self.hold;
        let dt = self.plant.period();
        let mut t = 0.0;
        loop {
            t += dt;
            let v = speed * (t / 0.1).min(1.0);
            let travelled = (if t < 0.1 {
                0.5 * speed * t * t / 0.1
            } else {
                speed * (t - 0.05)
            })
            .min(bound);
            let pose = Isometry3::from_parts(
                Translation3::from(start.translation.vector + dir * travelled),
                start.rotation,
            );
            let vel = if travelled < bound { *dir * v } else { Vector3::zeros() };
            let target = Target {
                task_frame: *frame,
                ..self.motion_target(pose, Vector6::new(vel.x, vel.y, vel.z, 0.0, 0.0, 0.0), Vector6::zeros())
            };
            self.task_tick(&target)?;
            let w = self.applied_wrench(frame);
            if let Some(which) = guard_fired(guard, &w, travelled, t) {
                self.hold = self.current_pose();
                return Ok((travelled, Some(which)));
            }
            if travelled >= bound {
                self.hold = pose;
                return Ok((travelled, None));
            }
        }
    }
}

/// A guard's force and moment terms (`None` when it has none).
fn force_terms(g: &GuardSpec) -> Option<GuardSpec> {
    match g {
        GuardSpec::Force { .. } | GuardSpec::Moment { .. } => Some(g.clone()),
        GuardSpec::Distance { .. } | GuardSpec::Time { .. } => None,
        GuardSpec::Any { of } | GuardSpec::All { of } => {
            let kept: Vec<GuardSpec> = of.iter().filter_map(force_terms).collect();
            match (kept.len(), g) {
                (0, _) => None,
                (1, _) => kept.into_iter().next(),
                (_, GuardSpec::Any { .. }) => Some(GuardSpec::Any { of: kept }),
                _ => Some(GuardSpec::All { of: kept }),
            }
        }
    }
}

/// How far the next attempt moves along the path after one found no surface: the tool's
/// extent across its axis (a box's larger side, a disc's or a ball's diameter), m.
pub fn footprint(shape: &ShapeSpec) -> f64 {
    match shape {
        ShapeSpec::Box { size } => size[0].max(size[1]),
        ShapeSpec::Cylinder { radius, .. } | ShapeSpec::Sphere { radius } => 2.0 * radius,
        // The grammar has no mesh tool: its bounding box's larger side if one ever came.
        ShapeSpec::Mesh(m) => (m.bounds[1][0] - m.bounds[0][0]).max(m.bounds[1][1] - m.bounds[0][1]),
    }
}

/// An upper estimate of one attempt's time, s (for the run's time bound): backing off from
/// up to [`MAX_PLUNGE`] below the surface, a footprint sideways, the bounded approach,
/// then the ramp and settle again.
pub fn attempt_time(ramp: f64, settle: f64, approach_speed: f64, footprint: f64) -> f64 {
    let lift = (MAX_PLUNGE + BACKOFF) / RECOVERY_SPEED + RECOVERY_SPEED / DEFAULT_LINEAR_ACCEL + super::MOVE_SETTLE;
    let across = (footprint + 2.0 * SIDESTEP_LIFT) / RECOVERY_SPEED
        + 3.0 * (RECOVERY_SPEED / DEFAULT_LINEAR_ACCEL + super::MOVE_SETTLE);
    let approach = (BACKOFF + REAPPROACH_DEPTH) / approach_speed.max(1e-3) + 0.1;
    lift + across + approach + ramp + settle
}

/// The depth a lost tool may have been driven into the void when the loss is noticed, m
/// (for the time estimate only; a deeper plunge just takes longer to back off).
const MAX_PLUNGE: f64 = 0.05;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reapproach_keeps_only_the_force_terms_of_the_contact_guard() {
        let force = GuardSpec::Force {
            axis: Some(2),
            cmp: Comparison::Ge,
            value: 8.0,
        };
        let distance = GuardSpec::Distance {
            cmp: Comparison::Ge,
            value: 0.04,
        };
        let any = GuardSpec::Any {
            of: vec![force.clone(), distance.clone()],
        };
        assert_eq!(force_terms(&any), Some(force.clone()));
        assert_eq!(force_terms(&distance), None);
        let all = GuardSpec::All {
            of: vec![force.clone(), force.clone(), distance],
        };
        assert_eq!(
            force_terms(&all),
            Some(GuardSpec::All {
                of: vec![force.clone(), force]
            })
        );
    }
}
