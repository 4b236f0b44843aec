//! What the teaching REPL (`src/repl`) needs of a session: to put it down between two
//! commands and pick it up again on the same plant, and to read the arm as a teach pendant
//! shows it. A session borrows its plan, and each statement typed at the prompt compiles
//! a new plan (the session's script so far plus that statement), so the plant and the
//! runtime's own state are carried from one session to the next in [`Held`].

use super::{Session, StepReport, Stop, StopReason};
use crate::plan::{Gains, Limits, Plan, Policy, SourceRef};
use crate::plant::Plant;
use nalgebra::{Isometry3, UnitQuaternion, Vector6};
use std::time::{Duration, Instant};

/// The runtime's state between two commands: everything a [`Session`] keeps from one step
/// to the next except the plant (the controller is reset at every step anyway).
#[derive(Clone, Debug)]
pub struct Held {
    tare: Vector6<f64>,
    policy: Policy,
    gains: Gains,
    hold: Isometry3<f64>,
    saturated_ticks: usize,
    reports: Vec<StepReport>,
    step_index: usize,
    press: Option<Press>,
    /// The tool was left touching a part (the next hybrid step watches for a lost contact
    /// from its first tick).
    pressed: bool,
}

/// What a step that ended pressing leaves the tool doing, for a hold between steps to go
/// on doing it: the force (or moment) on the same axes of the same task frame, with the
/// step's policy and gains, the other axes held in position. Without it a hold after a
/// `contact` is a pure position hold, and the 8 N the approach reached relaxes (to 4.5 N
/// on the whiteboard) before the next step starts: stepping in the REPL then measures
/// something else than `tactus run` does.
#[derive(Clone, Copy, Debug)]
pub struct Press {
    pub task_frame: UnitQuaternion<f64>,
    pub switching: crate::plan::Switching,
    /// The wrench reference, task frame, zero on the position-controlled axes.
    pub wrench: Vector6<f64>,
    pub policy: Policy,
    pub gains: Gains,
}

impl Press {
    /// After a guarded approach along `direction` (world) in a frame with axes `frame`
    /// that stopped with the tool applying `applied` (task frame): that force along the
    /// frame axis nearest the approach.
    pub fn approach(
        frame: UnitQuaternion<f64>,
        direction: &nalgebra::Vector3<f64>,
        applied: &Vector6<f64>,
        policy: Policy,
        gains: Gains,
    ) -> Press {
        let local = frame.inverse() * direction;
        let axis = (0..3)
            .max_by(|&a, &b| local[a].abs().total_cmp(&local[b].abs()))
            .unwrap_or(2);
        let mut force = [false; 3];
        force[axis] = true;
        let mut wrench = Vector6::zeros();
        wrench[axis] = applied[axis];
        Press {
            task_frame: frame,
            switching: crate::plan::Switching::from_selected(force, [false; 3]),
            wrench,
            policy,
            gains,
        }
    }

    /// The contact counts as lost while the force on the pressed axes is below this
    /// fraction of what the hold keeps.
    const LOST_FRACTION: f64 = 0.1;
}

impl Held {
    /// Every step executed so far, in order.
    pub fn reports(&self) -> &[StepReport] {
        &self.reports
    }
    /// Ticks on which the effort limits clipped the torque.
    pub fn saturated_ticks(&self) -> usize {
        self.saturated_ticks
    }
    /// The reports, moved out: the REPL's `undo` keeps one list per arm and a count per
    /// snapshot (src/repl/session/history.rs), not a copy of the list per command.
    pub fn take_reports(&mut self) -> Vec<StepReport> {
        std::mem::take(&mut self.reports)
    }
    /// Put back reports taken by [`Self::take_reports`].
    pub fn set_reports(&mut self, reports: Vec<StepReport>) {
        self.reports = reports;
    }
}

/// How long [`Session::come_to_rest`] holds the arm, s.
const REST: f64 = 0.3;

/// Behind the wall clock by more than this (the process was suspended, the machine is
/// overloaded), the idle hold gives up the lost time instead of ticking flat out to catch up.
const IDLE_CATCH_UP: Duration = Duration::from_millis(50);

impl<'a, P: Plant> Session<'a, P> {
    /// Put the session down: its plant and what the next session on it must carry on with.
    pub fn suspend(self) -> (P, Held) {
        let held = Held {
            tare: self.tare,
            policy: self.policy,
            gains: self.gains,
            hold: self.hold,
            saturated_ticks: self.saturated_ticks,
            reports: self.reports,
            step_index: self.step_index,
            press: self.press,
            pressed: self.pressed,
        };
        (self.plant, held)
    }

    /// A session on `plant` that goes on where `held` was put down (`plan` may be a longer
    /// plan than the one that ran before: its first steps are the ones already run).
    pub fn resume(plan: &'a Plan, plant: P, held: Held, options: super::RunOptions) -> Self {
        let mut s = Session::new(plan, plant, options);
        s.tare = held.tare;
        s.policy = held.policy;
        s.gains = held.gains;
        s.hold = held.hold;
        s.saturated_ticks = held.saturated_ticks;
        s.reports = held.reports;
        s.step_index = held.step_index;
        s.press = held.press;
        s.pressed = held.pressed;
        s
    }

    /// After a protective stop: hold the TCP where it is now, with the gains of the motion
    /// steps, until the arm has come to rest. The next command starts from here.
    pub fn come_to_rest(&mut self) -> Result<(), super::StopReason> {
        self.ctrl.reset();
        self.ctrl.gains = self.gains;
        self.ctrl.set_policy(super::FREE_MOTION_POLICY);
        self.hold = self.current_pose();
        self.hold_for(REST)
    }

    /// The TCP's pose, world frame (from the joint readings and the model).
    pub fn tcp_pose(&self) -> Isometry3<f64> {
        self.current_pose()
    }

    /// The wrench the tool applies to what it touches, in a frame with axes `frame` (force
    /// in N, then moment about the TCP in N·m): the sensor with weight and tare removed.
    pub fn applied_wrench_in(&self, frame: &UnitQuaternion<f64>) -> Vector6<f64> {
        self.applied_wrench(frame)
    }

    /// Hold the TCP at the pose the last step left it, as `wait` does — pressing on with the
    /// force the last step ended with when it ended pressing ([`Press`]) — one tick per plant
    /// period of wall-clock time (absolute deadlines, so the pace does not drift), until
    /// `done` says so: the arm kept alive while the REPL waits for a line. A pressing hold
    /// whose surface goes away stops with "contact lost". The always-on
    /// contact force and moment limits apply (no step has its own here), every other
    /// always-on limit too except the run's time bound; a stop is reported against `after`,
    /// the step the arm holds after.
    pub fn hold_until(&mut self, done: &dyn Fn() -> bool, after: SourceRef, command: &'static str) -> Result<(), Stop> {
        // Waiting for a person is not a run: the time bound ([`super::time_bound`]) is for
        // commands, so a prompt may wait as long as it likes.
        self.guard.max_time = f64::INFINITY;
        self.ctrl.reset();
        let press = self.press;
        let target = match press {
            Some(p) => {
                self.ctrl.gains = p.gains;
                self.ctrl.set_policy(p.policy);
                crate::control::Target {
                    task_frame: p.task_frame,
                    switching: p.switching,
                    wrench: p.wrench,
                    ..self.motion_target(self.hold, Vector6::zeros(), Vector6::zeros())
                }
            }
            None => {
                self.ctrl.gains = self.gains;
                self.ctrl.set_policy(super::FREE_MOTION_POLICY);
                self.motion_target(self.hold, Vector6::zeros(), Vector6::zeros())
            }
        };
        let mut lost_for = 0.0;
        let period = Duration::from_secs_f64(self.plant.period());
        let mut start = Instant::now();
        let mut ticks: u32 = 0;
        while !done() {
            let watched = self
                .task_tick(&target)
                .and_then(|_| self.idle_limits())
                .and_then(|()| match &press {
                    Some(p) => self.press_kept(p, &mut lost_for),
                    None => Ok(()),
                });
            if let Err(reason) = watched {
                return Err(Stop {
                    reason,
                    time: self.plant.time(),
                    command,
                    source: after,
                    arm: Box::new(super::stop::ArmAtStop {
                        policy: None,
                        q: self.state().q.as_slice()[..self.ctrl.model.dof()].to_vec(),
                        tcp: self.current_pose().translation.vector.into(),
                    }),
                });
            }
            ticks = ticks.saturating_add(1);
            let deadline = start + period * ticks;
            let now = Instant::now();
            if now > deadline + IDLE_CATCH_UP {
                start = now - period * ticks;
            } else if deadline > now {
                std::thread::sleep(deadline - now);
            }
        }
        Ok(())
    }

    /// The session ends (SIGTERM to the REPL): decelerate and brake the arm where it is,
    /// and tell the recorders why, against `after` (what the arm held after).
    pub fn shut_down(&mut self, after: SourceRef, command: &'static str) {
        self.brake();
        let stop = Stop {
            reason: StopReason::Interrupted,
            time: self.plant.time(),
            command,
            source: after,
            arm: Box::new(super::stop::ArmAtStop {
                policy: None,
                q: self.state().q.as_slice()[..self.ctrl.model.dof()].to_vec(),
                tcp: self.current_pose().translation.vector.into(),
            }),
        };
        self.event(super::RunEvent::Stopped(stop));
    }

    /// A pressing hold whose force has fallen below [`Press::LOST_FRACTION`] of its
    /// reference for the contact-loss debounce has lost its surface.
    fn press_kept(&self, press: &Press, lost_for: &mut f64) -> Result<(), StopReason> {
        let applied = self.applied_wrench(&press.task_frame);
        let (kept, wanted) = (0..3)
            .filter(|&i| press.switching.s_f[i] == 1)
            .fold((0.0, 0.0), |(k, w), i| {
                (k + applied[i] * press.wrench[i].signum(), w + press.wrench[i].abs())
            });
        if wanted > 0.0 && kept < Press::LOST_FRACTION * wanted {
            *lost_for += self.plant.period();
        } else {
            *lost_for = 0.0;
        }
        if *lost_for > super::LOSS_DEBOUNCE {
            return Err(StopReason::ContactLost);
        }
        Ok(())
    }

    /// The default limits on the applied force and moment (world axes).
    fn idle_limits(&self) -> Result<(), StopReason> {
        let limits = Limits::default();
        let w = self.applied_wrench(&UnitQuaternion::identity());
        let (f, m): (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) =
            (w.fixed_rows::<3>(0).into(), w.fixed_rows::<3>(3).into());
        if f.norm() > limits.force {
            return Err(StopReason::ForceLimit {
                limit: limits.force,
                measured: f.norm(),
                axis: super::stop::dominant_axis(&f),
            });
        }
        if m.norm() > limits.moment {
            return Err(StopReason::MomentLimit {
                limit: limits.moment,
                measured: m.norm(),
                axis: super::stop::dominant_axis(&m),
            });
        }
        Ok(())
    }
}
