//! Declarations: robot, tool, frame, workpiece, friction, named poses and the start.

use super::builder::Builder;
use super::recovery::{Block, ROBOT_CLAUSES, TOOL_CLAUSES, WORKPIECE_CLAUSES};
use super::Rule;
use crate::diag::Checked;
use crate::syntax::ast::*;
use pest::iterators::Pair;

impl<'a> Builder<'a> {
    /// `robot_decl = { "robot" ~ name ~ "from" ~ string ~ robot_block? }`
    pub(super) fn robot(&self, p: Pair<'a, Rule>) -> Checked<RobotDecl> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::name)?);
        let urdf = self.string(c.expect(Rule::string)?)?;
        let clauses = match c.optional(Rule::robot_block) {
            Some(block) => {
                let block_of = Block {
                    name: "robot",
                    span,
                    clauses: ROBOT_CLAUSES,
                };
                self.block_clauses(block.into_inner(), &block_of, Self::robot_clause)?
            }
            None => Vec::new(),
        };
        c.finish()?;
        Ok(RobotDecl { name, urdf, clauses })
    }

    /// `robot_clause`: `tip`, `armature`, `damping`.
    fn robot_clause(&self, p: Pair<'a, Rule>) -> Checked<RobotClause> {
        Ok(match p.as_rule() {
            Rule::tip_clause => RobotClause::Tip(self.string(self.only(p, Rule::string)?)?),
            Rule::armature_clause => RobotClause::Armature(self.vector_of(p)?),
            Rule::joint_damping_clause => RobotClause::Damping(self.vector_of(p)?),
            _ => return Err(self.unexpected(&p, "a `robot_clause`")),
        })
    }

    /// `tool_decl = { "tool" ~ name ~ "{" ~ (tool_clause ~ clause_sep)* ~ block_close }`
    pub(super) fn tool(&self, p: Pair<'a, Rule>) -> Checked<ToolDecl> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::name)?);
        let block = Block {
            name: "tool",
            span,
            clauses: TOOL_CLAUSES,
        };
        let clauses = self.block_clauses(c.rest(), &block, Self::tool_clause)?;
        Ok(ToolDecl { name, clauses })
    }

    /// `tool_clause`: `mass`, `tcp`, `shape`, `compliance`.
    fn tool_clause(&self, p: Pair<'a, Rule>) -> Checked<ToolClause> {
        Ok(match p.as_rule() {
            Rule::mass_clause => ToolClause::Mass(self.quantity_of(p)?),
            Rule::tcp_clause => self.tcp(p)?,
            Rule::shape_clause => ToolClause::Shape(self.shape(self.only_choice(p, "a `shape`")?)?.node),
            Rule::compliance_clause => self.compliance(p)?,
            _ => return Err(self.unexpected(&p, "a `tool_clause`")),
        })
    }

    /// `tcp_clause = { "tcp" ~ vector ~ rpy? }`
    fn tcp(&self, p: Pair<'a, Rule>) -> Checked<ToolClause> {
        let mut c = self.children(p);
        let position = self.vector(c.expect(Rule::vector)?)?;
        let rpy = c.optional(Rule::rpy).map(|r| self.rpy(r)).transpose()?;
        c.finish()?;
        Ok(ToolClause::Tcp { position, rpy })
    }

    /// `compliance_clause = { "compliance" ~ "stiffness" ~ quantity ~ ("damping" ~ quantity)? }`
    fn compliance(&self, p: Pair<'a, Rule>) -> Checked<ToolClause> {
        let mut c = self.children(p);
        let stiffness = self.quantity(c.expect(Rule::quantity)?)?;
        let damping = c.optional(Rule::quantity).map(|d| self.quantity(d)).transpose()?;
        c.finish()?;
        Ok(ToolClause::Compliance { stiffness, damping })
    }

    /// `shape` and `workpiece_shape`: box, cylinder, sphere, plate.
    fn shape(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Shape>> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let shape = match c.rule() {
            Rule::shape_box => Shape::Box(self.vector(c.expect(Rule::vector)?)?),
            Rule::shape_cylinder => Shape::Cylinder {
                radius: self.quantity(c.expect(Rule::quantity)?)?,
                length: self.quantity(c.expect(Rule::quantity)?)?,
            },
            Rule::shape_sphere => Shape::Sphere {
                radius: self.quantity(c.expect(Rule::quantity)?)?,
            },
            Rule::shape_plate => Shape::Plate {
                size: self.vector(c.expect(Rule::vector)?)?,
                thickness: self.quantity(c.expect(Rule::quantity)?)?,
            },
            Rule::shape_mesh => Shape::Mesh {
                file: self.string(c.expect(Rule::string)?)?,
                units: match c.optional(Rule::mesh_units) {
                    Some(u) => Some(self.unit(self.only(u, Rule::unit)?)),
                    None => None,
                },
            },
            _ => return Err(c.unexpected("a `shape`")),
        };
        c.finish()?;
        Ok(Spanned::new(shape, span))
    }

    /// `frame_decl = { "frame" ~ name ~ "at" ~ vector ~ rpy? ~ ("in" ~ name)? }`
    pub(super) fn frame(&self, p: Pair<'a, Rule>) -> Checked<FrameDecl> {
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::name)?);
        let at = self.vector(c.expect(Rule::vector)?)?;
        let rpy = c.optional(Rule::rpy).map(|r| self.rpy(r)).transpose()?;
        let parent = c.next_of(&[Rule::name, Rule::world_frame]).map(|n| self.name(n));
        c.finish()?;
        Ok(FrameDecl { name, at, rpy, parent })
    }

    /// `feature_frame_decl = { "frame" ~ name ~ "at" ~ feature_ref ~ rpy? }`
    pub(super) fn feature_frame(&self, p: Pair<'a, Rule>) -> Checked<FeatureFrameDecl> {
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::name)?);
        let feature = self.feature_ref(c.expect(Rule::feature_ref)?)?;
        let rpy = c.optional(Rule::rpy).map(|r| self.rpy(r)).transpose()?;
        c.finish()?;
        Ok(FeatureFrameDecl { name, feature, rpy })
    }

    /// `feature_ref = { name ~ "." ~ feature_kind ~ "(" ~ (count | near_point) ~ ")" }`
    pub(super) fn feature_ref(&self, p: Pair<'a, Rule>) -> Checked<Spanned<FeatureRef>> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let workpiece = self.name(c.expect(Rule::name)?);
        let kind = match c.expect(Rule::feature_kind)?.as_str() {
            "face" => FeatureKind::Face,
            _ => FeatureKind::Edge,
        };
        let pick = match c.next_of(&[Rule::count, Rule::near_point]) {
            Some(n) if n.as_rule() == Rule::count => FeaturePick::Number(self.count(n)),
            Some(n) => FeaturePick::Near(self.vector(self.only(n, Rule::vector)?)?),
            None => return Err(c.unexpected("an edge number or `near (x, y, z) mm`")),
        };
        c.finish()?;
        Ok(Spanned::new(FeatureRef { workpiece, kind, pick }, span))
    }

    /// `workpiece_decl = { "workpiece" ~ name ~ workpiece_shape ~ "at" ~ name ~
    /// deviation_clause? ~ workpiece_block? }`
    pub(super) fn workpiece(&self, p: Pair<'a, Rule>) -> Checked<WorkpieceDecl> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::name)?);
        let shape = self.shape(c.choice("a `workpiece_shape`")?)?;
        let frame = self.frame_ref(&mut c)?;
        let mut clauses = Vec::new();
        if let Some(d) = c.optional(Rule::deviation_clause) {
            let dspan = self.span(&d);
            clauses.push(Spanned::new(WorkpieceClause::Deviation(self.deviation(d)?), dspan));
        }
        if let Some(block) = c.optional(Rule::workpiece_block) {
            let block_of = Block {
                name: "workpiece",
                span,
                clauses: WORKPIECE_CLAUSES,
            };
            clauses.extend(self.block_clauses(block.into_inner(), &block_of, Self::workpiece_clause)?);
        }
        c.finish()?;
        Ok(WorkpieceDecl {
            name,
            shape,
            frame,
            clauses,
        })
    }

    /// `workpiece_clause`: `friction`, `deviation`.
    fn workpiece_clause(&self, p: Pair<'a, Rule>) -> Checked<WorkpieceClause> {
        Ok(match p.as_rule() {
            Rule::workpiece_friction => WorkpieceClause::Friction(self.coefficient(self.only(p, Rule::number)?)),
            Rule::deviation_clause => WorkpieceClause::Deviation(self.deviation(p)?),
            Rule::workpiece_edges => {
                let mut c = self.children(p);
                let cmp = self.cmp(c.expect(Rule::cmp)?)?;
                let angle = self.quantity(c.expect(Rule::quantity)?)?;
                c.finish()?;
                WorkpieceClause::Edges { cmp, angle }
            }
            Rule::workpiece_collision => {
                WorkpieceClause::CollisionTolerance(self.quantity(self.only(p, Rule::quantity)?)?)
            }
            _ => return Err(self.unexpected(&p, "a `workpiece_clause`")),
        })
    }

    /// `deviation_clause = { "deviation" ~ deviation_item ~ ("," ~ deviation_item)* }`
    fn deviation(&self, p: Pair<'a, Rule>) -> Checked<Vec<Spanned<Deviation>>> {
        p.into_inner().map(|d| self.deviation_item(d)).collect()
    }

    /// `deviation_item`: `tilt ANGLE about AXIS` or `offset DISTANCE (along AXIS)?`.
    fn deviation_item(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Deviation>> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let deviation = match c.rule() {
            Rule::deviation_tilt => {
                let mut angle = self.quantity(c.expect(Rule::quantity)?)?;
                let about = match c.next_of(&[Rule::direction, Rule::axis]) {
                    Some(p) => self.signed_axis(p, &mut angle)?,
                    None => return Err(c.unexpected("an axis")),
                };
                Deviation::Tilt { angle, about }
            }
            Rule::deviation_offset => {
                let mut distance = self.quantity(c.expect(Rule::quantity)?)?;
                let along = match c.next_of(&[Rule::direction, Rule::axis]) {
                    Some(p) => self.signed_axis(p, &mut distance)?,
                    None => Axis::Z,
                };
                Deviation::Offset { distance, along }
            }
            _ => return Err(c.unexpected("a `deviation_item`")),
        };
        c.finish()?;
        Ok(Spanned::new(deviation, span))
    }

    /// The axis of `about x` / `along -z`; a sign turns `value` over (`1.5 mm along -z` is
    /// `-1.5 mm along z`).
    fn signed_axis(&self, p: Pair<'a, Rule>, value: &mut Quantity) -> Checked<Axis> {
        if p.as_rule() == Rule::direction {
            let d = self.direction(p)?.node;
            value.value *= d.sign;
            return Ok(d.axis);
        }
        Ok(self.axis(p)?.node)
    }

    /// `friction_value`: `sensor` or a fixed coefficient.
    pub(super) fn friction_value(&self, p: Pair<'a, Rule>) -> Checked<FrictionSpec> {
        match p.as_rule() {
            Rule::friction_sensor => Ok(FrictionSpec::Sensor),
            Rule::number => Ok(FrictionSpec::Fixed(self.coefficient(p))),
            _ => Err(self.unexpected(&p, "a `friction_value`")),
        }
    }

    /// A friction coefficient: a bare number, kept as a dimensionless quantity.
    fn coefficient(&self, number: Pair<'a, Rule>) -> Quantity {
        Quantity {
            value: self.number(&number),
            unit: None,
            span: self.span(&number),
        }
    }

    /// `pose_decl = { name ~ "=" ~ pose_expr }`
    pub(super) fn pose_decl(&self, p: Pair<'a, Rule>) -> Checked<PoseDecl> {
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::name)?);
        let target = self.target(c.choice("a `pose_expr`")?)?.node;
        c.finish()?;
        Ok(PoseDecl { name, target })
    }

    /// `start_decl = { start_kw ~ target }`
    pub(super) fn start_decl(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Target>> {
        let mut c = self.children(p);
        c.expect(Rule::start_kw)?;
        let target = self.target(c.choice("a `target`")?)?;
        c.finish()?;
        Ok(target)
    }

    /// `target`: `joints (…)`, `pose in FRAME (…)`, or the name of a pose (`pose NAME` or `NAME`).
    pub(super) fn target(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Target>> {
        let span = self.span(&p);
        let target = match p.as_rule() {
            Rule::joints_expr => Target::Joints(self.vector_of(p)?),
            Rule::pose_in => self.pose_in(p)?,
            Rule::name => Target::Named(self.name(p)),
            Rule::pose_named => {
                let mut c = self.children(p);
                let name = self.name(c.expect(Rule::name)?);
                c.finish()?;
                Target::Named(name)
            }
            _ => return Err(self.unexpected(&p, "a `target`")),
        };
        Ok(Spanned::new(target, span))
    }

    /// `pose_in = { "pose" ~ "in" ~ name ~ vector ~ rpy? }`
    fn pose_in(&self, p: Pair<'a, Rule>) -> Checked<Target> {
        let mut c = self.children(p);
        let frame = self.frame_ref(&mut c)?;
        let position = self.vector(c.expect(Rule::vector)?)?;
        let rpy = c.optional(Rule::rpy).map(|r| self.rpy(r)).transpose()?;
        c.finish()?;
        Ok(Target::Pose { frame, position, rpy })
    }
}
