//! Stage: the patent's controller (docs/method.md), pure math — no I/O, no clock, no allocation per tick.
//!
//! One [`Controller::tick`] is the control cycle of Fig. 7: S703 switching matrices and
//! virtual targets (eqs. 4, 5), S704 one warm-started IK step (eq. 6), S705 the hybrid
//! force/moment law of the chosen policy (eqs. 9, 10), output `τ = Jᵀ F`.

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

pub mod baseline;
pub mod force;
pub mod friction;
pub mod orientation;
pub mod policy;
pub mod switching;
pub mod virtual_target;

use crate::plan::{Gains, Policy, Switching};
use crate::robot::dynamics::{task_inertia, Jacobian, JointMatrix, JointVector, GRAVITY, MAX_DOF};
use crate::robot::ik::{dls_step_n, pose_error};
use crate::robot::RobotModel;
use nalgebra::{Isometry3, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};
use thiserror::Error;

/// What the arm reports each tick.
#[derive(Clone, Copy, Debug)]
pub struct ArmState {
    pub q: JointVector,
    pub qd: JointVector,
}

/// One tick's reference (S701–S703).
#[derive(Clone, Copy, Debug)]
pub struct Target {
    /// Axes of the constrained (task) frame in the world; its origin is the TCP.
    pub task_frame: UnitQuaternion<f64>,
    /// TCP reference pose, world.
    pub pose: Isometry3<f64>,
    /// Reference twist and its derivative, world ([linear; angular]).
    pub velocity: Vector6<f64>,
    pub acceleration: Vector6<f64>,
    pub switching: Switching,
    /// Force and moment targets in the task frame (applied by the tool).
    pub wrench: Vector6<f64>,
    /// Friction force to compensate, `F̂_d`, task frame.
    pub friction: Vector6<f64>,
}

#[derive(Clone, Copy, Debug)]
pub struct Command {
    pub tau: JointVector,
    /// Joints whose torque was clipped to the effort limit (reported, never silent).
    pub saturated: [bool; MAX_DOF],
    /// The control wrench `F`, task frame.
    pub wrench: Vector6<f64>,
    /// The force/moment loop's command `S F_fm` (eq. 10), task frame: what the contact
    /// should carry.
    pub force_command: Vector6<f64>,
    /// Virtual target of eqs. (4)–(5), world.
    pub virtual_pose: Isometry3<f64>,
    /// Joint angles of the virtual target from the IK step (eq. 6) and its residual.
    pub virtual_q: JointVector,
    pub ik_residual: f64,
    /// Condition number of the Jacobian: exact when [`Controller::exact_condition`] is on
    /// (from the eigenvalues of `J Jᵀ`, the SVD's near the threshold), else an upper bound below [`SINGULAR_CONDITION`] where it proves the arm is not
    /// singular (the stop decision is the same either way).
    pub condition: f64,
    /// The motion loop's impedance acceleration `Ẍ_po` (eq. 10, line 5), task frame.
    pub xdd_po: Vector6<f64>,
    /// The TCP pose at this tick, world.
    pub pose: Isometry3<f64>,
}

impl Command {
    pub fn any_saturated(&self) -> bool {
        self.saturated.iter().any(|s| *s)
    }
}

#[derive(Clone, Debug, Error, PartialEq)]
pub enum ControlError {
    #[error("{what} is not a finite number")]
    NonFinite { what: &'static str },
    #[error("the arm is at a singular configuration (Jacobian condition number {condition:.3e})")]
    Singular { condition: f64 },
    #[error("the joint-space mass matrix is not positive definite")]
    BadMassMatrix,
    #[error("the inverse kinematics of the virtual target did not converge (pose error {residual:.2e})")]
    IkNotConverged { residual: f64 },
    #[error("{what} cannot be inverted")]
    NotInvertible { what: &'static str },
}

/// Jacobian condition number above which the controller stops the arm.
pub const SINGULAR_CONDITION: f64 = crate::robot::limits::SINGULAR_STOP_CONDITION;

pub struct Controller {
    pub model: RobotModel,
    /// TCP relative to the tip link.
    pub tool: Isometry3<f64>,
    /// Reflected rotor inertia per joint, added to the mass matrix's diagonal.
    pub armature: JointVector,
    pub joint_damping: JointVector,
    pub effort: JointVector,
    pub policy: Policy,
    pub gains: Gains,
    pub force_loop: force::ForceLoop,
    virtual_q: Option<JointVector>,
    /// The motion gains of a law with frozen gains, fixed at the first tick of a step.
    footing: Option<baseline::Footing>,
    /// Compute the Jacobian's condition number exactly (an SVD, about 2 µs) on every tick,
    /// not only where a cheap bound cannot rule out a singularity: for whoever records it.
    pub exact_condition: bool,
}

impl Controller {
    /// `armature` and `damping` per joint must be those the arm (or simulator) really has.
    pub fn new(model: RobotModel, tool: Isometry3<f64>, armature: &[f64], damping: &[f64]) -> Self {
        let n = model.dof();
        let mut a = JointVector::zeros();
        let mut d = JointVector::zeros();
        let mut e = JointVector::zeros();
        for i in 0..n {
            a[i] = armature.get(i).copied().unwrap_or(0.0);
            d[i] = damping.get(i).copied().unwrap_or(0.0);
            e[i] = model.joints[i].effort;
        }
        Controller {
            model,
            tool,
            armature: a,
            joint_damping: d,
            effort: e,
            policy: Policy::Case1,
            gains: Gains::default(),
            force_loop: force::ForceLoop::default(),
            virtual_q: None,
            footing: None,
            exact_condition: true,
        }
    }

    /// Switch the control law at run time (a script's `set policy`, the REPL).
    pub fn set_policy(&mut self, p: Policy) {
        self.policy = p;
    }

    /// Forget the force integral and the IK warm start (between steps).
    pub fn reset(&mut self) {
        self.force_loop.reset();
        self.virtual_q = None;
        self.footing = None;
    }

    /// Joint-space dynamics with the armature and damping the arm really has:
    /// `M + diag(armature)` and `h = C q̇ + g + D q̇`.
    fn joint_dynamics(&self, frames: &crate::robot::dynamics::Frames, qd: &[f64]) -> (JointMatrix, JointVector) {
        let n = self.model.dof();
        let rigid = self.model.rnea(frames, qd, &[0.0; MAX_DOF][..n], &GRAVITY);
        self.with_actuators(frames, rigid, qd)
    }

    /// [`Controller::joint_dynamics`] from the rigid bodies' `C q̇ + g` (`rigid`).
    fn with_actuators(
        &self,
        frames: &crate::robot::dynamics::Frames,
        rigid: JointVector,
        qd: &[f64],
    ) -> (JointMatrix, JointVector) {
        let n = self.model.dof();
        let mut m = self.model.crba(frames);
        let mut h = rigid;
        for i in 0..n {
            m[(i, i)] += self.armature[i];
            h[i] += self.joint_damping[i] * qd[i];
        }
        (m, h)
    }

    /// Clip torques to the effort limits; which joints were clipped is reported.
    fn saturate(&self, tau: &mut JointVector) -> [bool; MAX_DOF] {
        let mut saturated = [false; MAX_DOF];
        for i in 0..self.model.dof() {
            let lim = self.effort[i];
            if lim > 0.0 && tau[i].abs() > lim {
                tau[i] = tau[i].clamp(-lim, lim);
                saturated[i] = true;
            }
        }
        saturated
    }

    /// Joint-space motion (`move`): computed torque `τ = M (q̈_r + K_p e + K_d ė) + h`, with
    /// the armature and damping the arm has. Not the patent's method: plain motion control.
    pub fn joint_tick(
        &mut self,
        state: &ArmState,
        q_ref: &JointVector,
        qd_ref: &JointVector,
        qdd_ref: &JointVector,
        kp: f64,
        kd: f64,
    ) -> Result<Command, ControlError> {
        let frames = self.model.frames(state.q.as_slice());
        self.joint_tick_at(&frames, state, q_ref, qd_ref, qdd_ref, kp, kd)
    }

    /// [`Controller::joint_tick`] with the frames at `state.q` given: `frames` must be
    /// `self.model.frames(state.q)` (the runtime keeps them once per set of joint angles).
    #[allow(clippy::too_many_arguments)]
    pub fn joint_tick_at(
        &mut self,
        frames: &crate::robot::dynamics::Frames,
        state: &ArmState,
        q_ref: &JointVector,
        qd_ref: &JointVector,
        qdd_ref: &JointVector,
        kp: f64,
        kd: f64,
    ) -> Result<Command, ControlError> {
        let n = self.model.dof();
        if state.q.iter().chain(state.qd.iter()).any(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "the joint state",
            });
        }
        let (m, h) = self.joint_dynamics(frames, state.qd.as_slice());
        let acc = qdd_ref + (q_ref - state.q) * kp + (qd_ref - state.qd) * kd;
        let mut tau = m * acc + h;
        for i in n..MAX_DOF {
            tau[i] = 0.0;
        }
        let saturated = self.saturate(&mut tau);
        // The TCP pose alone: the Jacobian it came with was never read here.
        let pose = self.model.point_pose(frames, &self.tool);
        Ok(Command {
            tau,
            saturated,
            wrench: Vector6::zeros(),
            force_command: Vector6::zeros(),
            virtual_pose: pose,
            virtual_q: *q_ref,
            ik_residual: 0.0,
            condition: 0.0,
            xdd_po: Vector6::zeros(),
            pose,
        })
    }

    /// One control tick (Fig. 7, S703–S705; docs/method.md §12). `measured` is the wrench
    /// the tool applies, in the task frame.
    pub fn tick(
        &mut self,
        state: &ArmState,
        measured: &Vector6<f64>,
        target: &Target,
        dt: f64,
    ) -> Result<Command, ControlError> {
        let frames = self.model.frames(state.q.as_slice());
        self.tick_at(&frames, state, measured, target, dt)
    }

    /// [`Controller::tick`] with the frames at `state.q` given: `frames` must be
    /// `self.model.frames(state.q)` (the runtime keeps them once per set of joint angles,
    /// for the measured TCP pose it needs too).
    pub fn tick_at(
        &mut self,
        frames: &crate::robot::dynamics::Frames,
        state: &ArmState,
        measured: &Vector6<f64>,
        target: &Target,
        dt: f64,
    ) -> Result<Command, ControlError> {
        check_finite(state, measured)?;
        let qd = state.qd.as_slice();
        let task = self.task_dynamics(frames, qd, &target.task_frame)?;

        // The ingredients of the law (docs/method.md §11.14); cases 2–4 decouple otherwise.
        let law = self.policy.law();
        // Without the virtual targets (the no-separation ablation, eq. 9) the motion loop
        // works on the raw reference on every axis, so along an unknown slope the position
        // spring and orientation PD fight the force loop (docs/method.md §11.5). With them,
        // eq. (9) and case 1 coincide (S Ẍ_po = 0).
        let separate = law.is_none_or(|l| l.virtual_targets);
        let (p_hat_c, r_hat_c) = virtual_targets(&task, target, separate);
        let rc = target.task_frame.to_rotation_matrix();
        let virtual_pose = Isometry3::from_parts(
            (rc * p_hat_c).into(),
            UnitQuaternion::from_rotation_matrix(&(rc * r_hat_c)),
        );
        let s = switching::s_vector(&target.switching);
        let xd = task.jc * state.qd;
        let motion = self.impedance_acceleration(&task, target, &p_hat_c, &r_hat_c, &xd, &s, separate);
        let xdd_po = motion.xdd_po;

        // eq. (10), line 6: force/moment loop (docs/method.md §10), PI for the laws that
        // switch it on.
        self.force_loop.proportional = if law.is_some_and(|l| l.force_pi) {
            force::PI_PROPORTIONAL
        } else {
            0.0
        };
        let f_fm = self
            .force_loop
            .update(&target.wrench, measured, &s, &xd, &self.gains, dt);
        let force_command = s.component_mul(&f_fm);
        let (mut tau, wrench, virtual_q, ik_residual) = match law {
            None => {
                let (virtual_q, ik_residual) = self.ik_step(&state.q, &virtual_pose)?;
                // Γ = H + F̂_d; friction compensated once, in force units (docs/method.md §11.1).
                let gamma = task.h + target.friction;
                let wrench = policy::control_wrench(self.policy, &task.lambda, &s, &f_fm, &xdd_po, &gamma).ok_or(
                    ControlError::NotInvertible {
                        what: "the constrained block of the task inertia (Λ̄, eq. 10)",
                    },
                )?;
                // τ = Jᵀ F.
                (task.jc.transpose() * wrench, wrench, virtual_q, ik_residual)
            }
            Some(law) => {
                let input = baseline::BaselineInput {
                    task: &task,
                    frames,
                    q: &state.q,
                    qd: &state.qd,
                    s: &s,
                    force_command: &force_command,
                    friction: &target.friction,
                    motion: &motion,
                    xd: &xd,
                    virtual_pose: &virtual_pose,
                };
                let out = self.law_torque(&law, &input)?;
                (out.tau, out.wrench, out.virtual_q, out.ik_residual)
            }
        };
        // The controller checks its own output: nothing non-finite reaches the arm.
        if tau.iter().any(|t| !t.is_finite()) {
            return Err(ControlError::NonFinite {
                what: "the commanded joint torque",
            });
        }
        // Clipped to the effort limits; a saturated arm cannot follow the force loop, so its
        // integral waits (anti-windup).
        let saturated = self.saturate(&mut tau);
        self.force_loop.frozen = saturated.iter().any(|s| *s);
        Ok(Command {
            tau,
            saturated,
            wrench,
            force_command,
            virtual_pose,
            virtual_q,
            ik_residual,
            condition: task.condition,
            xdd_po,
            pose: task.pose,
        })
    }

    /// The arm seen in the task frame (axes of the constrained space, origin at the TCP):
    /// `J_c`, `Λ` and `H` of eq. (8) (docs/method.md §7).
    fn task_dynamics(
        &self,
        frames: &crate::robot::dynamics::Frames,
        qd: &[f64],
        task_frame: &UnitQuaternion<f64>,
    ) -> Result<TaskDynamics, ControlError> {
        let (jac, pose) = self.model.jacobian(frames, &self.tool);
        // `C q̇ + g` and `J̇ q̇` share one Newton–Euler forward pass.
        let (rigid, jdot_qd) = self.model.bias_terms(frames, qd, &GRAVITY, &pose.translation.vector);
        let (m, h) = self.with_actuators(frames, rigid, qd);
        let m_inv =
            crate::robot::dynamics::mass_matrix_inverse(&m, self.model.dof()).ok_or(ControlError::BadMassMatrix)?;
        let rct = task_frame.to_rotation_matrix().transpose();
        let mut rt = Matrix6::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0).copy_from(rct.matrix());
        rt.fixed_view_mut::<3, 3>(3, 3).copy_from(rct.matrix());
        let jc: Jacobian = rt * jac;
        let n = self.model.dof();
        let exact = || crate::robot::condition::manipulability(&jc, n).1;
        let condition = if self.exact_condition {
            // A logged run's value, from the eigenvalues of J Jᵀ where they prove the arm is
            // clear of the threshold (they agree with the SVD to 1e-8 there), else the SVD's:
            // the stop falls on the same tick as with the SVD alone.
            match crate::robot::condition::condition_from_eigenvalues(&jc, n) {
                Some(k) if k <= SINGULAR_CONDITION * (1.0 - 1e-6) => k,
                _ => exact(),
            }
        } else {
            match crate::robot::condition::condition_bound(&jc, n) {
                Some(bound) if bound <= SINGULAR_CONDITION => bound,
                _ => exact(),
            }
        };
        if condition > SINGULAR_CONDITION {
            return Err(ControlError::Singular { condition });
        }
        let (lambda, _) = task_inertia(&jc, &m_inv).ok_or(ControlError::Singular { condition })?;
        // eq. (8): H = Λ (J M⁻¹ h − J̇q̇), gravity and joint damping included.
        let bias = rt * jdot_qd;
        let hc = lambda * (jc * (m_inv * h) - bias);
        Ok(TaskDynamics {
            jc,
            rt,
            rct,
            lambda,
            h: hc,
            pose,
            p_c: rct * pose.translation.vector,
            r_c: rct * pose.rotation.to_rotation_matrix(),
            condition,
        })
    }

    /// eq. (6): one warm-started damped Newton–Raphson step towards the virtual target
    /// (docs/method.md §11.11). Returns the joint angles and the pose residual; a step that
    /// cannot be computed (`JᵀJ + λI` not invertible, which only a non-finite pose causes) is
    /// an error, never a silent zero step.
    fn ik_step(&mut self, q: &JointVector, virtual_pose: &Isometry3<f64>) -> Result<(JointVector, f64), ControlError> {
        let mut vq = self.virtual_q.unwrap_or(*q);
        let vf = self.model.kinematic_frames(vq.as_slice());
        let (vj, vpose) = self.model.jacobian(&vf, &self.tool);
        let ve = pose_error(virtual_pose, &vpose);
        let dq = dls_step_n(&vj, &ve, 0.5 * ve.norm_squared() + 1e-9, self.model.dof())
            .filter(|dq| dq.iter().all(|v| v.is_finite()))
            .ok_or(ControlError::NotInvertible {
                what: "the damped least-squares step of the IK (eq. 6)",
            })?;
        for i in 0..self.model.dof() {
            vq[i] = (vq[i] + dq[i]).clamp(self.model.joints[i].lower, self.model.joints[i].upper);
        }
        self.virtual_q = Some(vq);
        Ok((vq, ve.amax()))
    }

    /// eq. (10), line 5, with the derivative orders fixed and `F̂_d` moved to Γ
    /// (docs/method.md §9): `Ẍ_po = Ẍ_por + M⁻¹ (C (Ẋ_por − Ẋ) + K (X̂_ref − X))`, task frame.
    #[allow(clippy::too_many_arguments)]
    fn impedance_acceleration(
        &self,
        task: &TaskDynamics,
        target: &Target,
        p_hat_c: &Vector3<f64>,
        r_hat_c: &Rotation3<f64>,
        xd: &Vector6<f64>,
        s: &Vector6<f64>,
        separate: bool,
    ) -> MotionLoop {
        let (p_c, r_c) = (&task.p_c, &task.r_c);
        // Through a quaternion: Rotation3's own axis-angle takes acos of a trace that rounding
        // can push past 3 (NaN).
        let e_rot: Vector3<f64> = UnitQuaternion::from_rotation_matrix(&(r_hat_c * r_c.transpose())).scaled_axis();
        let err = Vector6::new(
            p_hat_c.x - p_c.x,
            p_hat_c.y - p_c.y,
            p_hat_c.z - p_c.z,
            e_rot.x,
            e_rot.y,
            e_rot.z,
        );
        // Along selected axes the virtual target moves with the tool (eqs. 4, 5).
        let (sel, free) = if separate {
            (*s, Vector6::repeat(1.0) - s)
        } else {
            (Vector6::zeros(), Vector6::repeat(1.0))
        };
        let xd_por = free.component_mul(&(task.rt * target.velocity)) + sel.component_mul(xd);
        let xdd_por = free.component_mul(&(task.rt * target.acceleration));
        let g = &self.gains;
        let mut xdd_po = Vector6::zeros();
        let mut xdd_fb = Vector6::zeros();
        for i in 0..6 {
            xdd_fb[i] = (g.damping[i] * (xd_por[i] - xd[i]) + g.stiffness[i] * err[i]) / g.inertia[i];
            xdd_po[i] = xdd_por[i] + xdd_fb[i];
        }
        MotionLoop {
            xdd_po,
            xdd_fb,
            xdd_ref: xdd_por,
            error: err,
            xd_ref: xd_por,
        }
    }
}

/// The arm in the task frame at one tick.
struct TaskDynamics {
    /// Jacobian with task-frame rows.
    jc: Jacobian,
    /// World → task frame, for 6-vectors, and for 3-vectors.
    rt: Matrix6<f64>,
    rct: Rotation3<f64>,
    /// Task-space inertia Λ and bias force H (eq. 8).
    lambda: Matrix6<f64>,
    h: Vector6<f64>,
    /// The TCP pose, world, and in task coordinates (`R_cᵀ p`, `R_cᵀ R`; docs/method.md §2):
    /// what the virtual targets (eqs. 4, 5) and the motion loop's error both read.
    pose: Isometry3<f64>,
    p_c: Vector3<f64>,
    r_c: Rotation3<f64>,
    condition: f64,
}

/// The controller acts on nothing that is not a finite number.
fn check_finite(state: &ArmState, measured: &Vector6<f64>) -> Result<(), ControlError> {
    if state.q.iter().chain(state.qd.iter()).any(|v| !v.is_finite()) {
        return Err(ControlError::NonFinite {
            what: "the joint state",
        });
    }
    if measured.iter().any(|v| !v.is_finite()) {
        return Err(ControlError::NonFinite {
            what: "the force/torque sensor reading",
        });
    }
    Ok(())
}

/// eqs. (4), (5) (docs/method.md §5, §6): the virtual target in task coordinates — or the
/// raw reference when the separation is off (the no-separation ablation).
fn virtual_targets(task: &TaskDynamics, target: &Target, separate: bool) -> (Vector3<f64>, Rotation3<f64>) {
    let p_ref_c = task.rct * target.pose.translation.vector;
    let r_ref_c = task.rct * target.pose.rotation.to_rotation_matrix();
    if separate {
        (
            virtual_target::position(&target.switching, &p_ref_c, &task.p_c),
            virtual_target::orientation(&target.switching, &r_ref_c, &task.r_c),
        )
    } else {
        (p_ref_c, r_ref_c)
    }
}

/// The motion loop of one tick, task frame.
pub(crate) struct MotionLoop {
    /// `Ẍ_po` of eq. (10), line 5, and its two parts: the impedance feedback
    /// `M⁻¹ (C (Ẋ_por − Ẋ) + K (X̂_ref − X))` and the reference acceleration `Ẍ_por`.
    xdd_po: Vector6<f64>,
    xdd_fb: Vector6<f64>,
    xdd_ref: Vector6<f64>,
    /// Pose error to the virtual target (or the raw reference) and the reference twist.
    error: Vector6<f64>,
    xd_ref: Vector6<f64>,
}
