//! Whether the tool's face rests on a part all along a `wipe in` path (E119), and whether a
//! guarded approach meets a part at all (E123): the run stops on "contact lost" or "the
//! approach went … its bound" where the checker could have seen that no part is there.
//! Measured on the parts as the simulator builds them ([`crate::sim::clearance`]), where
//! the script declares them and, when they deviate, where their deviation puts them.

use super::mesh::OnFace;
use super::path_source::PathSource;
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::path::ForceAxes;
use crate::plan::step::*;
use crate::plan::surface::{self, DrapeError};
use crate::syntax::ast::*;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// How far short of where an edge's pass puts it the tool may touch a part before E124
/// warns, m (swept along the pressing direction): the compliance's press stays under it.
const BODY_OVERLAP: f64 = 1.5e-3;

/// How far from the edge an edge's pass may first touch a part a deviation moved before
/// E124 warns, m: a deburring chamfer is 0.5–1 mm, so a touch 2 mm off the edge is on a face.
const EDGE_MISS: f64 = 2e-3;

/// Whether a touch along frame axis `axis` (direction `sign`) can make `g` hold: the force
/// on that axis runs from 0 to `limit` (N) in the approach's direction, the other axes stay
/// at 0; a moment, distance or time term may hold.
fn touch_can_hold(g: &GuardSpec, axis: usize, sign: f64, limit: f64) -> bool {
    match g {
        GuardSpec::Force {
            axis: Some(a),
            cmp,
            value,
        } if *a == axis => {
            // Some force between 0 and the limit along the approach holds the comparison.
            let (lo, hi) = if sign < 0.0 { (-limit, 0.0) } else { (0.0, limit) };
            [lo, hi, 0.5 * (lo + hi)].iter().any(|&f| cmp.holds(f, *value))
        }
        GuardSpec::Force {
            axis: Some(_),
            cmp,
            value,
        } => cmp.holds(0.0, *value),
        GuardSpec::Force { axis: None, cmp, value } => [0.0, limit].iter().any(|&f| cmp.holds(f, *value)),
        GuardSpec::Moment { .. } | GuardSpec::Distance { .. } | GuardSpec::Time { .. } => true,
        GuardSpec::Any { of } => of.iter().any(|g| touch_can_hold(g, axis, sign, limit)),
        GuardSpec::All { of } => of.iter().all(|g| touch_can_hold(g, axis, sign, limit)),
    }
}

/// How an edge's pass misses the edge a deviation moved (E124).
enum Miss {
    /// The edge lies `by` (m) beside the pressing line, past the face's `reach` (m).
    Beside { by: f64, reach: f64 },
    /// The tool's sweep first touches the part `off` (m) from the edge.
    Touches { off: f64 },
}

/// Whether only a touch can end the guard: no `distance` or `time` ends it first, and no
/// force or moment term holds in free air, where the tared sensor reads 0 (`force z <= 1 N`
/// ends an approach at once, touching nothing).
fn only_force_ends(g: &GuardSpec) -> bool {
    match g {
        GuardSpec::Force { cmp, value, .. } | GuardSpec::Moment { cmp, value, .. } => !cmp.holds(0.0, *value),
        GuardSpec::Distance { .. } | GuardSpec::Time { .. } => false,
        GuardSpec::Any { of } => of.iter().all(only_force_ends),
        GuardSpec::All { of } => of.iter().any(only_force_ends),
    }
}

/// What the tool's face meets along a path, where it loses contact or is held back.
enum Leaves {
    Off { at: [f64; 2], part: Option<String> },
    FallsAway { at: [f64; 2], height: f64 },
    Wall { at: [f64; 2], height: f64 },
}

impl Leaves {
    /// The run's verdict, or `None` for one that keeps the tool on the part (or could not
    /// be judged: too much work, or a mesh face's own refusals that `wipe on` gives).
    fn of(run: Result<(), DrapeError>, part: Option<String>) -> Option<Leaves> {
        match run {
            Ok(()) | Err(DrapeError::TooMuch { .. } | DrapeError::Edge { .. } | DrapeError::Steep { .. }) => None,
            Err(DrapeError::OffPart { at }) => Some(Leaves::Off { at, part }),
            Err(DrapeError::Drop { at, height }) if height > 0.0 => Some(Leaves::FallsAway { at, height }),
            Err(DrapeError::Drop { at, height }) => Some(Leaves::Wall { at, height: -height }),
        }
    }

    /// "runs off `plate` at (0.0, -110.0) mm: …": what happens, where (frame x, y).
    fn what(&self, part: &str) -> String {
        let mm = |at: &[f64; 2]| format!("({:.1}, {:.1}) mm", at[0] * 1e3, at[1] * 1e3);
        match self {
            Leaves::Off { at, part: off } => format!(
                "runs off `{}` at {}: no part is under the tool's face there, and it loses contact",
                off.as_deref().unwrap_or(part),
                mm(at)
            ),
            Leaves::FallsAway { at, height } => format!(
                "leaves the face at {}, where the part under the tool's face falls away by {:.1} mm: the tool loses contact",
                mm(at),
                height * 1e3
            ),
            Leaves::Wall { at, height } => format!(
                "runs into a wall at {}, where the part under the tool's face rises by {:.1} mm: the wall holds the tool back",
                mm(at),
                height * 1e3
            ),
        }
    }
}

impl Checker<'_> {
    /// E119 (a warning) for a `wipe in` whose path, run in the frame's plane with the force
    /// on z, takes the tool's face off the part, off its face or into a wall. The tool's
    /// face is tested, not its centre ([`surface::footprint_run`]): a disc whose centre
    /// crosses an edge while its face still rests on the part keeps its contact, and one
    /// whose rim meets a wall first is held there (tester round 5: false warnings on a disc
    /// bridging a pocket, none on a disc held by the pocket's wall).
    ///
    /// - In a frame picked on a mesh face, on that face's part as declared: where `wipe on`
    ///   would refuse the path (E094, E095), the tool runs off the part or into a wall
    ///   (tester round 4: a disc run along the housing's top past its end stopped on contact
    ///   loss, one from the pocket's floor into its wall on a 20 mm path deviation).
    /// - In a frame of one's own, on every part as declared (tester round 11: a wipe 75 mm
    ///   past a plate's edge had checked clean and stopped on contact loss).
    /// - And on the parts where their declared deviation puts them, when any deviates (the
    ///   same round: a sheet declared 60 mm off sideways, the wipe running off the real one).
    pub(super) fn warn_if_it_leaves_the_part(
        &mut self,
        (frame_name, frame): (&str, &Isometry3<f64>),
        flat: &PathPlan,
        clause: &Spanned<PathSource>,
        force: ForceAxes,
        rot: UnitQuaternion<f64>,
    ) {
        // A path that starts where the last one in this frame was held by a wall (any other
        // hybrid path in between forgets it).
        let held_start = match (self.held_by_wall.take(), flat.waypoints.first()) {
            (Some((frame, at)), Some(p)) => frame == frame_name && (at[0] - p[0]).hypot(at[1] - p[1]) < 1e-6,
            _ => false,
        };
        if force != [false, false, true]
            || matches!(flat.pattern, PathPattern::Hold { .. } | PathPattern::Edge)
            || self.workpieces.is_empty()
        {
            return;
        }
        let footprint = self
            .tool
            .as_ref()
            .map_or_else(|| vec![[0.0; 3]], |t| face_outline(&t.shape, rot));
        let face = self.face_frames.get(frame_name).cloned();
        let (declared, part) = match &face {
            Some(face) => self.on_its_face(face, flat, &footprint, held_start),
            None => self.on_the_parts(frame, flat, &footprint, held_start, true),
        };
        if let (Some(Leaves::Wall { .. }), Some(end)) = (&declared, flat.waypoints.last()) {
            self.held_by_wall = Some((frame_name.to_string(), [end[0], end[1]]));
        }
        if let Some(leaves) = declared {
            let d = match &face {
                Some(face) => Diagnostic::warning(
                    Code::E119,
                    clause.span,
                    format!("run in the plane of `{frame_name}`, the path {} (in the face's frame)", leaves.what(&part)),
                )
                .label(format!(
                    "`{frame_name}` was picked on a face of `{}`; `wipe in` does not follow it",
                    face.workpiece
                ))
                .help(format!(
                    "keep the pattern on the face (`tactus mesh` draws the part's edges), or write `wipe on {frame_name}`, which lays the path onto the face and refuses what leaves it"
                )),
                None => Diagnostic::warning(
                    Code::E119,
                    clause.span,
                    format!("in `{frame_name}`, the path {}", leaves.what(&part)),
                )
                .label("the path, with the tool's face around it")
                .help("keep the path on the part: it starts where the tool is, and the whole face must rest on the part"),
            };
            self.diags.warn(d);
            return;
        }
        if self.workpieces.iter().all(|w| w.nominal == w.actual) {
            return;
        }
        if let (Some(leaves), part) = self.on_the_parts(frame, flat, &footprint, false, false) {
            self.diags.warn(
                Diagnostic::warning(
                    Code::E119,
                    clause.span,
                    format!(
                        "in `{frame_name}`, where `{part}`'s declared deviation puts it, the path {}",
                        leaves.what(&part)
                    ),
                )
                .label("the path, with the tool's face around it, on the real part")
                .help("keep the path farther inside the part, by more than the deviation moves it"),
            );
        }
    }

    /// E124 (a warning) for a hybrid step whose tool, held where its path puts it (the TCP
    /// on the path's waypoints, in the step's orientation), touches a part where the script
    /// declares it (a deviation along the face is the force loop's) more than
    /// [`BODY_OVERLAP`] short of there somewhere: not its face resting on the surface, but its body inside
    /// a wall or a floor, which holds it back or trips the force limit (tester round 11: a
    /// 20 mm disc deburring a 10 mm pocket's rim at 45° reached 14 mm down, its rim met the
    /// pocket's end wall, and the run stopped on the 40 N force limit after a clean check).
    /// A convex edge is pressed by the face alone and never overlaps: the body stays on the
    /// tool's side of the plane through its face. Only `follow edge`: a wipe's force along z
    /// lets its tool ride up over what it meets (a 1.5 mm step is climbed), and E119 walks
    /// its face against what holds it back (tried on every wipe of 795 scripts, this test
    /// warned on runs that completed 0.2 mm off their path). Sampled every
    /// [`surface::SURFACE_CHORD`] along the path.
    pub(super) fn warn_if_the_body_meets_the_part(
        &mut self,
        (frame_name, frame): (&str, &Isometry3<f64>),
        path: &PathPlan,
        clause: &Spanned<PathSource>,
        rot: UnitQuaternion<f64>,
    ) {
        let Some(tool) = self.tool.as_ref() else { return };
        // A wipe's force along z lets its tool ride over what it meets, and E119 walks its
        // face against what holds it back; an edge's pass presses along the edge's bisector
        // and is held by what its body meets.
        if self.workpieces.is_empty() || !matches!(path.pattern, PathPattern::Edge) {
            return;
        }
        let clearance = self
            .clearance
            .get_or_insert_with(|| crate::sim::clearance::Clearance::new(tool, &self.workpieces));
        // An edge's pass is never draped: the tool keeps the step's orientation throughout.
        let into = (frame.rotation * rot) * Vector3::z();
        let mut found = None;
        'path: for (i, w) in path.waypoints.iter().enumerate() {
            let here = Vector3::from(*w);
            let from = i.checked_sub(1).map_or(here, |j| Vector3::from(path.waypoints[j]));
            let n = ((here - from).norm() / surface::SURFACE_CHORD).ceil().clamp(1.0, 1e4) as usize;
            for k in 1..=n {
                let p = from.lerp(&here, k as f64 / n as f64);
                let at = frame * Isometry3::from_parts(p.into(), rot);
                if let Some((part, _)) = clearance
                    .past_touch_declared(&at, &into, 2.0 * BODY_OVERLAP)
                    .filter(|(_, d)| *d > BODY_OVERLAP)
                {
                    // How far short it is held, swept from a tool's size back (the run's
                    // approach comes from its stand-off along the same line): the 3 mm of
                    // the test itself understated a disc held 15 mm from a concave corner
                    // (tester round 12).
                    let back = tool.shape.largest() + tool.shape.depth() + 0.01;
                    let depth = clearance
                        .past_touch_declared(&at, &into, back)
                        .map_or(2.0 * BODY_OVERLAP, |(_, d)| d);
                    found = Some((p, part, depth, depth >= back - 1e-6));
                    break 'path;
                }
            }
        }
        let Some((p, part, depth, inside)) = found else {
            self.warn_if_a_deviation_moves_the_edge((frame_name, frame), path, clause, rot);
            return;
        };
        let more = if inside { " or more" } else { "" };
        let name = self.workpieces.get(part).map_or_else(String::new, |w| w.name.clone());
        self.diags.warn(
            Diagnostic::warning(
                Code::E124,
                clause.span,
                format!(
                    "the tool's body runs into `{name}` on this path: at ({:.1}, {:.1}, {:.1}) mm in `{frame_name}` it is held {:.1} mm{more} short of where the path puts it",
                    p.x * 1e3,
                    p.y * 1e3,
                    p.z * 1e3,
                    depth * 1e3
                ),
            )
            .label("the tool's face presses here, its body meets the part elsewhere")
            .help("a smaller tool, or keep the path farther from the wall (`trim` at an edge's ends, a smaller pattern); the run is held back there or stops on the force limit"),
        );
    }

    /// E124 (a warning) for an edge's pass where a part's declared deviation moves the edge
    /// off the path: the tool, swept along its pressing direction onto the part where it
    /// stands, first touches it more than [`EDGE_MISS`] from the edge the path follows
    /// (both carried back to where the part is declared), so the pass presses a face, not
    /// the edge. Tester round 11: a plate declared 25 mm higher (a forgotten shim) had its
    /// 45° approach land on the side face, and the pass "followed" it to `done` with a
    /// sensed μ of 1.06 on a μ 0.25 part. A deviation along the pressing direction is the
    /// force loop's and is not warned.
    fn warn_if_a_deviation_moves_the_edge(
        &mut self,
        (frame_name, frame): (&str, &Isometry3<f64>),
        path: &PathPlan,
        clause: &Spanned<PathSource>,
        rot: UnitQuaternion<f64>,
    ) {
        if self.workpieces.iter().all(|w| w.nominal == w.actual) {
            return;
        }
        // Each part's deviation as a motion of the world.
        let moves: Vec<Isometry3<f64>> = self
            .workpieces
            .iter()
            .map(|w| crate::plan::from_pose(&w.actual) * crate::plan::from_pose(&w.nominal).inverse())
            .collect();
        let Some(clearance) = self.clearance.as_ref() else {
            return;
        };
        let Some(tool) = self.tool.as_ref() else { return };
        let into = (frame.rotation * rot) * Vector3::z();
        // The tool's face around its TCP, world directions.
        let face: Vec<Vector3<f64>> = face_outline(&tool.shape, rot)
            .iter()
            .map(|p| frame.rotation * Vector3::new(p[0], p[1], 0.0))
            .collect();
        let mut found = None;
        'path: for (i, w) in path.waypoints.iter().enumerate() {
            let here = Vector3::from(*w);
            let from = i.checked_sub(1).map_or(here, |j| Vector3::from(path.waypoints[j]));
            let along = (here - from).try_normalize(1e-12).unwrap_or_else(Vector3::x);
            let tangent = frame.rotation * along;
            let n = ((here - from).norm() / surface::SURFACE_CHORD).ceil().clamp(1.0, 1e4) as usize;
            for k in 1..=n {
                let p = from.lerp(&here, k as f64 / n as f64);
                let at = frame * Isometry3::from_parts(p.into(), rot);
                let on_edge = at.translation.vector;
                // The edge where each part stands, beside the line the tool presses along:
                // past the face's reach there, the face cannot rest on it.
                for (part, d) in moves.iter().enumerate() {
                    let (edge_at, edge_along) = ((d * nalgebra::Point3::from(on_edge)).coords, d.rotation * tangent);
                    let Some(n) = edge_along.cross(&into).try_normalize(1e-9) else {
                        continue;
                    };
                    let beside = (edge_at - on_edge).dot(&n);
                    let u = n * beside.signum();
                    let reach = face.iter().map(|f| f.dot(&u)).fold(0.0, f64::max);
                    if beside.abs() > reach.max(EDGE_MISS) {
                        found = Some((
                            p,
                            part,
                            Miss::Beside {
                                by: beside.abs(),
                                reach,
                            },
                        ));
                        break 'path;
                    }
                }
                // Far enough back to start clear of a part the deviation moved onto the
                // path, and sweeping as far again past it.
                let back = moves
                    .iter()
                    .map(|d| (d * nalgebra::Point3::from(on_edge)).coords.metric_distance(&on_edge))
                    .fold(0.0, f64::max)
                    + 2.0 * BODY_OVERLAP;
                let Some((part, touch)) = clearance.first_touch_standing(&at, &into, back) else {
                    continue;
                };
                let off = touch - on_edge;
                let miss = (off - tangent * off.dot(&tangent)).norm();
                if miss > EDGE_MISS {
                    found = Some((p, part, Miss::Touches { off: miss }));
                    break 'path;
                }
            }
        }
        let Some((p, part, miss)) = found else { return };
        let name = self.workpieces.get(part).map_or_else(String::new, |w| w.name.clone());
        let what = match miss {
            Miss::Beside { by, reach } => format!(
                "the edge lies {:.1} mm beside the line the tool presses along, past its face ({:.1} mm)",
                by * 1e3,
                reach * 1e3
            ),
            Miss::Touches { off } => format!("the tool first meets it {:.1} mm from the edge", off * 1e3),
        };
        self.diags.warn(
            Diagnostic::warning(
                Code::E124,
                clause.span,
                format!(
                    "where `{name}`'s declared deviation puts it, {what}, at ({:.1}, {:.1}, {:.1}) mm in `{frame_name}`: this pass would press a face, not the edge",
                    p.x * 1e3,
                    p.y * 1e3,
                    p.z * 1e3
                ),
            )
            .label("the edge where the script declares the part")
            .help("measure the part and correct its `deviation`, or frame the pass on the edge where the part stands; the run would report the pass done on the wrong face"),
        );
    }

    /// E120 for a `wipe in` or `hold in` a frame of one's own, with a moment loop about both
    /// x and y, over a part whose surface under the tool turns from the frame's plane by the
    /// step's tilt limit or more: the loop turns the tool onto the surface, the tilt is
    /// measured against the frame (on the real part, `sim::World::actual_surface`), and the
    /// run stops on the tilt limit while the tool lies flat (tester round 12: a `hold in
    /// apex` after a spiral `wipe on apex` on a R 250 mm dome stopped at 10.62°, the dome's
    /// slope 46 mm from its apex). The surface is the mean of its normals under the tool's
    /// face (the rays of E119's walk), at every waypoint, on the parts where they stand.
    /// A path laid on a face (`wipe on`) turns its frame with the surface and is not asked.
    pub(super) fn surface_within_tilt(
        &mut self,
        (frame_name, frame): (&str, &Isometry3<f64>),
        path: &PathPlan,
        rot: UnitQuaternion<f64>,
        limits: &crate::plan::step::Limits,
        (span, command): (Span, &str),
    ) -> Checked<()> {
        let (Some(tool), false) = (self.tool.as_ref(), self.workpieces.is_empty()) else {
            return Ok(());
        };
        let footprint: Vec<Vector3<f64>> = face_outline(&tool.shape, rot)
            .iter()
            .map(|p| Vector3::new(p[0], p[1], 0.0))
            .collect();
        let moved = self.part_moved(frame).map_or_else(Isometry3::identity, |(_, m)| m);
        let Some(clearance) = self.clearance.as_ref() else {
            return Ok(());
        };
        let down = frame.rotation * Vector3::z();
        let believed = moved.rotation * down;
        let mut worst: Option<(f64, [f64; 3], Option<crate::sim::clearance::SurfaceMet>)> = None;
        for w in &path.waypoints {
            let here = Vector3::from(*w);
            let sum: Vector3<f64> = footprint
                .iter()
                .filter_map(|f| clearance.normal_along(&(frame * nalgebra::Point3::from(here + f)).coords, &down))
                .map(|m| m.normal)
                .sum();
            // The outward normals face the tool; the tool's face turns onto their opposite:
            // under its centre (where a flat face rests on a convex part) or their mean
            // (where it rests on its rim), whichever turns it more. On a faceted mesh the two
            // differ by about a facet's angle (a 1,664-triangle dome: 10.97° and 9.86°,
            // the run's tool at 10.62°).
            let centre = clearance.normal_along(&(frame * nalgebra::Point3::from(here)).coords, &down);
            let tilt = [centre.map(|m| -m.normal), (-sum).try_normalize(1e-9)]
                .into_iter()
                .flatten()
                .map(|into| into.angle(&believed))
                .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
            let Some(tilt) = tilt else { continue };
            if worst.as_ref().is_none_or(|(t, _, _)| tilt > *t) {
                worst = Some((tilt, *w, centre));
            }
        }
        let Some((tilt, at, met)) = worst.filter(|(t, _, _)| *t >= limits.tilt) else {
            return Ok(());
        };
        // The face frame that would press along the surface there, in the part's own
        // coordinates (as `PART.face(near …)` takes them).
        // Turned about its normal as the step's frame is, so that the tool arrives in it
        // as it is (E075): the face frame's x is the part's x laid into the face.
        let there = met.and_then(|m| {
            let w = self.workpieces.get(m.part)?;
            let z = -m.normal_in_part;
            let laid = |e: Vector3<f64>| (e - z * z.dot(&e)).try_normalize(1e-3);
            let x = laid(Vector3::x()).or_else(|| laid(Vector3::y()))?;
            let part_rotation = crate::plan::from_pose(&w.actual).rotation;
            let step_x = laid(part_rotation.inverse() * (frame.rotation * Vector3::x()))?;
            let turn = x.cross(&step_x).dot(&z).atan2(x.dot(&step_x)).to_degrees();
            let rpy = if turn.abs() >= 0.05 {
                format!(" rpy (0, 0, {:.1}) deg", turn)
            } else {
                String::new()
            };
            let p = m.point_in_part;
            Some(format!(
                "`frame F at {}.face(near ({:.1}, {:.1}, {:.1}) mm){rpy}`",
                w.name,
                p.x * 1e3,
                p.y * 1e3,
                p.z * 1e3
            ))
        });
        let d = Diagnostic::error(
            Code::E120,
            span,
            format!(
                "the surface under the tool at ({:.1}, {:.1}, {:.1}) mm in `{frame_name}` is turned {:.1}° from the frame's plane, at or over this `{command}`'s tilt limit of {:.1}°",
                at[0] * 1e3,
                at[1] * 1e3,
                at[2] * 1e3,
                tilt.to_degrees(),
                limits.tilt.to_degrees()
            ),
        )
        .label("the moment loop turns the tool flat onto the surface, and the tilt is measured against the frame: the run stops there")
        .help(format!(
            "press along the surface where the tool is: a frame on the face there ({}) and `{command} in F`, or lay the path on the face (`wipe on`); or raise `limit tilt`",
            there.as_deref().unwrap_or("`frame F at PART.face(near (…))`")
        ));
        Err(self.error(d))
    }

    /// E125 for a `contact` whose guard no touch can make hold, when only a force can end
    /// it: a touch along the approach (its frame axis `axis`, `sign` ±1) loads that axis
    /// from 0 up to the force limit in the approach's direction and leaves the others at
    /// about 0 (an approach does not slide), so `force z <= -8 N` approaching +z (a sign
    /// slip) or `force x >= 8 N` alone never holds, and the arm presses on until the force
    /// limit stops it (tester round 12: 100 N after a clean check). Moment terms are taken
    /// as holding (an off-centre touch turns the tool either way).
    pub(super) fn guard_can_hold(
        &mut self,
        guard: &GuardSpec,
        (axis, sign): (usize, f64),
        limit: f64,
        span: Span,
    ) -> Checked<()> {
        if !only_force_ends(guard) || touch_can_hold(guard, axis, sign, limit) {
            return Ok(());
        }
        let letter = ['x', 'y', 'z'][axis];
        let along = if sign < 0.0 {
            format!("-{letter}")
        } else {
            format!("+{letter}")
        };
        let holds = if sign < 0.0 {
            format!("`force {letter} <= -8 N`")
        } else {
            format!("`force {letter} >= 8 N`")
        };
        Err(self.error(
            Diagnostic::error(Code::E125, span, "no touch can make this guard hold")
                .label(format!(
                    "approaching along {along}, a touch loads force {letter} {} and leaves the other axes near 0; the arm would press on until the {} N force limit",
                    if sign < 0.0 { "below 0" } else { "above 0" },
                    crate::number::Num::significant(limit, 3)
                ))
                .help(format!("guard on the force along the approach, e.g. {holds}, or on its magnitude (`force >= 8 N`)")),
        ))
    }

    /// E123 for a guarded `contact` from `from` (TCP, world) along `dir` (world) whose tool
    /// meets no part, where the parts stand, before the approach's distance bound (to the
    /// frame's plane and [`APPROACH_OVERTRAVEL`](crate::runtime::guard::APPROACH_OVERTRAVEL)
    /// beyond, or the guard's own `distance`), when only a force can end it: the run would
    /// stop with "the approach went … its bound" (tester round 11: a sheet declared 200 mm
    /// off sideways had checked clean). The tool's shape is swept, not its TCP.
    pub(super) fn approach_meets_a_part(
        &mut self,
        (from, frame, dir): (&Isometry3<f64>, &Isometry3<f64>, &Vector3<f64>),
        guard: &GuardSpec,
        (frame_name, direction, span): (&str, String, Span),
    ) -> Checked<()> {
        let Some(tool) = self.tool.as_ref() else {
            return Ok(());
        };
        if self.workpieces.is_empty() || !only_force_ends(guard) {
            return Ok(());
        }
        let bound = crate::runtime::approach_bound(&from.translation.vector, frame, dir, guard);
        let clearance = self
            .clearance
            .get_or_insert_with(|| crate::sim::clearance::Clearance::new(tool, &self.workpieces));
        if clearance.meets_along(from, dir, bound) {
            return Ok(());
        }
        let deviates = self.workpieces.iter().any(|w| w.nominal != w.actual);
        Err(self.error(
            Diagnostic::error(
                Code::E123,
                span,
                format!(
                    "the approach meets no part: along {direction} in `{frame_name}` the tool goes {:.1} mm, its bound, and touches nothing{}",
                    bound * 1e3,
                    if deviates { " where the parts' declared deviations put them" } else { "" }
                ),
            )
            .label("the run would stop: there is nothing to touch")
            .help("start the approach over the part (the tool's face above it), or check the frame and the part's `at` and `deviation`"),
        ))
    }

    /// The face's part as declared, its own mesh in the face's frame.
    fn on_its_face(
        &self,
        face: &OnFace,
        flat: &PathPlan,
        footprint: &[[f64; 3]],
        held_start: bool,
    ) -> (Option<Leaves>, String) {
        let part = face.workpiece.clone();
        let Some(m) = self.face_mesh(face) else {
            return (None, part);
        };
        let run = surface::footprint_run(&m.mesh, &face.local, flat, footprint, held_start);
        (Leaves::of(run, None), part)
    }

    /// Every part, as declared (`declared`) or where it stands, in the step's frame `frame`
    /// (world): the verdict and the part the path starts on.
    fn on_the_parts(
        &mut self,
        frame: &Isometry3<f64>,
        flat: &PathPlan,
        footprint: &[[f64; 3]],
        held_start: bool,
        declared: bool,
    ) -> (Option<Leaves>, String) {
        let Some(tool) = self.tool.as_ref() else {
            return (None, String::new());
        };
        let clearance = self
            .clearance
            .get_or_insert_with(|| crate::sim::clearance::Clearance::new(tool, &self.workpieces));
        // Inside one flat face, nothing to walk.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in flat
            .waypoints
            .iter()
            .flat_map(|w| footprint.iter().map(move |f| [w[0] + f[0], w[1] + f[1]]))
        {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if lo[0].is_finite() && clearance.flat_under(frame, lo, hi, declared) {
            return (None, String::new());
        }
        let into = frame.rotation * Vector3::z();
        // The part last under the face: the one it runs off.
        let mut last: Option<usize> = None;
        let run = surface::footprint_walk(flat, footprint, held_start, |x, y| {
            let origin = (frame * nalgebra::Point3::new(x, y, 0.0)).coords;
            let (i, along) = clearance.surface_along(&origin, &into, declared)?;
            last = Some(i);
            Some(along)
        });
        let name = |i: Option<usize>| i.and_then(|i| self.workpieces.get(i)).map(|w| w.name.clone());
        let start = flat.waypoints.first().and_then(|p| {
            let origin = (frame * nalgebra::Point3::new(p[0], p[1], 0.0)).coords;
            clearance.surface_along(&origin, &into, declared).map(|(i, _)| i)
        });
        // With no part under the path at all, the one its frame lies on.
        let part = name(
            start
                .or(last)
                .or_else(|| clearance.part_under(&frame.translation.vector)),
        )
        .unwrap_or_default();
        (Leaves::of(run, name(last)), part)
    }
}

/// The outline of the tool's working face in the step frame's plane, relative to the TCP,
/// for a tool turned by `rot` in the frame: a disc's rim and half-rim and a box face's edges
/// and their half-size copy, about 5 mm apart, and the centre, each with how far the face
/// stands back there (0: flat). The rim is taken [`OVERLAP`] in from the face's edge: a face
/// that overlaps the part by less carries no force there (a tester's 5 mm disc whose rim
/// reached just to the housing's end lost its contact). A ball rests on its centre, and its
/// side, rising `r − √(r² − d²)` at `d` from it, meets a wall before its centre does (rings
/// at half and nine tenths of its radius: a tester's ball was held at the pocket's wall).
fn face_outline(shape: &crate::plan::ShapeSpec, rot: UnitQuaternion<f64>) -> Vec<[f64; 3]> {
    use crate::plan::ShapeSpec;
    const SPACING: f64 = 0.005;
    const OVERLAP: f64 = 0.001;
    // In by the overlap, but never past half the face.
    let inset = |half: f64| (half - OVERLAP).max(0.5 * half);
    let mut out = vec![[0.0; 3]];
    let mut push = |x: f64, y: f64, lift: f64| {
        let p = rot * nalgebra::Vector3::new(x, y, 0.0);
        out.push([p.x, p.y, lift]);
    };
    // A disc's rings stand flat; a ball's stand back as its surface rises from its bottom.
    let rings: Vec<(f64, f64)> = match shape {
        ShapeSpec::Cylinder { radius, .. } => vec![(0.5 * radius, 0.0), (inset(*radius), 0.0)],
        ShapeSpec::Sphere { radius } => [0.5, 0.9]
            .iter()
            .map(|f| {
                let d = f * radius;
                (d, radius - (radius * radius - d * d).sqrt())
            })
            .collect(),
        ShapeSpec::Box { .. } | ShapeSpec::Mesh(_) => Vec::new(),
    };
    for (r, lift) in rings {
        let n = ((std::f64::consts::TAU * r / SPACING).ceil() as usize).clamp(8, 64);
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            push(r * a.cos(), r * a.sin(), lift);
        }
    }
    if let ShapeSpec::Box { size } = shape {
        for (a, b) in [
            (0.25 * size[0], 0.25 * size[1]),
            (inset(0.5 * size[0]), inset(0.5 * size[1])),
        ] {
            let (nx, ny) = (
                ((2.0 * a / SPACING).ceil() as usize).clamp(1, 32),
                ((2.0 * b / SPACING).ceil() as usize).clamp(1, 32),
            );
            for k in 0..nx {
                let x = -a + 2.0 * a * k as f64 / nx as f64;
                push(x, -b, 0.0);
                push(-x, b, 0.0);
            }
            for k in 0..ny {
                let y = -b + 2.0 * b * k as f64 / ny as f64;
                push(a, y, 0.0);
                push(-a, -y, 0.0);
            }
        }
    }
    out
}
