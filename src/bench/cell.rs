//! Running one cell and judging it by the criteria of docs/results.md (written before the
//! first sweep was looked at).

use super::grid::Cell;
use super::probe::{Probe, ProbeFigures, Trace};
use super::scene;
use crate::control::ControlError;
use crate::diag::SourceFile;
use crate::runtime::{ModelError, RunOptions, Session, StepOutcome, StopReason};
use crate::sim::{SensorConfig, SimConfig};
use serde::{Deserialize, Serialize};

/// How a cell ended (docs/results.md, "Verdicts"), checked in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The state blew up: the simulator diverged, a value became non-finite, the arm hit a
    /// singularity or a matrix could not be inverted.
    Diverged,
    /// Any other protective stop: force, moment, tilt (5°) or path (20 mm) limit, contact
    /// lost, effort saturation, the IK of joint-hybrid not converging, no contact.
    Stopped,
    /// Completed, but over the moving phase the eraser tilted past 1°, or contact was lost
    /// for more than 1 % of it, or the high-passed normal force exceeds 10 % of the target
    /// (RMS), or the high-passed tilting moment exceeds 0.05 N·m (RMS), or the high-passed
    /// torque command exceeds 1 N·m (RMS) on any joint.
    Oscillating,
    /// Completed with none of the above.
    Stable,
}

/// Thresholds of [`Verdict::Oscillating`] (docs/results.md).
pub const MAX_STABLE_TILT_DEG: f64 = 1.0;
pub const MAX_STABLE_CONTACT_LOSS: f64 = 0.01;
pub const MAX_STABLE_FORCE_OSCILLATION: f64 = 0.10;
pub const MAX_STABLE_MOMENT_OSCILLATION: f64 = 0.05;
pub const MAX_STABLE_TORQUE_OSCILLATION: f64 = 1.0;
/// A cell "reaches its speed" when the TCP's peak speed is within 5 % of the nominal (the
/// run summary's rule for a path's reference).
pub use crate::runtime::summary::SPEED_REACHED;

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Diverged => "diverged",
            Verdict::Stopped => "stopped",
            Verdict::Oscillating => "oscillating",
            Verdict::Stable => "stable",
        }
    }
}

/// One cell's figures. Statistics are over the hybrid step's moving phase (touchdown,
/// ramp and settling excluded); `None` when the run stopped before it began.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    pub id: String,
    pub cell: Cell,
    pub verdict: Verdict,
    /// Which of the oscillation criteria fired (empty unless `oscillating`).
    pub reasons: Vec<String>,
    /// The verdict with the amended torque criterion (over the cruise only; docs/results.md,
    /// "Amendment"), and its reasons.
    pub amended: Verdict,
    pub amended_reasons: Vec<String>,
    /// The protective stop, if any: its message and the command it stopped.
    pub stop: Option<String>,
    pub stopped_in: Option<String>,
    /// Simulated duration of the whole cell script, s.
    pub duration: f64,
    /// Ticks in the moving phase.
    pub samples: usize,
    pub force_target: f64,
    pub force_error_rms: Option<f64>,
    pub force_error_max: Option<f64>,
    pub peak_tilt_deg: Option<f64>,
    /// Time without contact over the moving phase's duration.
    pub contact_loss_fraction: Option<f64>,
    pub probe: ProbeFigures,
    /// Whether the TCP reached 95 % of the nominal speed.
    pub reached_speed: bool,
}

/// Run `cell`; with `trace_every`, keep every so many ticks of the hybrid step for the
/// figures.
pub fn run(cell: &Cell, trace_every: Option<usize>) -> Result<(CellResult, Vec<Trace>), String> {
    let source = SourceFile::new(format!("{}.tact", cell.id()), scene::script(cell));
    let (plan, diags) = crate::plan::compile(&source, &crate::bundled::loader());
    let Some(plan) = plan else {
        // The checker's kinematic walk (E047-E049, E053, E054) refusing the scene at this speed is
        // a result: the arm cannot run the wipe that fast within its margins, which the run
        // would end in a joint limit. Any other error is the bench's own bug.
        if let Some(d) = diags.iter().find(|d| KINEMATIC.contains(&d.code)) {
            if diags.iter().all(|d| KINEMATIC.contains(&d.code) || !d.is_error()) {
                return Ok((refused(cell, d), Vec::new()));
            }
        }
        let first = diags.first().map_or(String::new(), |d| d.render(&source));
        return Err(format!(
            "the scene script of cell {} does not check:\n{first}",
            cell.id()
        ));
    };
    let options = options(cell);
    let mut probe = Probe::new(options.sim.dt, cell.speed, trace_every);
    let mut session = Session::simulated(&plan, options).map_err(|e| format!("cell {}: {e}", cell.id()))?;
    session.record_to(&mut probe);
    let summary = session.run();
    let hybrid = summary.steps.iter().find_map(|s| s.metrics.as_ref());
    let stopped = summary.steps.iter().find_map(|s| match &s.outcome {
        StepOutcome::Stopped(r) => Some((r.clone(), s.command.clone())),
        _ => None,
    });
    let figures = probe.figures();
    let samples = hybrid.map_or(0, |m| m.samples);
    let moving = samples > 0;
    let dt = options.sim.dt;
    let result = CellResult {
        id: cell.id(),
        cell: *cell,
        verdict: Verdict::Stable,
        reasons: Vec::new(),
        amended: Verdict::Stable,
        amended_reasons: Vec::new(),
        stop: stopped.as_ref().map(|(r, _)| r.to_string()),
        stopped_in: stopped.as_ref().map(|(_, c)| c.clone()),
        duration: summary.duration,
        samples,
        force_target: hybrid.map_or(0.0, |m| m.target()),
        force_error_rms: hybrid.filter(|_| moving).map(|m| m.rms_error()),
        force_error_max: hybrid.filter(|_| moving).map(|m| m.max_error()),
        peak_tilt_deg: hybrid.filter(|_| moving).map(|m| m.peak_tilt().to_degrees()),
        contact_loss_fraction: hybrid
            .filter(|_| moving)
            .map(|m| m.contact_loss / (m.samples as f64 * dt)),
        probe: figures,
        reached_speed: figures.peak_speed >= SPEED_REACHED * cell.speed,
    };
    let stop = stopped.as_ref().map(|(r, _)| r);
    let (verdict, reasons) = judge(&result, stop, false);
    let (amended, amended_reasons) = judge(&result, stop, true);
    Ok((
        CellResult {
            verdict,
            reasons,
            amended,
            amended_reasons,
            ..result
        },
        probe.trace,
    ))
}

/// The checker's diagnostics that say the arm cannot run a motion (docs/errors.md): its
/// joint ranges, speeds, singularities and (E054) torques.
const KINEMATIC: [crate::diag::Code; 5] = [
    crate::diag::Code::E047,
    crate::diag::Code::E048,
    crate::diag::Code::E049,
    crate::diag::Code::E053,
    crate::diag::Code::E054,
];

/// A cell whose scene `check` refuses on a kinematic ground: stopped before it moved, the
/// diagnostic as its stop (no figures).
fn refused(cell: &Cell, d: &crate::diag::Diagnostic) -> CellResult {
    let stop = format!("refused by `check` ({:?}): {}", d.code, d.message);
    CellResult {
        id: cell.id(),
        cell: *cell,
        verdict: Verdict::Stopped,
        reasons: Vec::new(),
        amended: Verdict::Stopped,
        amended_reasons: Vec::new(),
        stop: Some(stop),
        stopped_in: Some("check".into()),
        duration: 0.0,
        samples: 0,
        force_target: 0.0,
        force_error_rms: None,
        force_error_max: None,
        peak_tilt_deg: None,
        contact_loss_fraction: None,
        probe: ProbeFigures::default(),
        reached_speed: false,
    }
}

/// The plant and model of a cell: the realistic sensor and model error unless switched off.
pub fn options(cell: &Cell) -> RunOptions {
    let sensor = if cell.realism.sensor {
        SensorConfig::realistic(cell.seed)
    } else {
        SensorConfig {
            seed: cell.seed,
            ..SensorConfig::default()
        }
    };
    RunOptions {
        sim: SimConfig {
            sensor,
            ..SimConfig::default()
        },
        model_error: if cell.realism.model {
            ModelError::REALISTIC
        } else {
            ModelError::default()
        },
        ..RunOptions::default()
    }
}

/// The verdict by docs/results.md's criteria, with the oscillation criteria that fired;
/// `amended`: the torque criterion over the cruise only (docs/results.md, "Amendment").
pub fn judge(r: &CellResult, stop: Option<&StopReason>, amended: bool) -> (Verdict, Vec<String>) {
    if let Some(reason) = stop {
        let v = match reason {
            StopReason::Plant { .. }
            | StopReason::Control(
                ControlError::NonFinite { .. }
                | ControlError::Singular { .. }
                | ControlError::BadMassMatrix
                | ControlError::NotInvertible { .. },
            ) => Verdict::Diverged,
            _ => Verdict::Stopped,
        };
        return (v, Vec::new());
    }
    let target = r.force_target.max(1e-9);
    let p = &r.probe;
    let criteria = [
        (r.peak_tilt_deg.is_some_and(|t| t > MAX_STABLE_TILT_DEG), "tilt"),
        (
            r.contact_loss_fraction.is_some_and(|c| c > MAX_STABLE_CONTACT_LOSS),
            "contact",
        ),
        (p.force_oscillation > MAX_STABLE_FORCE_OSCILLATION * target, "force"),
        (p.moment_oscillation > MAX_STABLE_MOMENT_OSCILLATION, "moment"),
        (
            if amended {
                p.cruise_torque_oscillation
            } else {
                p.torque_oscillation
            } > MAX_STABLE_TORQUE_OSCILLATION,
            "torque",
        ),
    ];
    let reasons: Vec<String> = criteria
        .iter()
        .filter(|(hit, _)| *hit)
        .map(|(_, n)| n.to_string())
        .collect();
    if reasons.is_empty() {
        (Verdict::Stable, reasons)
    } else {
        (Verdict::Oscillating, reasons)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::grid::{Friction, Mismatch, Realism, Scene};
    use crate::plan::{ForceLoop, Policy};

    /// A speed the checker refuses on kinematic grounds (the whiteboard at 1.2 m/s turns
    /// joint 4 past 80 % of its velocity limit, E049) is a stopped cell, not a failed sweep.
    #[test]
    fn a_cell_the_checker_refuses_kinematically_is_a_stopped_result() {
        let cell = Cell {
            scene: Scene::Whiteboard,
            policy: Policy::Case1,
            speed: 1.2,
            mismatch: Mismatch::ALL[0],
            force_loop: ForceLoop::Damped,
            friction: Friction::Fixed,
            motion_hz: None,
            realism: Realism::REALISTIC,
            seed: 0,
        };
        let (r, trace) = run(&cell, None).expect("a result, not an error");
        assert_eq!(r.verdict, Verdict::Stopped);
        assert!(trace.is_empty());
        let stop = r.stop.expect("the refusal as the stop");
        assert!(stop.starts_with("refused by `check` (E04"), "{stop}");
    }
}
