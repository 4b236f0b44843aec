//! The tool against the parts, as the simulator will build them, for the checker: a free
//! motion that sweeps the tool through a workpiece would stall against it in the run
//! (`target_not_reached`), so `check` looks first (E076). The colliders are made by the
//! same functions as [`super::World::new`]'s, so the two cannot disagree on a shape.

use super::build::{shape_collider, workpiece_collider};
use super::convert::*;
use crate::plan::{ToolSpec, WorkpieceSpec};
use nalgebra::Isometry3;
use rapier3d_f64::prelude::*;

/// The tool's shape and the parts', built once per script.
pub struct Clearance {
    /// The tool's collider in the TCP frame: its +z face centred on the TCP.
    tool: Collider,
    parts: Vec<Collider>,
}

impl Clearance {
    pub fn new(tool: &ToolSpec, parts: &[WorkpieceSpec]) -> Clearance {
        let shape_in_tool = Isometry3::translation(0.0, 0.0, -0.5 * tool.shape.depth());
        Clearance {
            tool: shape_collider(&tool.shape, &shape_in_tool).build(),
            parts: parts.iter().map(|w| workpiece_collider(w).0).collect(),
        }
    }

    /// The part the tool, its TCP at `tcp_pose` (world), overlaps deepest, and by how much
    /// (m, > `tolerance`); `None` when it is clear of every part within `tolerance`.
    pub fn overlap(&self, tcp_pose: &Isometry3<f64>, tolerance: f64) -> Option<(usize, f64)> {
        let tool_pose = pose_to_glam(&(tcp_pose * pose_from_glam(self.tool.position())));
        self.parts
            .iter()
            .enumerate()
            .filter_map(|(i, part)| {
                let c = rapier3d_f64::parry::query::contact(
                    &tool_pose,
                    self.tool.shape(),
                    part.position(),
                    part.shape(),
                    0.0,
                )
                .ok()
                .flatten()?;
                (-c.dist > tolerance).then_some((i, -c.dist))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}
