//! The collision mesh of shapes whose answer is known: a finely gridded cube is 12
//! triangles, a tessellated cylinder keeps its side, a face with a hole keeps the hole, and
//! every closed input stays closed with its area.

use super::collision::collision_mesh;
use super::mesh::{cross, dot, edge_groups, edge_uses, norm, sub, Mesh};
use super::tests::{binary_stl, cylinder};

pub(super) fn mesh_of(tris: &[[[f64; 3]; 3]]) -> Mesh {
    super::mesh::load(&binary_stl(tris), "part.stl").unwrap().0
}

/// Every edge has two faces that run it in opposite directions: closed, no T-junction.
pub(super) fn closed(mesh: &Mesh) -> bool {
    let uses = edge_uses(mesh);
    let closed = edge_groups(&uses).all(|g| {
        g.len() == 2 && {
            let (a, b, f) = uses[g.start];
            let h = uses[g.start + 1].2;
            super::mesh::runs(&mesh.triangles[f as usize], a, b) != super::mesh::runs(&mesh.triangles[h as usize], a, b)
        }
    });
    closed
}

pub(super) fn area(mesh: &Mesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            0.5 * norm(cross(sub(b, a), sub(c, a)))
        })
        .sum()
}

pub(super) fn volume(mesh: &Mesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            dot(a, cross(b, c)) / 6.0
        })
        .sum()
}

/// A quad `p(u, v)` for (u, v) in [0, 1]² as an `n × n` grid, split along alternating
/// diagonals, counter-clockwise seen from outside when `p` is.
fn grid(n: usize, p: &dyn Fn(f64, f64) -> [f64; 3], out: &mut Vec<[[f64; 3]; 3]>) {
    let at = |i: usize, j: usize| p(i as f64 / n as f64, j as f64 / n as f64);
    for i in 0..n {
        for j in 0..n {
            let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            if (i + j) % 2 == 0 {
                out.extend([[q[0], q[1], q[2]], [q[0], q[2], q[3]]]);
            } else {
                out.extend([[q[0], q[1], q[3]], [q[1], q[2], q[3]]]);
            }
        }
    }
}

/// A cube of side `s` whose every face is an `n × n` grid.
fn gridded_cube(s: f64, n: usize) -> Vec<[[f64; 3]; 3]> {
    let mut t = Vec::new();
    grid(n, &|u, v| [s * v, s * u, 0.0], &mut t); // bottom, outward −z
    grid(n, &|u, v| [s * u, s * v, s], &mut t); // top
    grid(n, &|u, v| [s * u, 0.0, s * v], &mut t); // y = 0, outward −y
    grid(n, &|u, v| [s * v, s, s * u], &mut t);
    grid(n, &|u, v| [0.0, s * v, s * u], &mut t); // x = 0, outward −x
    grid(n, &|u, v| [s, s * u, s * v], &mut t);
    t
}

#[test]
fn a_finely_gridded_cube_collapses_to_twelve_triangles() {
    let mesh = mesh_of(&gridded_cube(0.1, 20));
    assert_eq!(mesh.triangles.len(), 6 * 2 * 400);
    assert!(closed(&mesh));
    let c = collision_mesh(&mesh);
    assert_eq!(c.mesh.triangles.len(), 12, "{:?}", c.mesh.triangles);
    assert_eq!(c.mesh.vertices.len(), 8);
    assert_eq!((c.merged_regions, c.kept_regions), (6, 0));
    assert!(closed(&c.mesh));
    assert!((area(&c.mesh) - area(&mesh)).abs() < 1e-12);
    assert!((volume(&c.mesh) - volume(&mesh)).abs() < 1e-15);
    // The corners are the cube's own (sharp edges exactly where they were; 0.1 read as f32).
    let side = f64::from(0.1f32);
    for v in &c.mesh.vertices {
        assert!(v.iter().all(|&x| x == 0.0 || x == side), "{v:?}");
    }
    // The same file gives the same collision mesh.
    assert_eq!(collision_mesh(&mesh), c);
}

#[test]
fn a_tessellated_cylinder_keeps_its_side() {
    let n = 48;
    let mesh = mesh_of(&cylinder(0.05, 0.1, n));
    let c = collision_mesh(&mesh);
    assert!(closed(&c.mesh));
    // Each cap's fan (n triangles about its centre) becomes n − 2 triangles on its rim; the
    // 2n side triangles stay as they were, corner for corner.
    assert_eq!(c.mesh.triangles.len(), 2 * n + 2 * (n - 2));
    let side = |m: &Mesh| {
        let mut s: Vec<[[u64; 3]; 3]> = (0..m.triangles.len())
            .map(|t| m.corners(t))
            .filter(|t| t.iter().any(|p| p[2] == 0.0) && t.iter().any(|p| p[2] != 0.0))
            .map(|t| t.map(|p| p.map(f64::to_bits)))
            .collect();
        s.sort_unstable();
        s
    };
    assert_eq!(side(&c.mesh).len(), 2 * n);
    assert_eq!(side(&c.mesh), side(&mesh));
    assert!((area(&c.mesh) - area(&mesh)).abs() < 1e-12);
    assert!((volume(&c.mesh) - volume(&mesh)).abs() < 1e-15);
}

/// A 0.1 m square plate 0.01 m thick with a 0.01 m square hole through its middle, every
/// face gridded at 5 mm (the hole's walls included). Points on the 5 mm grid by their
/// indices, so faces that share a point compute it alike.
fn plate_with_a_hole() -> Vec<[[f64; 3]; 3]> {
    let (n, cell, h) = (20usize, 0.005, 0.01);
    let pt = |i: usize, j: usize, z: f64| [i as f64 * cell, j as f64 * cell, z];
    let hole = |i: usize, j: usize| (9..11).contains(&i) && (9..11).contains(&j);
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..n {
            if hole(i, j) {
                continue;
            }
            let (a, b, c, d) = (pt(i, j, h), pt(i + 1, j, h), pt(i + 1, j + 1, h), pt(i, j + 1, h));
            t.extend([[a, b, c], [a, c, d]]);
            let (a, b, c, d) = (
                pt(i, j, 0.0),
                pt(i, j + 1, 0.0),
                pt(i + 1, j + 1, 0.0),
                pt(i + 1, j, 0.0),
            );
            t.extend([[a, b, c], [a, c, d]]);
        }
    }
    // Outer walls outward, the hole's walls facing into the hole, one 5 mm quad per step.
    let outer: Vec<(usize, usize)> = (0..n)
        .map(|k| (k, 0))
        .chain((0..n).map(|k| (n, k)))
        .chain((0..n).map(|k| (n - k, n)))
        .chain((0..n).map(|k| (0, n - k)))
        .collect();
    let inner = [(9, 9), (9, 10), (9, 11), (10, 11), (11, 11), (11, 10), (11, 9), (10, 9)];
    for ring in [&outer[..], &inner[..]] {
        for k in 0..ring.len() {
            let (p, q) = (ring[k], ring[(k + 1) % ring.len()]);
            let (a, b, c, d) = (pt(p.0, p.1, 0.0), pt(q.0, q.1, 0.0), pt(q.0, q.1, h), pt(p.0, p.1, h));
            t.extend([[a, b, c], [a, c, d]]);
        }
    }
    t
}

#[test]
fn a_face_with_a_hole_keeps_the_hole() {
    let mesh = mesh_of(&plate_with_a_hole());
    assert!(closed(&mesh), "the fixture is closed");
    let c = collision_mesh(&mesh);
    assert!(closed(&c.mesh));
    // Top and bottom: 4 outer + 4 hole corners, one hole: 8 + 2 − 2 = 8 triangles each;
    // 8 walls of 2.
    assert_eq!(c.mesh.triangles.len(), 8 + 8 + 16);
    assert!((area(&c.mesh) - area(&mesh)).abs() < 1e-12);
    assert!((volume(&c.mesh) - volume(&mesh)).abs() < 1e-15);
    // No top triangle covers the hole's centre.
    for t in 0..c.mesh.triangles.len() {
        let [p, q, r] = c.mesh.corners(t);
        if [p, q, r].iter().all(|v| v[2] > 0.005) {
            let side = |a: [f64; 3], b: [f64; 3]| (b[0] - a[0]) * (0.05 - a[1]) - (b[1] - a[1]) * (0.05 - a[0]);
            let inside = side(p, q) > 0.0 && side(q, r) > 0.0 && side(r, p) > 0.0;
            assert!(!inside, "top triangle {t} covers the hole");
        }
    }
}

#[test]
fn an_open_or_curved_mesh_is_left_closed_or_open_as_it_was() {
    // A dome cap (curved: nothing merges) and an open gridded square (merges to 2, stays open).
    let mut dome = Vec::new();
    let r = 0.2;
    grid(
        30,
        &|u, v| {
            let (x, y) = (0.1 * (u - 0.5), 0.1 * (v - 0.5));
            [x, y, (r * r - x * x - y * y).sqrt()]
        },
        &mut dome,
    );
    let mesh = mesh_of(&dome);
    let c = collision_mesh(&mesh);
    assert_eq!(c.mesh, mesh);
    assert_eq!(c.merged_regions, 0);
    let mut square = Vec::new();
    grid(10, &|u, v| [0.1 * u, 0.1 * v, 0.0], &mut square);
    let c = collision_mesh(&mesh_of(&square));
    assert_eq!(c.mesh.triangles.len(), 2);
    assert!((area(&c.mesh) - area(&mesh_of(&square))).abs() < 1e-15);
}
