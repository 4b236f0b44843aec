//! Why a run stopped early, as data: a protective stop is a typed reason with the time and
//! the step's place in the script, rendered as an `E060` diagnostic like any other error.

use crate::control::ControlError;
use crate::diag::{Code, Diagnostic, Span};
use crate::number::Num;
use crate::plan::SourceRef;
use thiserror::Error;

/// What made the runtime stop the arm.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum StopReason {
    /// The contact force exceeded the step's `limit force` (or the always-on default).
    /// `axis`: the task-frame axis that carried most of it (`x`, `y`, `z`), so that a stop
    /// from an oscillation says which axis oscillated.
    /// The limits print as the script wrote them (shortest text, `0.05 Nm`), never rounded
    /// to a value the script did not say. `axis` for a moment: the task-frame axis that
    /// carried most of it, which need not be a commanded one (a box face resting on one of
    /// its edges on a tilted part presses a moment about the other axis).
    #[error("force limit {} N exceeded ({:.1} N, mostly along {axis})", as_written(*.limit), Num(*.measured))]
    ForceLimit { limit: f64, measured: f64, axis: char },
    #[error("moment limit {} Nm exceeded ({:.2} Nm, mostly about {axis})", as_written(*.limit), Num(*.measured))]
    MomentLimit { limit: f64, measured: f64, axis: char },
    /// Angles in rad; shown in degrees.
    /// `axis`: the task-frame axis the face tipped about.
    #[error("tilt limit {:.1}° exceeded ({:.2}° about {})", Num(.limit.to_degrees()), Num(.measured.to_degrees()), .axis)]
    TiltLimit { limit: f64, measured: f64, axis: char },
    /// Distances in m; shown in mm.
    #[error("path deviation {:.2} mm exceeds {} mm", Num(.measured * 1e3), as_written(.limit * 1e3))]
    PathDeviation { limit: f64, measured: f64 },
    /// `on contact_lost abort` (the default).
    #[error("contact lost")]
    ContactLost,
    /// `on contact_lost retry N` used its `retries` re-approaches and the contact is lost
    /// again (`losses` in the step), or the last re-approach found no surface.
    #[error("contact lost {} and not regained (retry {retries})", times(*.losses))]
    ContactLostTooOften { losses: u64, retries: u64 },
    /// A guarded approach whose `until` never held within its time.
    #[error("no contact within {:.1} s (the guard never held)", Num(*.within))]
    NoContact { within: f64 },
    /// A guarded approach that touched the part, but whose `until` never held within its
    /// time: not "no contact". `force`: the contact force at the end, N.
    #[error("the guard never held within {:.1} s, though the tool was in contact ({:.1} N)", Num(*.within), Num(*.force))]
    GuardTimeout { within: f64, force: f64 },
    /// A guarded approach went its whole distance bound (m) without its `until` holding:
    /// to the declared surface plus 20 mm, or its own `distance`. `force`: at the end, N.
    #[error("the approach went {:.1} mm, its bound, and the guard never held ({force:.1} N)", .distance * 1e3)]
    ApproachTooFar { distance: f64, force: f64 },
    /// A free motion (`move`, `move linear`, `retreat`) ended, its time and settling
    /// spent, this far (m) from its target, with `force` (N) on the tool: something is in
    /// the way. A move is done only where it was sent.
    #[error("the move ended {:.1} mm from its target ({force:.1} N on the tool): something is in its way", Num(.distance * 1e3))]
    TargetNotReached { distance: f64, force: f64 },
    /// The controller refused to act (non-finite input, singular configuration, …).
    #[error("{0}")]
    Control(#[from] ControlError),
    /// A joint left its URDF position range.
    #[error("joint `{joint}` passed its limit ({:.2}°; range {:.1}°..{:.1}°)", Num(.position.to_degrees()), Num(.lower.to_degrees()), Num(.upper.to_degrees()))]
    JointLimit {
        joint: String,
        position: f64,
        lower: f64,
        upper: f64,
    },
    /// A joint moved faster than its URDF velocity limit allows (rad/s or m/s).
    /// `unit` is `rad/s` for a revolute joint, `m/s` for a prismatic one.
    #[error("joint `{joint}` too fast: {:.2} {unit}, limit {:.2} {unit}", Num(*.measured), Num(*.limit))]
    JointVelocity {
        joint: String,
        measured: f64,
        limit: f64,
        unit: &'static str,
    },
    /// A joint's torque sat at its URDF effort limit for `held` s: the arm cannot carry or
    /// resist the load (a payload too heavy, a collision, a blocked joint).
    #[error("joint `{joint}` saturated at its effort limit {:.0} for {:.2} s (load too heavy or blocked)", Num(*.effort), Num(*.held))]
    EffortSaturated { joint: String, effort: f64, held: f64 },
    /// The TCP left the box around every place the plan goes (grown by `margin` m).
    #[error("the tool left the workspace at ({:.3}, {:.3}, {:.3}) m", Num(.tcp[0]), Num(.tcp[1]), Num(.tcp[2]))]
    Workspace { tcp: [f64; 3], margin: f64 },
    /// The controller's inverse kinematics kept missing the target: it is out of reach.
    #[error("the target is out of reach (inverse kinematics misses it by {:.3})", Num(*.residual))]
    OutOfReach { residual: f64 },
    /// The wrist sensor cannot be trusted.
    #[error("{fault}")]
    SensorFault { fault: super::guard::SensorFault },
    /// Control cycles missed their deadline `consecutive` times in a row (`late` in all).
    #[error("{consecutive} control cycles in a row missed their deadline ({:.2} ms > {:.2} ms; {late} late in all)", Num(.cycle * 1e3), Num(.period * 1e3))]
    DeadlineMissed {
        consecutive: usize,
        late: u64,
        cycle: f64,
        period: f64,
    },
    /// The run's simulated time passed its bound (estimated from the plan, or `--max-time`).
    #[error("the run passed its time bound of {:.1} s", Num(*.limit))]
    RunTooLong { limit: f64 },
    /// Ctrl-C or SIGTERM: the run was asked to stop.
    #[error("interrupted")]
    Interrupted,
    /// The plant (simulator or arm driver) reported a failure.
    #[error("the arm reported: {message}")]
    Plant { message: String },
}

/// The axis (`x`, `y`, `z`) of the largest component of a force or moment.
/// A non-finite component counts as the largest (nalgebra's `iamax` would pass over a NaN).
pub fn dominant_axis(v: &nalgebra::Vector3<f64>) -> char {
    let size = |x: f64| if x.is_finite() { x.abs() } else { f64::INFINITY };
    let i = (0..3).max_by(|&a, &b| size(v[a]).total_cmp(&size(v[b]))).unwrap_or(0);
    ['x', 'y', 'z'][i]
}

/// A limit as the script wrote it: six significant digits, then the shortest text (`0.05`,
/// `40`, `12.5`), so a unit's conversion (`0.1 kN`) prints no float noise and a small limit
/// is not rounded to one the script did not give (`0.05 Nm` was printed `0.1 Nm`).
pub fn as_written(v: f64) -> Num {
    Num::significant(v, 6)
}

/// A protective stop: the reason, when, and in which step of the script.
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    pub reason: StopReason,
    /// Time since the start of the run, s.
    pub time: f64,
    /// The command that was executing.
    pub command: &'static str,
    pub source: SourceRef,
    /// Where the arm was when it stopped.
    pub arm: Box<ArmAtStop>,
}

/// Joint positions (rad, m) and the TCP position (world, m) at a stop.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmAtStop {
    /// The control law the step ran (a hybrid step), for the advice.
    pub policy: Option<crate::plan::Policy>,
    pub q: Vec<f64>,
    pub tcp: [f64; 3],
}

impl Stop {
    /// The stop as a diagnostic pointing at the step's command in the script:
    /// `error[E060]: force limit 40 N exceeded (41.3 N) at t = 2.314 s`.
    pub fn diagnostic(&self) -> Diagnostic {
        Diagnostic::error(
            Code::E060,
            command_keyword(self.command, &self.source),
            format!("{} at t = {:.3} s", self.reason, Num(self.time)),
        )
        .label(format!("protective stop during this `{}`", self.command))
        .help(self.help())
    }

    fn help(&self) -> String {
        match &self.reason {
            // The always-on force limit cannot be raised by any `limit`.
            StopReason::ForceLimit { limit, .. } if *limit >= super::DEFAULT_FORCE_LIMIT => format!(
                "lower the speed, the force target or a `contact`'s approach speed: the always-on {} N limit cannot be raised",
                Num(super::DEFAULT_FORCE_LIMIT)
            ),
            StopReason::ForceLimit { .. } | StopReason::MomentLimit { .. } => {
                "lower the speed or the force target, or raise the step's `limit`".into()
            }
            StopReason::TiltLimit { .. } => match self.arm.policy {
                // The advice names only what the step does not do already.
                Some(crate::plan::Policy::Case1) => {
                    "the tool tipped off its face under `policy case1`; lower the speed or `accel`, raise `force_damping` (gains), or check the surface deviation".into()
                }
                Some(p) => format!(
                    "the tool tipped off its face under `policy {}`; try `policy case1`, a lower `accel`, or check the surface deviation",
                    p.name()
                ),
                None => "the tool tipped off its face; lower the speed or `accel`, or check the surface deviation".into(),
            },
            StopReason::PathDeviation { .. } => {
                "the tool fell behind its path; lower the speed or stiffen the motion gains".into()
            }
            StopReason::ContactLost => {
                "`on contact_lost skip` or `retry N` decide what a lost contact does".into()
            }
            StopReason::ContactLostTooOften { .. } => {
                "every re-approach failed (the run summary lists them); check where the surface really is, or raise `retry N`".into()
            }
            StopReason::NoContact { .. } => {
                "the surface is further than the approach went; check the frame or lengthen `within`".into()
            }
            StopReason::ApproachTooFar { .. } => {
                "the surface is not where the frame declares it (an approach goes at most 20 mm past it); check the frame, or give `until … or distance >= D`".into()
            }
            StopReason::TargetNotReached { .. } => {
                "the tool or the arm ran into something on the way (a workpiece?): go round it, e.g. `move linear` to a pose clear of the part first, or check the frames and the workpiece's size and placement".into()
            }
            StopReason::GuardTimeout { .. } => {
                "the tool touched the part but the `until` condition did not hold; check its thresholds and `and` terms, or lengthen `within`".into()
            }
            // What the arm met that the planned path did not (E053 refuses a path through a
            // singularity): say where to look (a tester found "cannot go on" no help).
            StopReason::Control(crate::control::ControlError::Singular { .. }) => {
                "the arm reached a singular configuration the planned path keeps clear of (E053): the real part (its declared `deviation`), a moment loop turning the tool, or contact forces took it there; move the work away from where two joint axes line up, or start from another configuration".into()
            }
            StopReason::Control(crate::control::ControlError::IkNotConverged { .. }) => {
                "the virtual target left the arm's reach; check the part's placement and the step's force and speed".into()
            }
            StopReason::Control(_) | StopReason::Plant { .. } => {
                "the controller cannot go on from this state (a number it needs is not finite or cannot be inverted); please report the script and the log".into()
            }
            StopReason::Interrupted => "the run was interrupted (Ctrl-C or SIGTERM)".into(),
            StopReason::JointLimit { .. } => {
                "move the task away from the joint's range limit or choose another start".into()
            }
            StopReason::JointVelocity { .. } => "lower the speed or the acceleration of the motion".into(),
            StopReason::EffortSaturated { .. } => {
                "check the tool mass and what the arm touches; lower the acceleration or the force target".into()
            }
            StopReason::Workspace { .. } => {
                "the arm left the region the script works in; check frames and targets".into()
            }
            StopReason::OutOfReach { .. } => "bring the path within the arm's reach".into(),
            StopReason::SensorFault { .. } => "check the force sensor and its connection before running again".into(),
            StopReason::DeadlineMissed { .. } => {
                "the controller could not keep its 1 kHz cycle; reduce the load on the computer".into()
            }
            StopReason::RunTooLong { .. } => "raise the bound with `tactus run --max-time SECONDS`".into(),
        }
    }
}

impl Stop {
    /// `stopped at joints (10.0, 35.2, …) deg, TCP (0.612, 0.000, 0.450) m`.
    pub fn arm_text(&self) -> String {
        let q: Vec<String> = self
            .arm
            .q
            .iter()
            .map(|v| format!("{:.1}", Num(v.to_degrees())))
            .collect();
        format!(
            "stopped at joints ({}) deg, TCP ({:.3}, {:.3}, {:.3}) m",
            q.join(", "),
            Num(self.arm.tcp[0]),
            Num(self.arm.tcp[1]),
            Num(self.arm.tcp[2])
        )
    }
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at t = {:.3} s", self.reason, Num(self.time))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stop(reason: StopReason, time: f64, q: f64) -> Stop {
        Stop {
            reason,
            time,
            command: "wipe",
            source: SourceRef {
                start: 0,
                end: 4,
                line: 1,
                column: 1,
            },
            arm: Box::new(ArmAtStop {
                policy: None,
                q: vec![q; 6],
                tcp: [q; 3],
            }),
        }
    }

    /// Issue 19.4: stop messages, the stopped arm's text and the diagnostic print ±1e308,
    /// NaN, ±inf and subnormals short (the old messages ran to 300 digits).
    #[test]
    fn stop_messages_print_extreme_numbers_short() {
        let source = crate::diag::SourceFile::new("t.tact", "wipe in board {}\n");
        for v in [
            1e308,
            -1e308,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            5e-324,
            -5e-324,
        ] {
            let reasons = [
                StopReason::ForceLimit {
                    limit: v,
                    measured: v,
                    axis: 'z',
                },
                StopReason::MomentLimit {
                    limit: v,
                    measured: v,
                    axis: 'x',
                },
                StopReason::TiltLimit {
                    limit: v,
                    measured: v,
                    axis: 'y',
                },
                StopReason::PathDeviation { limit: v, measured: v },
                StopReason::NoContact { within: v },
                StopReason::GuardTimeout { within: v, force: v },
                StopReason::JointLimit {
                    joint: "joint3".into(),
                    position: v,
                    lower: v,
                    upper: v,
                },
                StopReason::JointVelocity {
                    joint: "joint3".into(),
                    measured: v,
                    limit: v,
                    unit: "rad/s",
                },
                StopReason::EffortSaturated {
                    joint: "joint3".into(),
                    effort: v,
                    held: v,
                },
                StopReason::Workspace { tcp: [v; 3], margin: v },
                StopReason::OutOfReach { residual: v },
                StopReason::DeadlineMissed {
                    consecutive: 3,
                    late: 3,
                    cycle: v,
                    period: v,
                },
                StopReason::RunTooLong { limit: v },
            ];
            for reason in reasons {
                let s = stop(reason, v, v);
                for text in [s.to_string(), s.arm_text(), s.diagnostic().render(&source)] {
                    let digits = text
                        .split(|c: char| !c.is_ascii_digit())
                        .map(str::len)
                        .max()
                        .unwrap_or(0);
                    assert!(digits <= 12, "{v}: {text}");
                    assert!(text.len() < 400, "{v}: {text}");
                }
            }
        }
    }
}

#[cfg(test)]
mod advice_tests {
    use super::*;
    use crate::plan::Policy;

    fn tilt_stop(policy: Option<Policy>) -> Stop {
        Stop {
            reason: StopReason::TiltLimit {
                limit: 5f64.to_radians(),
                measured: 6f64.to_radians(),
                axis: 'x',
            },
            time: 1.0,
            command: "wipe",
            source: SourceRef {
                start: 0,
                end: 4,
                line: 1,
                column: 1,
            },
            arm: Box::new(ArmAtStop {
                policy,
                q: vec![0.0; 6],
                tcp: [0.0; 3],
            }),
        }
    }

    /// A tilt stop's help does not advise the policy the step already ran (issue 17.7).
    #[test]
    fn a_tilt_stop_under_case1_does_not_advise_case1() {
        let help = tilt_stop(Some(Policy::Case1)).help();
        assert!(!help.contains("try `policy case1`"), "{help}");
        assert!(help.contains("under `policy case1`"), "{help}");
        let help = tilt_stop(Some(Policy::Case2)).help();
        assert!(
            help.contains("try `policy case1`") && help.contains("`policy case2`"),
            "{help}"
        );
        let help = tilt_stop(None).help();
        assert!(!help.contains("case1"), "{help}");
    }
}

/// Where a run-time diagnostic about a step points: the command's first word (`wipe`,
/// `follow`), since the whole block would bury the message.
pub(crate) fn command_keyword(command: &str, source: &SourceRef) -> Span {
    let keyword = command.split(' ').next().map_or(0, str::len);
    Span::new(source.start, (source.start + keyword).min(source.end))
}

/// A count of events as a sentence says it: `once`, `twice`, `3 times`.
fn times(n: u64) -> String {
    match n {
        1 => "once".into(),
        2 => "twice".into(),
        n => format!("{n} times"),
    }
}
