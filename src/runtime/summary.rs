//! What a run reports: per step outcome, wipe metrics, expectations. Deterministic text.

use super::stats::Stats;
use crate::number::Num;
use crate::plan::{ExpectationSpec, Metric, Plan, Policy, SpeedUnit, Statistic, Switching};
use nalgebra::Vector6;
use std::fmt;

mod json;

#[derive(Clone, Debug, PartialEq)]
pub enum StepOutcome {
    Done,
    GuardFired(String),
    Skipped(String),
    Stopped(super::StopReason),
}

/// A path's reference reached its speed if it came within 5 % of it (the bench's criterion).
pub const SPEED_REACHED: f64 = 0.95;

/// A tool whose path deviation reaches this share of its path's length, and at least
/// [`HELD_BACK_MIN`], was held back (by a wall, by a face resting beyond the part, by more
/// friction than declared): it did not do the path. A quarter, not a half (tester round 6:
/// a disc a 2 mm step held 14.3 mm behind its 30 mm path, 48 %, exited 0); the bundled
/// programs deviate 6 % at most (4.15 mm of the housing's 66 mm edge), tracking lag on a
/// short path a few per cent.
pub const HELD_BACK: f64 = 0.25;
/// ... and at least this deviation, m: under a millimetre a short path's tracking lag or a
/// tool's slide on a tilted part is no hold (round 6: 0.56 mm on a 1 mm path, drifting
/// sideways at the part's own μ, was called held back).
pub const HELD_BACK_MIN: f64 = 1e-3;

/// Force error, tilt and contact of one hybrid step, over its moving phase (the landing
/// and settling are kept out): each signal's full statistics, per tick.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridMetrics {
    pub policy: Policy,
    pub speed: f64,
    /// The unit the script wrote the speed in, for the text summary.
    pub speed_unit: SpeedUnit,
    pub force_ref: [f64; 3],
    pub switching: Switching,
    pub samples: usize,
    /// Normal force: the norm of the applied force on the force-controlled axes, N.
    pub force: Stats,
    /// Its error against the target, N.
    pub force_error: Stats,
    /// The applied moment's magnitude about the TCP, N·m.
    pub moment: Stats,
    /// Tilt of the tool face against the surface, rad.
    pub tilt: Stats,
    /// Deviation from the path on the position-controlled axes, m.
    pub path_error: Stats,
    /// Time without contact, s.
    pub contact_loss: f64,
    /// Fewest face corners that carried load at one tick while moving (4: flat face);
    /// `None` when the plant cannot tell (a real arm has no observer).
    pub min_corners: Option<u32>,
    /// Whether the tool has a flat rectangular face (a box), so that "corners" mean
    /// something; round tools (cylinder, sphere) report contact points instead.
    pub face_tool: bool,
    /// Fewest and most contact points carrying load at one tick while touching (`None`:
    /// the plant cannot tell).
    pub contact_points: Option<(usize, usize)>,
    /// The force error on each force-controlled axis separately (task frame x, y, z), N.
    pub axis_error: [Stats; 3],
    /// Σ tangential and Σ normal contact force while cruising at constant speed.
    pub friction_tangential: f64,
    pub friction_normal: f64,
    /// The fastest the path's reference moved over the counted ticks, m/s: below `speed`
    /// where the path is too short for its profile to reach it.
    pub peak_speed: f64,
    /// The length of the step's path, m (0 for a hold).
    pub path_length: f64,
}

impl HybridMetrics {
    pub fn new(policy: Policy, speed: f64, force_ref: [f64; 3], switching: Switching) -> Self {
        HybridMetrics {
            policy,
            speed,
            speed_unit: SpeedUnit::default(),
            force_ref,
            switching,
            samples: 0,
            force: Stats::default(),
            force_error: Stats::default(),
            moment: Stats::default(),
            tilt: Stats::default(),
            path_error: Stats::default(),
            contact_loss: 0.0,
            min_corners: None,
            face_tool: true,
            contact_points: None,
            axis_error: [Stats::default(); 3],
            friction_tangential: 0.0,
            friction_normal: 0.0,
            peak_speed: 0.0,
            path_length: 0.0,
        }
    }

    /// One tick: `applied` is the wrench the tool applies, task frame.
    pub fn record(&mut self, applied: &Vector6<f64>, tilt: f64, touching: bool, deviation: f64, dt: f64) {
        let mut err2 = 0.0;
        let mut force2 = 0.0;
        for i in 0..3 {
            if self.switching.s_f[i] == 1 {
                let e = applied[i] - self.force_ref[i];
                self.axis_error[i].push(e.abs());
                err2 += e.powi(2);
                force2 += applied[i].powi(2);
            }
        }
        self.samples += 1;
        self.force_error.push(err2.sqrt());
        self.force.push(force2.sqrt());
        self.moment.push(applied.fixed_rows::<3>(3).norm());
        self.tilt.push(tilt);
        self.path_error.push(deviation);
        if !touching {
            self.contact_loss += dt;
        }
    }

    pub fn record_corners(&mut self, corners: u32) {
        self.min_corners = Some(self.min_corners.map_or(corners, |c| c.min(corners)));
    }

    pub fn record_points(&mut self, points: usize) {
        self.contact_points = Some(
            self.contact_points
                .map_or((points, points), |(lo, hi)| (lo.min(points), hi.max(points))),
        );
    }

    /// Force-controlled axes.
    pub fn force_axes(&self) -> usize {
        self.switching.s_f.iter().filter(|s| **s == 1).count()
    }

    pub fn record_friction(&mut self, tangential: f64, normal: f64) {
        self.friction_tangential += tangential;
        self.friction_normal += normal;
    }

    /// Whether the tool was held back along its path: its deviation reached a quarter of the path's
    /// length (a tester's disc resting beyond an edge's ends fell 7.8 mm behind an 8 mm path
    /// and the step read "done" with a sensed μ of 2.2 for the part's 0.25).
    pub fn held_back(&self) -> bool {
        let d = self.max_deviation();
        self.path_length > 0.0 && d >= HELD_BACK * self.path_length && d >= HELD_BACK_MIN
    }

    /// Whether the path's reference fell short of the commanded speed (under 95 % of it).
    pub fn speed_not_reached(&self) -> bool {
        self.speed > 0.0 && self.peak_speed < SPEED_REACHED * self.speed
    }

    /// Sensed friction coefficient while cruising (`None` before any cruise sample, and
    /// with more than one force axis, where tangential and normal are not defined).
    pub fn friction_ratio(&self) -> Option<f64> {
        (self.friction_normal > 0.0 && self.force_axes() == 1).then(|| self.friction_tangential / self.friction_normal)
    }

    pub fn mean_error(&self) -> f64 {
        self.force_error.mean().unwrap_or(0.0)
    }
    pub fn rms_error(&self) -> f64 {
        self.force_error.rms().unwrap_or(0.0)
    }
    pub fn max_error(&self) -> f64 {
        self.force_error.get(Statistic::Max).unwrap_or(0.0)
    }
    pub fn mean_force(&self) -> f64 {
        self.force.mean().unwrap_or(0.0)
    }
    pub fn peak_tilt(&self) -> f64 {
        self.tilt.get(Statistic::Max).unwrap_or(0.0)
    }
    pub fn max_deviation(&self) -> f64 {
        self.path_error.get(Statistic::Max).unwrap_or(0.0)
    }
    pub fn target(&self) -> f64 {
        (0..3)
            .filter(|i| self.switching.s_f[*i] == 1)
            .map(|i| self.force_ref[i].powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// One executed step. As JSON: `command`, `line`, `outcome`, `duration` (s), `metrics`
/// (hybrid steps, else `null`), and, only when there are any, `recoveries` (the
/// re-approaches of `on contact_lost retry`) and `notes`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StepReport {
    pub command: String,
    pub line: usize,
    /// The command in the script (the JSON has its `line`).
    #[serde(skip)]
    pub source: crate::plan::SourceRef,
    pub outcome: StepOutcome,
    pub duration: f64,
    pub metrics: Option<HybridMetrics>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub recoveries: Vec<super::Recovery>,
    /// What the step did that the script may not have meant (a guard that overshot).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ExpectationResult {
    pub spec: ExpectationSpec,
    pub measured: Option<f64>,
    pub holds: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub task: String,
    pub steps: Vec<StepReport>,
    pub stop: Option<super::Stop>,
    pub duration: f64,
    pub saturated_ticks: usize,
    pub expectations: Vec<ExpectationResult>,
}

impl RunSummary {
    pub fn new(
        plan: &Plan,
        steps: Vec<StepReport>,
        stop: Option<super::Stop>,
        duration: f64,
        saturated_ticks: usize,
    ) -> Self {
        let hybrid: Vec<&HybridMetrics> = steps.iter().filter_map(|s| s.metrics.as_ref()).collect();
        let expectations = plan
            .expectations
            .iter()
            .map(|e| {
                let measured = measure(e, &hybrid, duration);
                let holds = stop.is_none() && measured.is_some_and(|m| e.cmp.holds(m, e.value));
                ExpectationResult {
                    spec: *e,
                    measured,
                    holds,
                }
            })
            .collect();
        RunSummary {
            task: plan.task.clone(),
            steps,
            stop,
            duration,
            saturated_ticks,
            expectations,
        }
    }

    /// Each expectation that did not hold after a completed run, as an `E061` diagnostic at
    /// its `expect` statement. After a protective stop nothing is evaluated.
    pub fn failed_expectations(&self) -> impl Iterator<Item = crate::diag::Diagnostic> + '_ {
        let completed = self.stop.is_none();
        self.expectations
            .iter()
            .filter(move |e| completed && !e.holds)
            .map(|e| {
                let (u, k) = unit(e.spec.metric);
                let measured = e.measured.map_or("it was not measured".to_string(), |m| {
                    format!("measured {:.3} {u}", Num(m * k))
                });
                crate::diag::Diagnostic::error(
                    crate::diag::Code::E061,
                    crate::diag::Span::new(e.spec.span.start, e.spec.span.end),
                    format!("expectation not met: {}, {measured}", e.spec_text()),
                )
                .label("this expectation")
            })
    }

    /// The hybrid steps whose tool was held back along its path, each as an `E121`
    /// diagnostic at its command: the arm did not stop, but the step did not do its path, so
    /// the run did not do what the script says (exit status 4, as a failed `expect`).
    pub fn held_back_steps(&self) -> impl Iterator<Item = crate::diag::Diagnostic> + '_ {
        self.held_back_reports().map(|(r, m)| {
            crate::diag::Diagnostic::error(
                crate::diag::Code::E121,
                super::stop::command_keyword(&r.command, &r.source),
                format!(
                    "the tool was held back: it fell {:.2} mm behind its {:.2} mm path",
                    Num(m.max_deviation() * 1e3),
                    Num(m.path_length * 1e3)
                ),
            )
            .label(format!("this `{}` did not do its path", r.command))
            .help(
                "something holds the tool: a wall the path runs into, the tool's face resting on a part beyond \
                 the path's end (`tactus mesh` draws the part's edges), or a part with more friction than the script \
                 declares; move the path or declare the friction, or `limit deviation` to stop there",
            )
        })
    }

    /// The steps held back along their paths, with their figures. A step that stopped is not
    /// one of them: its own E060 says why.
    fn held_back_reports(&self) -> impl Iterator<Item = (&StepReport, &HybridMetrics)> + '_ {
        self.steps
            .iter()
            .filter(|r| !matches!(r.outcome, StepOutcome::Stopped(_)))
            .filter_map(|r| Some((r, r.metrics.as_ref().filter(|m| m.held_back())?)))
    }

    /// The run completed, no step was held back along its path, and every expectation
    /// holds.
    pub fn ok(&self) -> bool {
        self.stop.is_none() && !self.held_back() && self.expectations.iter().all(|e| e.holds)
    }

    fn held_back(&self) -> bool {
        self.held_back_count() > 0
    }

    fn held_back_count(&self) -> usize {
        self.held_back_reports().count()
    }
}

/// An expectation's statistic over the run: the hybrid steps' signals merged in order
/// (contact loss: the steps' totals as the series; duration: the run's, one value).
fn measure(e: &ExpectationSpec, hybrid: &[&HybridMetrics], duration: f64) -> Option<f64> {
    let merged =
        |signal: fn(&HybridMetrics) -> &Stats| hybrid.iter().fold(Stats::default(), |acc, h| acc.merged(signal(h)));
    let series = match e.metric {
        Metric::Duration => return Some(duration),
        Metric::Tilt => merged(|h| &h.tilt),
        Metric::ForceError => merged(|h| &h.force_error),
        Metric::Force => merged(|h| &h.force),
        Metric::Moment => merged(|h| &h.moment),
        Metric::PathError => merged(|h| &h.path_error),
        Metric::ContactLoss => {
            let mut s = Stats::default();
            hybrid.iter().for_each(|h| s.push(h.contact_loss));
            s
        }
    };
    series.get(e.statistic)
}

fn unit(m: Metric) -> (&'static str, f64) {
    match m {
        Metric::Tilt => ("°", 1f64.to_degrees()),
        Metric::ForceError | Metric::Force => ("N", 1.0),
        Metric::Moment => ("Nm", 1.0),
        Metric::ContactLoss | Metric::Duration => ("s", 1.0),
        Metric::PathError => ("mm", 1e3),
    }
}

impl RunSummary {
    /// Step `i` (0-based) as the summary prints it: its line and, for a hybrid step, its
    /// metrics (the REPL's `next` prints the same text).
    pub fn step_text(&self, i: usize) -> String {
        let mut text = String::new();
        // Writing into a String cannot fail.
        let _ = self.write_step(&mut text, i);
        text
    }

    fn write_step(&self, f: &mut dyn fmt::Write, i: usize) -> fmt::Result {
        let Some(s) = self.steps.get(i) else {
            return Ok(());
        };
        let outcome = s.outcome.text();
        writeln!(
            f,
            "  {:>2}. line {:>3} {:<12} {:>7.3} s  {outcome}",
            i + 1,
            s.line,
            s.command,
            s.duration
        )?;
        if let Some(m) = s.metrics.as_ref().filter(|m| m.samples > 0) {
            writeln!(
                f,
                "      policy {} {}: normal force mean {:.3} N (target {:.1} N), error mean {:.3} N, RMS {:.3} N ({:.1} %), max {:.3} N",
                m.policy.name(),
                if m.speed_not_reached() {
                    format!(
                        "at {} (the path is too short to reach it: its reference peaks at {})",
                        m.speed_unit.show(m.speed),
                        m.speed_unit.show(m.peak_speed)
                    )
                } else if m.speed > 0.0 {
                    format!("at {}", m.speed_unit.show(m.speed))
                } else {
                    "holding still".to_string()
                },
                Num(m.mean_force()),
                Num(m.target()),
                Num(m.mean_error()),
                Num(m.rms_error()),
                Num(100.0 * m.rms_error() / m.target().max(1e-9)),
                Num(m.max_error())
            )?;
            writeln!(
                f,
                "      peak tilt {:.3}°, {}, contact lost {:.3} s, max path deviation {:.2} mm{}",
                Num(m.peak_tilt().to_degrees()),
                contact_text(m),
                Num(m.contact_loss),
                Num(m.max_deviation() * 1e3),
                m.friction_ratio().map_or(String::new(), |mu| {
                    let held = if m.held_back() {
                        " (the tool held back: not the part's)"
                    } else {
                        ""
                    };
                    format!(", sensed friction μ {:.3}{held}", Num(mu))
                })
            )?;
            if m.held_back() {
                writeln!(
                    f,
                    "      held back: the tool fell {:.2} mm behind its {:.2} mm path (a wall, a face resting beyond the part, or more friction than declared holds it)",
                    Num(m.max_deviation() * 1e3),
                    Num(m.path_length * 1e3)
                )?;
            }
            if m.force_axes() > 1 {
                let axes: Vec<String> = (0..3)
                    .filter(|i| m.switching.s_f[*i] == 1)
                    .map(|i| {
                        let e = &m.axis_error[i];
                        format!(
                            "{} RMS {:.3} N, max {:.3} N",
                            ["x", "y", "z"][i],
                            Num(e.rms().unwrap_or(0.0)),
                            Num(e.get(Statistic::Max).unwrap_or(0.0))
                        )
                    })
                    .collect();
                writeln!(f, "      force error per axis: {}", axes.join("; "))?;
            }
        }
        for r in &s.recoveries {
            writeln!(f, "      contact lost; {}", r.text())?;
        }
        for n in &s.notes {
            writeln!(f, "      note: {n}")?;
        }
        if let (StepOutcome::Stopped(_), Some(stop)) = (&s.outcome, &self.stop) {
            if stop.source.line == s.line {
                writeln!(f, "      {}", stop.arm_text())?;
            }
        }
        Ok(())
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "task \"{}\": {:.3} s simulated", self.task, Num(self.duration))?;
        for i in 0..self.steps.len() {
            self.write_step(f, i)?;
        }
        if self.saturated_ticks > 0 {
            writeln!(
                f,
                "  effort limits clipped the torque on {} ticks",
                self.saturated_ticks
            )?;
        }
        for e in &self.expectations {
            let measured = e.measured_text();
            let verdict = match self.verdict(e) {
                Verdict::NotEvaluated => "not evaluated (stopped)",
                Verdict::Ok => "ok",
                Verdict::Failed => "FAILED",
            };
            writeln!(
                f,
                "  expect line {:>3}: {}: {measured} — {verdict}",
                e.spec.span.line,
                e.spec_text()
            )?;
        }
        write!(f, "{}", self.status_text())
    }
}

/// How a run ended, as `--summary` states it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Completed,
    Stopped,
    /// Completed, but a step's tool was held back along its path (and perhaps an
    /// expectation failed too).
    HeldBack,
    ExpectationFailed,
}

/// What became of one `expect` line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Ok,
    Failed,
    /// The run stopped before it could be judged.
    NotEvaluated,
}

impl RunSummary {
    pub fn status(&self) -> Status {
        match &self.stop {
            Some(_) => Status::Stopped,
            None if self.ok() => Status::Completed,
            None if self.held_back() => Status::HeldBack,
            None => Status::ExpectationFailed,
        }
    }

    /// The summary's last line: how the run ended.
    pub fn status_text(&self) -> String {
        match &self.stop {
            Some(s) => format!("protective stop at t = {:.3} s: {}", Num(s.time), s.reason),
            None if self.ok() => "completed".to_string(),
            None => {
                let held = match self.held_back_count() {
                    0 => None,
                    1 => Some("a step's tool was held back along its path".to_string()),
                    n => Some(format!("{n} steps' tools were held back along their paths")),
                };
                let failed = match self.expectations.iter().filter(|e| !e.holds).count() {
                    0 => None,
                    1 => Some("an expectation failed".to_string()),
                    n => Some(format!("{n} expectations failed")),
                };
                let what: Vec<String> = held.into_iter().chain(failed).collect();
                format!("completed, but {}", what.join(" and "))
            }
        }
    }

    pub fn verdict(&self, e: &ExpectationResult) -> Verdict {
        match (&self.stop, e.holds) {
            (Some(_), _) => Verdict::NotEvaluated,
            (None, true) => Verdict::Ok,
            (None, false) => Verdict::Failed,
        }
    }
}

impl ExpectationResult {
    /// The expectation as the summary prints it, in display units: `max tilt < 1.000 °`.
    pub fn spec_text(&self) -> String {
        let (u, k) = unit(self.spec.metric);
        format!(
            "{} {} {} {:.3} {u}",
            self.spec.statistic.name(),
            self.spec.metric.name(),
            self.spec.cmp.symbol(),
            Num(self.spec.value * k)
        )
    }

    /// The measured value in display units, or `not measured`.
    pub fn measured_text(&self) -> String {
        let (u, k) = unit(self.spec.metric);
        self.measured
            .map_or("not measured".to_string(), |m| format!("{:.3} {u}", Num(m * k)))
    }
}

impl StepOutcome {
    /// The outcome as the summary prints it: `done, guard fired: …`, `STOPPED: …`.
    pub fn text(&self) -> String {
        match self {
            StepOutcome::Done => "done".to_string(),
            StepOutcome::GuardFired(g) => format!("done, guard fired: {g}"),
            StepOutcome::Skipped(r) => format!("skipped: {r}"),
            StepOutcome::Stopped(r) => format!("STOPPED: {r}"),
        }
    }
}

/// How the tool touched: corners of a flat face, or contact points of a round tool.
fn contact_text(m: &HybridMetrics) -> String {
    if m.face_tool {
        return match m.min_corners {
            Some(4) => "face contact throughout (4 corners)".to_string(),
            Some(c) => format!("down to {c} corner(s) in contact"),
            None => "corners not observed".to_string(),
        };
    }
    match m.contact_points {
        Some((lo, hi)) if lo == hi => format!("{lo} contact point(s)"),
        Some((lo, hi)) => format!("{lo} to {hi} contact points"),
        None => "contact points not observed".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    /// A step whose tool fell a quarter of its path behind (and a millimetre) was held back; one that kept to its path,
    /// and a hold (no path), was not.
    #[test]
    fn a_tool_half_a_path_behind_was_held_back() {
        let metrics = |length: f64, deviation: f64| {
            let mut m = HybridMetrics::new(Policy::Case1, 0.02, [0.0, 0.0, 15.0], Switching::motion_only());
            m.path_length = length;
            m.record(&Vector6::zeros(), 0.0, true, deviation, 1e-3);
            m
        };
        assert!(metrics(8e-3, 7.84e-3).held_back());
        assert!(metrics(30e-3, 14.33e-3).held_back(), "48 % of the path");
        assert!(!metrics(8e-3, 0.2e-3).held_back());
        assert!(!metrics(0.99e-3, 0.56e-3).held_back(), "under a millimetre");
        assert!(!metrics(66e-3, 4.15e-3).held_back(), "the bundled deburr's edge");
        assert!(!metrics(0.0, 1e-3).held_back());
    }
}
