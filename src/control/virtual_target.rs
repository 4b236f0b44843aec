//! Virtual targets, eqs. (4) and (5): along force-controlled axes the position target is
//! the current position, about moment-controlled axes the orientation target keeps the
//! current angles, so the motion loop does not fight the force loop.

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

use super::orientation::separate;
use crate::plan::Switching;
use nalgebra::{Rotation3, Vector3};

/// Eq. (4): `p̂_ref = S_p p_ref + S_f p`, all in task-frame coordinates.
pub fn position(s: &Switching, p_ref: &Vector3<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    for i in 0..3 {
        out[i] = f64::from(s.s_p[i]) * p_ref[i] + f64::from(s.s_f[i]) * p[i];
    }
    out
}

/// Eq. (5): `φ̂_ref = S_o G(φ_ref) + S_m G(φ)` through the orientation component separation.
pub fn orientation(s: &Switching, r_ref: &Rotation3<f64>, r: &Rotation3<f64>) -> Rotation3<f64> {
    separate(r_ref, r, s.s_m.map(|v| v == 1), [0.0; 3])
}
