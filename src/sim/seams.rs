//! Contact with a mesh workpiece as with the surface it tessellates: contact points that
//! exist only because a flat face was cut into triangles are dropped before rapier solves.
//!
//! parry makes one contact manifold per triangle under the tool: the tool face clipped by
//! that triangle, so its points are the tool's corners inside the triangle, the triangle's
//! corners inside the tool face, and the crossings of the two outlines. rapier merges the
//! manifolds of one contact plane into a cluster and solves at most four of its points,
//! chosen by depth and spread (`manifold_reduction.rs`), after merging points closer than a
//! quarter of the prediction distance (5 mm) and keeping at most 255 (`contact_clustering.rs`).
//! On a finely tessellated flat face the cluster holds hundreds of seam points; the merge
//! drops the tool face's corners for a seam point up to 5 mm inside, the four solved points
//! are a different quadrilateral inside the face every few ticks as seams pass, and the load
//! jumps between them: measured on the seam test (tests/mesh.rs, 5 mm triangles), the solved
//! points sat up to 9 mm inside the corners and the force RMS error was 55 % above the box's,
//! whose four solved points are its corners on every tick.
//!
//! A point made by a seam between two coplanar triangles (a tool edge crossing it) or by a
//! vertex inside a flat region (lying inside the tool face or on a tool edge) lies inside
//! the contact polygon of the untessellated face, between points that stay: the tool's
//! corners on the face, and the crossings with and corners of the face's real outline (sharp
//! or boundary edges). Dropping it changes no contact the solid makes; curved regions, whose
//! seams are real creases, keep every point, and so does a ball tool (one point per triangle,
//! wherever it lies). The filter wraps parry's own dispatcher and only edits its output.

use rapier3d_f64::parry::math::{Pose, Real, Vector};
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifold, ContactManifoldsWorkspace, DefaultQueryDispatcher, NonlinearRigidMotion,
    PersistentQueryDispatcher, QueryDispatcher, ShapeCastHit, ShapeCastOptions, ShapeDistance, ShapeIntersection,
    TrackedContact, Unsupported,
};
use rapier3d_f64::parry::shape::{FeatureId, Shape, TriMesh};

/// Two faces are coplanar when their normals differ by less than this, rad: the collision
/// mesh's own flat-region angle ([`crate::geometry::PLANAR_RAD`], where the tolerances are
/// set and argued), so a seam the collision mesh left between coplanar triangles is one this
/// filter drops. A dropped point lies at most this angle times its distance from the kept
/// ones (≤ 10 µm across a 0.1 m tool) off their plane, against a contact depth of about 0.5 mm.
pub const COPLANAR_RAD: f64 = crate::geometry::PLANAR_RAD;

/// Per triangle: bit `k` (0–2) its edge from corner `k` to corner `k + 1` is a seam between
/// coplanar faces; bit `3 + k` its corner `k` lies inside a flat region (every face around
/// it coplanar, every edge at it a seam).
const SEAM_EDGE: u8 = 1;
const FLAT_VERTEX: u8 = 8;

/// The seams of one triangle mesh, found by the identity of its vertex buffer (rapier hands
/// the dispatcher shapes, not colliders; a fixed mesh's buffer never moves).
struct MeshSeams {
    key: (usize, usize),
    flags: Vec<u8>,
    /// Its sharp convex edges ([`super::rim`]).
    rims: super::rim::Rims,
}

/// parry's dispatcher with the tessellation's seam points taken out of the contact manifolds
/// of the meshes it was built for.
#[derive(Default)]
pub struct SeamFilter {
    meshes: Vec<MeshSeams>,
    /// The prediction distance for a pair with a mesh, if smaller than rapier's.
    prediction: Option<Real>,
}

fn key(mesh: &TriMesh) -> (usize, usize) {
    (mesh.vertices().as_ptr() as usize, mesh.num_triangles())
}

impl SeamFilter {
    /// A filter that also caps the prediction distance of pairs with a mesh at `prediction`
    /// (m; `None`: rapier's own).
    pub fn with_prediction(prediction: Option<Real>) -> Self {
        SeamFilter {
            meshes: Vec::new(),
            prediction,
        }
    }

    /// Find the seams of `mesh` (parry's own vertices and triangles: what the contacts name).
    pub fn add(&mut self, mesh: &TriMesh) {
        let shape = crate::geometry::Mesh {
            vertices: mesh.vertices().iter().map(|v| [v.x, v.y, v.z]).collect(),
            triangles: mesh.indices().to_vec(),
        };
        self.meshes.push(MeshSeams {
            key: key(mesh),
            flags: seam_flags(&shape),
            rims: super::rim::Rims::of(&shape),
        });
    }

    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }

    /// What this filter found of `mesh`, if it was built for it.
    fn of(&self, mesh: &TriMesh) -> Option<&MeshSeams> {
        let k = key(mesh);
        self.meshes.iter().find(|m| m.key == k)
    }

    /// Drop the seam points (`flags`, [`seam_flags`]) from the manifolds of a mesh against a
    /// box or cylinder tool; `mesh_first`: the mesh is the pair's shape 1.
    fn filter<M, C: Copy>(
        pos12: &Pose,
        (tool, mesh_first): (&dyn Shape, bool),
        flags: &[u8],
        manifolds: &mut [ContactManifold<M, C>],
    ) {
        let mut corners = BoxCorners::new(tool);
        for (i, m) in manifolds.iter_mut().enumerate() {
            let triangle = if mesh_first { m.subshape1 } else { m.subshape2 };
            let Some(&f) = flags.get(triangle as usize) else {
                continue;
            };
            if f == 0 {
                continue;
            }
            m.points.retain(|p| {
                let (on_mesh, on_tool, at) = if mesh_first {
                    (p.fid1, p.fid2, p.local_p2)
                } else {
                    (p.fid2, p.fid1, p.local_p1)
                };
                let seam = match on_mesh.unpack() {
                    // A tool edge crossing a seam between coplanar faces.
                    FeatureId::Edge(k) => f & (SEAM_EDGE << k) != 0 && on_tool.is_edge(),
                    // A vertex inside a flat region, inside the tool face or on a tool edge.
                    FeatureId::Vertex(k) => f & (FLAT_VERTEX << k) != 0 && !on_tool.is_vertex(),
                    _ => false,
                };
                // A tool corner lying on a seam (to rounding) may come out of the clipping as
                // a crossing or a vertex at the corner, not as the corner: it stays.
                let keep = !seam || at_tool_corner(tool, at);
                if let Some(c) = corners.as_mut() {
                    c.see(i, p, at, keep);
                }
                keep
            });
        }
        if let Some(c) = corners {
            c.restore(pos12, mesh_first, manifolds);
        }
    }
}

/// A box corner stands for itself only if its own triangle's manifold has it: where the box
/// overhangs a seam by less than the contact depth, parry's separating-axis test picks the
/// box's side for that sliver of a triangle, and the internal-edge fix then discards the
/// sliver's manifold (a sideways normal on a flat face is the bump it exists to prevent).
/// Without seam points the corner would go unsolved; measured on the seam test, a corner
/// 3 µm over a seam had only the crossing beside it. So a corner with no kept point near it
/// takes the nearest seam point, moved onto the corner along the face.
struct BoxCorners<C> {
    half: Vector,
    /// Per corner (by the signs of x, y, z): a kept point stands for it, and the nearest
    /// dropped seam point (its manifold, the point, how far from the corner).
    kept: [bool; 8],
    nearest: [Option<(usize, TrackedContact<C>, f64)>; 8],
}

/// How far from a box corner a point stands for it: the overhang at which a sliver's manifold
/// is discarded is at most the contact depth, so a few depths, and 0.1 mm near touch-down.
const CORNER_REACH_DEPTHS: f64 = 4.0;
const CORNER_REACH_MIN: f64 = 1e-4;

impl<C: Copy> BoxCorners<C> {
    fn new(tool: &dyn Shape) -> Option<Self> {
        tool.as_cuboid().map(|b| BoxCorners {
            half: b.half_extents,
            kept: [false; 8],
            nearest: [None; 8],
        })
    }

    /// The corner nearest `at` (the box's frame) and its index.
    fn corner(&self, at: Vector) -> (usize, Vector) {
        let s = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
        let c = Vector::new(s(at.x) * self.half.x, s(at.y) * self.half.y, s(at.z) * self.half.z);
        let k = usize::from(at.x < 0.0) | usize::from(at.y < 0.0) << 1 | usize::from(at.z < 0.0) << 2;
        (k, c)
    }

    fn see(&mut self, manifold: usize, p: &TrackedContact<C>, at: Vector, kept: bool) {
        let (k, c) = self.corner(at);
        let d = (at - c).length();
        if d > CORNER_REACH_DEPTHS * p.dist.abs() + CORNER_REACH_MIN {
            return;
        }
        if kept {
            self.kept[k] = true;
        } else if self.nearest[k].is_none_or(|(_, _, best)| d < best) {
            self.nearest[k] = Some((manifold, *p, d));
        }
    }

    /// Put back, onto its corner, the nearest seam point of each corner that has no kept
    /// point: the tool point becomes the corner, the mesh point its projection on the plane
    /// of the old mesh point along the manifold's normal.
    fn restore<M>(self, pos12: &Pose, mesh_first: bool, manifolds: &mut [ContactManifold<M, C>]) {
        for k in 0..8 {
            let Some((i, mut p, _)) = self.nearest[k].filter(|_| !self.kept[k]) else {
                continue;
            };
            let Some(m) = manifolds.get_mut(i) else {
                continue;
            };
            let at = if mesh_first { p.local_p2 } else { p.local_p1 };
            let (_, c) = self.corner(at);
            let n = m.local_n1;
            if mesh_first {
                let tool = *pos12 * c;
                p.dist = (tool - p.local_p1).dot(n);
                p.local_p1 = tool - n * p.dist;
                p.local_p2 = c;
            } else {
                p.dist = (*pos12 * p.local_p2 - c).dot(n);
                p.local_p1 = c;
                p.local_p2 = pos12.inverse() * (c + n * p.dist);
            }
            m.points.push(p);
        }
    }
}

/// How near a tool corner a contact point counts as the corner, m: far above the rounding
/// of parry's clipping (about 1e-15 m), far below any tool.
const CORNER_TOLERANCE: f64 = 1e-6;

/// Whether `at` (the tool's own frame) is a corner of the tool's clipped face: a box's
/// corner, or a point of a cylinder's rim (parry clips a cylinder's cap as a square whose
/// corners lie on the rim, turned towards the contact).
fn at_tool_corner(tool: &dyn Shape, at: Vector) -> bool {
    let e = CORNER_TOLERANCE;
    if let Some(b) = tool.as_cuboid() {
        let h = b.half_extents;
        return at.x.abs() >= h.x - e && at.y.abs() >= h.y - e && at.z.abs() >= h.z - e;
    }
    if let Some(c) = tool.as_cylinder() {
        return at.y.abs() >= c.half_height - e && (at.x * at.x + at.z * at.z).sqrt() >= c.radius - e;
    }
    true
}

/// The seam flags of every triangle of `mesh` (see [`SEAM_EDGE`], [`FLAT_VERTEX`]).
fn seam_flags(mesh: &crate::geometry::Mesh) -> Vec<u8> {
    use crate::geometry::mesh::{dot, edge_groups, edge_uses};
    let normals: Vec<[f64; 3]> = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
    let cos = COPLANAR_RAD.cos();
    let mut flags = vec![0u8; mesh.triangles.len()];
    // A vertex is flat until one of its edges is not a seam or one of its faces leaves the
    // plane of the first face seen there.
    let mut vertex_flat = vec![true; mesh.vertices.len()];
    let mut vertex_normal: Vec<Option<[f64; 3]>> = vec![None; mesh.vertices.len()];
    let uses = edge_uses(mesh);
    for g in edge_groups(&uses) {
        let (a, b, f) = uses[g.start];
        let seam = g.len() == 2 && {
            let h = uses[g.start + 1].2;
            dot(normals[f as usize], normals[h as usize]) >= cos
        };
        if !seam {
            vertex_flat[a as usize] = false;
            vertex_flat[b as usize] = false;
            continue;
        }
        for &(_, _, face) in &uses[g] {
            let t = mesh.triangles[face as usize];
            if let Some(k) = (0..3).find(|&k| {
                let (p, q) = (t[k], t[(k + 1) % 3]);
                (p.min(q), p.max(q)) == (a, b)
            }) {
                flags[face as usize] |= SEAM_EDGE << k;
            }
        }
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for &v in tri {
            let n = *vertex_normal[v as usize].get_or_insert(normals[t]);
            if dot(n, normals[t]) < cos {
                vertex_flat[v as usize] = false;
            }
        }
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            if vertex_flat[v as usize] {
                flags[t] |= FLAT_VERTEX << k;
            }
        }
    }
    flags
}

impl QueryDispatcher for SeamFilter {
    fn intersection_test(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeIntersection, Unsupported> {
        DefaultQueryDispatcher.intersection_test(pos12, g1, g2)
    }

    fn distance(&self, pos12: &Pose, g1: &dyn Shape, g2: &dyn Shape) -> Result<ShapeDistance, Unsupported> {
        DefaultQueryDispatcher.distance(pos12, g1, g2)
    }

    fn contact(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
    ) -> Result<Option<Contact>, Unsupported> {
        DefaultQueryDispatcher.contact(pos12, g1, g2, prediction)
    }

    fn closest_points(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        max_dist: Real,
    ) -> Result<ClosestPoints, Unsupported> {
        DefaultQueryDispatcher.closest_points(pos12, g1, g2, max_dist)
    }

    fn cast_shapes(
        &self,
        pos12: &Pose,
        local_vel12: Vector,
        g1: &dyn Shape,
        g2: &dyn Shape,
        options: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes(pos12, local_vel12, g1, g2, options)
    }

    fn cast_shapes_nonlinear(
        &self,
        motion1: &NonlinearRigidMotion,
        g1: &dyn Shape,
        motion2: &NonlinearRigidMotion,
        g2: &dyn Shape,
        start_time: Real,
        end_time: Real,
        stop_at_penetration: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes_nonlinear(
            motion1,
            g1,
            motion2,
            g2,
            start_time,
            end_time,
            stop_at_penetration,
        )
    }
}

impl<M, C> PersistentQueryDispatcher<M, C> for SeamFilter
where
    M: Default + Clone + Send + Sync,
    C: Default + Copy + Send + Sync,
{
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<ContactManifold<M, C>>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        let prediction = match self.prediction {
            Some(p) if g1.as_trimesh().is_some() || g2.as_trimesh().is_some() => prediction.min(p),
            _ => prediction,
        };
        DefaultQueryDispatcher.contact_manifolds(pos12, g1, g2, prediction, manifolds, workspace)?;
        // A mesh this filter was built for, against a box or cylinder tool (a ball's one
        // point per triangle always stays, and it has no flat face to sink).
        let (mesh, tool, mesh_first) = match (g1.as_trimesh(), g2.as_trimesh()) {
            (Some(m), None) => (m, g2, true),
            (None, Some(m)) => (m, g1, false),
            _ => return Ok(()),
        };
        if tool.as_cuboid().is_none() && tool.as_cylinder().is_none() {
            return Ok(());
        }
        if let Some(found) = self.of(mesh) {
            Self::filter(pos12, (tool, mesh_first), &found.flags, manifolds);
            super::rim::drop_walls_below_rims(pos12, mesh, &found.rims, tool, mesh_first, manifolds);
        }
        Ok(())
    }

    fn contact_manifold_convex_convex(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        normal_constraints1: Option<&dyn NormalConstraints>,
        normal_constraints2: Option<&dyn NormalConstraints>,
        prediction: Real,
        manifold: &mut ContactManifold<M, C>,
    ) -> Result<(), Unsupported> {
        DefaultQueryDispatcher.contact_manifold_convex_convex(
            pos12,
            g1,
            g2,
            normal_constraints1,
            normal_constraints2,
            prediction,
            manifold,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d_f64::glamx::{DPose3, DVec3};
    use rapier3d_f64::parry::shape::{Ball, Cuboid, TriMeshFlags};

    /// A flat `n × n` grid of `pitch` squares in z = 0 (normals +z), each split along a
    /// diagonal, centred on the origin.
    fn grid(n: usize, pitch: f64) -> TriMesh {
        let h = 0.5 * n as f64 * pitch;
        let mut vertices = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                vertices.push(DVec3::new(i as f64 * pitch - h, j as f64 * pitch - h, 0.0));
            }
        }
        let at = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        TriMesh::with_flags(vertices, triangles, TriMeshFlags::FIX_INTERNAL_EDGES).expect("a grid")
    }

    /// Every contact point of a tool resting `depth` into the grid, the tool at `(x, y)`
    /// (a box or ball centre above z = 0), in the tool's frame.
    fn points(d: &dyn PersistentQueryDispatcher<(), ()>, mesh: &TriMesh, tool: &dyn Shape, at: DVec3) -> Vec<DVec3> {
        let pos12 = DPose3::from_translation(at);
        let mut manifolds = Vec::new();
        let mut workspace = None;
        d.contact_manifolds(&pos12, mesh, tool, 0.02, &mut manifolds, &mut workspace)
            .expect("supported");
        manifolds
            .iter()
            .flat_map(|m| m.points.iter().map(|p| p.local_p2))
            .collect()
    }

    fn filter_for(mesh: &TriMesh) -> SeamFilter {
        let mut f = SeamFilter::default();
        f.add(mesh);
        f
    }

    #[test]
    fn seams_of_a_grid_are_its_inner_edges_and_vertices() {
        let mesh = grid(2, 0.01);
        let flags = filter_for(&mesh).meshes[0].flags.clone();
        // The centre vertex is the one flat vertex; the rim's edges are no seams.
        for (t, tri) in mesh.indices().iter().enumerate() {
            for k in 0..3 {
                let centre = mesh.vertices()[tri[k] as usize].length() < 1e-12;
                assert_eq!(flags[t] & (FLAT_VERTEX << k) != 0, centre, "triangle {t} corner {k}");
                let (a, b) = (
                    mesh.vertices()[tri[k] as usize],
                    mesh.vertices()[tri[(k + 1) % 3] as usize],
                );
                let on_rim = |c: fn(DVec3) -> f64| c(a).abs() > 0.009 && c(b).abs() > 0.009 && c(a) == c(b);
                let rim = on_rim(|v| v.x) || on_rim(|v| v.y);
                assert_eq!(flags[t] & (SEAM_EDGE << k) != 0, !rim, "triangle {t} edge {k}");
            }
        }
    }

    #[test]
    fn a_crease_is_no_seam() {
        // Two triangles folded by 1 degree along their shared edge.
        let z = 0.01 * 1f64.to_radians().tan();
        let v = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.01, 0.0, 0.0),
            DVec3::new(0.0, 0.01, 0.0),
            DVec3::new(0.01, 0.01, z),
        ];
        let mesh = TriMesh::new(v, vec![[0, 1, 2], [1, 3, 2]]).expect("two triangles");
        assert_eq!(filter_for(&mesh).meshes[0].flags, vec![0, 0]);
    }

    /// The eraser on a 5 mm grid: parry's manifolds hold the seams' points, the filter's
    /// only the box's four bottom corners, as on a box; so does a box whose corners overhang
    /// a seam by 3 µm (its sliver triangles' manifolds are discarded) or lie on one.
    #[test]
    fn a_box_on_a_tessellated_face_touches_it_at_its_corners_only() {
        let mesh = grid(60, 0.005);
        let filter = filter_for(&mesh);
        let eraser = Cuboid::new(DVec3::new(0.06, 0.025, 0.015));
        for (x, y) in [
            (0.0012, 0.0017),
            (0.003, 0.0013),
            (0.000003, 0.0017),
            (0.0, 0.0),
            (0.00249, 0.0),
        ] {
            let at = DVec3::new(x, y, 0.015 - 0.0005);
            let raw = points(&DefaultQueryDispatcher, &mesh, &eraser, at);
            assert!(raw.len() > 100, "{} points", raw.len());
            let kept = points(&filter, &mesh, &eraser, at);
            let corner = |p: &DVec3| (p.x.abs() - 0.06).abs() <= 1e-6 && (p.y.abs() - 0.025).abs() <= 1e-6 && p.z < 0.0;
            assert!(kept.iter().all(corner), "({x}, {y}): {kept:?}");
            for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                assert!(
                    kept.iter().any(|p| p.x * sx > 0.0 && p.y * sy > 0.0),
                    "({x}, {y}): corner ({sx}, {sy}) missing from {kept:?}"
                );
            }
        }
    }

    #[test]
    fn a_ball_keeps_its_points() {
        let mesh = grid(10, 0.005);
        let ball = Ball::new(0.01);
        // On a vertex and on a seam.
        for (x, y) in [(0.0, 0.0), (0.0025, 0.0)] {
            let at = DVec3::new(x, y, 0.0099);
            let raw = points(&DefaultQueryDispatcher, &mesh, &ball, at);
            assert!(!raw.is_empty());
            assert_eq!(points(&filter_for(&mesh), &mesh, &ball, at), raw);
        }
    }
}
