//! AST → Plan: resolve names and frames, check units and contradictions, derive the
//! switching matrices, expand paths. Every problem is collected; none stops the check.

// Joint-indexed loops over parallel arrays mirror the equations (τ_i, a_i, o_i …).
#![allow(clippy::needless_range_loop)]

use super::load::Loader;
use super::step::*;
use crate::diag::{did_you_mean, Code, Diagnostic, SourceFile, Span};
use crate::robot::RobotModel;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// Longest chord of a discretised spiral, m.
const SPIRAL_CHORD: f64 = 0.005;
/// Most waypoints one path may expand to.
const MAX_WAYPOINTS: usize = 100_000;

/// Where the TCP nominally is between steps (world frame), for zero-length and reach checks.
#[derive(Clone, Copy)]
struct Cursor {
    pose: Isometry3<f64>,
}

enum PoseValue {
    Joints(Vec<f64>),
    World(Isometry3<f64>),
}

struct Robot {
    spec: RobotSpec,
    model: RobotModel,
}

pub struct Checker<'a> {
    source: &'a SourceFile,
    loader: &'a dyn Loader,
    diags: Vec<Diagnostic>,
    task: Option<String>,
    robot: Option<Robot>,
    tool: Option<ToolSpec>,
    frames: HashMap<String, (Isometry3<f64>, Span)>,
    frame_order: Vec<String>,
    poses: HashMap<String, (PoseValue, Span)>,
    workpieces: Vec<WorkpieceSpec>,
    friction: FrictionModel,
    policy: Policy,
    gains: Gains,
    cursor: Option<Cursor>,
    /// Direction of the last approach (world), the default retreat direction is its opposite.
    last_approach: Option<Vector3<f64>>,
    missing_decl_reported: bool,
    expectations: Vec<ExpectationSpec>,
}

/// Check a parsed program. Returns the plan when there is no error, and all diagnostics.
pub fn check(source: &SourceFile, program: &Program, loader: &dyn Loader) -> (Option<Plan>, Vec<Diagnostic>) {
    let mut c = Checker {
        source,
        loader,
        diags: Vec::new(),
        task: None,
        robot: None,
        tool: None,
        frames: HashMap::new(),
        frame_order: Vec::new(),
        poses: HashMap::new(),
        workpieces: Vec::new(),
        friction: FrictionModel::Fixed { mu: DEFAULT_FRICTION },
        policy: Policy::Case1,
        gains: Gains::default(),
        cursor: None,
        last_approach: None,
        missing_decl_reported: false,
        expectations: Vec::new(),
    };
    c.declarations(&program.items);
    let steps = c.commands(&program.items, true);
    if c.robot.is_none() && !c.missing_decl_reported {
        c.error(
            Diagnostic::error(Code::E024, Span::new(0, 0), "no `robot` is declared")
                .label("the script starts here")
                .help("declare the arm, e.g. `robot rpy6 from \"robots/rpy6.urdf\"`"),
        );
    } else if c.tool.is_none() && !c.missing_decl_reported {
        c.error(
            Diagnostic::error(Code::E024, Span::new(0, 0), "no `tool` is declared")
                .label("the script starts here")
                .help("declare the tool: `tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }`"),
        );
    }
    let mut diags = c.diags;
    diags.sort_by_key(|d| (d.span.start, d.span.end));
    if diags.iter().any(|d| d.is_error()) {
        return (None, diags);
    }
    let (Some(robot), Some(tool)) = (c.robot, c.tool) else {
        return (None, diags);
    };
    let frames = c
        .frame_order
        .iter()
        .filter_map(|n| {
            c.frames.get(n).map(|(p, _)| NamedFrame {
                name: n.clone(),
                pose: to_pose(p),
            })
        })
        .collect();
    let plan = Plan {
        task: c.task.unwrap_or_default(),
        source: source.name.clone(),
        robot: robot.spec,
        tool,
        frames,
        workpieces: c.workpieces,
        friction: c.friction,
        steps,
        expectations: c.expectations,
    };
    (Some(plan), diags)
}

fn rpy_rotation(v: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(v[0], v[1], v[2])
}

impl Checker<'_> {
    fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn source_ref(&self, span: Span) -> SourceRef {
        let (line, column) = self.source.line_col(span.start);
        SourceRef {
            start: span.start,
            end: span.end,
            line,
            column,
        }
    }

    // ------------------------------------------------------------ values with units
    /// A quantity of the given dimension in SI, or a diagnostic.
    fn quantity(&mut self, q: &Quantity, dim: Dimension) -> Option<f64> {
        if q.value.is_nan() && q.unit.as_ref().is_none_or(|u| u.def.is_some()) {
            return None; // the number itself was reported
        }
        let unit = match &q.unit {
            None => {
                self.error(
                    Diagnostic::error(
                        Code::E004,
                        q.span,
                        format!("missing unit: this {} needs one", dim.noun()),
                    )
                    .label(format!("expected a {} unit after this number", dim.noun()))
                    .help(format!("write the unit, such as {}", dim.examples())),
                );
                return None;
            }
            Some(u) => u,
        };
        let def = unit.def?; // unknown unit, already reported
        if def.dimension != dim {
            self.error(
                Diagnostic::error(
                    Code::E020,
                    unit.span,
                    format!("expected a {} unit, found `{}`", dim.noun(), unit.text),
                )
                .label(format!("`{}` is a {} unit", unit.text, def.dimension.noun()))
                .help(format!(
                    "expected a {} unit such as {}, found `{}`",
                    dim.noun(),
                    dim.examples(),
                    unit.text
                )),
            );
            return None;
        }
        if q.value.is_nan() {
            return None;
        }
        Some(q.value)
    }

    fn positive(&mut self, q: &Quantity, dim: Dimension, what: &str) -> Option<f64> {
        let v = self.quantity(q, dim)?;
        if v <= 0.0 {
            self.error(
                Diagnostic::error(Code::E032, q.span, format!("{what} must be positive"))
                    .label(format!("{what} of {}", self.source.slice(q.span)))
                    .help(format!("give a {what} greater than zero")),
            );
            return None;
        }
        Some(v)
    }

    fn non_negative(&mut self, q: &Quantity, dim: Dimension, what: &str) -> Option<f64> {
        let v = self.quantity(q, dim)?;
        if v < 0.0 {
            self.error(
                Diagnostic::error(Code::E032, q.span, format!("{what} must not be negative"))
                    .label("negative")
                    .help(format!("give a {what} of zero or more")),
            );
            return None;
        }
        Some(v)
    }

    /// A dimensionless number such as a friction coefficient or an integral gain.
    fn plain(&mut self, q: &Quantity, what: &str, range: (f64, f64)) -> Option<f64> {
        if let Some(u) = &q.unit {
            self.error(
                Diagnostic::error(Code::E020, u.span, format!("{what} has no unit, found `{}`", u.text))
                    .label("remove this unit")
                    .help(format!("{what} is a plain number")),
            );
            return None;
        }
        if q.value.is_nan() {
            return None;
        }
        if q.value < range.0 || q.value > range.1 {
            self.error(
                Diagnostic::error(Code::E037, q.span, format!("{what} {} is out of range", q.value))
                    .label(format!("expected {} to {}", range.0, range.1))
                    .help(format!("{what} lies between {} and {}", range.0, range.1)),
            );
            return None;
        }
        Some(q.value)
    }

    fn vector(&mut self, v: &Vector, dim: Dimension, n: usize, what: &str) -> Option<Vec<f64>> {
        if v.values.len() != n {
            self.error(
                Diagnostic::error(
                    Code::E028,
                    v.span,
                    format!("{what} needs {n} components, found {}", v.values.len()),
                )
                .label(format!(
                    "{} component{}",
                    v.values.len(),
                    if v.values.len() == 1 { "" } else { "s" }
                ))
                .help(format!("write {n} values in `( … )`")),
            );
            return None;
        }
        let q = Quantity {
            value: if v.values.iter().any(|x| x.is_nan()) {
                f64::NAN
            } else {
                0.0
            },
            unit: v.unit.clone(),
            span: v.span,
        };
        self.quantity(&q, dim)?;
        Some(v.values.clone())
    }

    fn vec3(&mut self, v: &Vector, dim: Dimension, what: &str) -> Option<[f64; 3]> {
        let x = self.vector(v, dim, 3, what)?;
        Some([x[0], x[1], x[2]])
    }

    fn duplicate(&mut self, seen: &mut HashMap<&'static str, Span>, key: &'static str, span: Span) -> bool {
        if let Some(first) = seen.get(key) {
            let first = *first;
            self.error(
                Diagnostic::error(Code::E035, span, format!("`{key}` is given twice"))
                    .label("second time")
                    .with_secondary(first, "first given here")
                    .help("keep one of them"),
            );
            true
        } else {
            seen.insert(key, span);
            false
        }
    }

    fn frame(&mut self, name: &Name) -> Option<Isometry3<f64>> {
        if let Some((p, _)) = self.frames.get(&name.node) {
            return Some(*p);
        }
        if self.poses.contains_key(&name.node) {
            self.error(
                Diagnostic::error(Code::E026, name.span, format!("`{}` is a pose, not a frame", name.node))
                    .label("expected a frame")
                    .help("declare a frame with `frame NAME at (x, y, z) m rpy (r, p, y) deg`"),
            );
            return None;
        }
        let names: Vec<&str> = self.frames.keys().map(String::as_str).chain(["world"]).collect();
        let mut d = Diagnostic::error(Code::E022, name.span, format!("unknown frame `{}`", name.node))
            .label("no frame of this name");
        d = match did_you_mean(&name.node, names) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None => d.help("declare it with `frame NAME at (x, y, z) m rpy (r, p, y) deg`"),
        };
        self.error(d);
        None
    }

    fn require_robot(&mut self, span: Span) -> bool {
        if self.robot.is_some() && self.tool.is_some() {
            return true;
        }
        if !self.missing_decl_reported {
            self.missing_decl_reported = true;
            let what = if self.robot.is_none() { "robot" } else { "tool" };
            self.error(
                Diagnostic::error(
                    Code::E024,
                    span,
                    format!("motion command before any `{what}` is declared"),
                )
                .label(format!("needs a {what}"))
                .help(format!("declare the {what} at the top of the script")),
            );
        }
        false
    }

    // ------------------------------------------------------------ declarations
    fn declarations(&mut self, items: &[Item]) {
        // Frames first, in any order, so that frames may refer to frames declared later.
        let frame_decls: Vec<&FrameDecl> = items
            .iter()
            .filter_map(|i| {
                if let ItemKind::Frame(f) = &i.kind {
                    Some(f)
                } else {
                    None
                }
            })
            .collect();
        self.resolve_frames(&frame_decls);
        for item in items {
            match &item.kind {
                ItemKind::Task(name) => {
                    if self.task.is_some() {
                        self.error(
                            Diagnostic::error(Code::E023, item.span, "the task is named twice")
                                .label("second `task`")
                                .help("keep one `task` line"),
                        );
                    }
                    self.task = Some(name.node.clone());
                }
                ItemKind::Robot(r) => self.robot_decl(r, item.span),
                ItemKind::Tool(t) => self.tool_decl(t, item.span),
                ItemKind::Workpiece(w) => self.workpiece_decl(w),
                ItemKind::Friction(f) => {
                    if let Some(m) = self.friction_spec(f) {
                        self.friction = m;
                    }
                }
                ItemKind::Pose(p) => self.pose_decl(p),
                ItemKind::Repeat { body, .. } => {
                    for inner in body {
                        if is_declaration(&inner.kind) {
                            self.error(
                                Diagnostic::error(
                                    Code::E027,
                                    inner.span,
                                    "declarations belong at the top level, not inside `repeat`",
                                )
                                .label("declared inside a block")
                                .help("move it before the `repeat`"),
                            );
                        }
                    }
                }
                _ => {}
            }
        }
    }

    fn resolve_frames(&mut self, decls: &[&FrameDecl]) {
        let by_name: HashMap<&str, usize> = decls
            .iter()
            .enumerate()
            .map(|(i, d)| (d.name.node.as_str(), i))
            .collect();
        for d in decls {
            if d.name.node == "world" {
                self.error(
                    Diagnostic::error(
                        Code::E023,
                        d.name.span,
                        "`world` is the robot base frame and cannot be redefined",
                    )
                    .label("reserved frame name"),
                );
            }
        }
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for d in decls {
            if let Some(first) = seen.get(d.name.node.as_str()) {
                self.error(
                    Diagnostic::error(
                        Code::E023,
                        d.name.span,
                        format!("frame `{}` is defined twice", d.name.node),
                    )
                    .label("second definition")
                    .with_secondary(*first, "first defined here")
                    .help("give the frames different names"),
                );
            } else {
                seen.insert(&d.name.node, d.name.span);
            }
        }
        // Depth-first resolution with cycle detection.
        let mut state = vec![0u8; decls.len()]; // 0 new, 1 on stack, 2 done
        for i in 0..decls.len() {
            self.resolve_frame(i, decls, &by_name, &mut state);
        }
        self.frames
            .entry("world".into())
            .or_insert((Isometry3::identity(), Span::default()));
        let mut order = Vec::new();
        for d in decls {
            if !order.contains(&d.name.node) && self.frames.contains_key(&d.name.node) {
                order.push(d.name.node.clone());
            }
        }
        self.frame_order = order;
    }

    fn resolve_frame(
        &mut self,
        i: usize,
        decls: &[&FrameDecl],
        by_name: &HashMap<&str, usize>,
        state: &mut Vec<u8>,
    ) -> Option<Isometry3<f64>> {
        let d = decls[i];
        if state[i] == 2 {
            return self.frames.get(&d.name.node).map(|(p, _)| *p);
        }
        if state[i] == 1 {
            self.error(
                Diagnostic::error(
                    Code::E025,
                    d.name.span,
                    format!("frame `{}` is defined in terms of itself", d.name.node),
                )
                .label("part of a cycle of frames")
                .help("one frame of the cycle must be given in `world`"),
            );
            return None;
        }
        state[i] = 1;
        let parent = match &d.parent {
            None => Some(Isometry3::identity()),
            Some(p) if p.node == "world" => Some(Isometry3::identity()),
            Some(p) => match by_name.get(p.node.as_str()) {
                Some(&j) => self.resolve_frame(j, decls, by_name, state),
                None => {
                    let names: Vec<&str> = by_name.keys().copied().chain(["world"]).collect();
                    let mut e = Diagnostic::error(Code::E022, p.span, format!("unknown frame `{}`", p.node))
                        .label("no frame of this name");
                    if let Some(s) = did_you_mean(&p.node, names) {
                        e = e.help(format!("did you mean `{s}`?"));
                    }
                    self.error(e);
                    None
                }
            },
        };
        let at = self.vec3(&d.at, Dimension::Length, "a frame origin");
        let rpy = match &d.rpy {
            Some(v) => self.vec3(v, Dimension::Angle, "rpy"),
            None => Some([0.0; 3]),
        };
        state[i] = 2;
        let (parent, at, rpy) = (parent?, at?, rpy?);
        let local = Isometry3::from_parts(Translation3::new(at[0], at[1], at[2]), rpy_rotation(&rpy));
        let pose = parent * local;
        self.frames.entry(d.name.node.clone()).or_insert((pose, d.name.span));
        Some(pose)
    }

    fn robot_decl(&mut self, r: &RobotDecl, span: Span) {
        if self.robot.is_some() {
            self.error(
                Diagnostic::error(Code::E023, span, "a second `robot` is declared")
                    .label("one arm per script")
                    .help("keep one `robot` line"),
            );
            return;
        }
        let mut tip = None;
        for c in &r.clauses {
            if let RobotClause::Tip(t) = &c.node {
                tip = Some(t.node.clone());
            }
        }
        // Read the file here so that messages name the path as the script wrote it, not
        // where this checkout happens to live.
        let text = match self.loader.read(&r.urdf.node) {
            Ok(t) => t,
            Err(e) => {
                self.error(
                    Diagnostic::error(
                        Code::E040,
                        r.urdf.span,
                        format!("cannot read the URDF `{}`: {e}", r.urdf.node),
                    )
                    .label("this file")
                    .help("the path is relative to the script's folder"),
                );
                self.missing_decl_reported = true;
                return;
            }
        };
        let model = match RobotModel::from_urdf_str(&text, tip.as_deref()) {
            Ok(m) => m,
            Err(e) => {
                self.error(
                    Diagnostic::error(
                        Code::E040,
                        r.urdf.span,
                        format!("robot `{}` cannot be loaded: {e}", r.name.node),
                    )
                    .label("this URDF")
                    .help("the path is relative to the script's folder"),
                );
                // Still mark the robot as present so that every later command does not complain.
                self.missing_decl_reported = true;
                return;
            }
        };
        let n = model.dof();
        let mut armature: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
        let mut damping: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
        for c in &r.clauses {
            match &c.node {
                RobotClause::Armature(v) => {
                    if let Some(a) = self.vector(v, Dimension::Inertia, n, "armature (one value per joint)") {
                        armature = a;
                    }
                }
                RobotClause::Damping(v) => {
                    if let Some(d) = self.vector(v, Dimension::AngularDamping, n, "joint damping (one value per joint)")
                    {
                        damping = d;
                    }
                }
                RobotClause::Tip(_) => {}
            }
        }
        // The model as executed: the script's armature and damping replace the defaults, so
        // the simulator and the controller integrate the same values.
        let mut executed = model.clone();
        for (i, j) in executed.joints.iter_mut().enumerate() {
            j.armature = armature.get(i).copied().unwrap_or(j.armature);
            j.damping = damping.get(i).copied().unwrap_or(j.damping);
        }
        let spec = RobotSpec {
            name: r.name.node.clone(),
            urdf: r.urdf.node.clone(),
            tip: model.tip.clone(),
            joints: model.joints.iter().map(|j| j.name.clone()).collect(),
            armature,
            damping,
            model: executed,
        };
        self.robot = Some(Robot { spec, model });
    }

    fn shape(&mut self, s: &Shape) -> Option<ShapeSpec> {
        match s {
            Shape::Box(v) => {
                let size = self.vec3(v, Dimension::Length, "a box size")?;
                if size.iter().any(|x| *x <= 0.0) {
                    self.error(
                        Diagnostic::error(Code::E037, v.span, "box sizes must be positive")
                            .label("a side is zero or negative"),
                    );
                    return None;
                }
                Some(ShapeSpec::Box { size })
            }
            Shape::Cylinder { radius, length } => {
                let r = self.positive(radius, Dimension::Length, "radius");
                let l = self.positive(length, Dimension::Length, "length");
                Some(ShapeSpec::Cylinder { radius: r?, length: l? })
            }
            Shape::Sphere { radius } => Some(ShapeSpec::Sphere {
                radius: self.positive(radius, Dimension::Length, "radius")?,
            }),
            Shape::Plate { size, thickness } => {
                let s = self.vector(size, Dimension::Length, 2, "a plate size (length, width)");
                let t = self.positive(thickness, Dimension::Length, "thickness");
                let (s, t) = (s?, t?);
                if s.iter().any(|x| *x <= 0.0) {
                    self.error(
                        Diagnostic::error(Code::E037, size.span, "plate sizes must be positive")
                            .label("a side is zero or negative"),
                    );
                    return None;
                }
                Some(ShapeSpec::Box { size: [s[0], s[1], t] })
            }
        }
    }

    fn tool_decl(&mut self, t: &ToolDecl, span: Span) {
        if self.tool.is_some() {
            self.error(
                Diagnostic::error(Code::E023, span, "a second `tool` is declared")
                    .label("one tool per script")
                    .help("keep one `tool`; change tools in another script"),
            );
            return;
        }
        let mut seen = HashMap::new();
        let mut mass = None;
        let mut tcp = Some(Isometry3::identity());
        let mut shape = None;
        let mut compliance = DEFAULT_COMPLIANCE;
        let mut ok = true;
        for c in &t.clauses {
            match &c.node {
                ToolClause::Mass(q) => {
                    if !self.duplicate(&mut seen, "mass", c.span) {
                        mass = self.positive(q, Dimension::Mass, "mass");
                        ok &= mass.is_some();
                    }
                }
                ToolClause::Tcp { position, rpy } => {
                    if !self.duplicate(&mut seen, "tcp", c.span) {
                        let p = self.vec3(position, Dimension::Length, "a tool centre point");
                        let r = match rpy {
                            Some(v) => self.vec3(v, Dimension::Angle, "rpy"),
                            None => Some([0.0; 3]),
                        };
                        tcp = match (p, r) {
                            (Some(p), Some(r)) => Some(Isometry3::from_parts(
                                Translation3::new(p[0], p[1], p[2]),
                                rpy_rotation(&r),
                            )),
                            _ => None,
                        };
                        ok &= tcp.is_some();
                    }
                }
                ToolClause::Shape(s) => {
                    if !self.duplicate(&mut seen, "shape", c.span) {
                        shape = self.shape(s);
                        ok &= shape.is_some();
                    }
                }
                ToolClause::Compliance { stiffness, damping } => {
                    if !self.duplicate(&mut seen, "compliance", c.span) {
                        let k = self.positive(stiffness, Dimension::LinearStiffness, "stiffness");
                        let d = match damping {
                            Some(d) => self.non_negative(d, Dimension::LinearDamping, "damping"),
                            None => Some(DEFAULT_COMPLIANCE.damping),
                        };
                        match (k, d) {
                            (Some(k), Some(d)) => {
                                compliance = Compliance {
                                    stiffness: k,
                                    damping: d,
                                }
                            }
                            _ => ok = false,
                        }
                    }
                }
            }
        }
        for (key, what) in [
            ("mass", "`mass 0.15 kg`"),
            ("shape", "`shape box (0.12, 0.05, 0.03) m`"),
        ] {
            if !seen.contains_key(key) {
                self.error(
                    Diagnostic::error(
                        Code::E036,
                        t.name.span,
                        format!("tool `{}` has no `{key}`", t.name.node),
                    )
                    .label(format!("needs a `{key}` clause"))
                    .help(format!("add {what}")),
                );
                ok = false;
            }
        }
        if let (true, Some(mass), Some(tcp), Some(shape)) = (ok, mass, tcp, shape) {
            self.tool = Some(ToolSpec {
                name: t.name.node.clone(),
                mass,
                tcp: to_pose(&tcp),
                shape,
                compliance,
            });
        } else {
            self.missing_decl_reported = true;
        }
    }

    fn workpiece_decl(&mut self, w: &WorkpieceDecl) {
        let shape = self.shape(&w.shape.node);
        let frame = self.frame(&w.frame);
        let mut friction = match self.friction {
            FrictionModel::Fixed { mu } => mu,
            FrictionModel::Sensor => DEFAULT_FRICTION,
        };
        let mut deviation = DeviationSpec::default();
        let mut seen = HashMap::new();
        for c in &w.clauses {
            match &c.node {
                WorkpieceClause::Friction(q) => {
                    if !self.duplicate(&mut seen, "friction", c.span) {
                        if let Some(m) = self.plain(q, "a friction coefficient", (0.0, 2.0)) {
                            friction = m;
                        }
                    }
                }
                WorkpieceClause::Deviation(list) => {
                    if self.duplicate(&mut seen, "deviation", c.span) {
                        continue;
                    }
                    for d in list {
                        match &d.node {
                            Deviation::Tilt { angle, about } => {
                                if let Some(a) = self.quantity(angle, Dimension::Angle) {
                                    deviation.tilt[about.index()] += a;
                                }
                            }
                            Deviation::Offset { distance, along } => {
                                if let Some(o) = self.quantity(distance, Dimension::Length) {
                                    deviation.offset[along.index()] += o;
                                }
                            }
                        }
                    }
                }
            }
        }
        if let (Some(shape), Some(frame)) = (shape, frame) {
            let dev = Isometry3::from_parts(
                Translation3::new(deviation.offset[0], deviation.offset[1], deviation.offset[2]),
                rpy_rotation(&deviation.tilt),
            );
            self.workpieces.push(WorkpieceSpec {
                name: w.name.node.clone(),
                shape,
                frame: w.frame.node.clone(),
                nominal: to_pose(&frame),
                actual: to_pose(&(frame * dev)),
                friction,
                deviation,
            });
        }
    }

    fn friction_spec(&mut self, f: &FrictionSpec) -> Option<FrictionModel> {
        match f {
            FrictionSpec::Sensor => Some(FrictionModel::Sensor),
            FrictionSpec::Fixed(q) => Some(FrictionModel::Fixed {
                mu: self.plain(q, "a friction coefficient", (0.0, 2.0))?,
            }),
        }
    }

    fn pose_decl(&mut self, p: &PoseDecl) {
        if let Some((_, first)) = self.poses.get(&p.name.node) {
            let first = *first;
            self.error(
                Diagnostic::error(
                    Code::E023,
                    p.name.span,
                    format!("pose `{}` is defined twice", p.name.node),
                )
                .label("second definition")
                .with_secondary(first, "first defined here")
                .help("give the poses different names"),
            );
            return;
        }
        if self.frames.contains_key(&p.name.node) {
            self.error(
                Diagnostic::error(Code::E023, p.name.span, format!("`{}` is already a frame", p.name.node))
                    .label("a pose cannot share a frame's name"),
            );
            return;
        }
        let value = match &p.target {
            Target::Joints(v) => self.joint_target(v).map(PoseValue::Joints),
            Target::Pose { frame, position, rpy } => {
                self.frame_pose(frame, position, rpy.as_ref()).map(PoseValue::World)
            }
            Target::Named(n) => {
                self.error(
                    Diagnostic::error(
                        Code::E001,
                        n.span,
                        "a pose is defined with `joints (…)` or `pose in FRAME (…)`",
                    )
                    .label("expected `joints` or `pose`"),
                );
                None
            }
        };
        if let Some(v) = value {
            self.poses.insert(p.name.node.clone(), (v, p.name.span));
        }
    }

    fn joint_target(&mut self, v: &Vector) -> Option<Vec<f64>> {
        let robot = self.robot.as_ref()?;
        let n = robot.model.dof();
        let q = self.vector(
            v,
            Dimension::Angle,
            n,
            &format!("a joint target of `{}`", robot.spec.name),
        )?;
        let robot = self.robot.as_ref()?;
        let mut bad = Vec::new();
        for (j, qi) in robot.model.joints.iter().zip(&q) {
            if *qi < j.lower - 1e-9 || *qi > j.upper + 1e-9 {
                bad.push(format!(
                    "`{}` = {:.1}° outside [{:.1}°, {:.1}°]",
                    j.name,
                    qi.to_degrees(),
                    j.lower.to_degrees(),
                    j.upper.to_degrees()
                ));
            }
        }
        if !bad.is_empty() {
            self.error(
                Diagnostic::error(Code::E038, v.span, "joint target outside the joint limits")
                    .label(bad.join("; "))
                    .help("`tactus robot info` lists the limits"),
            );
            return None;
        }
        Some(q)
    }

    fn frame_pose(&mut self, frame: &Name, position: &Vector, rpy: Option<&Vector>) -> Option<Isometry3<f64>> {
        let f = self.frame(frame);
        let p = self.vec3(position, Dimension::Length, "a position");
        let r = match rpy {
            Some(v) => self.vec3(v, Dimension::Angle, "rpy"),
            None => Some([0.0; 3]),
        };
        let (f, p, r) = (f?, p?, r?);
        Some(f * Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), rpy_rotation(&r)))
    }

    // ------------------------------------------------------------ commands
    fn commands(&mut self, items: &[Item], top: bool) -> Vec<Step> {
        let mut steps = Vec::new();
        for item in items {
            if let Some(kind) = self.command(item, top) {
                steps.push(Step {
                    span: self.source_ref(item.span),
                    kind,
                });
            }
        }
        steps
    }

    fn command(&mut self, item: &Item, top: bool) -> Option<StepKind> {
        let span = item.span;
        match &item.kind {
            ItemKind::Move(m) => {
                if !self.require_robot(span) {
                    return None;
                }
                self.move_cmd(m)
            }
            ItemKind::Contact(c) => {
                if !self.require_robot(span) {
                    return None;
                }
                self.contact(c)
            }
            ItemKind::Wipe(h) | ItemKind::FollowEdge(h) => {
                if !self.require_robot(span) {
                    return None;
                }
                let kind = if matches!(item.kind, ItemKind::Wipe(_)) {
                    HybridKind::Wipe
                } else {
                    HybridKind::FollowEdge
                };
                self.hybrid(h, kind).map(|h| StepKind::Hybrid(Box::new(h)))
            }
            ItemKind::Retreat(r) => {
                if !self.require_robot(span) {
                    return None;
                }
                self.retreat(r, span)
            }
            ItemKind::Wait(q) => Some(StepKind::Wait {
                duration: self.non_negative(q, Dimension::Time, "a wait")?,
            }),
            ItemKind::ZeroSensor => Some(StepKind::ZeroSensor),
            ItemKind::Set(s) => match s {
                SetCmd::Policy(p) => {
                    let policy = self.policy_name(p)?;
                    self.policy = policy;
                    Some(StepKind::SetPolicy { policy })
                }
                SetCmd::Gains(g) => {
                    let o = self.gains_override(g)?;
                    self.gains = o.apply(&self.gains);
                    Some(StepKind::SetGains { gains: o })
                }
                SetCmd::Friction(f) => {
                    let m = self.friction_spec(f)?;
                    self.friction = m;
                    Some(StepKind::SetFriction { friction: m })
                }
            },
            ItemKind::Repeat { count, body } => {
                if count.node == 0 {
                    self.error(
                        Diagnostic::error(Code::E037, count.span, "`repeat 0` does nothing")
                            .label("count of zero")
                            .help("repeat at least once, or remove the block"),
                    );
                }
                // The nominal cursor after the block is that of one pass.
                let steps = self.commands(body, false);
                Some(StepKind::Repeat {
                    count: count.node,
                    steps,
                })
            }
            ItemKind::Expect(list) => {
                if !top {
                    self.error(
                        Diagnostic::error(Code::E027, span, "`expect` belongs at the top level")
                            .label("inside a block"),
                    );
                    return None;
                }
                for e in list {
                    if let Some(x) = self.expectation(e) {
                        self.expectations.push(x);
                    }
                }
                None
            }
            _ => None,
        }
    }

    fn expectation(&mut self, e: &Expectation) -> Option<ExpectationSpec> {
        let statistic = match e.statistic.node.as_str() {
            "max" => Statistic::Max,
            "min" => Statistic::Min,
            "mean" => Statistic::Mean,
            "rms" => Statistic::Rms,
            "final" => Statistic::Final,
            other => {
                let mut d = Diagnostic::error(Code::E042, e.statistic.span, format!("unknown statistic `{other}`"))
                    .label("not a statistic");
                d = match did_you_mean(other, ["max", "min", "mean", "rms", "final"]) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help("use one of max, min, mean, rms, final"),
                };
                self.error(d);
                return None;
            }
        };
        const METRICS: [(&str, Metric, Option<Dimension>); 7] = [
            ("tilt", Metric::Tilt, Some(Dimension::Angle)),
            ("force_error", Metric::ForceError, Some(Dimension::Force)),
            ("force", Metric::Force, Some(Dimension::Force)),
            ("moment", Metric::Moment, Some(Dimension::Moment)),
            ("contact_loss", Metric::ContactLoss, Some(Dimension::Time)),
            ("path_error", Metric::PathError, Some(Dimension::Length)),
            ("duration", Metric::Duration, Some(Dimension::Time)),
        ];
        let Some((_, metric, dim)) = METRICS.iter().find(|(n, _, _)| *n == e.metric.node) else {
            let mut d = Diagnostic::error(Code::E042, e.metric.span, format!("unknown metric `{}`", e.metric.node))
                .label("not a run metric");
            d = match did_you_mean(&e.metric.node, METRICS.iter().map(|m| m.0)) {
                Some(s) => d.help(format!("did you mean `{s}`?")),
                None => d.help(format!(
                    "metrics: {}",
                    METRICS.iter().map(|m| m.0).collect::<Vec<_>>().join(", ")
                )),
            };
            self.error(d);
            return None;
        };
        let value = self.quantity(&e.value, dim.unwrap_or(Dimension::Length))?;
        Some(ExpectationSpec {
            statistic,
            metric: *metric,
            cmp: cmp(e.cmp),
            value,
            span: self.source_ref(e.span),
        })
    }

    fn policy_name(&mut self, p: &Name) -> Option<Policy> {
        match Policy::from_name(&p.node) {
            Some(policy) => Some(policy),
            None => {
                let names = Policy::ALL.map(|p| p.name());
                let mut d = Diagnostic::error(Code::E041, p.span, format!("unknown policy `{}`", p.node))
                    .label("not a control policy");
                d = match did_you_mean(&p.node, names) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("policies: {}", names.join(", "))),
                };
                self.error(d);
                None
            }
        }
    }

    /// A 6-vector gain from `(x, y, z) unit, (rx, ry, rz) unit` or `a unit, b unit`.
    fn gain6(&mut self, item: &GainItem, lin: Dimension, ang: Dimension) -> Option<[f64; 6]> {
        if item.values.len() != 2 {
            self.error(
                Diagnostic::error(
                    Code::E028,
                    item.span,
                    format!("`{}` needs a translational and a rotational value", item.name.node),
                )
                .label("expected two values")
                .help(format!(
                    "write `{} (3000, 3000, 3000) {}, (300, 300, 300) {}` or `{} 3000 {}, 300 {}`",
                    item.name.node,
                    unit_of(lin),
                    unit_of(ang),
                    item.name.node,
                    unit_of(lin),
                    unit_of(ang)
                )),
            );
            return None;
        }
        let mut out = [0.0; 6];
        let mut ok = true;
        for (k, (v, dim)) in item.values.iter().zip([lin, ang]).enumerate() {
            let three = match v {
                GainValue::Vector(vec) => self.vec3(vec, dim, "a gain"),
                GainValue::Quantity(q) => self.non_negative(q, dim, "a gain").map(|x| [x; 3]),
                GainValue::Word(w) => {
                    self.error(
                        Diagnostic::error(Code::E001, w.span, format!("expected a value, found `{}`", w.node))
                            .label("not a number"),
                    );
                    None
                }
            };
            match three {
                Some(t) if t.iter().all(|x| *x >= 0.0) => out[3 * k..3 * k + 3].copy_from_slice(&t),
                Some(_) => {
                    self.error(
                        Diagnostic::error(Code::E037, v.span(), "gains must not be negative").label("negative gain"),
                    );
                    ok = false;
                }
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn gains_override(&mut self, items: &[GainItem]) -> Option<GainsOverride> {
        let mut o = GainsOverride::default();
        let mut ok = true;
        let mut seen = HashMap::new();
        const NAMES: [&str; 6] = [
            "stiffness",
            "damping",
            "inertia",
            "force_integral",
            "force_damping",
            "force_loop",
        ];
        for item in items {
            let Some(key) = NAMES.iter().find(|n| **n == item.name.node) else {
                let mut d = Diagnostic::error(Code::E042, item.name.span, format!("unknown gain `{}`", item.name.node))
                    .label("not a gain");
                d = match did_you_mean(&item.name.node, NAMES) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("gains: {}", NAMES.join(", "))),
                };
                self.error(d);
                ok = false;
                continue;
            };
            if self.duplicate(&mut seen, key, item.span) {
                continue;
            }
            match *key {
                "stiffness" => o.stiffness = self.gain6(item, Dimension::LinearStiffness, Dimension::AngularStiffness),
                "damping" => o.damping = self.gain6(item, Dimension::LinearDamping, Dimension::AngularDamping),
                "inertia" => o.inertia = self.gain6(item, Dimension::Mass, Dimension::Inertia),
                "force_damping" => {
                    o.force_damping = self.gain6(item, Dimension::LinearDamping, Dimension::AngularDamping)
                }
                "force_integral" => {
                    o.force_integral = match item.values.as_slice() {
                        [GainValue::Quantity(q)] => self.plain(q, "the force integral gain", (0.0, 1.0)),
                        _ => {
                            self.error(
                                Diagnostic::error(Code::E028, item.span, "`force_integral` takes one plain number")
                                    .label("expected one value")
                                    .help("write `force_integral 0.002`"),
                            );
                            None
                        }
                    };
                }
                _ => {
                    o.force_loop = match item.values.as_slice() {
                        [GainValue::Word(w)] if w.node == "damped" => Some(ForceLoop::Damped),
                        [GainValue::Word(w)] if w.node == "literal" => Some(ForceLoop::Literal),
                        _ => {
                            self.error(
                                Diagnostic::error(Code::E042, item.span, "`force_loop` is `damped` or `literal`")
                                    .label("expected `damped` or `literal`")
                                    .help("`literal` is the seed's integral-only loop; `damped` adds velocity damping on the force axes"),
                            );
                            None
                        }
                    };
                }
            }
            ok &= match *key {
                "stiffness" => o.stiffness.is_some(),
                "damping" => o.damping.is_some(),
                "inertia" => o.inertia.is_some(),
                "force_damping" => o.force_damping.is_some(),
                "force_integral" => o.force_integral.is_some(),
                _ => o.force_loop.is_some(),
            };
        }
        ok.then_some(o)
    }

    fn limits(&mut self, items: &[LimitItem], limits: &mut Limits) -> bool {
        let mut ok = true;
        const NAMES: [&str; 4] = ["force", "moment", "tilt", "deviation"];
        for l in items {
            let (field, dim): (fn(&mut Limits) -> &mut f64, Dimension) = match l.name.node.as_str() {
                "force" => (|l| &mut l.force, Dimension::Force),
                "moment" => (|l| &mut l.moment, Dimension::Moment),
                "tilt" => (|l| &mut l.tilt, Dimension::Angle),
                "deviation" => (|l| &mut l.deviation, Dimension::Length),
                other => {
                    let mut d = Diagnostic::error(Code::E042, l.name.span, format!("unknown limit `{other}`"))
                        .label("not a supervised quantity");
                    d = match did_you_mean(other, NAMES) {
                        Some(s) => d.help(format!("did you mean `{s}`?")),
                        None => d.help(format!("limits: {}", NAMES.join(", "))),
                    };
                    self.error(d);
                    ok = false;
                    continue;
                }
            };
            match self.positive(&l.value, dim, "a limit") {
                Some(v) => *field(limits) = v,
                None => ok = false,
            }
        }
        ok
    }

    fn move_cmd(&mut self, m: &MoveCmd) -> Option<StepKind> {
        let target = match &m.target.node {
            Target::Joints(v) => self.joint_target(v).map(PoseValue::Joints),
            Target::Pose { frame, position, rpy } => {
                self.frame_pose(frame, position, rpy.as_ref()).map(PoseValue::World)
            }
            Target::Named(n) => match self.poses.get(&n.node) {
                Some((PoseValue::Joints(q), _)) => Some(PoseValue::Joints(q.clone())),
                Some((PoseValue::World(p), _)) => Some(PoseValue::World(*p)),
                None => {
                    if self.frames.contains_key(&n.node) {
                        self.error(
                            Diagnostic::error(Code::E026, n.span, format!("`{}` is a frame, not a pose", n.node))
                                .label("expected a pose")
                                .help(format!(
                                    "move to a pose in it: `move linear to pose in {} (0, 0, -0.05) m`",
                                    n.node
                                )),
                        );
                    } else {
                        let names: Vec<&str> = self.poses.keys().map(String::as_str).collect();
                        let mut d = Diagnostic::error(Code::E022, n.span, format!("unknown pose `{}`", n.node))
                            .label("no pose of this name");
                        d = match did_you_mean(&n.node, names) {
                            Some(s) => d.help(format!("did you mean `{s}`?")),
                            None => d.help("define it first: `NAME = joints (…) deg` or `NAME = pose in FRAME (…) m`"),
                        };
                        self.error(d);
                    }
                    None
                }
            },
        };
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
        let speed = match &m.speed {
            Some(q) => self.positive(q, speed_dim, "a speed"),
            None => Some(default_speed),
        };
        let accel = match &m.accel {
            Some(q) => self.positive(q, accel_dim, "an acceleration"),
            None => Some(default_accel),
        };
        let (target, speed, accel) = (target?, speed?, accel?);
        let robot = self.robot.as_ref()?;
        let tool = self.tool.as_ref()?;
        let tcp = from_pose(&tool.tcp);
        match (m.linear, target) {
            (false, PoseValue::Joints(q)) => {
                self.cursor = Some(Cursor {
                    pose: robot.model.tip_pose(&q) * tcp,
                });
                Some(StepKind::MoveJoint {
                    target: q,
                    speed,
                    accel,
                })
            }
            (true, PoseValue::Joints(q)) => {
                let pose = robot.model.tip_pose(&q) * tcp;
                self.cursor = Some(Cursor { pose });
                Some(StepKind::MoveLinear {
                    target: to_pose(&pose),
                    speed,
                    accel,
                })
            }
            (linear, PoseValue::World(pose)) => {
                self.reach(&pose, m.target.span)?;
                self.cursor = Some(Cursor { pose });
                if linear {
                    Some(StepKind::MoveLinear {
                        target: to_pose(&pose),
                        speed,
                        accel,
                    })
                } else {
                    self.error(
                        Diagnostic::error(Code::E026, m.target.span, "a joint move needs a joint target")
                            .label("this is a Cartesian pose")
                            .help("write `move linear to …` for a Cartesian target"),
                    );
                    None
                }
            }
        }
    }

    /// Coarse reach check: the TCP target must lie within the arm's reach from its first
    /// joint. (The IK-based check refines this.)
    fn reach(&mut self, pose: &Isometry3<f64>, span: Span) -> Option<()> {
        let robot = self.robot.as_ref()?;
        let tool = self.tool.as_ref()?;
        let tcp = from_pose(&tool.tcp);
        let base = robot
            .model
            .joints
            .first()
            .map_or(Vector3::zeros(), |j| j.origin.translation.vector);
        let wrist = (pose * tcp.inverse()).translation.vector;
        let d = (wrist - base).norm();
        let reach = robot.model.reach_bound();
        if d > reach {
            let name = robot.spec.name.clone();
            self.error(
                Diagnostic::error(Code::E039, span, format!("pose out of reach of `{name}`"))
                    .label(format!(
                        "the flange would be {d:.3} m from the base; `{name}` reaches {reach:.3} m"
                    ))
                    .help("move the work frame closer to the robot"),
            );
            return None;
        }
        Some(())
    }

    fn contact(&mut self, c: &ContactCmd) -> Option<StepKind> {
        let frame = self.frame(&c.frame);
        let mut seen = HashMap::new();
        let mut direction = None;
        let mut speed = Some(0.01);
        let mut guard = None;
        let mut timeout = None;
        let mut within_span = None;
        let mut limits = Limits::default();
        let mut ok = true;
        for cl in &c.clauses {
            match &cl.node {
                ContactClause::Approach { direction: d, speed: s } => {
                    if self.duplicate(&mut seen, "approach", cl.span) {
                        continue;
                    }
                    direction = Some(d.node);
                    if let Some(s) = s {
                        speed = self.positive(s, Dimension::LinearSpeed, "an approach speed");
                    }
                }
                ContactClause::Until { guard: g, within } => {
                    if self.duplicate(&mut seen, "until", cl.span) {
                        continue;
                    }
                    guard = self.guard(g);
                    ok &= guard.is_some();
                    if let Some(w) = within {
                        if !self.duplicate(&mut seen, "within", w.span) {
                            timeout = self.positive(w, Dimension::Time, "a timeout");
                            ok &= timeout.is_some();
                        }
                    }
                }
                ContactClause::Within(w) => {
                    if !self.duplicate(&mut seen, "within", cl.span) {
                        within_span = Some(cl.span);
                        timeout = self.positive(w, Dimension::Time, "a timeout");
                        ok &= timeout.is_some();
                    }
                }
                ContactClause::Limit(items) => {
                    if !self.duplicate(&mut seen, "limit", cl.span) {
                        ok &= self.limits(items, &mut limits);
                    }
                }
            }
        }
        if !seen.contains_key("approach") {
            self.error(
                Diagnostic::error(
                    Code::E036,
                    c.frame.span.to(c.frame.span),
                    "`contact` needs an `approach` clause",
                )
                .label("approach direction missing")
                .help("add `approach +z speed 0.02 m/s` (the frame's z usually points into the surface)"),
            );
            ok = false;
        }
        if !seen.contains_key("until") {
            let d = match within_span {
                Some(w) => Diagnostic::error(Code::E034, w, "`within` without `until`")
                    .label("a timeout for which condition?")
                    .help("give the stop condition: `until force z >= 8 N within 3 s`"),
                None => Diagnostic::error(Code::E036, c.frame.span, "`contact` needs an `until` condition")
                    .label("when should the approach stop?")
                    .help("add `until force z >= 8 N within 3 s`"),
            };
            self.error(d);
            ok = false;
        }
        let (frame, direction, speed, guard) = (frame?, direction?, speed?, guard?);
        if !ok {
            return None;
        }
        let mut axis = Vector3::zeros();
        axis[direction.axis.index()] = direction.sign;
        let dir_world = frame.rotation * axis;
        self.last_approach = Some(dir_world);
        // Nominally the approach ends on the frame's surface plane through its origin.
        if let Some(cur) = &mut self.cursor {
            let p = cur.pose.translation.vector;
            let along = (frame.translation.vector - p).dot(&dir_world);
            cur.pose.translation.vector = p + dir_world * along;
        }
        Some(StepKind::Contact {
            frame: c.frame.node.clone(),
            direction: dir_world.map(clean).into(),
            speed,
            guard,
            timeout,
            limits,
        })
    }

    fn guard(&mut self, g: &Spanned<Guard>) -> Option<GuardSpec> {
        Some(match &g.node {
            Guard::Or(list) | Guard::And(list) => {
                let mut of = Vec::new();
                let mut ok = true;
                for x in list {
                    match self.guard(x) {
                        Some(s) => of.push(s),
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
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

    fn retreat(&mut self, r: &RetreatCmd, span: Span) -> Option<StepKind> {
        let distance = self.positive(&r.distance, Dimension::Length, "a retreat distance");
        let speed = match &r.speed {
            Some(q) => self.positive(q, Dimension::LinearSpeed, "a speed"),
            None => Some(DEFAULT_RETREAT_SPEED),
        };
        let direction = match &r.along {
            Some((d, f)) => {
                let frame = self.frame(f)?;
                let mut axis = Vector3::zeros();
                axis[d.node.axis.index()] = d.node.sign;
                Some(frame.rotation * axis)
            }
            None => match self.last_approach {
                Some(a) => Some(-a),
                None => {
                    self.error(
                        Diagnostic::error(
                            Code::E036,
                            span,
                            "`retreat` without a preceding `contact` needs a direction",
                        )
                        .label("which way?")
                        .help("write `retreat 0.05 m along -z in board`"),
                    );
                    None
                }
            },
        };
        let (distance, speed, direction) = (distance?, speed?, direction?);
        if let Some(cur) = &mut self.cursor {
            cur.pose.translation.vector += direction * distance;
        }
        Some(StepKind::Retreat {
            direction: direction.map(clean).into(),
            distance,
            speed,
        })
    }

    fn hybrid(&mut self, h: &HybridCmd, kind: HybridKind) -> Option<HybridStep> {
        let cmd = if kind == HybridKind::Wipe {
            "wipe"
        } else {
            "follow edge"
        };
        let frame = self.frame(&h.frame);
        let mut seen = HashMap::new();
        let mut ok = true;
        let mut force_sel = [false; 3];
        let mut force_ref = [0.0; 3];
        let mut force_span = None;
        let mut moment_sel = [false; 3];
        let mut moment_ref = [0.0; 3];
        let mut moment_spans: [Option<Span>; 3] = [None; 3];
        let mut orientation = None;
        let mut orientation_span = None;
        let mut path_clause = None;
        let mut speed = None;
        let mut accel = Some(DEFAULT_PATH_ACCEL);
        let mut policy = Some(self.policy);
        let mut gains = Some(self.gains);
        let mut limits = Limits::default();
        let mut ramp = Some(DEFAULT_RAMP);
        let mut settle = Some(DEFAULT_SETTLE);
        let mut on_lost = OnContactLost::Abort;
        for cl in &h.clauses {
            match &cl.node {
                HybridClause::Force(list) | HybridClause::Moment(list) => {
                    let is_force = matches!(cl.node, HybridClause::Force(_));
                    if self.duplicate(&mut seen, if is_force { "force" } else { "moment" }, cl.span) {
                        continue;
                    }
                    if is_force {
                        force_span = Some(cl.span);
                    }
                    let dim = if is_force { Dimension::Force } else { Dimension::Moment };
                    let mut axes_seen: HashMap<usize, Span> = HashMap::new();
                    for av in list {
                        let i = av.axis.node.index();
                        if let Some(first) = axes_seen.get(&i) {
                            self.error(
                                Diagnostic::error(
                                    Code::E035,
                                    av.axis.span,
                                    format!("axis `{}` is given twice", av.axis.node.letter()),
                                )
                                .label("second time")
                                .with_secondary(*first, "first here"),
                            );
                            ok = false;
                            continue;
                        }
                        axes_seen.insert(i, av.axis.span);
                        match self.quantity(&av.value, dim) {
                            Some(v) if is_force => {
                                force_sel[i] = true;
                                force_ref[i] = v;
                            }
                            Some(v) => {
                                moment_sel[i] = true;
                                moment_ref[i] = v;
                                moment_spans[i] = Some(av.axis.span.to(av.value.span));
                            }
                            None => ok = false,
                        }
                    }
                }
                HybridClause::Path(p) => {
                    if kind == HybridKind::FollowEdge {
                        self.error(
                            Diagnostic::error(Code::E043, cl.span, "`follow edge` follows an `edge`, not a `path`")
                                .label("not allowed in `follow edge`")
                                .help("give the edge: `edge from (…) m to (…) m` or `edge through (…) m, (…) m`"),
                        );
                        ok = false;
                    } else if !self.duplicate(&mut seen, "path", cl.span) {
                        path_clause = Some((Either::Path(p), cl.span));
                    }
                }
                HybridClause::Edge(points) => {
                    if kind == HybridKind::Wipe {
                        self.error(
                            Diagnostic::error(
                                Code::E043,
                                cl.span,
                                "`wipe` takes a `path`; `edge` belongs to `follow edge`",
                            )
                            .label("not allowed in `wipe`")
                            .help("write `follow edge in FRAME { edge … }` to follow an edge"),
                        );
                        ok = false;
                    } else if !self.duplicate(&mut seen, "edge", cl.span) {
                        path_clause = Some((Either::Edge(points), cl.span));
                    }
                }
                HybridClause::Orientation(v) => {
                    if !self.duplicate(&mut seen, "orientation", cl.span) {
                        orientation = self.vec3(v, Dimension::Angle, "an orientation");
                        orientation_span = Some(v.span);
                        ok &= orientation.is_some();
                    }
                }
                HybridClause::Speed(q) => {
                    if !self.duplicate(&mut seen, "speed", cl.span) {
                        speed = self.positive(q, Dimension::LinearSpeed, "a speed");
                        ok &= speed.is_some();
                    }
                }
                HybridClause::Accel(q) => {
                    if !self.duplicate(&mut seen, "accel", cl.span) {
                        accel = self.positive(q, Dimension::LinearAccel, "an acceleration");
                    }
                }
                HybridClause::Policy(p) => {
                    if !self.duplicate(&mut seen, "policy", cl.span) {
                        policy = self.policy_name(p);
                    }
                }
                HybridClause::Gains(items) => {
                    if !self.duplicate(&mut seen, "gains", cl.span) {
                        gains = self.gains_override(items).map(|o| o.apply(&self.gains));
                    }
                }
                HybridClause::Limit(items) => {
                    if !self.duplicate(&mut seen, "limit", cl.span) {
                        ok &= self.limits(items, &mut limits);
                    }
                }
                HybridClause::Ramp(q) => {
                    if !self.duplicate(&mut seen, "ramp", cl.span) {
                        ramp = self.non_negative(q, Dimension::Time, "a ramp time");
                    }
                }
                HybridClause::Settle(q) => {
                    if !self.duplicate(&mut seen, "settle", cl.span) {
                        settle = self.non_negative(q, Dimension::Time, "a settle time");
                    }
                }
                HybridClause::OnContactLost(a) => {
                    if !self.duplicate(&mut seen, "on contact_lost", cl.span) {
                        on_lost = match a {
                            ContactLost::Abort => OnContactLost::Abort,
                            ContactLost::Skip => OnContactLost::Skip,
                            ContactLost::Retry(n) => OnContactLost::Retry { times: *n },
                        };
                    }
                }
            }
        }
        let header = h.frame.span;
        if !seen.contains_key("force") {
            self.error(
                Diagnostic::error(Code::E036, header, format!("`{cmd}` needs a `force` clause"))
                    .label("no force-controlled axis")
                    .help("add the normal force, e.g. `force z 10 N`; for pure motion use `move linear`"),
            );
            ok = false;
        }
        let path_key = if kind == HybridKind::Wipe { "path" } else { "edge" };
        if path_clause.is_none()
            && !seen.contains_key(path_key)
            && !seen.contains_key(if kind == HybridKind::Wipe { "edge" } else { "path" })
        {
            self.error(
                Diagnostic::error(Code::E036, header, format!("`{cmd}` needs a `{path_key}` clause"))
                    .label(format!("no `{path_key}`"))
                    .help(if kind == HybridKind::Wipe {
                        "add e.g. `path line to (0.25, 0, 0) m`"
                    } else {
                        "add e.g. `edge from (0, -0.1, 0) m to (0, 0.1, 0) m`"
                    }),
            );
            ok = false;
        }
        if !seen.contains_key("speed") {
            self.error(
                Diagnostic::error(Code::E036, header, format!("`{cmd}` needs a `speed`"))
                    .label("how fast along the path?")
                    .help("add e.g. `speed 0.2 m/s`"),
            );
            ok = false;
        }
        // eq. (5): a moment-controlled rotation takes the current angle, so an orientation
        // target on the same rotation contradicts it.
        if let (Some(o), Some(ospan)) = (orientation, orientation_span) {
            for i in 0..3 {
                if moment_sel[i] && o[i].abs() > 1e-12 {
                    let mut d = Diagnostic::error(
                        Code::E031,
                        ospan,
                        format!(
                            "rotation about `{}` is moment-controlled but has an orientation target",
                            ['x', 'y', 'z'][i]
                        ),
                    )
                    .label(format!("{:.2}° about {}", o[i].to_degrees(), ['x', 'y', 'z'][i]))
                    .help("an axis is either orientation- or moment-controlled: drop the angle or the moment");
                    if let Some(ms) = moment_spans[i] {
                        d = d.with_secondary(ms, "moment-controlled here");
                    }
                    self.error(d);
                    ok = false;
                }
            }
        }
        let frame = frame?;
        let (Some(speed), Some(accel), Some(policy), Some(gains), Some(ramp), Some(settle)) =
            (speed, accel, policy, gains, ramp, settle)
        else {
            return None;
        };
        let (path_src, path_span) = path_clause?;
        if !ok {
            return None;
        }
        let start = self.cursor.map(|c| frame.inverse() * c.pose);
        let path = self.path(
            &path_src,
            path_span,
            start.map(|s| s.translation.vector),
            force_sel,
            force_span,
        )?;
        // Reach: every waypoint, nominal orientation.
        let rot = rpy_rotation(&orientation.unwrap_or([0.0; 3]));
        for w in &path.waypoints {
            let p = frame * Isometry3::from_parts(Translation3::new(w[0], w[1], w[2]), rot);
            self.reach(&p, path_span)?;
        }
        if let Some(last) = path.waypoints.last() {
            self.cursor = Some(Cursor {
                pose: frame * Isometry3::from_parts(Translation3::new(last[0], last[1], last[2]), rot),
            });
        }
        let normal = force_sel.iter().position(|s| *s);
        if let Some(n) = normal {
            let mut axis = Vector3::zeros();
            axis[n] = force_ref[n].signum().max(0.0) * 2.0 - 1.0;
            self.last_approach = Some(frame.rotation * axis);
        }
        Some(HybridStep {
            kind,
            frame: h.frame.node.clone(),
            frame_pose: to_pose(&frame),
            switching: Switching::from_selected(force_sel, moment_sel),
            force_ref,
            moment_ref,
            orientation: to_pose(&Isometry3::from_parts(Translation3::identity(), rot)).quaternion,
            path,
            speed,
            accel,
            policy,
            gains,
            limits,
            ramp,
            settle,
            on_contact_lost: on_lost,
        })
    }

    /// Expand a path or edge into waypoints in the frame; check it against the force axes.
    fn path(
        &mut self,
        src: &Either,
        span: Span,
        start: Option<Vector3<f64>>,
        force_sel: [bool; 3],
        force_span: Option<Span>,
    ) -> Option<PathPlan> {
        // Position-controlled components start where the TCP is; force-controlled ones are
        // free (the force decides them), so paths lie in the surface plane z = 0.
        let mut s = start.unwrap_or_else(Vector3::zeros);
        for i in 0..3 {
            if force_sel[i] {
                s[i] = 0.0;
            }
        }
        let plane: Vec<usize> = (0..3).filter(|i| !force_sel[*i]).collect();
        let contradiction = |me: &mut Self, v: &Vector, p: [f64; 3]| -> bool {
            for i in 0..3 {
                if force_sel[i] && p[i].abs() > 1e-12 {
                    let mut d = Diagnostic::error(
                        Code::E030,
                        v.span,
                        format!(
                            "axis `{}` is force-controlled, but the path moves along it",
                            ['x', 'y', 'z'][i]
                        ),
                    )
                    .label(format!("{} component {} m", ['x', 'y', 'z'][i], p[i]))
                    .help(format!(
                        "an axis is either position- or force-controlled: set the {} component to 0 or drop `force {}`",
                        ['x', 'y', 'z'][i],
                        ['x', 'y', 'z'][i]
                    ));
                    if let Some(fs) = force_span {
                        d = d.with_secondary(fs, "force-controlled here");
                    }
                    me.error(d);
                    return true;
                }
            }
            false
        };
        let (pattern, points): (PathPattern, Vec<Vector3<f64>>) = match src {
            Either::Path(PathSpec::Line { to }) => {
                let t = self.vec3(to, Dimension::Length, "a path end point")?;
                if contradiction(self, to, t) {
                    return None;
                }
                (PathPattern::Line, vec![s, Vector3::from(t)])
            }
            Either::Path(PathSpec::Zigzag { to, width, pitch }) => {
                let t = self.vec3(to, Dimension::Length, "a path end point");
                let w = self.positive(width, Dimension::Length, "a zigzag width");
                let p = self.positive(pitch, Dimension::Length, "a zigzag pitch");
                let (t, w, p) = (t?, w?, p?);
                if contradiction(self, to, t) {
                    return None;
                }
                let plane = self.plane_of(&plane, span)?;
                let end = Vector3::from(t);
                let d = end - s;
                let len = d.norm();
                if len < 1e-9 {
                    return self.zero_length(span);
                }
                let dir = d / len;
                let normal = plane_normal(plane);
                let side = normal.cross(&dir);
                let n = (len / p).ceil() as usize;
                if n > MAX_WAYPOINTS {
                    return self.too_many(span);
                }
                let mut pts = vec![s];
                for k in 0..n {
                    let along = ((k as f64 + 0.5) * p).min(len);
                    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                    pts.push(s + dir * along + side * (0.5 * w * sign));
                }
                pts.push(end);
                (PathPattern::Zigzag { width: w, pitch: p }, pts)
            }
            Either::Path(PathSpec::Spiral { radius, pitch }) => {
                let r = self.positive(radius, Dimension::Length, "a spiral radius");
                let p = self.positive(pitch, Dimension::Length, "a spiral pitch");
                let (r, p) = (r?, p?);
                let plane = self.plane_of(&plane, span)?;
                let (u, v) = (unit(plane[0]), unit(plane[1]));
                // Archimedean spiral r(θ) = p θ / 2π, outward from the start, chords ≤ 5 mm.
                let theta_end = 2.0 * std::f64::consts::PI * r / p;
                let mut pts = vec![s];
                let mut theta = 0.0;
                while theta < theta_end {
                    let rr = (p * theta / (2.0 * std::f64::consts::PI)).max(1e-3);
                    theta = (theta + SPIRAL_CHORD / rr).min(theta_end);
                    let rad = p * theta / (2.0 * std::f64::consts::PI);
                    pts.push(s + (u * theta.cos() + v * theta.sin()) * rad);
                    if pts.len() > MAX_WAYPOINTS {
                        return self.too_many(span);
                    }
                }
                (PathPattern::Spiral { radius: r, pitch: p }, pts)
            }
            Either::Path(PathSpec::Raster { size, pitch, angle }) => {
                let sz = self.vector(size, Dimension::Length, 2, "a raster size (length, width)");
                let p = self.positive(pitch, Dimension::Length, "a raster pitch");
                let a = match angle {
                    Some(q) => self.quantity(q, Dimension::Angle),
                    None => Some(0.0),
                };
                let (sz, p, a) = (sz?, p?, a?);
                if sz.iter().any(|x| *x <= 0.0) {
                    self.error(
                        Diagnostic::error(Code::E033, size.span, "raster sizes must be positive")
                            .label("zero or negative side"),
                    );
                    return None;
                }
                let plane = self.plane_of(&plane, span)?;
                let (u0, v0) = (unit(plane[0]), unit(plane[1]));
                let (u, v) = (u0 * a.cos() + v0 * a.sin(), v0 * a.cos() - u0 * a.sin());
                let lines = (sz[1] / p).floor() as usize + 1;
                if lines * 2 > MAX_WAYPOINTS {
                    return self.too_many(span);
                }
                let mut pts = Vec::with_capacity(lines * 2);
                for k in 0..lines {
                    let y = v * (k as f64 * p);
                    let (a0, a1) = if k % 2 == 0 { (0.0, sz[0]) } else { (sz[0], 0.0) };
                    pts.push(s + y + u * a0);
                    pts.push(s + y + u * a1);
                }
                (
                    PathPattern::Raster {
                        size: [sz[0], sz[1]],
                        pitch: p,
                        angle: a,
                    },
                    pts,
                )
            }
            Either::Edge(points) => {
                let mut pts = Vec::new();
                for v in points.iter() {
                    let t = self.vec3(v, Dimension::Length, "an edge point")?;
                    if contradiction(self, v, t) {
                        return None;
                    }
                    pts.push(Vector3::from(t));
                }
                if start.is_some() && pts.first().is_none_or(|f| (f - s).norm() > 1e-6) {
                    pts.insert(0, s);
                }
                (PathPattern::Edge, pts)
            }
        };
        let length: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        if length < 1e-6 {
            return self.zero_length(span);
        }
        Some(PathPlan {
            pattern,
            waypoints: points.iter().map(|p| [clean(p.x), clean(p.y), clean(p.z)]).collect(),
            length: clean(length),
        })
    }

    fn zero_length<T>(&mut self, span: Span) -> Option<T> {
        self.error(
            Diagnostic::error(Code::E033, span, "the path has zero length")
                .label("ends where it starts")
                .help("the path starts where the previous command left the tool"),
        );
        None
    }

    fn too_many<T>(&mut self, span: Span) -> Option<T> {
        self.error(
            Diagnostic::error(
                Code::E033,
                span,
                format!("the path expands to more than {MAX_WAYPOINTS} waypoints"),
            )
            .label("pitch too fine for its size"),
        );
        None
    }

    /// The two position-controlled axes a planar pattern runs in.
    fn plane_of<'p>(&mut self, plane: &'p [usize], span: Span) -> Option<&'p [usize]> {
        if plane.len() == 2 {
            return Some(plane);
        }
        self.error(
            Diagnostic::error(
                Code::E043,
                span,
                "this pattern needs exactly one force-controlled axis (the surface normal)",
            )
            .label("the pattern runs in the plane of the two position-controlled axes")
            .help("control force along one axis only, e.g. `force z 10 N`"),
        );
        None
    }
}

enum Either<'a> {
    Path(&'a PathSpec),
    Edge(&'a Vec<Vector>),
}

fn unit(i: usize) -> Vector3<f64> {
    let mut v = Vector3::zeros();
    v[i] = 1.0;
    v
}

fn plane_normal(plane: &[usize]) -> Vector3<f64> {
    unit(plane[0]).cross(&unit(plane[1]))
}

fn cmp(c: Cmp) -> Comparison {
    match c {
        Cmp::Ge => Comparison::Ge,
        Cmp::Gt => Comparison::Gt,
        Cmp::Le => Comparison::Le,
        Cmp::Lt => Comparison::Lt,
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

fn is_declaration(k: &ItemKind) -> bool {
    matches!(
        k,
        ItemKind::Task(_)
            | ItemKind::Robot(_)
            | ItemKind::Tool(_)
            | ItemKind::Frame(_)
            | ItemKind::Workpiece(_)
            | ItemKind::Friction(_)
            | ItemKind::Pose(_)
    )
}
