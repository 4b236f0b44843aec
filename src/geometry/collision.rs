//! The collision mesh of a part: the same solid with each flat face as few triangles as its
//! outline needs, so the simulator's contact cost follows the part's faces, not its
//! tessellation (issue 16, "Performance").
//!
//! parry computes one contact manifold per triangle whose bounding box meets the tool's
//! (loosened by the prediction distance) on every step. A finely gridded flat face puts
//! thousands of triangles under a 120 × 50 mm eraser although the contact is one plane: the
//! 100 k-triangle bench slab cost 676× the box's step. Here:
//!
//! 1. **Planar regions.** Triangles are grouped, in index order, into edge-connected regions
//!    whose normals lie within [`PLANAR_RAD`] of the region's first triangle's and whose
//!    corners lie within [`PLANAR_DISTANCE`] of its plane (measured against that one
//!    triangle, so a gently curved surface cannot creep into a "flat" region facet by facet).
//!    Only manifold edges, wound consistently, connect a region.
//! 2. **Which vertices can go.** A vertex inside a region (every edge at it inside one
//!    region) goes. A vertex on the outline where exactly two crease edges meet (edges
//!    between regions, or the mesh's open boundary) can go where the outline is straight:
//!    each run of such vertices between kept ones is simplified once, globally, by
//!    Douglas–Peucker with [`PLANAR_DISTANCE`], so both regions beside it drop the same
//!    vertices and no T-junction or crack can open between them. Any vertex of a triangle
//!    that is kept as it was stays, so does every vertex of a non-manifold edge.
//! 3. **Re-triangulation.** Each region's outline loops (the outer one and its holes, with
//!    the kept vertices) are laid into the region's plane and triangulated by spade's
//!    constrained Delaunay triangulation (exact predicates); the faces inside the outline are
//!    found by the parity of the outline edges crossed from outside, so holes stay holes.
//!    The result must have the count a polygon with holes has (n + 2h − 2) and the outline's
//!    area, else the region keeps its triangles.
//!
//! A region keeps its own triangles (and its vertices stay, for its neighbours) when it is
//! one triangle, when re-triangulating would not save a triangle (a cylinder's facet, two
//! triangles), when its outline touches itself at a vertex, or when spade's result fails
//! the checks above: curved faces are left exactly as loaded, so the seam filter
//! (`sim::seams`) sees their creases as before. Sharp and boundary edges keep every vertex
//! that is not within [`PLANAR_DISTANCE`] of a straight line through its kept neighbours:
//! machined edges move by at most that. Everything runs in index order: the same mesh gives
//! the same collision mesh.
//!
//! Why spade and not ear clipping by hand: a face with holes (a pocket's floor, a bolt
//! circle) needs bridging or a constrained triangulation, and degenerate outlines (collinear
//! kept vertices, slivers) are where a hand-written one goes wrong; spade (already in the
//! dependency tree through parry) does it with exact orientation tests, and its Delaunay
//! triangles are well shaped (no long slivers across a face).

use super::mesh::{cross, dot, edge_groups, edge_uses, norm, normalize, sub, Mesh};

/// Two triangles lie in one flat region when their normals differ by less than this, rad.
/// CAD exports round a flat face's normals far less (f32 coordinates: about 1e-5 rad on
/// 0.5 mm triangles), and facets of a curved face differ by far more (a 0.01 mm chordal
/// tolerance on a 50 mm radius with 2 mm facets: 0.04 rad). The seam filter uses the same
/// angle for the seams it drops (`sim::seams`).
pub const PLANAR_RAD: f64 = 1e-4;

/// How far a flat region's corners may lie off its plane, and an outline's dropped vertices
/// off the straight edge that replaces them, m (the collision mesh is built in metres): far
/// below a contact's depth (about 0.5 mm) and a machining tolerance (10 µm), far above f32
/// rounding of a CAD export (about 0.03 µm on a 0.5 m part).
pub const PLANAR_DISTANCE: f64 = 1e-6;

/// A region is re-triangulated or kept as loaded.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Fate {
    Merge,
    Keep,
}

/// What the collision mesh did, for the benchmark's line and the tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Merged {
    pub mesh: Mesh,
    /// Per triangle of `mesh`: whether it re-triangulates a flat region (its corners are the
    /// region's outline, which `simplify` locks).
    pub flat: Vec<bool>,
    /// Flat regions re-triangulated, and regions kept as they were.
    pub merged_regions: usize,
    pub kept_regions: usize,
}

/// The collision mesh of `mesh` (metres, welded and wound outward, as in a plan): see the
/// module's text.
pub fn collision_mesh(mesh: &Mesh) -> Merged {
    let topo = Topology::new(mesh);
    let regions = topo.regions(mesh);
    let continued = topo.continued_smoothly(mesh, &regions);
    let mut fate: Vec<Fate> = regions
        .iter()
        .zip(&continued)
        .map(|(r, &smooth)| {
            if r.len() > 1 && !smooth {
                Fate::Merge
            } else {
                Fate::Keep
            }
        })
        .collect();
    // Keeping a region fixes its vertices, which can make a neighbour's re-triangulation
    // pointless or change its outline: repeat until no region changes its mind. Each pass
    // only turns regions to `Keep`, so this ends.
    loop {
        let keep = topo.kept_vertices(mesh, &regions, &fate);
        let mut changed = false;
        let mut out = Vec::new();
        let mut flat = Vec::new();
        for (r, region) in regions.iter().enumerate() {
            if fate[r] == Fate::Keep {
                out.extend(region.iter().map(|&t| mesh.triangles[t as usize]));
                flat.resize(out.len(), false);
                continue;
            }
            match topo.outline(mesh, region, &keep).and_then(|loops| {
                let holes = loops.len() - 1;
                let count: usize = loops.iter().map(Vec::len).sum::<usize>() + 2 * holes - 2;
                (count < region.len())
                    .then(|| triangulate(mesh, region, &loops, count))
                    .flatten()
            }) {
                Some(tris) => {
                    out.extend(tris);
                    flat.resize(out.len(), true);
                }
                None => {
                    fate[r] = Fate::Keep;
                    changed = true;
                }
            }
        }
        if !changed {
            let merged_regions = fate.iter().filter(|f| **f == Fate::Merge).count();
            return Merged {
                mesh: super::mesh::compact(mesh, &out).0,
                flat,
                merged_regions,
                kept_regions: fate.len() - merged_regions,
            };
        }
    }
}

/// Per face and corner `k`: the face across its edge from corner `k` to `k + 1` where that
/// edge is manifold and wound consistently (the other face runs it the other way).
struct Topology {
    across: Vec<[Option<u32>; 3]>,
    /// Vertices of non-manifold or inconsistently wound edges: they always stay.
    pinned: Vec<bool>,
}

impl Topology {
    fn new(mesh: &Mesh) -> Topology {
        let mut across = vec![[None; 3]; mesh.triangles.len()];
        let mut pinned = vec![false; mesh.vertices.len()];
        let uses = edge_uses(mesh);
        let corner = |f: u32, a: u32, b: u32| {
            let t = mesh.triangles[f as usize];
            (0..3).find(|&k| t[k] == a && t[(k + 1) % 3] == b)
        };
        for g in edge_groups(&uses) {
            let (a, b, f) = uses[g.start];
            if g.len() == 1 {
                continue;
            }
            let h = uses[g.start + 1].2;
            let paired = g.len() == 2
                && match (corner(f, a, b), corner(h, b, a), corner(f, b, a), corner(h, a, b)) {
                    (Some(kf), Some(kh), _, _) | (_, _, Some(kf), Some(kh)) => {
                        across[f as usize][kf] = Some(h);
                        across[h as usize][kh] = Some(f);
                        true
                    }
                    _ => false,
                };
            if !paired {
                pinned[a as usize] = true;
                pinned[b as usize] = true;
            }
        }
        Topology { across, pinned }
    }

    /// The flat regions, each a list of faces in the order found, regions in the order of
    /// their first face.
    fn regions(&self, mesh: &Mesh) -> Vec<Vec<u32>> {
        let normals: Vec<[f64; 3]> = (0..mesh.triangles.len()).map(|t| mesh.normal(t)).collect();
        let cos = PLANAR_RAD.cos();
        let mut region_of = vec![u32::MAX; mesh.triangles.len()];
        let mut regions = Vec::new();
        for seed in 0..mesh.triangles.len() {
            if region_of[seed] != u32::MAX {
                continue;
            }
            let id = regions.len() as u32;
            let (n, origin) = (normals[seed], mesh.vertices[mesh.triangles[seed][0] as usize]);
            let flat = norm(n) > 0.0;
            let in_plane = |t: usize| {
                flat && dot(normals[t], n) >= cos
                    && mesh.triangles[t]
                        .iter()
                        .all(|&v| dot(sub(mesh.vertices[v as usize], origin), n).abs() <= PLANAR_DISTANCE)
            };
            region_of[seed] = id;
            let mut faces = vec![seed as u32];
            let mut next = 0;
            while let Some(&f) = faces.get(next) {
                next += 1;
                for g in self.across[f as usize].into_iter().flatten() {
                    if region_of[g as usize] == u32::MAX && in_plane(g as usize) {
                        region_of[g as usize] = id;
                        faces.push(g);
                    }
                }
            }
            regions.push(faces);
        }
        regions
    }

    /// Per region: whether the surface runs on smoothly across its outline, i.e. some face
    /// across an outline edge has a normal within [`PLANAR_RAD`] of the face inside it. A
    /// flat face ends at creases; a region that ends only because its corners left the
    /// first face's plane by [`PLANAR_DISTANCE`] is a patch of a finely tessellated curved
    /// face (facets 0.2 mm on R 5 m lie 4e-5 rad apart and stay within 1 µm of a plane for
    /// 3 mm). Merged, such patches would be locked outlines the curved-region simplifier
    /// (`simplify`) cannot cross: a 2-million-triangle dome kept 1.18 M of its triangles.
    fn continued_smoothly(&self, mesh: &Mesh, regions: &[Vec<u32>]) -> Vec<bool> {
        let mut region_of = vec![0u32; mesh.triangles.len()];
        for (r, faces) in regions.iter().enumerate() {
            for &f in faces {
                region_of[f as usize] = r as u32;
            }
        }
        let cos = PLANAR_RAD.cos();
        regions
            .iter()
            .enumerate()
            .map(|(r, faces)| {
                faces.iter().any(|&f| {
                    let n = mesh.normal(f as usize);
                    self.across[f as usize]
                        .into_iter()
                        .flatten()
                        .any(|g| region_of[g as usize] != r as u32 && dot(mesh.normal(g as usize), n) >= cos)
                })
            })
            .collect()
    }

    /// Which vertices the collision mesh keeps, given each region's fate.
    fn kept_vertices(&self, mesh: &Mesh, regions: &[Vec<u32>], fate: &[Fate]) -> Vec<bool> {
        let nv = mesh.vertices.len();
        let mut region_of = vec![0u32; mesh.triangles.len()];
        for (r, faces) in regions.iter().enumerate() {
            for &f in faces {
                region_of[f as usize] = r as u32;
            }
        }
        let mut keep = self.pinned.clone();
        // The crease edges at each vertex (edges between regions, or open): at most two
        // neighbours remembered, and how many there are.
        let mut creases: Vec<([u32; 2], u8)> = vec![([u32::MAX; 2], 0); nv];
        for (f, t) in mesh.triangles.iter().enumerate() {
            let kept = fate[region_of[f] as usize] == Fate::Keep;
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if kept {
                    keep[a as usize] = true;
                }
                let crease = self.across[f][k].is_none_or(|g| region_of[g as usize] != region_of[f]);
                // Each crease edge once: from the face that runs it a → b with a < b, or the
                // only face of an open edge.
                if crease && (a < b || self.across[f][k].is_none()) {
                    for (v, w) in [(a, b), (b, a)] {
                        let (ends, n) = &mut creases[v as usize];
                        if let Some(slot) = ends.get_mut(usize::from(*n)) {
                            *slot = w;
                        }
                        *n = n.saturating_add(1);
                    }
                }
            }
        }
        for (v, &(_, n)) in creases.iter().enumerate() {
            if n != 0 && n != 2 {
                keep[v] = true;
            }
        }
        let straightened = |v: usize, keep: &[bool]| !keep[v] && creases[v].1 == 2;
        // Runs of outline vertices that may go, between kept ones: Douglas–Peucker on each,
        // once, so every region beside the run drops the same vertices.
        let mut seen = vec![false; nv];
        for start in 0..nv {
            if seen[start] || !straightened(start, &keep) {
                continue;
            }
            let run = walk_run(start, &creases, &keep, &mut seen);
            let mut keep_run = vec![false; run.len()];
            keep_run[0] = true;
            if let Some(last) = keep_run.last_mut() {
                *last = true;
            }
            simplify(mesh, &run, 0, run.len() - 1, &mut keep_run);
            for (&v, &k) in run.iter().zip(&keep_run) {
                keep[v as usize] |= k;
            }
        }
        keep
    }

    /// The outline loops of a region through its kept vertices, the outer loop first; `None`
    /// when the outline touches itself at a vertex, a loop falls below three vertices, or
    /// there is not exactly one outer loop.
    fn outline(&self, mesh: &Mesh, region: &[u32], keep: &[bool]) -> Option<Vec<Vec<u32>>> {
        // Directed outline edges a → b as the region's faces run them; interior edges are
        // run both ways by two faces of the region.
        let inside: std::collections::HashSet<u32> = region.iter().copied().collect();
        let mut edges: Vec<(u32, u32)> = Vec::new();
        for &f in region {
            let t = mesh.triangles[f as usize];
            for k in 0..3 {
                if self.across[f as usize][k].is_none_or(|g| !inside.contains(&g)) {
                    edges.push((t[k], t[(k + 1) % 3]));
                }
            }
        }
        edges.sort_unstable();
        if edges.windows(2).any(|w| w[0].0 == w[1].0) {
            return None;
        }
        let next = |a: u32| edges.binary_search_by_key(&a, |e| e.0).ok().map(|i| edges[i].1);
        let mut used = vec![false; edges.len()];
        let mut loops = Vec::new();
        let normal = region_normal(mesh, region);
        let mut outer = None;
        for i in 0..edges.len() {
            if used[i] {
                continue;
            }
            let start = edges[i].0;
            let mut lp = Vec::new();
            let mut v = start;
            loop {
                let j = edges.binary_search_by_key(&v, |e| e.0).ok()?;
                if used[j] {
                    return None;
                }
                used[j] = true;
                if keep[v as usize] {
                    lp.push(v);
                }
                v = next(v)?;
                if v == start {
                    break;
                }
            }
            if lp.len() < 3 {
                return None;
            }
            if loop_area(mesh, &lp, normal) > 0.0 {
                if outer.is_some() {
                    return None;
                }
                outer = Some(loops.len());
            }
            loops.push(lp);
        }
        let o = outer?;
        loops.swap(0, o);
        Some(loops)
    }
}

/// A run of outline vertices that may go, from a kept vertex through `start` to a kept one
/// (or round a loop of such vertices back to its first); each is marked seen.
fn walk_run(start: usize, creases: &[([u32; 2], u8)], keep: &[bool], seen: &mut [bool]) -> Vec<u32> {
    let go = |from: u32, to: u32, seen: &mut [bool]| {
        let (mut prev, mut v) = (from, to);
        let mut path = vec![to];
        while !keep[v as usize] && !seen[v as usize] {
            seen[v as usize] = true;
            let [a, b] = creases[v as usize].0;
            let w = if a == prev { b } else { a };
            prev = v;
            v = w;
            path.push(v);
        }
        path
    };
    seen[start] = true;
    let [a, b] = creases[start].0;
    let s = start as u32;
    let mut back = go(s, a, seen);
    if back.last() == Some(&s) {
        // A closed loop of such vertices: from `start` round to itself, `start` kept.
        back.insert(0, s);
        return back;
    }
    let forth = go(s, b, seen);
    back.reverse();
    back.push(s);
    back.extend(forth);
    back
}

/// Douglas–Peucker between `run[i]` and `run[j]` (both kept): keep the vertex farthest from
/// the segment between them while it is farther than [`PLANAR_DISTANCE`] (ties: the lower
/// vertex number, so the answer does not depend on the run's direction).
fn simplify(mesh: &Mesh, run: &[u32], i: usize, j: usize, keep: &mut [bool]) {
    if j <= i + 1 {
        return;
    }
    let (a, b) = (mesh.vertices[run[i] as usize], mesh.vertices[run[j] as usize]);
    let mut best: Option<(f64, u32, usize)> = None;
    for (k, &v) in run.iter().enumerate().take(j).skip(i + 1) {
        let d = segment_distance(mesh.vertices[v as usize], a, b);
        if best.is_none_or(|(bd, bv, _)| d > bd || (d == bd && v < bv)) {
            best = Some((d, v, k));
        }
    }
    if let Some((_, _, k)) = best.filter(|b| b.0 > PLANAR_DISTANCE) {
        keep[k] = true;
        simplify(mesh, run, i, k, keep);
        simplify(mesh, run, k, j, keep);
    }
}

fn segment_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let s = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + s * ab[0], a[1] + s * ab[1], a[2] + s * ab[2]]))
}

/// The region's area-weighted unit normal.
fn region_normal(mesh: &Mesh, region: &[u32]) -> [f64; 3] {
    let mut n = [0.0; 3];
    for &f in region {
        let [a, b, c] = mesh.corners(f as usize);
        let m = cross(sub(b, a), sub(c, a));
        n = [n[0] + m[0], n[1] + m[1], n[2] + m[2]];
    }
    normalize(n)
}

/// An orthonormal (u, v) in the plane normal to `n` with u × v = n: a loop counter-clockwise
/// seen from outside has a positive area in (u, v).
fn plane_axes(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let i = (0..3).min_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs())).unwrap_or(0);
    let mut e = [0.0; 3];
    e[i] = 1.0;
    let u = normalize(cross(n, e));
    (u, cross(n, u))
}

/// Twice the signed area of a loop laid into the plane normal to `n`.
fn loop_area(mesh: &Mesh, lp: &[u32], n: [f64; 3]) -> f64 {
    let (u, v) = plane_axes(n);
    let o = mesh.vertices[lp[0] as usize];
    let at = |i: u32| {
        let d = sub(mesh.vertices[i as usize], o);
        (dot(d, u), dot(d, v))
    };
    (0..lp.len())
        .map(|k| {
            let (p, q) = (at(lp[k]), at(lp[(k + 1) % lp.len()]));
            p.0 * q.1 - q.0 * p.1
        })
        .sum()
}

/// The region's outline (outer loop first, then holes) triangulated, counter-clockwise seen
/// from outside; `None` unless spade's result has `count` triangles and the outline's area.
fn triangulate(mesh: &Mesh, region: &[u32], loops: &[Vec<u32>], count: usize) -> Option<Vec<[u32; 3]>> {
    use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
    let normal = region_normal(mesh, region);
    let (u, v) = plane_axes(normal);
    let o = mesh.vertices[loops[0][0] as usize];
    let ids: Vec<u32> = loops.iter().flatten().copied().collect();
    let points: Vec<Point2<f64>> = ids
        .iter()
        .map(|&i| {
            let d = sub(mesh.vertices[i as usize], o);
            Point2::new(dot(d, u), dot(d, v))
        })
        .collect();
    let mut edges = Vec::with_capacity(ids.len());
    let mut first = 0;
    for lp in loops {
        for k in 0..lp.len() {
            edges.push([first + k, first + (k + 1) % lp.len()]);
        }
        first += lp.len();
    }
    let mut conflict = false;
    let cdt =
        ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(points, edges, |_| conflict = true).ok()?;
    if conflict || cdt.num_vertices() != ids.len() {
        return None;
    }
    // Inside or outside by the parity of outline edges crossed from the outer face.
    let mut inside: Vec<Option<bool>> = vec![None; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for face in cdt.inner_faces() {
        for e in face.adjacent_edges() {
            if e.rev().face().is_outer() && inside[face.fix().index()].is_none() {
                let parity = cdt.is_constraint_edge(e.fix().as_undirected());
                inside[face.fix().index()] = Some(parity);
                stack.push(face.fix());
            }
        }
    }
    while let Some(f) = stack.pop() {
        let face = cdt.face(f);
        let here = inside[f.index()].unwrap_or(false);
        for e in face.adjacent_edges() {
            let Some(g) = e.rev().face().as_inner() else {
                continue;
            };
            if inside[g.fix().index()].is_none() {
                inside[g.fix().index()] = Some(here != cdt.is_constraint_edge(e.fix().as_undirected()));
                stack.push(g.fix());
            }
        }
    }
    let mut tris = Vec::with_capacity(count);
    let mut area = 0.0;
    for face in cdt.inner_faces() {
        if inside[face.fix().index()] != Some(true) {
            continue;
        }
        area += 2.0 * face.area();
        let [a, b, c] = face.vertices().map(|h| ids[h.fix().index()]);
        tris.push([a, b, c]);
    }
    let outline: f64 = loops.iter().map(|lp| loop_area(mesh, lp, normal)).sum();
    let agrees = tris.len() == count && outline > 0.0 && (area - outline).abs() <= 1e-9 * outline;
    // Each new face must face out as the region did (spade's faces are counter-clockwise).
    let outward = tris.iter().all(|t| {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        dot(cross(sub(b, a), sub(c, a)), normal) > 0.0
    });
    (agrees && outward).then_some(tris)
}
