//! The baselines the policies are compared with (docs/method.md §11.5, §11.6): hybrid
//! control laws a practitioner would use, on the same force loop, friction compensation
//! and virtual targets, tuned to the same closed-loop behaviour on the motion axes.
//!
//! - `raibert_craig` — kinematic hybrid control (Raibert & Craig 1981):
//!   `τ = Jᵀ [S F_fm + (I−S)(K_rc e + C_rc (Ẋ_r − Ẋ)) + F̂_d] + g`, no task inertia.
//! - `joint_hybrid` — the patent's own architecture (Fig. 5, eq. 7) without its
//!   decoupling: the virtual target through the IK of eq. (6) to joint targets `Θ̂_ref`, a
//!   joint-space PD towards them, plus `Jᵀ (S F_fm + F̂_d)`, gravity and joint damping:
//!   `τ = Jᵀ (S F_fm + F̂_d) + K_q (Θ̂_ref − q) + D_q (Θ̂̇_ref − q̇) + g + D q̇`.
//!
//! **Equal footing.** Gains in different spaces cannot be "the same numbers": each law gets
//! the stiffness and damping that give its motion axes the closed-loop behaviour the
//! impedance `M, C, K` gives case 1 at the step's start pose: `K_rc = Λ₀ M⁻¹ K`,
//! `C_rc = Λ₀ M⁻¹ C` and `K_q = J₀ᵀ Λ₀ M⁻¹ K J₀`, `D_q = J₀ᵀ Λ₀ M⁻¹ C J₀`, with `Λ₀`, `J₀`
//! taken at the first tick of the step.

use super::{ControlError, Controller, TaskDynamics};
use crate::robot::dynamics::{Frames, Jacobian, JointMatrix, JointVector, GRAVITY, MAX_DOF};
use crate::robot::ik::{dls_step, pose_error};
use nalgebra::{Isometry3, Matrix6, Vector6};

/// IK residual (m, rad) above which `joint_hybrid` refuses to servo to its joint target.
pub const IK_STOP_RESIDUAL: f64 = 1e-3;
/// Newton–Raphson iterations per tick for `joint_hybrid`'s joint target (warm-started).
const IK_ITERATIONS: usize = 20;

/// The motion gains of the baselines, fixed at the start of a step.
#[derive(Clone, Copy, Debug)]
pub struct Footing {
    /// `Λ₀ M⁻¹ K` and `Λ₀ M⁻¹ C`, task frame.
    pub k_task: Matrix6<f64>,
    pub c_task: Matrix6<f64>,
    /// `J₀ᵀ Λ₀ M⁻¹ K J₀` and `J₀ᵀ Λ₀ M⁻¹ C J₀`.
    pub k_joint: JointMatrix,
    pub d_joint: JointMatrix,
}

impl Footing {
    pub(super) fn at(task: &TaskDynamics, stiffness: &[f64; 6], damping: &[f64; 6], inertia: &[f64; 6]) -> Self {
        let per_mass = |g: &[f64; 6]| Matrix6::from_fn(|i, j| if i == j { g[i] / inertia[i] } else { 0.0 });
        let k_task = task.lambda * per_mass(stiffness);
        let c_task = task.lambda * per_mass(damping);
        let j: &Jacobian = &task.jc;
        Footing {
            k_task,
            c_task,
            k_joint: j.transpose() * k_task * j,
            d_joint: j.transpose() * c_task * j,
        }
    }
}

/// What a baseline law needs of the tick.
pub(super) struct BaselineInput<'a> {
    pub task: &'a TaskDynamics,
    pub frames: &'a Frames,
    pub q: &'a JointVector,
    pub qd: &'a JointVector,
    /// `S`, `S F_fm` and `F̂_d`, task frame.
    pub s: &'a Vector6<f64>,
    pub force_command: &'a Vector6<f64>,
    pub friction: &'a Vector6<f64>,
    /// Pose error to the virtual target, the reference twist of the motion loop, and the
    /// measured twist, task frame.
    pub error: &'a Vector6<f64>,
    pub xd_ref: &'a Vector6<f64>,
    pub xd: &'a Vector6<f64>,
    pub virtual_pose: &'a Isometry3<f64>,
}

/// A baseline's torques and what it reports.
pub(super) struct BaselineOutput {
    pub tau: JointVector,
    /// The task-frame wrench the law commands directly (`S F_fm` plus motion and friction).
    pub wrench: Vector6<f64>,
    pub virtual_q: JointVector,
    pub ik_residual: f64,
}

impl Controller {
    /// Gravity torques `g(q)` (rigid bodies and the payload).
    fn gravity(&self, frames: &Frames) -> JointVector {
        let n = self.model.dof();
        self.model
            .rnea(frames, &[0.0; MAX_DOF][..n], &[0.0; MAX_DOF][..n], &GRAVITY)
    }

    /// Raibert–Craig: the motion error filtered by `I − S` through a task-space spring and
    /// damper, no task inertia, gravity compensated in joint space.
    pub(super) fn raibert_craig(&self, footing: &Footing, x: &BaselineInput) -> BaselineOutput {
        let motion = Vector6::repeat(1.0) - x.s;
        let spring = footing.k_task * x.error + footing.c_task * (x.xd_ref - x.xd);
        let wrench = x.force_command + motion.component_mul(&spring) + x.friction;
        let tau = x.task.jc.transpose() * wrench + self.gravity(x.frames);
        BaselineOutput {
            tau,
            wrench,
            virtual_q: *x.q,
            ik_residual: 0.0,
        }
    }

    /// Joint-space hybrid control: IK of the virtual target (eq. 6, iterated to
    /// convergence from the last tick's solution), a joint PD towards it, and the force
    /// command through `Jᵀ` (eq. 7). A target the IK cannot reach stops the arm.
    pub(super) fn joint_hybrid(
        &mut self,
        footing: &Footing,
        x: &BaselineInput,
    ) -> Result<BaselineOutput, ControlError> {
        let n = self.model.dof();
        let mut vq = self.virtual_q.unwrap_or(*x.q);
        let mut residual = f64::INFINITY;
        for _ in 0..IK_ITERATIONS {
            let vf = self.model.frames(vq.as_slice());
            let (vj, vpose) = self.model.jacobian(&vf, &self.tool);
            let e = pose_error(x.virtual_pose, &vpose);
            residual = e.amax();
            if residual < 1e-10 {
                break;
            }
            let dq = dls_step(&vj, &e, 1e-6).ok_or(ControlError::Singular {
                condition: f64::INFINITY,
            })?;
            for i in 0..n {
                vq[i] = (vq[i] + dq[i]).clamp(self.model.joints[i].lower, self.model.joints[i].upper);
            }
        }
        if residual > IK_STOP_RESIDUAL {
            return Err(ControlError::IkNotConverged { residual });
        }
        self.virtual_q = Some(vq);
        // The joint rates that realise the reference twist (damped least squares).
        let qd_ref = dls_step(&x.task.jc, x.xd_ref, 1e-6).unwrap_or_else(JointVector::zeros);
        let wrench = x.force_command + x.friction;
        let mut tau = x.task.jc.transpose() * wrench
            + footing.k_joint * (vq - x.q)
            + footing.d_joint * (qd_ref - x.qd)
            + self.gravity(x.frames);
        for i in 0..n {
            tau[i] += self.joint_damping[i] * x.qd[i];
        }
        Ok(BaselineOutput {
            tau,
            wrench,
            virtual_q: vq,
            ik_residual: residual,
        })
    }
}

impl Controller {
    /// The baselines' equal-footing gains for a step that starts at rest at joint angles
    /// `q` in a task frame with axes `task_frame`: what their first tick would fix.
    pub fn footing_at(
        &self,
        q: &JointVector,
        task_frame: &nalgebra::UnitQuaternion<f64>,
    ) -> Result<Footing, ControlError> {
        let frames = self.model.frames(q.as_slice());
        let at_rest = [0.0; MAX_DOF];
        let task = self.task_dynamics(&frames, &at_rest[..self.model.dof()], task_frame)?;
        let g = &self.gains;
        Ok(Footing::at(&task, &g.stiffness, &g.damping, &g.inertia))
    }
}
