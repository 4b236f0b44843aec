//! Forward kinematics and the geometric Jacobian of a serial chain.

use super::model::{JointKind, RobotModel};
use nalgebra::{DVector, Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};

impl RobotModel {
    /// Pose of each joint frame *after* its motion (the body frame), in the root frame.
    /// `out` must hold `dof()` elements; no allocation.
    pub fn body_poses(&self, q: &[f64], out: &mut [Isometry3<f64>]) {
        let mut t = Isometry3::identity();
        for ((j, qi), o) in self.joints.iter().zip(q).zip(out.iter_mut()) {
            t *= j.origin * joint_motion(j.kind, &j.axis, *qi);
            *o = t;
        }
    }

    /// Pose of the tip link in the root frame.
    pub fn tip_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (j, qi) in self.joints.iter().zip(q) {
            t *= j.origin * joint_motion(j.kind, &j.axis, *qi);
        }
        t * self.tip_offset
    }

    /// Geometric Jacobian of a point fixed to the last body, `tool` giving its frame relative
    /// to the tip link. Rows: linear x, y, z then angular x, y, z, world-aligned.
    /// Returns the point's pose as well.
    pub fn jacobian(&self, q: &[f64], tool: &Isometry3<f64>, jac: &mut Matrix6xX<f64>) -> Isometry3<f64> {
        // Pass 1: the end point. Pass 2: each joint's axis and origin in world give its
        // column, `[a × (p − o); a]` for revolute and `[a; 0]` for prismatic joints.
        let end = self.tip_pose(q) * tool;
        let p = end.translation.vector;
        let mut t = Isometry3::identity();
        for (i, (j, qi)) in self.joints.iter().zip(q).enumerate() {
            t *= j.origin;
            let a = t.rotation * j.axis.into_inner();
            let (lin, ang) = match j.kind {
                JointKind::Prismatic => (a, Vector3::zeros()),
                _ => (a.cross(&(p - t.translation.vector)), a),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
            t *= joint_motion(j.kind, &j.axis, *qi);
        }
        end
    }

    /// Uniform random joint angles within the limits (±π for unlimited joints).
    pub fn random_q(&self, rng: &mut impl rand::Rng) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| {
                let (lo, hi) = if j.lower.is_finite() {
                    (j.lower, j.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                rng.random_range(lo..=hi)
            })
            .collect()
    }

    /// Midpoint of the joint ranges (zero for unlimited joints): a neutral IK seed.
    pub fn neutral_q(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.dof(),
            self.joints.iter().map(|j| {
                if j.lower.is_finite() && j.upper.is_finite() {
                    0.5 * (j.lower + j.upper)
                } else {
                    0.0
                }
            }),
        )
    }
}

/// The motion a joint adds at position `q`.
pub fn joint_motion(kind: JointKind, axis: &nalgebra::Unit<Vector3<f64>>, q: f64) -> Isometry3<f64> {
    match kind {
        JointKind::Prismatic => {
            Isometry3::from_parts(Translation3::from(axis.into_inner() * q), UnitQuaternion::identity())
        }
        _ => Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(axis, q)),
    }
}
