//! The force/moment loop (eq. 10, 6th line) with our documented damping term:
//! `F_fm = F_ref + K_fm Σ_steps (F_ref − F) − D_f Ẋ` (docs/method.md §10, §11.3), or the
//! patent's literal form without `D_f` (`ForceLoop::Literal`).
//!
//! Sign: `F` is the wrench the tool applies to the surface, the same sense as `F_ref`, so
//! a shortfall (`F < F_ref`) must raise the command. The patent prints `F_ref − K_fm Σ(…)`,
//! which is positive feedback under this convention (docs/method.md §11.2). Only
//! force/moment-selected components are used.

use crate::plan::{ForceLoop as LoopKind, Gains};
use nalgebra::Vector6;

#[derive(Clone, Copy, Debug, Default)]
pub struct ForceLoop {
    /// `Σ_steps (F_ref − F)` on the selected axes.
    pub integral: Vector6<f64>,
}

impl ForceLoop {
    pub fn reset(&mut self) {
        self.integral = Vector6::zeros();
    }

    /// One control step. `s` selects the force/moment axes; `xd` is the task-frame twist.
    pub fn update(
        &mut self,
        f_ref: &Vector6<f64>,
        f: &Vector6<f64>,
        s: &Vector6<f64>,
        xd: &Vector6<f64>,
        gains: &Gains,
    ) -> Vector6<f64> {
        self.integral += s.component_mul(&(f_ref - f));
        let mut out = f_ref + self.integral * gains.force_integral;
        if gains.force_loop == LoopKind::Damped {
            out -= Vector6::from(gains.force_damping).component_mul(xd);
        }
        s.component_mul(&out)
    }
}
