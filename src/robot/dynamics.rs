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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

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
