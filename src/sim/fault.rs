//! Faults injected into the simulated arm, to prove that the runtime's always-on limits
//! stop it (tests/faults.rs, `tactus run --inject KIND@T`). A fault starts at a simulated
//! time and, except a spike, lasts to the end of the run. The plan is `Copy` (a fixed
//! array) so that [`super::SimConfig`] stays `Copy`.

use nalgebra::Vector6;
use std::str::FromStr;

/// The control period the overrun fault is measured against (the simulator's default
/// `dt`, the 1 kHz tick), s.
const CONTROL_PERIOD: f64 = 1e-3;

/// Most faults one run can carry.
pub const MAX_FAULTS: usize = 8;

/// What goes wrong.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// Every channel of the wrist sensor reads NaN (a broken cable, a bad frame).
    SensorNan,
    /// The sensor stops updating: the same reading is delivered again and its sequence
    /// counter stops (a hung bus).
    SensorFrozen,
    /// One reading carries an extra `force` N along the tool's z (an electrical spike).
    WrenchSpike { force: f64 },
    /// The sensor's offset drifts along the tool's z by `rate` N/s (temperature).
    SensorDrift { rate: f64 },
    /// An external torque on joint `joint` (0-based), rising linearly to `torque` N·m over
    /// `rise` s: a collision with the link, a payload heavier than declared, a dragging brake.
    JointLoad { joint: usize, torque: f64, rise: f64 },
    /// Every workpiece disappears (the part slipped out of its fixture).
    WorkpieceVanishes,
    /// Every control cycle takes `compute` s of (simulated) computation: longer than the
    /// period, each tick misses its deadline.
    Overrun { compute: f64 },
    /// The reference pose jumps `offset` m along world x: the controller's inverse
    /// kinematics is asked for a pose it cannot reach (a corrupt path point). The one
    /// fault the runtime applies to itself; the simulator has nothing to do.
    Unreachable { offset: f64 },
}

/// A fault and when it starts, s of simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    pub at: f64,
    pub kind: FaultKind,
}

/// The faults of one run (at most [`MAX_FAULTS`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaultPlan {
    faults: [Option<Fault>; MAX_FAULTS],
}

impl FaultPlan {
    /// Add a fault; `false` when the plan is full.
    pub fn push(&mut self, fault: Fault) -> bool {
        match self.faults.iter_mut().find(|f| f.is_none()) {
            Some(slot) => {
                *slot = Some(fault);
                true
            }
            None => false,
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = &Fault> {
        self.faults.iter().flatten()
    }

    /// The faults active at `time`.
    pub fn active(&self, time: f64) -> impl Iterator<Item = &Fault> {
        self.iter().filter(move |f| time >= f.at)
    }

    /// The jump of the reference pose at `time` ([`FaultKind::Unreachable`]), m.
    pub fn reference_offset(&self, time: f64) -> f64 {
        self.active(time)
            .map(|f| match f.kind {
                FaultKind::Unreachable { offset } => offset,
                _ => 0.0,
            })
            .sum()
    }
}

/// What the faults do to the simulated sensor, tick by tick.
#[derive(Clone, Debug, Default)]
pub(super) struct SensorFaults {
    /// Readings delivered so far (a real sensor's sequence counter).
    sequence: u64,
    frozen: Option<Vector6<f64>>,
    spiked: [bool; MAX_FAULTS],
}

impl SensorFaults {
    /// The reading the controller gets at `time` in place of `reading`.
    pub(super) fn apply(&mut self, plan: &FaultPlan, time: f64, dt: f64, reading: Vector6<f64>) -> Vector6<f64> {
        let mut out = reading;
        for (i, f) in plan.faults.iter().enumerate() {
            let Some(f) = f.filter(|f| time >= f.at) else {
                continue;
            };
            match f.kind {
                FaultKind::SensorNan => out = Vector6::repeat(f64::NAN),
                FaultKind::WrenchSpike { force } if !self.spiked[i] && time < f.at + dt => {
                    self.spiked[i] = true;
                    out[2] += force;
                }
                FaultKind::SensorDrift { rate } => out[2] += rate * (time - f.at),
                _ => {}
            }
        }
        let frozen = plan.active(time).any(|f| matches!(f.kind, FaultKind::SensorFrozen));
        if frozen {
            return *self.frozen.get_or_insert(out);
        }
        self.sequence += 1;
        out
    }

    pub(super) fn sequence(&self) -> u64 {
        self.sequence
    }
}

/// The external torque of the [`FaultKind::JointLoad`] faults on joint `joint` at `time`.
pub(super) fn joint_load(plan: &FaultPlan, joint: usize, time: f64) -> f64 {
    plan.active(time)
        .map(|f| match f.kind {
            FaultKind::JointLoad { joint: j, torque, rise } if j == joint => {
                let ramp = if rise > 0.0 {
                    ((time - f.at) / rise).min(1.0)
                } else {
                    1.0
                };
                torque * ramp
            }
            _ => 0.0,
        })
        .sum()
}

/// The simulated compute time of the cycle at `time`, s (0 without an overrun fault).
pub(super) fn compute_time(plan: &FaultPlan, time: f64) -> f64 {
    plan.active(time)
        .map(|f| match f.kind {
            FaultKind::Overrun { compute } => compute,
            _ => 0.0,
        })
        .fold(0.0, f64::max)
}

/// `KIND@T`, as `tactus run --inject` takes it: `sensor-nan@1.5`, `sensor-frozen@1.5`,
/// Largest magnitude a fault's value may have (N, N/s, s, m).
pub const MAX_FAULT_VALUE: f64 = 1e6;

/// `spike@1.5` (500 N), `drift@1.5` (20 N/s), `joint-load@1.5` (joint 2, 300 N·m over 3 s),
/// `vanish@1.5`, `overrun@1.5` (2 ms cycles), `unreachable@1.5` (2 m). A kind may carry
/// its magnitude: `spike=200@1.5`, `drift=5@1.5`, `joint-load=1:80:2@1.5` (joint, N·m,
/// rise s; joints counted from 1), `overrun=0.0015@1.5`, `unreachable=1@1.5`.
impl FromStr for Fault {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (kind, at) = s
            .split_once('@')
            .ok_or_else(|| format!("`{s}`: expected KIND@SECONDS, e.g. sensor-nan@1.5"))?;
        let at: f64 = at.parse().map_err(|_| format!("`{at}` is not a time in seconds"))?;
        if !(at.is_finite() && at >= 0.0) {
            return Err(format!("`{at}`: the time must be a non-negative number of seconds"));
        }
        let (name, value) = kind.split_once('=').map_or((kind, None), |(k, v)| (k, Some(v)));
        let number = |default: f64| -> Result<f64, String> {
            value.map_or(Ok(default), |v| {
                // Bounded: a spike of 1e308 N overflowed the reading to inf, a fault of its
                // own rather than the one asked for.
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && x.abs() <= MAX_FAULT_VALUE)
                    .ok_or_else(|| format!("`{v}` is not a number from -{MAX_FAULT_VALUE:e} to {MAX_FAULT_VALUE:e}"))
            })
        };
        // A value the fault would ignore, or one that makes it do nothing, is refused: the
        // run would pass without testing what was asked.
        let plain = |kind: FaultKind| match value {
            None => Ok(kind),
            Some(v) => Err(format!("`{name}` takes no value (`={v}`)")),
        };
        let nonzero = |v: f64, what: &str| {
            if v == 0.0 {
                Err(format!("`{name}={}`: a {what} of 0 does nothing", value.unwrap_or("0")))
            } else {
                Ok(v)
            }
        };
        let kind = match name {
            "sensor-nan" => plain(FaultKind::SensorNan)?,
            "sensor-frozen" => plain(FaultKind::SensorFrozen)?,
            "spike" => FaultKind::WrenchSpike {
                force: nonzero(number(500.0)?, "force")?,
            },
            "drift" => FaultKind::SensorDrift {
                rate: nonzero(number(20.0)?, "rate")?,
            },
            "vanish" => plain(FaultKind::WorkpieceVanishes)?,
            "overrun" => {
                let compute = number(0.002)?;
                if compute <= CONTROL_PERIOD {
                    return Err(format!(
                        "`overrun={compute}`: a cycle of at most the period ({} s) misses no deadline",
                        CONTROL_PERIOD
                    ));
                }
                FaultKind::Overrun { compute }
            }
            "unreachable" => FaultKind::Unreachable {
                offset: nonzero(number(2.0)?, "jump")?,
            },
            "joint-load" => joint_load_spec(value)?,
            other => {
                return Err(format!(
                    "unknown fault `{other}`; one of sensor-nan, sensor-frozen, spike, drift, joint-load, vanish, overrun, unreachable"
                ))
            }
        };
        Ok(Fault { at, kind })
    }
}

/// `JOINT:TORQUE:RISE` (joint counted from 1) or nothing (joint 2, 300 N·m over 3 s).
fn joint_load_spec(value: Option<&str>) -> Result<FaultKind, String> {
    let Some(v) = value else {
        return Ok(FaultKind::JointLoad {
            joint: 1,
            torque: 300.0,
            rise: 3.0,
        });
    };
    let parts: Vec<&str> = v.split(':').collect();
    let bad = || format!("`{v}`: joint-load takes JOINT:TORQUE:RISE, e.g. 2:300:3");
    let [j, t, r] = parts.as_slice() else {
        return Err(bad());
    };
    let joint: usize = j.parse().ok().filter(|j| *j >= 1).ok_or_else(bad)?;
    let torque: f64 = t
        .parse()
        .ok()
        .filter(|x: &f64| x.is_finite() && *x != 0.0)
        .ok_or_else(bad)?;
    let rise: f64 = r
        .parse()
        .ok()
        .filter(|x: &f64| x.is_finite() && *x >= 0.0)
        .ok_or_else(bad)?;
    Ok(FaultKind::JointLoad {
        joint: joint - 1,
        torque,
        rise,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_kinds_and_refuses_nonsense() {
        assert_eq!(
            "spike=200@1.5".parse::<Fault>(),
            Ok(Fault {
                at: 1.5,
                kind: FaultKind::WrenchSpike { force: 200.0 }
            })
        );
        assert_eq!(
            "joint-load=1:80:2@0".parse::<Fault>().map(|f| f.kind),
            Ok(FaultKind::JointLoad {
                joint: 0,
                torque: 80.0,
                rise: 2.0
            })
        );
        for bad in [
            "nan@1",
            "spike",
            "spike@-1",
            "spike@inf",
            "spike=x@1",
            "spike=1e308@1",
            "drift=-2e6@1",
            "joint-load=0:1:1@1",
            "joint-load=1:0:1@1",
            "sensor-nan@NaN",
            "sensor-nan=5@1",
            "vanish=1@1",
            "spike=0@1",
            "drift=0@1",
            "overrun=0.0005@1",
            "unreachable=0@1",
        ] {
            assert!(bad.parse::<Fault>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_frozen_sensor_repeats_its_reading_and_its_counter_stops() {
        let mut plan = FaultPlan::default();
        assert!(plan.push(Fault {
            at: 0.002,
            kind: FaultKind::SensorFrozen
        }));
        let mut s = SensorFaults::default();
        let a = s.apply(&plan, 0.001, 1e-3, Vector6::repeat(1.0));
        let b = s.apply(&plan, 0.002, 1e-3, Vector6::repeat(2.0));
        let c = s.apply(&plan, 0.003, 1e-3, Vector6::repeat(3.0));
        assert_eq!((a[0], b[0], c[0]), (1.0, 2.0, 2.0));
        assert_eq!(s.sequence(), 1);
    }

    #[test]
    fn a_spike_lasts_one_reading() {
        let mut plan = FaultPlan::default();
        plan.push(Fault {
            at: 0.01,
            kind: FaultKind::WrenchSpike { force: 100.0 },
        });
        let mut s = SensorFaults::default();
        let z: Vec<f64> = [0.009, 0.0101, 0.011]
            .iter()
            .map(|t| s.apply(&plan, *t, 1e-3, Vector6::zeros())[2])
            .collect();
        assert_eq!(z, vec![0.0, 100.0, 0.0]);
    }
}
