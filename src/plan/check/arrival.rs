//! How the tool arrives at a hybrid step. A `wipe`, `follow edge` or `hold` holds its
//! orientation (the `orientation` clause, in its frame) on the position-controlled
//! rotations from its first tick (eq. (5): `S_o` selects them); it does not plan a turn.
//! A tool that arrives turned about one of those axes would be wrenched round in contact:
//! a step in the orientation reference, which the run meets as a joint-speed stop or an
//! inverse kinematics that misses its target. The checker compares the two (E075).

use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::step::Switching;
use nalgebra::{Isometry3, UnitQuaternion};

/// The largest turn about a position-controlled rotation accepted at a hybrid step's start,
/// rad. A tool that arrives within it is pulled onto the step's orientation by the
/// orientation stiffness in the ramp (the bundled programs arrive within 0.1°); a 20° turn
/// of a sanding disc in contact stopped on joint 6's speed.
pub(super) const MAX_ARRIVAL_TURN: f64 = 2.0 * std::f64::consts::PI / 180.0;

impl Checker<'_> {
    /// E075: the tool arrives with its face turned from the step's plane (`plane`: the
    /// frame's orientation where the path starts, world) by the step's tilt limit or more.
    /// The tilt is supervised from the step's first tick against that plane on the real
    /// part (`sim::World::actual_surface`), so the run stops there, whatever a moment loop
    /// would have done (a tool that landed flat in one frame, then held in a face frame on
    /// the surface 11.5° from it, stopped after 0.11 s). A turn about a position-controlled
    /// rotation is [`Checker::arrival_turn`]'s.
    pub(super) fn arrival_tilt(
        &mut self,
        frame: &Isometry3<f64>,
        plane: UnitQuaternion<f64>,
        limits: &crate::plan::step::Limits,
        (at, command): (Span, &str),
    ) -> Checked<()> {
        let Some(cursor) = self.cursor.as_ref() else {
            return Ok(());
        };
        let face = cursor.pose.rotation * nalgebra::Vector3::z();
        let moved = self
            .part_moved(frame)
            .map_or_else(UnitQuaternion::identity, |(_, m)| m.rotation);
        let tilt = face.angle(&(moved * plane * nalgebra::Vector3::z()));
        if tilt < limits.tilt {
            return Ok(());
        }
        Err(self.error(
            Diagnostic::error(
                Code::E075,
                at,
                format!(
                    "the tool arrives at this `{command}` with its face turned {:.1}° from the frame's plane, at or over its tilt limit of {:.1}°",
                    tilt.to_degrees(),
                    limits.tilt.to_degrees()
                ),
            )
            .label("the tilt is supervised from the step's first tick: the run stops there")
            .help(format!(
                "arrive in this frame: make the approach (`move to pose in …`, `contact in …`) in the frame of this `{command}`, or raise `limit tilt`"
            )),
        ))
    }

    /// E075: the tool arrives (where the previous motion left it) turned about a
    /// position-controlled rotation of the step by more than [`MAX_ARRIVAL_TURN`].
    /// `target` is the step's orientation in the world; `at` is the `orientation` clause's
    /// text, or the step's header when it has none.
    pub(super) fn arrival_turn(
        &mut self,
        frame: &Isometry3<f64>,
        target: UnitQuaternion<f64>,
        switching: &Switching,
        (at, has_clause, command): (Span, bool, &str),
    ) -> Checked<()> {
        let Some(cursor) = self.cursor.as_ref() else {
            return Ok(());
        };
        // The turn from the step's orientation to the tool's, in the step's own axes.
        let turn = (target.inverse() * cursor.pose.rotation).scaled_axis();
        let worst = (0..3)
            .filter(|&i| switching.s_o[i] == 1)
            .map(|i| (i, turn[i]))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        let Some((axis, angle)) = worst else {
            return Ok(());
        };
        if angle.abs() <= MAX_ARRIVAL_TURN {
            return Ok(());
        }
        // What the tool arrives with, in the frame's rpy, on the position-controlled
        // rotations only (the moment-controlled ones take the current angle, eq. (5)).
        let (r, p, y) = (frame.rotation.inverse() * cursor.pose.rotation).euler_angles();
        let arrive = [r, p, y];
        let keep: Vec<String> = (0..3)
            .map(|i| {
                let v = if switching.s_o[i] == 1 {
                    arrive[i].to_degrees()
                } else {
                    0.0
                };
                let v = if v.abs() < 0.05 { 0.0 } else { v };
                format!("{v:.1}")
            })
            .collect();
        let axis_name = ['x', 'y', 'z'][axis];
        let clause = if has_clause {
            "its `orientation`"
        } else {
            "its orientation (the frame's, no `orientation` clause)"
        };
        Err(self.error(
            Diagnostic::error(
                Code::E075,
                at,
                format!(
                    "the tool arrives at this `{command}` turned {:.1}° about {axis_name} from {clause}",
                    angle.abs().to_degrees()
                ),
            )
            .label(format!(
                "{:.1}° about the frame's {axis_name}, a position-controlled rotation",
                angle.to_degrees()
            ))
            .help(format!(
                "a hybrid step holds its orientation from its first tick and does not turn the tool in contact: \
                 give the step `orientation rpy ({}) deg` (how the tool arrives), or arrive with the step's \
                 orientation (the pose before the approach turned to match)",
                keep.join(", ")
            )),
        ))
    }
}
