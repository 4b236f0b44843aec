//! Friction compensation `F̂_d` (eq. 10; docs/method.md §11.10): the sliding friction the
//! motion must overcome, as a force along the sliding direction in the task frame. The
//! law adds it once, in `Γ = H + F̂_d` (§11.1).

use crate::plan::{FrictionModel, Switching};
use nalgebra::{Vector3, Vector6};

/// `F̂_d` for one tick, task frame (no moment part).
///
/// - `tangent`: the path's unit tangent (task frame); the sliding direction is its part
///   on the position-controlled axes, normalised.
/// - `speed`: the path speed; no compensation while the tool does not slide.
/// - `measured`: the wrench the tool applies (task frame). With a fixed μ the normal
///   force is the *measured* force on the force-controlled axes, `‖S_f F‖` (not the
///   target: during a ramp, an overshoot or a loss of contact the friction follows the
///   real load); with `friction sensor` the magnitude is the measured force along the
///   sliding direction.
pub fn compensation(
    model: FrictionModel,
    s: &Switching,
    measured: &Vector6<f64>,
    tangent: &Vector3<f64>,
    speed: f64,
) -> Vector6<f64> {
    if speed <= 0.0 {
        return Vector6::zeros();
    }
    let select = |mask: [u8; 3], v: Vector3<f64>| v.component_mul(&Vector3::from(mask.map(f64::from)));
    let slide = select(s.s_p, *tangent);
    let Some(direction) = slide.try_normalize(1e-9) else {
        return Vector6::zeros();
    };
    let force = Vector3::new(measured[0], measured[1], measured[2]);
    let magnitude = match model {
        FrictionModel::Fixed { mu } => mu * select(s.s_f, force).norm(),
        FrictionModel::Sensor => select(s.s_p, force).dot(&direction).abs(),
    };
    let f = direction * magnitude;
    Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
}
