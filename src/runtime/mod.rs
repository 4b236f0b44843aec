//! Stage: executes a plan against any [`Plant`]. The only place that wires the controller
//! to an arm: the controller is driven through the plant's joint state, wrench and torque
//! command alone; a simulator's ground truth ([`crate::plant::Observer`]) is read only for
//! the run's metrics. Nothing here reads a file: the plan carries the robot model.

mod guard;
mod hybrid;
mod loss;
mod motion;
pub mod record;
pub mod recovery;
pub mod stats;
pub mod stop;
pub mod summary;
pub mod teach;
#[cfg(test)]
mod tests;

use crate::control::{ArmState, Command, Controller, Target};
use crate::plan::{from_pose, Gains, Plan, Policy, Step, StepKind, Switching};
use crate::plant::Plant;
use crate::robot::dynamics::{JointVector, GRAVITY};
use crate::robot::RobotModel;
use crate::sim::{SimConfig, SimError, World};
pub use guard::{
    effective_force_limit, estimate_duration, step_force_limit, time_bound, SensorFault, DEFAULT_FORCE_LIMIT,
};
pub use motion::{approach_bound, PressSample};

/// The law of every free motion (`move`, `move linear`, `retreat`, a `contact`'s approach,
/// `wait`, the rest after a stop), whatever the policy: case 1 with every axis under
/// position control, Khatib's operational-space law (docs/method.md, "Baselines"). A
/// policy is a law for contact (`--policy` is documented as "the control law for every
/// hybrid step"), so comparing policies compares contact, not free motion. Run across a
/// whole free move, a frozen-gain law (Raibert & Craig) keeps the gains of the move's first
/// tick while the arm's configuration changes under them: with the 0.4 kg file of
/// `programs/deburr_edge.tact` its wrist went unstable and `joint6` saturated for 0.25 s in
/// the first `move linear`, before any contact (a tester's finding).
pub const FREE_MOTION_POLICY: Policy = Policy::Case1;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3, Vector6};
pub use record::{Fanout, Recorder, RunEvent, StepSample, TickRecord};
pub use recovery::Recovery;
use std::sync::atomic::{AtomicBool, Ordering};
pub use stop::{Stop, StopReason};
pub use summary::{HybridMetrics, RunSummary, StepOutcome, StepReport};

/// The tool as a payload of the tip link: mass, centre of mass and inertia about it.
pub fn tool_payload(plan: &Plan) -> (f64, Vector3<f64>, Matrix3<f64>) {
    plan.tool.payload()
}

#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Overrides every policy of the script (`tactus run --policy`).
    pub policy: Option<Policy>,
    /// Overrides the cruise speed of every hybrid step, m/s (`tactus run --speed`).
    pub speed: Option<f64>,
    /// The simulated plant's settings (used by [`run`] and [`Session::simulated`]).
    pub sim: SimConfig,
    /// How far the controller's dynamic model is from the arm it drives.
    pub model_error: ModelError,
    /// The bound on simulated time, s (`tactus run --max-time`); `None`: estimated from
    /// the plan ([`time_bound`]).
    pub max_time: Option<f64>,
}

/// The controller's model error, as fractions (0.05 = 5 %): a real controller never has
/// the arm's exact masses. Link `i`'s mass and inertia are scaled by `1 + (−1)ⁱ link_mass`
/// (alternating, so the error is not a mere scale of gravity), the tool's by
/// `1 + tool_mass`; the sensor's weight compensation uses the same wrong tool mass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModelError {
    pub link_mass: f64,
    pub tool_mass: f64,
}

impl ModelError {
    /// The benchmark's default: links ±5 %, tool +5 %.
    pub const REALISTIC: ModelError = ModelError {
        link_mass: 0.05,
        tool_mass: 0.05,
    };

    fn apply(&self, model: &mut RobotModel) {
        for (i, j) in model.joints.iter_mut().enumerate() {
            let scale = 1.0 + if i % 2 == 0 { self.link_mass } else { -self.link_mass };
            j.body.mass *= scale;
            j.body.inertia *= scale;
        }
    }
}

/// Joint-space gains of `move` (computed torque): ω = 20 rad/s, critically damped.
const JOINT_KP: f64 = 400.0;
const JOINT_KD: f64 = 40.0;
/// Time a move holds its end point before the next step, s.
const MOVE_SETTLE: f64 = 0.2;
/// Contact lost for longer than this counts as a loss event, s.
const LOSS_DEBOUNCE: f64 = 0.05;
/// After a protective stop the arm is decelerated in joint space for at most this long,
/// then its brakes hold it (a category-1 stop), s.
const BRAKE_TIME: f64 = 0.3;
/// Joint speed below which the arm counts as at rest, rad/s.
const REST_SPEED: f64 = 1e-3;

/// Run a plan on the simulated arm from its start.
pub fn run(plan: &Plan, options: RunOptions) -> Result<RunSummary, SimError> {
    Ok(Session::simulated(plan, options)?.run())
}

/// A plan being executed on a plant, one step at a time.
pub struct Session<'a, P: Plant> {
    plan: &'a Plan,
    plant: P,
    ctrl: Controller,
    tcp: Isometry3<f64>,
    options: RunOptions,
    /// Sensor offset removed by `zero sensor` (tool frame).
    tare: Vector6<f64>,
    /// The last `set policy` (for [`Session::press`]); hybrid steps carry their own.
    policy: Policy,
    /// The defaults with every `set gains` so far: what the motion steps run with. Hybrid
    /// steps carry their own.
    gains: Gains,
    /// Where the TCP should be held between steps (world).
    hold: Isometry3<f64>,
    saturated_ticks: usize,
    reports: Vec<StepReport>,
    /// Tool mass and centre of mass (tip-link frame), for the sensor's weight compensation.
    payload: (f64, Vector3<f64>),
    /// Who watches the run (log, live view), if anyone, and whether it wants every tick
    /// ([`Recorder::needs_ticks`]; events and samples it always gets).
    recorder: Option<&'a mut dyn Recorder>,
    record_ticks: bool,
    /// Set by a signal handler: stop at the next tick.
    interrupt: Option<&'a AtomicBool>,
    /// Steps started so far.
    step_index: usize,
    /// The always-on protective limits.
    guard: guard::Guard,
    /// The sensor offset at the last `zero sensor` (for the drift check).
    last_tare: Option<Vector6<f64>>,
    /// Axes of the task frame of the last tick (the world for a joint move): the frame the
    /// recorded wrench is in, kept through the braking after a stop.
    task_frame: UnitQuaternion<f64>,
    /// What the running hybrid step measures its samples against (`None` outside one), so
    /// that the braking after a stop is sampled like the step's own ticks.
    watch: Option<hybrid::Watch>,
    /// The last `contact` step's approach: how `on contact_lost retry` re-approaches.
    approach: Option<recovery::Approach>,
    /// The running step's re-approaches and notes, moved into its report when it ends.
    recoveries: Vec<Recovery>,
    notes: Vec<String>,
    /// The last `contact` or hybrid step left the tool touching a part, and no motion took
    /// it away since: the next hybrid step watches for contact loss from its first tick
    /// ([`loss`]).
    pressed: bool,
    /// The force that step left the tool pressing with, N (its force target's norm, or the
    /// least force its guard needs to hold, as the checker counts it: `left_pressing`): how
    /// far the next hybrid step may ramp down from (0: not pressing, or not known).
    left: f64,
    /// The force the last step left the tool pressing with, if it ended pressing: what a
    /// hold between steps keeps ([`teach::Press`]).
    press: Option<teach::Press>,
    /// The controller model's frames and the TCP pose at the joint angles they were computed
    /// at: between two plant steps a tick asks for the pose up to six times (reference,
    /// measurement, supervision) and the controller for the frames once.
    kinematics: std::cell::RefCell<Option<AtAngles>>,
}

/// Forward kinematics of the controller's model at one set of measured joint angles.
struct AtAngles {
    q: JointVector,
    frames: crate::robot::dynamics::Frames,
    /// The TCP, world.
    pose: Isometry3<f64>,
}

impl<'a> Session<'a, World> {
    /// A session on the simulated arm, built from the plan's scene, starting at
    /// [`initial_q`].
    pub fn simulated(plan: &'a Plan, options: RunOptions) -> Result<Self, SimError> {
        let q0 = initial_q(plan, &plan.robot.model);
        let world = World::new(plan, &q0, options.sim)?;
        Ok(Session::new(plan, world, options))
    }
}

impl<'a, P: Plant> Session<'a, P> {
    /// A session on `plant`, which must be the arm the plan's robot model describes (same
    /// joints, armature and damping), already at rest where the plan starts.
    pub fn new(plan: &'a Plan, plant: P, options: RunOptions) -> Self {
        let model = &plan.robot.model;
        let mut ctrl_model = model.clone();
        options.model_error.apply(&mut ctrl_model);
        let (m, c, i) = tool_payload(plan);
        let tool_scale = 1.0 + options.model_error.tool_mass;
        let m = m * tool_scale;
        ctrl_model.attach_payload(m, c, i * tool_scale);
        let tcp = from_pose(&plan.tool.tcp);
        let armature: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
        let damping: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
        let mut ctrl = Controller::new(ctrl_model, tcp, &armature, &damping);
        // Nobody reads the exact condition number unless the run is recorded (record_to).
        ctrl.exact_condition = false;
        let q = plant.reading().q;
        let started = plant.time();
        let hold = model.tip_pose(&q.as_slice()[..model.dof()]) * tcp;
        Session {
            plan,
            plant,
            ctrl,
            tcp,
            options,
            tare: Vector6::zeros(),
            policy: options.policy.unwrap_or(Policy::Case1),
            gains: Gains::default(),
            hold,
            saturated_ticks: 0,
            reports: Vec::new(),
            payload: (m, c),
            recorder: None,
            record_ticks: false,
            interrupt: None,
            step_index: 0,
            guard: guard::Guard::new(plan, time_bound(plan, options.speed, options.max_time), started),
            last_tare: None,
            pressed: false,
            left: 0.0,
            press: None,
            kinematics: std::cell::RefCell::new(None),
            task_frame: UnitQuaternion::identity(),
            watch: None,
            approach: None,
            recoveries: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Show every tick and event to `recorder` (recording never changes the run).
    pub fn record_to(&mut self, recorder: &'a mut dyn Recorder) {
        self.ctrl.exact_condition = recorder.needs_condition();
        self.record_ticks = recorder.needs_ticks();
        self.recorder = Some(recorder);
    }

    /// Stop with [`StopReason::Interrupted`] at the first tick after `flag` is set.
    pub fn interrupt_on(&mut self, flag: &'a AtomicBool) {
        self.interrupt = Some(flag);
    }

    /// Execute every step of the plan and summarise.
    pub fn run(mut self) -> RunSummary {
        let stop = self.steps(&self.plan.steps).err();
        let duration = self.plant.time();
        RunSummary::new(self.plan, self.reports, stop, duration, self.saturated_ticks)
    }

    pub fn plant(&self) -> &P {
        &self.plant
    }

    pub fn reports(&self) -> &[StepReport] {
        &self.reports
    }

    /// Execute steps in order, recording a report for each.
    pub fn steps(&mut self, steps: &[Step]) -> Result<(), Stop> {
        for step in steps {
            self.press = None;
            let start = self.plant.time();
            let command = command_name(&step.kind);
            let index = self.step_index;
            self.step_index += 1;
            self.event(RunEvent::StepStarted {
                step: index,
                command,
                source: step.span,
                time: start,
            });
            let (outcome, metrics) = self.step(step);
            self.pressed = match (&step.kind, &outcome) {
                (_, StepOutcome::Stopped(_)) => false,
                (StepKind::Contact { .. } | StepKind::Hybrid(_), _) => self.touching(),
                (StepKind::MoveJoint { .. } | StepKind::MoveLinear { .. } | StepKind::Retreat { .. }, _) => false,
                _ => self.pressed,
            };
            self.left = match &step.kind {
                _ if !self.pressed => 0.0,
                // As the checker counts it: a guard that may hold without force proves none.
                StepKind::Contact { guard, .. } => guard.force_needed().unwrap_or(0.0),
                StepKind::Hybrid(h) => h.pressing_force().norm(),
                _ => self.left,
            };
            let stopped_at = self.plant.time();
            if matches!(outcome, StepOutcome::Stopped(_)) {
                self.brake();
            }
            self.watch = None;
            self.event(RunEvent::StepEnded {
                step: index,
                command,
                source: step.span,
                outcome: outcome.clone(),
                time: self.plant.time(),
            });
            let stop = match &outcome {
                StepOutcome::Stopped(reason) => Some(Stop {
                    reason: reason.clone(),
                    time: stopped_at,
                    command,
                    source: step.span,
                    arm: Box::new(stop::ArmAtStop {
                        policy: match &step.kind {
                            StepKind::Hybrid(h) => Some(self.options.policy.unwrap_or(h.policy)),
                            _ => None,
                        },
                        q: self.state().q.as_slice()[..self.ctrl.model.dof()].to_vec(),
                        tcp: self.current_pose().translation.vector.into(),
                    }),
                }),
                _ => None,
            };
            self.reports.push(StepReport {
                command: command.to_string(),
                line: step.span.line,
                source: step.span,
                outcome,
                duration: self.plant.time() - start,
                metrics,
                recoveries: std::mem::take(&mut self.recoveries),
                notes: std::mem::take(&mut self.notes),
            });
            if let Some(stop) = stop {
                self.event(RunEvent::Stopped(stop.clone()));
                return Err(stop);
            }
        }
        Ok(())
    }

    /// One step: how it ended (a stop is [`StepOutcome::Stopped`]) and, for a hybrid
    /// step, its metrics up to the end. A step runs with what the plan says where it
    /// stands: a hybrid step with its own policy, gains and friction, any other with the
    /// gains of the `set gains` before it.
    fn step(&mut self, step: &Step) -> (StepOutcome, Option<HybridMetrics>) {
        self.ctrl.reset();
        self.ctrl.gains = self.gains;
        // A hybrid step sets its own policy; every other step is free motion.
        self.ctrl.set_policy(FREE_MOTION_POLICY);
        self.guard.limit_force(&step.kind);
        let done = |r: Result<StepOutcome, StopReason>| (r.unwrap_or_else(StepOutcome::Stopped), None);
        match &step.kind {
            StepKind::MoveJoint {
                target, speed, accel, ..
            } => done(self.move_joint(target, *speed, *accel)),
            StepKind::MoveLinear {
                target,
                speed,
                accel,
                turn_axis,
            } => done(self.move_linear(&from_pose(target), *speed, *accel, turn_axis.map(Vector3::from))),
            StepKind::ZeroSensor => done(self.zero_sensor()),
            StepKind::Contact {
                frame,
                direction,
                speed,
                guard,
                timeout,
                limits,
            } => {
                let f = self.frame(frame);
                self.approach = Some(recovery::Approach {
                    speed: *speed,
                    guard: guard.clone(),
                });
                done(self.contact(&f, &Vector3::from(*direction), *speed, guard, *timeout, limits.force))
            }
            StepKind::Hybrid(h) => {
                let (outcome, mut metrics) = self.hybrid(h);
                if let Some(m) = metrics.as_mut() {
                    m.speed_unit = h.speed_unit;
                }
                (outcome, metrics)
            }
            StepKind::Retreat {
                direction,
                distance,
                speed,
            } => {
                let here = self.current_pose();
                let goal = Isometry3::from_parts(
                    Translation3::from(here.translation.vector + Vector3::from(*direction) * *distance),
                    here.rotation,
                );
                done(self.move_linear(&goal, *speed, crate::plan::DEFAULT_LINEAR_ACCEL, None))
            }
            StepKind::Wait { duration } => done(self.hold_for(*duration).map(|_| StepOutcome::Done)),
            StepKind::SetPolicy { policy } => {
                self.policy = self.options.policy.unwrap_or(*policy);
                (StepOutcome::Done, None)
            }
            StepKind::SetGains { gains } => {
                self.gains = gains.apply(&self.gains);
                (StepOutcome::Done, None)
            }
            // The friction is in every later hybrid step already.
            StepKind::SetFriction { .. } => (StepOutcome::Done, None),
        }
    }

    /// `zero sensor`: hold still briefly so the reading is static, then remove the residual.
    fn zero_sensor(&mut self) -> Result<StepOutcome, StopReason> {
        self.hold_for(0.05)?;
        self.tare += self.contact_wrench_tool_frame();
        // A real sensor's offset changes little between two tares: much more is drift.
        if let Some(last) = self.last_tare.replace(self.tare) {
            let change = (self.tare - last).fixed_rows::<3>(0).norm();
            if change > guard::SENSOR_DRIFT_LIMIT {
                return Err(StopReason::SensorFault {
                    fault: SensorFault::Drift {
                        change,
                        limit: guard::SENSOR_DRIFT_LIMIT,
                    },
                });
            }
        }
        Ok(StepOutcome::Done)
    }

    /// Whether the tool touches something now: the simulator knows, a real arm goes by
    /// the sensor ([`motion::CONTACT_FORCE`]).
    fn touching(&self) -> bool {
        match self.plant.observer() {
            Some(o) => o.contact().touching(),
            None => self.contact_wrench_tool_frame().fixed_rows::<3>(0).norm() > motion::CONTACT_FORCE,
        }
    }

    fn frame(&self, name: &str) -> Isometry3<f64> {
        self.plan
            .frames
            .iter()
            .find(|f| f.name == name)
            .map_or(Isometry3::identity(), |f| from_pose(&f.pose))
    }

    fn state(&self) -> ArmState {
        let r = self.plant.reading();
        ArmState { q: r.q, qd: r.qd }
    }

    /// The TCP from the measured joint angles (forward kinematics of the controller's
    /// model), computed once per set of angles.
    fn current_pose(&self) -> Isometry3<f64> {
        self.at_angles(|k| k.pose)
    }

    /// The controller model's frames at the measured joint angles (the ones
    /// [`Session::current_pose`] came from), for the controller's tick.
    fn measured_frames(&self) -> crate::robot::dynamics::Frames {
        self.at_angles(|k| k.frames)
    }

    /// `read` the kinematics at the measured joint angles, computed once per set of angles.
    fn at_angles<R>(&self, read: impl FnOnce(&AtAngles) -> R) -> R {
        let q = self.plant.reading().q;
        let mut cache = self.kinematics.borrow_mut();
        // Bit for bit: −0.0 and 0.0 may give poses that differ in the last bit.
        if cache
            .as_ref()
            .is_some_and(|k| k.q.iter().zip(q.iter()).any(|(a, b)| a.to_bits() != b.to_bits()))
        {
            *cache = None;
        }
        let model = &self.ctrl.model;
        read(cache.get_or_insert_with(|| {
            let frames = model.frames(&q.as_slice()[..model.dof()]);
            AtAngles {
                q,
                frames,
                pose: model.point_pose(&frames, &self.tcp),
            }
        }))
    }

    /// The contact wrench on the tool (tool frame, about the TCP): the sensor's reading
    /// with the tool's modelled weight and the tare removed.
    fn contact_wrench_tool_frame(&self) -> Vector6<f64> {
        self.contact_wrench_at(&self.current_pose())
    }

    /// [`Session::contact_wrench_tool_frame`] with the TCP at `pose`.
    fn contact_wrench_at(&self, pose: &Isometry3<f64>) -> Vector6<f64> {
        let reading = self.plant.reading().wrench;
        let (mass, com) = self.payload;
        let flange = pose * self.tcp.inverse();
        let com_w = (flange * nalgebra::Point3::from(com)).coords;
        let weight = GRAVITY * mass;
        let inv = pose.rotation.inverse();
        let f = inv * weight;
        let m = inv * (com_w - pose.translation.vector).cross(&weight);
        reading - Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z) - self.tare
    }

    /// The wrench the tool applies to the surface, in a task frame with axes `frame`.
    fn applied_wrench(&self, frame: &UnitQuaternion<f64>) -> Vector6<f64> {
        let w = self.contact_wrench_tool_frame();
        let r = frame.inverse() * self.current_pose().rotation;
        let f = r * -Vector3::new(w[0], w[1], w[2]);
        let m = r * -Vector3::new(w[3], w[4], w[5]);
        Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
    }

    fn event(&mut self, e: RunEvent) {
        if let Some(r) = self.recorder.as_mut() {
            r.event(&e);
        }
    }

    fn sample(&mut self, s: StepSample) {
        if let Some(r) = self.recorder.as_mut() {
            r.sample(&s);
        }
    }

    /// Send a command, wait for the next tick, show the tick to the recorder, then check
    /// the always-on limits. `state` and `target` are what the command was computed from
    /// (no target: a joint-space move).
    fn apply(&mut self, cmd: &Command, state: &ArmState, target: Option<&Target>) -> Result<(), StopReason> {
        self.advance(cmd, state, target)?;
        self.supervise(cmd)
    }

    /// [`Session::apply`] without the limits: a hybrid step records its sample of the tick
    /// before it supervises, so that the tick that stops a run is in the log.
    fn advance(&mut self, cmd: &Command, state: &ArmState, target: Option<&Target>) -> Result<(), StopReason> {
        if self.interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return Err(StopReason::Interrupted);
        }
        if cmd.any_saturated() {
            self.saturated_ticks += 1;
        }
        self.plant.command(&cmd.tau);
        self.plant
            .next_tick()
            .map_err(|e| StopReason::Plant { message: e.to_string() })?;
        self.task_frame = target.map_or(UnitQuaternion::identity(), |t| t.task_frame);
        self.record_tick(cmd, state, target);
        Ok(())
    }

    /// Show the tick just made to the recorder, with the wrench the sensor reads now (after
    /// the tick, in the tick's task frame): the very reading the limits judge.
    fn record_tick(&mut self, cmd: &Command, state: &ArmState, target: Option<&Target>) {
        if self.recorder.is_some() && self.record_ticks {
            let measured = self.applied_wrench(&self.task_frame);
            let record = self.tick_record(cmd, state, &measured, target);
            if let Some(r) = self.recorder.as_mut() {
                r.tick(&record);
            }
        }
    }

    /// The always-on limits after a tick ([`guard`]).
    fn supervise(&mut self, cmd: &Command) -> Result<(), StopReason> {
        let reading = self.plant.reading();
        self.guard.sensor(&reading, self.plant.sensor_sequence())?;
        let pose = self.current_pose();
        let wrench = self.contact_wrench_at(&pose);
        let force: Vector3<f64> = wrench.fixed_rows::<3>(0).into();
        let untared_force: Vector3<f64> = (wrench + self.tare).fixed_rows::<3>(0).into();
        let facts = guard::TickFacts {
            time: self.plant.time(),
            period: self.plant.period(),
            cycle: self.plant.cycle_time(),
            force,
            untared_force,
            tcp: pose.translation.vector,
            reading: &reading,
            cmd,
            model: &self.ctrl.model,
        };
        self.guard.tick(&facts)
    }

    /// After a protective stop: decelerate the joints (gravity held, velocity damped) for
    /// at most [`BRAKE_TIME`], then let the plant's brakes hold the arm. The ticks are
    /// recorded like any other (the wrench as the sensor reads it, in the stopped step's
    /// task frame; a hybrid step's samples go on, uncounted); a failure here ends the
    /// braking, never the stop.
    fn brake(&mut self) {
        let ticks = (BRAKE_TIME / self.plant.period()).ceil() as usize;
        let zero = JointVector::zeros();
        for _ in 0..ticks {
            let state = self.state();
            if state.qd.amax() < REST_SPEED {
                break;
            }
            let frames = self.measured_frames();
            let Ok(cmd) = self
                .ctrl
                .joint_tick_at(&frames, &state, &state.q, &zero, &zero, 0.0, JOINT_KD)
            else {
                break;
            };
            self.plant.command(&cmd.tau);
            if self.plant.next_tick().is_err() {
                break;
            }
            self.record_tick(&cmd, &state, None);
            self.sample_braking();
        }
        self.plant.engage_brakes();
    }

    fn tick_record(
        &self,
        cmd: &Command,
        state: &ArmState,
        measured: &Vector6<f64>,
        target: Option<&Target>,
    ) -> TickRecord {
        let observer = self.plant.observer();
        TickRecord {
            time: self.plant.time(),
            step: self.step_index.saturating_sub(1),
            dof: self.ctrl.model.dof(),
            q: state.q,
            qd: state.qd,
            tau: cmd.tau,
            saturated: cmd.saturated,
            policy: target.map(|_| self.ctrl.policy),
            switching: target.map_or(Switching::motion_only(), |t| t.switching),
            task_frame: self.task_frame,
            measured: *measured,
            force_command: cmd.force_command,
            control_wrench: cmd.wrench,
            wrench_ref: target.map_or(Vector6::zeros(), |t| t.wrench),
            force_integral: self.ctrl.force_loop.integral,
            xdd_po: cmd.xdd_po,
            tcp: cmd.pose,
            reference: target.map_or(cmd.virtual_pose, |t| t.pose),
            virtual_target: cmd.virtual_pose,
            condition: cmd.condition,
            ik_residual: cmd.ik_residual,
            contact: observer.map(|o| o.contact()),
            tool_face: observer.map(|o| o.tool_face_pose()),
        }
    }

    /// One task-space tick towards `target`.
    fn task_tick(&mut self, target: &Target) -> Result<Command, StopReason> {
        let cmd = self.task_tick_unsupervised(target)?;
        self.supervise(&cmd)?;
        Ok(cmd)
    }

    /// [`Session::task_tick`] without the always-on limits (the caller supervises).
    fn task_tick_unsupervised(&mut self, target: &Target) -> Result<Command, StopReason> {
        let state = self.state();
        let measured = self.applied_wrench(&target.task_frame);
        // An injected corrupt reference (crate::sim::fault::FaultKind::Unreachable).
        let jump = self.options.sim.faults.reference_offset(self.plant.time());
        let mut target = *target;
        target.pose.translation.vector.x += jump;
        let frames = self.measured_frames();
        let cmd = self
            .ctrl
            .tick_at(&frames, &state, &measured, &target, self.plant.period())?;
        self.advance(&cmd, &state, Some(&target))?;
        Ok(cmd)
    }

    fn motion_target(&self, pose: Isometry3<f64>, velocity: Vector6<f64>, acceleration: Vector6<f64>) -> Target {
        Target {
            task_frame: UnitQuaternion::identity(),
            pose,
            velocity,
            acceleration,
            switching: Switching::motion_only(),
            wrench: Vector6::zeros(),
            friction: Vector6::zeros(),
        }
    }

    /// Ticks in `duration` seconds at the plant's period.
    fn ticks(&self, duration: f64) -> usize {
        (duration / self.plant.period()).round() as usize
    }
}

/// Where the arm starts: the plan's `start` (mid-range for a hand-written plan whose
/// `start` does not fit `model`).
pub fn initial_q(plan: &Plan, model: &RobotModel) -> Vec<f64> {
    if plan.start.len() == model.dof() {
        plan.start.clone()
    } else {
        model.neutral_q().as_slice().to_vec()
    }
}

fn jv(q: &[f64]) -> JointVector {
    let mut v = JointVector::zeros();
    for (i, x) in q.iter().enumerate().take(v.len()) {
        v[i] = *x;
    }
    v
}

fn command_name(k: &StepKind) -> &'static str {
    match k {
        StepKind::MoveJoint { .. } => "move",
        StepKind::MoveLinear { .. } => "move linear",
        StepKind::ZeroSensor => "zero sensor",
        StepKind::Contact { .. } => "contact",
        StepKind::Hybrid(h) => h.kind.command(),
        StepKind::Retreat { .. } => "retreat",
        StepKind::Wait { .. } => "wait",
        StepKind::SetPolicy { .. } => "set policy",
        StepKind::SetGains { .. } => "set gains",
        StepKind::SetFriction { .. } => "set friction",
    }
}
