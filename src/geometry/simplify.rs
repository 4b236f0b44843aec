//! The collision mesh's curved regions simplified to a stated chordal tolerance (issue 16,
//! "Performance": a 100 k-triangle curved part's physics step).
//!
//! After [`super::collision_mesh`] has merged the flat faces, a curved face still has every
//! facet of the CAD export, and parry computes one contact manifold per facet under the tool
//! (about 2,500 under the bench's 120 × 50 mm eraser on a 100 k-triangle dome). Here the
//! curved regions are simplified by meshoptimizer's edge collapse (the `meshopt` crate), which
//! only ever collapses a vertex onto a neighbour: the result's vertices are a subset of the
//! loaded ones, bit for bit, and its triangles are fans re-pointed at them.
//!
//! - **Locked, never moved or removed**: every vertex of a flat region's triangles (so a flat
//!   face's outline stays where [`super::collision_mesh`] left it), every vertex of a feature
//!   edge at the workpiece's `edges sharp` angle (so machined edges stay exactly where they
//!   are), every vertex of a non-manifold edge, and the open border of an open mesh
//!   (`LockBorder`).
//! - **The bound is ours, not meshopt's.** meshoptimizer's error is the square root of a
//!   quadric: an area-weighted *mean* of squared distances to the collapsed triangles'
//!   planes, evaluated in f32 in the mesh's unit cube, so it is neither a maximum nor exact at
//!   micrometres on a 0.4 m part (about 1e-7 of the cube's squared size is rounding). So the
//!   result is *measured*: the two-sided distance between it and the loaded surface, sampled
//!   (every loaded vertex and triangle centre to the result, and a grid of points on every
//!   non-flat result triangle to the loaded surface), must be within the tolerance, and the
//!   result must be closed exactly where the input was (each directed edge once, its reverse
//!   present, the same open border). If not, meshopt is asked again with half the target
//!   error, up to [`ATTEMPTS`] times; then the curved regions stay as loaded. meshopt works
//!   on `CHUNK`-sized (50 mm) cubes of the part, twice, to keep its f32 rounding below the bound.
//! - Deterministic: meshoptimizer is single-threaded and takes the same f32 positions from
//!   the same f64 ones, and the retries follow the same path: the same mesh and tolerance give
//!   the same collision mesh, bit for bit.

use super::collision::{collision_mesh, Merged};
use super::mesh::{dot, edge_groups, edge_uses, Mesh};
use rapier3d_f64::glamx::DVec3;
use rapier3d_f64::parry::query::PointQuery;
use rapier3d_f64::parry::shape::TriMesh;

/// The collision mesh's default chordal tolerance, m: how far its simplified curved faces may
/// lie from the loaded surface. Measured (docs/meshes.md §6, docs/performance.md): the wipe's
/// force RMS error on the 100 k bench dome is 0.332 N on its facets as loaded and 0.320,
/// 0.188 and 0.245 N at 2, 10 and 50 µm (fewer seams), and `programs/grind_casting.tact` runs
/// identically at all four, so the force does not pick it; 10 µm is a grinding tolerance,
/// which the felt turns into at most k δ = 0.2 N of static error on the bench's 20 kN/m
/// eraser, and it brings the dome's step from 430× to 20× the box's (50 µm: 4×).
pub const DEFAULT_COLLISION_TOLERANCE: f64 = 10e-6;

/// The largest `collision tolerance` a workpiece may state, m (E104): beyond it a chordal
/// deviation is a contact depth's size (about 0.5 mm), not a modelling error.
pub const MAX_COLLISION_TOLERANCE: f64 = 0.2e-3;

/// Asks of meshopt, each with half the previous target error, before the curved regions are
/// kept as loaded.
pub const ATTEMPTS: usize = 5;

/// The most sample points laid on one result triangle per side (a grid of `n (n + 1) / 2`).
const GRID: usize = 8;

/// A collision mesh: the flat faces merged ([`Merged`]), the curved ones simplified.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Collision {
    pub mesh: Mesh,
    pub merged_regions: usize,
    pub kept_regions: usize,
    /// Triangles after merging the flat faces, before simplifying the curved ones.
    pub merged_triangles: usize,
    /// The sampled two-sided distance between the result and the loaded surface, m (0 when
    /// nothing was simplified).
    pub deviation: f64,
    /// meshopt's asks until one held (0: the curved regions are as loaded).
    pub attempts: usize,
}

/// The collision mesh of `mesh` (metres, welded and wound outward, as in a plan): flat faces
/// merged, then curved regions simplified to within `tolerance` (m; 0 keeps them as loaded),
/// feature edges at `sharp_deg` degrees locked.
pub fn collision_within(mesh: &Mesh, sharp_deg: f64, tolerance: f64) -> Collision {
    let merged = collision_mesh(mesh);
    let base = Collision {
        merged_triangles: merged.mesh.triangles.len(),
        merged_regions: merged.merged_regions,
        kept_regions: merged.kept_regions,
        mesh: Mesh::default(),
        deviation: 0.0,
        attempts: 0,
    };
    if tolerance <= 0.0 || merged.mesh.triangles.len() < 4 {
        return Collision {
            mesh: merged.mesh,
            ..base
        };
    }
    let locked = locked_vertices(&merged, sharp_deg);
    if locked.iter().all(|&l| l) {
        return Collision {
            mesh: merged.mesh,
            ..base
        };
    }
    let loaded = parry_mesh(mesh);
    let open = open_edges(&merged.mesh);
    let positions: Vec<[f32; 3]> = merged.mesh.vertices.iter().map(|v| v.map(|x| x as f32)).collect();
    let Ok(adapter) = meshopt::VertexDataAdapter::new(meshopt::typed_to_bytes(&positions), 12, 0) else {
        return Collision {
            mesh: merged.mesh,
            ..base
        };
    };
    // Two passes of meshopt's error each at most half the tolerance.
    let mut target = 0.5 * tolerance;
    for attempt in 1..=ATTEMPTS {
        let triangles = chunked(&merged, &adapter, &locked, target);
        target *= 0.5;
        if triangles.len() >= merged.mesh.triangles.len() {
            break;
        }
        let (candidate, id) = super::mesh::compact(&merged.mesh, &triangles);
        // Closed exactly where the input was: the same open border (its vertices are
        // locked, so it keeps its numbers through `compact`), nothing else open.
        let mut border: Vec<(u32, u32)> = open.iter().map(|&(a, b)| (id[a as usize], id[b as usize])).collect();
        border.sort_unstable();
        if !manifold(&candidate) || open_edges(&candidate) != border {
            continue;
        }
        let flat = flat_of(&merged, &triangles);
        let deviation = two_sided_distance(mesh, &loaded, &candidate, &flat, tolerance);
        if deviation <= tolerance {
            return Collision {
                mesh: candidate,
                deviation,
                attempts: attempt,
                ..base
            };
        }
    }
    Collision {
        mesh: merged.mesh,
        ..base
    }
}

/// The side of the cubes meshopt simplifies one at a time, m. meshoptimizer rescales what it
/// is given to a unit cube and evaluates its quadrics in f32, whose rounding there is about
/// 1e-9 of the cube's squared size: on a whole 0.4 m part that is 13 µm, as large as the
/// tolerance (the 100 k dome at 10 µm was not simplified at all). On 50 mm cubes it is about
/// 1.6 µm.
const CHUNK: f64 = 0.05;

/// The curved triangles simplified cube by cube (meshopt's `Sparse`: the cube's triangles
/// alone, their border locked), twice, the second grid shifted by half a cube so that the
/// first grid's locked borders are simplified too; each pass to within `target` (m) by
/// meshopt's measure. Flat triangles are kept as they are, in place.
fn chunked(merged: &Merged, adapter: &meshopt::VertexDataAdapter<'_>, locked: &[bool], target: f64) -> Vec<[u32; 3]> {
    let m = &merged.mesh;
    let mut triangles = m.triangles.clone();
    let mut flat = merged.flat.clone();
    let options = meshopt::SimplifyOptions::LockBorder
        | meshopt::SimplifyOptions::ErrorAbsolute
        | meshopt::SimplifyOptions::Sparse;
    for shift in [0.0, 0.5] {
        let mut cubes: std::collections::BTreeMap<[i64; 3], Vec<u32>> = std::collections::BTreeMap::new();
        let mut out = Vec::with_capacity(triangles.len());
        for (t, &f) in triangles.iter().zip(&flat) {
            if f {
                out.push(*t);
                continue;
            }
            let c = t.iter().fold([0.0; 3], |acc, &v| {
                let p = m.vertices[v as usize];
                [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]]
            });
            let key = c.map(|x| (x / 3.0 / CHUNK + shift).floor() as i64);
            cubes.entry(key).or_default().extend_from_slice(t);
        }
        let kept = out.len();
        for indices in cubes.values() {
            let r = meshopt::simplify_with_locks(indices, adapter, locked, 0, target as f32, options, None);
            out.extend(r.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
        }
        flat = (0..out.len()).map(|i| i < kept).collect();
        triangles = out;
    }
    triangles
}

/// The vertices meshopt may not touch: see the module's text.
fn locked_vertices(merged: &Merged, sharp_deg: f64) -> Vec<bool> {
    let m = &merged.mesh;
    let mut locked = vec![false; m.vertices.len()];
    for (t, &flat) in m.triangles.iter().zip(&merged.flat) {
        if flat {
            for &v in t {
                locked[v as usize] = true;
            }
        }
    }
    let cos_sharp = sharp_deg.to_radians().cos();
    let uses = edge_uses(m);
    for g in edge_groups(&uses) {
        let (a, b, f) = uses[g.start];
        let sharp = g.len() != 2 || {
            let h = uses[g.start + 1].2;
            dot(m.normal(f as usize), m.normal(h as usize)) < cos_sharp
        };
        if sharp {
            locked[a as usize] = true;
            locked[b as usize] = true;
        }
    }
    locked
}

/// Whether each result triangle lies in a flat region: all its corners are a flat region's.
fn flat_of(merged: &Merged, triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut on_flat = vec![false; merged.mesh.vertices.len()];
    for (t, &flat) in merged.mesh.triangles.iter().zip(&merged.flat) {
        if flat {
            for &v in t {
                on_flat[v as usize] = true;
            }
        }
    }
    triangles
        .iter()
        .map(|t| t.iter().all(|&v| on_flat[v as usize]))
        .collect()
}

/// Every face's edges as it runs them, a → b, sorted.
fn directed_edges(m: &Mesh) -> Vec<(u32, u32)> {
    let mut directed: Vec<(u32, u32)> = m
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .collect();
    directed.sort_unstable();
    directed
}

/// The directed edges run by one face only (an open mesh's border), sorted.
fn open_edges(m: &Mesh) -> Vec<(u32, u32)> {
    let directed = directed_edges(m);
    directed
        .iter()
        .filter(|&&(a, b)| directed.binary_search(&(b, a)).is_err())
        .copied()
        .collect()
}

/// Each directed edge at most once (manifold and consistently wound), no degenerate triangle.
fn manifold(m: &Mesh) -> bool {
    directed_edges(m).windows(2).all(|w| w[0] != w[1])
        && m.triangles.iter().all(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
}

/// `m` as parry's triangle mesh, for distance queries (its BVH); `None` if parry refuses it.
fn parry_mesh(m: &Mesh) -> Option<TriMesh> {
    let vertices: Vec<DVec3> = m.vertices.iter().map(|v| DVec3::new(v[0], v[1], v[2])).collect();
    TriMesh::new(vertices, m.triangles.clone()).ok()
}

/// The sampled two-sided distance between the loaded surface and `result`, m; stops early
/// (returns more than `limit`) once a sample is farther than `limit`.
fn two_sided_distance(loaded_mesh: &Mesh, loaded: &Option<TriMesh>, result: &Mesh, flat: &[bool], limit: f64) -> f64 {
    let (Some(loaded), Some(simplified)) = (loaded.as_ref(), parry_mesh(result)) else {
        return f64::INFINITY;
    };
    let p = |v: [f64; 3]| DVec3::new(v[0], v[1], v[2]);
    let mut worst: f64 = 0.0;
    // The loaded surface to the result: its vertices and its triangles' centres.
    let centres = (0..loaded_mesh.triangles.len()).map(|t| {
        let [a, b, c] = loaded_mesh.corners(t);
        [0, 1, 2].map(|i| (a[i] + b[i] + c[i]) / 3.0)
    });
    for q in loaded_mesh.vertices.iter().copied().chain(centres) {
        worst = worst.max(simplified.distance_to_local_point(p(q), false));
        if worst > limit {
            return worst;
        }
    }
    // The result to the loaded surface: a grid on each non-flat triangle (a flat one lies in
    // its region's plane, within `PLANAR_DISTANCE`).
    for (t, _) in result.triangles.iter().enumerate().filter(|(t, _)| !flat[*t]) {
        let [a, b, c] = result.corners(t);
        let longest = [(a, b), (b, c), (c, a)]
            .iter()
            .map(|(u, v)| super::mesh::dist2(*u, *v).sqrt())
            .fold(0.0, f64::max);
        // About one sample per millimetre, at most GRID per side.
        let n = ((longest / 1e-3).ceil() as usize).clamp(1, GRID);
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let w = 1.0 - u - v;
                let q = [0, 1, 2].map(|k| w * a[k] + u * b[k] + v * c[k]);
                worst = worst.max(loaded.distance_to_local_point(p(q), false));
                if worst > limit {
                    return worst;
                }
            }
        }
    }
    worst
}
