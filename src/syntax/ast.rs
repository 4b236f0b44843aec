//! The typed syntax tree. Every node carries the byte span of its text; units are already
//! converted to SI (their dimension is checked by `plan`, which knows what each place expects).

use super::units::UnitDef;
use crate::diag::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    pub node: T,
    pub span: Span,
}

impl<T> Spanned<T> {
    pub fn new(node: T, span: Span) -> Self {
        Spanned { node, span }
    }
}

pub type Name = Spanned<String>;

/// A unit as written. `def` is `None` for a unit the language does not know (already reported).
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub text: String,
    pub def: Option<UnitDef>,
    pub span: Span,
}

/// A number with its unit. `value` is in SI when the unit is known; it is NaN when the number
/// itself was unusable (already reported), so later stages skip it silently.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    pub value: f64,
    pub unit: Option<Unit>,
    pub span: Span,
}

/// `(a, b, c) unit`: components in SI when the unit is known.
#[derive(Clone, Debug, PartialEq)]
pub struct Vector {
    pub values: Vec<f64>,
    pub unit: Option<Unit>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn letter(self) -> char {
        ['x', 'y', 'z'][self.index()]
    }
}

/// `+z`, `-x`, …
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direction {
    pub axis: Axis,
    pub sign: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmp {
    Ge,
    Gt,
    Le,
    Lt,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    pub items: Vec<Item>,
    /// Names of the declarations that did not parse (`frame board at (0, 0, 1 m) m`,
    /// `home = joints …`), and `robot`/`tool` for an arm or tool that did not: the parser
    /// has reported them, so the checker stays silent where they are used.
    pub failed: Vec<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub kind: ItemKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ItemKind {
    Task(Spanned<String>),
    Robot(RobotDecl),
    Tool(ToolDecl),
    Frame(FrameDecl),
    /// `frame NAME at PART.edge(…)` / `PART.face(…)`: a frame on a mesh workpiece's feature.
    FeatureFrame(FeatureFrameDecl),
    Workpiece(WorkpieceDecl),
    Friction(FrictionSpec),
    Pose(PoseDecl),
    /// `start joints (…) deg` / `start NAME`: where the arm is when the script starts.
    Start(Spanned<Target>),
    Move(MoveCmd),
    Contact(ContactCmd),
    Wipe(HybridCmd),
    FollowEdge(HybridCmd),
    /// `hold in FRAME { force z 15 N; for 2 s }`: press and hold without a path.
    Hold(HybridCmd),
    Retreat(RetreatCmd),
    Wait(Quantity),
    Set(SetCmd),
    ZeroSensor,
    Repeat {
        count: Spanned<u64>,
        body: Vec<Item>,
    },
    Expect(Vec<Expectation>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct RobotDecl {
    pub name: Name,
    pub urdf: Spanned<String>,
    pub clauses: Vec<Spanned<RobotClause>>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum RobotClause {
    Tip(Spanned<String>),
    /// Reflected rotor inertia per joint (URDF has no field for it).
    Armature(Vector),
    /// Viscous joint damping per joint, overriding the URDF's `<dynamics damping>`.
    Damping(Vector),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ToolDecl {
    pub name: Name,
    pub clauses: Vec<Spanned<ToolClause>>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ToolClause {
    Mass(Quantity),
    Tcp {
        position: Vector,
        rpy: Option<Vector>,
    },
    Shape(Shape),
    Compliance {
        stiffness: Quantity,
        damping: Option<Quantity>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Box(Vector),
    Cylinder {
        radius: Quantity,
        length: Quantity,
    },
    Sphere {
        radius: Quantity,
    },
    Plate {
        size: Vector,
        thickness: Quantity,
    },
    /// A part from CAD: the file (relative to the script) and the units its numbers are in.
    Mesh {
        file: Spanned<String>,
        units: Option<Unit>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct FrameDecl {
    pub name: Name,
    pub at: Vector,
    pub rpy: Option<Vector>,
    pub parent: Option<Name>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorkpieceDecl {
    pub name: Name,
    pub shape: Spanned<Shape>,
    pub frame: Name,
    pub clauses: Vec<Spanned<WorkpieceClause>>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum WorkpieceClause {
    Friction(Quantity),
    Deviation(Vec<Spanned<Deviation>>),
    /// `edges sharp > 40 deg`: the dihedral threshold of a mesh's feature edges.
    Edges {
        cmp: Cmp,
        angle: Quantity,
    },
    /// `collision tolerance 10 um`: how far a mesh's collision mesh may lie from it.
    CollisionTolerance(Quantity),
}

/// `frame NAME at PART.edge(3) rpy (…) deg`.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureFrameDecl {
    pub name: Name,
    pub feature: Spanned<FeatureRef>,
    pub rpy: Option<Vector>,
}

/// `housing.edge(3)`, `housing.edge(near (x, y, z) mm)`, `casting.face(near (…) mm)`.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureRef {
    pub workpiece: Name,
    pub kind: FeatureKind,
    pub pick: FeaturePick,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeatureKind {
    Edge,
    Face,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FeaturePick {
    /// By its number (`tactus mesh FILE` lists them).
    Number(Spanned<u64>),
    /// The one nearest this point, in the workpiece's frame.
    Near(Vector),
}

/// How the real part differs from its declared pose (the simulator knows, the controller not).
#[derive(Clone, Debug, PartialEq)]
pub enum Deviation {
    Tilt { angle: Quantity, about: Axis },
    Offset { distance: Quantity, along: Axis },
}

#[derive(Clone, Debug, PartialEq)]
pub enum FrictionSpec {
    /// Pre-measured coefficient (patent [0081], docs/method.md §11.10), a dimensionless quantity.
    Fixed(Quantity),
    /// Measured on line by the sensor.
    Sensor,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PoseDecl {
    pub name: Name,
    pub target: Target,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    Joints(Vector),
    Pose {
        frame: Name,
        position: Vector,
        rpy: Option<Vector>,
    },
    Named(Name),
}

#[derive(Clone, Debug, PartialEq)]
pub struct MoveCmd {
    pub linear: bool,
    pub target: Spanned<Target>,
    pub speed: Option<Quantity>,
    pub accel: Option<Quantity>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ContactCmd {
    pub frame: Name,
    pub clauses: Vec<Spanned<ContactClause>>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ContactClause {
    Approach {
        direction: Spanned<Direction>,
        speed: Option<Quantity>,
    },
    Until {
        guard: Spanned<Guard>,
        within: Option<Quantity>,
    },
    Within(Quantity),
    Limit(Vec<LimitItem>),
}

/// A stop condition; `and` binds tighter than `or`.
#[derive(Clone, Debug, PartialEq)]
pub enum Guard {
    Or(Vec<Spanned<Guard>>),
    And(Vec<Spanned<Guard>>),
    Force {
        axis: Option<Axis>,
        cmp: Cmp,
        value: Quantity,
    },
    Moment {
        axis: Option<Axis>,
        cmp: Cmp,
        value: Quantity,
    },
    Distance {
        cmp: Cmp,
        value: Quantity,
    },
    Time {
        cmp: Cmp,
        value: Quantity,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct HybridCmd {
    /// The step's frame; for `wipe on casting.face(near …)`, the feature as written.
    pub frame: Name,
    /// `wipe on …`: the path is laid onto a mesh face.
    pub on: Option<OnSurface>,
    /// `follow edge housing.edge(3) rpy (…) deg`: the working angle, turning the edge's frame.
    pub turn: Option<Vector>,
    pub clauses: Vec<Spanned<HybridClause>>,
}

/// What `wipe on` lays its path onto; for `follow edge housing.edge(3)`, the edge.
#[derive(Clone, Debug, PartialEq)]
pub enum OnSurface {
    /// `on casting.face(near (0, 0, 34) mm)`.
    Feature(Spanned<FeatureRef>),
    /// `on top`: a frame declared on a face (`frame top at casting.face(near …)`).
    Frame(Name),
}

#[derive(Clone, Debug, PartialEq)]
pub enum HybridClause {
    Force(Vec<AxisValue>),
    Moment(Vec<AxisValue>),
    Path(PathSpec),
    Edge(Vec<Vector>),
    Orientation(Vector),
    Speed(Quantity),
    Accel(Quantity),
    Policy(Name),
    Gains(Vec<GainItem>),
    Limit(Vec<LimitItem>),
    Ramp(Quantity),
    Settle(Quantity),
    OnContactLost(ContactLost),
    /// `for 2 s`: how long a `hold` holds.
    For(Quantity),
    /// `lead in 30 mm` / `lead out 30 mm`: a direct edge path's stand-off along the edge's
    /// bisector before the contact and after the feed.
    Lead {
        end: LeadEnd,
        distance: Quantity,
    },
    /// `trim 5 mm`: a direct edge path starts and stops this far in from the edge's ends.
    Trim(Quantity),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeadEnd {
    In,
    Out,
}

#[derive(Clone, Debug, PartialEq)]
pub struct AxisValue {
    pub axis: Spanned<Axis>,
    pub value: Quantity,
}

#[derive(Clone, Debug, PartialEq)]
pub enum PathSpec {
    Line {
        to: Vector,
    },
    Zigzag {
        to: Vector,
        width: Quantity,
        pitch: Quantity,
    },
    Spiral {
        radius: Quantity,
        pitch: Quantity,
    },
    Raster {
        size: Vector,
        pitch: Quantity,
        angle: Option<Quantity>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum GainValue {
    Vector(Vector),
    Quantity(Quantity),
    Word(Name),
}

impl GainValue {
    pub fn span(&self) -> Span {
        match self {
            GainValue::Vector(v) => v.span,
            GainValue::Quantity(q) => q.span,
            GainValue::Word(w) => w.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct GainItem {
    pub name: Name,
    pub values: Vec<GainValue>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LimitItem {
    pub name: Name,
    pub value: Quantity,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactLost {
    Retry(u64),
    Abort,
    Skip,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RetreatCmd {
    pub distance: Quantity,
    pub speed: Option<Quantity>,
    pub along: Option<(Spanned<Direction>, Name)>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SetCmd {
    Policy(Name),
    Gains(Vec<GainItem>),
    Friction(FrictionSpec),
}

/// `expect rms force_error < 1 N`
#[derive(Clone, Debug, PartialEq)]
pub struct Expectation {
    pub statistic: Name,
    pub metric: Name,
    pub cmp: Cmp,
    pub value: Quantity,
    pub span: Span,
}
