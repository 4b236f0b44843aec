//! Hybrid force/position commands (`wipe`, `follow edge`): their clauses, the switching
//! matrices of eq. (7), gains and supervision limits, and the path, whose geometry is in
//! [`crate::plan::path`].

// Axis-indexed loops mirror the switching matrices (S_f, S_m per axis i).
#![allow(clippy::needless_range_loop)]

use super::mesh::OnFace;
use super::path_source::{point_name, PathSource};
use super::reach::{Asked, Leg, Place};
use super::walk::Pace;
use super::{rpy_rotation, Checker};
use crate::diag::{Checked, Code, Diagnostic, Reported, Span};
use crate::plan::profile::Profile;
use crate::plan::step::*;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const AXES: [char; 3] = ['x', 'y', 'z'];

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
        if let (Ok(p), None, true) = (&path, &face, selected[0] && selected[1]) {
            self.surface_within_tilt((&h.frame.node, &frame), p, rot, &limits, (h.frame.span, kind.command()))?;
        }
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
        let arrival = arrival.and_then(|()| {
            let plane = frame.rotation * first_turn.unwrap_or_else(UnitQuaternion::identity);
            self.arrival_tilt(&frame, plane, &limits, (h.frame.span, kind.command()))
        });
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
            self.warn_if_it_leaves_the_part((frame_name, frame), &path, clause, force_sel, rot);
        }
        // Edge passes only, which E119 does not walk: never told twice.
        self.warn_if_the_body_meets_the_part((frame_name, frame), &path, clause, rot);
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

/// `a` or `an` before `word`.
pub(super) fn a_or_an(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}
