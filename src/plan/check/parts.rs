//! The tool and workpiece declarations: their clauses, shapes, sizes (with the unit-slip
//! warning of E052) and deviations. Split from `decl` (the task, the arm, frames, poses and
//! the start), which calls them in its order of declarations.

use super::{rpy_rotation, Checker};
use super::{
    MAX_DEVIATION_OFFSET, MAX_DEVIATION_TILT, MAX_TOOL_MASS, MAX_TOOL_SIZE, MAX_WORKPIECE_SIZE, MIN_PLAUSIBLE_TOOL,
};
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::step::*;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Translation3};

/// A `tool … { }` block's clauses, each at most once.
#[derive(Default)]
struct ToolClauses<'a> {
    mass: Option<Spanned<&'a Quantity>>,
    tcp: Option<Spanned<(&'a Vector, Option<&'a Vector>)>>,
    shape: Option<Spanned<&'a Shape>>,
    compliance: Option<Spanned<(&'a Quantity, Option<&'a Quantity>)>>,
}

/// A `workpiece … { }` block's clauses, each at most once.
#[derive(Default)]
struct WorkpieceClauses<'a> {
    friction: Option<Spanned<&'a Quantity>>,
    deviation: Option<Spanned<&'a [Spanned<Deviation>]>>,
    edges: Option<Spanned<(Cmp, &'a Quantity)>>,
    collision: Option<Spanned<&'a Quantity>>,
}

impl Checker<'_> {
    fn tool_clauses<'c>(&mut self, t: &'c ToolDecl) -> ToolClauses<'c> {
        let mut c = ToolClauses::default();
        for cl in &t.clauses {
            match &cl.node {
                ToolClause::Mass(q) => self.once(&mut c.mass, "mass", q, cl.span),
                ToolClause::Tcp { position, rpy } => self.once(&mut c.tcp, "tcp", (position, rpy.as_ref()), cl.span),
                ToolClause::Shape(s) => self.once(&mut c.shape, "shape", s, cl.span),
                ToolClause::Compliance { stiffness, damping } => {
                    self.once(&mut c.compliance, "compliance", (stiffness, damping.as_ref()), cl.span)
                }
            }
        }
        c
    }

    pub(super) fn tool_decl(&mut self, t: &ToolDecl, span: Span) {
        if self.tool.is_some() {
            self.error(
                Diagnostic::error(Code::E023, span, "a second `tool` is declared")
                    .label("one tool per script")
                    .help("keep one `tool`; change tools in another script"),
            );
            return;
        }
        self.arm_declared.push(("tool", span));
        match self.tool_spec(t) {
            Ok(tool) => {
                // The default gains follow the tool (docs/method.md §11.13); `set gains`
                // and a step's `gains` apply over them.
                self.gains = Gains::for_tool(&tool);
                self.tool = Some(tool);
            }
            Err(proof) => self.missing_arm = Some(proof),
        }
    }

    /// The tool from its block: `mass` and `shape` are required, `tcp` defaults to the
    /// flange, `compliance` to the default pad.
    fn tool_spec(&mut self, t: &ToolDecl) -> Checked<ToolSpec> {
        let c = self.tool_clauses(t);
        let mass = c
            .mass
            .map(|q| self.positive_at_most(q.node, Dimension::Mass, "a tool mass", MAX_TOOL_MASS));
        let tcp = c.tcp.map_or(Ok(Isometry3::identity()), |p| {
            let (position, rpy) = p.node;
            let tcp = self.placement(position, rpy, "a tool centre point")?;
            self.at_most(
                tcp.translation.vector.norm(),
                MAX_TOOL_SIZE,
                position.span,
                "a TCP offset",
            )?;
            let offset = tcp.translation.vector.norm();
            if offset > 0.0 && offset < MIN_PLAUSIBLE_TOOL {
                self.unit_slip(position.span, "the tool centre point", offset);
            }
            Ok(tcp)
        });
        let shape = c.shape.map(|s| {
            let shape = self.shape(s.node)?;
            self.shape_size(&shape, s.span, "a tool size", MAX_TOOL_SIZE)?;
            let largest = match &shape {
                ShapeSpec::Box { size } => size.iter().copied().fold(0.0, f64::max),
                ShapeSpec::Cylinder { radius, length } => radius.max(*length),
                ShapeSpec::Sphere { radius } => *radius,
                ShapeSpec::Mesh(_) => shape.largest(),
            };
            if largest < MIN_PLAUSIBLE_TOOL {
                self.unit_slip(s.span, "the tool shape", largest);
            }
            Ok(shape)
        });
        let compliance = c.compliance.map_or(Ok(DEFAULT_COMPLIANCE), |clause| {
            let (stiffness, damping) = clause.node;
            let k = self.positive(stiffness, Dimension::LinearStiffness, "stiffness");
            let d = damping.map_or(Ok(DEFAULT_COMPLIANCE.damping), |d| {
                self.non_negative(d, Dimension::LinearDamping, "damping")
            });
            Ok(Compliance {
                stiffness: k?,
                damping: d?,
            })
        });
        let mass = self.required(mass, || tool_needs(t, "mass", "`mass 0.15 kg`"));
        let shape = self.required(shape, || tool_needs(t, "shape", "`shape box (0.12, 0.05, 0.03) m`"));
        Ok(ToolSpec {
            name: t.name.node.clone(),
            mass: mass.and_then(|mass| mass)?,
            tcp: to_pose(&tcp?),
            shape: shape.and_then(|shape| shape)?,
            compliance: compliance?,
        })
    }

    /// E052: a tool dimension below [`MIN_PLAUSIBLE_TOOL`], most likely `mm` written where
    /// metres were meant (a tool 1000× too small; 1000× too large is E037 already).
    fn unit_slip(&mut self, span: Span, what: &str, size: f64) {
        let text = self.source.slice(span).to_string();
        self.diags.warn(
            Diagnostic::warning(
                Code::E052,
                span,
                format!(
                    "{what} is {:.3} mm from the flange or across: smaller than any real tool",
                    size * 1e3
                ),
            )
            .label(format!("`{text}`: under 1 mm"))
            .help(
                "a unit slip? `0.045 mm` is 45 µm; write the numbers in `m` (`(0, 0, 0.045) m`) or in `mm` \
                 (`(0, 0, 45) mm`)",
            ),
        );
    }

    /// Every dimension of a shape at most `max` (m).
    fn shape_size(&mut self, shape: &ShapeSpec, span: Span, what: &str, max: f64) -> Checked<()> {
        let largest = match shape {
            ShapeSpec::Box { size } => size.iter().copied().fold(0.0, f64::max),
            ShapeSpec::Cylinder { radius, length } => radius.max(*length),
            ShapeSpec::Sphere { radius } => *radius,
            ShapeSpec::Mesh(_) => shape.largest(),
        };
        self.at_most(largest, max, span, what).map(|_| ())
    }

    fn shape(&mut self, s: &Shape) -> Checked<ShapeSpec> {
        match s {
            Shape::Box(v) => {
                let size = self.vec3(v, Dimension::Length, "a box size")?;
                if size.iter().any(|x| *x <= 0.0) {
                    return Err(self.error(
                        Diagnostic::error(Code::E037, v.span, "box sizes must be positive")
                            .label("a side is zero or negative"),
                    ));
                }
                Ok(ShapeSpec::Box { size })
            }
            Shape::Cylinder { radius, length } => {
                let r = self.positive(radius, Dimension::Length, "radius");
                let l = self.positive(length, Dimension::Length, "length");
                Ok(ShapeSpec::Cylinder { radius: r?, length: l? })
            }
            Shape::Sphere { radius } => Ok(ShapeSpec::Sphere {
                radius: self.positive(radius, Dimension::Length, "radius")?,
            }),
            Shape::Plate { size, thickness } => {
                let s = self.array::<2>(size, Dimension::Length, "a plate size (length, width)");
                let t = self.positive(thickness, Dimension::Length, "thickness");
                let (s, t) = (s?, t?);
                if s.iter().any(|x| *x <= 0.0) {
                    return Err(self.error(
                        Diagnostic::error(Code::E037, size.span, "plate sizes must be positive")
                            .label("a side is zero or negative"),
                    ));
                }
                Ok(ShapeSpec::Box { size: [s[0], s[1], t] })
            }
            // Only a workpiece can be a mesh (the grammar has no mesh tool); see `mesh_shape`.
            Shape::Mesh { file, .. } => Err(self
                .error(Diagnostic::error(Code::E043, file.span, "only a workpiece can be a mesh").label("not here"))),
        }
    }

    // ------------------------------------------------------------ the scene
    fn workpiece_clauses<'c>(&mut self, w: &'c WorkpieceDecl) -> WorkpieceClauses<'c> {
        let mut c = WorkpieceClauses::default();
        for cl in &w.clauses {
            match &cl.node {
                WorkpieceClause::Friction(q) => self.once(&mut c.friction, "friction", q, cl.span),
                WorkpieceClause::Deviation(list) => self.once(&mut c.deviation, "deviation", list.as_slice(), cl.span),
                WorkpieceClause::Edges { cmp, angle } => self.once(&mut c.edges, "edges", (*cmp, angle), cl.span),
                WorkpieceClause::CollisionTolerance(q) => self.once(&mut c.collision, "collision", q, cl.span),
            }
        }
        c
    }

    pub(super) fn workpiece_decl(&mut self, w: &WorkpieceDecl) -> Checked<WorkpieceSpec> {
        let c = self.workpiece_clauses(w);
        let shape = match &w.shape.node {
            Shape::Mesh { file, units } => self.mesh_shape(
                file,
                units.as_ref(),
                c.edges.as_ref().map(|e| e.node),
                c.collision.as_ref().map(|e| e.node),
                w.shape.span,
            ),
            s => {
                if let Some(e) = &c.edges {
                    self.error(
                        Diagnostic::error(Code::E043, e.span, "`edges` belongs to a mesh workpiece")
                            .label("this workpiece is a box, plate or cylinder")
                            .help("its edges are not numbered; declare the part `mesh \"FILE\" units mm`"),
                    );
                }
                if let Some(e) = &c.collision {
                    self.error(
                        Diagnostic::error(Code::E043, e.span, "`collision tolerance` belongs to a mesh workpiece")
                            .label("this workpiece is a box, plate or cylinder")
                            .help("a box, plate or cylinder collides as its exact shape"),
                    );
                }
                self.shape(s).and_then(|shape| {
                    self.shape_size(&shape, w.shape.span, "a workpiece size", MAX_WORKPIECE_SIZE)?;
                    Ok(shape)
                })
            }
        };
        let frame = self.frame(&w.frame);
        // A workpiece's own friction overrides the script's (a sensed one has no number).
        let default_mu = match self.friction {
            FrictionModel::Fixed { mu } => mu,
            FrictionModel::Sensor => DEFAULT_FRICTION,
        };
        let friction = c.friction.map_or(Ok(default_mu), |q| {
            self.plain(q.node, "a friction coefficient", (0.0, 2.0))
        });
        let deviation = c
            .deviation
            .map_or(Ok(DeviationSpec::default()), |d| self.deviation(d.node));
        let (shape, frame, friction, deviation) = (shape?, frame?, friction?, deviation?);
        let dev = Isometry3::from_parts(
            Translation3::new(deviation.offset[0], deviation.offset[1], deviation.offset[2]),
            rpy_rotation(&deviation.tilt),
        );
        Ok(WorkpieceSpec {
            name: w.name.node.clone(),
            shape,
            frame: w.frame.node.clone(),
            nominal: to_pose(&frame),
            actual: to_pose(&(frame * dev)),
            friction,
            deviation,
        })
    }

    /// How the real part differs from the declared one; repeated tilts and offsets add up.
    fn deviation(&mut self, list: &[Spanned<Deviation>]) -> Checked<DeviationSpec> {
        let mut deviation = DeviationSpec::default();
        let mut checked = Ok(());
        for d in list {
            let (value, slot) = match &d.node {
                Deviation::Tilt { angle, about } => (
                    self.quantity(angle, Dimension::Angle),
                    &mut deviation.tilt[about.index()],
                ),
                Deviation::Offset { distance, along } => (
                    self.quantity(distance, Dimension::Length),
                    &mut deviation.offset[along.index()],
                ),
            };
            let (max, what) = match &d.node {
                Deviation::Tilt { .. } => (MAX_DEVIATION_TILT, "a deviation tilt"),
                Deviation::Offset { .. } => (MAX_DEVIATION_OFFSET, "a deviation offset"),
            };
            match value {
                Ok(v) if (*slot + v).abs() > max => {
                    checked = self.at_most(*slot + v, max, d.span, what).map(|_| ());
                }
                Ok(v) => *slot += v,
                Err(proof) => checked = Err(proof),
            }
        }
        checked.map(|()| deviation)
    }
}

fn tool_needs(t: &ToolDecl, key: &str, example: &str) -> Diagnostic {
    Diagnostic::error(
        Code::E036,
        t.name.span,
        format!("tool `{}` has no `{key}`", t.name.node),
    )
    .label(format!("needs a `{key}` clause"))
    .help(format!("add {example}"))
}
