//! The collision mesh's curved regions simplified (`simplify`): on a dome whose true surface
//! is known, the result stays within the tolerance of it, closed, with its volume, every
//! feature edge where it was, far fewer triangles, and the same on every build.

use super::collision::collision_mesh;
use super::collision_tests::{area, closed, mesh_of, volume};
use super::edges::{distance_to, feature_edges};
use super::mesh::{dist2, Mesh};
use super::simplify::collision_within;
use super::surface::closest_on_triangle;

const R: f64 = 5.0;
const SIZE: [f64; 3] = [0.30, 0.40, 0.02];

fn sag(x: f64, y: f64) -> f64 {
    R - (R * R - x * x - y * y).sqrt()
}

/// The bench's dome (`tactus bench sim`'s `dome` scene) on an `nx × ny` grid: the pressed
/// face at z = sag(x, y), the far face flat at z = 0.02 m, planar sides.
fn dome(nx: usize, ny: usize) -> Mesh {
    mesh_of(&crate::cli::mesh_bench::curved_slab(SIZE, nx, ny, &sag))
}

/// The distance from `p` to the nearest triangle of `m` (brute force, independent of parry).
fn distance_to_mesh(m: &Mesh, p: [f64; 3]) -> f64 {
    (0..m.triangles.len())
        .map(|t| dist2(p, closest_on_triangle(p, m.corners(t))))
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// Every point of every feature edge of `a` lies within `tol` of a feature edge of `b`.
fn edges_kept(a: &Mesh, b: &Mesh, tol: f64) -> Result<(), String> {
    let theirs = feature_edges(b, 30.0);
    for e in feature_edges(a, 30.0) {
        for &p in &e.points {
            let d = theirs
                .iter()
                .map(|f| distance_to(&f.points, p))
                .fold(f64::INFINITY, f64::min);
            if d > tol {
                return Err(format!(
                    "edge {} point {p:?} is {:.2} µm from every edge",
                    e.number,
                    d * 1e6
                ));
            }
        }
    }
    Ok(())
}

#[test]
fn a_dome_simplifies_within_its_tolerance_closed_with_its_edges_and_volume() {
    let mesh = dome(60, 80);
    let tol = 10e-6;
    let flat_only = collision_mesh(&mesh);
    let c = collision_within(&mesh, 30.0, tol);
    eprintln!(
        "dome: {} loaded, {} with flat faces merged, {} simplified at {} µm ({:.2} µm measured, attempt {})",
        mesh.triangles.len(),
        c.merged_triangles,
        c.mesh.triangles.len(),
        tol * 1e6,
        c.deviation * 1e6,
        c.attempts
    );
    assert_eq!(c.merged_triangles, flat_only.mesh.triangles.len());
    // The order expected: meshopt's two passes at half the tolerance each allow chords of
    // about √(8 R tol / 2) = 14 mm on the 0.3 × 0.4 m top, 1,200 triangles or so, plus the
    // fans onto its locked rim (280 vertices) and onto the cubes' borders; measured 3,106 of
    // the top's 9,600 (5 mm cells: a vertex can only go onto a neighbour).
    assert!(c.attempts >= 1, "nothing simplified");
    assert!(
        c.mesh.triangles.len() * 3 < c.merged_triangles,
        "{} of {} triangles left",
        c.mesh.triangles.len(),
        c.merged_triangles
    );
    assert!(closed(&c.mesh), "not closed");
    // Every vertex is a loaded one, bit for bit.
    let mut loaded = mesh.vertices.clone();
    loaded.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    assert!(c.mesh.vertices.iter().all(|v| loaded
        .binary_search_by(|w| w.partial_cmp(v).unwrap_or(std::cmp::Ordering::Equal))
        .is_ok()));
    // Within the tolerance of the true dome (the loaded grid is within 0.12 µm of it: 1.9 mm
    // cells, (1.9 mm)² / 8R), sampled on a 10-per-side grid on every triangle of the top.
    let mut worst: f64 = 0.0;
    for t in 0..c.mesh.triangles.len() {
        let [a, b, cc] = c.mesh.corners(t);
        if [a, b, cc].iter().any(|v| v[2] > 0.01) {
            continue; // the flat far face and the sides' lower rows
        }
        let n = 10;
        for i in 0..=n {
            for j in 0..=n - i {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let w = 1.0 - u - v;
                let p = [0, 1, 2].map(|k| w * a[k] + u * b[k] + v * cc[k]);
                // Vertical distance to the sphere (≥ the normal one; the slope is ≤ 1.1°).
                if p[2] < 0.007 && (p[0].abs() < 0.1499 && p[1].abs() < 0.1999) {
                    worst = worst.max((p[2] - sag(p[0], p[1])).abs());
                }
            }
        }
    }
    assert!(worst <= tol + 0.2e-6, "{:.2} µm from the true dome", worst * 1e6);
    // And the other way: every loaded vertex within the tolerance of the result.
    let far = mesh
        .vertices
        .iter()
        .step_by(7)
        .map(|&p| distance_to_mesh(&c.mesh, p))
        .fold(0.0, f64::max);
    assert!(
        far <= tol,
        "a loaded vertex {:.2} µm from the collision mesh",
        far * 1e6
    );
    // The volume moves by at most the tolerance times the curved area.
    let top = SIZE[0] * SIZE[1];
    let dv = (volume(&c.mesh) - volume(&mesh)).abs();
    assert!(dv <= tol * top, "volume moved {dv:e} m³, bound {:e}", tol * top);
    assert!((area(&c.mesh) - area(&mesh)).abs() <= 1e-6 * area(&mesh));
    // Machined edges stay exactly where they are (to the flat merge's 1 µm).
    edges_kept(&mesh, &c.mesh, super::PLANAR_DISTANCE).unwrap();
    edges_kept(&c.mesh, &mesh, super::PLANAR_DISTANCE).unwrap();
    // The same mesh, the same collision mesh.
    assert_eq!(collision_within(&mesh, 30.0, tol), c);
}

#[test]
fn a_larger_tolerance_leaves_fewer_triangles_and_zero_keeps_the_facets() {
    let mesh = dome(40, 52);
    let counts: Vec<usize> = [2e-6, 10e-6, 50e-6]
        .iter()
        .map(|&t| {
            let c = collision_within(&mesh, 30.0, t);
            eprintln!(
                "dome 40 × 52 at {} µm: {} of {} triangles, {:.2} µm measured, attempt {}",
                t * 1e6,
                c.mesh.triangles.len(),
                c.merged_triangles,
                c.deviation * 1e6,
                c.attempts
            );
            assert!(c.deviation <= t, "{} µm measured at {} µm", c.deviation * 1e6, t * 1e6);
            assert!(closed(&c.mesh));
            c.mesh.triangles.len()
        })
        .collect();
    assert!(counts[0] >= counts[1] && counts[1] >= counts[2], "{counts:?}");
    assert!(counts[2] < counts[1], "{counts:?}");
    assert_eq!(collision_within(&mesh, 30.0, 0.0).mesh, collision_mesh(&mesh).mesh);
}

#[test]
fn the_bundled_parts_keep_their_edges_and_stay_closed() {
    for file in ["housing.stl", "casting.stl"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("programs/parts")
            .join(file);
        let bytes = std::fs::read(path).unwrap();
        let (mut mesh, _) = super::load(&bytes, file).unwrap();
        mesh.scale(1e-3);
        let tol = super::DEFAULT_COLLISION_TOLERANCE;
        let c = collision_within(&mesh, 30.0, tol);
        eprintln!(
            "{file}: {} loaded, {} merged, {} simplified ({:.2} µm, attempt {})",
            mesh.triangles.len(),
            c.merged_triangles,
            c.mesh.triangles.len(),
            c.deviation * 1e6,
            c.attempts
        );
        assert!(closed(&c.mesh), "{file}");
        assert!(c.deviation <= tol, "{file}");
        edges_kept(&mesh, &c.mesh, super::PLANAR_DISTANCE).unwrap();
        let far = mesh
            .vertices
            .iter()
            .map(|&p| distance_to_mesh(&c.mesh, p))
            .fold(0.0, f64::max);
        assert!(far <= tol, "{file}: a vertex {:.2} µm away", far * 1e6);
    }
}

/// A curved face tessellated finer than the flat merge's angle (0.2 mm facets on R 5 m lie
/// 4e-5 rad apart, under `PLANAR_RAD`, and within `PLANAR_DISTANCE` of a plane for 3 mm) is
/// not cut into "flat" patches whose locked outlines the simplifier could not cross: a
/// tester's 2-million-triangle dome kept 1.18 M triangles that way, and its contact ran at
/// 0.01× real time.
#[test]
fn a_finely_tessellated_curve_is_not_cut_into_flat_patches() {
    let mesh = mesh_of(&crate::cli::mesh_bench::curved_slab(
        [0.03, 0.03, 0.005],
        150,
        150,
        &sag,
    ));
    let on_top = |m: &Mesh| {
        (0..m.triangles.len())
            .filter(|&t| m.corners(t).iter().all(|v| v[2] < 0.001))
            .count()
    };
    let merged = collision_mesh(&mesh);
    assert_eq!(
        on_top(&merged.mesh),
        on_top(&mesh),
        "the curved top was merged in patches"
    );
    // The flat far face still merges.
    assert!(merged.mesh.triangles.len() < mesh.triangles.len() - 40_000);
    let c = collision_within(&mesh, 30.0, 10e-6);
    assert!(c.deviation <= 10e-6 && closed(&c.mesh));
    assert!(
        on_top(&c.mesh) * 20 < on_top(&mesh),
        "{} of the top's {} triangles left",
        on_top(&c.mesh),
        on_top(&mesh)
    );
}
