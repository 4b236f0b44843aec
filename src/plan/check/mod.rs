//! AST → Plan: resolve names and frames, check units and contradictions, derive the
//! switching matrices, expand paths. Every problem is collected; none stops the check.
//!
//! A checking function returns [`Checked<T>`]: `Err(Reported)` is the proof that its problem
//! has been reported, so the caller drops the item without a second message. The parts of a
//! declaration or command are all checked before any `?`, so one run reports every mistake.
//!
//! - `decl`: task, robot, tool, frames, workpieces, poses, friction;
//! - `command`: move, contact, retreat, wait, set, repeat, expect;
//! - `hybrid`: wipe and follow edge, their gains and limits;
//! - [`crate::plan::path`]: the path geometry itself.

mod approach;
mod arrival;
mod clearance;
mod command;
mod decl;
pub mod duration;
mod edge_path;
mod effort;
mod footprint;
mod gains;
mod hybrid;
mod joint_move;
mod mesh;
mod parts;
mod path_source;
mod reach;
mod repeat;
mod supervision;
#[cfg(test)]
mod tests;
mod walk;

use super::load::Loader;
use super::step::*;
use crate::diag::{did_you_mean, Checked, Code, Diagnostic, Diagnostics, Reported, SourceFile, Span};
use crate::robot::dynamics::JointVector;
use crate::robot::RobotModel;
use crate::syntax::ast::*;
use crate::syntax::units::{Dimension, UnitDef};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::collections::{HashMap, HashSet};

// Magnitudes beyond which a number is refused (E037, docs/errors.md): no contact task on
// a 6-axis arm needs more, and each is a typo or a unit slip (`5 m` for `5 mm`) when given.
/// Fastest TCP speed a script (or `tactus run --speed`) may ask for, m/s.
pub const MAX_LINEAR_SPEED: f64 = 2.0;
/// Largest TCP acceleration, m/s².
pub const MAX_LINEAR_ACCEL: f64 = 50.0;
/// Largest joint acceleration, rad/s².
pub const MAX_JOINT_ACCEL: f64 = 100.0;
/// Heaviest tool, kg.
pub const MAX_TOOL_MASS: f64 = 50.0;
/// Largest side, radius or length of a tool shape, and farthest TCP from the flange, m.
pub const MAX_TOOL_SIZE: f64 = 1.0;
/// A tool whose TCP offset or largest dimension is below this, m, gets a warning (E052):
/// `(0, 0, 0.045) mm` where metres were meant.
pub const MIN_PLAUSIBLE_TOOL: f64 = 1e-3;
/// Largest side of a workpiece, m.
pub const MAX_WORKPIECE_SIZE: f64 = 10.0;
/// Largest workpiece deviation: tilt (rad, 45°) and offset (m).
pub const MAX_DEVIATION_TILT: f64 = std::f64::consts::FRAC_PI_4;
pub const MAX_DEVIATION_OFFSET: f64 = 0.5;
/// Longest retreat, m.
pub const MAX_RETREAT: f64 = 2.0;
/// Largest armature (kg·m²) and joint damping (N·m·s/rad) a script may set.
pub const MAX_ARMATURE: f64 = 100.0;
pub const MAX_JOINT_DAMPING: f64 = 1e4;

/// Where the TCP nominally is between steps (world frame), for zero-length and reach checks,
/// and the joint solution that puts it there: the warm start of the next IK.
#[derive(Clone, Copy)]
struct Cursor {
    pose: Isometry3<f64>,
    q: Option<JointVector>,
}

/// A named pose: joint angles, or a TCP pose in the world.
enum PoseValue {
    Joints(Vec<f64>),
    World(Isometry3<f64>),
}

/// The declared arm: what the plan carries, and the model the checker computes reach with.
struct Robot {
    spec: RobotSpec,
    model: RobotModel,
}

/// One check in progress: what is declared so far, where the tool nominally is, and the
/// diagnostics reported.
pub struct Checker<'a> {
    source: &'a SourceFile,
    loader: &'a dyn Loader,
    diags: Diagnostics,
    /// Spans of the parser's errors, by start: a number or unit it could not use is skipped
    /// here without a second message.
    parsed: Vec<Span>,
    task: Option<String>,
    robot: Option<Robot>,
    tool: Option<ToolSpec>,
    frames: HashMap<String, (Isometry3<f64>, Span)>,
    frame_order: Vec<String>,
    /// Frames declared on a mesh's straight edge, with the edge's length (m): a
    /// `follow edge` in one follows the whole edge when it names no `edge`.
    edge_frames: HashMap<String, f64>,
    /// Frames declared on a mesh face: `wipe on` one lays its path onto that face.
    face_frames: HashMap<String, mesh::OnFace>,
    /// The frame and the end (frame x, y) of the last `wipe in` a face frame that E119 found
    /// held by a wall: the tool stands at the wall's foot there, not where the path's end
    /// puts it (the next such path from there is measured once its face leaves the wall).
    held_by_wall: Option<(String, [f64; 2])>,
    poses: HashMap<String, (PoseValue, Span)>,
    workpieces: Vec<WorkpieceSpec>,
    /// Where each workpiece's `deviation` clause is written (E120).
    deviation_at: Vec<Option<Span>>,
    /// The tool and the parts as colliders, made at the first free motion (E076).
    clearance: Option<crate::sim::clearance::Clearance>,
    /// E076's verdicts by the motion's bits (`clearance::motion_key`): the arm, the tool and
    /// the parts are fixed once the commands are checked, so the same motion has the same
    /// deepest overlap (a `move to home` repeated from the same joints is swept once).
    overlaps: HashMap<Vec<u64>, clearance::Overlap, foldhash::fast::RandomState>,
    friction: FrictionModel,
    policy: Policy,
    gains: Gains,
    cursor: Option<Cursor>,
    /// The script's `start` (joint positions) and where it is written.
    start: Option<(Checked<Vec<f64>>, Span)>,
    /// Whether a motion command has been checked: the first decides whether the start
    /// must be declared (E044).
    moved: bool,
    /// Steps and waypoints made so far, against [`MAX_PLAN_STEPS`] and
    /// [`MAX_PLAN_WAYPOINTS`] when a `repeat` unrolls.
    size: PlanSize,
    /// Whether E037 was reported for the plan's size written out (it is reported once).
    size_reported: bool,
    /// While a direct edge path's commands are checked, its edge's span: the lead-in's and
    /// the approach's speeds are built in (their diagnostics point at the edge), and the
    /// tool cannot be turned about its axis there (E122, E075), so the fixes offered say
    /// what the script can write instead (tester round 10).
    direct_edge: Option<Span>,
    /// Direction of the last approach (world), the default retreat direction is its opposite.
    last_approach: Option<Vector3<f64>>,
    /// Proof that a `contact` was refused with no approach checked since: a `retreat` after
    /// it does not also complain that it has no direction.
    approach_refused: Option<Reported>,
    /// The command that left the tool pressed on a part (a `contact` or a hybrid step) with
    /// no motion away since: a `zero sensor` now would tare the contact force away (E074).
    pressed_by: Option<Span>,
    /// The force the tool is left pressing with (N), the most it may reach on the way there
    /// (a contact's strike, N), and where the script says it: a `contact`'s guard, a hybrid
    /// step's target. The next `contact` or hybrid step starts from it.
    left_pressing: Option<(f64, f64, Span)>,
    /// The moment a hybrid step leaves the tool pressing with (N·m, the norm of its
    /// target) and its clause: the next step starts from it.
    left_moment: Option<(f64, Span)>,
    /// Proof that a missing or unusable robot or tool is reported, so that commands do not
    /// each complain.
    missing_arm: Option<Reported>,
    /// Where the `robot` and the `tool` are declared: no motion may come before.
    arm_declared: Vec<(&'static str, Span)>,
    /// Names whose declaration did not parse or check: reported there, so their uses are
    /// not reported again as unknown.
    failed: HashSet<String>,
    expectations: Vec<ExpectationSpec>,
    /// Motions walked clean, and the reach samples spent (bounded by design).
    memo: reach::ReachMemo,
    /// What the command line changes before the run (`tactus run --speed`), checked as if
    /// the script said it.
    overrides: Overrides,
}

/// What `tactus run` changes in every step before running it, so that the check sees the
/// plan the arm will run: a run whose joints would be too fast at `--speed 2` is refused
/// at check time like a script that says `speed 2 m/s`, not stopped on the arm.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Cruise speed of every hybrid step with a path, m/s (`--speed`).
    pub speed: Option<f64>,
}

/// Check a parsed program. Returns the plan when there is no error, and all diagnostics.
pub fn check(source: &SourceFile, program: &Program, loader: &dyn Loader) -> (Option<Plan>, Vec<Diagnostic>) {
    check_parsed(source, program, Vec::new(), loader)
}

/// [`check`] a program whose parse reported `parsed`: what the parser reported (an unusable
/// number, an unknown unit) is not reported again. Returns the plan when neither stage found
/// an error, and the diagnostics of both, the parser's first, sorted by position.
pub fn check_parsed(
    source: &SourceFile,
    program: &Program,
    parsed: Vec<Diagnostic>,
    loader: &dyn Loader,
) -> (Option<Plan>, Vec<Diagnostic>) {
    check_overridden(source, program, parsed, loader, Overrides::default())
}

/// [`check_parsed`] with the command line's [`Overrides`] applied to every step first.
pub fn check_overridden(
    source: &SourceFile,
    program: &Program,
    parsed: Vec<Diagnostic>,
    loader: &dyn Loader,
    overrides: Overrides,
) -> (Option<Plan>, Vec<Diagnostic>) {
    let mut c = Checker::new(source, loader, parsed);
    c.overrides = overrides;
    c.failed.extend(program.failed.iter().cloned());
    if c.failed.contains("robot") || c.failed.contains("tool") {
        c.missing_arm = c.diags.reported();
    }
    c.declarations(&program.items);
    c.place_at_start();
    c.start_clear();
    let steps = c.commands(&program.items, true);
    c.expectations_measurable(&steps);
    c.expectations_possible(&steps);
    let frames = c.named_frames();
    let mut diags = c.diags.into_vec();
    diags.sort_by_key(|d| (d.span.start, d.span.end));
    if diags.iter().any(Diagnostic::is_error) {
        return (None, diags);
    }
    let (Some(robot), Some(tool)) = (c.robot, c.tool) else {
        return (None, diags);
    };
    let start = match c.start {
        Some((Ok(q), _)) => q,
        _ => first_joint_target(&steps).unwrap_or_else(|| robot.model.neutral_q().as_slice().to_vec()),
    };
    let plan = Plan {
        task: c.task.unwrap_or_default(),
        source: source.name.clone(),
        robot: robot.spec,
        tool,
        frames,
        workpieces: c.workpieces,
        start,
        steps,
        expectations: c.expectations,
    };
    // The work the plan causes is bounded too, not only its text (E090, E091).
    let bounded = duration::check(&plan);
    if !bounded.is_empty() {
        diags.extend(bounded);
        diags.sort_by_key(|d| (d.span.start, d.span.end));
        return (None, diags);
    }
    (Some(plan), diags)
}

/// A script's arm, tool and frames: what `tactus robot ik --script` solves with. A script
/// whose commands do not check clean still has them (that is when one reaches for the IK).
pub struct Setup {
    pub robot: RobotSpec,
    pub model: RobotModel,
    pub tcp: Pose,
    pub frames: Vec<NamedFrame>,
    /// The declared `start`, when it checks.
    pub start: Option<Vec<f64>>,
}

/// The declarations of a parsed program only ([`Setup`]); the diagnostics of the
/// declarations when the robot or the tool cannot be used.
pub fn setup(source: &SourceFile, program: &Program, loader: &dyn Loader) -> Result<Setup, Vec<Diagnostic>> {
    let mut c = Checker::new(source, loader, Vec::new());
    c.failed.extend(program.failed.iter().cloned());
    c.declarations(&program.items);
    let frames = c.named_frames();
    let start = match c.start {
        Some((Ok(q), _)) => Some(q),
        _ => None,
    };
    match (c.robot, c.tool) {
        (Some(robot), Some(tool)) => Ok(Setup {
            robot: robot.spec,
            model: robot.model,
            tcp: tool.tcp,
            frames,
            start,
        }),
        _ => {
            let mut diags = c.diags.into_vec();
            diags.sort_by_key(|d| (d.span.start, d.span.end));
            Err(diags)
        }
    }
}

/// How large the plan has grown: steps, and waypoints of their paths.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct PlanSize {
    steps: usize,
    waypoints: usize,
}

/// The target of the first motion when it is a joint move (a script without `start`
/// starts there).
fn first_joint_target(steps: &[Step]) -> Option<Vec<f64>> {
    steps.iter().find_map(|s| match &s.kind {
        StepKind::MoveJoint { target, .. } => Some(Some(target.clone())),
        StepKind::MoveLinear { .. } | StepKind::Contact { .. } | StepKind::Hybrid(_) | StepKind::Retreat { .. } => {
            Some(None)
        }
        _ => None,
    })?
}

fn rpy_rotation(v: &[f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(v[0], v[1], v[2])
}

fn cmp(c: Cmp) -> Comparison {
    match c {
        Cmp::Ge => Comparison::Ge,
        Cmp::Gt => Comparison::Gt,
        Cmp::Le => Comparison::Le,
        Cmp::Lt => Comparison::Lt,
    }
}

/// Names in a fixed order, so that of two equally close ones the same is suggested each run.
fn sorted<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    let mut names: Vec<&str> = names.into_iter().collect();
    names.sort_unstable();
    names
}

/// `help: did you mean …?` when a candidate is close, else `otherwise`.
fn suggest<'a>(
    d: Diagnostic,
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
    otherwise: String,
) -> Diagnostic {
    match did_you_mean(word, candidates) {
        Some(s) => d.help(format!("did you mean `{s}`?")),
        None => d.help(otherwise),
    }
}

impl<'a> Checker<'a> {
    /// The declared frames in declaration order, as the plan carries them.
    fn named_frames(&self) -> Vec<NamedFrame> {
        self.frame_order
            .iter()
            .filter_map(|n| {
                self.frames.get(n).map(|(p, _)| NamedFrame {
                    name: n.clone(),
                    pose: to_pose(p),
                })
            })
            .collect()
    }

    fn new(source: &'a SourceFile, loader: &'a dyn Loader, parsed: Vec<Diagnostic>) -> Self {
        let mut diags = Diagnostics::new();
        diags.extend(parsed);
        let mut parsed: Vec<Span> = diags
            .as_slice()
            .iter()
            .filter(|d| d.is_error())
            .map(|d| d.span)
            .collect();
        parsed.sort_by_key(|s| (s.start, s.end));
        Checker {
            source,
            loader,
            diags,
            parsed,
            task: None,
            robot: None,
            tool: None,
            frames: HashMap::new(),
            frame_order: Vec::new(),
            edge_frames: HashMap::new(),
            face_frames: HashMap::new(),
            held_by_wall: None,
            poses: HashMap::new(),
            workpieces: Vec::new(),
            deviation_at: Vec::new(),
            clearance: None,
            overlaps: HashMap::default(),
            friction: FrictionModel::Fixed { mu: DEFAULT_FRICTION },
            policy: Policy::Case1,
            gains: Gains::default(),
            cursor: None,
            start: None,
            moved: false,
            size: PlanSize::default(),
            size_reported: false,
            direct_edge: None,
            last_approach: None,
            approach_refused: None,
            pressed_by: None,
            left_pressing: None,
            left_moment: None,
            missing_arm: None,
            arm_declared: Vec::new(),
            failed: HashSet::new(),
            expectations: Vec::new(),
            memo: reach::ReachMemo::default(),
            overrides: Overrides::default(),
        }
    }
}

impl Checker<'_> {
    fn error(&mut self, d: Diagnostic) -> Reported {
        self.diags.error(d)
    }

    /// The proof for a problem the parser reported inside `span`. A program that did not come
    /// from the parser has no such report, and gets `fallback` instead.
    fn parser_reported(&mut self, span: Span, fallback: impl FnOnce() -> Diagnostic) -> Reported {
        let from = self.parsed.partition_point(|s| s.start < span.start);
        let inside = self.parsed[from..]
            .iter()
            .take_while(|s| s.start <= span.end)
            .any(|s| s.end <= span.end);
        match self.diags.reported() {
            Some(proof) if inside => proof,
            _ => self.error(fallback()),
        }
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

    /// Fill a clause's slot in a block's clause struct. A clause given twice is reported here
    /// (E035) and the first one counts.
    fn once<T>(&mut self, slot: &mut Option<Spanned<T>>, key: &str, value: T, span: Span) {
        match slot {
            Some(first) => {
                let first = first.span;
                self.error(
                    Diagnostic::error(Code::E035, span, format!("`{key}` is given twice"))
                        .label("second time")
                        .with_secondary(first, "first given here")
                        .help("keep one of them"),
                );
            }
            None => *slot = Some(Spanned::new(value, span)),
        }
    }

    /// A clause the block cannot do without, or the `missing` diagnostic (E036).
    fn required<T>(&mut self, clause: Option<T>, missing: impl FnOnce() -> Diagnostic) -> Checked<T> {
        clause.ok_or_else(|| self.error(missing()))
    }

    // ------------------------------------------------------------ values with units
    /// The numbers of a quantity or vector are usable and carry a unit of `dim`.
    /// `unreadable`: a number is NaN, the parser's mark for one it could not read.
    fn in_unit(&mut self, dim: Dimension, unit: Option<&Unit>, span: Span, unreadable: bool) -> Checked<()> {
        if unreadable {
            return Err(self.parser_reported(span, || {
                Diagnostic::error(Code::E008, span, "this number cannot be used").label("not a finite number")
            }));
        }
        let Some(unit) = unit else {
            return Err(self.error(
                Diagnostic::error(Code::E004, span, format!("missing unit: this {} needs one", dim.noun()))
                    .label(format!("expected {} unit after this number", dim.a_noun()))
                    .help(format!("write the unit, such as {}", dim.examples())),
            ));
        };
        let def = self.unit_def(unit)?;
        if def.dimension != dim {
            return Err(self.error(
                Diagnostic::error(
                    Code::E020,
                    unit.span,
                    format!("expected {} unit, found `{}`", dim.a_noun(), unit.text),
                )
                .label(format!("`{}` is {} unit", unit.text, def.dimension.a_noun()))
                .help(format!(
                    "expected {} unit such as {}, found `{}`",
                    dim.a_noun(),
                    dim.examples(),
                    unit.text
                )),
            ));
        }
        Ok(())
    }

    /// What a written unit means; one the parser did not know it has reported.
    fn unit_def(&mut self, unit: &Unit) -> Checked<UnitDef> {
        match unit.def {
            Some(def) => Ok(def),
            None => Err(self.parser_reported(unit.span, || {
                Diagnostic::error(Code::E021, unit.span, format!("unknown unit `{}`", unit.text)).label("not a unit")
            })),
        }
    }

    /// A quantity of the given dimension in SI, or a diagnostic.
    fn quantity(&mut self, q: &Quantity, dim: Dimension) -> Checked<f64> {
        self.in_unit(dim, q.unit.as_ref(), q.span, q.value.is_nan())?;
        Ok(q.value)
    }

    fn positive(&mut self, q: &Quantity, dim: Dimension, what: &str) -> Checked<f64> {
        let v = self.quantity(q, dim)?;
        if v <= 0.0 {
            return Err(self.error(
                Diagnostic::error(Code::E032, q.span, format!("{what} must be positive"))
                    .label(format!("{what} of {}", self.source.slice(q.span)))
                    .help(format!("give {what} greater than zero")),
            ));
        }
        Ok(v)
    }

    /// A positive value no larger than `max` (SI): beyond it the number is a typo or a unit
    /// slip (`500 m` for `500 mm`), not a task (E037).
    fn positive_at_most(&mut self, q: &Quantity, dim: Dimension, what: &str, max: f64) -> Checked<f64> {
        let v = self.positive(q, dim, what)?;
        self.at_most(v, max, q.span, what)
    }

    /// `v` (SI) no larger than `max`, or E037 at `span`.
    fn at_most(&mut self, v: f64, max: f64, span: Span, what: &str) -> Checked<f64> {
        if v.abs() <= max {
            return Ok(v);
        }
        Err(self.error(
            Diagnostic::error(
                Code::E037,
                span,
                format!("{what} of {} is beyond what Tactus accepts", self.source.slice(span)),
            )
            .label(format!("more than {max} (SI units)"))
            .help(format!(
                "{what} is at most {max} in SI units (m, kg, s, rad); check the number and its unit"
            )),
        ))
    }

    fn non_negative(&mut self, q: &Quantity, dim: Dimension, what: &str) -> Checked<f64> {
        let v = self.quantity(q, dim)?;
        if v < 0.0 {
            return Err(self.error(
                Diagnostic::error(Code::E032, q.span, format!("{what} must not be negative"))
                    .label("negative")
                    .help(format!("give a {what} of zero or more")),
            ));
        }
        Ok(v)
    }

    /// A dimensionless number such as a friction coefficient or an integral gain.
    fn plain(&mut self, q: &Quantity, what: &str, range: (f64, f64)) -> Checked<f64> {
        if let Some(u) = &q.unit {
            return Err(self.error(
                Diagnostic::error(Code::E020, u.span, format!("{what} has no unit, found `{}`", u.text))
                    .label("remove this unit")
                    .help(format!("{what} is a plain number")),
            ));
        }
        if q.value.is_nan() {
            return Err(self.parser_reported(q.span, || {
                Diagnostic::error(Code::E008, q.span, "this number cannot be used").label("not a finite number")
            }));
        }
        if q.value < range.0 || q.value > range.1 {
            return Err(self.error(
                Diagnostic::error(Code::E037, q.span, format!("{what} {} is out of range", q.value))
                    .label(format!("expected {} to {}", range.0, range.1))
                    .help(format!("{what} lies between {} and {}", range.0, range.1)),
            ));
        }
        Ok(q.value)
    }

    /// `n` components in `dim`, `n` known only from the script (the robot's joint count).
    fn vector(&mut self, v: &Vector, dim: Dimension, n: usize, what: &str) -> Checked<Vec<f64>> {
        if v.values.len() != n {
            return Err(self.wrong_count(v, n, what));
        }
        self.in_unit(dim, v.unit.as_ref(), v.span, v.values.iter().any(|x| x.is_nan()))?;
        Ok(v.values.clone())
    }

    /// `N` components in `dim`: a position, an rpy triple, a plate size.
    fn array<const N: usize>(&mut self, v: &Vector, dim: Dimension, what: &str) -> Checked<[f64; N]> {
        let Ok(a) = <[f64; N]>::try_from(v.values.as_slice()) else {
            return Err(self.wrong_count(v, N, what));
        };
        self.in_unit(dim, v.unit.as_ref(), v.span, a.iter().any(|x| x.is_nan()))?;
        Ok(a)
    }

    fn vec3(&mut self, v: &Vector, dim: Dimension, what: &str) -> Checked<[f64; 3]> {
        self.array(v, dim, what)
    }

    fn wrong_count(&mut self, v: &Vector, n: usize, what: &str) -> Reported {
        let found = v.values.len();
        self.error(
            Diagnostic::error(
                Code::E028,
                v.span,
                format!("{what} needs {n} components, found {found}"),
            )
            .label(format!("{found} component{}", if found == 1 { "" } else { "s" }))
            .help(format!("write {n} values in `( … )`")),
        )
    }

    /// `(x, y, z) m rpy (r, p, y) deg`: a placement relative to some frame.
    fn placement(&mut self, position: &Vector, rpy: Option<&Vector>, what: &str) -> Checked<Isometry3<f64>> {
        let p = self.vec3(position, Dimension::Length, what);
        let r = rpy.map_or(Ok([0.0; 3]), |v| self.vec3(v, Dimension::Angle, "rpy"));
        let (p, r) = (p?, r?);
        Ok(Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            rpy_rotation(&r),
        ))
    }

    // ------------------------------------------------------------ names
    /// The proof for a name whose declaration failed (and was reported).
    fn failed_name(&self, name: &str) -> Option<Reported> {
        self.failed.contains(name).then(|| self.diags.reported()).flatten()
    }

    fn frame(&mut self, name: &Name) -> Checked<Isometry3<f64>> {
        if let Some((p, _)) = self.frames.get(&name.node) {
            return Ok(*p);
        }
        if let Some(proof) = self.failed_name(&name.node) {
            return Err(proof);
        }
        if self.poses.contains_key(&name.node) {
            return Err(self.error(
                Diagnostic::error(Code::E026, name.span, format!("`{}` is a pose, not a frame", name.node))
                    .label("expected a frame")
                    .help("declare a frame with `frame NAME at (x, y, z) m rpy (r, p, y) deg`"),
            ));
        }
        let names = self.suggestible(|c| sorted(c.frames.keys().map(String::as_str).chain(["world"])));
        let d = Diagnostic::error(Code::E022, name.span, format!("unknown frame `{}`", name.node))
            .label("no frame of this name");
        let d = suggest(
            d,
            &name.node,
            names,
            "declare it with `frame NAME at (x, y, z) m rpy (r, p, y) deg`".into(),
        );
        Err(self.error(d))
    }

    /// The names to suggest from, while diagnostics are still shown ([`crate::diag::MAX_SHOWN`]):
    /// a script with thousands of unknown names costs no sorting and comparing per name.
    fn suggestible<'s>(&'s self, names: impl FnOnce(&'s Self) -> Vec<&'s str>) -> Vec<&'s str> {
        if self.diags.len() < crate::diag::MAX_SHOWN {
            names(self)
        } else {
            Vec::new()
        }
    }

    /// Motion needs the robot and the tool.
    fn require_arm(&mut self, span: Span) -> Checked<()> {
        if self.robot.is_some() && self.tool.is_some() {
            // Declarations are read first, but a script is read top to bottom: motion
            // written above the `robot` or `tool` line is refused, not quietly reordered.
            if let Some((what, at)) = self.arm_declared.iter().find(|(_, at)| at.start > span.start) {
                let (what, at) = (*what, *at);
                return Err(self.error(
                    Diagnostic::error(
                        Code::E024,
                        span,
                        format!("motion command before the `{what}` is declared"),
                    )
                    .label(format!("needs the {what}"))
                    .with_secondary(at, format!("the {what} is declared only here"))
                    .help(format!("move the `{what}` declaration to the top of the script")),
                ));
            }
            return Ok(());
        }
        Err(self.arm_missing(Some(span)))
    }

    /// The proof that the robot or tool is missing or unusable. It is reported once, where
    /// it first matters (see `decl::report_missing_arm`); `at` is only a fallback.
    fn arm_missing(&mut self, at: Option<Span>) -> Reported {
        match self.missing_arm {
            Some(proof) => proof,
            None => self.missing_arm_at(at),
        }
    }

    /// Report the missing robot (else tool) at the first motion command `at`, or at the start
    /// of the script when there is none.
    fn missing_arm_at(&mut self, at: Option<Span>) -> Reported {
        let what = if self.robot.is_none() { "robot" } else { "tool" };
        let d = match at {
            Some(span) => Diagnostic::error(
                Code::E024,
                span,
                format!("motion command before any `{what}` is declared"),
            )
            .label(format!("needs a {what}"))
            .help(format!("declare the {what} at the top of the script")),
            None => Diagnostic::error(Code::E024, Span::new(0, 0), format!("no `{what}` is declared"))
                .label("the script starts here")
                .help(if self.robot.is_none() {
                    "declare the arm, e.g. `robot rpy6 from \"robots/rpy6.urdf\"`"
                } else {
                    "declare the tool: `tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }`"
                }),
        };
        let proof = self.error(d);
        self.missing_arm = Some(proof);
        proof
    }
}

impl Checker<'_> {
    /// A metric only a hybrid step measures, in a script without one, could never be
    /// evaluated: say so now, not "not measured" after the run.
    /// E051 for an expectation that a completed run can never meet because a limit stops
    /// the run first: `force`, `moment` or `tilt` above (or at) the largest limit any hybrid
    /// step is supervised with (tester round 12: `expect max force > 200 N, max tilt > 90
    /// deg` under `limit force 40 N, tilt 5 deg` checked clean and failed with exit 4). A
    /// value over its limit stops the step; what a completed run measured stayed under it.
    fn expectations_possible(&mut self, steps: &[Step]) {
        use crate::plan::step::{Comparison, Metric};
        let limits: Vec<&crate::plan::step::Limits> = steps
            .iter()
            .filter_map(|s| match &s.kind {
                StepKind::Hybrid(h) => Some(&h.limits),
                _ => None,
            })
            .collect();
        if limits.is_empty() || self.diags.has_errors() {
            return;
        }
        let largest = |f: &dyn Fn(&crate::plan::step::Limits) -> f64| limits.iter().map(|l| f(l)).fold(0.0, f64::max);
        let force = largest(&|l| crate::runtime::effective_force_limit(Some(l.force)));
        let moment = largest(&|l| l.moment);
        let tilt = largest(&|l| l.tilt);
        let never: Vec<_> = self
            .expectations
            .iter()
            .filter(|e| matches!(e.cmp, Comparison::Gt | Comparison::Ge))
            .filter_map(|e| {
                let (limit, shown) = match e.metric {
                    Metric::Force => (force, format!("{} N", crate::number::Num::significant(force, 4))),
                    Metric::Moment => (moment, format!("{} Nm", crate::number::Num::significant(moment, 4))),
                    Metric::Tilt => (
                        tilt,
                        format!("{}°", crate::number::Num::significant(tilt.to_degrees(), 4)),
                    ),
                    _ => return None,
                };
                (e.value >= limit).then_some((e.span, e.metric, shown))
            })
            .collect();
        for (at, metric, shown) in never {
            self.error(
                Diagnostic::error(
                    Code::E051,
                    Span::new(at.start, at.end),
                    format!(
                        "this expectation can never hold: every step stops when `{}` passes its limit, at most {shown} here",
                        metric.name()
                    ),
                )
                .label("a run that completes measured less")
                .help("expect a bound under the steps' limits, or raise the limits (`limit force …`, `limit tilt …`)"),
            );
        }
    }

    fn expectations_measurable(&mut self, steps: &[Step]) {
        // After an error a hybrid step may be missing only because it failed: stay silent.
        if self.diags.has_errors() || steps.iter().any(|s| matches!(s.kind, StepKind::Hybrid(_))) {
            return;
        }
        let unmeasured: Vec<(Metric, SourceRef)> = self
            .expectations
            .iter()
            .filter(|e| e.metric != Metric::Duration)
            .map(|e| (e.metric, e.span))
            .collect();
        for (metric, at) in unmeasured {
            self.error(
                Diagnostic::error(
                    Code::E046,
                    Span::new(at.start, at.end),
                    format!(
                        "`{}` is measured only during `wipe` and `follow edge`, and this script has neither",
                        metric.name()
                    ),
                )
                .label("never measured")
                .help("remove this expectation, or expect `duration`, which every run measures"),
            );
        }
    }
}
