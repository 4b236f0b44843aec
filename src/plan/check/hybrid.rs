//! Hybrid force/position commands (`wipe`, `follow edge`): their clauses, the switching
//! matrices of eq. (7), gains and supervision limits, and the path, whose geometry is in
//! [`crate::plan::path`].

// Axis-indexed loops mirror the switching matrices (S_f, S_m per axis i).
#![allow(clippy::needless_range_loop)]

use super::mesh::OnFace;
use super::path_source::{point_name, PathSource};
use super::reach::{Asked, Leg, Place};
use super::walk::Pace;
use super::{rpy_rotation, suggest, Checker};
use crate::diag::{Checked, Code, Diagnostic, Reported, Span};
use crate::plan::profile::Profile;
use crate::plan::step::*;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const AXES: [char; 3] = ['x', 'y', 'z'];
/// Largest accepted force-loop integral gain, Hz (s⁻¹).
const MAX_FORCE_INTEGRAL: f64 = 1000.0;

/// A `wipe`/`follow edge` block's clauses, each at most once.
#[derive(Default)]
struct HybridClauses<'a> {
    force: Option<Spanned<&'a [AxisValue]>>,
    moment: Option<Spanned<&'a [AxisValue]>>,
    /// `path` in a wipe, `edge` in a follow edge.
    path: Option<Spanned<PathSource<'a>>>,
    orientation: Option<Spanned<&'a Vector>>,
    speed: Option<Spanned<&'a Quantity>>,
    accel: Option<Spanned<&'a Quantity>>,
    policy: Option<Spanned<&'a Name>>,
    gains: Option<Spanned<&'a [GainItem]>>,
    limit: Option<Spanned<&'a [LimitItem]>>,
    ramp: Option<Spanned<&'a Quantity>>,
    settle: Option<Spanned<&'a Quantity>>,
    on_contact_lost: Option<Spanned<ContactLost>>,
    /// Proof that a clause of the other command was given (`edge` in a wipe, …).
    misplaced: Option<Reported>,
}

/// The axes a `force` or `moment` clause controls.
#[derive(Clone, Copy, Default)]
struct AxisTargets {
    /// Per axis x, y, z: the target in SI and the text `z 10 N` it came from.
    given: [Option<(f64, Span)>; 3],
    /// Proof that an axis value was unusable or an axis was given twice.
    refused: Option<Reported>,
}

impl AxisTargets {
    fn selected(&self) -> [bool; 3] {
        self.given.map(|g| g.is_some())
    }
    fn values(&self) -> [f64; 3] {
        self.given.map(|g| g.map_or(0.0, |(v, _)| v))
    }
    fn checked(&self) -> Checked<()> {
        self.refused.map_or(Ok(()), Err)
    }
}

/// A `gains { … }` list's entries, each at most once.
#[derive(Default)]
struct GainClauses<'a> {
    stiffness: Option<Spanned<&'a GainItem>>,
    damping: Option<Spanned<&'a GainItem>>,
    inertia: Option<Spanned<&'a GainItem>>,
    force_integral: Option<Spanned<&'a GainItem>>,
    force_damping: Option<Spanned<&'a GainItem>>,
    force_loop: Option<Spanned<&'a GainItem>>,
    /// Proof that an unknown gain was named.
    unknown: Option<Reported>,
}

impl Checker<'_> {
    fn hybrid_clauses<'c>(&mut self, h: &'c HybridCmd, kind: HybridKind) -> HybridClauses<'c> {
        let mut c = HybridClauses::default();
        for cl in &h.clauses {
            let span = cl.span;
            match &cl.node {
                HybridClause::Force(list) => self.once(&mut c.force, "force", list.as_slice(), span),
                HybridClause::Moment(list) => self.once(&mut c.moment, "moment", list.as_slice(), span),
                HybridClause::Path(p) if kind == HybridKind::Wipe => {
                    self.once(&mut c.path, "path", PathSource::Path(p), span)
                }
                HybridClause::Edge(points) if kind == HybridKind::FollowEdge => {
                    self.once(&mut c.path, "edge", PathSource::Edge(points), span)
                }
                HybridClause::For(q) if kind == HybridKind::Hold => {
                    self.once(&mut c.path, "for", PathSource::Hold(q), span)
                }
                HybridClause::For(_) => c.misplaced = Some(self.misplaced(span, "`for` belongs to `hold`", kind)),
                HybridClause::Path(_) | HybridClause::Edge(_) | HybridClause::Speed(_) | HybridClause::Accel(_)
                    if kind == HybridKind::Hold =>
                {
                    c.misplaced =
                        Some(self.misplaced(span, "`hold` stays where it is: it takes no path, speed or accel", kind))
                }
                HybridClause::Path(_) => {
                    c.misplaced = Some(
                        self.error(
                            Diagnostic::error(Code::E043, span, "`follow edge` follows an `edge`, not a `path`")
                                .label("not allowed in `follow edge`")
                                .help("give the edge: `edge from (…) m to (…) m` or `edge through (…) m, (…) m`"),
                        ),
                    )
                }
                HybridClause::Edge(_) => {
                    c.misplaced = Some(
                        self.error(
                            Diagnostic::error(
                                Code::E043,
                                span,
                                "`wipe` takes a `path`; `edge` belongs to `follow edge`",
                            )
                            .label("not allowed in `wipe`")
                            .help("write `follow edge in FRAME { edge … }` to follow an edge"),
                        ),
                    )
                }
                HybridClause::Orientation(v) => self.once(&mut c.orientation, "orientation", v, span),
                HybridClause::Speed(q) => self.once(&mut c.speed, "speed", q, span),
                HybridClause::Accel(q) => self.once(&mut c.accel, "accel", q, span),
                HybridClause::Policy(p) => self.once(&mut c.policy, "policy", p, span),
                HybridClause::Gains(items) => self.once(&mut c.gains, "gains", items.as_slice(), span),
                HybridClause::Limit(items) => self.once(&mut c.limit, "limit", items.as_slice(), span),
                HybridClause::Ramp(q) => self.once(&mut c.ramp, "ramp", q, span),
                HybridClause::Settle(q) => self.once(&mut c.settle, "settle", q, span),
                HybridClause::OnContactLost(a) => self.once(&mut c.on_contact_lost, "on contact_lost", *a, span),
                HybridClause::Lead { .. } | HybridClause::Trim(_) => {
                    c.misplaced = Some(
                        self.error(
                            Diagnostic::error(
                                Code::E097,
                                span,
                                "`lead` and `trim` belong to a direct edge path, `follow edge PART.edge(…)`",
                            )
                            .label(format!("not allowed in `{}`", kind.command()))
                            .help(if kind == HybridKind::FollowEdge {
                                "in a frame of your own, the lead-in is the `move` and `contact` before, the lead-out the `retreat` after; or follow the mesh edge directly: `follow edge PART.edge(N) { … }`"
                            } else {
                                "write the stand-off as a `move` before and a `retreat` after"
                            }),
                        ),
                    )
                }
            }
        }
        c
    }

    /// E043 for a clause the command does not take.
    fn misplaced(&mut self, span: Span, message: &str, kind: HybridKind) -> Reported {
        let help = match kind {
            HybridKind::Hold => "to move while pressing, write `wipe in FRAME { … path … }`",
            _ => "to press without moving, write `hold in FRAME { force z 10 N; for 2 s }`",
        };
        self.error(
            Diagnostic::error(Code::E043, span, message)
                .label(format!("not allowed in `{}`", kind.command()))
                .help(help),
        )
    }

    pub(super) fn hybrid(&mut self, h: &HybridCmd, kind: HybridKind, span: Span) -> Checked<HybridStep> {
        let frame = self.step_frame(h);
        let c = self.hybrid_clauses(h, kind);
        let force = c
            .force
            .as_ref()
            .map_or_else(AxisTargets::default, |f| self.axis_targets(f.node, Dimension::Force));
        let moment = c
            .moment
            .as_ref()
            .map_or_else(AxisTargets::default, |m| self.axis_targets(m.node, Dimension::Moment));
        let orientation = c
            .orientation
            .as_ref()
            .map(|v| {
                self.vec3(v.node, Dimension::Angle, "an orientation")
                    .map(|o| (o, v.node.span))
            })
            .transpose();
        let speed = c
            .speed
            .as_ref()
            .map(|q| self.positive_at_most(q.node, Dimension::LinearSpeed, "a speed", super::MAX_LINEAR_SPEED));
        let accel = c.accel.as_ref().map_or(Ok(DEFAULT_PATH_ACCEL), |q| {
            self.positive_at_most(
                q.node,
                Dimension::LinearAccel,
                "an acceleration",
                super::MAX_LINEAR_ACCEL,
            )
        });
        let policy = c.policy.as_ref().map_or(Ok(self.policy), |p| self.policy_name(p.node));
        let gains = match &c.gains {
            Some(g) => self.gains_override(g.node).map(|o| o.apply(&self.gains)),
            None => Ok(self.gains),
        };
        let limits = c.limit.as_ref().map_or(Ok(Limits::default()), |l| self.limits(l.node));
        let ramp = c.ramp.as_ref().map_or(Ok(DEFAULT_RAMP), |q| {
            self.non_negative(q.node, Dimension::Time, "a ramp time")
        });
        let settle = c.settle.as_ref().map_or(Ok(DEFAULT_SETTLE), |q| {
            self.non_negative(q.node, Dimension::Time, "a settle time")
        });
        // `retry N` re-approaches and resumes the path (runtime/recovery.rs); each attempt
        // takes seconds, so N is bounded (docs/errors.md, E062).
        let on_contact_lost = match c.on_contact_lost.as_ref() {
            None => Ok(OnContactLost::Abort),
            Some(a) => match a.node {
                ContactLost::Abort => Ok(OnContactLost::Abort),
                ContactLost::Skip => Ok(OnContactLost::Skip),
                ContactLost::Retry(n) if (1..=MAX_RETRIES).contains(&n) => Ok(OnContactLost::Retry { times: n }),
                ContactLost::Retry(n) => Err(self.error(
                    Diagnostic::error(Code::E062, a.span, format!("`retry {n}`: the number of re-approaches is out of range"))
                        .label(format!("expected 1 to {MAX_RETRIES} re-approaches"))
                        .help(format!(
                            "write `retry 1` to `retry {MAX_RETRIES}`; `on contact_lost abort` stops at the first loss, `skip` ends the step"
                        )),
                )),
            },
        };
        let (force_clause, path_clause, speed) = self.hybrid_required(h, kind, &c, speed, span);
        let free_rotations = self.moments_free_of_orientation(orientation.as_ref().ok().copied().flatten(), &moment);

        let (frame, face) = frame?;
        let (speed, accel, policy, gains, ramp, settle) = (speed?, accel?, policy?, gains?, ramp?, settle?);
        // `tactus run --speed V` runs every path at V: check it at V.
        let speed = match (self.overrides.speed, kind) {
            (Some(v), HybridKind::Wipe | HybridKind::FollowEdge) => v,
            _ => speed,
        };
        let on_contact_lost = on_contact_lost?;
        let (path_clause, force_span, orientation, limits) = (path_clause?, force_clause?, orientation?, limits?);
        force.checked()?;
        moment.checked()?;
        free_rotations?;
        c.misplaced.map_or(Ok(()), Err)?;
        let targets = super::supervision::Targets {
            force: c.force.as_ref().map(|f| (force.values(), f.span)),
            moment: c.moment.as_ref().map(|m| (moment.values(), m.span)),
            command: kind.command(),
            sliding: kind != HybridKind::Hold,
            warn: true,
        };
        // The step starts pressing with what the last pressing command left (its ramp starts there).
        let arriving = self.left_pressing.take();
        self.left_pressing = c.force.as_ref().map(|f| {
            let n = Vector3::from(force.values()).norm();
            (n, n, f.span)
        });
        if let Some(arriving) = arriving {
            self.arriving_within_limit(
                arriving,
                c.limit.as_ref().map(|l| l.node),
                &limits,
                (h.frame.span, kind.command()),
            )?;
        }
        let arriving_moment = self.left_moment.take();
        self.left_moment = c
            .moment
            .as_ref()
            .map(|m| (Vector3::from(moment.values()).norm(), m.span));
        if let Some(arriving) = arriving_moment {
            let at = (h.frame.span, kind.command());
            self.arriving_moment_within_limit(arriving, c.limit.as_ref().map(|l| l.node), &limits, at)?;
        }
        self.within_limits(&targets, c.limit.as_ref().map(|l| l.node), &limits)?;
        self.deviation_within_tilt(&frame, &limits, (h.frame.span, kind.command()))?;

        let rot = rpy_rotation(&orientation.map_or([0.0; 3], |(o, _)| o));
        if let Some(m) = &c.moment {
            if kind == HybridKind::FollowEdge {
                self.moment_on_an_edge(moment.given)?;
            }
            self.moment_within_support(force.values(), (moment.values(), m.span), rot, kind.command())?;
        }
        let switching = Switching::from_selected(force.selected(), moment.selected());
        let (at, has_clause) = c.orientation.as_ref().map_or((h.frame.span, false), |o| (o.span, true));
        let speed_span = c.speed.as_ref().map_or(h.frame.span, |q| q.span);
        // The tool arrives where the previous motion left it; on a face the step starts
        // turned to the face's normal at the path's first point.
        let arrived = self.cursor;
        // A moment loop about both axes across the pressing one turns the tool onto the
        // real surface: on a part declared tilted, the arm follows the real part.
        let selected = moment.selected();
        let real = (selected[0] && selected[1])
            .then(|| self.part_moved(&frame))
            .flatten()
            .filter(|(_, moved)| moved.rotation.angle() > 0.0);
        let path = self.hybrid_path(
            (&h.frame.node, &frame, face.as_ref()),
            &path_clause,
            (&force, force_span),
            rot,
            (speed, accel, speed_span),
            real,
        );
        let first_turn = match (&path, &face) {
            (Ok(p), _) => crate::plan::surface::turns(p).first().copied(),
            (Err(_), None) => None,
            // Where a face path starts is unknown: its refusal is the diagnostic.
            (Err(e), Some(_)) => return Err(*e),
        };
        let walked = std::mem::replace(&mut self.cursor, arrived);
        let arrival = self.arrival_turn(
            &frame,
            frame.rotation * first_turn.unwrap_or_else(UnitQuaternion::identity) * rot,
            &switching,
            (at, has_clause, kind.command()),
        );
        self.cursor = walked;
        let path = path?;
        arrival?;
        Ok(HybridStep {
            kind,
            frame: h.frame.node.clone(),
            frame_pose: to_pose(&frame),
            switching,
            force_ref: force.values(),
            moment_ref: moment.values(),
            orientation: to_pose(&Isometry3::from_parts(Translation3::identity(), rot)).quaternion,
            path,
            speed,
            speed_unit: c
                .speed
                .as_ref()
                .and_then(|q| q.node.unit.as_ref()?.def)
                .and_then(|u| SpeedUnit::from_si_factor(u.to_si))
                .unwrap_or_default(),
            accel,
            policy,
            gains,
            friction: self.friction,
            limits,
            ramp,
            settle,
            on_contact_lost,
        })
    }

    /// The path in the step's frame, within reach at every waypoint in the nominal
    /// orientation `rot`. Moves the cursor to its end; the pressing direction becomes the
    /// approach a later `retreat` backs away from.
    ///
    /// `real`: the part the step presses on and how its declared deviation moves it, when
    /// the step's moment loop turns the tool onto the real surface. The arm then follows the
    /// real part, not the nominal path, and the path is walked there too, from where the
    /// tool arrived (a tester's tray declared tilted 2° took the wrist through its
    /// singularity, q₅ from 3.0° to −0.1°, after a clean check). The cursor stays at the
    /// nominal path's end, what later commands are checked from; what that walk refuses
    /// names the deviation.
    fn hybrid_path(
        &mut self,
        (frame_name, frame, face): (&str, &Isometry3<f64>, Option<&OnFace>),
        clause: &Spanned<PathSource>,
        (force, force_span): (&AxisTargets, Span),
        rot: UnitQuaternion<f64>,
        (speed, accel, speed_span): (f64, f64, Span),
        real: Option<(usize, Isometry3<f64>)>,
    ) -> Checked<PathPlan> {
        let force_sel = force.selected();
        let (arrived, context) = (self.cursor, self.memo.context);
        let start = self.cursor.map(|cur| frame.inverse() * cur.pose);
        let mut path = self.path(clause, start.map(|s| s.translation.vector), force_sel, force_span)?;
        if let Some(face) = face {
            path = self.drape(face, path, clause, (force_sel, force_span))?;
        } else {
            self.warn_if_it_leaves_its_face(frame_name, &path, clause, force_sel, rot);
        }
        // On a face the frame turns with its normal along the path (plan/surface.rs).
        let turns = crate::plan::surface::turns(&path);
        let turn = |i: usize| turns.get(i).copied().unwrap_or_else(UnitQuaternion::identity);
        // Timed as the runtime runs it: one profile over the whole polyline, from its first
        // waypoint (the way there is the landing and settling, not timed).
        let length: f64 = path
            .waypoints
            .windows(2)
            .map(|w| (Vector3::from(w[1]) - Vector3::from(w[0])).norm())
            .sum();
        let profile = Profile::new(length, speed, accel);
        let legs_in = |frame: &Isometry3<f64>| {
            let mut from = 0.0;
            let mut legs = Vec::with_capacity(path.waypoints.len());
            for (i, w) in path.waypoints.iter().enumerate() {
                let (span, name) = point_name(clause, i, path.waypoints.len());
                let pace =
                    (i > 0 && !matches!(path.pattern, PathPattern::Hold { .. })).then_some(Pace { profile, from });
                if i > 0 {
                    from += (Vector3::from(*w) - Vector3::from(path.waypoints[i - 1])).norm();
                }
                legs.push(Leg {
                    to: frame * Isometry3::from_parts(Translation3::new(w[0], w[1], w[2]), turn(i) * rot),
                    place: Place {
                        span,
                        frame: frame_name,
                        frame_pose: *frame,
                    },
                    name,
                    pace,
                });
            }
            legs
        };
        let asked = Asked {
            speed,
            span: speed_span,
            straight_move: false,
        };
        self.reach_motion(&legs_in(frame), Some(asked))?;
        if let Some((part, moved)) = real {
            let nominal_end = std::mem::replace(&mut self.cursor, arrived);
            self.memo.context = context;
            let mark = self.diags.len();
            let walked = self.reach_motion(&legs_in(&(moved * frame)), Some(asked));
            let name = self.workpieces[part].name.clone();
            let at = self.deviation_at.get(part).copied().flatten();
            for d in self.diags.since_mut(mark) {
                d.message = format!(
                    "on `{name}` where its declared deviation puts it (the moment loop turns the tool onto it): {}",
                    d.message
                );
                if let Some(at) = at {
                    d.secondary.push(crate::diag::Label {
                        span: at,
                        text: "the declared deviation".into(),
                    });
                }
            }
            self.cursor = nominal_end;
            walked?;
        }
        let force_ref = force.values();
        if let Some(n) = force_sel.iter().position(|s| *s) {
            let mut axis = Vector3::zeros();
            axis[n] = force_ref[n].signum().max(0.0) * 2.0 - 1.0;
            let end = turn(path.waypoints.len().saturating_sub(1));
            self.last_approach = Some(frame.rotation * end * axis);
        }
        Ok(path)
    }

    /// `force`, the path and `speed` are required: E036 at the command's frame for each
    /// one missing. Returns the force clause's span, the path clause and the speed.
    fn hybrid_required<'c>(
        &mut self,
        h: &HybridCmd,
        kind: HybridKind,
        c: &HybridClauses<'c>,
        speed: Option<Checked<f64>>,
        block: Span,
    ) -> (Checked<Span>, Checked<Spanned<PathSource<'c>>>, Checked<f64>) {
        let (cmd, path_key, example) = match kind {
            HybridKind::Wipe => ("wipe", "path", "add e.g. `path line to (0.25, 0, 0) m`"),
            HybridKind::FollowEdge => (
                "follow edge",
                "edge",
                "add e.g. `edge from (0, -0.1, 0) m to (0, 0.1, 0) m`",
            ),
            HybridKind::Hold => ("hold", "for", "add how long to hold, e.g. `for 2 s`"),
        };
        let header = h.frame.span;
        let force = self.required(c.force.as_ref().map(|f| f.span), || {
            Diagnostic::error(Code::E036, header, format!("`{cmd}` needs a `force` clause"))
                .label("no force-controlled axis")
                .help("add the normal force, e.g. `force z 10 N`; for pure motion use `move linear`")
        });
        // In a frame on a mesh's edge, a `follow edge` follows that edge by default.
        let whole_edge = match (kind, self.edge_frames.get(&h.frame.node)) {
            (HybridKind::FollowEdge, Some(&length)) => Some(Spanned::new(PathSource::WholeEdge(length), header)),
            _ => None,
        };
        // A path clause the parser could not read is reported there: not again as missing.
        let malformed = format!("malformed `{path_key}` clause");
        let unread = self.diags.as_slice().iter().any(|d| {
            d.code == Code::E003
                && d.span.start >= block.start
                && d.span.end <= block.end
                && d.message.starts_with(&malformed)
        });
        let proof = if unread { self.diags.reported() } else { None };
        let path = match (c.path.clone().or(whole_edge), proof) {
            (Some(p), _) => Ok(p),
            (None, Some(proof)) => Err(proof),
            (None, None) => Err(self.error(
                Diagnostic::error(
                    Code::E036,
                    header,
                    format!("`{cmd}` needs {} `{path_key}` clause", a_or_an(path_key)),
                )
                .label(format!("no `{path_key}`"))
                .help(example),
            )),
        };
        // A hold does not move: its speed is 0.
        let speed = if kind == HybridKind::Hold { Some(Ok(0.0)) } else { speed };
        let speed = self.required(speed, || {
            Diagnostic::error(Code::E036, header, format!("`{cmd}` needs a `speed`"))
                .label("how fast along the path?")
                .help("add e.g. `speed 0.2 m/s`")
        });
        (force, path, speed.and_then(|speed| speed))
    }

    /// Eq. (5): a moment-controlled rotation takes the current angle, so an orientation
    /// target on the same rotation contradicts it (E031, one per axis).
    fn moments_free_of_orientation(
        &mut self,
        orientation: Option<([f64; 3], Span)>,
        moment: &AxisTargets,
    ) -> Checked<()> {
        let Some((o, ospan)) = orientation else {
            return Ok(());
        };
        let mut checked = Ok(());
        for i in 0..3 {
            let Some((_, ms)) = moment.given[i] else { continue };
            if o[i].abs() > 1e-12 {
                checked = Err(self.error(
                    Diagnostic::error(
                        Code::E031,
                        ospan,
                        format!(
                            "rotation about `{}` is moment-controlled but has an orientation target",
                            AXES[i]
                        ),
                    )
                    .label(format!("{:.2}° about {}", o[i].to_degrees(), AXES[i]))
                    .help("an axis is either orientation- or moment-controlled: drop the angle or the moment")
                    .with_secondary(ms, "moment-controlled here"),
                ));
            }
        }
        checked
    }

    /// `force z 10 N` / `moment x 0.5 Nm, y 0.5 Nm`: per axis its target; an axis named
    /// twice is E035 and the first value counts.
    fn axis_targets(&mut self, list: &[AxisValue], dim: Dimension) -> AxisTargets {
        let mut t = AxisTargets::default();
        let mut named: [Option<Span>; 3] = [None; 3];
        for av in list {
            let i = av.axis.node.index();
            if let Some(first) = named[i] {
                t.refused = Some(
                    self.error(
                        Diagnostic::error(
                            Code::E035,
                            av.axis.span,
                            format!("axis `{}` is given twice", av.axis.node.letter()),
                        )
                        .label("second time")
                        .with_secondary(first, "first here"),
                    ),
                );
                continue;
            }
            named[i] = Some(av.axis.span);
            match self.quantity(&av.value, dim) {
                Ok(v) => t.given[i] = Some((v, av.axis.span.to(av.value.span))),
                Err(proof) => t.refused = Some(proof),
            }
        }
        t
    }
}

// ------------------------------------------------------------ gains and limits
const GAINS: [&str; 6] = [
    "stiffness",
    "damping",
    "inertia",
    "force_integral",
    "force_damping",
    "force_loop",
];
const LIMITS: [&str; 4] = ["force", "moment", "tilt", "deviation"];

impl Checker<'_> {
    fn gain_clauses<'c>(&mut self, items: &'c [GainItem]) -> GainClauses<'c> {
        let mut g = GainClauses::default();
        for item in items {
            let slot = match item.name.node.as_str() {
                "stiffness" => &mut g.stiffness,
                "damping" => &mut g.damping,
                "inertia" => &mut g.inertia,
                "force_integral" => &mut g.force_integral,
                "force_damping" => &mut g.force_damping,
                "force_loop" => &mut g.force_loop,
                other => {
                    let d = Diagnostic::error(Code::E042, item.name.span, format!("unknown gain `{other}`"))
                        .label("not a gain");
                    let d = suggest(d, other, GAINS, format!("gains: {}", GAINS.join(", ")));
                    g.unknown = Some(self.error(d));
                    continue;
                }
            };
            self.once(slot, &item.name.node, item, item.span);
        }
        g
    }

    /// `gains { stiffness …; force_loop … }`: only the named gains change.
    pub(super) fn gains_override(&mut self, items: &[GainItem]) -> Checked<GainsOverride> {
        use Dimension::*;
        let g = self.gain_clauses(items);
        let stiffness = g
            .stiffness
            .map(|i| self.gain6(i.node, LinearStiffness, AngularStiffness));
        let damping = g.damping.map(|i| self.gain6(i.node, LinearDamping, AngularDamping));
        let inertia = g.inertia.map(|i| self.inertia(i.node));
        let force_damping = g
            .force_damping
            .map(|i| self.gain6(i.node, LinearDamping, AngularDamping));
        let force_integral = g.force_integral.map(|i| self.force_integral(i.node));
        let force_loop = g.force_loop.map(|i| self.force_loop(i.node));
        g.unknown.map_or(Ok(()), Err)?;
        Ok(GainsOverride {
            stiffness: stiffness.transpose()?,
            damping: damping.transpose()?,
            inertia: inertia.transpose()?,
            force_integral: force_integral.transpose()?,
            force_damping: force_damping.transpose()?,
            force_loop: force_loop.transpose()?,
        })
    }

    /// `inertia …`: the impedance's `M`, which the motion loop divides by (eq. 10, line 5),
    /// so every component must be positive.
    fn inertia(&mut self, item: &GainItem) -> Checked<[f64; 6]> {
        let m = self.gain6(item, Dimension::Mass, Dimension::Inertia)?;
        if let Some(axis) = m.iter().position(|v| *v <= 0.0) {
            let names = ["x", "y", "z", "rx", "ry", "rz"];
            return Err(self.error(
                Diagnostic::error(
                    Code::E037,
                    item.span,
                    format!("the inertia of axis {} is zero", names[axis]),
                )
                .label("every component must be positive")
                .help("the motion loop divides by the inertia: give each axis a positive mass or inertia"),
            ));
        }
        Ok(m)
    }

    /// A 6-vector gain from `(x, y, z) unit, (rx, ry, rz) unit` or `a unit, b unit`.
    fn gain6(&mut self, item: &GainItem, lin: Dimension, ang: Dimension) -> Checked<[f64; 6]> {
        let [translation, rotation] = item.values.as_slice() else {
            let (n, l, a) = (&item.name.node, unit_of(lin), unit_of(ang));
            return Err(self.error(
                Diagnostic::error(
                    Code::E028,
                    item.span,
                    format!("`{n}` needs a translational and a rotational value"),
                )
                .label("expected two values")
                .help(format!(
                    "write `{n} (3000, 3000, 3000) {l}, (300, 300, 300) {a}` or `{n} 3000 {l}, 300 {a}`"
                )),
            ));
        };
        let t = self.gain3(translation, lin);
        let r = self.gain3(rotation, ang);
        let (t, r) = (t?, r?);
        Ok([t[0], t[1], t[2], r[0], r[1], r[2]])
    }

    /// Three gains of one kind: `(x, y, z) unit`, or one value for all three.
    fn gain3(&mut self, v: &GainValue, dim: Dimension) -> Checked<[f64; 3]> {
        let three = match v {
            GainValue::Vector(vec) => self.vec3(vec, dim, "a gain")?,
            GainValue::Quantity(q) => [self.non_negative(q, dim, "a gain")?; 3],
            GainValue::Word(w) => {
                return Err(self.error(
                    Diagnostic::error(Code::E001, w.span, format!("expected a value, found `{}`", w.node))
                        .label("not a number"),
                ))
            }
        };
        if three.iter().any(|x| *x < 0.0) {
            return Err(self
                .error(Diagnostic::error(Code::E037, v.span(), "gains must not be negative").label("negative gain")));
        }
        Ok(three)
    }

    /// `force_integral 2 Hz`: the force loop's integral gain `K_fm`, s⁻¹ (written `Hz`).
    /// A plain number is refused: it would be read per tick or per second, 1000× apart.
    fn force_integral(&mut self, item: &GainItem) -> Checked<f64> {
        match item.values.as_slice() {
            [GainValue::Quantity(q)] if q.unit.is_some() => {
                let v = self.non_negative(q, Dimension::Frequency, "the force integral gain")?;
                if v > MAX_FORCE_INTEGRAL {
                    return Err(self.error(
                        Diagnostic::error(
                            Code::E037,
                            q.span,
                            format!("the force integral gain {v} Hz is out of range"),
                        )
                        .label(format!("expected 0 to {MAX_FORCE_INTEGRAL} Hz"))
                        .help("a few Hz is typical: the integral then corrects a force error within a second"),
                    ));
                }
                Ok(v)
            }
            [GainValue::Quantity(q)] => Err(self.error(
                Diagnostic::error(
                    Code::E028,
                    q.span,
                    "`force_integral` is a rate per second and needs its unit",
                )
                .label("no unit")
                .help(format!(
                    "write `force_integral {} Hz` (s⁻¹); a per-tick gain k at 1 kHz is 1000·k Hz",
                    q.value * 1000.0
                )),
            )),
            _ => Err(self.error(
                Diagnostic::error(Code::E028, item.span, "`force_integral` takes one value in Hz")
                    .label("expected one value")
                    .help("write `force_integral 2 Hz`"),
            )),
        }
    }

    fn force_loop(&mut self, item: &GainItem) -> Checked<ForceLoop> {
        match item.values.as_slice() {
            [GainValue::Word(w)] if w.node == "damped" => Ok(ForceLoop::Damped),
            [GainValue::Word(w)] if w.node == "literal" => Ok(ForceLoop::Literal),
            _ => Err(self.error(
                Diagnostic::error(Code::E042, item.span, "`force_loop` is `damped` or `literal`")
                    .label("expected `damped` or `literal`")
                    .help(
                        "`literal` is the patent's integral-only loop; `damped` adds velocity damping on the force axes",
                    ),
            )),
        }
    }

    /// `limit force 40 N, tilt 5 deg`: supervision limits over the defaults.
    pub(super) fn limits(&mut self, items: &[LimitItem]) -> Checked<Limits> {
        let mut limits = Limits::default();
        let mut checked = Ok(());
        // Each quantity is limited once: two values for one limit contradict each other
        // (which would the run stop at?).
        let mut seen: Vec<(&str, Span)> = Vec::new();
        for l in items {
            if let Some((_, first)) = seen.iter().find(|(n, _)| *n == l.name.node.as_str()) {
                let name = &l.name.node;
                let d = Diagnostic::error(
                    Code::E051,
                    l.name.span.to(l.value.span),
                    format!("`{name}` is limited twice in one `limit` clause"),
                )
                .label(format!("`{}` here", self.source.slice(l.name.span.to(l.value.span))))
                .with_secondary(*first, format!("and `{}` here", self.source.slice(*first)))
                .help(format!("give one `{name}` limit: the run stops at one value"));
                checked = Err(self.error(d));
                continue;
            }
            seen.push((l.name.node.as_str(), l.name.span.to(l.value.span)));
            let (field, dim): (fn(&mut Limits) -> &mut f64, Dimension) = match l.name.node.as_str() {
                "force" => (|l| &mut l.force, Dimension::Force),
                "moment" => (|l| &mut l.moment, Dimension::Moment),
                "tilt" => (|l| &mut l.tilt, Dimension::Angle),
                "deviation" => (|l| &mut l.deviation, Dimension::Length),
                other => {
                    let d = Diagnostic::error(Code::E042, l.name.span, format!("unknown limit `{other}`"))
                        .label("not a supervised quantity");
                    let d = suggest(d, other, LIMITS, format!("limits: {}", LIMITS.join(", ")));
                    checked = Err(self.error(d));
                    continue;
                }
            };
            match self.positive(&l.value, dim, "a limit") {
                Ok(v) => {
                    if l.name.node == "force" {
                        self.limit_force_above_always_on(v, l.name.span.to(l.value.span));
                    }
                    *field(&mut limits) = v
                }
                Err(proof) => checked = Err(proof),
            }
        }
        checked.map(|()| limits)
    }
}

/// `a` or `an` before `word`.
fn a_or_an(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

fn unit_of(d: Dimension) -> &'static str {
    match d {
        Dimension::LinearStiffness => "N/m",
        Dimension::AngularStiffness => "Nm/rad",
        Dimension::LinearDamping => "Ns/m",
        Dimension::AngularDamping => "Nms/rad",
        Dimension::Mass => "kg",
        Dimension::Inertia => "kg*m^2",
        _ => "",
    }
}
