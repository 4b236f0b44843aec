//! The tool against the parts, as the simulator will build them, for the checker: a free
//! motion that sweeps the tool through a workpiece would stall against it in the run
//! (`target_not_reached`), so `check` looks first (E076). The colliders are made by the
//! same functions as [`super::World::new`]'s, so the two cannot disagree on a shape (a mesh part
//! as its collision mesh, `geometry::collision`, flat faces re-triangulated).

use super::build::{shape_collider, workpiece_collider};
use super::convert::*;
use crate::plan::{Plan, ToolSpec, WorkpieceSpec};
use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d_f64::prelude::*;

/// How far behind a point [`Clearance::surface_along`] looks for the surface there, m:
/// farther than any tool stands off a part it presses on.
pub const SURFACE_REACH: f64 = 1.0;

/// The tool's shape and the parts', built once per script.
pub struct Clearance {
    /// The tool's collider in the TCP frame: its +z face centred on the TCP.
    tool: Collider,
    parts: Vec<Collider>,
    /// The corners of the tool's bounding box in the TCP frame, and the farthest of them
    /// from the TCP, m: the cheap bounds below stand on them.
    tool_corners: [Vector3<f64>; 8],
    tool_radius: f64,
    /// Each part's bounding box in its own frame, with the world → part transform.
    part_boxes: Vec<PartBox>,
    /// Each part's collider where the script declares it (moved back by its deviation):
    /// the checker's walk runs on the declared parts.
    declared_at: Vec<rapier3d_f64::glamx::DPose3>,
}

/// A part's bounding box in its own frame.
struct PartBox {
    world_to_part: Isometry3<f64>,
    mins: Vector3<f64>,
    maxs: Vector3<f64>,
}

impl PartBox {
    /// The distance between this box and the box `[lo, hi]` (both in the part's frame), m:
    /// 0 where they meet. Any two shapes inside the boxes are at least this far apart.
    fn gap_to(&self, (lo, hi): (Vector3<f64>, Vector3<f64>)) -> f64 {
        let apart = |k: usize| (lo[k] - self.maxs[k]).max(self.mins[k] - hi[k]).max(0.0);
        Vector3::new(apart(0), apart(1), apart(2)).norm()
    }
}

/// The bounding box (in the frame `to_frame` maps into) of `corners` (TCP frame) with the
/// TCP at `tcp_pose`, widened by the boxes already in `acc`.
fn corner_box(
    to_frame: &Isometry3<f64>,
    tcp_pose: &Isometry3<f64>,
    corners: &[Vector3<f64>; 8],
    acc: Option<(Vector3<f64>, Vector3<f64>)>,
) -> (Vector3<f64>, Vector3<f64>) {
    let m = to_frame * tcp_pose;
    let r = m.rotation.to_rotation_matrix();
    let t = m.translation.vector;
    corners
        .iter()
        .fold(acc, |b, c| {
            let p = r * c + t;
            Some(b.map_or((p, p), |(lo, hi)| (lo.inf(&p), hi.sup(&p))))
        })
        .unwrap_or_default()
}

/// A surface a ray met ([`Clearance::normal_along`]).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceMet {
    /// Outward, world.
    pub normal: Vector3<f64>,
    pub part: usize,
    pub point_in_part: Point3<f64>,
    pub normal_in_part: Vector3<f64>,
}

impl Clearance {
    pub fn new(tool: &ToolSpec, specs: &[WorkpieceSpec]) -> Clearance {
        let shape_in_tool = Isometry3::translation(0.0, 0.0, -0.5 * tool.shape.depth());
        let tool = shape_collider(&tool.shape, &shape_in_tool).build();
        let parts: Vec<Collider> = specs.iter().map(|w| workpiece_collider(w, true).0).collect();
        let local_box = |c: &Collider| {
            let b = c.shape().compute_local_aabb();
            (vec_from_glam(b.mins), vec_from_glam(b.maxs))
        };
        let (lo, hi) = local_box(&tool);
        let in_tcp = pose_from_glam(tool.position());
        let tool_corners: [Vector3<f64>; 8] = std::array::from_fn(|i| {
            let pick = |k: usize| if i & (1 << k) == 0 { lo[k] } else { hi[k] };
            (in_tcp * Point3::new(pick(0), pick(1), pick(2))).coords
        });
        let tool_radius = tool_corners.iter().map(|c| c.norm()).fold(0.0, f64::max);
        let part_boxes = parts
            .iter()
            .map(|c| {
                let (mins, maxs) = local_box(c);
                PartBox {
                    world_to_part: pose_from_glam(c.position()).inverse(),
                    mins,
                    maxs,
                }
            })
            .collect();
        let declared_at = specs
            .iter()
            .zip(&parts)
            .map(|(w, c)| {
                let back = crate::plan::from_pose(&w.nominal) * crate::plan::from_pose(&w.actual).inverse();
                pose_to_glam(&(back * pose_from_glam(c.position())))
            })
            .collect();
        Clearance {
            tool,
            parts,
            tool_corners,
            tool_radius,
            part_boxes,
            declared_at,
        }
    }

    /// Part `i`'s collider pose: where the script declares it, or where it stands.
    fn part_at(&self, i: usize, declared: bool) -> &rapier3d_f64::glamx::DPose3 {
        if declared {
            &self.declared_at[i]
        } else {
            self.parts[i].position()
        }
    }

    /// The ray along `dir` (world, unit) from [`SURFACE_REACH`] behind `origin`.
    fn ray_behind(origin: &Vector3<f64>, dir: &Vector3<f64>) -> rapier3d_f64::parry::query::Ray {
        rapier3d_f64::parry::query::Ray::new(vec_to_glam(&(origin - dir * SURFACE_REACH)), vec_to_glam(dir))
    }

    /// Where the line through `origin` along `dir` (world; `dir` a unit vector) first meets
    /// a part, coming from [`SURFACE_REACH`] behind `origin`: how far along `dir` from
    /// `origin` (negative before it), m, and which part. A tool pressed along `dir` comes down
    /// on that surface there (E119's walk, `plan::surface::footprint_walk`). `declared`: the
    /// parts where the script declares them; otherwise where their deviation puts them.
    pub fn surface_along(&self, origin: &Vector3<f64>, dir: &Vector3<f64>, declared: bool) -> Option<(usize, f64)> {
        let ray = Self::ray_behind(origin, dir);
        (0..self.parts.len())
            .filter_map(|i| {
                let toi = self.parts[i]
                    .shape()
                    .cast_ray(self.part_at(i, declared), &ray, 2.0 * SURFACE_REACH, true)?;
                Some((i, toi - SURFACE_REACH))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The outward normal (world) of the surface the line through `origin` along `dir`
    /// first meets, coming from [`SURFACE_REACH`] behind it, on the parts where they stand
    /// (deviation included), as [`Clearance::surface_along`] finds that surface.
    /// Also the part, and the point met and the normal there in that part's own frame.
    pub fn normal_along(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<SurfaceMet> {
        let ray = Self::ray_behind(origin, dir);
        let (i, hit) = (0..self.parts.len())
            .filter_map(|i| {
                let hit = self.parts[i].shape().cast_ray_and_get_normal(
                    self.part_at(i, false),
                    &ray,
                    2.0 * SURFACE_REACH,
                    true,
                )?;
                Some((i, hit))
            })
            .min_by(|a, b| a.1.time_of_impact.total_cmp(&b.1.time_of_impact))?;
        let met = Point3::from(vec_from_glam(ray.point_at(hit.time_of_impact)));
        let to_part = pose_from_glam(self.part_at(i, false)).inverse();
        let normal = vec_from_glam(hit.normal);
        Some(SurfaceMet {
            normal,
            part: i,
            point_in_part: to_part * met,
            normal_in_part: to_part.rotation * normal,
        })
    }

    /// Whether, under the rectangle `[lo, hi]` (x, y) of the plane of `frame` (world), the
    /// first surface along the frame's z is one flat face turned towards the tool, with
    /// nothing above it: a box's face or a cylinder's end, met at the same height at the four
    /// corners, and no part in the slab from [`SURFACE_REACH`] behind the plane to just above
    /// that face. Such a face is convex, so it lies under the whole rectangle, and a tool's face
    /// anywhere over it rests at that one height: E119's walk has nothing to find (the
    /// common case, a wipe inside a board, answered in four rays and a test per part).
    pub fn flat_under(&self, frame: &Isometry3<f64>, lo: [f64; 2], hi: [f64; 2], declared: bool) -> bool {
        use rapier3d_f64::parry::shape::Cuboid;
        const SAME: f64 = 1e-9;
        let into = frame.rotation * Vector3::z();
        let mut face: Option<(usize, f64)> = None;
        for (x, y) in [(lo[0], lo[1]), (hi[0], lo[1]), (lo[0], hi[1]), (hi[0], hi[1])] {
            let ray = Self::ray_behind(&(frame * Point3::new(x, y, 0.0)).coords, &into);
            let hit = (0..self.parts.len())
                .filter_map(|i| {
                    let h = self.parts[i].shape().cast_ray_and_get_normal(
                        self.part_at(i, declared),
                        &ray,
                        2.0 * SURFACE_REACH,
                        true,
                    )?;
                    Some((i, h))
                })
                .min_by(|a, b| a.1.time_of_impact.total_cmp(&b.1.time_of_impact));
            let Some((i, h)) = hit else {
                return false;
            };
            let shape = self.parts[i].shape();
            let flat_convex = shape.as_cuboid().is_some() || shape.as_cylinder().is_some();
            let facing = vec_from_glam(h.normal).dot(&into) <= -(1.0 - SAME);
            let same = face.is_none_or(|(j, t)| j == i && (t - h.time_of_impact).abs() <= SAME);
            if !(flat_convex && facing && same) {
                return false;
            }
            face = Some((i, h.time_of_impact));
        }
        let Some((_, toi)) = face else {
            return false;
        };
        // The slab above the face, along the frame's z from the ray's start to 1 µm short.
        let depth = toi - 1e-6;
        if depth <= 0.0 {
            return false;
        }
        let slab = Cuboid::new(vec_to_glam(&Vector3::new(
            0.5 * (hi[0] - lo[0]).max(0.0) + 1e-6,
            0.5 * (hi[1] - lo[1]).max(0.0) + 1e-6,
            0.5 * depth,
        )));
        let centre = Point3::new(
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            -SURFACE_REACH + 0.5 * depth,
        );
        let slab_pose = pose_to_glam(&Isometry3::from_parts((frame * centre).coords.into(), frame.rotation));
        (0..self.parts.len()).all(|i| {
            rapier3d_f64::parry::query::intersection_test(
                &slab_pose,
                &slab,
                self.part_at(i, declared),
                self.parts[i].shape(),
            )
            .is_ok_and(|t| !t.intersecting)
        })
    }

    /// Whether the tool, its TCP at `tcp_pose` (world), meets a part where it stands going
    /// at most `most` m along `dir` (world, unit): a guarded approach with nothing in its way
    /// would not (E123). The TCP's own line first (the TCP lies on the tool's face, so the
    /// tool meets a part no later than it does), then the tool's shape swept. A tool
    /// already touching one meets it.
    pub fn meets_along(&self, tcp_pose: &Isometry3<f64>, dir: &Vector3<f64>, most: f64) -> bool {
        // Touching already (within 1 mm): the guard may hold at once, whichever way it goes.
        if self.contacts(tcp_pose, 1e-3).next().is_some() {
            return true;
        }
        let ray = rapier3d_f64::parry::query::Ray::new(vec_to_glam(&tcp_pose.translation.vector), vec_to_glam(dir));
        if self
            .parts
            .iter()
            .any(|p| p.shape().intersects_ray(p.position(), &ray, most))
        {
            return true;
        }
        let tool_pose = self.tool_pose(tcp_pose);
        let options = rapier3d_f64::parry::query::ShapeCastOptions::with_max_time_of_impact(most);
        self.parts.iter().any(|part| {
            rapier3d_f64::parry::query::cast_shapes(
                &tool_pose,
                vec_to_glam(dir),
                self.tool.shape(),
                part.position(),
                vec_to_glam(&Vector3::zeros()),
                part.shape(),
                options,
            )
            .is_ok_and(|hit| hit.is_some())
        })
    }

    /// A lower bound of [`Self::gap`], m: the distance from the tool's bounding box to the
    /// nearest part's, the tool's box taken in that part's frame (a few dozen flops per
    /// part, against parry's exact query of the shapes). E076's sweep asks it first.
    pub fn gap_bound(&self, tcp_pose: &Isometry3<f64>) -> f64 {
        self.part_boxes
            .iter()
            .map(|p| p.gap_to(corner_box(&p.world_to_part, tcp_pose, &self.tool_corners, None)))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether the tool clears every part all along the straight motion `from` → `to` (TCP,
    /// world; the position interpolated, the orientation slerped, as the checker's walk
    /// does), so that no sample of it can meet one. In a part's frame the tool's points
    /// stay in the hull of its corners at the two ends, widened by the sagitta of the
    /// turn, `r (1 − cos(θ/2))` for the farthest corner `r` from the TCP (a point turning
    /// by θ about the TCP leaves its chord by no more); the hull's bounding box is checked
    /// against the part's. `false` says only that the boxes meet.
    pub fn line_clear(&self, from: &Isometry3<f64>, to: &Isometry3<f64>) -> bool {
        let turn = from.rotation.angle_to(&to.rotation).min(std::f64::consts::PI);
        let sagitta = self.tool_radius * (1.0 - (0.5 * turn).cos()) + 1e-9;
        let widen = Vector3::repeat(sagitta);
        self.part_boxes.iter().all(|p| {
            let ends = corner_box(&p.world_to_part, from, &self.tool_corners, None);
            let (lo, hi) = corner_box(&p.world_to_part, to, &self.tool_corners, Some(ends));
            p.gap_to((lo - widen, hi + widen)) > 0.0
        })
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

    /// How far past its first touch of a part (where the script declares the parts) the
    /// tool is at `tcp_pose` (world), measured along `into` (world, unit) from `back` m
    /// behind it: the part it meets first and `back − t` for the distance `t` it goes
    /// before touching (`back` when it overlaps a part already there); `None` when it goes
    /// the whole way untouched. A tool resting on a face it presses along `into` is 0 past
    /// it; one whose rim meets a wall first is as deep as the wall holds it back (E124).
    /// A sweep, not a penetration depth: against a mesh, whose triangles are thin, parry's
    /// contact depth can be a sideways way out of one triangle, millimetres where the
    /// face only rests on the next (a flat disc on the casting's faceted crown).
    pub fn past_touch_declared(
        &self,
        tcp_pose: &Isometry3<f64>,
        into: &Vector3<f64>,
        back: f64,
    ) -> Option<(usize, f64)> {
        let options = rapier3d_f64::parry::query::ShapeCastOptions::with_max_time_of_impact(back);
        self.sweep_tool(tcp_pose, into, back, options, true)
            .map(|(i, hit)| (i, back - hit.time_of_impact))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Each part the tool meets, its TCP at `tcp_pose` moved `back` against `into` and cast
    /// along `into` with `options`, where the script declares the parts or where they stand.
    fn sweep_tool<'a>(
        &'a self,
        tcp_pose: &Isometry3<f64>,
        into: &'a Vector3<f64>,
        back: f64,
        options: rapier3d_f64::parry::query::ShapeCastOptions,
        declared: bool,
    ) -> impl Iterator<Item = (usize, rapier3d_f64::parry::query::ShapeCastHit)> + 'a {
        let start = Isometry3::from_parts((tcp_pose.translation.vector - into * back).into(), tcp_pose.rotation);
        let tool_pose = self.tool_pose(&start);
        (0..self.parts.len()).filter_map(move |i| {
            let hit = rapier3d_f64::parry::query::cast_shapes(
                &tool_pose,
                vec_to_glam(into),
                self.tool.shape(),
                self.part_at(i, declared),
                vec_to_glam(&Vector3::zeros()),
                self.parts[i].shape(),
                options,
            )
            .ok()
            .flatten()?;
            Some((i, hit))
        })
    }

    /// Where the tool, its TCP at `tcp_pose` (world) moved `back` (m) against `into`
    /// (world, unit) and swept along `into` for up to `2 back`, first touches a part where
    /// it stands (deviation included): the part, and the touching point carried back to
    /// where the script declares that part (world). `None` when the sweep touches nothing.
    /// An edge's pass asks this where a deviation moves the part: a point far from the
    /// declared edge is a face the pass would work instead (E124).
    pub fn first_touch_standing(
        &self,
        tcp_pose: &Isometry3<f64>,
        into: &Vector3<f64>,
        back: f64,
    ) -> Option<(usize, Vector3<f64>)> {
        let mut options = rapier3d_f64::parry::query::ShapeCastOptions::with_max_time_of_impact(2.0 * back);
        options.compute_impact_geometry_on_penetration = true;
        let (i, hit) = self
            .sweep_tool(tcp_pose, into, back, options, false)
            .min_by(|a, b| a.1.time_of_impact.total_cmp(&b.1.time_of_impact))?;
        let declared = pose_from_glam(self.part_at(i, true)) * Point3::from(vec_from_glam(hit.witness2));
        Some((i, declared.coords))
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

/// The part a work frame at `origin` (world) lies on: the one whose surface is nearest it
/// (`colliders`: each part's collider where it stands), and with a single part that part,
/// with no query. The simulator measures the tilt against it ([`super::World`]'s
/// `actual_surface`) and the checker asks it of the parts where it believes them (E120), so
/// the two name the same part. A tester's scene with a second, untouched block nearer by its
/// frame's origin had the wipe on the housing measured against the block's tilt.
pub fn part_under<'c>(colliders: impl ExactSizeIterator<Item = &'c Collider>, origin: &Vector3<f64>) -> Option<usize> {
    if colliders.len() <= 1 {
        return (colliders.len() == 1).then_some(0);
    }
    let p = vec_to_glam(origin);
    colliders
        .enumerate()
        .map(|(i, c)| (i, c.shape().distance_to_point(c.position(), p, true)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

impl Clearance {
    /// [`part_under`] the parts where the plan believes them.
    pub fn part_under(&self, origin: &Vector3<f64>) -> Option<usize> {
        part_under(self.parts.iter(), origin)
    }
}

/// The gap between the tool, its TCP at `tcp_pose` (world), and the nearest workpiece at its
/// actual pose, m; negative where they overlap (the penetration depth). It is measured on the
/// very colliders [`super::World::new`] builds, so a scene can check that a pose is out of
/// contact on the real parts, whatever their deviation (`bench::scene`'s stand-off test).
pub fn tool_clearance(plan: &Plan, tcp_pose: &Isometry3<f64>) -> f64 {
    Clearance::new(&plan.tool, &plan.workpieces).signed_gap(tcp_pose)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The part under a frame's origin is the one whose surface is nearest it, not the one
    /// whose own frame's origin is nearest (a tester's untouched block beside the housing).
    #[test]
    fn the_part_under_a_point_is_the_nearest_surface() {
        // A long slab whose centre is 0.3 m away, and a small block 0.1 m away.
        let slab = ColliderBuilder::cuboid(0.5, 0.5, 0.01)
            .translation(vec_to_glam(&Vector3::new(0.3, 0.0, -0.01)))
            .build();
        let block = ColliderBuilder::cuboid(0.02, 0.02, 0.02)
            .translation(vec_to_glam(&Vector3::new(0.0, 0.1, 0.05)))
            .build();
        let on_slab = Vector3::zeros();
        assert_eq!(part_under([&slab, &block].into_iter(), &on_slab), Some(0));
        assert_eq!(part_under([&block].into_iter(), &on_slab), Some(0));
        assert_eq!(part_under(std::iter::empty::<&Collider>(), &on_slab), None);
    }
}
