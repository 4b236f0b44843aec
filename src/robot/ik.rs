//! Inverse kinematics by Newton–Raphson on the Jacobian (eq. 6, docs/method.md §4), warm-started.
//!
//! Our additions (docs/method.md §4): damped least squares (Levenberg–Marquardt
//! with Sugihara's error-dependent damping `λ = ½‖e‖² + λ₀`), so steps stay bounded near
//! singularities; joint limits enforced by clamping every step; and, for a cold start,
//! restarts from seeded random configurations.

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

use super::dynamics::{Jacobian, JointMatrix, JointVector, MAX_DOF};
use super::RobotModel;
use nalgebra::{Isometry3, Vector3, Vector6};
use rand::SeedableRng;
use thiserror::Error;

#[derive(Clone, Copy, Debug)]
pub struct IkOptions {
    /// Converged when every component of the pose error is below this (m and rad).
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Random restarts after the warm start fails (0: warm start only).
    pub restarts: usize,
    pub seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            tolerance: 1e-5,
            max_iterations: 100,
            restarts: 20,
            seed: 1,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    pub q: Vec<f64>,
    pub iterations: usize,
    /// Largest component of the remaining pose error.
    pub residual: f64,
    /// The geometric Jacobian at `q` (reference point the tool), computed by the last
    /// iteration: for a singularity test without another forward pass.
    pub jacobian: Jacobian,
}

#[derive(Clone, Debug, Error, PartialEq)]
pub enum IkError {
    #[error("inverse kinematics did not converge: pose error {residual:.3e} after {iterations} iterations (target out of reach or blocked by joint limits)")]
    NoConvergence {
        residual: f64,
        iterations: usize,
        best_q: Vec<f64>,
    },
    #[error("the chain has {dof} joints; inverse kinematics handles at most {MAX_DOF}")]
    TooManyJoints { dof: usize },
}

/// Pose error `[p_t − p; log(R_t Rᵀ)]`, world frame.
pub fn pose_error(target: &Isometry3<f64>, current: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr: Vector3<f64> = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

impl RobotModel {
    /// Solve for the joint angles that put `tool` (relative to the tip link) at `target`.
    pub fn inverse_kinematics(
        &self,
        target: &Isometry3<f64>,
        tool: &Isometry3<f64>,
        warm: &[f64],
        opts: &IkOptions,
    ) -> Result<IkSolution, IkError> {
        let n = self.dof();
        if n > MAX_DOF {
            return Err(IkError::TooManyJoints { dof: n });
        }
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(opts.seed);
        let mut best = (f64::INFINITY, warm.to_vec(), 0);
        let mut total = 0;
        for attempt in 0..=opts.restarts {
            let start: Vec<f64> = if attempt == 0 {
                warm.to_vec()
            } else {
                self.random_q(&mut rng)
            };
            let (q, res, it, jac) = self.newton_raphson_jacobian(target, tool, &start, opts);
            total += it;
            if let (true, Some(jacobian)) = (res <= opts.tolerance, jac) {
                return Ok(IkSolution {
                    q,
                    iterations: total,
                    residual: res,
                    jacobian,
                });
            }
            if res < best.0 {
                best = (res, q, it);
            }
        }
        Err(IkError::NoConvergence {
            residual: best.0,
            iterations: total,
            best_q: best.1,
        })
    }

    /// One Newton–Raphson run (eq. 6 iterated). Returns (q, residual, iterations).
    pub fn newton_raphson(
        &self,
        target: &Isometry3<f64>,
        tool: &Isometry3<f64>,
        start: &[f64],
        opts: &IkOptions,
    ) -> (Vec<f64>, f64, usize) {
        let (q, res, it, _) = self.newton_raphson_jacobian(target, tool, start, opts);
        (q, res, it)
    }

    /// [`RobotModel::newton_raphson`], with the Jacobian at the returned `q` when it converged.
    fn newton_raphson_jacobian(
        &self,
        target: &Isometry3<f64>,
        tool: &Isometry3<f64>,
        start: &[f64],
        opts: &IkOptions,
    ) -> (Vec<f64>, f64, usize, Option<Jacobian>) {
        let n = self.dof();
        let mut q = JointVector::zeros();
        for i in 0..n {
            q[i] = start[i].clamp(self.joints[i].lower, self.joints[i].upper);
        }
        let mut res = f64::INFINITY;
        for it in 0..opts.max_iterations {
            // Poses and the Jacobian only: no masses (the same bits as `frames`).
            let f = self.kinematic_frames(q.as_slice());
            let (jac, pose) = self.jacobian(&f, tool);
            let e = pose_error(target, &pose);
            res = e.amax();
            if res <= opts.tolerance {
                return (q.as_slice()[..n].to_vec(), res, it, Some(jac));
            }
            // A step that cannot be computed ends this run; the caller restarts elsewhere.
            let Some(dq) = dls_step(&jac, &e, 0.5 * e.norm_squared() + 1e-9) else {
                break;
            };
            for i in 0..n {
                q[i] = (q[i] + dq[i]).clamp(self.joints[i].lower, self.joints[i].upper);
            }
        }
        let f = self.kinematic_frames(q.as_slice());
        let pose = self.point_pose(&f, tool);
        res = res.min(pose_error(target, &pose).amax());
        (q.as_slice()[..n].to_vec(), res, opts.max_iterations, None)
    }
}

/// Levenberg–Marquardt step `Δq = (JᵀJ + λI)⁻¹ Jᵀ e`; `None` when `JᵀJ + λI` cannot be
/// factorised (a non-finite Jacobian or error), never a silent zero step.
pub fn dls_step(jac: &Jacobian, e: &Vector6<f64>, lambda: f64) -> Option<JointVector> {
    let jt = jac.transpose();
    let a: JointMatrix = jt * jac + JointMatrix::identity() * lambda;
    let b = jt * e;
    a.cholesky().map(|c| c.solve(&b))
}

/// [`dls_step`] for a chain of `n` joints, as the controller's IK step (eq. 6) takes it
/// every tick: six joints solve the 6×6 system of their own columns instead of the 7×7
/// one padded with a zero column. The padding's row and column enter the block's
/// factorisation and solves only as zero terms added last, so the six steps are the same
/// bits (a test checks), and the padding's step is zero.
pub fn dls_step_n(jac: &Jacobian, e: &Vector6<f64>, lambda: f64, n: usize) -> Option<JointVector> {
    if n != 6 {
        return dls_step(jac, e, lambda);
    }
    let j6 = jac.fixed_columns::<6>(0);
    let jt = j6.transpose();
    let a: nalgebra::Matrix6<f64> = jt * j6 + nalgebra::Matrix6::identity() * lambda;
    let b = jt * e;
    let dq = a.cholesky()?.solve(&b);
    let mut out = JointVector::zeros();
    out.fixed_rows_mut::<6>(0).copy_from(&dq);
    Some(out)
}
