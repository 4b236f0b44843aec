//! Commands: move, contact, retreat, wait, set and expect (wipe and follow edge are
//! in `hybrid`). A command that fails its check is left out of the plan; the cursor it would
//! have moved stays, so later commands are checked from the last good position. `repeat`
//! is unrolled (`repeat.rs`): the plan holds every pass.

use super::clearance::FreeMotion;
use super::effort::{AccelKnob, MotionContext};
use super::reach::{joint_vector, Asked, Leg, Place};
use super::walk::Pace;
use super::{cmp, sorted, suggest, Checker, Cursor, PoseValue};
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::profile::{Profile, ROTATION_LENGTH};
use crate::plan::step::*;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Vector3};

/// Approach speed of a `contact` whose `approach` gives none, m/s.
const DEFAULT_APPROACH_SPEED: f64 = 0.01;

/// A `contact … { }` block's clauses, each at most once.
#[derive(Default)]
struct ContactClauses<'a> {
    approach: Option<Spanned<(Direction, Option<&'a Quantity>)>>,
    until: Option<Spanned<&'a Spanned<Guard>>>,
    /// The timeout, from `until … within` or a `within` clause of its own.
    within: Option<Spanned<&'a Quantity>>,
    limit: Option<Spanned<&'a [LimitItem]>>,
}

impl Checker<'_> {
    pub(super) fn commands(&mut self, items: &[Item], top: bool) -> Vec<Step> {
        let mut steps = Vec::new();
        for item in items {
            if let ItemKind::Repeat { count, body } = &item.kind {
                steps.extend(self.repeat(count, body));
                continue;
            }
            self.first_motion(item);
            // `follow edge housing.edge(3)`: the commands it stands for, each checked and
            // planned as if written out (plan/check/edge_path.rs).
            if let ItemKind::FollowEdge(HybridCmd {
                on: Some(OnSurface::Feature(f)),
                ..
            }) = &item.kind
            {
                if let ItemKind::FollowEdge(h) = &item.kind {
                    steps.extend(self.edge_path(item, h, f, top));
                }
                continue;
            }
            if let Ok(Some(kind)) = self.command(item, top) {
                self.size.steps += 1;
                if let StepKind::Hybrid(h) = &kind {
                    self.size.waypoints += h.path.waypoints.len();
                }
                self.within_plan_size(item.span);
                steps.push(Step {
                    span: self.source_ref(item.span),
                    kind,
                });
            }
        }
        steps
    }

    /// The first motion decides whether the start must be declared: a joint move says
    /// where the arm is; a linear motion (E044) moves the tool from a pose nobody wrote.
    fn first_motion(&mut self, item: &Item) {
        let keyword = match &item.kind {
            ItemKind::Move(m) if !m.linear => None,
            ItemKind::Move(_) => Some("move"),
            ItemKind::Contact(_) => Some("contact"),
            ItemKind::Wipe(_) => Some("wipe"),
            ItemKind::FollowEdge(_) => Some("follow"),
            ItemKind::Hold(_) => Some("hold"),
            ItemKind::Retreat(_) => Some("retreat"),
            _ => return,
        };
        if std::mem::replace(&mut self.moved, true) || self.start.is_some() {
            return;
        }
        let (Some(keyword), Some(robot), Some(_)) = (keyword, &self.robot, &self.tool) else {
            return;
        };
        let (name, dof) = (robot.spec.name.clone(), robot.model.dof());
        let at = Span::new(item.span.start, item.span.start + keyword.len());
        self.error(
            Diagnostic::error(
                Code::E044,
                at,
                "the first motion is linear, but where the arm starts is not declared",
            )
            .label("moves the tool from a configuration the script does not give")
            .help(format!(
                "declare it before: `start joints (…) deg` with the {dof} joint angles of `{name}` \
                 (or `start NAME` for a joint pose), or move to a joint target first"
            )),
        );
    }

    /// The step of one item; `None` for declarations and `expect`, which make none.
    fn command(&mut self, item: &Item, top: bool) -> Checked<Option<StepKind>> {
        let span = item.span;
        let kind = match &item.kind {
            ItemKind::Move(m) => {
                self.require_arm(span)?;
                self.move_cmd(m, span)?
            }
            ItemKind::Contact(c) => {
                self.require_arm(span)?;
                // A refused contact still says which way a later `retreat` backs away.
                self.contact(c)
                    .inspect_err(|proof| self.approach_refused = Some(*proof))?
            }
            ItemKind::Wipe(h) | ItemKind::FollowEdge(h) | ItemKind::Hold(h) => {
                self.require_arm(span)?;
                let kind = match item.kind {
                    ItemKind::Wipe(_) => HybridKind::Wipe,
                    ItemKind::Hold(_) => HybridKind::Hold,
                    _ => HybridKind::FollowEdge,
                };
                // The path is walked in `hybrid`; what the step presses with is read here.
                self.memo.context = Some(self.hybrid_context(h));
                let step = self.hybrid(h, kind, span);
                self.memo.context = None;
                StepKind::Hybrid(Box::new(step?))
            }
            ItemKind::Retreat(r) => {
                self.require_arm(span)?;
                self.retreat(r, span)?
            }
            ItemKind::Wait(q) => StepKind::Wait {
                duration: self.non_negative(q, Dimension::Time, "a wait")?,
            },
            ItemKind::ZeroSensor => self.zero_sensor(span)?,
            ItemKind::Set(s) => self.set(s)?,
            ItemKind::Expect(list) => {
                if !top {
                    return Err(self.error(
                        Diagnostic::error(Code::E027, span, "`expect` belongs at the top level")
                            .label("inside a block"),
                    ));
                }
                for e in list {
                    if let Ok(x) = self.expectation(e) {
                        self.expectations.push(x);
                    }
                }
                return Ok(None);
            }
            _ => return Ok(None),
        };
        // What leaves the tool pressed on the part, and what takes it away.
        match &kind {
            StepKind::Contact { .. } => self.pressed_by = Some(span),
            // (`hybrid` keeps what the step leaves the tool pressing with.)
            StepKind::Hybrid(_) => self.pressed_by = Some(span),
            StepKind::MoveJoint { .. } | StepKind::MoveLinear { .. } | StepKind::Retreat { .. } => {
                self.pressed_by = None;
                self.left_pressing = None;
                self.left_moment = None;
            }
            _ => {}
        }
        Ok(Some(kind))
    }

    /// `zero sensor` takes whatever the sensor reads as its offset: in contact, that is the
    /// contact force, which every later reading (and every force limit) would then miss.
    fn zero_sensor(&mut self, span: Span) -> Checked<StepKind> {
        match self.pressed_by {
            Some(pressed) => Err(self.error(
                Diagnostic::error(Code::E074, span, "`zero sensor` while the tool is in contact")
                    .label("the contact force would be taken for the sensor's offset")
                    .with_secondary(pressed, "this command leaves the tool pressed on the part")
                    .help("tare before the approach, or `retreat` first: `retreat 20 mm` then `zero sensor`"),
            )),
            None => Ok(StepKind::ZeroSensor),
        }
    }

    /// `set policy`, `set gains`, `set friction`: they hold for the commands that follow.
    fn set(&mut self, s: &SetCmd) -> Checked<StepKind> {
        Ok(match s {
            SetCmd::Policy(p) => {
                let policy = self.policy_name(p)?;
                self.policy = policy;
                StepKind::SetPolicy { policy }
            }
            SetCmd::Gains(g) => {
                let o = self.gains_override(g)?;
                self.gains = o.apply(&self.gains);
                StepKind::SetGains { gains: o }
            }
            SetCmd::Friction(f) => {
                let m = self.friction_spec(f)?;
                self.friction = m;
                StepKind::SetFriction { friction: m }
            }
        })
    }

    fn expectation(&mut self, e: &Expectation) -> Checked<ExpectationSpec> {
        const STATISTICS: [(&str, Statistic); 5] = [
            ("max", Statistic::Max),
            ("min", Statistic::Min),
            ("mean", Statistic::Mean),
            ("rms", Statistic::Rms),
            ("final", Statistic::Final),
        ];
        const METRICS: [(&str, Metric, Dimension); 7] = [
            ("tilt", Metric::Tilt, Dimension::Angle),
            ("force_error", Metric::ForceError, Dimension::Force),
            ("force", Metric::Force, Dimension::Force),
            ("moment", Metric::Moment, Dimension::Moment),
            ("contact_loss", Metric::ContactLoss, Dimension::Time),
            ("path_error", Metric::PathError, Dimension::Length),
            ("duration", Metric::Duration, Dimension::Time),
        ];
        let statistic = e.statistic.node.as_str();
        let Some(&(_, statistic)) = STATISTICS.iter().find(|(n, _)| *n == statistic) else {
            let d = Diagnostic::error(Code::E042, e.statistic.span, format!("unknown statistic `{statistic}`"))
                .label("not a statistic");
            let names = STATISTICS.map(|s| s.0);
            let d = suggest(d, statistic, names, "use one of max, min, mean, rms, final".into());
            return Err(self.error(d));
        };
        let Some(&(_, metric, dim)) = METRICS.iter().find(|(n, _, _)| *n == e.metric.node) else {
            let d = Diagnostic::error(Code::E042, e.metric.span, format!("unknown metric `{}`", e.metric.node))
                .label("not a run metric");
            let names = METRICS.map(|m| m.0);
            let d = suggest(d, &e.metric.node, names, format!("metrics: {}", names.join(", ")));
            return Err(self.error(d));
        };
        let value = self.quantity(&e.value, dim)?;
        // Every metric is a magnitude (a norm, an angle, a time, a distance): never below 0.
        let never = match e.cmp {
            Cmp::Lt => value <= 0.0,
            Cmp::Le => value < 0.0,
            Cmp::Gt | Cmp::Ge => false,
        };
        if never {
            let d = Diagnostic::error(
                Code::E051,
                e.span,
                format!("this expectation can never hold: `{}` is never below 0", e.metric.node),
            )
            .label(format!(
                "a bound of {}: below anything `{}` can be",
                self.source.slice(e.value.span),
                e.metric.node
            ))
            .help(format!(
                "`{}` is a magnitude (at least 0); give a positive bound, e.g. `expect {} {} < 10 …`",
                e.metric.node, e.statistic.node, e.metric.node
            ));
            return Err(self.error(d));
        }
        Ok(ExpectationSpec {
            statistic,
            metric,
            cmp: cmp(e.cmp),
            value,
            span: self.source_ref(e.span),
        })
    }

    pub(super) fn policy_name(&mut self, p: &Name) -> Checked<Policy> {
        if let Some(policy) = Policy::from_name(&p.node) {
            return Ok(policy);
        }
        let laws = Policy::ALL.map(|p| p.name());
        let names = laws.iter().copied().chain(["conventional"]);
        let d =
            Diagnostic::error(Code::E041, p.span, format!("unknown policy `{}`", p.node)).label("not a control policy");
        let d = suggest(
            d,
            &p.node,
            names,
            format!("policies: {}; `conventional` is raibert_craig", laws.join(", ")),
        );
        Err(self.error(d))
    }

    // ------------------------------------------------------------ free motion
    fn move_cmd(&mut self, m: &MoveCmd, span: Span) -> Checked<StepKind> {
        let target = self.target(&m.target.node);
        let (speed_dim, default_speed, accel_dim, default_accel) = if m.linear {
            (
                Dimension::LinearSpeed,
                DEFAULT_LINEAR_SPEED,
                Dimension::LinearAccel,
                DEFAULT_LINEAR_ACCEL,
            )
        } else {
            (
                Dimension::AngularSpeed,
                DEFAULT_JOINT_SPEED,
                Dimension::AngularAccel,
                DEFAULT_JOINT_ACCEL,
            )
        };
        // A joint move's speed is that of the fastest joint: no faster than the slowest
        // joint's URDF velocity limit allows.
        let (max_speed, max_accel) = if m.linear {
            (super::MAX_LINEAR_SPEED, super::MAX_LINEAR_ACCEL)
        } else {
            let slowest = self.robot.as_ref().map_or(f64::INFINITY, |r| {
                r.model.joints.iter().map(|j| j.velocity).fold(f64::INFINITY, f64::min)
            });
            (slowest, super::MAX_JOINT_ACCEL)
        };
        let speed = m.speed.as_ref().map_or(Ok(default_speed), |q| {
            self.positive_at_most(q, speed_dim, "a speed", max_speed)
        });
        let accel = m.accel.as_ref().map_or(Ok(default_accel), |q| {
            self.positive_at_most(q, accel_dim, "an acceleration", max_accel)
        });
        // A wrong speed or acceleration does not make the target unknown: the motion is
        // still walked (at the default pace) and the cursor moved, so the commands after it
        // are checked from where it ends, not from a position the arm never leaves.
        let refused = speed.err().or(accel.err());
        let target = target?;
        let (speed, accel) = (speed.unwrap_or(default_speed), accel.unwrap_or(default_accel));
        let step = self.move_to(m, target, (speed, accel), span)?;
        refused.map_or(Ok(step), Err)
    }

    /// The checked `move` of [`Self::move_cmd`]: walked from the cursor, which it moves.
    fn move_to(&mut self, m: &MoveCmd, target: PoseValue, (speed, accel): (f64, f64), span: Span) -> Checked<StepKind> {
        let (Some(robot), Some(tool)) = (&self.robot, &self.tool) else {
            return Err(self.arm_missing(Some(span)));
        };
        let tcp = from_pose(&tool.tcp);
        let place = Place {
            span: m.target.span,
            frame: "world",
            frame_pose: Isometry3::identity(),
        };
        let asked = Asked {
            speed,
            span: m.speed.as_ref().map_or(m.target.span, |q| q.span),
            straight_move: true,
        };
        let before = self.cursor;
        let command = if m.linear { "move linear" } else { "move" };
        let span = m.target.span;
        match (m.linear, target) {
            (false, PoseValue::Joints(q)) => {
                let pose = robot.model.tip_pose(&q) * tcp;
                let clear = self.joint_move_clear(before, &q, span);
                // From the joints the cursor has, before it moves.
                let effort = self.joint_move_effort(&q, (speed, accel), (span, asked.span));
                self.cursor = Some(Cursor {
                    pose,
                    q: Some(joint_vector(&q)),
                });
                clear?;
                effort?;
                Ok(StepKind::MoveJoint {
                    target: q,
                    speed,
                    accel,
                    pose: None,
                })
            }
            (true, PoseValue::Joints(q)) => {
                let pose = robot.model.tip_pose(&q) * tcp;
                // The way there is a straight line; the end is the given joints.
                let leg = self.linear_leg(pose, place, speed, accel);
                self.memo.context = Some(MotionContext::free(AccelKnob::Clause));
                self.reach_motion(&[leg], Some(asked))?;
                let clear = before.map_or(Ok(()), |b| {
                    self.free_motion_clear(FreeMotion::Line { from: b.pose, to: pose }, span, command)
                });
                self.cursor = Some(Cursor {
                    pose,
                    q: Some(joint_vector(&q)),
                });
                clear?;
                Ok(StepKind::MoveLinear {
                    target: to_pose(&pose),
                    speed,
                    accel,
                    turn_axis: before.and_then(|b| turn_axis(&b.pose.rotation, &pose.rotation)),
                })
            }
            (true, PoseValue::World(pose)) => {
                let leg = self.linear_leg(pose, place, speed, accel);
                self.memo.context = Some(MotionContext::free(AccelKnob::Clause));
                self.reach_motion(&[leg], Some(asked))?;
                if let Some(b) = before {
                    self.free_motion_clear(FreeMotion::Line { from: b.pose, to: pose }, span, command)?;
                }
                Ok(StepKind::MoveLinear {
                    target: to_pose(&pose),
                    speed,
                    accel,
                    turn_axis: before.and_then(|b| turn_axis(&b.pose.rotation, &pose.rotation)),
                })
            }
            (false, PoseValue::World(pose)) => {
                // `move to pose …`: the joints that put the tool there, then a joint move.
                let q = self.joints_at(&pose, place)?;
                let clear = self.joint_move_clear(before, &q, span);
                // From the joints the cursor has, before it moves.
                let effort = self.joint_move_effort(&q, (speed, accel), (span, asked.span));
                self.cursor = Some(Cursor {
                    pose,
                    q: Some(joint_vector(&q)),
                });
                clear?;
                effort?;
                Ok(StepKind::MoveJoint {
                    target: q,
                    speed,
                    accel,
                    pose: Some(to_pose(&pose)),
                })
            }
        }
    }

    /// E076 for a joint move from the cursor's joints (when known) to `q`.
    fn joint_move_clear(&mut self, before: Option<Cursor>, q: &[f64], span: Span) -> Checked<()> {
        let Some(from) = before.and_then(|c| c.q) else {
            return Ok(());
        };
        let from = &from.as_slice()[..q.len().min(from.len())];
        self.free_motion_clear(FreeMotion::Joints { from, to: q }, span, "move")
    }

    /// A straight move from the cursor to `to`, timed as the runtime's `move linear` is.
    fn linear_leg<'n>(&self, to: Isometry3<f64>, place: Place<'n>, speed: f64, accel: f64) -> Leg<'n> {
        let pace = self.cursor.map(|c| {
            let d = (to.translation.vector - c.pose.translation.vector).norm();
            let length = d.max(c.pose.rotation.angle_to(&to.rotation) * ROTATION_LENGTH);
            Pace {
                profile: Profile::new(length, speed, accel),
                from: 0.0,
            }
        });
        Leg {
            to,
            place,
            name: Box::new(|| "the target".to_string()),
            pace,
        }
    }

    /// Where a `move` goes: joint angles, a pose in a frame, or a named pose.
    pub(super) fn target(&mut self, target: &Target) -> Checked<PoseValue> {
        let n = match target {
            Target::Joints(v) => return self.joint_target(v).map(PoseValue::Joints),
            Target::Pose { frame, position, rpy } => {
                return self.frame_pose(frame, position, rpy.as_ref()).map(PoseValue::World)
            }
            Target::Named(n) => n,
        };
        match self.poses.get(&n.node) {
            Some((PoseValue::Joints(q), _)) => return Ok(PoseValue::Joints(q.clone())),
            Some((PoseValue::World(p), _)) => return Ok(PoseValue::World(*p)),
            None => {}
        }
        if let Some(proof) = self.failed_name(&n.node) {
            return Err(proof);
        }
        if self.frames.contains_key(&n.node) {
            return Err(self.error(
                Diagnostic::error(Code::E026, n.span, format!("`{}` is a frame, not a pose", n.node))
                    .label("expected a pose")
                    .help(format!(
                        "move to a pose in it: `move linear to pose in {} (0, 0, -0.05) m`",
                        n.node
                    )),
            ));
        }
        let names = self.suggestible(|c| sorted(c.poses.keys().map(String::as_str)));
        let d =
            Diagnostic::error(Code::E022, n.span, format!("unknown pose `{}`", n.node)).label("no pose of this name");
        let d = suggest(
            d,
            &n.node,
            names,
            "define it first: `NAME = joints (…) deg` or `NAME = pose in FRAME (…) m`".into(),
        );
        Err(self.error(d))
    }

    // ------------------------------------------------------------ guarded motion
    fn contact_clauses<'c>(&mut self, cmd: &'c ContactCmd) -> ContactClauses<'c> {
        let mut c = ContactClauses::default();
        for cl in &cmd.clauses {
            match &cl.node {
                ContactClause::Approach { direction, speed } => {
                    self.once(&mut c.approach, "approach", (direction.node, speed.as_ref()), cl.span)
                }
                ContactClause::Until { guard, within } => {
                    let first = c.until.is_none();
                    self.once(&mut c.until, "until", guard, cl.span);
                    if let (true, Some(w)) = (first, within) {
                        self.once(&mut c.within, "within", w, w.span);
                    }
                }
                ContactClause::Within(w) => self.once(&mut c.within, "within", w, cl.span),
                ContactClause::Limit(items) => self.once(&mut c.limit, "limit", items.as_slice(), cl.span),
            }
        }
        c
    }

    fn contact(&mut self, cmd: &ContactCmd) -> Checked<StepKind> {
        let frame = self.frame(&cmd.frame);
        let c = self.contact_clauses(cmd);
        let speed = match c.approach.as_ref().and_then(|a| a.node.1) {
            Some(q) => self.positive_at_most(q, Dimension::LinearSpeed, "an approach speed", super::MAX_LINEAR_SPEED),
            None => Ok(DEFAULT_APPROACH_SPEED),
        };
        let guard = c.until.as_ref().map(|g| self.guard(g.node));
        let timeout = c
            .within
            .as_ref()
            .map(|w| self.positive(w.node, Dimension::Time, "a timeout"))
            .transpose();
        let limits = c.limit.as_ref().map_or(Ok(Limits::default()), |l| self.limits(l.node));
        let direction = self.required(c.approach.as_ref().map(|a| a.node.0), || {
            Diagnostic::error(Code::E036, cmd.frame.span, "`contact` needs an `approach` clause")
                .label("approach direction missing")
                .help("add `approach +z speed 0.02 m/s` (the frame's z usually points into the surface)")
        });
        let guard = guard.unwrap_or_else(|| {
            // Without `until`, a timeout can only come from a `within` clause of its own.
            Err(self.error(match &c.within {
                Some(w) => Diagnostic::error(Code::E034, w.span, "`within` without `until`")
                    .label("a timeout for which condition?")
                    .help("give the stop condition: `until force z >= 8 N within 3 s`"),
                None => Diagnostic::error(Code::E036, cmd.frame.span, "`contact` needs an `until` condition")
                    .label("when should the approach stop?")
                    .help("add `until force z >= 8 N within 3 s`"),
            }))
        });
        let (frame, direction, speed, guard) = (frame?, direction?, speed?, guard?);
        let (timeout, limits) = (timeout?, limits?);
        if let Some(g) = &c.until {
            // A contact after a pressing step starts at that step's force.
            let items = c.limit.as_ref().map(|l| l.node);
            if let Some(arriving) = self.left_pressing.take() {
                self.arriving_within_limit(arriving, items, &limits, (cmd.frame.span, "contact"))?;
            }
            if let Some(arriving) = self.left_moment.take() {
                self.arriving_moment_within_limit(arriving, items, &limits, (cmd.frame.span, "contact"))?;
            }
            self.guard_within_limit(&guard, (g.node.span, speed), c.limit.as_ref().map(|l| l.node), &limits)?;
            let strike = self.tool.as_ref().map_or(0.0, |t| t.mass) * speed / super::supervision::IMPACT_TIME;
            // A guard that also waits on time or distance goes on pushing after the touch:
            // it may end at anything up to its own limit.
            let (own_limit, _) = super::supervision::force_limit(&limits);
            self.pushing_guard(&guard, g.node.span, own_limit);
            let most = (!super::supervision::ends_at_its_force(&guard)).then_some(own_limit);
            self.left_pressing = guard
                .force_needed()
                .map(|f| (f, most.unwrap_or(f + strike).max(f + strike), g.node.span));
        }
        let mut axis = Vector3::zeros();
        axis[direction.axis.index()] = direction.sign;
        let dir_world = frame.rotation * axis;
        self.last_approach = Some(dir_world);
        // Nominally the approach ends on the frame's surface plane through its origin.
        if let Some(cur) = self.cursor {
            let mut end = cur.pose;
            let p = end.translation.vector;
            let along = (frame.translation.vector - p).dot(&dir_world);
            // The approach ends where it meets the real part: the frame's plane carried
            // by the part's declared deviation (a tester's part 8 mm further away had
            // checked clean and stopped on "no contact within 3.5 s").
            let real = self.part_moved(&frame).and_then(|(i, moved)| {
                let real = moved * frame;
                let normal = real.rotation * axis;
                let facing = dir_world.dot(&normal);
                (moved != Isometry3::identity() && facing > 0.5).then(|| {
                    (
                        (real.translation.vector - p).dot(&normal) / facing,
                        self.workpieces[i].name.clone(),
                    )
                })
            });
            let (way, declared) = real.map_or((along, None), |(r, part)| (r, Some(part)));
            if let (Some(within), Some(w)) = (timeout, &c.within) {
                self.approach_in_time(
                    (way, speed, declared.as_deref()),
                    (within, w.span),
                    guard.force_on_touch(),
                )?;
            }
            if let Some(g) = &c.until {
                self.approach_reaches_before_its_distance(&guard, (way, speed, declared.as_deref()), g.node.span)?;
            }
            let (axis_index, sign) = (direction.axis.index(), direction.sign);
            let direction = format!(
                "{}{}",
                if direction.sign < 0.0 { '-' } else { '+' },
                direction.axis.letter()
            );
            let span = c.approach.as_ref().map_or(cmd.frame.span, |a| a.span);
            self.approach_meets_a_part(
                (&cur.pose, &frame, &dir_world),
                &guard,
                (&cmd.frame.node, direction, span),
            )?;
            // Something to touch: then whether a touch can make the guard hold.
            if let Some(g) = &c.until {
                let (limit, _) = super::supervision::force_limit(&limits);
                self.guard_can_hold(&guard, (axis_index, sign), limit, g.node.span)?;
            }
            end.translation.vector = p + dir_world * along;
            let place = Place {
                span: cmd.frame.span,
                frame: &cmd.frame.node,
                frame_pose: frame,
            };
            // The runtime's approach reaches its speed in APPROACH_RAMP and never brakes
            // before the guard: a profile longer than the way to the surface.
            let profile = Profile::new(
                2.0 * along.abs() + 1.0,
                speed,
                speed / crate::plan::profile::APPROACH_RAMP,
            );
            let leg = Leg {
                to: end,
                place,
                name: Box::new(|| "the end of the approach".to_string()),
                pace: Some(Pace { profile, from: 0.0 }),
            };
            let asked = Asked {
                speed,
                span: c.approach.as_ref().map_or(cmd.frame.span, |a| a.span),
                straight_move: false,
            };
            self.memo.context = Some(MotionContext::free(AccelKnob::WithSpeed));
            self.reach_motion(&[leg], Some(asked))?;
        }
        Ok(StepKind::Contact {
            frame: cmd.frame.node.clone(),
            direction: dir_world.map(clean).into(),
            speed,
            guard,
            timeout,
            limits,
        })
    }

    fn guard(&mut self, g: &Spanned<Guard>) -> Checked<GuardSpec> {
        Ok(match &g.node {
            Guard::Or(list) | Guard::And(list) => {
                let of: Vec<Checked<GuardSpec>> = list.iter().map(|x| self.guard(x)).collect();
                let of = of.into_iter().collect::<Checked<Vec<_>>>()?;
                if matches!(g.node, Guard::Or(_)) {
                    GuardSpec::Any { of }
                } else {
                    GuardSpec::All { of }
                }
            }
            Guard::Force { axis, cmp: c, value } => GuardSpec::Force {
                axis: axis.map(Axis::index),
                cmp: cmp(*c),
                value: self.quantity(value, Dimension::Force)?,
            },
            Guard::Moment { axis, cmp: c, value } => GuardSpec::Moment {
                axis: axis.map(Axis::index),
                cmp: cmp(*c),
                value: self.quantity(value, Dimension::Moment)?,
            },
            Guard::Distance { cmp: c, value } => GuardSpec::Distance {
                cmp: cmp(*c),
                value: self.non_negative(value, Dimension::Length, "a distance")?,
            },
            Guard::Time { cmp: c, value } => GuardSpec::Time {
                cmp: cmp(*c),
                value: self.non_negative(value, Dimension::Time, "a time")?,
            },
        })
    }

    fn retreat(&mut self, r: &RetreatCmd, span: Span) -> Checked<StepKind> {
        let distance = self.positive_at_most(&r.distance, Dimension::Length, "a retreat distance", super::MAX_RETREAT);
        let speed = r.speed.as_ref().map_or(Ok(DEFAULT_RETREAT_SPEED), |q| {
            self.positive_at_most(q, Dimension::LinearSpeed, "a speed", super::MAX_LINEAR_SPEED)
        });
        let direction = match (&r.along, self.last_approach) {
            (Some((d, f)), _) => {
                let frame = self.frame(f)?;
                let mut axis = Vector3::zeros();
                axis[d.node.axis.index()] = d.node.sign;
                Ok(frame.rotation * axis)
            }
            (None, Some(approach)) => Ok(-approach),
            // The contact before was refused: its diagnostic stands for this one.
            (None, None) => Err(match self.approach_refused {
                Some(proof) => proof,
                None => self.error(
                    Diagnostic::error(
                        Code::E036,
                        span,
                        "`retreat` without a preceding `contact` needs a direction",
                    )
                    .label("which way?")
                    .help("write `retreat 0.05 m along -z in board`"),
                ),
            }),
        };
        let (distance, speed, direction) = (distance?, speed?, direction?);
        if let Some(cur) = self.cursor {
            let mut end = cur.pose;
            end.translation.vector += direction * distance;
            let place = Place {
                span: r.distance.span,
                frame: "world",
                frame_pose: Isometry3::identity(),
            };
            let leg = Leg {
                to: end,
                place,
                name: Box::new(|| "the end of the retreat".to_string()),
                pace: Some(Pace {
                    profile: Profile::new(distance, speed, DEFAULT_LINEAR_ACCEL),
                    from: 0.0,
                }),
            };
            let asked = Asked {
                speed,
                span: r.speed.as_ref().map_or(r.distance.span, |q| q.span),
                straight_move: false,
            };
            self.memo.context = Some(MotionContext::free(AccelKnob::Fixed));
            self.reach_motion(&[leg], Some(asked))?;
            self.free_motion_clear(
                FreeMotion::Line {
                    from: cur.pose,
                    to: end,
                },
                r.distance.span,
                "retreat",
            )?;
        }
        Ok(StepKind::Retreat {
            direction: direction.map(clean).into(),
            distance,
            speed,
        })
    }
}
