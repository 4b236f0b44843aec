//! The direct path on a mesh's feature edge: `follow edge housing.edge(3) { … }`.
//!
//! It is the hand-written deburring sequence, made by the checker instead of the script:
//! a frame on the edge (as `frame F at housing.edge(3)` makes one: x along the edge, z into
//! the part along the bisector of its two faces, turned by `rpy`, the working angle), then
//!
//! 1. `move linear to pose in F (trim, 0, -lead_in)`: the lead-in stand-off on the bisector
//!    over the feed's start;
//! 2. `contact in F { approach +z …; until force z >= ⅔ of the force … }`: onto the edge;
//! 3. `follow edge in F { …; edge from (trim, 0, 0) to (length - trim, 0, 0) }`: the feed;
//! 4. `retreat lead_out`: back along the bisector (the opposite of the pressing direction).
//!
//! Each is checked by the same code as when written out (reach, joint ranges, speeds and
//! torques E047–E054, E075 turning in contact, E076 free-motion clearance), and the plan
//! holds the same four steps, so the checker and the runtime are shared with the
//! hand-written form and nothing is checked or run differently.
//!
//! A corner is where the extracted edges end (the chain turns by more than 60°,
//! [`crate::geometry::edges::CORNER_DEG`]), so each numbered straight edge is one feed at
//! one speed. A chain with milder turns (a fillet's rim, a tessellated curve) is one
//! numbered edge, and is refused (E101): the tool keeps one orientation while it presses,
//! since a hybrid step does not turn the tool in contact (E075), and turning it at the
//! bend would leave the bisector on one side or the other of the bend.

use super::mesh::MAX_STRAIGHTNESS;
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::geometry::edges::straightness;
use crate::number::Num;
use crate::plan::step::Step;
use crate::syntax::ast::*;
use crate::syntax::units::{self, Dimension};
use nalgebra::Vector3;

/// How far a direct edge path's `rpy` may turn its feed (x) off the edge sideways, rad: a
/// working angle about the edge leaves x on it, a travel angle of 5° turns it 0.44°.
const MAX_FEED_TURN: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Stand-off of the lead-in and lead-out along the edge's bisector when the script gives
/// none, m: what the hand-written deburring programs used, clear of a square edge's faces
/// (at 45° they recede from the tool's face) and of a part's ±5 mm deviation.
pub const DEFAULT_LEAD: f64 = 0.03;
/// A length in mm as the script wrote it (no `-5.000000000000001` from the unit's factor).
fn mm(v: f64) -> Num {
    Num::significant(v * 1e3, 7)
}

/// How far beside the edge (y in its frame) an `edge from … to …` point may lie, m (E114):
/// the tool presses along the bisector, so a point off the edge line presses beside it.
pub const MAX_EDGE_OFFSET: f64 = 0.001;

/// Shortest and longest lead (E100), m: below 2 mm a part's deviation puts the tool in
/// contact before the approach; beyond 200 mm the stand-off is no longer "at the edge".
pub const MIN_LEAD: f64 = 0.002;
pub const MAX_LEAD: f64 = 0.2;
/// How far in from each end of the edge the feed starts and stops by default, m. At the
/// very end the tool's face overhangs the part's end face and the contact sits on the end
/// corner alone: on the housing's chamfer edge (programs/deburr_housing.tact, edge 5) the
/// whole edge gives an RMS force error of 0.203 N with a 2.49 N peak at the ends, 5 mm in
/// from each end 0.065 N and 0.56 N (tests/it/edge_path.rs measures it).
pub const DEFAULT_TRIM: f64 = 0.005;
/// The shortest feed a trimmed edge must leave (E099), m.
pub const MIN_FEED: f64 = 0.002;
/// Speed of the lead-in move, m/s, and of the approach onto the edge.
const LEAD_SPEED: f64 = 0.1;
const APPROACH_SPEED: f64 = 0.01;
/// The contact's guard fires at this share of the feed's force, and its timeout is the
/// lead-in at the approach speed plus this margin, s (a part lower than declared).
const GUARD_SHARE: (f64, f64) = (2.0, 3.0);
const TIMEOUT_MARGIN: f64 = 2.0;

/// The lead and trim clauses of a direct edge path, each at most once.
#[derive(Default)]
struct EdgePathClauses<'a> {
    lead_in: Option<Spanned<&'a Quantity>>,
    lead_out: Option<Spanned<&'a Quantity>>,
    trim: Option<Spanned<&'a Quantity>>,
    edge: Option<Spanned<&'a [Vector]>>,
    force_z: Option<(f64, Span)>,
    /// The `force` clause's span, when it names no z.
    force: Option<Span>,
    /// A force along x (the feed), where it is written.
    force_x: Option<Span>,
}

impl Checker<'_> {
    /// `follow edge PART.edge(…) { … }`: the steps of its lead-in, contact, feed and
    /// lead-out (see the module's documentation); none when it is refused.
    pub(super) fn edge_path(
        &mut self,
        item: &Item,
        h: &HybridCmd,
        feature: &Spanned<FeatureRef>,
        top: bool,
    ) -> Vec<Step> {
        let Ok(items) = self.edge_path_items(item, h, feature) else {
            return Vec::new();
        };
        // Its lead-in's and approach's speeds are built in, and so is the tool's turn: the
        // fixes reach.rs offers say so (`Checker::direct_edge`).
        let outer = self.direct_edge.replace(h.frame.span);
        let steps = self.commands(&items, top);
        self.direct_edge = outer;
        steps
    }

    /// The four commands a direct edge path stands for, as the script would write them.
    fn edge_path_items(&mut self, item: &Item, h: &HybridCmd, feature: &Spanned<FeatureRef>) -> Checked<Vec<Item>> {
        self.require_arm(item.span)?;
        let mut c = EdgePathClauses::default();
        let mut rest = Vec::with_capacity(h.clauses.len() + 1);
        for cl in &h.clauses {
            let span = cl.span;
            match &cl.node {
                HybridClause::Lead {
                    end: LeadEnd::In,
                    distance,
                } => self.once(&mut c.lead_in, "lead in", distance, span),
                HybridClause::Lead {
                    end: LeadEnd::Out,
                    distance,
                } => self.once(&mut c.lead_out, "lead out", distance, span),
                HybridClause::Trim(q) => self.once(&mut c.trim, "trim", q, span),
                other => {
                    if let HybridClause::Edge(points) = other {
                        c.edge.get_or_insert(Spanned::new(points.as_slice(), span));
                    }
                    if let HybridClause::Force(list) = other {
                        c.force = Some(
                            list.first()
                                .map_or(span, |a| Span::new(a.axis.span.start, a.value.span.end)),
                        );
                        if let Some(z) = list.iter().find(|a| a.axis.node == Axis::Z) {
                            c.force_z = Some((z.value.value, z.value.span));
                        }
                        if let Some(x) = list.iter().find(|a| a.axis.node == Axis::X && a.value.value != 0.0) {
                            c.force_x = Some(Span::new(x.axis.span.start, x.value.span.end));
                        }
                    }
                    rest.push(cl.clone());
                }
            }
        }
        if let (Some(x), Some(_)) = (c.force_x, c.force_z) {
            // The feed runs along the edge frame's x, which the script never wrote as a path:
            // E030's usual advice (set the path's x component) would name nothing in it.
            // (Without a `force z`, E103 says what the direct path needs first.)
            return Err(self.error(
                Diagnostic::error(Code::E030, x, "axis `x` is force-controlled, but a direct edge path feeds along it")
                    .label("force along the feed")
                    .with_secondary(feature.span, "this edge's frame: x runs along the edge")
                    .help("drop `force x`: the direct path feeds along x and presses with `force z`, along the bisector into the edge"),
            ));
        }
        let lead_in = self.lead(c.lead_in.as_ref());
        let lead_out = self.lead(c.lead_out.as_ref());
        let length = self.edge_path_frame(h, feature);
        let force = self.edge_force(h, &c);
        let (lead_in, lead_out, length, force) = (lead_in?, lead_out?, length?, force?);
        let limit = h.clauses.iter().find_map(|cl| match &cl.node {
            HybridClause::Limit(items) => Some(items.as_slice()),
            _ => None,
        });
        self.edge_feed_within_limit(force, limit)?;
        let header = h.frame.span;
        let m = |v: f64, span: Span| Quantity {
            value: v,
            unit: Some(unit("m", span)),
            span,
        };
        // Where the feed starts: the trimmed edge, or the `edge` clause's first point.
        let start_x = match (&c.edge, &c.trim) {
            (Some(e), Some(t)) => {
                return Err(self.error(
                    Diagnostic::error(Code::E102, t.span, "`trim` and `edge` both say where the feed runs")
                        .label("`trim` shortens the whole edge")
                        .with_secondary(e.span, "this `edge` gives the feed's own points")
                        .help("keep one: `trim 5 mm` for the whole edge less 5 mm at each end, or `edge from (…) to (…)` in the edge's frame"),
                ))
            }
            (Some(e), None) => {
                let mut first = None;
                for v in e.node {
                    let p = self.vec3(v, Dimension::Length, "an edge point")?;
                    self.on_the_edge(p, v.span, length, feature)?;
                    first.get_or_insert(p[0]);
                }
                first.unwrap_or(0.0)
            }
            (None, _) => {
                let trim = self.trim(c.trim.as_ref(), length, feature)?;
                let at = c.trim.as_ref().map_or(header, |t| t.span);
                rest.push(Spanned::new(
                    HybridClause::Edge(vec![
                        vector([trim, 0.0, 0.0], at),
                        vector([length - trim, 0.0, 0.0], at),
                    ]),
                    at,
                ));
                trim
            }
        };
        let frame = h.frame.clone();
        let in_at = c.lead_in.as_ref().map_or(header, |q| q.span);
        let out_at = c.lead_out.as_ref().map_or(header, |q| q.span);
        let cmd = |kind: ItemKind| Item { kind, span: item.span };
        let speed = |v: f64, span: Span| Quantity {
            value: v,
            unit: Some(unit("m/s", span)),
            span,
        };
        let guard = Guard::Force {
            axis: Some(Axis::Z),
            cmp: Cmp::Ge,
            value: Quantity {
                value: force.0 * GUARD_SHARE.0 / GUARD_SHARE.1,
                unit: Some(unit("N", force.1)),
                span: force.1,
            },
        };
        let within = Quantity {
            value: lead_in / APPROACH_SPEED + TIMEOUT_MARGIN,
            unit: Some(unit("s", in_at)),
            span: in_at,
        };
        Ok(vec![
            cmd(ItemKind::Move(MoveCmd {
                linear: true,
                target: Spanned::new(
                    Target::Pose {
                        frame: frame.clone(),
                        position: vector([start_x, 0.0, -lead_in], in_at),
                        rpy: None,
                    },
                    in_at,
                ),
                speed: Some(speed(LEAD_SPEED, in_at)),
                accel: None,
            })),
            cmd(ItemKind::Contact(ContactCmd {
                frame: frame.clone(),
                clauses: vec![
                    Spanned::new(
                        ContactClause::Approach {
                            direction: Spanned::new(
                                Direction {
                                    axis: Axis::Z,
                                    sign: 1.0,
                                },
                                in_at,
                            ),
                            speed: Some(speed(APPROACH_SPEED, in_at)),
                        },
                        in_at,
                    ),
                    Spanned::new(
                        ContactClause::Until {
                            guard: Spanned::new(guard, force.1),
                            within: Some(within),
                        },
                        in_at,
                    ),
                ],
            })),
            cmd(ItemKind::FollowEdge(HybridCmd {
                frame,
                on: None,
                turn: None,
                clauses: rest,
            })),
            cmd(ItemKind::Retreat(RetreatCmd {
                distance: m(lead_out, out_at),
                speed: None,
                along: None,
            })),
        ])
    }

    /// E114 for an `edge from (…) to (…)` point off the edge: in the edge's frame x runs
    /// along it from 0 to its `length` and y across it, so a point past an end or beside
    /// the edge sends the feed off the part (the run would stop on contact loss).
    fn on_the_edge(&mut self, p: [f64; 3], span: Span, length: f64, feature: &Spanned<FeatureRef>) -> Checked<()> {
        const ALONG: f64 = 1e-6;
        let past = p[0] < -ALONG || p[0] > length + ALONG;
        let beside = p[1].abs() > MAX_EDGE_OFFSET;
        if !past && !beside {
            return Ok(());
        }
        let what = if p[0] < -ALONG {
            format!("x = {} mm is before the edge's start", mm(p[0]))
        } else if past {
            format!("x = {} mm is past the edge's end", mm(p[0]))
        } else {
            format!("y = {} mm is beside the edge", mm(p[1]))
        };
        Err(self.error(
            Diagnostic::error(Code::E114, span, format!("this edge point is off the edge: {what}"))
                .label(format!(
                    "expected x from 0 to {:.1} mm along the edge and |y| ≤ {} mm",
                    Num(length * 1e3),
                    Num(MAX_EDGE_OFFSET * 1e3)
                ))
                .with_secondary(feature.span, format!("this edge is {:.1} mm long", Num(length * 1e3)))
                .help("in the edge's frame x runs along the edge from its start and y across it: keep the points on it, or use `trim` to shorten it at both ends"),
        ))
    }

    /// A `lead in`/`lead out` distance, [`DEFAULT_LEAD`] when not given (E100 out of range).
    fn lead(&mut self, q: Option<&Spanned<&Quantity>>) -> Checked<f64> {
        let Some(q) = q else {
            return Ok(DEFAULT_LEAD);
        };
        let v = self.quantity(q.node, Dimension::Length)?;
        if (MIN_LEAD..=MAX_LEAD).contains(&v) {
            return Ok(v);
        }
        Err(self.error(
            Diagnostic::error(
                Code::E100,
                q.node.span,
                format!("a lead of {:.1} mm is out of range", v * 1e3),
            )
            .label(format!(
                "expected {:.0} to {:.0} mm",
                MIN_LEAD * 1e3,
                MAX_LEAD * 1e3
            ))
            .help("the lead is the stand-off along the edge's bisector before the contact (`lead in`) and after the feed (`lead out`); the default is 30 mm"),
        ))
    }

    /// The trim at each end, [`DEFAULT_TRIM`] when not given; E099 when it leaves less
    /// than [`MIN_FEED`] of the edge.
    fn trim(&mut self, q: Option<&Spanned<&Quantity>>, length: f64, f: &Spanned<FeatureRef>) -> Checked<f64> {
        let trim = match q {
            Some(q) => self.non_negative(q.node, Dimension::Length, "trim")?,
            None => DEFAULT_TRIM,
        };
        if length - 2.0 * trim >= MIN_FEED {
            return Ok(trim);
        }
        let at = q.map_or(f.span, |q| q.node.span);
        let given = if q.is_some() { "" } else { " (the default)" };
        Err(self.error(
            Diagnostic::error(
                Code::E099,
                at,
                format!(
                    "the edge is {:.1} mm long: trimmed by {:.1} mm at each end{given}, less than {:.0} mm is left to follow",
                    length * 1e3,
                    trim * 1e3,
                    MIN_FEED * 1e3
                ),
            )
            .label("nothing left of the edge")
            .help(format!(
                "write a smaller `trim` (at most {:.1} mm here), or pick a longer edge",
                ((length - MIN_FEED) / 2.0).max(0.0) * 1e3
            )),
        ))
    }

    /// The direct path presses along the edge frame's z (the bisector): `force z` must be
    /// given and press into the part (E103). Its value and span.
    fn edge_force(&mut self, h: &HybridCmd, c: &EdgePathClauses) -> Checked<(f64, Span)> {
        match c.force_z {
            Some((v, span)) if v > 0.0 => Ok((v, span)),
            // Unusable (NaN, no unit) or missing with no force at all: the feed's own check
            // reports it; the guard only needs some value.
            Some((v, span)) if v.is_nan() => Ok((1.0, span)),
            None if c.force.is_none() => Ok((1.0, h.frame.span)),
            other => Err(self.error(
                Diagnostic::error(
                    Code::E103,
                    other.map_or(c.force.unwrap_or(h.frame.span), |(_, s)| s),
                    "a direct edge path presses along the edge's bisector: it needs a positive `force z`",
                )
                .label(if other.is_some() {
                    "not into the part"
                } else {
                    "no force on z"
                })
                .help("write e.g. `force z 15 N`: z is the edge frame's bisector, into the part"),
            )),
        }
    }

    /// The frame the direct path runs in, named by the feature's text (as `wipe on` names
    /// its face's), placed as `frame F at PART.edge(…) rpy (…)` would be, and the edge's
    /// length. A curved or closed edge is refused (E101).
    fn edge_path_frame(&mut self, h: &HybridCmd, f: &Spanned<FeatureRef>) -> Checked<f64> {
        if let Some(&length) = self.edge_frames.get(&h.frame.node) {
            return Ok(length);
        }
        if f.node.kind == FeatureKind::Face {
            return Err(self.error(
                Diagnostic::error(Code::E098, f.span, "`follow edge` follows an edge, and this is a face")
                    .label("a face")
                    .help(format!(
                        "pick an edge, `{}.edge(N)` or `{}.edge(near (x, y, z) mm)`; a path on a face is `wipe on {}`",
                        f.node.workpiece.node, f.node.workpiece.node, h.frame.node
                    )),
            ));
        }
        let super::mesh::FeatureRead {
            part,
            shape,
            turn,
            near,
        } = self.feature_pick(f, h.turn.as_ref())?;
        let edges = shape.edges();
        let e = self.pick_edge(f, &shape, edges, near)?;
        if straightness(e) > MAX_STRAIGHTNESS {
            let what = if e.closed { "a closed loop" } else { "not straight" };
            return Err(self.error(
                Diagnostic::error(
                    Code::E101,
                    f.span,
                    format!(
                        "edge {} of `{}` is {what}: a direct edge path follows one straight edge",
                        e.number, f.node.workpiece.node
                    ),
                )
                .label(format!("{:.1} mm long, {} points", e.length * 1e3, e.points.len()))
                .help(format!(
                    "edges are split where they turn by more than {:.0}°, so each straight one is one path; a chain that turns less (a fillet's rim, a curve) is one edge, and the tool cannot turn with it while it presses. Pick a straight edge (`tactus mesh {}` marks them `line`), or follow this one with `edge through (…)` in a frame of your own",
                    crate::geometry::edges::CORNER_DEG,
                    shape.file
                )),
            ));
        }
        // The feed runs along the turned frame's x: a turn that takes x off the edge (a yaw
        // or pitch, not the working angle about it) sends the feed off the part. A tester's
        // `rpy (0, 0, 90) deg`, which E049's help had offered as a turned tool, checked clean
        // and fell off the edge's side.
        // Off the edge sideways, that is: the part of the feed's departure from the edge
        // along the turned z is pressed away by the force loop (a travel angle, `rpy (0, 5,
        // 0) deg`, leaves 0.44°), what is left is position-controlled.
        let (feed, pressing) = (turn.rotation * Vector3::x(), turn.rotation * Vector3::z());
        let away = feed - Vector3::x() * feed.x;
        let sideways = away - pressing * away.dot(&pressing);
        let off = sideways.norm().min(1.0).asin();
        if off > MAX_FEED_TURN {
            let span = h.turn.as_ref().map_or(f.span, |v| v.span);
            return Err(self.error(
                Diagnostic::error(
                    Code::E122,
                    span,
                    format!(
                        "this `rpy` turns the feed {:.1}° off edge {} of `{}`, sideways: a direct edge path feeds along x of the turned frame",
                        off.to_degrees(),
                        e.number,
                        f.node.workpiece.node
                    ),
                )
                .label("the feed would leave the edge and the tool fall off its side")
                .help(
                    "lean the tool about the edge only, `rpy (a, 0, 0) deg` (the working angle); to turn the tool about its own axis, write the pass out in `frame F at PART.edge(…) rpy (…) deg` with `follow edge in F { edge from … to … }` along the edge",
                ),
            ));
        }
        let local = self.edge_pose(f, &shape, e)?;
        let world = part * local * turn;
        let name = h.frame.node.clone();
        self.frames.insert(name.clone(), (world, h.frame.span));
        self.frame_order.push(name.clone());
        self.edge_frames.insert(name, e.length);
        Ok(e.length)
    }
}

/// A unit the language knows, as if written at `span`.
fn unit(text: &str, span: Span) -> Unit {
    Unit {
        text: text.to_string(),
        def: units::lookup(text),
        span,
    }
}

/// `(x, y, z) m` as if written at `span`.
fn vector(values: [f64; 3], span: Span) -> Vector {
    Vector {
        values: values.to_vec(),
        unit: Some(unit("m", span)),
        span,
    }
}
