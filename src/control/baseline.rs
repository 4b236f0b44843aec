//! The laws of the ablation space (docs/method.md §11.14) — case 1 and the baselines it is
//! compared with are named points of it — on the same force loop, friction compensation
//! and virtual targets, tuned to the same closed-loop behaviour on the motion axes.
//!
//! - task space, gains tracked (case 1's arithmetic): `F = S F_fm + P Λ(I−S) Ẍ + Γ`, with
//!   `Ẍ = Ẍ_po` (feed-forward on) or its impedance feedback alone, `P = I − S` when the
//!   filter after `Λ` is on, `Γ = H + F̂_d` (feed-forward on) or `F̂_d` plus `g` in joint
//!   space (off). Case 1 is the point (tracked, feed-forward, no filter, virtual targets).
//! - task space, gains frozen (Raibert & Craig 1981, kinematic hybrid control):
//!   `F = S F_fm + P [K₀ e + C₀ (Ẋ_r − Ẋ) (+ Λ(I−S)Ẍ_r)] + F̂_d (+ H)`, `τ = Jᵀ F (+ g)`.
//!   Raibert–Craig is the point (frozen, no feed-forward, filter on).
//! - joint space (the patent's Fig. 5): the virtual target through the IK of eq. (6) to
//!   joint targets `Θ̂_ref`, a joint PD towards them, plus `Jᵀ (S F_fm + F̂_d)` and either
//!   `g + D q̇` (joint-hybrid) or the computed-torque feed-forward `Jᵀ(P Λ(I−S)Ẍ_r + H)`,
//!   which equals `M q̈_ref + h` for a square, regular `J` (computed-torque joint-hybrid).
//!
//! **Equal footing.** Gains in different spaces cannot be "the same numbers": each law gets
//! the stiffness and damping that give its motion axes the closed-loop behaviour the
//! impedance `M, C, K` gives case 1: `K_rc = Λ M⁻¹ K`, `C_rc = Λ M⁻¹ C` and
//! `K_q = Jᵀ P Λ M⁻¹ K J`, `D_q = Jᵀ P Λ M⁻¹ C J`, with `Λ`, `J` taken at the step's first
//! tick (frozen) or at every tick (tracked).

use super::{ControlError, Controller, TaskDynamics};
use crate::plan::{Law, Space};
use crate::robot::dynamics::{Frames, Jacobian, JointMatrix, JointVector, GRAVITY, MAX_DOF};
use crate::robot::ik::{dls_step, pose_error};
use nalgebra::{Isometry3, Matrix6, Vector6};

/// IK residual (m, rad) above which `joint_hybrid` refuses to servo to its joint target.
pub const IK_STOP_RESIDUAL: f64 = 1e-3;
/// Newton–Raphson iterations per tick for `joint_hybrid`'s joint target (warm-started).
const IK_ITERATIONS: usize = 20;

/// The equal-footing motion gains at one pose (the step's first tick when frozen).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footing {
    /// `Λ₀ M⁻¹ K` and `Λ₀ M⁻¹ C`, task frame.
    pub k_task: Matrix6<f64>,
    pub c_task: Matrix6<f64>,
    /// `J₀ᵀ Λ₀ M⁻¹ K J₀` and `J₀ᵀ Λ₀ M⁻¹ C J₀`.
    pub k_joint: JointMatrix,
    pub d_joint: JointMatrix,
}

impl Footing {
    /// `filter`: the motion axes `I − S` whose rows the joint gains keep (the filter after
    /// `Λ`); `diagonal`: keep only the joint gains' diagonal (a decentralised joint PD).
    pub(super) fn at(
        task: &TaskDynamics,
        gains: &crate::plan::Gains,
        filter: Option<&Vector6<f64>>,
        diagonal: bool,
    ) -> Self {
        let inertia = &gains.inertia;
        let per_mass = |g: &[f64; 6]| Matrix6::from_fn(|i, j| if i == j { g[i] / inertia[i] } else { 0.0 });
        let k_task = task.lambda * per_mass(&gains.stiffness);
        let c_task = task.lambda * per_mass(&gains.damping);
        let j: &Jacobian = &task.jc;
        let rows = |m: &Matrix6<f64>| match filter {
            Some(p) => Matrix6::from_diagonal(p) * m,
            None => *m,
        };
        let mut k_joint = j.transpose() * rows(&k_task) * j;
        let mut d_joint = j.transpose() * rows(&c_task) * j;
        if diagonal {
            k_joint = JointMatrix::from_diagonal(&k_joint.diagonal());
            d_joint = JointMatrix::from_diagonal(&d_joint.diagonal());
        }
        Footing {
            k_task,
            c_task,
            k_joint,
            d_joint,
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
    /// The motion loop (pose error to the virtual target, reference twist, `Ẍ_po` and its
    /// parts) and the measured twist, task frame.
    pub motion: &'a super::MotionLoop,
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

    /// The equal-footing gains of `law` at this tick: the ones fixed at the step's first
    /// tick (frozen), or recomputed (tracked).
    fn footing_for(&mut self, law: &Law, x: &BaselineInput) -> Footing {
        let motion = Vector6::repeat(1.0) - x.s;
        let filter = (law.filter && law.space == Space::Joint).then_some(&motion);
        let diagonal = law.diagonal && law.space == Space::Joint;
        let g = &self.gains;
        let at = || Footing::at(x.task, g, filter, diagonal);
        if law.tracked {
            at()
        } else {
            *self.footing.get_or_insert_with(at)
        }
    }

    /// The torques of a point of the ablation space (docs/method.md §11.14).
    pub(super) fn law_torque(&mut self, law: &Law, x: &BaselineInput) -> Result<BaselineOutput, ControlError> {
        match (law.space, law.tracked) {
            (Space::Task, true) => self.task_tracked(law, x),
            (Space::Task, false) => {
                let footing = self.footing_for(law, x);
                Ok(self.task_frozen(law, &footing, x))
            }
            (Space::Joint, _) => {
                let footing = self.footing_for(law, x);
                self.joint_space(law, &footing, x)
            }
        }
    }

    /// `P Λ (I−S) Ẍ_r + H`: the model feed-forward of the task and joint forms (the
    /// reference acceleration is zero on the selected axes already when the virtual
    /// targets are on; without them it is the raw reference's on every axis).
    fn feedforward(law: &Law, x: &BaselineInput) -> Vector6<f64> {
        let inertial = x.task.lambda * x.motion.xdd_ref;
        let motion = Vector6::repeat(1.0) - x.s;
        let filtered = if law.filter {
            motion.component_mul(&inertial)
        } else {
            inertial
        };
        filtered + x.task.h
    }

    /// Task space, gains `Λ(q) M⁻¹ K` tracked, in case 1's arithmetic:
    /// `F = S F_fm + P Λ (I−S) Ẍ + Γ` (eq. 10, case 1, when `P = I` and `Ẍ = Ẍ_po`). Reports
    /// the one-step IK of the virtual target (eq. 6), like the decoupling policies.
    fn task_tracked(&mut self, law: &Law, x: &BaselineInput) -> Result<BaselineOutput, ControlError> {
        let (virtual_q, ik_residual) = self.ik_step(x.q, x.virtual_pose)?;
        let motion = Vector6::repeat(1.0) - x.s;
        let acc = if law.feedforward {
            x.motion.xdd_po
        } else {
            x.motion.xdd_fb
        };
        // Λ(I−S) Ẍ_po; without the virtual targets, Λ Ẍ_po on every axis (eq. 9).
        let mut lam = if law.virtual_targets {
            x.task.lambda * motion.component_mul(&acc)
        } else {
            x.task.lambda * acc
        };
        if law.filter {
            lam = motion.component_mul(&lam);
        }
        // Γ = H + F̂_d; friction compensated once, in force units (docs/method.md §11.1).
        let gamma = if law.feedforward {
            x.task.h + x.friction
        } else {
            *x.friction
        };
        let wrench = x.force_command + lam + gamma;
        let mut tau = x.task.jc.transpose() * wrench;
        if !law.feedforward {
            tau += self.gravity(x.frames);
        }
        Ok(BaselineOutput {
            tau,
            wrench,
            virtual_q,
            ik_residual,
        })
    }

    /// Task space, gains frozen at the step's first tick (Raibert–Craig's arithmetic): the
    /// motion error through the spring `K₀ = Λ₀ M⁻¹ K` and damper `C₀`, filtered by `I − S`
    /// when the filter is on, plus the feed-forward `Λ(q)(I−S)Ẍ_r + H(q)` when it is on,
    /// else gravity in joint space.
    fn task_frozen(&self, law: &Law, footing: &Footing, x: &BaselineInput) -> BaselineOutput {
        let motion = Vector6::repeat(1.0) - x.s;
        let m = x.motion;
        let mut spring = footing.k_task * m.error + footing.c_task * (m.xd_ref - x.xd);
        if law.feedforward {
            spring += x.task.lambda * m.xdd_ref;
        }
        let filtered = if law.filter {
            motion.component_mul(&spring)
        } else {
            spring
        };
        let mut wrench = x.force_command + filtered + x.friction;
        if law.feedforward {
            wrench += x.task.h;
        }
        let mut tau = x.task.jc.transpose() * wrench;
        if !law.feedforward {
            tau += self.gravity(x.frames);
        }
        BaselineOutput {
            tau,
            wrench,
            virtual_q: *x.q,
            ik_residual: 0.0,
        }
    }

    /// Joint space (the patent's Fig. 5): IK of the virtual target (eq. 6, iterated to
    /// convergence from the last tick's solution), a joint PD towards it, the force command
    /// through `Jᵀ` (eq. 7), and `g + D q̇` or the computed-torque feed-forward. A target the
    /// IK cannot reach stops the arm.
    fn joint_space(&mut self, law: &Law, footing: &Footing, x: &BaselineInput) -> Result<BaselineOutput, ControlError> {
        let n = self.model.dof();
        let mut vq = self.virtual_q.unwrap_or(*x.q);
        let mut residual = f64::INFINITY;
        for _ in 0..IK_ITERATIONS {
            let vf = self.model.kinematic_frames(vq.as_slice());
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
        let qd_ref = dls_step(&x.task.jc, &x.motion.xd_ref, 1e-6).unwrap_or_else(JointVector::zeros);
        let mut wrench = x.force_command + x.friction;
        let mut tau = x.task.jc.transpose() * wrench + footing.k_joint * (vq - x.q) + footing.d_joint * (qd_ref - x.qd);
        if law.feedforward {
            // Jᵀ(Λ (I−S) Ẍ_r + H) = M q̈_ref + h with q̈_ref = J⁻¹((I−S) Ẍ_r − J̇q̇).
            let ff = Self::feedforward(law, x);
            tau += x.task.jc.transpose() * ff;
            wrench += ff;
        } else {
            tau += self.gravity(x.frames);
            for i in 0..n {
                tau[i] += self.joint_damping[i] * x.qd[i];
            }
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
        Ok(Footing::at(&task, &self.gains, None, false))
    }
}

/// Each switch of the ablation space changes the law it names and nothing else
/// (docs/method.md §11.14).
#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::control::{ArmState, Command, Target};
    use crate::plan::{Policy, Switching};
    use crate::robot::RobotModel;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    fn controller() -> Controller {
        let model = RobotModel::from_urdf_str(crate::bundled::RPY6_URDF, None).unwrap();
        let arm: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
        let damp: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
        Controller::new(model, Isometry3::translation(0.0, 0.0, 0.045), &arm, &damp)
    }

    /// The wipe's switching: force along z, moments about x and y.
    fn switching() -> Switching {
        Switching::from_selected([false, false, true], [true, true, false])
    }

    /// Moving, off the reference on every axis, accelerating: every term is non-zero.
    fn state(k: f64) -> ArmState {
        let q = [-0.44 + k, 1.0, 0.99, -0.86 + k, -0.6, 0.76];
        ArmState {
            q: JointVector::from_column_slice(&[q[0], q[1], q[2], q[3], q[4], q[5], 0.0]),
            qd: JointVector::from_column_slice(&[0.1, -0.05, 0.08, 0.2, -0.1, 0.15, 0.0]),
        }
    }

    fn target(c: &Controller, st: &ArmState) -> Target {
        let pose = c.model.tip_pose(st.q.as_slice()) * c.tool;
        let offset = Isometry3::from_parts(
            Translation3::new(0.001, -0.002, 0.0015),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.004, -0.003, 0.006)),
        );
        Target {
            task_frame: UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
            pose: offset * pose,
            velocity: Vector6::new(0.01, 0.2, -0.01, 0.02, 0.01, -0.03),
            acceleration: Vector6::new(0.5, 3.0, -0.4, 0.3, -0.2, 0.4),
            switching: switching(),
            wrench: Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0),
            friction: Vector6::new(0.0, 3.0, 0.0, 0.0, 0.0, 0.0),
        }
    }

    fn measured() -> Vector6<f64> {
        Vector6::new(0.1, 0.2, 9.0, 0.01, -0.02, 0.003)
    }

    /// The first tick of a step with `law` at `st`.
    fn first_tick(law: Law, st: &ArmState) -> Command {
        let mut c = controller();
        c.set_policy(Policy::from_law(law));
        let t = target(&c, st);
        c.tick(st, &measured(), &t, 1e-3).unwrap()
    }

    fn close(a: &JointVector, b: &JointVector, tol: f64) -> bool {
        (a - b).amax() <= tol * (1.0 + a.amax().max(b.amax()))
    }

    /// The arm's `Λ`, `H`, `J` and `g` at `st`, from the controller's own model.
    fn model_terms(st: &ArmState) -> (Matrix6<f64>, Vector6<f64>, Jacobian, JointVector, Matrix6<f64>) {
        let c = controller();
        let t = target(&c, st);
        let frames = c.model.frames(st.q.as_slice());
        let task = c.task_dynamics(&frames, st.qd.as_slice(), &t.task_frame).unwrap();
        (task.lambda, task.h, task.jc, c.gravity(&frames), task.rt)
    }

    #[test]
    fn tracked_gains_equal_frozen_gains_at_the_steps_first_tick_and_differ_later() {
        let (st0, st1) = (state(0.0), state(0.3));
        for law in Law::all().into_iter().filter(|l| !l.tracked) {
            let tracked = Law { tracked: true, ..law };
            let (a, b) = (first_tick(law, &st0), first_tick(tracked, &st0));
            // Joint space computes the same gains by the same arithmetic; task space in two
            // arithmetic forms (Raibert–Craig's K₀e + C₀ė, case 1's Λ(I−S)Ẍ_po).
            let tol = if law.space == Space::Joint { 0.0 } else { 1e-9 };
            assert!(
                close(&a.tau, &b.tau, tol),
                "{}: {} vs {}",
                law.systematic_name(),
                a.tau,
                b.tau
            );
            // A later tick at another pose: frozen keeps the first tick's gains.
            let mut c = controller();
            c.set_policy(Policy::from_law(law));
            let t0 = target(&c, &st0);
            c.tick(&st0, &measured(), &t0, 1e-3).unwrap();
            let t1 = target(&c, &st1);
            let later = c.tick(&st1, &measured(), &t1, 1e-3).unwrap();
            let mut d = controller();
            d.set_policy(Policy::from_law(tracked));
            d.tick(&st0, &measured(), &t0, 1e-3).unwrap();
            let later_tracked = d.tick(&st1, &measured(), &t1, 1e-3).unwrap();
            assert!(
                !close(&later.tau, &later_tracked.tau, 1e-6),
                "{}: frozen gains must differ from tracked ones at another pose",
                law.systematic_name()
            );
            // A new step (reset) freezes the gains anew at its own first tick.
            c.reset();
            let again = c.tick(&st1, &measured(), &t1, 1e-3).unwrap();
            assert!(close(&again.tau, &first_tick(tracked, &st1).tau, tol.max(1e-9)));
        }
    }

    #[test]
    fn feedforward_off_removes_exactly_the_model_terms() {
        let st = state(0.0);
        let (lambda, h, jc, g, rt) = model_terms(&st);
        let c = controller();
        let t = target(&c, &st);
        let s = crate::control::switching::s_vector(&t.switching);
        let motion = Vector6::repeat(1.0) - s;
        let mut damping = JointVector::zeros();
        for i in 0..c.model.dof() {
            damping[i] = c.joint_damping[i] * st.qd[i];
        }
        for law in Law::all().into_iter().filter(|l| l.feedforward) {
            let off = Law {
                feedforward: false,
                ..law
            };
            let (a, b) = (first_tick(law, &st), first_tick(off, &st));
            // Ẍ_ref on the motion axes (virtual targets) or on every axis (raw reference).
            let acc = rt * t.acceleration;
            let xdd_ref = if law.virtual_targets {
                motion.component_mul(&acc)
            } else {
                acc
            };
            let mut inertial = lambda * xdd_ref;
            if law.filter {
                inertial = motion.component_mul(&inertial);
            }
            let statics = match law.space {
                Space::Task => g,
                Space::Joint => g + damping,
            };
            let expected = jc.transpose() * (inertial + h) - statics;
            assert!(
                close(&(a.tau - b.tau), &expected, 1e-9),
                "{}: {} vs {}",
                law.systematic_name(),
                a.tau - b.tau,
                expected
            );
            assert_eq!(a.force_command, b.force_command, "the force loop is not touched");
        }
    }

    #[test]
    fn the_filter_removes_exactly_the_motion_wrenchs_rows_on_the_force_and_moment_axes() {
        let st = state(0.0);
        let (lambda, _, _, _, _) = model_terms(&st);
        let s = crate::control::switching::s_vector(&switching());
        let motion = Vector6::repeat(1.0) - s;
        for law in Law::all()
            .into_iter()
            .filter(|l| !l.filter && l.space == Space::Task && l.virtual_targets)
        {
            let on = Law { filter: true, ..law };
            let (a, b) = (first_tick(law, &st), first_tick(on, &st));
            let diff = a.wrench - b.wrench;
            assert!(
                motion.component_mul(&diff).amax() < 1e-9,
                "{}: motion rows",
                law.systematic_name()
            );
            if law.tracked && law.feedforward {
                // What is removed: S Λ (I−S) Ẍ_po, the coupling rows of case 1's motion term.
                let coupling = s.component_mul(&(lambda * motion.component_mul(&a.xdd_po)));
                assert!(
                    (diff - coupling).amax() < 1e-9,
                    "{}: {diff} vs {coupling}",
                    law.systematic_name()
                );
            }
            assert!(
                s.component_mul(&diff).amax() > 1e-3,
                "{}: the rows carry coupling",
                law.systematic_name()
            );
            assert_eq!(a.force_command, b.force_command);
        }
        // Joint space: the joint gains keep the motion rows of Λ M⁻¹ K only.
        let c = controller();
        let t = target(&c, &st);
        let frames = c.model.frames(st.q.as_slice());
        let task = c.task_dynamics(&frames, st.qd.as_slice(), &t.task_frame).unwrap();
        let full = Footing::at(&task, &c.gains, None, false);
        let filtered = Footing::at(&task, &c.gains, Some(&motion), false);
        let expected = task.jc.transpose() * (Matrix6::from_diagonal(&motion) * full.k_task) * task.jc;
        assert!((filtered.k_joint - expected).amax() < 1e-9 * expected.amax());
        assert!((filtered.k_joint - full.k_joint).amax() > 1e-3);
        assert_eq!(filtered.k_task, full.k_task);
        // And the joint-space laws use them: the torques with and without the filter differ
        // by `Jᵀ S X` alone — seen through `J⁻ᵀ`, nothing on the motion axes, something on
        // the force and moment axes (the joint PD's coupling rows, and `S Λ Ẍ_r` with the
        // model). Without this a law could ignore the switch and the gains test still pass.
        let jt_inv = task.jc.fixed_view::<6, 6>(0, 0).transpose().try_inverse().unwrap();
        for law in Law::all()
            .into_iter()
            .filter(|l| !l.filter && l.space == Space::Joint && !l.diagonal)
        {
            let on = Law { filter: true, ..law };
            let (a, b) = (first_tick(law, &st), first_tick(on, &st));
            assert_eq!(a.virtual_q, b.virtual_q, "{}: the same IK", law.systematic_name());
            let w = jt_inv * (a.tau - b.tau).fixed_rows::<6>(0);
            assert!(
                motion.component_mul(&w).amax() < 1e-9 * (1.0 + w.amax()),
                "{}: {w}",
                law.systematic_name()
            );
            assert!(s.component_mul(&w).amax() > 1e-3, "{}: {w}", law.systematic_name());
            assert_eq!(a.force_command, b.force_command);
        }
    }

    #[test]
    fn diagonal_keeps_only_the_joint_gains_diagonal() {
        let st = state(0.0);
        let c = controller();
        let t = target(&c, &st);
        let frames = c.model.frames(st.q.as_slice());
        let task = c.task_dynamics(&frames, st.qd.as_slice(), &t.task_frame).unwrap();
        let full = Footing::at(&task, &c.gains, None, false);
        let diag = Footing::at(&task, &c.gains, None, true);
        assert_eq!(diag.k_joint, JointMatrix::from_diagonal(&full.k_joint.diagonal()));
        assert_eq!(diag.d_joint, JointMatrix::from_diagonal(&full.d_joint.diagonal()));
        let (a, b) = (first_tick(Law::JOINT_PD, &st), first_tick(Law::JOINT_HYBRID, &st));
        assert!(!close(&a.tau, &b.tau, 1e-6));
        assert_eq!(a.force_command, b.force_command);
    }

    #[test]
    fn pi_adds_exactly_kp_times_the_force_error_on_the_selected_axes() {
        let st = state(0.0);
        let c = controller();
        let t = target(&c, &st);
        let s = crate::control::switching::s_vector(&t.switching);
        let expected = s.component_mul(&((t.wrench - measured()) * super::super::force::PI_PROPORTIONAL));
        for law in Law::all().into_iter().filter(|l| !l.force_pi) {
            let on = Law { force_pi: true, ..law };
            let (a, b) = (first_tick(law, &st), first_tick(on, &st));
            assert!(((b.force_command - a.force_command) - expected).amax() < 1e-12);
            assert_eq!(a.virtual_pose, b.virtual_pose);
        }
    }

    #[test]
    fn virtual_targets_off_puts_the_raw_reference_on_the_force_axes() {
        let st = state(0.0);
        for law in Law::all().into_iter().filter(|l| l.virtual_targets) {
            let off = Law {
                virtual_targets: false,
                ..law
            };
            let (a, b) = (first_tick(law, &st), first_tick(off, &st));
            let c = controller();
            let t = target(&c, &st);
            // With them, the target keeps the tool's own depth along the force axis z; without, the reference's.
            let rc = t.task_frame.to_rotation_matrix().transpose();
            let z = |p: &Isometry3<f64>| (rc * p.translation.vector).z;
            assert!(
                (z(&a.virtual_pose) - z(&a.pose)).abs() < 1e-12,
                "{}",
                law.systematic_name()
            );
            assert!(
                (z(&b.virtual_pose) - z(&t.pose)).abs() < 1e-12,
                "{}",
                law.systematic_name()
            );
            assert_eq!(a.force_command, b.force_command);
            assert!(!close(&a.tau, &b.tau, 1e-6));
            // The motion loop on the force axis z: with them, nothing (the target moves with
            // the tool: no error, the tool's own speed, no reference acceleration); without,
            // the impedance towards the raw reference, `Ẍ_r + M⁻¹(C(Ẋ_r − Ẋ) + K(X_r − X))`.
            let (_, _, jc, _, rt) = model_terms(&st);
            let (xd, vel, acc) = (jc * st.qd, rt * t.velocity, rt * t.acceleration);
            let g = &c.gains;
            let expected =
                acc[2] + (g.damping[2] * (vel[2] - xd[2]) + g.stiffness[2] * (z(&t.pose) - z(&b.pose))) / g.inertia[2];
            assert!(a.xdd_po[2].abs() < 1e-9, "{}: {}", law.systematic_name(), a.xdd_po[2]);
            assert!(
                (b.xdd_po[2] - expected).abs() < 1e-9 * (1.0 + expected.abs()),
                "{}: {} vs {expected}",
                law.systematic_name(),
                b.xdd_po[2]
            );
        }
    }

    #[test]
    fn case1_and_no_separation_are_eq10_case1_and_eq9_bit_for_bit() {
        let st = state(0.0);
        let (lambda, h, _, _, _) = model_terms(&st);
        let c = controller();
        let t = target(&c, &st);
        let s = crate::control::switching::s_vector(&t.switching);
        for policy in [Policy::Case1, Policy::NoSeparation] {
            let cmd = first_tick(policy.law().unwrap(), &st);
            let f_fm = cmd.force_command;
            let w = crate::control::policy::control_wrench(policy, &lambda, &s, &f_fm, &cmd.xdd_po, &(h + t.friction))
                .unwrap();
            assert_eq!(cmd.wrench, w, "{}", policy.name());
        }
    }
}
