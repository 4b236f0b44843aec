//! The one place where rapier's glam types meet the controller's nalgebra types.

use nalgebra::{Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::{DMat3, DPose3, DQuat, DVec3};

pub fn vec_to_glam(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

pub fn vec_from_glam(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

pub fn pose_to_glam(p: &Isometry3<f64>) -> DPose3 {
    let q = p.rotation.quaternion();
    DPose3::from_parts(vec_to_glam(&p.translation.vector), DQuat::from_xyzw(q.i, q.j, q.k, q.w))
}

pub fn pose_from_glam(p: &DPose3) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

pub fn mat_to_glam(m: &Matrix3<f64>) -> DMat3 {
    // glam is column-major like nalgebra.
    DMat3::from_cols(
        DVec3::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]),
        DVec3::new(m[(0, 1)], m[(1, 1)], m[(2, 1)]),
        DVec3::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]),
    )
}
