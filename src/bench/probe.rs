//! What a cell measures besides the run summary, recorded tick by tick from the run's own
//! [`Recorder`] hooks over the hybrid step's moving phase (the summary's own samples, so
//! touchdown and settling are left out): the moments per axis, high-passed oscillation of
//! the torque command, the normal force and the tilting moment, and the speed reached.

use crate::robot::dynamics::MAX_DOF;
use crate::runtime::{Recorder, RunEvent, StepSample, TickRecord};
use nalgebra::Vector3;

/// Cut-off of the high-pass that separates oscillation from the path's own slow changes
/// (acceleration phases last ≥ 0.2 s, i.e. below ~2.5 Hz), Hz (docs/results.md).
pub const HIGH_PASS_HZ: f64 = 10.0;
/// Ticks over which the TCP speed is differenced (10 ms; averages sensor-rate jitter out).
const SPEED_WINDOW: usize = 10;
/// The amended torque criterion (docs/results.md, "Amendment") counts a tick as cruising
/// once the reference has moved at the nominal speed (±0.1 %) for this long: three time
/// constants of the high-pass, so an acceleration step's transient has decayed.
const CRUISE_SETTLE_TICKS: usize = 50;

/// First-order high-pass `y = x − lowpass(x)`, started on the first sample.
#[derive(Clone, Copy, Debug, Default)]
struct HighPass {
    low: f64,
    primed: bool,
}

impl HighPass {
    fn step(&mut self, x: f64, alpha: f64) -> f64 {
        if !self.primed {
            self.low = x;
            self.primed = true;
        }
        self.low += alpha * (x - self.low);
        x - self.low
    }
}

/// Streaming root mean square.
#[derive(Clone, Copy, Debug, Default)]
struct Rms {
    sum_sq: f64,
    n: usize,
}

impl Rms {
    fn add(&mut self, x: f64) {
        self.sum_sq += x * x;
        self.n += 1;
    }
    fn value(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }
}

/// One tick of the series kept for the Figs. 8–9 plots.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Trace {
    /// Time since the hybrid step's first tick, s.
    pub t: f64,
    /// Applied moments Mx, My, Mz about the TCP (task frame), N·m, and the normal force, N.
    pub moment: [f64; 3],
    pub force: f64,
    /// Tilt of the face against the real surface, °.
    #[serde(default)]
    pub tilt_deg: f64,
    /// Speed of the path reference, m/s (shows where it accelerates and decelerates).
    #[serde(default)]
    pub ref_speed: f64,
    /// The control input: joint torques, N·m.
    pub tau: [f64; 6],
    /// The control wrench's rows about x and y (task frame) less the moment loop's own
    /// command `S F_fm`: what the law itself commands on the moment axes, N·m. For a
    /// task-space law without the `(I−S)` filter that is `Λ`'s coupling rows of its motion
    /// term (plus `H` and `F̂_d` with the model); the filter makes it `H` alone (or zero
    /// without the model), which is how a figure shows the term Raibert–Craig lacks. For a
    /// joint-space law only the feed-forward is a task wrench (its joint PD is not).
    #[serde(default)]
    pub law_moment: [f64; 2],
}

#[derive(Default)]
pub struct Probe {
    dt: f64,
    alpha: f64,
    tau_hp: [HighPass; MAX_DOF],
    tau_rms: [Rms; MAX_DOF],
    cruise_tau_rms: [Rms; MAX_DOF],
    /// The nominal path speed and how many ticks in a row the reference has moved at it.
    nominal_speed: f64,
    cruising_for: usize,
    last_reference: Option<Vector3<f64>>,
    force_hp: HighPass,
    force_rms: Rms,
    tilt_moment_hp: [HighPass; 2],
    tilt_moment_rms: Rms,
    moment_rms: [Rms; 3],
    last_tick: Option<TickRecord>,
    recent: std::collections::VecDeque<Vector3<f64>>,
    peak_speed: f64,
    /// Record [`Trace`]s (decimated to every `keep_every` ticks) when set.
    keep_every: Option<usize>,
    ticks_seen: usize,
    step_start: Option<f64>,
    pub trace: Vec<Trace>,
}

/// The probe's figures for a cell.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct ProbeFigures {
    /// RMS of Mx, My, Mz over the moving phase, N·m.
    pub moment_rms: [f64; 3],
    /// Largest RMS over the joints of the high-passed torque command, N·m.
    pub torque_oscillation: f64,
    /// RMS of the high-passed normal force, N, and of the high-passed tilting moment
    /// `‖(Mx, My)‖`, N·m.
    pub force_oscillation: f64,
    pub moment_oscillation: f64,
    /// Highest TCP speed over the moving phase, m/s.
    pub peak_speed: f64,
    /// `torque_oscillation` over the cruise only, 50 ms after the reference reached the
    /// nominal speed (the amended criterion, docs/results.md).
    pub cruise_torque_oscillation: f64,
}

impl Probe {
    pub fn new(dt: f64, nominal_speed: f64, keep_trace_every: Option<usize>) -> Self {
        Probe {
            dt,
            nominal_speed,
            alpha: 1.0 - (-2.0 * std::f64::consts::PI * HIGH_PASS_HZ * dt).exp(),
            keep_every: keep_trace_every,
            ..Probe::default()
        }
    }

    pub fn figures(&self) -> ProbeFigures {
        ProbeFigures {
            moment_rms: self.moment_rms.map(|r| r.value()),
            torque_oscillation: self.tau_rms.iter().map(Rms::value).fold(0.0, f64::max),
            force_oscillation: self.force_rms.value(),
            moment_oscillation: self.tilt_moment_rms.value(),
            peak_speed: self.peak_speed,
            cruise_torque_oscillation: self.cruise_tau_rms.iter().map(Rms::value).fold(0.0, f64::max),
        }
    }
}

impl Recorder for Probe {
    fn needs_condition(&self) -> bool {
        false
    }

    fn tick(&mut self, record: &TickRecord) {
        self.last_tick = Some(*record);
    }

    fn event(&mut self, _event: &RunEvent) {}

    /// Samples come only from hybrid steps, one per tick, after that tick's record.
    fn sample(&mut self, s: &StepSample) {
        let Some(tick) = self.last_tick else { return };
        let a = self.alpha;
        let start = *self.step_start.get_or_insert(s.time);
        let force = Vector3::new(s.applied[0], s.applied[1], s.applied[2])
            .component_mul(&Vector3::from(tick.switching.s_f.map(f64::from)))
            .norm();
        let f_hp = self.force_hp.step(force, a);
        let mx = self.tilt_moment_hp[0].step(s.applied[3], a);
        let my = self.tilt_moment_hp[1].step(s.applied[4], a);
        let mut tau_hp = [0.0; MAX_DOF];
        for (i, hp) in self.tau_hp.iter_mut().enumerate().take(tick.dof) {
            tau_hp[i] = hp.step(tick.tau[i], a);
        }
        let reference = tick.reference.translation.vector;
        let ref_speed = self.last_reference.map_or(0.0, |r| (reference - r).norm() / self.dt);
        self.last_reference = Some(reference);
        if (ref_speed - self.nominal_speed).abs() <= 1e-3 * self.nominal_speed {
            self.cruising_for += 1;
        } else {
            self.cruising_for = 0;
        }
        self.recent.push_back(tick.tcp.translation.vector);
        if self.recent.len() > SPEED_WINDOW + 1 {
            self.recent.pop_front();
        }
        if let Some(every) = self.keep_every {
            if self.ticks_seen.is_multiple_of(every) {
                let mut tau = [0.0; 6];
                for (i, t) in tau.iter_mut().enumerate().take(tick.dof) {
                    *t = tick.tau[i];
                }
                self.trace.push(Trace {
                    t: s.time - start,
                    moment: [s.applied[3], s.applied[4], s.applied[5]],
                    force,
                    tilt_deg: s.tilt.to_degrees(),
                    ref_speed,
                    tau,
                    law_moment: [
                        tick.control_wrench[3] - tick.force_command[3],
                        tick.control_wrench[4] - tick.force_command[4],
                    ],
                });
            }
        }
        self.ticks_seen += 1;
        if !s.counted {
            return;
        }
        self.force_rms.add(f_hp);
        self.tilt_moment_rms.add((mx * mx + my * my).sqrt());
        for i in 0..3 {
            self.moment_rms[i].add(s.applied[3 + i]);
        }
        for (i, r) in self.tau_rms.iter_mut().enumerate().take(tick.dof) {
            r.add(tau_hp[i]);
        }
        if self.cruising_for >= CRUISE_SETTLE_TICKS {
            for (i, r) in self.cruise_tau_rms.iter_mut().enumerate().take(tick.dof) {
                r.add(tau_hp[i]);
            }
        }
        if self.recent.len() == SPEED_WINDOW + 1 {
            if let (Some(first), Some(last)) = (self.recent.front(), self.recent.back()) {
                let speed = (last - first).norm() / (SPEED_WINDOW as f64 * self.dt);
                self.peak_speed = self.peak_speed.max(speed);
            }
        }
    }
}
