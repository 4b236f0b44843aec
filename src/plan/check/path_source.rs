//! Where a hybrid command's path comes from: a `path` pattern, an `edge` polyline, a
//! mesh edge, a `hold`'s place — expanded to waypoints in the step's frame
//! ([`crate::plan::path`]) and checked against the force axes; and, for `wipe on` a mesh
//! face, draped onto the part ([`crate::plan::surface`]).

// Axis-indexed loops mirror the switching matrices (S_f per axis i).
#![allow(clippy::needless_range_loop)]

use super::mesh::{self, OnFace};
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Reported, Span};
use crate::plan::path::{self, ForceAxes, Param, PathError};
use crate::plan::step::*;
use crate::plan::surface::{self, DrapeError, MAX_DRAPE_WORK, MAX_SURFACE_SAMPLES, MAX_SURFACE_TURN_DEG};
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Vector3};

const AXES: [char; 3] = ['x', 'y', 'z'];

/// What the tool follows: a `path` pattern (wipe) or an `edge` polyline (follow edge).
#[derive(Clone, Copy)]
pub(super) enum PathSource<'a> {
    Path(&'a PathSpec),
    Edge(&'a [Vector]),
    /// A `hold`'s `for` duration: it stays where it is.
    Hold(&'a Quantity),
    /// A `follow edge` without an `edge`, in a frame on a mesh's straight edge: the whole
    /// edge, of this length (m), along the frame's x.
    WholeEdge(f64),
}

impl Checker<'_> {
    /// Expand a path or edge into waypoints in the frame; check it against the force axes.
    /// `start`: where the TCP is in the frame, when known.
    pub(super) fn path(
        &mut self,
        clause: &Spanned<PathSource>,
        start: Option<Vector3<f64>>,
        force: ForceAxes,
        force_span: Span,
    ) -> Checked<PathPlan> {
        let s = path::on_surface(start, force);
        let built = match clause.node {
            PathSource::Path(PathSpec::Line { to }) => {
                let t = self.vec3(to, Dimension::Length, "a path end point")?;
                self.along_force_axis(to, t, (force, start), force_span)?;
                path::line(s, Vector3::from(t))
            }
            PathSource::Path(PathSpec::Zigzag { to, width, pitch }) => {
                let t = self.vec3(to, Dimension::Length, "a path end point");
                let w = self.positive(width, Dimension::Length, "a zigzag width");
                let p = self.positive(pitch, Dimension::Length, "a zigzag pitch");
                let (t, w, p) = (t?, w?, p?);
                self.along_force_axis(to, t, (force, start), force_span)?;
                path::zigzag(s, Vector3::from(t), w, p, force)
            }
            PathSource::Path(PathSpec::Spiral { radius, pitch }) => {
                let r = self.positive(radius, Dimension::Length, "a spiral radius");
                let p = self.positive(pitch, Dimension::Length, "a spiral pitch");
                path::spiral(s, r?, p?, force)
            }
            PathSource::Path(PathSpec::Raster { size, pitch, angle }) => {
                let sz = self.array::<2>(size, Dimension::Length, "a raster size (length, width)");
                let p = self.positive(pitch, Dimension::Length, "a raster pitch");
                let a = angle.as_ref().map_or(Ok(0.0), |q| self.quantity(q, Dimension::Angle));
                let (sz, p, a) = (sz?, p?, a?);
                path::raster(s, sz, p, a, force)
            }
            PathSource::Edge(points) => {
                let mut pts = Vec::with_capacity(points.len());
                for v in points {
                    let t = self.vec3(v, Dimension::Length, "an edge point")?;
                    self.along_force_axis(v, t, (force, start), force_span)?;
                    let t = Vector3::from(t);
                    // A repeated point is a zero-length stretch with no direction to follow.
                    if pts.last().is_some_and(|p: &Vector3<f64>| (p - t).norm() < 1e-6) {
                        return Err(self.error(
                            Diagnostic::error(Code::E033, v.span, "the edge repeats a point")
                                .label("the same point as the one before")
                                .help("an edge runs between distinct points; remove the repeated one"),
                        ));
                    }
                    pts.push(t);
                }
                path::edge(start.map(|_| s), &pts)
            }
            PathSource::WholeEdge(length) => {
                path::edge(start.map(|_| s), &[Vector3::zeros(), Vector3::new(length, 0.0, 0.0)])
            }
            PathSource::Hold(q) => {
                let duration = self.positive(q, Dimension::Time, "a hold time")?;
                Ok(PathPlan {
                    pattern: PathPattern::Hold { duration },
                    waypoints: vec![s.into()],
                    length: 0.0,
                    normals: Vec::new(),
                })
            }
        };
        built.map_err(|e| self.path_error(e, clause))
    }

    /// A path point must not move along a force-controlled axis (E030): there the force,
    /// not the path, decides the position. Its component along the axis is that of the
    /// start (`start`, the tool in the frame, when known), or 0 (the surface plane, where
    /// the path is laid).
    fn along_force_axis(
        &mut self,
        v: &Vector,
        p: [f64; 3],
        (force, start): (ForceAxes, Option<Vector3<f64>>),
        force_span: Span,
    ) -> Checked<()> {
        const SAME: f64 = 1e-6;
        let from = |i: usize| start.map_or(0.0, |s| s[i]);
        let moves = |i: usize| p[i].abs() > SAME && (p[i] - from(i)).abs() > SAME;
        let Some(i) = (0..3).find(|i| force[*i] && moves(*i)) else {
            return Ok(());
        };
        let axis = AXES[i];
        let s = from(i);
        // In the unit the script wrote the point in (`(11.5, 0, 0) mm` says 11.5 mm, not
        // 0.0115 m), to ten significant digits (the division's float noise is below).
        let (unit, scale) = match v.unit.as_ref().and_then(|u| u.def.map(|d| (u.text.as_str(), d.to_si))) {
            Some((text, scale)) if scale > 0.0 => (text, scale),
            _ => ("m", 1.0),
        };
        let shown = |x: f64| crate::number::Num::significant(x / scale, 10);
        let (label, to) = if s.abs() > SAME {
            (
                format!(
                    "{axis} component {} {unit}; the path starts at {axis} = {} {unit}",
                    shown(p[i]),
                    shown(s)
                ),
                format!("{} (the start) or 0 (the surface)", shown(s)),
            )
        } else {
            (format!("{axis} component {} {unit}", shown(p[i])), "0".to_string())
        };
        Err(self.error(
            Diagnostic::error(
                Code::E030,
                v.span,
                format!("axis `{axis}` is force-controlled, but the path moves along it"),
            )
            .label(label)
            .help(format!(
                "an axis is either position- or force-controlled: set the {axis} component to {to} or drop `force {axis}`"
            ))
            .with_secondary(force_span, "force-controlled here"),
        ))
    }

    /// The diagnostic for a path the geometry refused.
    fn path_error(&mut self, e: PathError, clause: &Spanned<PathSource>) -> Reported {
        let span = clause.span;
        let d = match e {
            PathError::ZeroLength => Diagnostic::error(Code::E033, span, "the path has zero length")
                .label("ends where it starts")
                .help("the path starts where the previous command left the tool"),
            PathError::TooManyWaypoints { max, .. } => Diagnostic::error(
                Code::E033,
                span,
                format!("the path expands to more than {max} waypoints"),
            )
            .label("pitch too fine for its size"),
            PathError::NotPlanar { .. } => Diagnostic::error(
                Code::E043,
                span,
                "this pattern needs exactly one force-controlled axis (the surface normal)",
            )
            .label("the pattern runs in the plane of the two position-controlled axes")
            .help("control force along one axis only, e.g. `force z 10 N`"),
            PathError::NonPositive { what: Param::Size } => {
                let at = match clause.node {
                    PathSource::Path(PathSpec::Raster { size, .. }) => size.span,
                    _ => span,
                };
                Diagnostic::error(Code::E033, at, "raster sizes must be positive").label("zero or negative side")
            }
            // The checker has made widths, pitches and radii positive (E032) already.
            PathError::NonPositive { what } => {
                Diagnostic::error(Code::E033, span, format!("the {} must be positive", what.name()))
                    .label("zero or negative")
            }
        };
        self.error(d)
    }
}

/// What waypoint `i` of `n` of a path is called in a diagnostic, and the text it comes
/// from: an edge point names its own `( … )`, a pattern's waypoint the clause.
pub(super) fn point_name<'c>(
    clause: &'c Spanned<PathSource>,
    i: usize,
    n: usize,
) -> (Span, Box<dyn Fn() -> String + 'c>) {
    let pattern = match clause.node {
        PathSource::Edge(points) => {
            // The path may start on the surface below the tool, before the first point.
            return match (i + points.len()).checked_sub(n) {
                Some(k) if k < points.len() => (points[k].span, Box::new(move || format!("the edge point {}", k + 1))),
                _ => (clause.span, Box::new(|| "the start of the edge".to_string())),
            };
        }
        PathSource::Path(PathSpec::Line { .. }) => "line",
        PathSource::Path(PathSpec::Zigzag { .. }) => "zigzag",
        PathSource::Path(PathSpec::Spiral { .. }) => "spiral",
        PathSource::Path(PathSpec::Raster { .. }) => "raster",
        PathSource::Hold(_) => return (clause.span, Box::new(|| "where the `hold` presses".to_string())),
        PathSource::WholeEdge(_) => {
            let end = if i + 1 == n { "the end" } else { "the start" };
            return (clause.span, Box::new(move || format!("{end} of the edge")));
        }
    };
    (
        clause.span,
        Box::new(move || format!("waypoint {} of the {pattern}", i + 1)),
    )
}

// ------------------------------------------------------------ on a mesh face
impl Checker<'_> {
    /// The step's frame, and for `wipe on …` the face its path is laid onto.
    pub(super) fn step_frame(&mut self, h: &HybridCmd) -> Checked<(Isometry3<f64>, Option<OnFace>)> {
        match &h.on {
            None => Ok((self.frame(&h.frame)?, None)),
            Some(OnSurface::Frame(n)) => {
                let f = self.frame(n)?;
                match self.face_frames.get(&n.node) {
                    Some(face) => Ok((f, Some(face.clone()))),
                    None => Err(self.error(
                        Diagnostic::error(Code::E092, n.span, format!("`{}` is not a frame on a mesh face", n.node))
                            .label("`wipe on` lays its path onto a face")
                            .help(format!(
                                "declare the frame on a face, `frame {} at PART.face(near (x, y, z) mm)`, or run the path in the frame's plane with `wipe in {}`",
                                n.node, n.node
                            )),
                    )),
                }
            }
            Some(OnSurface::Feature(f)) => {
                let place = match f.node.kind {
                    FeatureKind::Face => self.feature_place(f, None)?,
                    FeatureKind::Edge => mesh::FeaturePlace {
                        world: Isometry3::identity(),
                        edge_length: None,
                        face: None,
                    },
                };
                match place.face {
                    Some(face) => Ok((place.world, Some(face))),
                    None => Err(self.error(
                        Diagnostic::error(Code::E092, f.span, "`wipe on` lays its path onto a face, and this is an edge")
                            .label("an edge")
                            .help(format!(
                                "pick a face, `{}.face(near (x, y, z) mm)`; an edge is followed with `follow edge {} {{ … }}`",
                                f.node.workpiece.node, h.frame.node
                            )),
                    )),
                }
            }
        }
    }

    /// The mesh of the part a face frame was picked on.
    pub(super) fn face_mesh(&self, face: &OnFace) -> Option<&MeshShape> {
        self.workpieces
            .iter()
            .find(|w| w.name == face.workpiece)
            .and_then(|w| match &w.shape {
                ShapeSpec::Mesh(m) => Some(&**m),
                _ => None,
            })
    }

    /// Lay the flat path (built in the face frame's plane) onto the face: the tool
    /// presses along the face's normal, so the force is on z alone.
    pub(super) fn drape(
        &mut self,
        face: &OnFace,
        flat: PathPlan,
        clause: &Spanned<PathSource>,
        (force, force_span): (ForceAxes, Span),
    ) -> Checked<PathPlan> {
        if force != [false, false, true] {
            return Err(self.error(
                Diagnostic::error(
                    Code::E093,
                    force_span,
                    "a path on a face presses along the face's normal: the force must be on z alone",
                )
                .label("the force-controlled axes")
                .help("write `force z 15 N`: z turns with the face's normal along the path"),
            ));
        }
        if matches!(flat.pattern, PathPattern::Hold { .. } | PathPattern::Edge) {
            return Err(self.error(
                Diagnostic::error(Code::E093, clause.span, "only a `path` pattern is laid onto a face")
                    .label("not a path pattern"),
            ));
        }
        let Some(m) = self.face_mesh(face) else {
            // The face was found on it a moment ago.
            return Err(self.error(Diagnostic::error(
                Code::E092,
                clause.span,
                "the face's workpiece is gone",
            )));
        };
        let draped = surface::drape(&m.mesh, m.sharp_deg, &face.local, &flat);
        draped.map_err(|e| self.drape_error(e, &face.workpiece, clause.span))
    }

    fn drape_error(&mut self, e: DrapeError, part: &str, span: Span) -> Reported {
        let mm = |at: [f64; 2]| format!("({:.1}, {:.1}) mm", at[0] * 1e3, at[1] * 1e3);
        let d = match e {
            DrapeError::OffPart { at } => Diagnostic::error(
                Code::E094,
                span,
                format!("the path runs off `{part}`: at {} in the face's frame no face of the part is below it", mm(at)),
            )
            .label("leaves the part")
            .help("the path starts where the tool is; make the pattern smaller or start it farther in"),
            DrapeError::Edge { at, angle } => Diagnostic::error(
                Code::E094,
                span,
                format!(
                    "the path leaves the face: at {} in the face's frame it crosses a sharp edge of `{part}` ({angle:.1}°)",
                    mm(at)
                ),
            )
            .label("crosses onto another face")
            .help("keep the pattern on the face (`tactus mesh` draws the part's edges), or follow the edge instead"),
            DrapeError::Drop { at, height } => Diagnostic::error(
                Code::E094,
                span,
                format!(
                    "the path leaves the face: at {} in the face's frame the part {} by {:.1} mm between two samples 2 mm apart",
                    mm(at),
                    if height > 0.0 { "falls away" } else { "rises" },
                    height.abs() * 1e3
                ),
            )
            .label("falls off the face or runs into a wall")
            .help("keep the pattern on the face (`tactus mesh` draws the part's edges); it starts where the tool is"),
            DrapeError::Steep { at, angle } => Diagnostic::error(
                Code::E095,
                span,
                format!(
                    "the face turns {angle:.1}° away from the frame's normal at {} (the limit is {MAX_SURFACE_TURN_DEG}°)",
                    mm(at)
                ),
            )
            .label("too steep under the path")
            .help("split the path in parts, each on a face frame picked near it"),
            DrapeError::TooMuch { samples, triangles } => Diagnostic::error(
                Code::E096,
                span,
                format!(
                    "laying this path onto `{part}` takes {samples} samples over {triangles} triangles, more work than one path may cost ({MAX_DRAPE_WORK} tests, {MAX_SURFACE_SAMPLES} samples)"
                ),
            )
            .label("too long a path or too fine a mesh")
            .help("a coarser pitch, a smaller pattern, or a mesh with fewer triangles"),
        };
        self.error(d)
    }
}
