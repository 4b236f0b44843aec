//! Moving a statement's spans: the parser builds a statement written again (the same text
//! up to its end, see `parse::Parsed`) by copying the first one and moving every span by
//! the distance between the two. Each AST type lists all of its fields here, spans or not,
//! so a field added to the AST without a line here does not compile (the structs are
//! destructured whole, the enums matched whole).

use super::ast::*;
use crate::diag::Span;

/// Every span inside `self` moved `by` bytes later in the file.
pub(crate) trait Shift {
    fn shift(&mut self, by: usize);
}

impl Shift for Span {
    fn shift(&mut self, by: usize) {
        self.start += by;
        self.end += by;
    }
}

/// Values without a span.
macro_rules! no_span {
    ($($t:ty),*) => {$(
        impl Shift for $t {
            fn shift(&mut self, _by: usize) {}
        }
    )*};
}
no_span!(
    String,
    f64,
    u64,
    bool,
    Axis,
    Cmp,
    FeatureKind,
    LeadEnd,
    ContactLost,
    Direction
);

impl<T: Shift> Shift for Spanned<T> {
    fn shift(&mut self, by: usize) {
        let Spanned { node, span } = self;
        node.shift(by);
        span.shift(by);
    }
}

impl<T: Shift> Shift for Option<T> {
    fn shift(&mut self, by: usize) {
        if let Some(v) = self {
            v.shift(by);
        }
    }
}

impl<T: Shift> Shift for Vec<T> {
    fn shift(&mut self, by: usize) {
        for v in self {
            v.shift(by);
        }
    }
}

impl<A: Shift, B: Shift> Shift for (A, B) {
    fn shift(&mut self, by: usize) {
        self.0.shift(by);
        self.1.shift(by);
    }
}

/// A struct: every field named (a field left out is a compile error: `..` is not used).
macro_rules! fields {
    ($t:ident { $($f:ident),* }) => {
        impl Shift for $t {
            fn shift(&mut self, by: usize) {
                let $t { $($f),* } = self;
                $($f.shift(by);)*
            }
        }
    };
}

fields!(Unit { text, def, span });
fields!(Quantity { value, unit, span });
fields!(Vector { values, unit, span });
fields!(Item { kind, span });
fields!(RobotDecl { name, urdf, clauses });
fields!(ToolDecl { name, clauses });
fields!(FrameDecl { name, at, rpy, parent });
fields!(WorkpieceDecl {
    name,
    shape,
    frame,
    clauses
});
fields!(FeatureFrameDecl { name, feature, rpy });
fields!(FeatureRef { workpiece, kind, pick });
fields!(PoseDecl { name, target });
fields!(MoveCmd {
    linear,
    target,
    speed,
    accel
});
fields!(ContactCmd { frame, clauses });
fields!(HybridCmd {
    frame,
    on,
    turn,
    clauses
});
fields!(AxisValue { axis, value });
fields!(GainItem { name, values, span });
fields!(LimitItem { name, value });
fields!(RetreatCmd { distance, speed, along });
fields!(Expectation {
    statistic,
    metric,
    cmp,
    value,
    span
});

impl Shift for crate::syntax::units::UnitDef {
    fn shift(&mut self, _by: usize) {}
}

impl Shift for ItemKind {
    fn shift(&mut self, by: usize) {
        match self {
            ItemKind::Task(v) => v.shift(by),
            ItemKind::Robot(v) => v.shift(by),
            ItemKind::Tool(v) => v.shift(by),
            ItemKind::Frame(v) => v.shift(by),
            ItemKind::FeatureFrame(v) => v.shift(by),
            ItemKind::Workpiece(v) => v.shift(by),
            ItemKind::Friction(v) => v.shift(by),
            ItemKind::Pose(v) => v.shift(by),
            ItemKind::Start(v) => v.shift(by),
            ItemKind::Move(v) => v.shift(by),
            ItemKind::Contact(v) => v.shift(by),
            ItemKind::Wipe(v) | ItemKind::FollowEdge(v) | ItemKind::Hold(v) => v.shift(by),
            ItemKind::Retreat(v) => v.shift(by),
            ItemKind::Wait(v) => v.shift(by),
            ItemKind::Set(v) => v.shift(by),
            ItemKind::ZeroSensor => {}
            ItemKind::Repeat { count, body } => {
                count.shift(by);
                body.shift(by);
            }
            ItemKind::Expect(v) => v.shift(by),
        }
    }
}

impl Shift for RobotClause {
    fn shift(&mut self, by: usize) {
        match self {
            RobotClause::Tip(v) => v.shift(by),
            RobotClause::Armature(v) | RobotClause::Damping(v) => v.shift(by),
        }
    }
}

impl Shift for ToolClause {
    fn shift(&mut self, by: usize) {
        match self {
            ToolClause::Mass(v) => v.shift(by),
            ToolClause::Tcp { position, rpy } => {
                position.shift(by);
                rpy.shift(by);
            }
            ToolClause::Shape(v) => v.shift(by),
            ToolClause::Compliance { stiffness, damping } => {
                stiffness.shift(by);
                damping.shift(by);
            }
        }
    }
}

impl Shift for Shape {
    fn shift(&mut self, by: usize) {
        match self {
            Shape::Box(v) => v.shift(by),
            Shape::Cylinder { radius, length } => {
                radius.shift(by);
                length.shift(by);
            }
            Shape::Sphere { radius } => radius.shift(by),
            Shape::Plate { size, thickness } => {
                size.shift(by);
                thickness.shift(by);
            }
            Shape::Mesh { file, units } => {
                file.shift(by);
                units.shift(by);
            }
        }
    }
}

impl Shift for WorkpieceClause {
    fn shift(&mut self, by: usize) {
        match self {
            WorkpieceClause::Friction(v) => v.shift(by),
            WorkpieceClause::CollisionTolerance(v) => v.shift(by),
            WorkpieceClause::Deviation(v) => v.shift(by),
            WorkpieceClause::Edges { cmp, angle } => {
                cmp.shift(by);
                angle.shift(by);
            }
        }
    }
}

impl Shift for FeaturePick {
    fn shift(&mut self, by: usize) {
        match self {
            FeaturePick::Number(v) => v.shift(by),
            FeaturePick::Near(v) => v.shift(by),
        }
    }
}

impl Shift for Deviation {
    fn shift(&mut self, by: usize) {
        match self {
            Deviation::Tilt { angle, about } => {
                angle.shift(by);
                about.shift(by);
            }
            Deviation::Offset { distance, along } => {
                distance.shift(by);
                along.shift(by);
            }
        }
    }
}

impl Shift for FrictionSpec {
    fn shift(&mut self, by: usize) {
        match self {
            FrictionSpec::Fixed(v) => v.shift(by),
            FrictionSpec::Sensor => {}
        }
    }
}

impl Shift for Target {
    fn shift(&mut self, by: usize) {
        match self {
            Target::Joints(v) => v.shift(by),
            Target::Pose { frame, position, rpy } => {
                frame.shift(by);
                position.shift(by);
                rpy.shift(by);
            }
            Target::Named(v) => v.shift(by),
        }
    }
}

impl Shift for ContactClause {
    fn shift(&mut self, by: usize) {
        match self {
            ContactClause::Approach { direction, speed } => {
                direction.shift(by);
                speed.shift(by);
            }
            ContactClause::Until { guard, within } => {
                guard.shift(by);
                within.shift(by);
            }
            ContactClause::Within(v) => v.shift(by),
            ContactClause::Limit(v) => v.shift(by),
        }
    }
}

impl Shift for Guard {
    fn shift(&mut self, by: usize) {
        match self {
            Guard::Or(v) | Guard::And(v) => v.shift(by),
            Guard::Force { axis, cmp, value } | Guard::Moment { axis, cmp, value } => {
                axis.shift(by);
                cmp.shift(by);
                value.shift(by);
            }
            Guard::Distance { cmp, value } | Guard::Time { cmp, value } => {
                cmp.shift(by);
                value.shift(by);
            }
        }
    }
}

impl Shift for OnSurface {
    fn shift(&mut self, by: usize) {
        match self {
            OnSurface::Feature(v) => v.shift(by),
            OnSurface::Frame(v) => v.shift(by),
        }
    }
}

impl Shift for HybridClause {
    fn shift(&mut self, by: usize) {
        match self {
            HybridClause::Force(v) | HybridClause::Moment(v) => v.shift(by),
            HybridClause::Path(v) => v.shift(by),
            HybridClause::Edge(v) => v.shift(by),
            HybridClause::Orientation(v) => v.shift(by),
            HybridClause::Speed(v)
            | HybridClause::Accel(v)
            | HybridClause::Ramp(v)
            | HybridClause::Settle(v)
            | HybridClause::For(v)
            | HybridClause::Trim(v) => v.shift(by),
            HybridClause::Policy(v) => v.shift(by),
            HybridClause::Gains(v) => v.shift(by),
            HybridClause::Limit(v) => v.shift(by),
            HybridClause::OnContactLost(v) => v.shift(by),
            HybridClause::Lead { end, distance } => {
                end.shift(by);
                distance.shift(by);
            }
        }
    }
}

impl Shift for PathSpec {
    fn shift(&mut self, by: usize) {
        match self {
            PathSpec::Line { to } => to.shift(by),
            PathSpec::Zigzag { to, width, pitch } => {
                to.shift(by);
                width.shift(by);
                pitch.shift(by);
            }
            PathSpec::Spiral { radius, pitch } => {
                radius.shift(by);
                pitch.shift(by);
            }
            PathSpec::Raster { size, pitch, angle } => {
                size.shift(by);
                pitch.shift(by);
                angle.shift(by);
            }
        }
    }
}

impl Shift for GainValue {
    fn shift(&mut self, by: usize) {
        match self {
            GainValue::Vector(v) => v.shift(by),
            GainValue::Quantity(v) => v.shift(by),
            GainValue::Word(v) => v.shift(by),
        }
    }
}

impl Shift for SetCmd {
    fn shift(&mut self, by: usize) {
        match self {
            SetCmd::Policy(v) => v.shift(by),
            SetCmd::Gains(v) => v.shift(by),
            SetCmd::Friction(v) => v.shift(by),
        }
    }
}
