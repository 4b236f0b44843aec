//! Orientation component separation (姿勢成分分離, Fig. 3; docs/method.md §6) for eq. (5).
//!
//! A rotation is decomposed into three rotations about the task frame's axes, in an order
//! chosen from the moment-selection pattern `(sx, sy, sz)`: the axis that differs from the
//! other two comes first, then the cyclic order x→z→y, y→x→z, z→y→x (docs/method.md §6; the patent's
//! rows 100 and 011 print θz for θx, a typo). Selected angles are taken from the current
//! orientation (plus the moment loop's change Δ), the others from the target, and the
//! three are recomposed (姿勢統合).

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

use nalgebra::{Rotation3, Unit, Vector3};

/// Axis indices of the three factors, first to last, for a selection pattern.
pub fn order(pattern: [bool; 3]) -> [usize; 3] {
    let count = pattern.iter().filter(|s| **s).count();
    // The axis that differs from the other two: the selected one if only one is, the
    // unselected one if two are. 000 and 111 use no decomposition; any order serves.
    let first = match count {
        1 => pattern.iter().position(|s| *s),
        2 => pattern.iter().position(|s| !*s),
        _ => Some(0),
    }
    .unwrap_or(0);
    match first {
        0 => [0, 2, 1],
        1 => [1, 0, 2],
        _ => [2, 1, 0],
    }
}

fn axis_rotation(axis: usize, angle: f64) -> Rotation3<f64> {
    let mut v = Vector3::zeros();
    v[axis] = 1.0;
    Rotation3::from_axis_angle(&Unit::new_unchecked(v), angle)
}

/// Angles `(θa, θb, θc)` with `R = R_a(θa) R_b(θb) R_c(θc)` for the axis order `[a, b, c]`
/// (a permutation of x, y, z). Closed form for Tait–Bryan angles of any axis order.
pub fn decompose(r: &Rotation3<f64>, ord: [usize; 3]) -> [f64; 3] {
    let [a, b, c] = ord;
    // Sign of the permutation: +1 for cyclic (x,y,z), (y,z,x), (z,x,y).
    let sign = if (a + 1) % 3 == b { 1.0 } else { -1.0 };
    let m = r.matrix();
    let sb = (sign * m[(a, c)]).clamp(-1.0, 1.0);
    let tb = sb.asin();
    if sb.abs() < 1.0 - 1e-12 {
        let ta = (-sign * m[(b, c)]).atan2(m[(c, c)]);
        let tc = (-sign * m[(a, b)]).atan2(m[(a, a)]);
        [ta, tb, tc]
    } else {
        // Gimbal lock: only θa ± θc is defined; put it all into θa.
        let ta = (sign * m[(c, b)]).atan2(m[(b, b)]);
        [ta, tb, 0.0]
    }
}

pub fn recompose(angles: [f64; 3], ord: [usize; 3]) -> Rotation3<f64> {
    axis_rotation(ord[0], angles[0]) * axis_rotation(ord[1], angles[1]) * axis_rotation(ord[2], angles[2])
}

/// Eq. (5) with Fig. 3: the virtual target orientation `R̂_ref` (in the task frame) from
/// the target `r_ref` and current `r` orientations (both in the task frame), the
/// moment-selection pattern and the moment loop's angle changes `delta` (per axis).
pub fn separate(r_ref: &Rotation3<f64>, r: &Rotation3<f64>, pattern: [bool; 3], delta: [f64; 3]) -> Rotation3<f64> {
    match pattern.iter().filter(|s| **s).count() {
        0 => *r_ref,
        3 => *r * recompose([delta[0], delta[1], delta[2]], [0, 1, 2]),
        _ => {
            let ord = order(pattern);
            let target = decompose(r_ref, ord);
            let current = decompose(r, ord);
            let mut mixed = target;
            for k in 0..3 {
                let axis = ord[k];
                if pattern[axis] {
                    mixed[k] = current[k] + delta[axis];
                }
            }
            recompose(mixed, ord)
        }
    }
}
