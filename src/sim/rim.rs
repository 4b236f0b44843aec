//! A tool face sunk into a part near its rim is not hooked by the wall below the rim.
//!
//! rapier's contacts are soft (the felt's local compliance, `SimConfig::contact_hz`): a tool
//! pressing 15 N sinks its face about 0.3–0.6 mm into the part. Near a sharp convex edge (a
//! pocket's rim) the face then reaches past the edge, and the wall below the rim lies within
//! that sunk band of the tool's side. parry makes one manifold per triangle, and a wall
//! triangle alone is a thin plate whose own normal is sideways: the wall then pushes the
//! tool sideways, as if the rim were a hook 0.5 mm high. The solid behind the two faces would
//! push the sunk face back out along the face's normal, as the top face's own manifold already
//! does (its outline along the rim is clipped into it). Measured on the housing's pocket
//! (tester round 2, finding 3): a 15 mm disc rastering at 15 N beside the pocket caught the
//! rim of the pocket's corner fillet with its side 0.3 mm above its face, the wall's contacts
//! pushing 4 → 45 N sideways while the disc stood still and its reference ran on, and the run
//! stopped at 357 N.
//!
//! So a manifold is dropped when all of this holds, which is that geometry and nothing else:
//! - the tool is a box or a cylinder, and every tool point of the manifold lies within
//!   [`SINK_BAND`] of one of its flat faces' planes (on the face, or on the tool's side just
//!   above it);
//! - the manifold's normal is more than 45° from that face's normal (a wall, not a face the
//!   tool rests on: a tilted face under a tilted tool keeps its contact);
//! - a corner of the manifold's triangle lies on sharp convex edges (creases of 30° or more)
//!   with a face that faces the tool's face within 30°, and every mesh point of the manifold
//!   lies within [`SINK_BAND`] of one of those edges.
//!
//! The dropped wall carries nothing the rim does not: the face beyond the edge is clipped
//! against the tool face along the edge, and pushes the tool along the face's normal there.

use rapier3d_f64::parry::math::{Pose, Vector};
use rapier3d_f64::parry::query::ContactManifold;
use rapier3d_f64::parry::shape::{Shape, TriMesh};

/// How deep a tool face may sink into a part before the wall below a rim counts as a wall, m:
/// above the softness's sink at the always-on force limit (about 1.4 mm for 25 N on one of four
/// points: 18 kN/m a point, read off the housing raster), below any step a tool should climb.
/// Capped at a third of the tool's thickness across the face.
pub const SINK_BAND: f64 = 2e-3;

/// A wall's normal is more than this far from the tool face's normal (cosine of 45°).
const WALL_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The face beyond a rim faces the tool's face within this (cosine of 30°), and a rim is a
/// crease of at least 30° (the same cosine).
const FACING_COS: f64 = 0.866_025_403_784_438_6;

/// The sharp convex edges of a mesh (the mesh's frame): each edge's two corners and the
/// outward normals of its two faces, and for every vertex the edges that meet there.
#[derive(Clone, Debug, Default)]
pub struct Rims {
    edges: Vec<([u32; 2], [Vector; 2])>,
    /// `(vertex, edge)`, sorted.
    at_vertex: Vec<(u32, u32)>,
}

impl Rims {
    /// Every sharp convex edge of `shape` (parry's own vertices and triangles of the mesh the
    /// contacts name).
    pub fn of(shape: &crate::geometry::Mesh) -> Rims {
        use crate::geometry::mesh::{dot, edge_groups, edge_uses, sub};
        let normals: Vec<[f64; 3]> = (0..shape.triangles.len()).map(|t| shape.normal(t)).collect();
        let uses = edge_uses(shape);
        let mut rims = Rims::default();
        for g in edge_groups(&uses) {
            // Only an edge between exactly two faces is a rim: an open or non-manifold edge
            // has no solid behind it to argue from.
            if g.len() != 2 {
                continue;
            }
            let (a, b, t) = uses[g.start];
            let u = uses[g.start + 1].2;
            let (nt, nu) = (normals[t as usize], normals[u as usize]);
            if dot(nt, nu) > FACING_COS {
                continue;
            }
            let third = |f: u32| {
                let tri = shape.triangles[f as usize];
                tri.into_iter()
                    .find(|&v| v != a && v != b)
                    .map(|v| shape.vertices[v as usize])
            };
            let (Some(pu), Some(pt)) = (third(u), third(t)) else {
                continue;
            };
            let at = shape.vertices[a as usize];
            // Convex: each face's far corner lies behind the other face's plane.
            if dot(nt, sub(pu, at)) >= 0.0 || dot(nu, sub(pt, at)) >= 0.0 {
                continue;
            }
            let edge = rims.edges.len() as u32;
            let v = |n: [f64; 3]| Vector::new(n[0], n[1], n[2]);
            rims.edges.push(([a, b], [v(nt), v(nu)]));
            rims.at_vertex.extend([(a, edge), (b, edge)]);
        }
        rims.at_vertex.sort_unstable();
        rims
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// The rims that meet a corner of the triangle with corners `corners`.
    fn near(&self, corners: [u32; 3]) -> impl Iterator<Item = &([u32; 2], [Vector; 2])> + '_ {
        corners.into_iter().flat_map(move |v| {
            let first = self.at_vertex.partition_point(|&(w, _)| w < v);
            self.at_vertex[first..]
                .iter()
                .take_while(move |&&(w, _)| w == v)
                .map(|&(_, e)| &self.edges[e as usize])
        })
    }
}

/// A flat face of a tool (its own frame): outward normal, how far it lies from the centre,
/// and the tool's thickness across it.
type FlatFace = (Vector, f64, f64);

/// The flat faces of a box (six) or cylinder (two) tool; none for any other shape. A fixed
/// array: this runs for every tool–mesh pair at every step.
fn flat_faces(tool: &dyn Shape) -> ([FlatFace; 6], usize) {
    let mut faces = [(Vector::ZERO, 0.0, 0.0); 6];
    if let Some(b) = tool.as_cuboid() {
        let h = b.half_extents;
        for (k, (n, e)) in [(Vector::X, h.x), (Vector::Y, h.y), (Vector::Z, h.z)]
            .into_iter()
            .enumerate()
        {
            faces[2 * k] = (n, e, 2.0 * e);
            faces[2 * k + 1] = (-n, e, 2.0 * e);
        }
        return (faces, 6);
    }
    let Some(c) = tool.as_cylinder() else {
        return (faces, 0);
    };
    faces[0] = (Vector::Y, c.half_height, 2.0 * c.half_height);
    faces[1] = (-Vector::Y, c.half_height, 2.0 * c.half_height);
    (faces, 2)
}

/// Distance from `p` to the segment `a`–`b`.
fn to_segment(p: Vector, a: Vector, b: Vector) -> f64 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).length()
}

/// Empty the manifolds of `mesh` against `tool` that are a wall below a rim the tool's face
/// has sunk past (see the module's comment). `rims` is [`Rims::of`] this mesh; `mesh_first`:
/// the mesh is the pair's shape 1 (`pos12` takes shape 2's frame into shape 1's).
pub fn drop_walls_below_rims<M, C>(
    pos12: &Pose,
    mesh: &TriMesh,
    rims: &Rims,
    tool: &dyn Shape,
    mesh_first: bool,
    manifolds: &mut [ContactManifold<M, C>],
) {
    let (faces, count) = flat_faces(tool);
    let faces = &faces[..count];
    if faces.is_empty() || rims.is_empty() {
        return;
    }
    // The mesh's frame into the tool's.
    let mesh_to_tool = if mesh_first { pos12.inverse() } else { *pos12 };
    let vertices = mesh.vertices();
    for m in manifolds.iter_mut() {
        if m.points.is_empty() {
            continue;
        }
        let out_of_tool = if mesh_first { m.local_n2 } else { m.local_n1 };
        let triangle = if mesh_first { m.subshape1 } else { m.subshape2 };
        let Some(&corners) = mesh.indices().get(triangle as usize) else {
            continue;
        };
        // Any flat face of the tool for which it is that geometry (a box's points on its
        // bottom's edge lie within the band of its side too: each face is asked).
        let below_a_rim = faces.iter().any(|&(n, offset, thickness)| {
            let band = SINK_BAND.min(thickness / 3.0);
            let sunk = out_of_tool.dot(n) < WALL_COS
                && m.points.iter().all(|p| {
                    let at = if mesh_first { p.local_p2 } else { p.local_p1 };
                    (-1e-9..=band).contains(&(offset - at.dot(n)))
                });
            // Each mesh point at a rim the tool rests on; not necessarily the same one (a
            // sliver of the top between the part's outer edge and the pocket's fillet has
            // its corners on both). The manifold has points, so some such rim exists.
            let rests_on =
                |faces: &[Vector; 2]| faces.iter().any(|&f| (mesh_to_tool.rotation * f).dot(-n) >= FACING_COS);
            sunk && m.points.iter().all(|p| {
                let at = if mesh_first { p.local_p1 } else { p.local_p2 };
                rims.near(corners).any(|([a, b], faces)| {
                    rests_on(faces) && to_segment(at, vertices[*a as usize], vertices[*b as usize]) <= band
                })
            })
        });
        if below_a_rim {
            m.points.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d_f64::parry::shape::{Cuboid, TriMeshFlags};

    fn mesh(vertices: Vec<Vector>, triangles: Vec<[u32; 3]>) -> TriMesh {
        TriMesh::with_flags(vertices, triangles, TriMeshFlags::MERGE_DUPLICATE_VERTICES).expect("a mesh")
    }

    fn rims_of(mesh: &TriMesh) -> Rims {
        Rims::of(&crate::geometry::Mesh {
            vertices: mesh.vertices().iter().map(|v| [v.x, v.y, v.z]).collect(),
            triangles: mesh.indices().to_vec(),
        })
    }

    /// A cube's twelve edges are rims; its faces' diagonals (coplanar) are not.
    #[test]
    fn a_cubes_rims_are_its_twelve_edges() {
        let (v, t) = Cuboid::new(Vector::new(0.1, 0.2, 0.3)).to_trimesh();
        let rims = rims_of(&mesh(v, t));
        assert_eq!(rims.edges.len(), 12);
        assert_eq!(rims.at_vertex.len(), 24);
    }

    /// A step (a lower floor, a wall, an upper floor): the wall's top is a convex rim, its foot
    /// a concave edge, which no tool face can sink past.
    #[test]
    fn a_step_has_one_rim_at_the_top_of_its_wall() {
        // Profile in x–z, extruded along y from 0 to 1: floor z = 0 for x < 0, wall at x = 0,
        // top z = 1 for x > 0; closed by a bottom and the two ends.
        let p = |x: f64, y: f64, z: f64| Vector::new(x, y, z);
        let v = vec![
            p(-1.0, 0.0, 0.0),  // 0
            p(0.0, 0.0, 0.0),   // 1
            p(0.0, 0.0, 1.0),   // 2
            p(1.0, 0.0, 1.0),   // 3
            p(1.0, 0.0, -1.0),  // 4
            p(-1.0, 0.0, -1.0), // 5
        ];
        let n = v.len() as u32;
        let mut vertices = v.clone();
        vertices.extend(v.iter().map(|q| *q + Vector::Y));
        let mut triangles = Vec::new();
        // Side walls of the profile's outline 0-1-2-3-4-5, outward.
        for k in 0..n {
            let (a, b) = (k, (k + 1) % n);
            triangles.push([a, a + n, b + n]);
            triangles.push([a, b + n, b]);
        }
        // The two ends (the profile fanned from corner 5 and from 1, which stay inside it).
        for [a, b, c] in [[5, 0, 1], [5, 1, 4], [1, 2, 3], [1, 3, 4]] {
            triangles.push([a, c, b]);
            triangles.push([a + n, b + n, c + n]);
        }
        // Outward: flip every triangle if the enclosed volume came out negative.
        let volume: f64 = triangles
            .iter()
            .map(|t| vertices[t[0] as usize].dot(vertices[t[1] as usize].cross(vertices[t[2] as usize])))
            .sum();
        if volume < 0.0 {
            triangles.iter_mut().for_each(|t| t.swap(1, 2));
        }
        let m = mesh(vertices, triangles);
        let rims = rims_of(&m);
        // Convex: the wall's top (2–3 side: corner 2), the top's far end (3), the bottom's two
        // corners (4, 5), the floor's far end (0): five edges along y, plus the ends' outlines
        // (the profile's convex corners 0, 2, 3, 4, 5 and the concave 1 are not along y).
        let along_y: Vec<_> = rims
            .edges
            .iter()
            .filter(|([a, b], _)| {
                (m.vertices()[*a as usize] - m.vertices()[*b as usize]).x == 0.0
                    && (m.vertices()[*a as usize] - m.vertices()[*b as usize]).z == 0.0
            })
            .map(|([a, _], _)| {
                let q = m.vertices()[*a as usize];
                (q.x, q.z)
            })
            .collect();
        assert!(along_y.contains(&(0.0, 1.0)), "the wall's top: {along_y:?}");
        assert!(
            !along_y.contains(&(0.0, 0.0)),
            "the wall's foot is concave: {along_y:?}"
        );
    }
}
