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
    /// Whether `com`, `inertia` and `mass` are filled ([`RobotModel::frames`]) or left at
    /// zero ([`RobotModel::kinematic_frames`]: poses and Jacobians only).
    pub dynamics: bool,
}

impl RobotModel {
    /// Every body's frame, axis, centre of mass and inertia at `q`: what the dynamics
    /// (CRBA, RNEA) need.
    pub fn frames(&self, q: &[f64]) -> Frames {
        let mut f = self.kinematic_frames(q);
        for i in 0..f.n {
            let (j, body) = (&self.joints[i], &f.body[i]);
            let r = body.rotation.to_rotation_matrix().into_inner();
            f.com[i] = (body * nalgebra::Point3::from(j.body.com)).coords;
            f.inertia[i] = r * j.body.inertia * r.transpose();
            f.mass[i] = j.body.mass;
        }
        f.dynamics = true;
        f
    }

    /// The chain's geometry alone at `q` (body frames, joint axes and kinds; no masses):
    /// all that [`RobotModel::jacobian`] and the TCP pose read. An IK step needs only this;
    /// the centres of mass and the inertias rotated into the world are the rest of
    /// [`RobotModel::frames`] (docs/performance.md, "The controller tick"). The same
    /// operations as there, so the same bits.
    pub fn kinematic_frames(&self, q: &[f64]) -> Frames {
        let n = self.dof().min(MAX_DOF);
        let mut f = Frames {
            n,
            body: [Isometry3::identity(); MAX_DOF],
            axis: [Vector3::zeros(); MAX_DOF],
            com: [Vector3::zeros(); MAX_DOF],
            inertia: [Matrix3::zeros(); MAX_DOF],
            kind: [JointKind::Revolute; MAX_DOF],
            mass: [0.0; MAX_DOF],
            dynamics: false,
        };
        self.walk_chain(&q[..n.min(q.len())], |i, before, body| {
            let j = &self.joints[i];
            f.axis[i] = before.rotation * j.axis.into_inner();
            f.body[i] = *body;
            f.kind[i] = j.kind;
        });
        f
    }

    /// The forward recursion of Newton–Euler: angular velocity, angular acceleration and
    /// the acceleration of each body's origin, for joint rates `qd`, `qdd` and a base that
    /// accelerates at `bases[k]` (`−g` puts gravity on every body). The velocities and
    /// angular accelerations do not depend on the base, so `K` bases share them: one pass
    /// gives the origin accelerations with and without gravity, each by the same
    /// operations as a pass of its own.
    fn forward_pass<const K: usize>(
        &self,
        f: &Frames,
        qd: &[f64],
        qdd: &[f64],
        bases: [Vector3<f64>; K],
    ) -> BodyMotion<K> {
        let mut m = BodyMotion {
            w: [Vector3::zeros(); MAX_DOF],
            wd: [Vector3::zeros(); MAX_DOF],
            vd_o: [[Vector3::zeros(); MAX_DOF]; K],
        };
        let (mut w_p, mut wd_p, mut vd_p, mut o_p) = (Vector3::zeros(), Vector3::zeros(), bases, Vector3::zeros());
        for i in 0..f.n {
            let a = f.axis[i];
            let o = f.body[i].translation.vector;
            let r = o - o_p;
            // base = v̇_p + ω̇_p × r + ω_p × (ω_p × r), for each base acceleration.
            let (turn, spin) = (wd_p.cross(&r), w_p.cross(&w_p.cross(&r)));
            match f.kind[i] {
                JointKind::Prismatic => {
                    m.w[i] = w_p;
                    m.wd[i] = wd_p;
                    let (coriolis, slide) = (2.0 * w_p.cross(&(a * qd[i])), a * qdd[i]);
                    for k in 0..K {
                        m.vd_o[k][i] = vd_p[k] + turn + spin + coriolis + slide;
                    }
                }
                _ => {
                    m.w[i] = w_p + a * qd[i];
                    m.wd[i] = wd_p + a * qdd[i] + w_p.cross(&(a * qd[i]));
                    for k in 0..K {
                        m.vd_o[k][i] = vd_p[k] + turn + spin;
                    }
                }
            }
            (w_p, wd_p, o_p) = (m.w[i], m.wd[i], o);
            for k in 0..K {
                vd_p[k] = m.vd_o[k][i];
            }
        }
        m
    }

    /// Recursive Newton–Euler: `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` with gravity `gravity`
    /// (pass zero to drop it). Rigid bodies only: armature and damping are not included.
    pub fn rnea(&self, f: &Frames, qd: &[f64], qdd: &[f64], gravity: &Vector3<f64>) -> JointVector {
        let m = self.forward_pass(f, qd, qdd, [-gravity]);
        self.backward_pass(f, &m, 0)
    }

    /// The backward recursion of Newton–Euler on the forward pass `m` with base `k`: the
    /// joint torques.
    fn backward_pass<const K: usize>(&self, f: &Frames, m: &BodyMotion<K>, k: usize) -> JointVector {
        debug_assert!(f.dynamics, "RNEA on kinematic frames (no masses)");
        let n = f.n;
        let (w, wd, vd_o) = (&m.w, &m.wd, &m.vd_o[k]);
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

    /// `C(q, q̇) q̇ + g(q)` (RNEA at `q̈ = 0`, as [`RobotModel::rnea`]) and `J̇ q̇` at the point
    /// `p` (as [`RobotModel::bias_acceleration`]) from one forward pass: the controller's
    /// `h` and the bias of eq. (8) every tick, bit for bit what the two calls give.
    pub fn bias_terms(
        &self,
        f: &Frames,
        qd: &[f64],
        gravity: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> (JointVector, Vector6<f64>) {
        let m = self.forward_pass(f, qd, &[0.0; MAX_DOF][..f.n], [-gravity, Vector3::zeros()]);
        (self.backward_pass(f, &m, 0), point_acceleration(f, &m, 1, p))
    }

    /// Composite-rigid-body algorithm: the joint-space mass matrix (rigid bodies only).
    pub fn crba(&self, f: &Frames) -> JointMatrix {
        debug_assert!(f.dynamics, "CRBA on kinematic frames (no masses)");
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
        let end = self.point_pose(f, tool);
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

    /// Pose of a point `tool` fixed to the last body (relative to the tip link), from the
    /// frames: the one formula for the TCP that the Jacobian, the controller and the
    /// runtime's measured pose share (bit for bit the same as `tip_pose(q) * tool`).
    pub fn point_pose(&self, f: &Frames, tool: &Isometry3<f64>) -> Isometry3<f64> {
        f.body[f.n - 1] * self.tip_offset * tool
    }

    /// `J̇ q̇` at the point `p` (world) on the last body: its acceleration when `q̈ = 0`
    /// (and no gravity).
    pub fn bias_acceleration(&self, f: &Frames, qd: &[f64], p: &Vector3<f64>) -> Vector6<f64> {
        let m = self.forward_pass(f, qd, &[0.0; MAX_DOF][..f.n], [Vector3::zeros()]);
        point_acceleration(f, &m, 0, p)
    }
}

/// The acceleration `[v̇; ω̇]` of the point `p` (world) on the last body, from the forward
/// pass `m` with base `k`.
fn point_acceleration<const K: usize>(f: &Frames, m: &BodyMotion<K>, k: usize, p: &Vector3<f64>) -> Vector6<f64> {
    let last = f.n - 1;
    let (w, wd) = (m.w[last], m.wd[last]);
    let r = p - f.body[last].translation.vector;
    let lin = m.vd_o[k][last] + wd.cross(&r) + w.cross(&w.cross(&r));
    Vector6::new(lin.x, lin.y, lin.z, wd.x, wd.y, wd.z)
}

/// Velocities and accelerations of every body from [`RobotModel::forward_pass`].
struct BodyMotion<const K: usize> {
    w: [Vector3<f64>; MAX_DOF],
    wd: [Vector3<f64>; MAX_DOF],
    /// Acceleration of the body origin, for each base acceleration.
    vd_o: [[Vector3<f64>; MAX_DOF]; K],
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
    let a: Matrix6<f64> = if six_joint_padding(jac, m_inv) {
        // The padded seventh column only adds `0 · x` at the end of every sum.
        let (j6, m6) = (jac.fixed_columns::<6>(0), m_inv.fixed_view::<6, 6>(0, 0));
        j6 * m6 * j6.transpose()
    } else {
        jac * m_inv * jac.transpose()
    };
    let eps = 1e-9 * a.trace() / 6.0;
    let reg = a + Matrix6::identity() * eps;
    let lambda = reg.cholesky()?.inverse();
    Some((lambda, a))
}

/// `M⁻¹` by Cholesky; `None` when `M` is not positive definite. For six joints (every arm
/// we ship) `M` is padded to 7×7 with a 1 on the diagonal: the padding's row and column
/// take no part in the 6×6 block's factorisation and solves but as zero terms added last,
/// so factorising the block alone gives the same bits (a test checks) for (6/7)³ of the
/// work, and the padding's inverse is the same identity row and column.
pub fn mass_matrix_inverse(m: &JointMatrix, n: usize) -> Option<JointMatrix> {
    if n != 6 {
        return m.cholesky().map(|c| c.inverse());
    }
    let block = m.fixed_view::<6, 6>(0, 0).into_owned().cholesky()?.inverse();
    let mut inv = JointMatrix::identity();
    inv.fixed_view_mut::<6, 6>(0, 0).copy_from(&block);
    Some(inv)
}

/// `J` and `M⁻¹` of a six-joint chain in the seven-joint types: `J`'s last column zero and
/// `M⁻¹`'s last row the identity's (as [`mass_matrix_inverse`] pads it).
fn six_joint_padding(jac: &Jacobian, m_inv: &JointMatrix) -> bool {
    jac.column(6).iter().all(|v| *v == 0.0) && (0..MAX_DOF).all(|k| m_inv[(6, k)] == if k == 6 { 1.0 } else { 0.0 })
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
///
/// Only the stop decision reads it (a recorder that keeps the number gets the exact one), so
/// it is computed for the fewest operations, not in any particular order: `A`'s lower
/// triangle from `J`'s first `n` columns, and `tr A⁻¹ = ‖L⁻¹‖²_F` from the Cholesky factor
/// `A = L Lᵀ` by one forward substitution, instead of the whole inverse (docs/performance.md,
/// "The controller tick": 2.1k → about 0.9k instructions a tick).
pub fn condition_bound(jac: &Jacobian, n: usize) -> Option<f64> {
    let bound = if n == 6 {
        trace_inverse_bound(&gram_lower::<6>(jac))
    } else if n >= 7 {
        trace_inverse_bound(&gram_lower::<MAX_DOF>(jac))
    } else {
        let mut a: JointMatrix = jac.transpose() * jac;
        for i in n..MAX_DOF {
            a[(i, i)] = 1.0;
        }
        a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt())
    };
    bound.filter(|b| b.is_finite())
}

/// The lower triangle of `J Jᵀ` from `J`'s first `N` columns (the upper left at zero): fixed
/// loop bounds, so the compiler unrolls them.
fn gram_lower<const N: usize>(jac: &Jacobian) -> Matrix6<f64> {
    let mut a = Matrix6::<f64>::zeros();
    for r in 0..6 {
        for c in 0..6 {
            if c <= r {
                let mut sum = 0.0;
                for k in 0..N {
                    sum += jac[(r, k)] * jac[(c, k)];
                }
                a[(r, c)] = sum;
            }
        }
    }
    a
}

/// `√(tr A · tr A⁻¹)` of a symmetric 6×6 `A` given by its lower triangle, `None` unless `A`
/// is positive definite: an in-place Cholesky `A = L Lᵀ`, then `tr A⁻¹ = Σ (L⁻¹)ᵢⱼ²`
/// column by column of `L⁻¹` (forward substitution on the unit vectors, lower triangle only).
fn trace_inverse_bound(a: &Matrix6<f64>) -> Option<f64> {
    let mut l = *a;
    for j in 0..6 {
        let mut d = l[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..6 {
            let mut v = l[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = v / d;
        }
    }
    let mut inverse_trace = 0.0;
    for j in 0..6 {
        // x = L⁻¹ e_j: zero above j.
        let mut x = [0.0; 6];
        x[j] = 1.0 / l[(j, j)];
        inverse_trace += x[j] * x[j];
        for i in j + 1..6 {
            let mut v = 0.0;
            for k in j..i {
                v -= l[(i, k)] * x[k];
            }
            x[i] = v / l[(i, i)];
            inverse_trace += x[i] * x[i];
        }
    }
    let trace = (0..6).map(|i| a[(i, i)]).sum::<f64>();
    Some((trace * inverse_trace).sqrt())
}

/// The condition number of `J`'s first `n` columns from the eigenvalues of `A = J Jᵀ`,
/// `κ = √(λ_max / λ_min)`, for six or seven joints (`None` for fewer, or for a `J` that is
/// not finite or whose `A` overflows): what a logged run records each tick instead of the
/// SVD's `σ_max / σ_min`, for about a quarter of its instructions (docs/log.md,
/// `/tick.condition`). The two agree
/// to the rounding of forming `A`, a relative error of order `ε κ²`: 1e-8 at the stop
/// threshold of 1e4, 1e-14 at the arm's usual κ of 10 (tests below).
pub fn condition_from_eigenvalues(jac: &Jacobian, n: usize) -> Option<f64> {
    if !(6..=7).contains(&n) {
        return None;
    }
    if !jac.columns(0, n).iter().all(|x| x.is_finite()) {
        return None;
    }
    // The lower triangle as the bound forms it, mirrored: half the products of `J Jᵀ`.
    let mut a = if n == 6 {
        gram_lower::<6>(jac)
    } else {
        gram_lower::<7>(jac)
    };
    a.fill_upper_triangle_with_lower_triangle();
    if !a.iter().all(|x| x.is_finite()) {
        // A finite `J` whose Gram matrix overflows: the SVD's business.
        return None;
    }
    let (max, min) = match extreme_eigenvalues(a) {
        Some(extremes) => extremes,
        None => {
            // Laguerre did not settle (it always has on the arms and the tests): every
            // eigenvalue by nalgebra's implicit QR.
            let ev = a.symmetric_eigenvalues();
            if ev.iter().any(|x| x.is_nan()) {
                return None;
            }
            (ev.max(), ev.min())
        }
    };
    Some(if min > 0.0 { (max / min).sqrt() } else { f64::INFINITY })
}

/// The largest and the smallest eigenvalue of a symmetric 6×6 `A` (both triangles read),
/// without the other four: Householder's reduction to a tridiagonal `T` (as nalgebra's
/// full solver starts), then Laguerre's iteration on `det(T − x I)` from a bound above the
/// largest root (Gershgorin's) and one below the smallest. Every root of that polynomial is
/// real, so from outside them Laguerre's step moves monotonically onto the nearest,
/// cubically near a simple root (Wilkinson, *The Algebraic Eigenvalue Problem*, §7.8; Golub
/// & Van Loan §8.4 for the recurrence). The implicit QR of every eigenvalue was 5 % of a
/// logged run's CPU on one core (docs/performance.md, "Logging on one core"). `None` when
/// an iterate goes non-finite or does not settle in 64 steps (the caller then takes every
/// eigenvalue).
fn extreme_eigenvalues(a: Matrix6<f64>) -> Option<(f64, f64)> {
    let (diag, off) = tridiagonal(a);
    // Gershgorin's discs bound every eigenvalue: [lower, upper].
    let radius = |i: usize| {
        let left = if i > 0 { off[i - 1].abs() } else { 0.0 };
        let right = if i < 5 { off[i].abs() } else { 0.0 };
        left + right
    };
    let upper = (0..6).map(|i| diag[i] + radius(i)).fold(f64::NEG_INFINITY, f64::max);
    let lower = (0..6).map(|i| diag[i] - radius(i)).fold(f64::INFINITY, f64::min);
    if !(upper.is_finite() && lower.is_finite()) {
        return None;
    }
    if upper <= 0.0 {
        // A zero matrix (or no positive eigenvalue at all): nothing to divide by.
        return Some((upper, lower));
    }
    // Scaled to eigenvalues in [lower/upper, 1]: the polynomial's values stay near 1.
    let scale = 1.0 / upper;
    let d = diag.map(|x| x * scale);
    let b2 = off.map(|x| (x * scale) * (x * scale));
    let max = laguerre_root(&d, &b2, 1.0)?;
    // `A = J Jᵀ` has no negative eigenvalue, and the reduction moves them by rounding
    // only: just below zero is a far closer start than Gershgorin's disc (3–4 steps
    // instead of 7), once the leading minors of `T − x I` prove it below every root.
    let near_zero = -64.0 * f64::EPSILON;
    let start = if near_zero > lower * scale && below_every_root(&d, &b2, near_zero) {
        near_zero
    } else {
        lower * scale
    };
    let min = laguerre_root(&d, &b2, start)?;
    Some((max * upper, min * upper))
}

/// Householder's reduction of a symmetric 6×6 `A` (both triangles filled: the
/// update reads whole rows) to a tridiagonal `T = Qᵀ A Q` with the
/// same eigenvalues: its diagonal and off-diagonal (Golub & Van Loan, Algorithm 8.3.1; the
/// off-diagonal's signs are immaterial to the eigenvalues). What nalgebra's
/// `SymmetricTridiagonal` computes, in fixed-size arrays: its generic views made the
/// reduction two thirds of the condition number's cost.
fn tridiagonal(a: Matrix6<f64>) -> (Vector6<f64>, SVector<f64, 5>) {
    let mut m = [[0.0; 6]; 6];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = a[(r, c)];
        }
    }
    let mut off = SVector::<f64, 5>::zeros();
    for k in 0..4 {
        // The reflection taking column k below the diagonal onto e₁: v = x − α e₁.
        let mut v = [0.0; 6];
        let mut norm2 = 0.0;
        for i in k + 1..6 {
            v[i] = m[i][k];
            norm2 += v[i] * v[i];
        }
        let alpha = if v[k + 1] > 0.0 { -norm2.sqrt() } else { norm2.sqrt() };
        off[k] = alpha;
        v[k + 1] -= alpha;
        let v_norm2 = norm2 - 2.0 * alpha * m[k + 1][k] + alpha * alpha;
        if v_norm2 <= 0.0 {
            // Already tridiagonal in this column.
            off[k] = m[k + 1][k];
            continue;
        }
        let beta = 2.0 / v_norm2;
        // S ← S − v wᵀ − w vᵀ on the trailing block, w = p − (β/2)(pᵀv) v, p = β S v.
        let mut p = [0.0; 6];
        for i in k + 1..6 {
            let mut sum = 0.0;
            for j in k + 1..6 {
                sum += m[i][j] * v[j];
            }
            p[i] = beta * sum;
        }
        let pv: f64 = (k + 1..6).map(|i| p[i] * v[i]).sum();
        let half = 0.5 * beta * pv;
        let mut w = [0.0; 6];
        for i in k + 1..6 {
            w[i] = p[i] - half * v[i];
        }
        for i in k + 1..6 {
            for j in k + 1..6 {
                m[i][j] -= v[i] * w[j] + w[i] * v[j];
            }
        }
    }
    off[4] = m[5][4];
    (Vector6::from_fn(|i, _| m[i][i]), off)
}

/// Whether `x` lies below every eigenvalue of `T`: `T − x I` positive definite, so each of
/// its leading minors (the recurrence's `p_k`) positive (Sylvester's criterion).
fn below_every_root(d: &Vector6<f64>, b2: &SVector<f64, 5>, x: f64) -> bool {
    let (mut p0, mut p1) = (1.0, d[0] - x);
    for k in 1..6 {
        if p1 <= 0.0 {
            return false;
        }
        (p0, p1) = (p1, (d[k] - x) * p1 - b2[k - 1] * p0);
    }
    p1 > 0.0
}

/// The root of `p(x) = det(T − x I)` (`T` tridiagonal: diagonal `d`, squared off-diagonal
/// `b2`) that Laguerre's iteration reaches from `start`, a bound outside every root: the
/// nearest one, approached monotonically. Stops when a step is within rounding, no longer
/// moves on, or lands on the root exactly.
fn laguerre_root(d: &Vector6<f64>, b2: &SVector<f64, 5>, start: f64) -> Option<f64> {
    const N: f64 = 6.0;
    let mut x = start;
    let mut direction = 0.0;
    for _ in 0..64 {
        // p, p′, p″ by the three-term recurrence p_k = (d_k − x) p_{k−1} − b²_{k−1} p_{k−2}.
        let (mut p0, mut p1) = (1.0, d[0] - x);
        let (mut q0, mut q1) = (0.0, -1.0);
        let (mut r0, mut r1) = (0.0, 0.0);
        for k in 1..6 {
            let (dk, bk) = (d[k] - x, b2[k - 1]);
            let p2 = dk * p1 - bk * p0;
            let q2 = dk * q1 - p1 - bk * q0;
            let r2 = dk * r1 - 2.0 * q1 - bk * r0;
            (p0, p1, q0, q1, r0, r1) = (p1, p2, q1, q2, r1, r2);
        }
        if p1 == 0.0 {
            return Some(x);
        }
        let g = q1 / p1;
        let h = g * g - r1 / p1;
        let root = ((N - 1.0) * (N * h - g * g)).max(0.0).sqrt();
        let step = N / if g >= 0.0 { g + root } else { g - root };
        if !step.is_finite() {
            return None;
        }
        let next = x - step;
        if step.abs() <= f64::EPSILON * next.abs().max(1e-2) {
            // Within rounding of `x`: relative ε, and near zero an absolute ε/100 (the
            // eigenvalues are scaled to at most 1, and the reduction gives them only to
            // about ε absolute: stopping there costs no accuracy, a step more costs time).
            return Some(next);
        }
        if direction == 0.0 {
            direction = -step.signum();
        } else if (next - x) * direction <= 0.0 {
            // No longer moving towards the root: rounding has reached it.
            return Some(x);
        }
        x = next;
    }
    None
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
                // Near-singular: the last row close to the first (a column made of two
                // others would be exactly singular for six joints, and no singularity for
                // seven).
                let e = 10f64.powf(rng.random_range(-4.5..-1.0));
                for c in 0..n {
                    jac[(5, c)] = jac[(0, c)] + e * rng.random_range(-1.0..1.0);
                }
            }
            let svd = manipulability(&jac, n).1;
            let eig = condition_from_eigenvalues(&jac, n).expect("six or seven joints");
            if svd < 2e4 {
                near += usize::from(svd > 1e3);
                let tolerance = 1e-15 * svd * svd * 50.0 + 1e-13;
                assert!((eig / svd - 1.0).abs() <= tolerance, "n = {n}: {eig} against {svd}");
            }
        }
        assert!(near >= 100, "{near} Jacobians near the threshold");
        assert_eq!(condition_from_eigenvalues(&Jacobian::zeros(), 5), None);
        let mut nan = Jacobian::identity();
        nan[(0, 0)] = f64::NAN;
        assert_eq!(condition_from_eigenvalues(&nan, 6), None);
        // Finite, but `J Jᵀ` overflows: left to the SVD, never a condition number of 0.
        let huge = Jacobian::identity() * 1e200;
        assert_eq!(condition_from_eigenvalues(&huge, 6), None);
    }

    /// Laguerre's two extremes are the full solver's largest and smallest eigenvalue, to the
    /// rounding of the reduction (`ε ‖A‖`), and it settles by itself (no fallback) on Gram
    /// matrices of Jacobians from well-conditioned to singular, on diagonal matrices with
    /// repeated eigenvalues, and on zero and identity.
    #[test]
    fn the_two_extremes_are_the_full_solvers() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(17);
        let mut cases: Vec<Matrix6<f64>> = vec![Matrix6::zeros(), Matrix6::identity()];
        for k in 0..3000 {
            let a = match k % 4 {
                3 => {
                    // Diagonal, two or more eigenvalues equal: the reduction splits.
                    let pick = [0.5, 2.0, 2.0, rng.random_range(0.1..3.0), 0.5, 1e-6];
                    Matrix6::from_diagonal(&Vector6::from_fn(|i, _| pick[(i + k) % 6]))
                }
                _ => {
                    let mut jac = Jacobian::zeros();
                    for v in jac.iter_mut() {
                        *v = rng.random_range(-1.0..1.0) * 10f64.powi(k as i32 % 3 - 1);
                    }
                    if k % 4 == 1 {
                        // Near-singular: the last row close to the first, κ up to 1e9.
                        let e = 10f64.powf(rng.random_range(-9.0..-1.0));
                        for c in 0..MAX_DOF {
                            jac[(5, c)] = jac[(0, c)] + e * rng.random_range(-1.0..1.0);
                        }
                        if k % 8 == 5 {
                            // Singular: rank 5 (one eigenvalue at zero), or rank 4 (two).
                            for c in 0..MAX_DOF {
                                jac[(5, c)] = 2.0 * jac[(0, c)];
                                if k % 16 == 13 {
                                    jac[(4, c)] = -jac[(1, c)];
                                }
                            }
                        }
                    }
                    jac * jac.transpose()
                }
            };
            cases.push(a);
        }
        for a in cases {
            let (max, min) = extreme_eigenvalues(a).unwrap_or_else(|| panic!("Laguerre settles on {a}"));
            let ev = a.symmetric_eigenvalues();
            let full_max = ev.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let full_min = ev.iter().copied().fold(f64::INFINITY, f64::min);
            let tolerance = 64.0 * f64::EPSILON * full_max.abs().max(1e-300);
            assert!((max - full_max).abs() <= tolerance, "largest {max} against {full_max}");
            assert!((min - full_min).abs() <= tolerance, "smallest {min} against {full_min}");
        }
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
                    // The same bound as nalgebra's whole inverse gives, to rounding.
                    if n >= 6 {
                        let a: Matrix6<f64> = jac * jac.transpose();
                        let full = a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt());
                        let full = full.expect("a factorisable A");
                        assert!((bound - full).abs() <= 1e-10 * full, "n = {n}: {bound} against {full}");
                    }
                }
            }
        }
    }

    /// Joint angles of the bundled rpy6 arm with its tool: random ones, and ones with
    /// exact zeros (where the mass matrix has exact zeros too, as at a script's `home`).
    fn rpy6_samples() -> (RobotModel, Vec<JointVector>) {
        let Ok(mut model) = RobotModel::from_urdf_str(crate::bundled::RPY6_URDF, None) else {
            panic!("the bundled rpy6 URDF does not load");
        };
        model.attach_payload(0.15, Vector3::new(0.0, 0.0, 0.03), Matrix3::identity() * 1e-4);
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(20);
        let mut qs = Vec::new();
        for k in 0..500 {
            let mut q = JointVector::zeros();
            for i in 0..6 {
                q[i] = if k % 5 == 0 && i % 2 == 0 {
                    0.0
                } else {
                    rng.random_range(-2.0..2.0)
                };
            }
            qs.push(q);
        }
        qs.push(JointVector::zeros());
        (model, qs)
    }

    fn same_bits<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> bool {
        a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// The controller's per-tick shortcuts compute what the general routines compute, bit
    /// for bit: the kinematic frames, one Newton–Euler forward pass for `h` and `J̇q̇`, the
    /// 6×6 block of the padded mass matrix, Λ from it, and the IK's 6×6 step (docs/performance.md,
    /// "The controller tick").
    #[test]
    fn the_controllers_shortcuts_give_the_general_routines_bits() {
        let (model, qs) = rpy6_samples();
        let tool = Isometry3::translation(0.0, 0.0, 0.045);
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(21);
        for (k, q) in qs.iter().enumerate() {
            let n = model.dof();
            let f = model.frames(&q.as_slice()[..n]);
            let kf = model.kinematic_frames(&q.as_slice()[..n]);
            for i in 0..n {
                assert!(
                    same_bits(&f.body[i].to_homogeneous(), &kf.body[i].to_homogeneous()),
                    "body {i}"
                );
                assert!(same_bits(&f.axis[i], &kf.axis[i]), "axis {i}");
            }
            let mut qd = [0.0; MAX_DOF];
            if k % 3 != 0 {
                for v in qd.iter_mut().take(n) {
                    *v = rng.random_range(-1.0..1.0);
                }
            }
            let (jac, pose) = model.jacobian(&f, &tool);
            let p = pose.translation.vector;
            let (h, bias) = model.bias_terms(&f, &qd[..n], &GRAVITY, &p);
            assert!(
                same_bits(&h, &model.rnea(&f, &qd[..n], &[0.0; MAX_DOF][..n], &GRAVITY)),
                "h"
            );
            assert!(same_bits(&bias, &model.bias_acceleration(&f, &qd[..n], &p)), "J̇q̇");

            let mut m = model.crba(&f);
            for i in 0..n {
                m[(i, i)] += 0.1 * (i + 1) as f64;
            }
            let Some(padded) = m.cholesky().map(|c| c.inverse()) else {
                panic!("M is positive definite");
            };
            let Some(block) = mass_matrix_inverse(&m, n) else {
                panic!("M is positive definite");
            };
            assert!(same_bits(&padded, &block), "M⁻¹ at {q:?}");
            let Some((lambda, a)) = task_inertia(&jac, &block) else {
                panic!("Λ exists");
            };
            let a_padded: Matrix6<f64> = jac * padded * jac.transpose();
            let eps = 1e-9 * a_padded.trace() / 6.0;
            let Some(c) = (a_padded + Matrix6::identity() * eps).cholesky() else {
                panic!("Λ exists");
            };
            assert!(same_bits(&a, &a_padded), "J M⁻¹ Jᵀ");
            assert!(same_bits(&lambda, &c.inverse()), "Λ");

            let mut e = Vector6::zeros();
            if k % 7 != 0 {
                for v in e.iter_mut() {
                    *v = rng.random_range(-0.01..0.01);
                }
            }
            for lambda in [1e-9, 0.5 * e.norm_squared() + 1e-9, 1e-6] {
                let (Some(full), Some(six)) = (
                    crate::robot::ik::dls_step(&jac, &e, lambda),
                    crate::robot::ik::dls_step_n(&jac, &e, lambda, n),
                ) else {
                    panic!("the damped step exists");
                };
                assert!(
                    (0..n).all(|i| full[i].to_bits() == six[i].to_bits()),
                    "IK step at {q:?}, e = {e:?}: {full:?} vs {six:?}"
                );
            }
        }
    }
}
