//! Declarations: task, robot, tool, frames (with cycle detection), workpieces, poses,
//! friction and the start (the tool and workpieces themselves are checked in `parts`).
//! They are checked before any command: frames first, then the arm, then the rest in
//! order, so a frame may name a parent and a joint pose an arm declared below it.

use super::{sorted, Checker, Cursor, PoseValue, Robot};
use super::{MAX_ARMATURE, MAX_JOINT_DAMPING};
use crate::diag::{did_you_mean, Checked, Code, Diagnostic, Span};
use crate::plan::step::*;
use crate::robot::{JointKind, RobotModel};
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;
use nalgebra::Isometry3;
use std::collections::HashMap;

/// A `robot … { }` block's clauses, each at most once.
#[derive(Default)]
struct RobotClauses<'a> {
    tip: Option<Spanned<&'a str>>,
    armature: Option<Spanned<&'a Vector>>,
    damping: Option<Spanned<&'a Vector>>,
}

/// How far the depth-first resolution of one frame declaration has got.
#[derive(Clone, Copy)]
enum Visit {
    New,
    /// Being resolved: meeting it again closes a cycle.
    OnStack,
    Done(Checked<Isometry3<f64>>),
}

impl Checker<'_> {
    pub(super) fn declarations(&mut self, items: &[Item]) {
        // Frames first, in any order, so that frames may refer to frames declared later.
        let frame_decls: Vec<&FrameDecl> = items
            .iter()
            .filter_map(|i| match &i.kind {
                ItemKind::Frame(f) => Some(f),
                _ => None,
            })
            .collect();
        self.resolve_frames(&frame_decls);
        // Then the arm, which joint targets are checked against.
        for item in items {
            match &item.kind {
                ItemKind::Robot(r) => self.robot_decl(r, item.span),
                ItemKind::Tool(t) => self.tool_decl(t, item.span),
                _ => {}
            }
        }
        self.report_missing_arm(items);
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
                ItemKind::Workpiece(w) => match self.workpiece_decl(w) {
                    Ok(spec) => {
                        let deviation_at = w.clauses.iter().rev().find_map(|c| match c.node {
                            crate::syntax::ast::WorkpieceClause::Deviation(_) => Some(c.span),
                            _ => None,
                        });
                        self.workpieces.push(spec);
                        self.deviation_at.push(deviation_at);
                    }
                    Err(_) => {
                        self.failed.insert(w.name.node.clone());
                    }
                },
                ItemKind::Friction(f) => {
                    if let Ok(m) = self.friction_spec(f) {
                        self.friction = m;
                    }
                }
                ItemKind::Pose(p) => self.pose_decl(p),
                ItemKind::Start(_) => {}
                ItemKind::Repeat { body, .. } => {
                    for inner in body.iter().filter(|i| is_declaration(&i.kind)) {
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
                _ => {}
            }
        }
        // On the workpieces' meshes, before the commands that work in them.
        self.feature_frames(items);
        // After the poses, so that `start NAME` may name a pose declared below it.
        for item in items {
            if let ItemKind::Start(target) = &item.kind {
                self.start_decl(target, item.span);
            }
        }
    }

    /// `start joints (…) deg` or `start NAME` (a joint pose): where the arm is when the
    /// script starts, declared once.
    fn start_decl(&mut self, target: &Spanned<Target>, span: Span) {
        if let Some((_, first)) = &self.start {
            let first = *first;
            self.error(
                Diagnostic::error(Code::E023, span, "the start is declared twice")
                    .label("second `start`")
                    .with_secondary(first, "first declared here")
                    .help("keep one `start` line"),
            );
            return;
        }
        let q = match self.target(&target.node) {
            Ok(PoseValue::Joints(q)) => Ok(q),
            Ok(PoseValue::World(_)) => Err(self.error(
                Diagnostic::error(Code::E026, target.span, "the start needs joint positions")
                    .label("this is a Cartesian pose")
                    .help("write `start joints (…) deg`, or name a pose declared as `NAME = joints (…) deg`"),
            )),
            Err(proof) => Err(proof),
        };
        self.start = Some((q, span));
    }

    /// With a declared start, the tool is where those joints put it before any command.
    pub(super) fn place_at_start(&mut self) {
        if let (Some((Ok(q), _)), Some(robot), Some(tool)) = (&self.start, &self.robot, &self.tool) {
            self.cursor = Some(Cursor {
                pose: robot.model.tip_pose(q) * from_pose(&tool.tcp),
                q: Some(super::reach::joint_vector(q)),
            });
        }
    }

    /// A missing robot or tool is reported once: at the first motion command, or at the
    /// start of the script when there is none (an unusable one was reported at its text).
    fn report_missing_arm(&mut self, items: &[Item]) {
        if (self.robot.is_none() || self.tool.is_none()) && self.missing_arm.is_none() {
            self.missing_arm_at(first_motion(items));
        }
    }

    // ------------------------------------------------------------ frames
    fn resolve_frames(&mut self, decls: &[&FrameDecl]) {
        let by_name: HashMap<&str, usize> = decls
            .iter()
            .enumerate()
            .map(|(i, d)| (d.name.node.as_str(), i))
            .collect();
        for d in decls.iter().filter(|d| d.name.node == "world") {
            self.error(
                Diagnostic::error(
                    Code::E023,
                    d.name.span,
                    "`world` is the robot base frame and cannot be redefined",
                )
                .label("reserved frame name"),
            );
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
        let mut visits = vec![Visit::New; decls.len()];
        for i in 0..decls.len() {
            // A failed frame is reported; frames built on it are left out silently.
            let _ = self.resolve_frame(i, decls, &by_name, &mut visits);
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
        visits: &mut [Visit],
    ) -> Checked<Isometry3<f64>> {
        let d = decls[i];
        match visits[i] {
            // By name: of two frames of one name (reported) the first resolved counts.
            Visit::Done(done) => return self.frames.get(&d.name.node).map_or(done, |(p, _)| Ok(*p)),
            Visit::OnStack => {
                return Err(self.error(
                    Diagnostic::error(
                        Code::E025,
                        d.name.span,
                        format!("frame `{}` is defined in terms of itself", d.name.node),
                    )
                    .label("part of a cycle of frames")
                    .help("one frame of the cycle must be given in `world`"),
                ))
            }
            Visit::New => {}
        }
        visits[i] = Visit::OnStack;
        let parent = match &d.parent {
            None => Ok(Isometry3::identity()),
            Some(p) if p.node == "world" => Ok(Isometry3::identity()),
            Some(p) => match (by_name.get(p.node.as_str()), self.failed_name(&p.node)) {
                (Some(&j), _) => self.resolve_frame(j, decls, by_name, visits),
                // A parent whose declaration did not parse is reported there.
                (None, Some(proof)) => Err(proof),
                (None, None) => {
                    let names = if self.diags.len() < crate::diag::MAX_SHOWN {
                        sorted(by_name.keys().copied().chain(["world"]))
                    } else {
                        Vec::new()
                    };
                    let mut e = Diagnostic::error(Code::E022, p.span, format!("unknown frame `{}`", p.node))
                        .label("no frame of this name");
                    if let Some(s) = did_you_mean(&p.node, names) {
                        e = e.help(format!("did you mean `{s}`?"));
                    }
                    Err(self.error(e))
                }
            },
        };
        let local = self.placement(&d.at, d.rpy.as_ref(), "a frame origin");
        let pose = parent.and_then(|parent| Ok(parent * local?));
        visits[i] = Visit::Done(pose);
        match pose {
            Ok(pose) => {
                self.frames.entry(d.name.node.clone()).or_insert((pose, d.name.span));
            }
            Err(_) => {
                self.failed.insert(d.name.node.clone());
            }
        }
        pose
    }

    // ------------------------------------------------------------ the arm
    fn robot_clauses<'c>(&mut self, r: &'c RobotDecl) -> RobotClauses<'c> {
        let mut c = RobotClauses::default();
        for cl in &r.clauses {
            match &cl.node {
                RobotClause::Tip(t) => self.once(&mut c.tip, "tip", t.node.as_str(), cl.span),
                RobotClause::Armature(v) => self.once(&mut c.armature, "armature", v, cl.span),
                RobotClause::Damping(v) => self.once(&mut c.damping, "damping", v, cl.span),
            }
        }
        c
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
        self.arm_declared.push(("robot", span));
        match self.load_robot(r) {
            Ok(robot) => self.robot = Some(robot),
            Err(proof) => self.missing_arm = Some(proof),
        }
    }

    /// The arm from its URDF, with the script's armature and damping. An unusable URDF is
    /// reported once here; every later command then goes unchecked.
    fn load_robot(&mut self, r: &RobotDecl) -> Checked<Robot> {
        let c = self.robot_clauses(r);
        // Read the file here so that messages name the path as the script wrote it, not
        // where this checkout happens to live.
        let text = self.loader.read(&r.urdf.node).map_err(|e| {
            self.error(
                Diagnostic::error(
                    Code::E040,
                    r.urdf.span,
                    format!("cannot read the URDF `{}`: {e}", r.urdf.node),
                )
                .label("this file")
                .help("the path is relative to the script's folder"),
            )
        })?;
        let model = RobotModel::from_urdf_str(&text, c.tip.as_ref().map(|t| t.node)).map_err(|e| {
            self.error(
                Diagnostic::error(
                    Code::E040,
                    r.urdf.span,
                    format!("robot `{}` cannot be loaded: {e}", r.name.node),
                )
                .label("this URDF")
                .help("the path is relative to the script's folder"),
            )
        })?;
        let n = model.dof();
        let mut armature: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
        let mut damping: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
        // A wrong armature or damping is reported; the arm stays usable for the commands.
        if let Some(v) = c.armature {
            if let Ok(a) = self.vector(v.node, Dimension::Inertia, n, "armature (one value per joint)") {
                if self
                    .per_joint_in_range(&a, v.node.span, "armature", MAX_ARMATURE)
                    .is_ok()
                {
                    armature = a;
                }
            }
        }
        if let Some(v) = c.damping {
            if let Ok(d) = self.vector(
                v.node,
                Dimension::AngularDamping,
                n,
                "joint damping (one value per joint)",
            ) {
                if self
                    .per_joint_in_range(&d, v.node.span, "joint damping", MAX_JOINT_DAMPING)
                    .is_ok()
                {
                    damping = d;
                }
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
        Ok(Robot { spec, model })
    }

    /// Per-joint values (armature, damping): none negative (a negative one feeds energy
    /// into the joint), none above `max`.
    fn per_joint_in_range(&mut self, values: &[f64], span: Span, what: &str, max: f64) -> Checked<()> {
        if let Some(i) = values.iter().position(|v| *v < 0.0) {
            return Err(self.error(
                Diagnostic::error(
                    Code::E032,
                    span,
                    format!("{what} of joint {} is negative ({})", i + 1, values[i]),
                )
                .label("a negative value")
                .help(format!(
                    "{what} must be zero or more: a negative one adds energy to the joint"
                )),
            ));
        }
        match values.iter().copied().find(|v| *v > max) {
            Some(v) => self.at_most(v, max, span, what).map(|_| ()),
            None => Ok(()),
        }
    }

    pub(super) fn friction_spec(&mut self, f: &FrictionSpec) -> Checked<FrictionModel> {
        match f {
            FrictionSpec::Sensor => Ok(FrictionModel::Sensor),
            FrictionSpec::Fixed(q) => Ok(FrictionModel::Fixed {
                mu: self.plain(q, "a friction coefficient", (0.0, 2.0))?,
            }),
        }
    }

    // ------------------------------------------------------------ poses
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
            Target::Named(n) => Err(self.error(
                Diagnostic::error(
                    Code::E001,
                    n.span,
                    "a pose is defined with `joints (…)` or `pose in FRAME (…)`",
                )
                .label("expected `joints` or `pose`"),
            )),
        };
        match value {
            Ok(v) => {
                self.poses.insert(p.name.node.clone(), (v, p.name.span));
            }
            Err(_) => {
                self.failed.insert(p.name.node.clone());
            }
        }
    }

    /// Joint angles for the declared arm, inside its limits.
    pub(super) fn joint_target(&mut self, v: &Vector) -> Checked<Vec<f64>> {
        let Some(robot) = &self.robot else {
            return Err(self.arm_missing(None));
        };
        let (what, dof) = (format!("a joint target of `{}`", robot.spec.name), robot.model.dof());
        // An arm of prismatic joints only (a gantry) is positioned in lengths.
        let prismatic = robot.model.joints.iter().all(|j| j.kind == JointKind::Prismatic);
        let dim = if prismatic { Dimension::Length } else { Dimension::Angle };
        let q = self.vector(v, dim, dof, &what)?;
        let joints = self.robot.iter().flat_map(|r| &r.model.joints);
        let show = |x: f64| match prismatic {
            true => format!("{:.1} mm", x * 1e3),
            false => format!("{:.1}°", x.to_degrees()),
        };
        let bad: Vec<String> = joints
            .zip(&q)
            .filter(|(j, qi)| **qi < j.lower - 1e-9 || **qi > j.upper + 1e-9)
            .map(|(j, qi)| {
                format!(
                    "`{}` = {} outside [{}, {}]",
                    j.name,
                    show(*qi),
                    show(j.lower),
                    show(j.upper)
                )
            })
            .collect();
        if !bad.is_empty() {
            return Err(self.error(
                Diagnostic::error(Code::E038, v.span, "joint target outside the joint limits")
                    .label(bad.join("; "))
                    .help("`tactus robot info` lists the limits"),
            ));
        }
        Ok(q)
    }

    /// `pose in FRAME (x, y, z) m rpy (…)` in the world.
    pub(super) fn frame_pose(
        &mut self,
        frame: &Name,
        position: &Vector,
        rpy: Option<&Vector>,
    ) -> Checked<Isometry3<f64>> {
        let f = self.frame(frame);
        let local = self.placement(position, rpy, "a position");
        Ok(f? * local?)
    }
}

/// The first command that moves the arm, depth first through `repeat` blocks.
fn first_motion(items: &[Item]) -> Option<Span> {
    items.iter().find_map(|item| match &item.kind {
        ItemKind::Move(_)
        | ItemKind::Contact(_)
        | ItemKind::Wipe(_)
        | ItemKind::FollowEdge(_)
        | ItemKind::Hold(_)
        | ItemKind::Retreat(_) => Some(item.span),
        ItemKind::Repeat { body, .. } => first_motion(body),
        _ => None,
    })
}

fn is_declaration(k: &ItemKind) -> bool {
    matches!(
        k,
        ItemKind::Task(_)
            | ItemKind::Robot(_)
            | ItemKind::Tool(_)
            | ItemKind::Frame(_)
            | ItemKind::Workpiece(_)
            | ItemKind::FeatureFrame(_)
            | ItemKind::Friction(_)
            | ItemKind::Pose(_)
            | ItemKind::Start(_)
    )
}
