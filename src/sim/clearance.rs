//! The tool against the parts, as the simulator will build them, for the checker: a free
//! motion that sweeps the tool through a workpiece would stall against it in the run
//! (`target_not_reached`), so `check` looks first (E076). The colliders are made by the
//! same functions as [`super::World::new`]'s, so the two cannot disagree on a shape (a mesh part
//! as its collision mesh, `geometry::collision`, flat faces re-triangulated).

use super::build::{shape_collider, workpiece_collider};
use super::convert::*;
use crate::plan::{Plan, ToolSpec, WorkpieceSpec};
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
            parts: parts.iter().map(|w| workpiece_collider(w, true).0).collect(),
        }
    }

    /// The tool's pose (world) with its TCP at `tcp_pose`.
    fn tool_pose(&self, tcp_pose: &Isometry3<f64>) -> rapier3d_f64::glamx::DPose3 {
        pose_to_glam(&(tcp_pose * pose_from_glam(self.tool.position())))
    }

    /// Per part within `prediction` (m) of the tool at `tcp_pose`, its signed distance: the
    /// gap, negative where they overlap (the penetration depth).
    fn contacts(&self, tcp_pose: &Isometry3<f64>, prediction: f64) -> impl Iterator<Item = (usize, f64)> + '_ {
        let tool_pose = self.tool_pose(tcp_pose);
        self.parts.iter().enumerate().filter_map(move |(i, part)| {
            let c = rapier3d_f64::parry::query::contact(
                &tool_pose,
                self.tool.shape(),
                part.position(),
                part.shape(),
                prediction,
            )
            .ok()
            .flatten()?;
            Some((i, c.dist))
        })
    }

    /// How far the tool, its TCP at `tcp_pose` (world), is from the nearest part, m (0 where
    /// they touch or overlap).
    pub fn gap(&self, tcp_pose: &Isometry3<f64>) -> f64 {
        let tool_pose = self.tool_pose(tcp_pose);
        self.parts
            .iter()
            .map(|part| {
                rapier3d_f64::parry::query::distance(&tool_pose, self.tool.shape(), part.position(), part.shape())
                    .map_or(0.0, |d| d.distance)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The gap to the nearest part within 1 m, m, negative where they overlap (the
    /// penetration depth); infinite beyond 1 m (beyond any stand-off a scene uses).
    pub fn signed_gap(&self, tcp_pose: &Isometry3<f64>) -> f64 {
        self.contacts(tcp_pose, 1.0)
            .map(|(_, d)| d)
            .fold(f64::INFINITY, f64::min)
    }

    /// The part the tool, its TCP at `tcp_pose` (world), overlaps deepest, and by how much
    /// (m, > `tolerance`); `None` when it is clear of every part within `tolerance`.
    pub fn overlap(&self, tcp_pose: &Isometry3<f64>, tolerance: f64) -> Option<(usize, f64)> {
        self.contacts(tcp_pose, 0.0)
            .filter(|&(_, d)| -d > tolerance)
            .map(|(i, d)| (i, -d))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The gap between the tool, its TCP at `tcp_pose` (world), and the nearest workpiece at its
/// actual pose, m; negative where they overlap (the penetration depth). It is measured on the
/// very colliders [`super::World::new`] builds, so a scene can check that a pose is out of
/// contact on the real parts, whatever their deviation (`bench::scene`'s stand-off test).
pub fn tool_clearance(plan: &Plan, tcp_pose: &Isometry3<f64>) -> f64 {
    Clearance::new(&plan.tool, &plan.workpieces).signed_gap(tcp_pose)
}
