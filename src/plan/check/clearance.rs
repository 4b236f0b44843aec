//! Free motions clear of the parts (E076). A `move` or `move linear` that sweeps the tool
//! through a declared workpiece cannot be run: the tool meets the part, the move stalls
//! short of its target pressing on it, and the run stops (`target_not_reached`). The
//! checker samples the tool along the motion — a joint move's arc (the joints interpolated
//! as the runtime does), a linear move's straight line — against the parts as the
//! simulator builds them ([`crate::sim::clearance`]).
//!
//! Cost (the parse benchmark, issue 20): the exact parry queries are asked only where the
//! bounding boxes do not already decide — a straight motion whose swept box clears every
//! part is one test, and a sample whose tool box clears the parts' boxes by more than the
//! tolerance skips ahead by that gap without a query.

use super::walk::{interpolate, joint_vector};
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::sim::clearance::Clearance;
use nalgebra::Isometry3;

/// How deep the tool may reach into a part on a free motion before it counts, m: contact
/// at a motion's start (leaving a surface) and numerical touching are not collisions.
pub(super) const OVERLAP_TOLERANCE: f64 = 0.001;
/// Largest joint step between two samples of a joint move, rad (1°).
const JOINT_SAMPLE: f64 = std::f64::consts::PI / 180.0;
/// Largest TCP step between two samples of a linear move, m.
const LINE_SAMPLE: f64 = 0.002;
/// Samples per motion at most (a 2 m line at 2 mm, a 180° joint move at 1° fit).
const MAX_SAMPLES: usize = 1000;

/// E076's label: where the TCP is (world) and how deep (m) the tool is inside `name`.
pub(super) fn inside_label(p: &nalgebra::Vector3<f64>, depth: f64, name: &str) -> String {
    format!(
        "the TCP at ({:.3}, {:.3}, {:.3}) m in `world`, the tool {:.1} mm inside `{name}`",
        p.x,
        p.y,
        p.z,
        depth * 1e3
    )
}

/// The deepest overlap of a motion: the part, the depth (m) and the TCP pose there.
pub(super) type Overlap = Option<(usize, f64, Isometry3<f64>)>;

/// The TCP pose a fraction of the way along a motion.
type PoseAlong<'a> = Box<dyn Fn(f64) -> Isometry3<f64> + 'a>;

/// A free motion as the runtime interpolates it.
pub(super) enum FreeMotion<'a> {
    /// Joint space, from the cursor's joints to `to` (rad).
    Joints { from: &'a [f64], to: &'a [f64] },
    /// A straight TCP line (position interpolated, orientation slerped).
    Line { from: Isometry3<f64>, to: Isometry3<f64> },
}

impl Checker<'_> {
    /// E076 at `span` when the tool would pass through a workpiece on `motion`.
    pub(super) fn free_motion_clear(&mut self, motion: FreeMotion<'_>, span: Span, command: &str) -> Checked<()> {
        let Some((part, depth, at)) = self.first_overlap(motion) else {
            return Ok(());
        };
        let name = self.workpieces[part].name.clone();
        let p = at.translation.vector;
        Err(self.error(
            Diagnostic::error(Code::E076, span, format!("the tool passes through workpiece `{name}` on this `{command}`"))
                .label(inside_label(&p, depth, &name))
                .help(if command == "retreat" {
                    format!(
                        "a retreat backs away opposite the last approach, or `along` the direction it names: \
                         give the direction away from `{name}` (`retreat 50 mm along -z in FRAME`)"
                    )
                } else if command == "move" {
                    format!(
                        "a joint move sweeps the tool along an arc, not a line: go round `{name}` (a `move linear` to a pose clear above it first), \
                         or check where it stands — a workpiece's frame is on its surface, the part behind it along the frame's +z"
                    )
                } else {
                    format!(
                        "go round `{name}` (a pose clear of it first), or check where it stands — a workpiece's frame is on its surface, \
                         the part behind it along the frame's +z"
                    )
                }),
        ))
    }

    /// The sample of `motion` (after its start) where the tool overlaps a part deepest: the
    /// part, the depth (m) and the TCP pose there.
    fn first_overlap(&mut self, motion: FreeMotion<'_>) -> Overlap {
        if self.robot.is_none() || self.tool.is_none() || self.workpieces.is_empty() {
            return None;
        }
        let key = motion_key(&motion);
        if let Some(known) = self.overlaps.get(&key) {
            return *known;
        }
        let found = self.sweep(motion);
        self.overlaps.insert(key, found);
        found
    }

    /// [`Self::first_overlap`] computed: the motion sampled against the parts.
    fn sweep(&mut self, motion: FreeMotion<'_>) -> Overlap {
        let (Some(robot), Some(tool)) = (&self.robot, &self.tool) else {
            return None;
        };
        let tcp = crate::plan::from_pose(&tool.tcp);
        let clearance = self
            .clearance
            .get_or_insert_with(|| Clearance::new(tool, &self.workpieces));
        // The farthest a point of the tool is from the TCP (its +z face is centred on it).
        let tool_size = tool.shape.largest() + tool.shape.depth();
        // A straight motion whose swept box clears every part's box cannot meet one: one
        // test instead of a query per sample (the usual case, a line or a retreat in the air).
        if let FreeMotion::Line { from, to } = &motion {
            if clearance.line_clear(from, to) {
                return None;
            }
        }
        let (count, per_sample, pose_at): (usize, f64, PoseAlong<'_>) = match motion {
            FreeMotion::Joints { from, to } => {
                let span = from.iter().zip(to).map(|(a, b)| (b - a).abs()).fold(0.0, f64::max);
                let (a, b) = (joint_vector(from), joint_vector(to));
                let n = robot.model.dof();
                let model = &robot.model;
                let pose = move |t: f64| {
                    let q = a + (b - a) * t;
                    model.tip_pose(&q.as_slice()[..n]) * tcp
                };
                let steps = ((span / JOINT_SAMPLE).ceil() as usize).clamp(1, MAX_SAMPLES);
                // A point of the tool moves at most its distance from a joint's axis per
                // radian of that joint, and that distance is at most the links after the
                // joint, the tip offset, the TCP offset and the tool's size: whatever the
                // configuration, so it costs no kinematics (the wrist's joints move the tool
                // far less than the shoulder's). A prismatic joint moves it by its travel.
                let outboard =
                    tcp.translation.vector.norm() + robot.model.tip_offset.translation.vector.norm() + tool_size;
                let mut lever = vec![0.0; n];
                let mut beyond = outboard;
                for j in (0..n).rev() {
                    let joint = &robot.model.joints[j];
                    lever[j] = if joint.kind == crate::robot::JointKind::Prismatic {
                        1.0
                    } else {
                        beyond
                    };
                    beyond += joint.origin.translation.vector.norm();
                }
                let moved: f64 = from
                    .iter()
                    .zip(to)
                    .zip(&lever)
                    .map(|((a, b), r)| (b - a).abs() * r)
                    .sum();
                (steps, moved / steps as f64, Box::new(pose))
            }
            FreeMotion::Line { from, to } => {
                let length = (to.translation.vector - from.translation.vector).norm();
                let turn = from.rotation.angle_to(&to.rotation);
                let steps = ((length / LINE_SAMPLE).max(turn / JOINT_SAMPLE).ceil() as usize).clamp(1, MAX_SAMPLES);
                // The TCP's step, and the tool's points turning about it.
                let per_sample = (length + turn * tool_size) / steps as f64;
                (steps, per_sample, Box::new(move |t: f64| interpolate(&from, &to, t)))
            }
        };
        // The first sample is where the motion starts: leaving a surface is not a collision.
        // Conservative advancement: where the tool is `d` clear of every part, no sample
        // closer than `d` along the sweep can touch one, so those are skipped. The deepest
        // point of the sweep is kept, so the message says how far into the part it goes.
        // A motion that starts in contact (leaving a surface; the cursor is where the script
        // put the surface, the real part may be nearer by its deviation) counts only where it
        // goes deeper than it starts.
        let at_start = pose_at(0.0);
        let start = if clearance.gap_bound(&at_start) > 0.0 || clearance.gap(&at_start) > 0.0 {
            0.0
        } else {
            clearance.overlap(&at_start, 0.0).map_or(0.0, |(_, depth)| depth)
        };
        let tolerance = start + OVERLAP_TOLERANCE;
        let mut deepest: Overlap = None;
        let mut k = 1;
        while k <= count {
            let at = pose_at(k as f64 / count as f64);
            // The bounding boxes' gap first: where it already clears the tolerance, it is a
            // (smaller) skip as sound as the exact one, at a fraction of parry's cost. Only
            // the samples skipped change, never the samples that overlap: each of those is
            // visited either way, so the deepest one found is the same.
            let bound = clearance.gap_bound(&at);
            let gap = if bound > OVERLAP_TOLERANCE {
                bound
            } else {
                clearance.gap(&at)
            };
            if gap > OVERLAP_TOLERANCE {
                k += ((gap / per_sample).floor() as usize).max(1);
                continue;
            }
            if let Some((part, depth)) = clearance.overlap(&at, tolerance) {
                if deepest.is_none_or(|d| depth > d.1) {
                    deepest = Some((part, depth, at));
                }
            }
            k += 1;
        }
        deepest
    }
}

/// Every bit a motion's sweep depends on besides the arm, the tool and the parts (which do
/// not change while the commands are checked): its kind and both ends.
fn motion_key(motion: &FreeMotion<'_>) -> Vec<u64> {
    let pose = |p: &Isometry3<f64>| {
        let (t, r) = (p.translation.vector, p.rotation.coords);
        [t.x, t.y, t.z, r.x, r.y, r.z, r.w].map(f64::to_bits)
    };
    match motion {
        FreeMotion::Joints { from, to } => {
            let mut k = Vec::with_capacity(2 + from.len() + to.len());
            k.extend([0, from.len() as u64]);
            k.extend(from.iter().chain(to.iter()).map(|v| v.to_bits()));
            k
        }
        FreeMotion::Line { from, to } => {
            let mut k = Vec::with_capacity(15);
            k.push(1);
            k.extend(pose(from));
            k.extend(pose(to));
            k
        }
    }
}
