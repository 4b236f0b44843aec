//! Switching matrices (docs/method.md §3): `S = diag(S_f, S_m)` of eq. (7) as a 6×6 diagonal.

use crate::plan::Switching;
use nalgebra::{Matrix6, Vector6};

/// Diagonal of `S`: 1 on force/moment-controlled directions of the task frame.
pub fn s_vector(s: &Switching) -> Vector6<f64> {
    Vector6::from(s.s_diagonal())
}

/// `S` as a matrix.
pub fn s_matrix(s: &Switching) -> Matrix6<f64> {
    Matrix6::from_diagonal(&s_vector(s))
}

/// `I − S`: the motion-controlled directions.
pub fn motion_matrix(s: &Switching) -> Matrix6<f64> {
    Matrix6::identity() - s_matrix(s)
}
