//! Rigid-body dynamics of the chain, in the world frame: RNEA (inverse dynamics), CRBA
//! (mass matrix), the bias acceleration `J̇q̇`, and the task-space quantities of
//! eq. (8) (docs/method.md §7): `Λ = (J M⁻¹ Jᵀ)⁻¹` and `H`. Fixed sizes (≤ `MAX_DOF` joints), no allocation.

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

use super::model::{JointKind, RobotModel};
use nalgebra::{Isometry3, Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// Largest chain the fixed-size routines handle.
pub const MAX_DOF: usize = 7;
pub type JointVector = SVector<f64, MAX_DOF>;
pub type JointMatrix = SMatrix<f64, MAX_DOF, MAX_DOF>;
/// Geometric Jacobian: rows linear x, y, z then angular x, y, z.
pub type Jacobian = SMatrix<f64, 6, MAX_DOF>;

pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// World-frame geometry of every body at one configuration.
#[derive(Clone, Copy, Debug)]
pub struct Frames {
    pub n: usize,
    /// Body frame (after the joint's motion).
    pub body: [Isometry3<f64>; MAX_DOF],
    /// Joint axis in world.
    pub axis: [Vector3<f64>; MAX_DOF],
    /// Centre of mass in world.
    pub com: [Vector3<f64>; MAX_DOF],
    /// Inertia about the centre of mass, world axes.
    pub inertia: [Matrix3<f64>; MAX_DOF],
    pub kind: [JointKind; MAX_DOF],
    pub mass: [f64; MAX_DOF],
}

impl RobotModel {
    pub fn frames(&self, q: &[f64]) -> Frames {
        let n = self.dof().min(MAX_DOF);
        let mut f = Frames {
            n,
            body: [Isometry3::identity(); MAX_DOF],
            axis: [Vector3::zeros(); MAX_DOF],
            com: [Vector3::zeros(); MAX_DOF],
            inertia: [Matrix3::zeros(); MAX_DOF],
            kind: [JointKind::Revolute; MAX_DOF],
            mass: [0.0; MAX_DOF],
        };
        self.walk_chain(&q[..n.min(q.len())], |i, before, body| {
            let j = &self.joints[i];
            f.axis[i] = before.rotation * j.axis.into_inner();
            f.body[i] = *body;
            let r = body.rotation.to_rotation_matrix().into_inner();
            f.com[i] = (body * nalgebra::Point3::from(j.body.com)).coords;
            f.inertia[i] = r * j.body.inertia * r.transpose();
            f.kind[i] = j.kind;
            f.mass[i] = j.body.mass;
        });
        f
    }

    /// The forward recursion of Newton–Euler: angular velocity, angular acceleration and
    /// the acceleration of each body's origin, for joint rates `qd`, `qdd` and a base that
    /// accelerates at `base_acceleration` (`−g` puts gravity on every body).
    fn forward_pass(&self, f: &Frames, qd: &[f64], qdd: &[f64], base_acceleration: Vector3<f64>) -> BodyMotion {
        let mut m = BodyMotion {
            w: [Vector3::zeros(); MAX_DOF],
            wd: [Vector3::zeros(); MAX_DOF],
            vd_o: [Vector3::zeros(); MAX_DOF],
        };
        let (mut w_p, mut wd_p, mut vd_p, mut o_p) =
            (Vector3::zeros(), Vector3::zeros(), base_acceleration, Vector3::zeros());
        for i in 0..f.n {
            let a = f.axis[i];
            let o = f.body[i].translation.vector;
            let r = o - o_p;
            let base = vd_p + wd_p.cross(&r) + w_p.cross(&w_p.cross(&r));
            match f.kind[i] {
                JointKind::Prismatic => {
                    m.w[i] = w_p;
                    m.wd[i] = wd_p;
                    m.vd_o[i] = base + 2.0 * w_p.cross(&(a * qd[i])) + a * qdd[i];
                }
                _ => {
                    m.w[i] = w_p + a * qd[i];
                    m.wd[i] = wd_p + a * qdd[i] + w_p.cross(&(a * qd[i]));
                    m.vd_o[i] = base;
                }
            }
            (w_p, wd_p, vd_p, o_p) = (m.w[i], m.wd[i], m.vd_o[i], o);
        }
        m
    }

    /// Recursive Newton–Euler: `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` with gravity `gravity`
    /// (pass zero to drop it). Rigid bodies only: armature and damping are not included.
    pub fn rnea(&self, f: &Frames, qd: &[f64], qdd: &[f64], gravity: &Vector3<f64>) -> JointVector {
        let n = f.n;
        let BodyMotion { w, wd, vd_o } = self.forward_pass(f, qd, qdd, -gravity);
        let mut force = [Vector3::zeros(); MAX_DOF];
        let mut torque = [Vector3::zeros(); MAX_DOF]; // about the centre of mass
        for i in 0..n {
            let c = f.com[i] - f.body[i].translation.vector;
            let vd_c = vd_o[i] + wd[i].cross(&c) + w[i].cross(&w[i].cross(&c));
            force[i] = f.mass[i] * vd_c;
            torque[i] = f.inertia[i] * wd[i] + w[i].cross(&(f.inertia[i] * w[i]));
        }
        let mut tau = JointVector::zeros();
        let (mut f_next, mut n_next, mut o_next) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for i in (0..n).rev() {
            let o = f.body[i].translation.vector;
            let fi = force[i] + f_next;
            let ni = torque[i] + (f.com[i] - o).cross(&force[i]) + n_next + (o_next - o).cross(&f_next);
            tau[i] = match f.kind[i] {
                JointKind::Prismatic => f.axis[i].dot(&fi),
                _ => f.axis[i].dot(&ni),
            };
            (f_next, n_next, o_next) = (fi, ni, o);
        }
        tau
    }

    /// Composite-rigid-body algorithm: the joint-space mass matrix (rigid bodies only).
    pub fn crba(&self, f: &Frames) -> JointMatrix {
        let n = f.n;
        let mut m = JointMatrix::zeros();
        // Composite body of the subtree from joint i outwards: mass, com, inertia about com.
        let (mut mc, mut cc, mut ic) = (0.0, Vector3::zeros(), Matrix3::zeros());
        for i in (0..n).rev() {
            let (m2, c2, i2) = (f.mass[i], f.com[i], f.inertia[i]);
            let mt = mc + m2;
            if mt > 0.0 {
                let ct = (cc * mc + c2 * m2) / mt;
                ic = shift_inertia(ic, mc, cc - ct) + shift_inertia(i2, m2, c2 - ct);
                cc = ct;
            }
            mc = mt;
            // Unit acceleration of joint i moves the composite body: force and moment.
            let a = f.axis[i];
            let oi = f.body[i].translation.vector;
            let (fc, nc) = match f.kind[i] {
                JointKind::Prismatic => (mc * a, Vector3::zeros()),
                _ => (mc * a.cross(&(cc - oi)), ic * a),
            };
            for j in 0..=i {
                let oj = f.body[j].translation.vector;
                let v = match f.kind[j] {
                    JointKind::Prismatic => f.axis[j].dot(&fc),
                    _ => f.axis[j].dot(&(nc + (cc - oj).cross(&fc))),
                };
                m[(j, i)] = v;
                m[(i, j)] = v;
            }
        }
        for k in n..MAX_DOF {
            m[(k, k)] = 1.0; // unused slots: identity keeps the matrix invertible
        }
        m
    }

    /// Geometric Jacobian at a point `tool` fixed to the last body (relative to the tip
    /// link), world-aligned, rows linear x, y, z then angular x, y, z: column i is
    /// `[aᵢ × (p − oᵢ); aᵢ]` for a revolute and `[aᵢ; 0]` for a prismatic joint. Also
    /// returns that point's pose.
    pub fn jacobian(&self, f: &Frames, tool: &Isometry3<f64>) -> (Jacobian, Isometry3<f64>) {
        let n = f.n;
        let end = f.body[n - 1] * self.tip_offset * tool;
        let p = end.translation.vector;
        let mut jac = Jacobian::zeros();
        for i in 0..n {
            let a = f.axis[i];
            let (lin, ang) = match f.kind[i] {
                JointKind::Prismatic => (a, Vector3::zeros()),
                _ => (a.cross(&(p - f.body[i].translation.vector)), a),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        (jac, end)
    }

    /// `J̇ q̇` at the point `p` (world) on the last body: its acceleration when `q̈ = 0`
    /// (and no gravity).
    pub fn bias_acceleration(&self, f: &Frames, qd: &[f64], p: &Vector3<f64>) -> Vector6<f64> {
        let last = f.n - 1;
        let m = self.forward_pass(f, qd, &[0.0; MAX_DOF][..f.n], Vector3::zeros());
        let (w, wd) = (m.w[last], m.wd[last]);
        let r = p - f.body[last].translation.vector;
        let lin = m.vd_o[last] + wd.cross(&r) + w.cross(&w.cross(&r));
        Vector6::new(lin.x, lin.y, lin.z, wd.x, wd.y, wd.z)
    }
}

/// Velocities and accelerations of every body from [`RobotModel::forward_pass`].
struct BodyMotion {
    w: [Vector3<f64>; MAX_DOF],
    wd: [Vector3<f64>; MAX_DOF],
    /// Acceleration of the body origin.
    vd_o: [Vector3<f64>; MAX_DOF],
}

/// Parallel-axis theorem: inertia about a point displaced by `d` from the centre of mass.
fn shift_inertia(i: Matrix3<f64>, m: f64, d: Vector3<f64>) -> Matrix3<f64> {
    i + m * (d.norm_squared() * Matrix3::identity() - d * d.transpose())
}

/// Task-space (operational-space) inertia `Λ = (J M⁻¹ Jᵀ)⁻¹` (eq. 8; docs/method.md §7, regularisation §11.8).
///
/// Near a singularity `J M⁻¹ Jᵀ` loses rank and its inverse blows up. We regularise with
/// a Tikhonov term: `Λ = (J M⁻¹ Jᵀ + ε I)⁻¹`, `ε = 1e-9 · tr(J M⁻¹ Jᵀ)/6`; far from
/// singularities the change is ε over the smallest eigenvalue of `J M⁻¹ Jᵀ`, and in a singular direction the
/// task inertia stays bounded instead of infinite. Returns `(Λ, J M⁻¹ Jᵀ)`.
pub fn task_inertia(jac: &Jacobian, m_inv: &JointMatrix) -> Option<(Matrix6<f64>, Matrix6<f64>)> {
    let a: Matrix6<f64> = jac * m_inv * jac.transpose();
    let eps = 1e-9 * a.trace() / 6.0;
    let reg = a + Matrix6::identity() * eps;
    let lambda = reg.cholesky()?.inverse();
    Some((lambda, a))
}

/// Manipulability `√det(J Jᵀ)` and the condition number of `J` (largest over smallest
/// singular value; infinite at a singularity).
///
/// Six and seven joints (every arm we ship) take a fixed-size copy of `J`: nalgebra runs the
/// same SVD on it, operation for operation (a test checks the bits), without the heap
/// matrix a dynamic column count needs — the controller calls this every tick.
pub fn manipulability(jac: &Jacobian, n: usize) -> (f64, f64) {
    match n {
        6 => summarise(jac.fixed_columns::<6>(0).into_owned().singular_values().as_slice()),
        7 => summarise(jac.fixed_columns::<7>(0).into_owned().singular_values().as_slice()),
        _ => summarise(jac.columns(0, n).into_owned().singular_values().as_slice()),
    }
}

/// An upper bound of the condition number of `J`'s first `n` columns for a Cholesky instead
/// of an SVD: `κ ≤ √(tr A · tr A⁻¹)` with `A = J Jᵀ` (or `JᵀJ` for fewer than six joints,
/// the unused diagonal set to 1, which only raises it), since `tr A ≥ σ_max²` and
/// `tr A⁻¹ ≥ 1/σ_min²`. `None` when `A` cannot be factorised (singular or non-finite).
pub fn condition_bound(jac: &Jacobian, n: usize) -> Option<f64> {
    let bound = if n >= 6 {
        let a: Matrix6<f64> = jac * jac.transpose();
        a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt())
    } else {
        let mut a: JointMatrix = jac.transpose() * jac;
        for i in n..MAX_DOF {
            a[(i, i)] = 1.0;
        }
        a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt())
    };
    bound.filter(|b| b.is_finite())
}

/// The condition number of `J`'s first `n` columns from the eigenvalues of `A = J Jᵀ`,
/// `κ = √(λ_max / λ_min)`, for six or seven joints (`None` for fewer, or for a `J` that is
/// not finite): what a logged run records each tick instead of the SVD's `σ_max / σ_min`,
/// for about a third of its instructions (docs/log.md, `/tick.condition`). The two agree
/// to the rounding of forming `A`, a relative error of order `ε κ²`: 1e-8 at the stop
/// threshold of 1e4, 1e-14 at the arm's usual κ of 10 (tests below).
pub fn condition_from_eigenvalues(jac: &Jacobian, n: usize) -> Option<f64> {
    if !(6..=7).contains(&n) {
        return None;
    }
    if !jac.columns(0, n).iter().all(|x| x.is_finite()) {
        return None;
    }
    // Fixed sizes: no heap matrix for the transpose, every tick.
    let a: Matrix6<f64> = if n == 6 {
        let j = jac.fixed_columns::<6>(0);
        j * j.transpose()
    } else {
        let j = jac.fixed_columns::<7>(0);
        j * j.transpose()
    };
    let ev = a.symmetric_eigenvalues();
    let max = ev.iter().copied().fold(0.0, f64::max);
    let min = ev.iter().copied().fold(f64::INFINITY, f64::min);
    Some(if min > 0.0 { (max / min).sqrt() } else { f64::INFINITY })
}

/// `(∏σ, σ_max / σ_min)` of the singular values `sv`.
fn summarise(sv: &[f64]) -> (f64, f64) {
    let max = sv.iter().copied().fold(0.0, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    let prod: f64 = sv.iter().product();
    (prod.abs(), if min > 0.0 { max / min } else { f64::INFINITY })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The fixed-size SVD gives the very bits of the dynamic one it replaced (the logged
    /// condition number and the singularity stop must not move), at 6 and 7 columns.
    #[test]
    fn fixed_size_manipulability_is_bit_identical_to_the_dynamic_one() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for k in 0..2000 {
            let mut jac = Jacobian::zeros();
            for v in jac.iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
            if k % 3 == 0 {
                // Near-singular: two equal columns plus a little noise.
                let c = jac.column(1).into_owned();
                jac.set_column(4, &(c * (1.0 + 1e-9)));
            }
            for n in [6, 7] {
                let dynamic = summarise(jac.columns(0, n).into_owned().singular_values().as_slice());
                let fixed = manipulability(&jac, n);
                assert_eq!(fixed.0.to_bits(), dynamic.0.to_bits(), "product, n = {n}");
                assert_eq!(fixed.1.to_bits(), dynamic.1.to_bits(), "condition, n = {n}");
            }
        }
    }

    /// The eigenvalues of `J Jᵀ` give the SVD's condition number to `ε κ²`, from a
    /// well-conditioned `J` to one near the stop threshold, for six and seven joints.
    #[test]
    fn the_eigenvalue_condition_number_matches_the_svd() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(13);
        let mut near = 0;
        for k in 0..3000 {
            let n = 6 + k % 2;
            let mut jac = Jacobian::zeros();
            for v in jac.iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
            if k % 3 == 0 {
                let c = jac.column(0).into_owned();
                let e = 10f64.powf(rng.random_range(-4.5..-1.0));
                jac.set_column(n - 1, &(c + jac.column(1) * e));
            }
            let svd = manipulability(&jac, n).1;
            let eig = condition_from_eigenvalues(&jac, n).expect("six or seven joints");
            if svd < 2e4 {
                near += usize::from(svd > 1e3);
                let tolerance = 1e-15 * svd * svd * 50.0 + 1e-13;
                assert!((eig / svd - 1.0).abs() <= tolerance, "n = {n}: {eig} against {svd}");
            }
        }
        assert!(near >= 10, "{near} Jacobians near the threshold");
        assert_eq!(condition_from_eigenvalues(&Jacobian::zeros(), 5), None);
        let mut nan = Jacobian::identity();
        nan[(0, 0)] = f64::NAN;
        assert_eq!(condition_from_eigenvalues(&nan, 6), None);
    }

    /// The Cholesky bound is never below the SVD's condition number (so a bound under the
    /// stop threshold proves the arm is not singular), for 3 to 7 joints, near-singular
    /// Jacobians included.
    #[test]
    fn the_condition_bound_never_undercuts_the_condition_number() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for k in 0..3000 {
            let n = 3 + k % 5;
            let mut jac = Jacobian::zeros();
            for j in 0..n {
                for i in 0..6 {
                    jac[(i, j)] = rng.random_range(-1.0..1.0);
                }
            }
            if k % 4 == 0 {
                let c = jac.column(0).into_owned();
                jac.set_column(n - 1, &(c * (1.0 + 1e-7)));
            }
            let exact = manipulability(&jac, n).1;
            if let Some(bound) = condition_bound(&jac, n) {
                // What the controller relies on: a bound under its stop threshold proves
                // the SVD's value is under it too.
                let stop = crate::control::SINGULAR_CONDITION;
                assert!(
                    bound > stop || exact <= stop,
                    "n = {n}: bound {bound} ≤ {stop} < κ {exact}"
                );
                // And the inequality itself wherever the SVD still resolves the smallest
                // singular value (near rank loss it rounds it to 0: κ = ∞ against a finite,
                // huge bound, far above the threshold).
                if exact < 1e8 {
                    assert!(bound >= exact * (1.0 - 1e-9), "n = {n}: bound {bound} < κ {exact}");
                }
            }
        }
    }
}
