//! Mesh workpieces (`workpiece housing mesh "parts/housing.stl" units mm at fixture`) and
//! frames on their features (`frame top at housing.edge(3)`): the file is read through the
//! checker's [`Loader`](crate::plan::Loader), validated with a located diagnostic for each
//! problem (E080–E089), and travels in the plan, so nothing after `check` reads it.

use super::{did_you_mean, rpy_rotation, sorted, Checker, MAX_WORKPIECE_SIZE};
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::geometry::edges::{edge_frame, nearest, straightness};
use crate::geometry::mesh::RepairKind;
use crate::geometry::{self, FeatureEdge, MeshErrorKind};
use crate::number::Num;
use crate::plan::step::*;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

/// A `near` point farther than this from every edge (from the part's surface) picks no
/// edge (no face), m.
pub const MAX_NEAR_DISTANCE: f64 = 0.01;
/// An edge whose points stray farther than this from its chord is not straight, m.
pub const MAX_STRAIGHTNESS: f64 = 1e-4;

impl Checker<'_> {
    /// `mesh "FILE" units U` with an optional `edges sharp > A`: read, validate, scale.
    pub(super) fn mesh_shape(
        &mut self,
        file: &Spanned<String>,
        units: Option<&Unit>,
        sharp: Option<(Cmp, &Quantity)>,
        tolerance: Option<&Quantity>,
        clause: Span,
    ) -> Checked<ShapeSpec> {
        let scale = self.mesh_units(file, units, clause);
        let sharp_deg = self.sharp_threshold(sharp);
        let tolerance = self.collision_tolerance(tolerance);
        let bytes = self
            .loader
            .read_bytes(&file.node, geometry::MAX_MESH_BYTES)
            .map_err(|e| {
                self.error(
                    Diagnostic::error(
                        Code::E080,
                        file.span,
                        format!("cannot read the mesh `{}`: {e}", file.node),
                    )
                    .label("this file")
                    .help("the path is relative to the script's folder; STL (binary or ASCII) and OBJ are read"),
                )
            })?;
        let (mut mesh, repairs) = geometry::load(&bytes, &file.node).map_err(|e| {
            let code = match e.kind {
                MeshErrorKind::NonFinite | MeshErrorKind::Absurd => Code::E082,
                MeshErrorKind::TooMany => Code::E084,
                _ => Code::E081,
            };
            self.error(
                Diagnostic::error(code, file.span, format!("the mesh `{}` cannot be used: {e}", file.node))
                    .label("this file")
                    .help("`tactus mesh FILE` reads it the same way"),
            )
        })?;
        let (scale, sharp_deg, tolerance) = (scale?, sharp_deg?, tolerance?);
        for (kind, note) in repairs.notes() {
            let code = match kind {
                RepairKind::Degenerate => Code::E083,
                RepairKind::Open => Code::E085,
                RepairKind::Winding => Code::E086,
            };
            self.diags.warn(
                Diagnostic::warning(code, file.span, format!("the mesh `{}`: {note}", file.node)).label("this file"),
            );
        }
        mesh.scale(scale);
        let (lo, hi) = mesh.bounds();
        let largest = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
        let farthest = lo.iter().chain(&hi).map(|v| v.abs()).fold(0.0, f64::max);
        if largest > MAX_WORKPIECE_SIZE || farthest > MAX_WORKPIECE_SIZE {
            let unit = units.map_or("?", |u| u.text.as_str());
            let mut d = Diagnostic::error(
                Code::E082,
                file.span,
                format!(
                    "the mesh `{}` is {largest:.1} m across and reaches {farthest:.1} m from its origin in `units {unit}`; the limit is {MAX_WORKPIECE_SIZE} m",
                    file.node
                ),
            )
            .label("this part");
            if scale >= 1e-2 && largest * 1e-3 / scale <= MAX_WORKPIECE_SIZE {
                d = d.help("CAD exports are usually in millimetres: write `units mm`");
            }
            return Err(self.error(d));
        }
        Ok(ShapeSpec::Mesh(Box::new(MeshShape::new(
            file.node.clone(),
            scale,
            sharp_deg,
            tolerance,
            mesh,
        ))))
    }

    /// Metres per unit of the file: `units` is required, STL has none.
    fn mesh_units(&mut self, file: &Spanned<String>, units: Option<&Unit>, clause: Span) -> Checked<f64> {
        let Some(u) = units else {
            return Err(self.error(
                Diagnostic::error(
                    Code::E087,
                    clause,
                    format!("the mesh `{}` needs its units: STL and OBJ files have none", file.node),
                )
                .label("no `units`")
                .help(format!("write e.g. `mesh \"{}\" units mm`", file.node)),
            ));
        };
        match u.def {
            // An unknown unit was reported by the parser.
            None => Err(self.parser_reported(u.span, || {
                Diagnostic::error(Code::E021, u.span, format!("unknown unit `{}`", u.text))
            })),
            Some(d) if d.dimension != Dimension::Length => Err(self.error(
                Diagnostic::error(Code::E020, u.span, format!("`{}` is not a length unit", u.text))
                    .label(format!("a {} unit", d.dimension.noun()))
                    .help("a mesh's units are `m`, `cm`, `mm` or `um` (µm)"),
            )),
            Some(d) => Ok(d.to_si),
        }
    }

    /// `edges sharp > 40 deg`: an angle above 0 and below 180°.
    fn sharp_threshold(&mut self, sharp: Option<(Cmp, &Quantity)>) -> Checked<f64> {
        let Some((cmp, q)) = sharp else {
            return Ok(geometry::DEFAULT_SHARP_DEG);
        };
        if !matches!(cmp, Cmp::Gt | Cmp::Ge) {
            return Err(self.error(
                Diagnostic::error(Code::E087, q.span, "sharp edges are those above an angle")
                    .label("write `>`")
                    .help("e.g. `edges sharp > 40 deg`"),
            ));
        }
        let a = self.quantity(q, Dimension::Angle)?.to_degrees();
        if !(a > 0.0 && a < 180.0) {
            return Err(self.error(
                Diagnostic::error(
                    Code::E037,
                    q.span,
                    format!("a sharp-edge angle of {a:.1}° is out of range"),
                )
                .label("not between 0 and 180°")
                .help("CAM tools use 20–45°; the default is 30°"),
            ));
        }
        Ok(a)
    }

    /// `collision tolerance 10 um`: from 0 (curved faces collide as loaded) to
    /// [`geometry::MAX_COLLISION_TOLERANCE`] (E104).
    fn collision_tolerance(&mut self, q: Option<&Quantity>) -> Checked<f64> {
        let Some(q) = q else {
            return Ok(geometry::DEFAULT_COLLISION_TOLERANCE);
        };
        let t = self.quantity(q, Dimension::Length)?;
        if !(0.0..=geometry::MAX_COLLISION_TOLERANCE).contains(&t) {
            return Err(self.error(
                Diagnostic::error(
                    Code::E104,
                    q.span,
                    format!(
                        "a collision tolerance of {:.1} µm is out of range",
                        t * 1e6
                    ),
                )
                .label(format!(
                    "not between 0 and {:.0} µm",
                    geometry::MAX_COLLISION_TOLERANCE * 1e6
                ))
                .help(format!(
                    "how far the simulated surface may lie from the mesh; {:.0} µm by default, `0 um` keeps every facet",
                    geometry::DEFAULT_COLLISION_TOLERANCE * 1e6
                )),
            ));
        }
        Ok(t)
    }

    /// Frames on mesh features, after the workpieces: each is reported where it is wrong
    /// and then left out, so commands in it go unchecked.
    pub(super) fn feature_frames(&mut self, items: &[Item]) {
        for item in items {
            let ItemKind::FeatureFrame(f) = &item.kind else {
                continue;
            };
            if let Some((_, first)) = self.frames.get(&f.name.node) {
                let first = *first;
                self.error(
                    Diagnostic::error(
                        Code::E023,
                        f.name.span,
                        format!("frame `{}` is defined twice", f.name.node),
                    )
                    .label("second definition")
                    .with_secondary(first, "first defined here")
                    .help("give the frames different names"),
                );
                continue;
            }
            match self.feature_place(&f.feature, f.rpy.as_ref()) {
                Ok(place) => {
                    self.frames.insert(f.name.node.clone(), (place.world, f.name.span));
                    self.frame_order.push(f.name.node.clone());
                    if let Some(l) = place.edge_length {
                        self.edge_frames.insert(f.name.node.clone(), l);
                    }
                    if let Some(face) = place.face {
                        self.face_frames.insert(f.name.node.clone(), face);
                    }
                }
                Err(_) => {
                    self.failed.insert(f.name.node.clone());
                }
            }
        }
    }

    /// Where a feature puts a frame: its pose in the world (on the nominal part: the
    /// controller never knows the deviation), turned by `rpy` (the working angle); on an
    /// edge, the edge's length; on a face, what a path laid onto it needs.
    pub(super) fn feature_place(
        &mut self,
        feature: &Spanned<FeatureRef>,
        rpy: Option<&Vector>,
    ) -> Checked<FeaturePlace> {
        let r = &feature.node;
        let FeatureRead {
            part,
            shape,
            turn,
            near,
        } = self.feature_pick(feature, rpy)?;
        match r.kind {
            FeatureKind::Edge => {
                let edges = shape.edges();
                let e = self.pick_edge(feature, &shape, edges, near)?;
                let local = self.edge_pose(feature, &shape, e)?;
                Ok(FeaturePlace {
                    world: part * local * turn,
                    edge_length: Some(e.length),
                    face: None,
                })
            }
            FeatureKind::Face => {
                let Some((p, at)) = near else {
                    return Err(self.error(
                        Diagnostic::error(Code::E088, feature.span, "faces are picked by a point near them")
                            .label("no face numbers")
                            .help(format!("write `{}.face(near (x, y, z) mm)`", r.workpiece.node)),
                    ));
                };
                let (pose, away) = face_pose(&shape, p);
                if away > MAX_NEAR_DISTANCE {
                    let o = pose.translation.vector * 1e3;
                    return Err(self.error(
                        Diagnostic::error(
                            Code::E088,
                            at,
                            format!(
                                "no face of `{}` within {:.0} mm of this point: the nearest surface point, ({:.1}, {:.1}, {:.1}) mm, is {:.1} mm away",
                                r.workpiece.node,
                                MAX_NEAR_DISTANCE * 1e3,
                                Num(o.x),
                                Num(o.y),
                                Num(o.z),
                                away * 1e3
                            ),
                        )
                        .label("in the part's frame (the mesh file's origin and axes)")
                        .help(format!(
                            "give a point on the face you mean (`tactus mesh {}` draws the part with its axes)",
                            shape.file
                        )),
                    ));
                }
                let local = pose * turn;
                Ok(FeaturePlace {
                    world: part * local,
                    edge_length: None,
                    face: Some(OnFace {
                        workpiece: r.workpiece.node.clone(),
                        local,
                    }),
                })
            }
        }
    }

    /// The named workpiece's nominal pose and mesh; E022/E026 when it is none.
    pub(super) fn mesh_workpiece(&mut self, name: &Name) -> Checked<(Isometry3<f64>, MeshShape)> {
        if let Some(w) = self.workpieces.iter().find(|w| w.name == name.node) {
            return match &w.shape {
                ShapeSpec::Mesh(m) => Ok((from_pose(&w.nominal), (**m).clone())),
                _ => Err(self.error(
                    Diagnostic::error(
                        Code::E026,
                        name.span,
                        format!(
                            "workpiece `{}` is not a mesh: it has no numbered edges or faces",
                            name.node
                        ),
                    )
                    .label("a box, plate or cylinder")
                    .help("declare it from CAD: `workpiece NAME mesh \"part.stl\" units mm at FRAME`"),
                )),
            };
        }
        if let Some(proof) = self.failed_name(&name.node) {
            return Err(proof);
        }
        let names = sorted(self.workpieces.iter().map(|w| w.name.as_str()));
        let mut e = Diagnostic::error(Code::E022, name.span, format!("unknown workpiece `{}`", name.node))
            .label("no workpiece of this name");
        if let Some(s) = did_you_mean(&name.node, names) {
            e = e.help(format!("did you mean `{s}`?"));
        }
        Err(self.error(e))
    }

    pub(super) fn pick_edge<'e>(
        &mut self,
        f: &Spanned<FeatureRef>,
        shape: &MeshShape,
        edges: &'e [FeatureEdge],
        near: Option<([f64; 3], Span)>,
    ) -> Checked<&'e FeatureEdge> {
        let part = &f.node.workpiece.node;
        if let Some((p, span)) = near {
            return match nearest(edges, p) {
                Some((e, d)) if d <= MAX_NEAR_DISTANCE => Ok(e),
                Some((e, d)) => Err(self.error(
                    Diagnostic::error(
                        Code::E088,
                        span,
                        format!(
                            "no edge of `{part}` within {:.0} mm of this point: the nearest, edge {}, is {:.1} mm away",
                            MAX_NEAR_DISTANCE * 1e3,
                            e.number,
                            d * 1e3
                        ),
                    )
                    .label("in the part's frame (the mesh file's origin and axes)")
                    .help(format!(
                        "`tactus mesh {}` lists the edges with their end points",
                        shape.file
                    )),
                )),
                None => Err(self.no_edges(f, shape)),
            };
        }
        let FeaturePick::Number(n) = &f.node.pick else {
            return Err(self.no_edges(f, shape));
        };
        match edges.get((n.node as usize).wrapping_sub(1)) {
            Some(e) => Ok(e),
            None if edges.is_empty() => Err(self.no_edges(f, shape)),
            None => {
                let d = Diagnostic::error(
                    Code::E088,
                    n.span,
                    format!("`{part}` has edges 1 to {}; there is no edge {}", edges.len(), n.node),
                )
                .label("no such edge")
                .help(format!("`tactus mesh {}` lists and draws them", shape.file));
                // An out-of-range count reads as 0 once the parser reported it (E008).
                Err(if n.node == 0 {
                    self.parser_reported(n.span, || d)
                } else {
                    self.error(d)
                })
            }
        }
    }

    fn no_edges(&mut self, f: &Spanned<FeatureRef>, shape: &MeshShape) -> crate::diag::Reported {
        self.error(
            Diagnostic::error(
                Code::E088,
                f.span,
                format!(
                    "`{}` has no edge sharper than {}°",
                    f.node.workpiece.node, shape.sharp_deg
                ),
            )
            .label("no feature edges")
            .help("lower the threshold in the workpiece: `edges sharp > 20 deg`"),
        )
    }

    /// What `PART.edge(…) rpy (…)` or `PART.face(…)` says before a feature is picked: the
    /// mesh workpiece, the turn and the point near the feature (the `rpy` is checked first,
    /// its error reported after the workpiece's).
    pub(super) fn feature_pick(&mut self, feature: &Spanned<FeatureRef>, rpy: Option<&Vector>) -> Checked<FeatureRead> {
        let r = &feature.node;
        let turn = rpy.map_or(Ok([0.0; 3]), |v| self.vec3(v, Dimension::Angle, "rpy"));
        let (part, shape) = self.mesh_workpiece(&r.workpiece)?;
        let turn = turn?;
        let near = match &r.pick {
            FeaturePick::Near(v) => Some((self.vec3(v, Dimension::Length, "a point near the feature")?, v.span)),
            FeaturePick::Number(_) => None,
        };
        Ok(FeatureRead {
            part,
            shape,
            turn: Isometry3::from_parts(Translation3::identity(), rpy_rotation(&turn)),
            near,
        })
    }

    /// The frame a tool follows a straight edge in, part frame (see [`edge_frame`]).
    pub(super) fn edge_pose(
        &mut self,
        f: &Spanned<FeatureRef>,
        shape: &MeshShape,
        e: &FeatureEdge,
    ) -> Checked<Isometry3<f64>> {
        let bent = straightness(e);
        if bent > MAX_STRAIGHTNESS {
            let what = if e.closed { "a closed loop" } else { "curved" };
            return Err(self.error(
                Diagnostic::error(
                    Code::E089,
                    f.span,
                    format!("edge {} of `{}` is {what}: a frame on an edge needs a straight one", e.number, f.node.workpiece.node),
                )
                .label(format!("{:.1} mm long, {} points", e.length * 1e3, e.points.len()))
                .help(format!(
                    "a task frame that turns along a curved edge is not built yet; pick a straight edge (`tactus mesh {}` marks them `line`), or follow this one with `edge through (…)` in a frame of your own",
                    shape.file
                )),
            ));
        }
        let Some((origin, [x, y, z])) = edge_frame(e) else {
            return Err(self.error(
                Diagnostic::error(
                    Code::E089,
                    f.span,
                    format!(
                        "edge {} of `{}` has no side to press from: its faces' normals cancel",
                        e.number, f.node.workpiece.node
                    ),
                )
                .label("a knife edge"),
            ));
        };
        Ok(pose_from_axes(origin, x, y, z))
    }
}

/// What a feature reference places (see [`Checker::feature_place`]).
/// A mesh feature reference read, not yet picked ([`Checker::feature_pick`]).
pub(super) struct FeatureRead {
    /// The workpiece's nominal pose, world, and its mesh.
    pub part: Isometry3<f64>,
    pub shape: MeshShape,
    /// The reference's `rpy`, a rotation in the feature's frame.
    pub turn: Isometry3<f64>,
    /// The point near the feature, m, part frame, and where it is written.
    pub near: Option<([f64; 3], Span)>,
}

pub(super) struct FeaturePlace {
    pub world: Isometry3<f64>,
    pub edge_length: Option<f64>,
    pub face: Option<OnFace>,
}

/// A frame on a mesh face: the workpiece and the frame in the part's frame, so that a path
/// in the frame can be laid onto the face.
#[derive(Clone, Debug)]
pub(super) struct OnFace {
    pub workpiece: String,
    pub local: Isometry3<f64>,
}

/// A frame from its origin and axes (the columns of its rotation).
fn pose_from_axes(origin: [f64; 3], x: [f64; 3], y: [f64; 3], z: [f64; 3]) -> Isometry3<f64> {
    let m = Matrix3::new(x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]);
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m));
    Isometry3::from_parts(Translation3::new(origin[0], origin[1], origin[2]), r)
}

/// The frame on the face nearest `p` (part frame): origin at the nearest surface point,
/// z into the part along the normal a path has there (`Surface::nearest`: smoothed across
/// a tessellated curve, never across a sharp edge), x the part's x laid into the tangent
/// plane (its y if x is the normal). Also how far `p` is from it, m (a `near` point farther than [`MAX_NEAR_DISTANCE`] picks
/// no face: it would lay a path on whatever surface happens to be nearest).
fn face_pose(shape: &MeshShape, p: [f64; 3]) -> (Isometry3<f64>, f64) {
    use crate::geometry::mesh::{cross, dot, mul, normalize, sub};
    let surface = crate::geometry::surface::Surface::new(&shape.mesh, shape.sharp_deg);
    let (point, n) = surface.nearest(p).map_or((p, [0.0, 0.0, 1.0]), |s| (s.point, s.normal));
    let away = dot(sub(point, p), sub(point, p)).sqrt();
    let z = mul(n, -1.0);
    let mut x = sub([1.0, 0.0, 0.0], mul(z, z[0]));
    if dot(x, x) < 1e-6 {
        x = sub([0.0, 1.0, 0.0], mul(z, z[1]));
    }
    let x = normalize(x);
    let y = cross(z, x);
    (pose_from_axes(point, x, y, z), away)
}
