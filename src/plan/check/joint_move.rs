//! A joint move that ends, or starts, at a singular configuration (E053). The controller
//! runs the same operational-space law in a joint move as in every motion (docs/method.md
//! §11.6), so an arm resting where two joint axes line up stops the run with "singular
//! configuration" at once (a tester's `move to joints (0, 0, 0, 0, 0, 0) deg` checked clean
//! and stopped at κ = 2.2e6, the `wait` after it never began). A joint move *through* such a
//! configuration is not refused: the run samples it once a millisecond at the joints the
//! arm really has, and passes it at a condition number that depends on where those ticks
//! fall (the bundled grind_casting's first move turns joint 5 through 0 and completes;
//! refusing every crossing, as a straight motion's walk does, refused 336 of 795 scripts
//! whose runs complete).

use super::walk::{condition_number, STOP_CONDITION};
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::step::from_pose;
use crate::robot::dynamics::{JointVector, MAX_DOF};

impl Checker<'_> {
    /// The arm where the script starts it (`start joints …`), before any command: at a
    /// singular configuration (E053) the controller stops it on the first tick, and with the
    /// tool inside a part (E076) the simulator pushes them apart with a force past every
    /// limit (tester round 12: `start joints (0, 0, 0, 0, 0, 0) deg` then `wait`, and a start
    /// with the eraser inside the whiteboard, both stopped at t = 0 after a clean check).
    /// The same tests as a joint move's end and a free motion's samples.
    pub(super) fn start_clear(&mut self) {
        let Some((Ok(q), span)) = self.start.clone() else {
            return;
        };
        let q = super::reach::joint_vector(&q);
        if self.joint_move_regular(&q, &q, span).is_err() {
            return;
        }
        let (Some(tool), Some(cursor)) = (self.tool.as_ref(), self.cursor) else {
            return;
        };
        if self.workpieces.is_empty() {
            return;
        }
        let clearance = self
            .clearance
            .get_or_insert_with(|| crate::sim::clearance::Clearance::new(tool, &self.workpieces));
        let Some((part, depth)) = clearance.overlap(&cursor.pose, super::clearance::OVERLAP_TOLERANCE) else {
            return;
        };
        let name = self.workpieces[part].name.clone();
        let p = cursor.pose.translation.vector;
        self.error(
            Diagnostic::error(Code::E076, span, format!("the tool starts inside workpiece `{name}`"))
                .label(super::clearance::inside_label(&p, depth, &name))
                .help("start the arm with the tool clear of the parts, and approach them with a `contact`"),
        );
    }

    /// E053 for the joint move from `q0` to `q1` when either end is singular (above the
    /// walk's threshold, a tenth of the runtime's).
    pub(super) fn joint_move_regular(&mut self, q0: &JointVector, q1: &JointVector, span: Span) -> Checked<()> {
        let (Some(tool), Some(model)) = (self.tool.as_ref().map(|t| from_pose(&t.tcp)), self.loaded()) else {
            return Ok(());
        };
        let n = model.dof().min(MAX_DOF);
        for (q, end) in [(q1, "ends"), (q0, "starts")] {
            let f = self.memo.frames.frames(&model, &q.as_slice()[..n]);
            let condition = condition_number(&model.jacobian(&f, &tool).0, n);
            if condition <= STOP_CONDITION {
                continue;
            }
            let joints = (0..n)
                .map(|i| format!("{:.1}", q[i].to_degrees()))
                .collect::<Vec<_>>()
                .join(", ");
            let robot = self.robot.as_ref().map_or_else(String::new, |r| r.spec.name.clone());
            let condition = if condition.is_finite() {
                format!("{condition:.1e}")
            } else {
                "infinite".to_string()
            };
            let what = if q0 == q1 && span == self.start.as_ref().map_or(Span::default(), |s| s.1) {
                "the arm starts".to_string()
            } else {
                format!("the joint move {end}")
            };
            return Err(self.error(
                Diagnostic::error(Code::E053, span, format!("{what} at a singularity of `{robot}`"))
                    .label(format!(
                        "at joints ({joints}) deg: Jacobian condition number {condition}; the controller stops \
                         the arm above {:.0e}, and it rests there",
                        crate::robot::limits::SINGULAR_STOP_CONDITION
                    ))
                    .help(format!(
                        "the controller works in the tool's space in every motion, a joint move too: {} where \
                         no joint axes line up (bend the elbow and the wrist: joint 5 of a six-axis arm away from 0)",
                        if what == "the arm starts" { "start it" } else { "end it" }
                    )),
            ));
        }
        Ok(())
    }
}
