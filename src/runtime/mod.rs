//! Stage: executes a plan. The only place that wires the controller to the simulator:
//! the controller is driven through [`ArmInterface`] alone; the simulator's ground truth
//! (tilt, contact points) is read only for the run's metrics and supervision.

mod profile;
pub mod summary;

use crate::control::{ArmInterface, ArmState, Command, Controller, Target};
use crate::plan::{
    from_pose, FrictionModel, GuardSpec, HybridStep, OnContactLost, Plan, Policy, Step, StepKind, Switching,
};
use crate::robot::dynamics::{JointVector, GRAVITY};
use crate::robot::RobotModel;
use crate::sim::{SimConfig, World};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3, Vector6};
use profile::Profile;
pub use summary::{HybridMetrics, RunSummary, StepOutcome, StepReport};

/// The tool as a payload of the tip link: mass, centre of mass and inertia about it.
pub fn tool_payload(plan: &Plan) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let pose = plan.tool.shape_pose();
    let principal = plan.tool.shape.inertia(plan.tool.mass);
    let r = pose.rotation.to_rotation_matrix().into_inner();
    (
        plan.tool.mass,
        pose.translation.vector,
        r * Matrix3::from_diagonal(&Vector3::from(principal)) * r.transpose(),
    )
}

#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Overrides every policy of the script (`tactus run --policy`).
    pub policy: Option<Policy>,
    /// Overrides the cruise speed of every hybrid step, m/s (`tactus run --speed`).
    pub speed: Option<f64>,
    pub sim: SimConfig,
}

/// Joint-space gains of `move` (computed torque): ω = 20 rad/s, critically damped.
const JOINT_KP: f64 = 400.0;
const JOINT_KD: f64 = 40.0;
/// Time a move holds its end point before the next step, s.
const MOVE_SETTLE: f64 = 0.2;
/// Contact lost for longer than this counts as a loss event, s.
const LOSS_DEBOUNCE: f64 = 0.05;

/// Why a run stopped early: a protective stop with its reason.
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    pub reason: String,
    pub time: f64,
}

/// A plan being executed on the simulated arm, one step at a time.
pub struct Session<'a> {
    plan: &'a Plan,
    world: World,
    ctrl: Controller,
    tcp: Isometry3<f64>,
    options: RunOptions,
    /// Sensor offset removed by `zero sensor` (tool frame).
    tare: Vector6<f64>,
    policy: Policy,
    friction: FrictionModel,
    /// Where the TCP should be held between steps (world).
    hold: Isometry3<f64>,
    saturated_ticks: usize,
    reports: Vec<StepReport>,
    /// Tool mass and centre of mass (tip-link frame), for the sensor's weight compensation.
    payload: (f64, Vector3<f64>),
}

/// Run a plan from its first joint move's start.
pub fn run(plan: &Plan, options: RunOptions) -> Result<RunSummary, String> {
    let mut session = Session::new(plan, options)?;
    let stop = session.steps(&plan.steps).err();
    let duration = session.world.time();
    Ok(RunSummary::new(
        plan,
        session.reports,
        stop,
        duration,
        session.saturated_ticks,
    ))
}

/// One tick of a [`Session::press`] experiment.
#[derive(Clone, Copy, Debug)]
pub struct PressSample {
    /// Wrench the tool applies, task frame (from the sensor, weight and tare removed).
    pub applied: Vector6<f64>,
    /// The solver's contact force and moment on the tool (world, about the TCP).
    pub contact: crate::sim::ContactReading,
    /// The force loop's command `S F_fm`, task frame.
    pub command: Vector6<f64>,
}

impl<'a> Session<'a> {
    pub fn new(plan: &'a Plan, options: RunOptions) -> Result<Self, String> {
        let model = plan.robot.model.clone();
        let q0 = initial_q(plan, &model);
        let world = World::new(plan, &model, &q0, options.sim).map_err(|e| e.to_string())?;
        let mut ctrl_model = model.clone();
        let (m, c, i) = tool_payload(plan);
        ctrl_model.attach_payload(m, c, i);
        let tcp = from_pose(&plan.tool.tcp);
        let armature: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
        let damping: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
        let ctrl = Controller::new(ctrl_model, tcp, &armature, &damping);
        let hold = model.tip_pose(&q0) * tcp;
        Ok(Session {
            plan,
            world,
            ctrl,
            tcp,
            options,
            tare: Vector6::zeros(),
            policy: options.policy.unwrap_or(Policy::Case1),
            friction: plan.friction,
            hold,
            saturated_ticks: 0,
            reports: Vec::new(),
            payload: (m, c),
        })
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn reports(&self) -> &[StepReport] {
        &self.reports
    }

    /// Hold the TCP where it is (orientation `orientation` in the world) and control the
    /// selected axes of `frame` to `wrench_ref` (ramped over 0.2 s) for `duration` seconds.
    pub fn press(
        &mut self,
        frame: &UnitQuaternion<f64>,
        orientation: &UnitQuaternion<f64>,
        switching: Switching,
        wrench_ref: &Vector6<f64>,
        duration: f64,
    ) -> Result<Vec<PressSample>, Stop> {
        self.ctrl.reset();
        self.ctrl.set_policy(self.policy);
        let s = crate::control::switching::s_vector(&switching);
        let start = self.current_pose().translation.vector;
        let f0 = self.applied_wrench(frame);
        let dt = self.options.sim.dt;
        let ticks = (duration / dt).round() as usize;
        let mut out = Vec::with_capacity(ticks);
        for k in 1..=ticks {
            let ramp = (k as f64 * dt / 0.2).min(1.0);
            let target = Target {
                task_frame: *frame,
                pose: Isometry3::from_parts(Translation3::from(start), *orientation),
                velocity: Vector6::zeros(),
                acceleration: Vector6::zeros(),
                switching,
                wrench: s.component_mul(&(f0 + (wrench_ref - f0) * ramp)),
                friction: Vector6::zeros(),
            };
            let cmd = self.task_tick(&target)?;
            out.push(PressSample {
                applied: self.applied_wrench(frame),
                contact: *self.world.contact(),
                command: cmd.force_command,
            });
        }
        self.hold = self.current_pose();
        Ok(out)
    }
}

/// The arm starts at the first joint target of the script (or mid-range).
pub fn initial_q(plan: &Plan, model: &RobotModel) -> Vec<f64> {
    fn first(steps: &[Step]) -> Option<Vec<f64>> {
        steps.iter().find_map(|s| match &s.kind {
            StepKind::MoveJoint { target, .. } => Some(target.clone()),
            StepKind::Repeat { steps, .. } => first(steps),
            _ => None,
        })
    }
    first(&plan.steps).unwrap_or_else(|| model.neutral_q().as_slice().to_vec())
}

fn jv(q: &[f64]) -> JointVector {
    let mut v = JointVector::zeros();
    for (i, x) in q.iter().enumerate().take(v.len()) {
        v[i] = *x;
    }
    v
}

impl Session<'_> {
    /// Execute steps in order, recording a report for each.
    pub fn steps(&mut self, steps: &[Step]) -> Result<(), Stop> {
        for step in steps {
            if let StepKind::Repeat { count, steps } = &step.kind {
                for _ in 0..*count {
                    self.steps(steps)?;
                }
                continue;
            }
            let start = self.world.time();
            let result = self.step(step);
            let (outcome, metrics, stop) = match result {
                Ok((outcome, metrics)) => (outcome, metrics, None),
                Err(stop) => (StepOutcome::Stopped(stop.reason.clone()), None, Some(stop)),
            };
            self.reports.push(StepReport {
                command: command_name(&step.kind).to_string(),
                line: step.span.line,
                outcome,
                duration: self.world.time() - start,
                metrics,
            });
            if let Some(stop) = stop {
                return Err(stop);
            }
        }
        Ok(())
    }

    fn step(&mut self, step: &Step) -> Result<(StepOutcome, Option<HybridMetrics>), Stop> {
        self.ctrl.reset();
        match &step.kind {
            StepKind::MoveJoint { target, speed, accel } => self.move_joint(target, *speed, *accel).map(|o| (o, None)),
            StepKind::MoveLinear { target, speed, accel } => {
                let goal = from_pose(target);
                self.move_linear(&goal, *speed, *accel).map(|o| (o, None))
            }
            StepKind::ZeroSensor => {
                // Hold still briefly so the reading is static, then remove the residual.
                self.hold_for(0.05)?;
                self.tare = self.contact_wrench_tool_frame() + self.tare;
                Ok((StepOutcome::Done, None))
            }
            StepKind::Contact {
                frame,
                direction,
                speed,
                guard,
                timeout,
                limits,
            } => {
                let f = self.frame(frame);
                self.contact(&f, &Vector3::from(*direction), *speed, guard, *timeout, limits.force)
                    .map(|o| (o, None))
            }
            StepKind::Hybrid(h) => self.hybrid(h),
            StepKind::Retreat {
                direction,
                distance,
                speed,
            } => {
                let goal = Isometry3::from_parts(
                    Translation3::from(self.current_pose().translation.vector + Vector3::from(*direction) * *distance),
                    self.current_pose().rotation,
                );
                self.move_linear(&goal, *speed, crate::plan::DEFAULT_LINEAR_ACCEL)
                    .map(|o| (o, None))
            }
            StepKind::Wait { duration } => self.hold_for(*duration).map(|_| (StepOutcome::Done, None)),
            StepKind::SetPolicy { policy } => {
                self.policy = self.options.policy.unwrap_or(*policy);
                Ok((StepOutcome::Done, None))
            }
            StepKind::SetGains { gains } => {
                self.ctrl.gains = gains.apply(&self.ctrl.gains);
                Ok((StepOutcome::Done, None))
            }
            StepKind::SetFriction { friction } => {
                self.friction = *friction;
                Ok((StepOutcome::Done, None))
            }
            StepKind::Repeat { .. } => Ok((StepOutcome::Done, None)),
        }
    }

    /// A nominal frame moved with the deviation of the workpiece it lies on (the first one).
    fn actual_frame(&self, nominal: &Isometry3<f64>) -> Isometry3<f64> {
        match self.plan.workpieces.first() {
            Some(w) => from_pose(&w.actual) * from_pose(&w.nominal).inverse() * nominal,
            None => *nominal,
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
        let r = self.world.reading();
        ArmState { q: r.q, qd: r.qd }
    }

    fn current_pose(&self) -> Isometry3<f64> {
        let s = self.state();
        self.ctrl.model.tip_pose(&s.q.as_slice()[..self.ctrl.model.dof()]) * self.tcp
    }

    /// The contact wrench on the tool (tool frame, about the TCP): the sensor's reading
    /// with the tool's modelled weight and the tare removed.
    fn contact_wrench_tool_frame(&self) -> Vector6<f64> {
        let reading = self.world.reading().wrench;
        let pose = self.current_pose();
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

    /// Send a command and advance one tick.
    fn apply(&mut self, cmd: &Command) -> Result<(), Stop> {
        if cmd.any_saturated() {
            self.saturated_ticks += 1;
        }
        self.world.command(&cmd.tau);
        self.world.step().map_err(|e| self.stop(e.to_string()))
    }

    fn stop(&self, reason: String) -> Stop {
        Stop {
            reason,
            time: self.world.time(),
        }
    }

    /// One task-space tick towards `target`.
    fn task_tick(&mut self, target: &Target) -> Result<Command, Stop> {
        let state = self.state();
        let measured = self.applied_wrench(&target.task_frame);
        let cmd = self
            .ctrl
            .tick(&state, &measured, target, self.options.sim.dt)
            .map_err(|e| self.stop(e.to_string()))?;
        self.apply(&cmd)?;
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

    fn hold_for(&mut self, duration: f64) -> Result<(), Stop> {
        let ticks = (duration / self.options.sim.dt).round() as usize;
        let target = self.motion_target(self.hold, Vector6::zeros(), Vector6::zeros());
        for _ in 0..ticks {
            self.task_tick(&target)?;
        }
        Ok(())
    }

    /// Joint-space move with a trapezoidal profile and computed-torque control.
    fn move_joint(&mut self, target: &[f64], speed: f64, accel: f64) -> Result<StepOutcome, Stop> {
        let n = self.ctrl.model.dof();
        let q0 = self.state().q;
        let goal = jv(target);
        let delta = goal - q0;
        let span = (0..n).map(|i| delta[i].abs()).fold(0.0, f64::max);
        let profile = Profile::new(span, speed, accel);
        let dt = self.options.sim.dt;
        let ticks = ((profile.duration() + MOVE_SETTLE) / dt).ceil() as usize;
        for k in 1..=ticks {
            let (s, v, a) = profile.at(k as f64 * dt);
            let scale = if span > 0.0 { 1.0 / span } else { 0.0 };
            let (q_ref, qd_ref, qdd_ref) = (q0 + delta * (s * scale), delta * (v * scale), delta * (a * scale));
            let state = self.state();
            let tau = self
                .ctrl
                .joint_tick(&state, &q_ref, &qd_ref, &qdd_ref, JOINT_KP, JOINT_KD)
                .map_err(|e| self.stop(e.to_string()))?;
            self.apply(&tau)?;
        }
        self.hold = self.current_pose();
        Ok(StepOutcome::Done)
    }

    /// Straight-line TCP move (position interpolated, orientation slerped).
    fn move_linear(&mut self, goal: &Isometry3<f64>, speed: f64, accel: f64) -> Result<StepOutcome, Stop> {
        let start = self.hold;
        let d = goal.translation.vector - start.translation.vector;
        let rot = goal.rotation * start.rotation.inverse();
        // Rotation counts as distance at 0.1 m per rad so pure re-orientations take time too.
        let length = d.norm().max(rot.angle() * 0.1);
        let profile = Profile::new(length, speed, accel);
        let dt = self.options.sim.dt;
        let ticks = ((profile.duration() + MOVE_SETTLE) / dt).ceil() as usize;
        for k in 1..=ticks {
            let (s, v, a) = profile.at(k as f64 * dt);
            let f = if length > 0.0 { s / length } else { 1.0 };
            let pose = Isometry3::from_parts(
                Translation3::from(start.translation.vector + d * f),
                start.rotation.slerp(&goal.rotation, f),
            );
            let (lin, ang) = if length > 0.0 {
                (d / length, rot.scaled_axis() / length)
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            let vel = Vector6::new(lin.x * v, lin.y * v, lin.z * v, ang.x * v, ang.y * v, ang.z * v);
            let acc = Vector6::new(lin.x * a, lin.y * a, lin.z * a, ang.x * a, ang.y * a, ang.z * a);
            let target = self.motion_target(pose, vel, acc);
            self.task_tick(&target)?;
        }
        self.hold = *goal;
        Ok(StepOutcome::Done)
    }

    /// Guarded approach: move along `dir` until the guard holds; fail after the timeout.
    fn contact(
        &mut self,
        frame: &Isometry3<f64>,
        dir: &Vector3<f64>,
        speed: f64,
        guard: &GuardSpec,
        timeout: Option<f64>,
        force_limit: f64,
    ) -> Result<StepOutcome, Stop> {
        let start = self.hold;
        let dt = self.options.sim.dt;
        let limit = timeout.unwrap_or(30.0);
        let mut t = 0.0;
        while t < limit {
            t += dt;
            // Accelerate over 0.1 s to the approach speed.
            let v = speed * (t / 0.1).min(1.0);
            let travelled = if t < 0.1 {
                0.5 * speed * t * t / 0.1
            } else {
                speed * (t - 0.05)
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
                return Err(self.stop(format!("force limit {force_limit:.0} N exceeded during the approach")));
            }
            if let Some(which) = guard_fired(guard, &w, travelled, t) {
                self.hold = self.current_pose();
                return Ok(StepOutcome::GuardFired(which));
            }
        }
        Err(self.stop(format!("no contact within {limit:.1} s (the guard never held)")))
    }

    /// A hybrid force/position step: settle and ramp the force, then follow the path.
    fn hybrid(&mut self, h: &HybridStep) -> Result<(StepOutcome, Option<HybridMetrics>), Stop> {
        let policy = self.options.policy.unwrap_or(h.policy);
        self.ctrl.set_policy(policy);
        self.ctrl.gains = h.gains;
        let speed = self.options.speed.unwrap_or(h.speed);
        let frame = from_pose(&h.frame_pose);
        // The step's frame carried onto the real part (its deviation), for tilt and the
        // friction decomposition: the controller never sees this.
        let surface = self.actual_frame(&frame);
        let orientation = frame.rotation
            * UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                h.orientation[3],
                h.orientation[0],
                h.orientation[1],
                h.orientation[2],
            ));
        let s = crate::control::switching::s_vector(&h.switching);
        let wrench_ref = Vector6::new(
            h.force_ref[0],
            h.force_ref[1],
            h.force_ref[2],
            h.moment_ref[0],
            h.moment_ref[1],
            h.moment_ref[2],
        );
        // The path in world, starting where the tool really is (position axes).
        let here = frame
            .inverse_transform_point(&nalgebra::Point3::from(self.current_pose().translation.vector))
            .coords;
        let mut points: Vec<Vector3<f64>> = h.path.waypoints.iter().map(|p| Vector3::from(*p)).collect();
        if let Some(first) = points.first_mut() {
            for i in 0..3 {
                if h.switching.s_p[i] == 1 {
                    first[i] = here[i];
                }
            }
        }
        let world_pts: Vec<Vector3<f64>> = points
            .iter()
            .map(|p| frame * nalgebra::Point3::from(*p))
            .map(|p| p.coords)
            .collect();
        let path = profile::Polyline::new(&world_pts);
        let prof = Profile::new(path.length(), speed, h.accel);
        let dt = self.options.sim.dt;
        let mut metrics = HybridMetrics::new(policy, speed, h.force_ref, h.switching);
        let settle = h.settle.max(h.ramp);
        let f0 = self.applied_wrench(&frame.rotation);
        let total = settle + prof.duration() + MOVE_SETTLE;
        let ticks = (total / dt).ceil() as usize;
        let mut lost_for = 0.0;
        let mut losses = 0u64;
        for k in 1..=ticks {
            let t = k as f64 * dt;
            let moving = t > settle;
            let (sp, v, a) = if moving { prof.at(t - settle) } else { (0.0, 0.0, 0.0) };
            let (p, tangent) = path.at(sp);
            // Force ramps from what the approach left to the target (seed: no step inputs).
            let ramp = if h.ramp > 0.0 { (t / h.ramp).min(1.0) } else { 1.0 };
            let wrench = s.component_mul(&(f0 + (wrench_ref - f0) * ramp));
            let vel = tangent * v;
            let acc = tangent * a;
            let friction = self.friction_compensation(
                &frame.rotation,
                &h.switching,
                &wrench_ref,
                &(frame.rotation.inverse() * tangent),
                v,
            );
            let target = Target {
                task_frame: frame.rotation,
                pose: Isometry3::from_parts(Translation3::from(p), orientation),
                velocity: Vector6::new(vel.x, vel.y, vel.z, 0.0, 0.0, 0.0),
                acceleration: Vector6::new(acc.x, acc.y, acc.z, 0.0, 0.0, 0.0),
                switching: h.switching,
                wrench,
                friction,
            };
            let cmd = self.task_tick(&target)?;
            // Supervision and metrics on the state after the step.
            let applied = self.applied_wrench(&frame.rotation);
            let contact = *self.world.contact();
            let tilt = (self.world.tool_face_pose().rotation * Vector3::z()).angle(&(surface.rotation * Vector3::z()));
            let force = contact.force.norm();
            let moment = contact.moment.norm();
            if force > h.limits.force {
                return Err(self.stop(format!(
                    "force limit {:.0} N exceeded ({force:.1} N) at t = {:.3} s",
                    h.limits.force,
                    self.world.time()
                )));
            }
            if moment > h.limits.moment {
                return Err(self.stop(format!(
                    "moment limit {:.1} Nm exceeded ({moment:.2} Nm) at t = {:.3} s",
                    h.limits.moment,
                    self.world.time()
                )));
            }
            if tilt > h.limits.tilt {
                return Err(self.stop(format!(
                    "tilt limit {:.1}° exceeded ({:.2}°) at t = {:.3} s",
                    h.limits.tilt.to_degrees(),
                    tilt.to_degrees(),
                    self.world.time()
                )));
            }
            let deviation = (frame.rotation.inverse() * (cmd.pose.translation.vector - p))
                .component_mul(&Vector3::from(h.switching.s_p.map(f64::from)))
                .norm();
            if moving && deviation > h.limits.deviation {
                return Err(self.stop(format!(
                    "path deviation {:.1} mm exceeds {:.1} mm at t = {:.3} s",
                    deviation * 1e3,
                    h.limits.deviation * 1e3,
                    self.world.time()
                )));
            }
            if moving && t <= settle + prof.duration() {
                metrics.record(&applied, tilt, contact.touching(), deviation, dt);
                if contact.touching() {
                    metrics.record_corners(contact.corner_count());
                }
                // Sensed friction: tangential over normal contact force while cruising.
                // Decomposed against the real surface, not the nominal frame.
                if a == 0.0 && v > 0.0 && contact.touching() {
                    let n = surface.rotation * Vector3::z();
                    let normal = contact.force.dot(&n);
                    let tangential = (contact.force - n * normal).norm();
                    metrics.record_friction(tangential, normal.abs());
                }
                if !contact.touching() {
                    lost_for += dt;
                    if (lost_for - LOSS_DEBOUNCE).abs() < dt / 2.0 {
                        losses += 1;
                        match h.on_contact_lost {
                            OnContactLost::Abort => {
                                return Err(self.stop(format!("contact lost at t = {:.3} s", self.world.time())))
                            }
                            OnContactLost::Skip => {
                                self.hold = self.current_pose();
                                return Ok((StepOutcome::Skipped("contact lost".into()), Some(metrics)));
                            }
                            OnContactLost::Retry { times } if losses > times => {
                                return Err(self.stop(format!("contact lost {losses} times (retry {times})")))
                            }
                            OnContactLost::Retry { .. } => {}
                        }
                    }
                } else {
                    lost_for = 0.0;
                }
            }
        }
        self.hold = self.current_pose();
        Ok((StepOutcome::Done, Some(metrics)))
    }

    /// `F̂_d` of eq. (10): the friction force the motion must overcome, along the path
    /// direction in the task frame — fixed μ times the normal force target, or the sensed
    /// tangential force (`friction sensor`).
    fn friction_compensation(
        &self,
        frame: &UnitQuaternion<f64>,
        s: &Switching,
        wrench_ref: &Vector6<f64>,
        tangent_task: &Vector3<f64>,
        v: f64,
    ) -> Vector6<f64> {
        if v <= 0.0 {
            return Vector6::zeros();
        }
        let normal: f64 = (0..3).map(|i| f64::from(s.s_f[i]) * wrench_ref[i].abs()).sum();
        let f = match self.friction {
            FrictionModel::Fixed { mu } => tangent_task * (mu * normal),
            FrictionModel::Sensor => {
                let w = self.applied_wrench(frame);
                let mut t = Vector3::new(w[0], w[1], w[2]);
                for i in 0..3 {
                    t[i] *= f64::from(s.s_p[i]);
                }
                tangent_task * t.dot(tangent_task).abs()
            }
        };
        Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
    }
}

/// Which guard fired, if any. Forces are those applied by the tool, in the frame.
fn guard_fired(g: &GuardSpec, w: &Vector6<f64>, distance: f64, time: f64) -> Option<String> {
    match g {
        GuardSpec::Any { of } => of.iter().find_map(|x| guard_fired(x, w, distance, time)),
        GuardSpec::All { of } => {
            let fired: Option<Vec<String>> = of.iter().map(|x| guard_fired(x, w, distance, time)).collect();
            fired.map(|v| v.join(" and "))
        }
        GuardSpec::Force { axis, cmp, value } => {
            let f = axis.map_or_else(|| w.fixed_rows::<3>(0).norm(), |a| w[a]);
            cmp.holds(f, *value).then(|| {
                format!(
                    "force {}{} {:.1} N ({f:.2} N)",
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

fn command_name(k: &StepKind) -> &'static str {
    match k {
        StepKind::MoveJoint { .. } => "move",
        StepKind::MoveLinear { .. } => "move linear",
        StepKind::ZeroSensor => "zero sensor",
        StepKind::Contact { .. } => "contact",
        StepKind::Hybrid(h) if h.kind == crate::plan::HybridKind::Wipe => "wipe",
        StepKind::Hybrid(_) => "follow edge",
        StepKind::Retreat { .. } => "retreat",
        StepKind::Wait { .. } => "wait",
        StepKind::SetPolicy { .. } => "set policy",
        StepKind::SetGains { .. } => "set gains",
        StepKind::SetFriction { .. } => "set friction",
        StepKind::Repeat { .. } => "repeat",
    }
}
