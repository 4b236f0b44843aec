//! Mesh workpieces in contact and at check time (issue 16): the seam test (a tool sliding
//! over a finely tessellated flat mesh feels what it feels on the equivalent box), the
//! checked mesh travelling in the plan, the deviation moving the real part, and hostile
//! files that need the file system at test time (a symlink loop, a 5 M-triangle file).
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common::root;
use tactus::diag::{render_all, Code, Severity, SourceFile};
use tactus::plan::{FsLoader, LoadError, Loader, Plan, ShapeSpec};

/// A closed slab `[-a, a] × [-b, b] × [0, depth]` (m) of `pitch` squares on its top and
/// bottom, each split along a diagonal: the benchmark's own (`tactus bench mesh`).
fn tessellated_slab(a: f64, b: f64, depth: f64, pitch: f64) -> Vec<[[f64; 3]; 3]> {
    let (nx, ny) = ((2.0 * a / pitch).round() as usize, (2.0 * b / pitch).round() as usize);
    tactus::cli::mesh_bench::tessellated_slab([2.0 * a, 2.0 * b, depth], nx, ny)
}

use tactus::cli::mesh_bench::binary_stl;

/// The bundled programs' folder on disk, plus binary files held in memory.
struct WithMeshes {
    disk: FsLoader,
    meshes: Vec<(String, Vec<u8>)>,
}

impl Loader for WithMeshes {
    fn read(&self, path: &str) -> Result<String, LoadError> {
        self.disk.read(path)
    }
    fn read_bytes(&self, path: &str, cap: usize) -> Result<Vec<u8>, LoadError> {
        match self.meshes.iter().find(|(p, _)| p == path) {
            Some((_, b)) => Ok(b.clone()),
            None => self.disk.read_bytes(path, cap),
        }
    }
}

fn compile_with(
    text: &str,
    meshes: Vec<(String, Vec<u8>)>,
) -> (Option<Plan>, Vec<tactus::diag::Diagnostic>, SourceFile) {
    let src = SourceFile::new("mesh.tact", text.to_string());
    let loader = WithMeshes {
        disk: FsLoader::new(root().join("programs")),
        meshes,
    };
    let (plan, diags) = tactus::plan::compile(&src, &loader);
    (plan, diags, src)
}

/// The bench's whiteboard scene (`tactus bench sim`), its board `WORKPIECE`.
use tactus::cli::mesh_bench::BOARD;

/// The wipe's force RMS error and its largest error, N; a mesh as its collision mesh (flat
/// faces re-triangulated, what `tactus run` does) or as loaded.
fn wipe_errors(plan: &Plan, merge_flat_regions: bool) -> (f64, f64) {
    let mut options = tactus::runtime::RunOptions::default();
    options.sim.merge_flat_regions = merge_flat_regions;
    let summary = tactus::runtime::run(plan, options).expect("run");
    assert!(summary.stop.is_none(), "{summary}");
    let m = summary
        .steps
        .iter()
        .find_map(|s| s.metrics.as_ref())
        .expect("wipe metrics");
    (m.rms_error(), m.max_error())
}

/// Issue 16 item 5: sliding over 5 mm triangles (a seam every 2.5 mm on average along the
/// path, diagonals crossing it) gives no force spikes at the seams: the force RMS error is
/// within 20 % of the same wipe on the equivalent box, and so is the largest error. Both
/// on the tessellation as loaded (the seam filter's case: hundreds of seams under the
/// eraser, as on a curved face's facets) and on the collision mesh the simulator uses,
/// whose flat faces are two triangles each (one seam, the diagonal, crossed mid-wipe).
///
/// Before the seam filter (src/sim/seams.rs) the mesh's error was 55 % above the box's
/// (RMS 0.048 vs 0.031 N, largest 0.20 vs 0.13 N): rapier solved four of the hundreds of
/// seam points under the eraser, a different quadrilateral inside its face every few ticks.
#[test]
fn sliding_over_triangle_seams_feels_like_the_box() {
    let (a, b, depth) = (0.15, 0.20, 0.02);
    let slab = tessellated_slab(a, b, depth, 0.005);
    assert!(slab.len() > 9000, "{} triangles", slab.len());
    let box_plan = {
        let w = "workpiece whiteboard box (0.30, 0.40, 0.02) m at board { friction 0.35 }";
        let (p, d, src) = compile_with(&BOARD.replace("WORKPIECE", w), vec![]);
        p.unwrap_or_else(|| panic!("{}", render_all(&d, &src)))
    };
    let mesh_plan = {
        let w = "workpiece whiteboard mesh \"slab.stl\" units m at board { friction 0.35 }";
        let (p, d, src) = compile_with(
            &BOARD.replace("WORKPIECE", w),
            vec![("slab.stl".into(), binary_stl(&slab))],
        );
        assert!(d.is_empty(), "{}", render_all(&d, &src));
        p.expect("plan")
    };
    let ShapeSpec::Mesh(m) = &mesh_plan.workpieces[0].shape else {
        panic!("not a mesh")
    };
    assert!(m.mesh.triangles.len() > 9000);
    // The collision mesh of the gridded slab is its 6 faces of 2 triangles.
    assert_eq!(tactus::geometry::collision_mesh(&m.mesh).mesh.triangles.len(), 12);
    let (box_rms, box_max) = wipe_errors(&box_plan, true);
    for merged in [false, true] {
        let (mesh_rms, mesh_max) = wipe_errors(&mesh_plan, merged);
        let what = if merged { "collision mesh" } else { "mesh as loaded" };
        eprintln!("force error on the box: RMS {box_rms:.4} N, max {box_max:.4} N; on the {what}: RMS {mesh_rms:.4} N, max {mesh_max:.4} N");
        assert!(
            mesh_rms <= 1.2 * box_rms,
            "force RMS error {mesh_rms:.4} N on the {what} vs {box_rms:.4} N on the box"
        );
        assert!(
            mesh_max <= 1.2 * box_max,
            "largest force error {mesh_max:.4} N on the {what} vs {box_max:.4} N on the box"
        );
    }
}

/// The bundled parts' collision meshes: closed like the parts, the same area, every sharp
/// edge's end points (of those that are not loops) still vertices, and fewer triangles (their flat faces are gridded by
/// the CAD export's fillets and pockets).
#[test]
fn the_bundled_parts_collision_meshes_are_closed_and_smaller() {
    for (file, units) in [("parts/housing.stl", 1e-3), ("parts/casting.stl", 1e-3)] {
        let bytes = std::fs::read(root().join("programs").join(file)).unwrap();
        let (mut mesh, repairs) = tactus::geometry::load(&bytes, file).unwrap();
        assert_eq!(repairs.boundary_edges, 0, "{file}");
        mesh.scale(units);
        let c = tactus::geometry::collision_mesh(&mesh);
        let closed = |m: &tactus::geometry::Mesh| {
            let mut edges: Vec<(u32, u32)> = m
                .triangles
                .iter()
                .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
                .collect();
            edges.sort_unstable();
            edges.windows(2).all(|w| w[0] != w[1]) && edges.iter().all(|&(a, b)| edges.binary_search(&(b, a)).is_ok())
        };
        assert!(closed(&c.mesh), "{file}");
        assert!(c.mesh.triangles.len() < mesh.triangles.len(), "{file}");
        let area = |m: &tactus::geometry::Mesh| -> f64 {
            (0..m.triangles.len())
                .map(|t| {
                    let [a, b, c] = m.corners(t);
                    let (u, v) = (
                        [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
                        [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
                    );
                    let n = [
                        u[1] * v[2] - u[2] * v[1],
                        u[2] * v[0] - u[0] * v[2],
                        u[0] * v[1] - u[1] * v[0],
                    ];
                    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
                })
                .sum()
        };
        assert!((area(&c.mesh) - area(&mesh)).abs() <= 1e-9 * area(&mesh), "{file}");
        for e in tactus::geometry::feature_edges(&mesh, 30.0)
            .iter()
            .filter(|e| !e.closed)
        {
            for p in [e.points[0], e.points[e.points.len() - 1]] {
                assert!(c.mesh.vertices.contains(&p), "{file}: edge end {p:?} moved");
            }
        }
        eprintln!(
            "{file}: {} -> {} triangles ({} flat regions merged, {} kept)",
            mesh.triangles.len(),
            c.mesh.triangles.len(),
            c.merged_regions,
            c.kept_regions
        );
    }
}

fn warnings(diags: &[tactus::diag::Diagnostic]) -> Vec<Code> {
    diags
        .iter()
        .filter(|d| d.severity == Severity::Warning)
        .map(|d| d.code)
        .collect()
}

const PART: &str =
    "task \"mesh\"\nframe fixture at (0.6, 0, 0.1) m\nworkpiece part mesh \"part.stl\" units mm at fixture\n";

#[test]
fn one_triangle_and_inverted_normals_are_warnings_not_errors() {
    let one = binary_stl(&[[[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0]]]);
    let (_, d, _) = compile_with(PART, vec![("part.stl".into(), one)]);
    assert!(warnings(&d).contains(&Code::E085), "{d:?}");
    assert!(!d
        .iter()
        .any(|x| x.code.as_str().starts_with("E08") && x.severity == Severity::Error));
    let cube = std::fs::read(root().join("tests/bad/meshes/cube.stl")).unwrap();
    let mut inverted = cube.clone();
    // Swap the 2nd and 3rd vertex of every triangle: every face turned inward.
    for t in 0..12 {
        let o = 84 + 50 * t + 12;
        let (v2, v3) = (inverted[o + 12..o + 24].to_vec(), inverted[o + 24..o + 36].to_vec());
        inverted[o + 12..o + 24].copy_from_slice(&v3);
        inverted[o + 24..o + 36].copy_from_slice(&v2);
    }
    let (_, d, _) = compile_with(PART, vec![("part.stl".into(), inverted)]);
    assert!(warnings(&d).contains(&Code::E086), "{d:?}");
    let (_, d, _) = compile_with(PART, vec![("part.stl".into(), cube)]);
    assert!(warnings(&d).is_empty(), "{d:?}");
}

/// A symlink loop and a file of 5 M triangles (250 MB, sparse) are refused before any
/// read: E080 at the file, in well under a second.
#[test]
fn a_symlink_loop_and_a_huge_file_are_refused_before_reading() {
    let dir = std::env::temp_dir().join(format!("tactus-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let looped = dir.join("loop.stl");
    let _ = std::fs::remove_file(&looped);
    #[cfg(unix)]
    std::os::unix::fs::symlink(&looped, &looped).unwrap();
    let huge = dir.join("huge.stl");
    let f = std::fs::File::create(&huge).unwrap();
    f.set_len(84 + 50 * 5_000_000).unwrap();
    for (file, words) in [("loop.stl", "symbolic links"), ("huge.stl", "the limit is")] {
        let text = PART.replace("part.stl", file);
        let src = SourceFile::new("mesh.tact", text.clone());
        let started = std::time::Instant::now();
        let (plan, d) = tactus::plan::compile(&src, &FsLoader::new(&dir));
        assert!(started.elapsed().as_secs_f64() < 1.0);
        assert!(plan.is_none());
        let e = d
            .iter()
            .find(|x| x.code == Code::E080)
            .unwrap_or_else(|| panic!("{}", render_all(&d, &src)));
        assert_eq!(src.line_col(e.span.start), (3, 21), "{file}");
        assert!(e.message.contains(words), "{file}: {}", e.message);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The checked mesh travels in the plan: the plan read back from its JSON is the same, its
/// hash names the checked triangles, and the script's deviation moves the simulated part
/// (the actual pose) but not the one the controller knows (the nominal).
#[test]
fn the_checked_mesh_travels_in_the_plan_and_the_deviation_moves_it() {
    let text = std::fs::read_to_string(root().join("programs/deburr_housing.tact"))
        .unwrap()
        .replace(
            "at fixture {",
            "at fixture deviation tilt 1 deg about x, offset -2 mm {",
        );
    let (plan, d, src) = compile_with(&text, vec![]);
    let plan = plan.unwrap_or_else(|| panic!("{}", render_all(&d, &src)));
    let json = serde_json::to_string(&plan).unwrap();
    let back: Plan = serde_json::from_str(&json).unwrap();
    let w = &plan.workpieces[0];
    let (ShapeSpec::Mesh(m), ShapeSpec::Mesh(m_back)) = (&w.shape, &back.workpieces[0].shape) else {
        panic!("not a mesh")
    };
    // Each vertex a line of shortest round-trip digits: read back bit for bit.
    assert_eq!(m_back.mesh, m.mesh);
    assert_eq!(m_back.hash, m.hash);
    assert_eq!(m.hash, m.mesh.content_hash());
    assert_eq!(m.mesh.triangles.len(), 130);
    assert!((m.bounds[1][0] - 0.06).abs() < 1e-6, "in metres: {:?}", m.bounds);
    let (nominal, actual) = (tactus::plan::from_pose(&w.nominal), tactus::plan::from_pose(&w.actual));
    assert!((nominal.translation.vector - actual.translation.vector).norm() > 1.9e-3);
    assert!((nominal.rotation.angle_to(&actual.rotation).to_degrees() - 1.0).abs() < 1e-6);
}

/// The whiteboard wipe on the bench's dome (R 5 m) as the workpiece `whiteboard`, on a
/// `nx × ny` grid, with the workpiece clause `extra` (e.g. a collision tolerance).
fn dome_plan(nx: usize, ny: usize, extra: &str, text_after: &str) -> Plan {
    let r = tactus::cli::mesh_bench::DOME_RADIUS;
    let dome =
        tactus::cli::mesh_bench::curved_slab([0.30, 0.40, 0.02], nx, ny, &|x, y| r - (r * r - x * x - y * y).sqrt());
    let w = format!("workpiece whiteboard mesh \"dome.stl\" units m at board {{ friction 0.35{extra} }}");
    let text = BOARD.replace("WORKPIECE", &w) + text_after;
    let (p, d, src) = compile_with(&text, vec![("dome.stl".into(), binary_stl(&dome))]);
    p.unwrap_or_else(|| panic!("{}", render_all(&d, &src)))
}

/// The caching debt of issue 16: a mesh's feature edges and collision mesh are computed once
/// per mesh content, not once per consumer. Before, `tactus run` built the collision mesh
/// twice (the checker's E076 `Clearance`, then `World::new`), a REPL command once more for
/// every recompile, and every feature reference extracted the edges again. Counted by the
/// shape's own counters (not timed); the dome's grid is unique to this test, so no other
/// test shares its entry.
#[test]
fn a_mesh_is_simplified_and_its_edges_found_once_per_content() {
    let refs = "frame e1 at whiteboard.edge(1)\nframe e2 at whiteboard.edge(2)\n";
    let plan = dome_plan(23, 31, "", refs);
    let ShapeSpec::Mesh(m) = &plan.workpieces[0].shape else {
        panic!("not a mesh")
    };
    let q0 = tactus::runtime::initial_q(&plan, &plan.robot.model);
    let _world = tactus::sim::World::new(&plan, &q0, tactus::sim::SimConfig::default()).expect("world");
    let _clearance = tactus::sim::clearance::Clearance::new(&plan.tool, &plan.workpieces);
    assert_eq!(
        m.builds(),
        (1, 1),
        "(edge extractions, collision meshes) after check and World::new"
    );
    // The same script compiled again (what the REPL does for every command) shares them.
    let again = dome_plan(23, 31, "", refs);
    let ShapeSpec::Mesh(m2) = &again.workpieces[0].shape else {
        panic!("not a mesh")
    };
    let _world2 = tactus::sim::World::new(&again, &q0, tactus::sim::SimConfig::default()).expect("world");
    assert_eq!(m2.builds(), (1, 1));
    assert!(std::ptr::eq(m.collision(), m2.collision()));
    // Another tolerance is another collision mesh, the same edges' content but its own entry.
    let other = dome_plan(23, 31, "; collision tolerance 50 um", refs);
    let ShapeSpec::Mesh(m3) = &other.workpieces[0].shape else {
        panic!("not a mesh")
    };
    assert!(!std::ptr::eq(m3.collision(), m.collision()));
    assert_eq!(m3.builds().1, 1);
}

/// The seam test of item 5 on a curved part: the wipe on the dome's collision mesh, its
/// facets simplified to the default 10 µm, feels what it feels on the facets as loaded
/// (`collision tolerance 0 um`): the force RMS error within 20 %, and no spike the facets do
/// not make (largest error at most 1.2 × theirs). Measured: RMS 0.2735 N as loaded, 0.2330 N
/// simplified (3,106 of 9,886 triangles); largest 1.443 and 1.076 N (fewer seams crossed).
#[test]
fn wiping_a_dome_simplified_to_its_tolerance_feels_like_its_facets() {
    let loaded = dome_plan(60, 80, "; collision tolerance 0 um", "");
    let simplified = dome_plan(60, 80, "", "");
    let ShapeSpec::Mesh(m) = &simplified.workpieces[0].shape else {
        panic!("not a mesh")
    };
    let c = m.collision();
    assert!(
        c.mesh.triangles.len() * 3 < c.merged_triangles,
        "{} of {}",
        c.mesh.triangles.len(),
        c.merged_triangles
    );
    let (rms0, max0) = wipe_errors(&loaded, true);
    let (rms, max) = wipe_errors(&simplified, true);
    eprintln!("dome wipe: facets as loaded RMS {rms0:.4} N, max {max0:.4} N; simplified ({} triangles) RMS {rms:.4} N, max {max:.4} N", c.mesh.triangles.len());
    assert!((rms - rms0).abs() <= 0.2 * rms0, "RMS {rms:.4} vs {rms0:.4} N");
    assert!(max <= 1.2 * max0, "max {max:.4} vs {max0:.4} N");
}
