//! `tactus bench mesh` and the mesh half of `tactus bench sim` (issue 16, "Performance"):
//! load and validate a large binary STL, find its feature edges, and step the physics with a
//! large mesh workpiece beside the same scene with a box. The meshes are made on the fly (a
//! slab whose every face is a fine grid, as CAD exports a remeshed part): the big STL is
//! written to a temporary folder and removed, never committed.

use crate::plant::{Observer, Plant};
use std::time::Instant;

/// The whiteboard validation scene (the seam test of tests/it/mesh.rs uses it too): the
/// eraser wiping 0.2 m at 10 N on a 0.30 × 0.40 × 0.02 m board, `WORKPIECE` the board.
pub const BOARD: &str = r#"task "bench"
robot rpy6 from "robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m; compliance stiffness 20000 N/m damping 200 Ns/m }
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
WORKPIECE
friction 0.35
home = joints (0, 40, 85, 0, -35, 0) deg
start = pose in board (0, -0.10, -0.02) m
move to home speed 30 deg/s
move linear to start speed 0.1 m/s
zero sensor
contact in board { approach +z speed 0.02 m/s; until force z >= 5 N within 5 s }
wipe in board { force z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, 0.10, 0) m; speed 0.1 m/s; accel 1 m/s^2 }
"#;

/// The board's size, m: the slab stands for it.
const SLAB: [f64; 3] = [0.30, 0.40, 0.02];

/// A closed slab `[-a, a] × [-b, b] × [0, depth]` (m) whose top and bottom are grids of
/// `nx × ny` rectangles and whose sides are one row, each rectangle split along a diagonal
/// (alternating), wound outward; z = 0 is the face a tool presses on, as on the box.
/// `4 nx ny + 4 (nx + ny)` triangles.
pub fn tessellated_slab(size: [f64; 3], nx: usize, ny: usize) -> Vec<[[f64; 3]; 3]> {
    curved_slab(size, nx, ny, &|_, _| 0.0)
}

/// [`tessellated_slab`] with the pressed face at `z = sag(x, y)` instead of 0 (a dome for
/// `sag = R − √(R² − x² − y²)`); the far face stays flat at z = depth and the sides stay
/// planar, their top edge following the sag.
pub fn curved_slab(size: [f64; 3], nx: usize, ny: usize, sag: &dyn Fn(f64, f64) -> f64) -> Vec<[[f64; 3]; 3]> {
    let (a, b, depth) = (0.5 * size[0], 0.5 * size[1], size[2]);
    // A side's row: s = 0 on the pressed face's edge, 1 on the far face's.
    let side_z = |x: f64, y: f64, s: f64| if s < 0.5 { sag(x, y) } else { depth };
    let xs: Vec<f64> = (0..=nx).map(|i| -a + 2.0 * a * i as f64 / nx as f64).collect();
    let ys: Vec<f64> = (0..=ny).map(|j| -b + 2.0 * b * j as f64 / ny as f64).collect();
    let zs = [0.0, 1.0];
    let mut tris = Vec::with_capacity(4 * nx * ny + 4 * (nx + ny));
    let mut grid = |us: &[f64], vs: &[f64], f: &dyn Fn(f64, f64) -> [f64; 3], outward: [f64; 3]| {
        for i in 0..us.len() - 1 {
            for j in 0..vs.len() - 1 {
                let p = [
                    f(us[i], vs[j]),
                    f(us[i + 1], vs[j]),
                    f(us[i + 1], vs[j + 1]),
                    f(us[i], vs[j + 1]),
                ];
                let pair = if (i + j) % 2 == 0 {
                    [[p[0], p[1], p[2]], [p[0], p[2], p[3]]]
                } else {
                    [[p[0], p[1], p[3]], [p[1], p[2], p[3]]]
                };
                for t in pair {
                    let e1 = [t[1][0] - t[0][0], t[1][1] - t[0][1], t[1][2] - t[0][2]];
                    let e2 = [t[2][0] - t[0][0], t[2][1] - t[0][1], t[2][2] - t[0][2]];
                    let n = [
                        e1[1] * e2[2] - e1[2] * e2[1],
                        e1[2] * e2[0] - e1[0] * e2[2],
                        e1[0] * e2[1] - e1[1] * e2[0],
                    ];
                    let d = n[0] * outward[0] + n[1] * outward[1] + n[2] * outward[2];
                    tris.push(if d > 0.0 { t } else { [t[0], t[2], t[1]] });
                }
            }
        }
    };
    grid(&xs, &ys, &|x, y| [x, y, sag(x, y)], [0.0, 0.0, -1.0]);
    grid(&xs, &ys, &|x, y| [x, y, depth], [0.0, 0.0, 1.0]);
    grid(&xs, &zs, &|x, s| [x, -b, side_z(x, -b, s)], [0.0, -1.0, 0.0]);
    grid(&xs, &zs, &|x, s| [x, b, side_z(x, b, s)], [0.0, 1.0, 0.0]);
    grid(&ys, &zs, &|y, s| [-a, y, side_z(-a, y, s)], [-1.0, 0.0, 0.0]);
    grid(&ys, &zs, &|y, s| [a, y, side_z(a, y, s)], [1.0, 0.0, 0.0]);
    tris
}

/// Binary STL of the triangles (f32, as CAD exports; zero normals, which readers recompute).
pub fn binary_stl(tris: &[[[f64; 3]; 3]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * tris.len());
    out.extend([b' '; 80]);
    out.extend(u32::try_from(tris.len()).unwrap_or(u32::MAX).to_le_bytes());
    for t in tris {
        out.extend([0u8; 12]);
        for v in t {
            for x in v {
                out.extend((*x as f32).to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

/// A grid of about `triangles`, and no more, on the slab (rectangles about as wide as long):
/// `--triangles 2000000`, which the option allows, had made 2,003,280, over the loader's
/// limit (tester round 10).
fn slab_grid(triangles: usize) -> (usize, usize) {
    let ratio = SLAB[1] / SLAB[0];
    let count = |nx: usize, ny: usize| 4 * nx * ny + 4 * (nx + ny);
    let grid = |nx: usize| (nx.max(1), ((nx as f64 * ratio).round() as usize).max(1));
    let mut nx = (triangles as f64 / 4.0 / ratio).sqrt().round() as usize;
    while nx > 1 && count(grid(nx).0, grid(nx).1) > triangles {
        nx -= 1;
    }
    grid(nx)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Load and validate (read, parse, weld, clean, orient: what `tactus check` does to a mesh)
/// and find the feature edges of a binary STL of about `triangles` triangles, `runs` times.
pub fn mesh_bench(triangles: usize, runs: usize) -> Result<(), String> {
    let (nx, ny) = slab_grid(triangles);
    let stl = binary_stl(&tessellated_slab(SLAB, nx, ny));
    let dir = std::env::temp_dir().join(format!("tactus-bench-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("slab.stl");
    let written = std::fs::write(&path, &stl).map_err(|e| format!("{}: {e}", path.display()));
    let result = written.and_then(|()| time_mesh(&path, runs));
    let _ = std::fs::remove_dir_all(&dir);
    let (n, edges, load, extract) = result?;
    say!(
        "mesh: binary STL of {n} triangles ({:.1} MB, a {nx} × {ny} grid on each face of a slab), {runs} run(s)",
        stl.len() as f64 / 1e6
    );
    say!("  load and validate (read, parse, weld, orient): median {load:.3} s (goal ≤ 1 s)");
    say!("  feature edges at 30°: {edges} edges, median {extract:.3} s (goal ≤ 1 s)");
    Ok(())
}

/// Triangles kept, feature edges, and the median load and edge times, s.
fn time_mesh(path: &std::path::Path, runs: usize) -> Result<(usize, usize, f64, f64), String> {
    let (mut loads, mut extracts) = (Vec::new(), Vec::new());
    let (mut n, mut edges) = (0, 0);
    for _ in 0..runs {
        let t = Instant::now();
        let bytes = crate::io::read_capped(path, crate::geometry::MAX_MESH_BYTES).map_err(|e| e.reason)?;
        let (mesh, _repairs) = crate::geometry::load(&bytes, "slab.stl").map_err(|e| e.to_string())?;
        loads.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        edges = crate::geometry::feature_edges(&mesh, crate::geometry::DEFAULT_SHARP_DEG).len();
        extracts.push(t.elapsed().as_secs_f64());
        n = mesh.triangles.len();
    }
    Ok((n, edges, median(loads), median(extracts)))
}

/// The physics plant with each step timed, and whether the tool touched after it.
struct Timed {
    world: crate::sim::World,
    steps: Vec<(f64, bool)>,
}

impl Plant for Timed {
    type Error = crate::sim::SimError;
    fn reading(&self) -> crate::plant::ArmReading {
        self.world.reading()
    }
    fn time(&self) -> f64 {
        self.world.time()
    }
    fn period(&self) -> f64 {
        self.world.period()
    }
    fn command(&mut self, tau: &crate::robot::dynamics::JointVector) {
        self.world.command(tau);
    }
    fn next_tick(&mut self) -> Result<(), Self::Error> {
        let t = Instant::now();
        let r = self.world.next_tick();
        let dt = t.elapsed().as_secs_f64() * 1e6;
        self.steps.push((dt, self.world.contact().touching()));
        r
    }
    fn observer(&self) -> Option<&dyn Observer> {
        Some(&self.world)
    }
    fn sensor_sequence(&self) -> Option<u64> {
        self.world.sensor_sequence()
    }
    fn cycle_time(&self) -> Option<f64> {
        self.world.cycle_time()
    }
    fn engage_brakes(&mut self) {
        self.world.engage_brakes();
    }
}

/// One scene of the mesh half: its wipe's median physics step out of and in contact, µs, the
/// wipe's force RMS error, N, and the ticks run.
struct Stepped {
    free: f64,
    touching: f64,
    rms: f64,
    ticks: usize,
}

/// The whole wipe of `plan` with each physics step timed; the mesh as its collision mesh or
/// as loaded, with rapier's prediction distance or a smaller one for the mesh.
fn step_times(plan: &crate::plan::Plan, merge: bool, prediction: Option<f64>) -> Result<Stepped, String> {
    let mut options = crate::runtime::RunOptions::default();
    options.sim.merge_flat_regions = merge;
    options.sim.mesh_prediction_distance = prediction;
    let q0 = crate::runtime::initial_q(plan, &plan.robot.model);
    let world = crate::sim::World::new(plan, &q0, options.sim).map_err(|e| e.to_string())?;
    let mut session = crate::runtime::Session::new(
        plan,
        Timed {
            world,
            steps: Vec::new(),
        },
        options,
    );
    session.steps(&plan.steps).map_err(|s| s.diagnostic().message)?;
    let rms = session
        .reports()
        .iter()
        .find_map(|r| r.metrics.as_ref())
        .map_or(f64::NAN, |m| m.rms_error());
    let steps = &session.plant().steps;
    Ok(Stepped {
        free: median(steps.iter().filter(|s| !s.1).map(|s| s.0).collect()),
        touching: median(steps.iter().filter(|s| s.1).map(|s| s.0).collect()),
        rms,
        ticks: steps.len(),
    })
}

/// Radius of the bench's curved part, m: a dome so shallow that the whiteboard wipe runs on
/// it unchanged (1 mm of sag and 1.1° of slope at the path's ends), yet its facets on the
/// 100 k grid are 4.4e-4 rad apart, four times the flat-region angle: nothing merges.
pub const DOME_RADIUS: f64 = 5.0;

/// The prediction distance tried for the mesh alone in the `-2mm` scenes, m.
const MESH_PREDICTION: f64 = 0.002;

/// The mesh half's scenes: the box, the gridded flat slab as loaded and as its collision
/// mesh, the gridded dome (curved: nothing merges), and the last two with a 2 mm prediction
/// distance for the mesh.
pub(super) const PARTS: [&str; 6] = ["box", "loaded", "slab", "dome", "slab-2mm", "dome-2mm"];

/// The wipe on the box and on meshes of its size of about `triangles` triangles (the
/// scenes of [`PARTS`], or only `parts`), the meshes' collision tolerance `tolerance` µm
/// (the default when `None`): the physics step's median time in and out of contact (the
/// goal: the mesh's ≤ 1.5× the box's).
pub fn sim_mesh_bench(triangles: usize, parts: Option<&[String]>, tolerance: Option<f64>) -> Result<(), String> {
    if let Some(bad) = parts.into_iter().flatten().find(|p| !PARTS.contains(&p.as_str())) {
        return Err(format!("no scene `{bad}`: the scenes are {}", PARTS.join(", ")));
    }
    let wanted = |name: &str| parts.is_none_or(|p| p.iter().any(|q| q == name));
    let compile = |workpiece: &str, loader: &crate::plan::MemoryLoader| {
        let src = crate::diag::SourceFile::new("bench.tact", BOARD.replace("WORKPIECE", workpiece));
        let (plan, diags) = crate::plan::compile(&src, loader);
        plan.ok_or_else(|| crate::diag::render_all(&diags, &src))
    };
    let (nx, ny) = slab_grid(triangles);
    let slab = tessellated_slab(SLAB, nx, ny);
    let r = DOME_RADIUS;
    let dome = curved_slab(SLAB, nx, ny, &|x, y| r - (r * r - x * x - y * y).sqrt());
    let loader = crate::bundled::loader()
        .with_bytes("slab.stl", binary_stl(&slab))
        .with_bytes("dome.stl", binary_stl(&dome));
    // The workpiece's collision tolerance, µm (the default when not given).
    let clause = tolerance.map_or(String::new(), |t| format!("; collision tolerance {t} um"));
    let part = |file: &str| {
        compile(
            &format!("workpiece whiteboard mesh \"{file}\" units m at board {{ friction 0.35{clause} }}"),
            &loader,
        )
    };
    // The collision mesh's size and the time to build it (each `World::new` and each
    // `tactus check` builds it once).
    let collision = |plan: &crate::plan::Plan| -> String {
        let Some(crate::plan::ShapeSpec::Mesh(m)) = plan.workpieces.first().map(|w| &w.shape) else {
            return String::new();
        };
        // Built again here to time it (the plan's own was built once, by the check).
        let t = Instant::now();
        let c = crate::geometry::collision_within(&m.mesh, m.sharp_deg, m.collision_tolerance);
        format!(
            "{} triangles ({} with flat faces merged; {:.1} µm from the mesh), built in {:.0} ms",
            c.mesh.triangles.len(),
            c.merged_triangles,
            c.deviation * 1e6,
            t.elapsed().as_secs_f64() * 1e3
        )
    };
    say!(
        "physics step, the whiteboard wipe (0.2 m at 10 N) on a box and on {}-triangle meshes of its size (dome: R {r} m):",
        slab.len()
    );
    let board = compile(
        "workpiece whiteboard box (0.30, 0.40, 0.02) m at board { friction 0.35 }",
        &loader,
    )?;
    let b = step_times(&board, true, None)?;
    say!(
        "  box: out of contact {:.1} µs, in contact {:.1} µs, force RMS error {:.4} N ({} ticks)",
        b.free,
        b.touching,
        b.rms,
        b.ticks
    );
    for name in &PARTS[1..] {
        if !wanted(name) {
            continue;
        }
        let plan = part(if name.starts_with("dome") {
            "dome.stl"
        } else {
            "slab.stl"
        })?;
        let merge = *name != "loaded";
        let prediction = name.ends_with("-2mm").then_some(MESH_PREDICTION);
        let m = step_times(&plan, merge, prediction)?;
        let shape = if merge {
            collision(&plan)
        } else {
            "as loaded".to_string()
        };
        say!(
            "  {name} ({shape}): out of contact {:.1} µs ({:.2}×), in contact {:.1} µs ({:.2}×; goal ≤ 1.5×), force RMS error {:.4} N ({} ticks)",
            m.free,
            m.free / b.free,
            m.touching,
            m.touching / b.touching,
            m.rms,
            m.ticks
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    /// The slab never has more triangles than asked (so every count the option allows
    /// loads), and not many fewer.
    #[test]
    fn the_slab_has_at_most_the_triangles_asked_for() {
        for n in [
            1_000,
            10_000,
            101_564,
            1_000_000,
            1_995_000,
            crate::geometry::MAX_TRIANGLES,
        ] {
            let (nx, ny) = super::slab_grid(n);
            let made = 4 * nx * ny + 4 * (nx + ny);
            // The grid's steps are coarse at a thousand triangles.
            let least = if n < 10_000 { 0.85 } else { 0.98 };
            assert!(made <= n && made as f64 >= least * n as f64, "{n}: {made}");
        }
    }
}
