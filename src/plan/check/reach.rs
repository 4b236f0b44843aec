//! Reach, joint range and joint speed along every motion (the walk of `walk`), and the
//! diagnostics that say what stops it and what fix works.
//!
//! A command hands its motion over as legs (straight stretches, each with the text it
//! comes from and how it is timed); the cursor carries the joint solution from command to
//! command. What is reported, once per command:
//! - E039: a point no configuration within the joint limits reaches (move it closer);
//! - E047: a point reachable only on another branch than the arm is on (a turn-over);
//! - E048: a joint within [`walk::JOINT_RANGE_MARGIN`] of its range;
//! - E049: a joint faster than [`walk::VELOCITY_SHARE`] of its URDF limit at the
//!   programmed speed, with the speed that passes;
//! - E053: a motion through a singularity (det J changes sign), or too close to one;
//! - E054: a joint asked for more than [`super::effort::EFFORT_SHARE`] of its effort limit
//!   (`effort`: the torque along the walk, and along a joint move's own profile).
//!
//! E045 (a warning near a singularity) is retired: at its threshold E053 refuses the motion.
//!
//! A fix is offered only after the checker has walked the motion with it: another start
//! configuration (`move to joints (…) deg`), or the lower speed or acceleration.
//!
//! The work is bounded by design: a motion walked before from the same joints and pose is
//! not walked again (a `repeat` of the same moves costs one pass), and a plan may take at
//! most [`MAX_REACH_SAMPLES`] IK samples (E050).

use super::effort::{AccelKnob, Load, MotionContext};
use super::walk::{self, Arm, Failure, Fastest, Pace, Sampled, Stretch, Walked};
use super::{Checker, Cursor};
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::step::from_pose;
use crate::robot::dynamics::{JointVector, MAX_DOF};
use crate::robot::ik::IkOptions;
use crate::robot::RobotModel;
use nalgebra::Isometry3;
use rand::SeedableRng;

pub(super) use super::walk::joint_vector;

/// Most IK samples the reach checks of one plan may take (about a second of checking):
/// beyond it the plan is refused (E050) rather than checked for minutes.
pub const MAX_REACH_SAMPLES: usize = 200_000;
/// Distinct other configurations tried as a fix's start.
const BRANCHES_TRIED: usize = 24;

/// Where a point of a motion is written and how its coordinates are shown.
#[derive(Clone, Copy)]
pub(super) struct Place<'n> {
    /// The text the diagnostic points at.
    pub span: Span,
    /// The frame the coordinates are given in, and its pose in the world.
    pub frame: &'n str,
    pub frame_pose: Isometry3<f64>,
}

/// One straight stretch of a command's motion, as the diagnostics name it.
pub(super) struct Leg<'n> {
    pub to: Isometry3<f64>,
    pub place: Place<'n>,
    /// What `to` is called ("waypoint 3 of the raster").
    pub name: Box<dyn Fn() -> String + 'n>,
    pub pace: Option<Pace>,
}

/// The speed a command asks for, for the fix of a joint too fast.
#[derive(Clone, Copy)]
pub(super) struct Asked {
    /// m/s.
    pub speed: f64,
    /// The `speed` clause, or the command when the speed is its default.
    pub span: Span,
    /// A `move linear` (a joint move to the same pose is a fix to offer).
    pub straight_move: bool,
}

/// What the checker remembers of the reach and torque checks along motions: motions walked
/// clean, the samples spent, and the IK solutions and loaded frames found on the way.
#[derive(Default)]
pub(super) struct ReachMemo {
    clean: std::collections::HashMap<Vec<u64>, JointVector, foldhash::fast::RandomState>,
    pub samples: usize,
    /// E050 is reported once.
    pub exhausted: bool,
    /// Where the last motion that was refused was to end.
    failed_at: Option<Isometry3<f64>>,
    /// The arm with the tool attached, for the torques (`Checker::loaded`).
    pub loaded: Option<std::rc::Rc<RobotModel>>,
    /// Joint moves whose torques were found clean (start, target, pace).
    pub joint_moves: std::collections::HashSet<Vec<u64>, foldhash::fast::RandomState>,
    /// What the command about to hand over its motion knows of it (taken by the next
    /// [`Checker::reach_motion`]).
    pub context: Option<MotionContext>,
    /// The IK solutions found so far (the same poses walked at another pace or load).
    pub ik: walk::IkMemo,
    /// The loaded arm's frames found so far, for the torques at each sample.
    pub frames: super::effort::FramesMemo,
}

/// The same pose to within a micrometre and a microradian.
fn same_pose(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    (a.translation.vector - b.translation.vector).norm() < 1e-6 && a.rotation.angle_to(&b.rotation) < 1e-6
}

/// The memo's key: every bit the walk depends on (the wrench pressed with included).
fn key(
    from: &Isometry3<f64>,
    q: Option<&JointVector>,
    stretches: &[Stretch],
    wrench: &nalgebra::Vector6<f64>,
) -> Vec<u64> {
    let pose = |p: &Isometry3<f64>| {
        let (t, r) = (p.translation.vector, p.rotation.coords);
        [t.x, t.y, t.z, r.x, r.y, r.z, r.w]
    };
    // Sized once: growing it by doubling cost more than the walk it saves on a repeat.
    let mut k: Vec<u64> = Vec::with_capacity(7 + MAX_DOF + 11 * stretches.len() + 6);
    k.extend(pose(from).map(f64::to_bits));
    k.extend(
        q.map_or([f64::NAN; MAX_DOF], |q| std::array::from_fn(|i| q[i]))
            .map(f64::to_bits),
    );
    for s in stretches {
        k.extend(pose(&s.to).map(f64::to_bits));
        let p = s.pace.map_or([f64::NAN; 4], |p| {
            [
                p.from,
                p.profile.length(),
                p.profile.speed_at_distance(p.profile.length() / 2.0),
                p.profile.duration(),
            ]
        });
        k.extend(p.map(f64::to_bits));
    }
    k.extend(wrench.iter().map(|v| v.to_bits()));
    k
}

impl Checker<'_> {
    /// Walk a command's motion from the cursor, report what would stop it, and move the
    /// cursor (with its joint solution) to its end.
    pub(super) fn reach_motion(&mut self, legs: &[Leg], asked: Option<Asked>) -> Checked<()> {
        let context = self.memo.context.take().unwrap_or_default();
        let loaded = self.loaded();
        let (Some(robot), Some(tool), Some(loaded)) = (&self.robot, &self.tool, loaded) else {
            return Err(self.arm_missing(legs.first().map(|l| l.place.span)));
        };
        let Some(last) = legs.last() else { return Ok(()) };
        let arm = Arm {
            model: &robot.model,
            tcp: from_pose(&tool.tcp),
            load: Some(Load {
                model: &loaded,
                wrench: context.wrench,
                frames: Some(&self.memo.frames),
            }),
            ik: Some(&self.memo.ik),
        };
        // After a motion that was refused, the arm never gets to where it was to end, so
        // the way from there is unknown: this motion is walked from its first point away
        // from it, and what made the motion before fail is not reported again here (a
        // second "out of reach", or a path of "zero length" measured from a start the
        // tool never had).
        let failed = self
            .memo
            .failed_at
            .take()
            .filter(|p| self.cursor.is_some_and(|c| same_pose(&c.pose, p)));
        let legs = match failed {
            Some(p) => {
                let skip = legs.iter().take_while(|l| same_pose(&l.to, &p)).count();
                if skip == legs.len() {
                    self.memo.failed_at = Some(p);
                    return Ok(());
                }
                &legs[skip..]
            }
            None => legs,
        };
        let (from, q) = match (self.cursor, failed) {
            (Some(Cursor { pose, q }), None) => (pose, q),
            _ => (legs[0].to, None),
        };
        let stretches: Vec<Stretch> = legs.iter().map(|l| Stretch { to: l.to, pace: l.pace }).collect();
        let memo_key = key(&from, q.as_ref(), &stretches, &context.wrench);
        if let Some(end) = self.memo.clean.get(&memo_key) {
            self.cursor = Some(Cursor {
                pose: last.to,
                q: Some(*end),
            });
            return Ok(());
        }
        if self.memo.exhausted {
            if let Some(proof) = self.diags.reported() {
                return Err(proof);
            }
        }
        let budget = MAX_REACH_SAMPLES.saturating_sub(self.memo.samples);
        let walked = walk::walk(arm, (from, q), &stretches, budget);
        let failing = (!walked.clean()).then(|| (arm.model.clone(), arm.tcp));
        self.memo.samples += walked.samples;
        if walked.clean() {
            self.memo.clean.insert(memo_key, walked.end);
            self.cursor = Some(Cursor {
                pose: last.to,
                q: Some(walked.end),
            });
            return Ok(());
        }
        let Some((model, tcp)) = failing else {
            return Ok(());
        };
        let fix = Fix {
            arm: Arm {
                model: &model,
                tcp,
                load: Some(Load {
                    model: &loaded,
                    wrench: context.wrench,
                    frames: None,
                }),
                // The search for a fix is rare (a refused motion) and walks from other
                // starts: not memoized.
                ik: None,
            },
            from,
            q,
            stretches: &stretches,
            straight_move: asked.is_some_and(|a| a.straight_move),
            accel: context.accel,
        };
        let proof = self.report_walk(&walked, legs, asked, &fix);
        self.memo.failed_at = Some(last.to);
        // The next command is checked from where this one was to end, its joints unknown
        // (solved afresh), so one problem is reported once.
        self.cursor = Some(Cursor { pose: last.to, q: None });
        Err(proof)
    }

    fn report_walk(&mut self, walked: &Walked, legs: &[Leg], asked: Option<Asked>, fix: &Fix) -> crate::diag::Reported {
        let robot = self.robot.as_ref().map_or_else(String::new, |r| r.spec.name.clone());
        let joint_name = |i: usize| fix.arm.model.joints.get(i).map_or_else(String::new, |j| j.name.clone());
        let fastest = walked.fastest.filter(|f| f.ratio < 1.0);
        let heaviest = walked.heaviest.filter(|h| h.ratio < 1.0);
        // A joint too fast first: its fix (a lower speed) lowers the torques too.
        let (failure, at, fastest, heaviest) = match (&walked.failure, fastest, heaviest) {
            (Some((f, at)), _, _) => (Some(f), *at, None, None),
            (None, Some(f), _) => (None, f.at, Some(f), None),
            (None, None, Some(h)) => (None, h.at, None, Some(h)),
            // Not reached: only a walk that is not clean is reported.
            (None, None, None) => (Some(&Failure::Budget), walk_start(legs), None, None),
        };
        let leg = &legs[at.stretch];
        // Stopped by a joint on the way to a point no configuration reaches: the point is
        // out of reach, and moving it closer is the fix.
        if let Some(Failure::NearLimit { .. } | Failure::TurnOver { .. } | Failure::Singular { .. }) = failure {
            if let Some(short) = fix.out_of_reach(&leg.to) {
                return self.error(self.out_of_reach(leg, (leg.name)(), &coordinates(&leg.place, &leg.to), "", short));
            }
        }
        let (what, way) = describe(leg, at.t);
        let point = coordinates(&leg.place, &at.at);
        let d = match failure {
            Some(Failure::Budget) => {
                self.memo.exhausted = true;
                Diagnostic::error(
                    Code::E050,
                    leg.place.span,
                    format!("the plan needs more than {MAX_REACH_SAMPLES} reach samples to check"),
                )
                .label("the reach and joint checks stop here")
                .help(
                    "a path this long (or repeated this often) cannot be checked in reasonable time; \
                     split the task into several scripts or use a coarser pitch",
                )
            }
            Some(Failure::OutOfReach { position, rotation }) => {
                self.out_of_reach(leg, what, &point, &way, (*position, *rotation))
            }
            Some(Failure::TurnOver { joint, other }) => {
                let j = &fix.arm.model.joints[*joint];
                Diagnostic::error(
                    Code::E047,
                    leg.place.span,
                    format!("{what} needs `{robot}` to turn over: `{}` cannot go on", j.name),
                )
                .label(format!(
                    "at {point}{way}: the arm, coming from where it is, is stopped by `{}`'s range \
                     ({:.1}° to {:.1}°) or would jump to another branch ({})",
                    j.name,
                    j.lower.to_degrees(),
                    j.upper.to_degrees(),
                    degrees(other, fix.arm.model.dof())
                ))
                .help(self.branch_help(fix, "the pose is in reach, but not on the branch the arm is on"))
            }
            Some(Failure::Singular { condition, crossed }) => Diagnostic::error(
                Code::E053,
                leg.place.span,
                format!("{what} passes through a singularity of `{robot}`"),
            )
            .label(match crossed {
                true => format!(
                    "just before {point}{way}: the arm passes a configuration where two joint axes line up \
                     (the Jacobian's determinant changes sign); the controller stops the arm there"
                ),
                false => format!(
                    "at {point}{way}: Jacobian condition number {condition:.1e}; the controller stops the arm \
                     above {:.0e}",
                    crate::robot::limits::SINGULAR_STOP_CONDITION
                ),
            })
            .help(self.branch_help(fix, "no speed is slow enough through a singularity")),
            Some(Failure::NearLimit { joint, value }) => {
                let j = &fix.arm.model.joints[*joint];
                let limit = if (value - j.lower).abs() < (j.upper - value).abs() {
                    j.lower
                } else {
                    j.upper
                };
                Diagnostic::error(
                    Code::E048,
                    leg.place.span,
                    format!(
                        "{what} takes `{}` within {:.0}° of its limit",
                        j.name,
                        walk::JOINT_RANGE_MARGIN.to_degrees()
                    ),
                )
                .label(format!(
                    "at {point}{way}: `{}` at {:.1}°, its limit {:.1}°",
                    j.name,
                    value.to_degrees(),
                    limit.to_degrees()
                ))
                .help(self.branch_help(fix, "the run would stop on the joint's range"))
            }
            None => match (fastest, heaviest) {
                (Some(f), _) => self.too_fast(&f, fix, asked, leg, (&what, &way, &point), &joint_name(f.joint)),
                (None, Some(h)) => self.too_heavy(
                    &h,
                    fix,
                    leg,
                    (&what, &way, &point),
                    asked.map_or(leg.place.span, |a| a.span),
                ),
                (None, None) => Diagnostic::error(Code::E039, leg.place.span, format!("{what} cannot be checked")),
            },
        };
        self.error(d)
    }

    /// E039: no configuration within the joint limits puts the tool at `point`; the IK's
    /// best stays `short` (m, rad) away.
    fn out_of_reach(&self, leg: &Leg, what: String, point: &str, way: &str, short: (f64, f64)) -> Diagnostic {
        let robot = self.robot.as_ref().map_or_else(String::new, |r| r.spec.name.clone());
        Diagnostic::error(
            Code::E039,
            leg.place.span,
            format!("{what} is out of reach of `{robot}`"),
        )
        .label(format!(
            "at {point}{way}: the IK ends {:.1} mm and {:.1}° away",
            short.0 * 1e3,
            short.1.to_degrees()
        ))
        .help(format!(
            "within its joint limits `{robot}` cannot put the tool there; move {} closer to \
                 the robot (`tactus robot ik --script FILE --frame {} --pose …` tries one pose)",
            if leg.place.frame == "world" {
                "the target".to_string()
            } else {
                format!("the point or the frame `{}`", leg.place.frame)
            },
            // `robot ik` knows the script's named frames; a frame on a part's edge or face
            // (`housing.edge(4)`) it does not: the pose in the world (the label's) works.
            if leg.place.frame.contains(['.', '(']) {
                "world"
            } else {
                leg.place.frame
            }
        ))
    }

    /// E049: a joint faster than its share of the URDF limit, with the speed that passes
    /// (walked again to be sure), or another start when no reasonable speed does.
    fn too_fast(
        &mut self,
        f: &Fastest,
        fix: &Fix,
        asked: Option<Asked>,
        leg: &Leg,
        (what, way, point): (&str, &str, &str),
        joint: &str,
    ) -> Diagnostic {
        let limit = fix.arm.model.joints[f.joint].velocity;
        let unit = if fix.arm.model.joints[f.joint].kind == crate::robot::JointKind::Prismatic {
            "m/s"
        } else {
            "rad/s"
        };
        let span = asked.map_or(leg.place.span, |a| a.span);
        let d = Diagnostic::error(
            Code::E049,
            span,
            format!(
                "{what} turns `{joint}` at {:.3} {unit}, over the {:.3} {unit} a plan may ask ({:.0} % of its limit {limit:.2} {unit})",
                f.speed,
                walk::VELOCITY_SHARE * limit,
                walk::VELOCITY_SHARE * 100.0
            ),
        )
        .label(format!(
            "at {point}{way}: the run allows {:.0} % of the limit, and stops at {:.0} %",
            walk::VELOCITY_SHARE * 100.0,
            crate::robot::limits::VELOCITY_TOLERANCE * 100.0
        ))
        .with_secondary(leg.place.span, "on the way here");
        let passing = asked.and_then(|a| fix.passing_speed(a.speed, f.ratio).map(|v| (a, v)));
        match passing {
            // A direct edge path's lead-in or approach: no clause sets its speed.
            Some((a, v)) if v >= 0.05 * a.speed && self.direct_edge == Some(span) => d.help(format!(
                "this is the direct path's lead-in (or approach), whose speed no clause sets: start the arm nearer the stand-off (a `move to pose …` before the `follow edge`), or write the pass out in `frame F at PART.edge(…)` with its own `move linear … speed …`; or {}",
                self.branch_help(fix, "the arm passes close to a singularity here")
            )),
            Some((a, v)) if v >= 0.05 * a.speed => d.help(format!(
                "lower the speed to {} (it asks for {}): the whole motion then stays within {:.0} % of every \
                 joint's limit; or {}",
                show_speed(v),
                show_speed(a.speed),
                walk::VELOCITY_SHARE * 100.0,
                self.branch_help(fix, "the arm passes close to a singularity here")
            )),
            _ => d.help(self.branch_help(
                fix,
                "the arm passes through or close to a singularity here (a joint must turn fast even at a low speed)",
            )),
        }
    }

    /// What to do about a motion that needs another configuration: a start on another
    /// branch from which the whole motion passes, or, if none is found, the general advice.
    fn branch_help(&self, fix: &Fix, cause: &str) -> String {
        if let Some(turn) = fix.turned_tool() {
            if self.direct_edge.is_some() {
                // The edge's `rpy` about z is E122, an `orientation` E075.
                return format!(
                    "{cause}; a tool turned about its axis needs the pass written out in a frame of your own (`frame F at PART.edge(…) rpy (…) deg`, E122)"
                );
            }
            return format!(
                "{cause}; with the tool turned {turn:.0}° about its axis the whole motion passes: give \
                 `orientation rpy (0, 0, {turn:.0}) deg` (a path) or `rpy (0, 0, {turn:.0}) deg` (a pose), \
                 added to the rotation it has"
            );
        }
        let joint_move = if fix.straight_move { fix.clear_end() } else { None };
        if let Some(q) = joint_move {
            return format!(
                "{cause}; a joint move gets there with every joint clear of its range (such as \
                 `joints ({q}) deg`): write `move to pose …` (or `move to` a pose name) instead of \
                 `move linear to …`, and the IK picks the joints",
                q = degrees(&q, fix.arm.model.dof()),
            );
        }
        match fix.other_branch() {
            Some(q) => format!(
                "{cause}; from `joints ({q}) deg`, the same tool pose on another branch, the whole motion \
                 passes: reach this command's start on that branch (`move to joints ({q}) deg` before it, \
                 or before the approach that leads here)",
                q = degrees(&q, fix.arm.model.dof()),
            ),
            None => format!(
                "{cause}; start the motion from another configuration (a `move to joints (…) deg` before it), \
                 turn the tool about its axis (`orientation rpy (0, 0, 90) deg`), or move the work away from \
                 where two joint axes line up (`tactus robot ik --script FILE --frame NAME --pose …` shows \
                 the joints at a pose)"
            ),
        }
    }
}

/// The first sample of a motion, for a diagnostic that has no sample of its own.
fn walk_start(legs: &[Leg]) -> Sampled {
    Sampled {
        stretch: 0,
        t: 1.0,
        at: legs.first().map_or_else(Isometry3::identity, |l| l.to),
    }
}

/// The motion a fix is tried on.
pub(super) struct Fix<'a> {
    pub arm: Arm<'a>,
    pub from: Isometry3<f64>,
    pub q: Option<JointVector>,
    pub stretches: &'a [Stretch],
    /// A `move linear`: a joint move to its end is a fix too.
    pub straight_move: bool,
    /// How the motion's acceleration follows from the script (a fix's lower pace).
    pub accel: AccelKnob,
}

impl Fix<'_> {
    /// A configuration at the motion's end with every joint clear of its range (the IK
    /// from seeded random configurations): where a joint move (`move to pose …`) can end
    /// when the straight line there cannot be run.
    fn clear_end(&self) -> Option<JointVector> {
        let model: &RobotModel = self.arm.model;
        let to = self.stretches.last()?.to;
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(29);
        let opts = IkOptions {
            restarts: 0,
            ..IkOptions::default()
        };
        (0..BRANCHES_TRIED).find_map(|_| {
            let seed = model.random_q(&mut rng);
            let sol = model.inverse_kinematics(&to, &self.arm.tcp, &seed, &opts).ok()?;
            let q = joint_vector(&sol.q);
            walk::near_limit(model, &q).is_none().then_some(q)
        })
    }

    /// How far the IK's best stays from `at` when no configuration reaches it (m, rad).
    fn out_of_reach(&self, at: &Isometry3<f64>) -> Option<(f64, f64)> {
        let model: &RobotModel = self.arm.model;
        let warm = self.q.unwrap_or_else(|| walk::neutral(model));
        match model.inverse_kinematics(
            at,
            &self.arm.tcp,
            &warm.as_slice()[..model.dof().min(MAX_DOF)],
            &IkOptions::default(),
        ) {
            Ok(_) => None,
            Err(crate::robot::ik::IkError::NoConvergence { best_q, .. }) => {
                let f = model.frames(&best_q);
                let e = crate::robot::ik::pose_error(at, &model.jacobian(&f, &self.arm.tcp).1);
                Some((e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm()))
            }
            Err(_) => Some((f64::INFINITY, f64::INFINITY)),
        }
    }

    /// The largest speed not above `speed × ratio`, rounded down to two figures, at which
    /// the motion walks clean (the joint speeds scale with the path speed).
    fn passing_speed(&self, speed: f64, ratio: f64) -> Option<f64> {
        let mut v = round_down(speed * ratio * 0.98);
        for _ in 0..3 {
            if v <= 0.0 {
                return None;
            }
            // The acceleration stays, but for an approach's, which follows its speed.
            let a = self
                .stretches
                .iter()
                .find_map(|s| s.pace)
                .map_or(0.0, |p| match self.accel {
                    AccelKnob::WithSpeed => v / crate::plan::profile::APPROACH_RAMP,
                    _ => p.profile.accel(),
                });
            let w = walk::walk(self.arm, (self.from, self.q), &self.paced(v, a), MAX_REACH_SAMPLES);
            if w.clean() {
                return Some(v);
            }
            if w.failure.is_some() {
                return None;
            }
            v = round_down(v * w.fastest.map_or(0.5, |f| f.ratio.min(0.9)));
        }
        None
    }

    /// The turn of the tool about its own axis (deg) with which the motion walks clean:
    /// every pose of the motion turned alike, the start left where it is.
    fn turned_tool(&self) -> Option<f64> {
        let single = self.stretches.len() == 1;
        [180.0f64, 90.0, -90.0].into_iter().find(|deg| {
            let r = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), deg.to_radians());
            let turned: Vec<Stretch> = self
                .stretches
                .iter()
                .map(|s| {
                    let to = Isometry3::from_parts(s.to.translation, s.to.rotation * r);
                    // A single move's profile covers its turn too (ROTATION_LENGTH).
                    let pace = s.pace.map(|p| match single {
                        true => Pace {
                            profile: p.profile.with_length(
                                (to.translation.vector - self.from.translation.vector).norm().max(
                                    self.from.rotation.angle_to(&to.rotation) * crate::plan::profile::ROTATION_LENGTH,
                                ),
                            ),
                            from: 0.0,
                        },
                        false => p,
                    });
                    Stretch { to, pace }
                })
                .collect();
            walk::walk(self.arm, (self.from, self.q), &turned, MAX_REACH_SAMPLES).clean()
        })
    }

    /// Another configuration of the arm at the motion's start from which the whole motion
    /// walks clean: IK of the start pose from seeded random configurations.
    fn other_branch(&self) -> Option<JointVector> {
        let model: &RobotModel = self.arm.model;
        let n = model.dof().min(MAX_DOF);
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(17);
        let mut seen: Vec<JointVector> = self.q.into_iter().collect();
        let opts = IkOptions {
            restarts: 0,
            ..IkOptions::default()
        };
        for _ in 0..BRANCHES_TRIED {
            let seed = model.random_q(&mut rng);
            let Ok(sol) = model.inverse_kinematics(&self.from, &self.arm.tcp, &seed, &opts) else {
                continue;
            };
            let q = joint_vector(&sol.q);
            let distinct = seen
                .iter()
                .all(|s| (0..n).map(|i| (s[i] - q[i]).abs()).fold(0.0, f64::max) > 0.2);
            if !distinct || walk::near_limit(model, &q).is_some() {
                continue;
            }
            seen.push(q);
            let w = walk::walk(self.arm, (self.from, Some(q)), self.stretches, MAX_REACH_SAMPLES);
            if w.clean() {
                return Some(q);
            }
        }
        None
    }
}

/// Two significant figures, rounded down.
fn round_down(v: f64) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return 0.0;
    }
    let scale = 10f64.powf(v.log10().floor() - 1.0);
    (v / scale).floor() * scale
}

/// `0.12 m/s`, or `8 mm/s` below 0.1 m/s.
fn show_speed(v: f64) -> String {
    if v < 0.1 {
        format!("{} mm/s", trim(v * 1e3))
    } else {
        format!("{} m/s", trim(v))
    }
}

fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// `12.0, -30.5, …` degrees of the first `n` joints.
fn degrees(q: &JointVector, n: usize) -> String {
    (0..n.min(MAX_DOF))
        .map(|i| format!("{:.1}", q[i].to_degrees()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a sample is called, and ", 40 % of the way there" when it is before the leg's end.
fn describe(leg: &Leg, t: f64) -> (String, String) {
    if t < 1.0 {
        (
            format!("the way to {}", (leg.name)()),
            format!(", {:.0} % of the way there", 100.0 * t),
        )
    } else {
        ((leg.name)(), String::new())
    }
}

/// `(0.410, 0.120, 0.000) m in `board``: a world pose's position in the place's frame.
fn coordinates(place: &Place, at: &Isometry3<f64>) -> String {
    let p = place.frame_pose.inverse_transform_point(&at.translation.vector.into());
    let show = |x: f64| if x.abs() < 5e-7 { 0.0 } else { x };
    format!(
        "({:.3}, {:.3}, {:.3}) m in `{}`",
        show(p.x),
        show(p.y),
        show(p.z),
        place.frame
    )
}

impl Checker<'_> {
    /// The joints of a `move to pose …`: the IK of `pose` from where the arm is (the
    /// nearest solution), or, when that one is near a joint's range, the nearest of the
    /// others that is not. The joint move there stays in range (it interpolates joints
    /// between two configurations inside the range).
    pub(super) fn joints_at(&mut self, pose: &Isometry3<f64>, place: Place) -> Checked<Vec<f64>> {
        let (Some(robot), Some(tool)) = (&self.robot, &self.tool) else {
            return Err(self.arm_missing(Some(place.span)));
        };
        let (model, tcp) = (&robot.model, from_pose(&tool.tcp));
        let n = model.dof().min(MAX_DOF);
        let here = self.cursor.and_then(|c| c.q).unwrap_or_else(|| walk::neutral(model));
        let distance = |q: &JointVector| (0..n).map(|i| (q[i] - here[i]).abs()).fold(0.0, f64::max);
        let mut found: Option<JointVector> = None;
        let mut near: Option<(usize, f64)> = None;
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(23);
        for attempt in 0..=BRANCHES_TRIED {
            let seed = if attempt == 0 {
                here.as_slice()[..n].to_vec()
            } else {
                model.random_q(&mut rng)
            };
            let opts = IkOptions {
                restarts: if attempt == 0 { IkOptions::default().restarts } else { 0 },
                ..IkOptions::default()
            };
            let Ok(sol) = model.inverse_kinematics(pose, &tcp, &seed, &opts) else {
                continue;
            };
            let q = joint_vector(&sol.q);
            if let Some(hit) = walk::near_limit(model, &q) {
                near = near.or(Some(hit));
                continue;
            }
            if found.is_none_or(|f| distance(&q) < distance(&f)) {
                found = Some(q);
            }
            if attempt == 0 {
                break;
            }
        }
        if let Some(q) = found {
            return Ok(q.as_slice()[..n].to_vec());
        }
        let robot = robot.spec.name.clone();
        let point = coordinates(&place, pose);
        let d = match near {
            Some((joint, value)) => {
                let j = &model.joints[joint];
                Diagnostic::error(
                    Code::E048,
                    place.span,
                    format!(
                        "the target takes `{}` within {:.0}° of its limit on every branch found",
                        j.name,
                        walk::JOINT_RANGE_MARGIN.to_degrees()
                    ),
                )
                .label(format!("at {point}: `{}` at {:.1}°", j.name, value.to_degrees()))
                .help("turn the tool about its axis or move the target so that the joint has room")
            }
            None => Diagnostic::error(
                Code::E039,
                place.span,
                format!("the target is out of reach of `{robot}`"),
            )
            .label(format!(
                "at {point}: no configuration within the joint limits puts the tool there"
            ))
            .help(format!(
                "move the target closer to the robot (`tactus robot ik --script FILE --frame {} --pose …` \
                     tries one pose)",
                place.frame
            )),
        };
        Err(self.error(d))
    }
}
