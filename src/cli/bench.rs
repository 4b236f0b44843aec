//! `tactus bench …`: performance figures, printed, never asserted.

use crate::diag::SourceFile;
use crate::number::Num;
use clap::Subcommand;
use std::time::Instant;

#[derive(Subcommand, Clone)]
pub enum Bench {
    /// Parse + check + compile a generated script; prints lines/s and MB/s.
    Parse {
        /// Lines in the generated script.
        #[arg(long, default_value_t = 10_000, value_parser = count::<1_000_000>)]
        lines: usize,
        /// Timed repetitions (the median is reported).
        #[arg(long, default_value_t = 30, value_parser = count::<1_000>)]
        runs: usize,
        /// Which script: statements repeated as a program repeats them, every statement
        /// distinct (no memo can shorten it), or both.
        #[arg(long, value_enum, default_value_t = Scripts::Both)]
        statements: Scripts,
    },
    /// IK (eq. 6) on random reachable poses, TRAC-IK protocol: success at 1e-5, mean and p99 time.
    Ik {
        /// Robot description (default: the bundled rpy6).
        #[arg(long)]
        urdf: Option<std::path::PathBuf>,
        #[arg(long)]
        tip: Option<String>,
        /// Poses to solve (1 to 1,000,000).
        #[arg(long, default_value_t = 10_000, value_parser = count::<1_000_000>)]
        poses: usize,
    },
    /// Physics step time and closed-loop real-time factor of `programs/wipe_whiteboard.tact`,
    /// and the physics step of the same wipe on a box and on a large mesh of its size.
    Sim {
        /// Closed-loop repetitions of the whole task (the median is reported).
        #[arg(long, default_value_t = 5, value_parser = count::<100>)]
        runs: usize,
        /// Triangles of the mesh workpiece (about; 1,000 to 2,000,000).
        #[arg(long, default_value_t = 100_000, value_parser = triangles)]
        triangles: usize,
        /// Only these scenes of the mesh half, comma-separated, and not the closed-loop half
        /// (for a profiler): box, loaded (the flat slab as loaded), slab (its collision
        /// mesh), dome, slab-2mm, dome-2mm (a 2 mm prediction distance for the mesh).
        #[arg(long, value_delimiter = ',', value_parser = clap::builder::PossibleValuesParser::new(super::mesh_bench::PARTS))]
        parts: Option<Vec<String>>,
        /// The mesh scenes' collision tolerance, µm (the workpiece clause `collision
        /// tolerance`; 0 keeps the curved facets as loaded; default 10).
        #[arg(long, value_parser = tolerance_um)]
        tolerance: Option<f64>,
    },
    /// Load and validate a binary STL of a large part made on the fly (in a temporary
    /// folder, removed after), and find its feature edges: median seconds.
    Mesh {
        /// Triangles of the generated part (about; 1,000 to 2,000,000).
        #[arg(long, default_value_t = 1_000_000, value_parser = triangles)]
        triangles: usize,
        /// Timed repetitions (the median is reported).
        #[arg(long, default_value_t = 3, value_parser = count::<100>)]
        runs: usize,
    },
    /// The seed's Table 1: every control law × speed × surface mismatch × force loop on the
    /// whiteboard with a realistic plant; verdicts, CSV, JSON and figures (docs/results.md).
    Policies(Box<super::policies::PoliciesArgs>),
    /// One control tick (FK + Jacobian + Λ + IK step + policy) and its parts, pinned to one
    /// core: case 1's p50/p99/p99.9/max beside a noise floor timed the same way, µs.
    Tick {
        /// Calls per law and per part (100 to 1,000,000).
        #[arg(long, default_value_t = 20_000, value_parser = count::<1_000_000>)]
        ticks: usize,
        /// Case 1's samples, each interleaved with one of the noise floor (100 to 10,000,000).
        #[arg(long, default_value_t = 200_000, value_parser = count::<10_000_000>)]
        samples: usize,
        /// The core to pin to (default: the highest this process may run on).
        #[arg(long)]
        core: Option<usize>,
    },
}

/// A count from 1 to `MAX`: the bench's loops keep a time per repetition, so the count is
/// memory (a bad count is a usage error, exit 2, not a "capacity overflow" panic).
pub fn count<const MAX: usize>(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (1..=MAX).contains(&n) => Ok(n),
        _ => Err(format!("`{s}` is not a count from 1 to {MAX}")),
    }
}

pub fn run(b: Bench) -> u8 {
    match b {
        Bench::Parse {
            lines,
            runs,
            statements,
        } => {
            // The distinct script varies a number in every statement per pass: what the
            // parser's statement memo and the checker's motion memos cannot shorten.
            let which: &[Statements] = match statements {
                Scripts::Repeated => &[Statements::Repeated],
                Scripts::Distinct => &[Statements::Distinct],
                Scripts::Both => &[Statements::Repeated, Statements::Distinct],
            };
            for s in which {
                say!("{}", parse_bench(lines, runs.max(1), *s));
            }
            0
        }
        Bench::Ik { urdf, tip, poses } => {
            let model = match &urdf {
                // A file that cannot be read is exit status 2, as for `robot` (tester round 10).
                Some(path) => super::robot::load(path, tip.as_deref()),
                None => {
                    crate::robot::RobotModel::from_urdf_str(crate::bundled::RPY6_URDF, tip.as_deref()).map_err(|e| {
                        tell!("error: the bundled rpy6 URDF: {e}");
                        1
                    })
                }
            };
            match model {
                Ok(m) => {
                    ik_bench(&m, poses.max(1));
                    0
                }
                Err(code) => code,
            }
        }
        Bench::Sim {
            runs,
            triangles,
            parts,
            tolerance,
        } => {
            if parts.is_none() {
                sim_bench(runs.max(1));
            }
            report(super::mesh_bench::sim_mesh_bench(
                triangles,
                parts.as_deref(),
                tolerance,
            ))
        }
        Bench::Mesh { triangles, runs } => report(super::mesh_bench::mesh_bench(triangles, runs.max(1))),
        Bench::Policies(args) => super::policies::run(&args),
        Bench::Tick { ticks, samples, core } => {
            tick_bench(ticks.max(100), samples.max(100), core);
            0
        }
    }
}

/// A triangle count a generated part may have (the checker's limit is 2,000,000).
/// A collision tolerance in µm, within the workpiece clause's range.
fn tolerance_um(s: &str) -> Result<f64, String> {
    let max = crate::geometry::MAX_COLLISION_TOLERANCE * 1e6;
    match s.trim_end_matches("um").trim().parse::<f64>() {
        Ok(t) if (0.0..=max).contains(&t) => Ok(t),
        _ => Err(format!("a tolerance from 0 to {max} µm")),
    }
}

fn triangles(s: &str) -> Result<usize, String> {
    match s.trim().replace('_', "").parse::<usize>() {
        Ok(n) if (1_000..=crate::geometry::MAX_TRIANGLES).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{s}` is not a triangle count from 1000 to {}",
            crate::geometry::MAX_TRIANGLES
        )),
    }
}

/// Exit status of a bench that may fail to set up its scene.
fn report(r: Result<(), String>) -> u8 {
    match r {
        Ok(()) => 0,
        Err(e) => {
            tell!("error: {e}");
            1
        }
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

/// TRAC-IK protocol: uniform random joint angles within the limits, their FK pose as the
/// target, solved from the mid-range seed.
pub fn ik_bench(m: &crate::robot::RobotModel, poses: usize) {
    use crate::robot::ik::IkOptions;
    use rand::SeedableRng;
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(42);
    let tool = nalgebra::Isometry3::identity();
    let seed = m.neutral_q();
    let opts = IkOptions::default();
    let (mut ok, mut times, mut iters) = (0usize, Vec::with_capacity(poses), 0usize);
    for _ in 0..poses {
        let q = m.random_q(&mut rng);
        let target = m.tip_pose(&q);
        let t = Instant::now();
        let r = m.inverse_kinematics(&target, &tool, seed.as_slice(), &opts);
        times.push(t.elapsed().as_secs_f64() * 1e6);
        if let Ok(s) = r {
            ok += 1;
            iters += s.iterations;
        }
    }
    times.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    say!(
        "IK on `{}` ({} joints): {poses} random reachable poses, tolerance {:e}",
        m.name,
        m.dof(),
        opts.tolerance
    );
    say!(
        "  success {:.2}% ({ok}/{poses}), mean {:.1} iterations",
        100.0 * ok as f64 / poses as f64,
        iters as f64 / ok.max(1) as f64
    );
    say!(
        "  time mean {mean:.1} µs   median {:.1} µs   p99 {:.1} µs",
        percentile(&times, 0.5),
        percentile(&times, 0.99)
    );
}

/// The anchors and goals of issue 20 (docs/performance.md), measured on the 2-core
/// development machine: MuJoCo 4.0's step of a UR5 pressing a board, and the goals.
pub mod anchor {
    /// MuJoCo's step, µs (fastest and slowest of its sitting).
    pub const MUJOCO_STEP_US: (f64, f64) = (6.2, 8.3);
    /// The physics step may take at most this multiple of MuJoCo's.
    pub const STEP_GOAL_VS_MUJOCO: f64 = 1.3;
    /// A closed-loop tick of the bundled whiteboard, µs (100× real time at 1 kHz).
    pub const TICK_GOAL_US: f64 = 10.0;
    /// The controller's case-1 tick: median and p99.9, µs.
    pub const CONTROL_MEDIAN_GOAL_US: f64 = 4.0;
    pub const CONTROL_P999_GOAL_US: f64 = 15.0;
    /// Parse + check + compile of 10,000 lines, ms.
    pub const PARSE_GOAL_MS: f64 = 15.0;
    /// Logging's share of a run, % (with the second core busy too).
    pub const LOG_GOAL_PERCENT: f64 = 10.0;
}

use super::tick_bench::{time_us3, timed_us3};

/// Median and p99 of `n` timed calls after a warm-up, µs.
fn time_us(n: usize, f: impl FnMut()) -> (f64, f64) {
    let (med, p99, _) = time_us3(n, f);
    (med, p99)
}

/// The controller of `programs/wipe_whiteboard.tact` holding the eraser on the board:
/// every law, then case 1 against the goal with its tail beside the machine's noise floor
/// (`super::tick_bench`), then the tick's parts. Pinned to one core throughout.
pub fn tick_bench(ticks: usize, samples: usize, core: Option<usize>) {
    use super::tick_bench::{calibrate_floor, tick_and_floor, whiteboard_hold, Pinned, WARM_UP};
    use crate::robot::dynamics::GRAVITY;
    let Some((mut c, st, target, measured)) = whiteboard_hold() else {
        tell!("error: the bundled rpy6 URDF does not load");
        return;
    };
    let model = c.model.clone();
    let q = st.q;
    let pinned = Pinned::to(core);
    match (&pinned.core, &pinned.error) {
        (Some(k), _) => say!("pinned to core {k} (sched_setaffinity); {WARM_UP} untimed calls before each timing"),
        (None, e) => say!(
            "not pinned ({}); {WARM_UP} untimed calls before each timing",
            e.as_deref().unwrap_or("?")
        ),
    }
    say!("rpy6, 6 DOF, {ticks} calls each (median / p99 / p99.9, µs):");
    for policy in crate::plan::Policy::ALL {
        c.set_policy(policy);
        c.reset();
        let (med, p99, p999) = time_us3(ticks, || {
            let r = c.tick(&st, &measured, &target, 1e-3);
            std::hint::black_box(&r);
        });
        say!("  tick {:<13} {med:>6.2} / {p99:>6.2} / {p999:>6.2}", policy.name());
    }
    c.set_policy(crate::plan::Policy::Case1);
    c.reset();
    let mut case1 = || {
        let r = c.tick(&st, &measured, &target, 1e-3);
        std::hint::black_box(&r);
    };
    let (rough, _, _) = time_us3(2_000, &mut case1);
    let steps = calibrate_floor(rough * 1e3);
    let (tick, floor) = tick_and_floor(samples, steps, &mut case1);
    let (timer, _, _) = time_us3(ticks, || {});
    say!("case 1, {samples} samples, each beside one of the noise floor:");
    say!("  tick         {tick}");
    say!("  noise floor  {floor}  ({steps} dependent f64 multiply-adds, no memory)");
    say!("  timer        p50 {timer:>6.3} µs (an empty call timed the same way)");
    let (own, machine) = (tick.p999 - tick.p50, floor.p999 - floor.p50);
    say!(
        "  above the median at p99.9: tick {own:.2} µs, noise floor {machine:.2} µs: {:.0} % of the tick's tail is the machine's",
        if own > 0.0 { (100.0 * machine / own).clamp(0.0, 100.0) } else { 100.0 }
    );
    say!(
        "  against the goal: median {:.2} µs = {:.2}× the goal of ≤ {} µs; p99.9 {:.2} µs = {:.2}× the goal of ≤ {} µs",
        tick.p50,
        tick.p50 / anchor::CONTROL_MEDIAN_GOAL_US,
        anchor::CONTROL_MEDIAN_GOAL_US,
        tick.p999,
        tick.p999 / anchor::CONTROL_P999_GOAL_US,
        anchor::CONTROL_P999_GOAL_US
    );
    let qs = q.as_slice();
    let (med, p99) = time_us(ticks, || {
        std::hint::black_box(model.frames(std::hint::black_box(qs)));
    });
    say!("  forward kinematics  {med:>6.2} / {p99:>6.2}");
    let f = model.frames(qs);
    let (med, p99) = time_us(ticks, || {
        std::hint::black_box(model.jacobian(&f, &c.tool));
    });
    say!("  Jacobian            {med:>6.2} / {p99:>6.2}");
    let (med, p99) = time_us(ticks, || {
        std::hint::black_box(model.crba(std::hint::black_box(&f)));
    });
    say!("  CRBA (mass matrix)  {med:>6.2} / {p99:>6.2}");
    let qd = st.qd.as_slice();
    let (med, p99) = time_us(ticks, || {
        std::hint::black_box(model.rnea(&f, qd, qd, &GRAVITY));
    });
    say!("  RNEA                {med:>6.2} / {p99:>6.2}");
    let (jac, _) = model.jacobian(&f, &c.tool);
    let (med, p99) = time_us(ticks, || {
        std::hint::black_box(crate::robot::condition::manipulability(std::hint::black_box(&jac), 6));
    });
    say!("  condition number    {med:>6.2} / {p99:>6.2}   (SVD of J: what a logged run adds to a tick)");
    let m = model.crba(&f);
    let (med, p99) = time_us(ticks, || {
        let (jac, _) = model.jacobian(&f, &c.tool);
        let m_inv = m.cholesky().map(|ch| ch.inverse());
        std::hint::black_box(m_inv.and_then(|mi| crate::robot::dynamics::task_inertia(&jac, &mi)));
    });
    say!("  Λ from M and J      {med:>6.2} / {p99:>6.2}   (M⁻¹ by Cholesky, then (J M⁻¹ Jᵀ)⁻¹)");
}

/// `bench parse --statements`: which of the two scripts to time.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scripts {
    Repeated,
    Distinct,
    Both,
}

/// Whether the bench's script repeats its statements (`move to home`, `zero sensor`, the
/// same `contact`, ten `wipe` lanes) as a hand-written program does, or varies a number in
/// each per pass so that no two statements are alike.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statements {
    Repeated,
    Distinct,
}

/// A realistic script of about `lines` lines: the usual declarations, then blocks of
/// moves, contacts and wipes with comments.
pub fn generate_script(lines: usize) -> String {
    generate_script_with(lines, Statements::Repeated)
}

/// [`generate_script`], its statements repeated or each distinct.
pub fn generate_script_with(lines: usize, statements: Statements) -> String {
    let mut s = String::from(
        "task \"generated\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
         tool eraser {\n    mass 0.15 kg\n    tcp (0, 0, 0.045) m\n    shape box (0.12, 0.05, 0.03) m\n}\n\
         frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
         workpiece whiteboard box (0.9, 1.2, 0.02) m at board { friction 0.35 }\n\
         friction 0.35\nhome = joints (0, 40, 85, 0, -35, 0) deg\n",
    );
    let mut i = 0usize;
    // Lines so far: `s` always ends with a newline, so its newlines are its lines
    // (counting `s.lines()` again after each block made the generator quadratic: 0.1 s of
    // setup for 10,000 lines, more than the parse it feeds).
    let mut n = s.matches('\n').count();
    while n < lines {
        let y = -0.25 + 0.05 * (i % 10) as f64;
        // A distinct pass differs in the last digits of each number (1e-4 of it per pass).
        let d = match statements {
            Statements::Repeated => 0.0,
            Statements::Distinct => 1e-4 * i as f64,
        };
        let block = format!(
            "// pass {i}\np{i} = pose in board (0, {y:.2}, -0.05) m\nmove to home speed {} deg/s\n\
             move linear to p{i} speed 0.25 m/s\nzero sensor\ncontact in board {{\n    approach +z speed {} m/s\n\
             \x20   until force z >= {} N within 5 s\n}}\nwipe in board {{\n    force z {} N\n    moment x 0 Nm, y 0 Nm\n\
             \x20   path line to (0, {:.2}, 0) m\n    speed {} m/s\n    policy case1\n    limit force 40 N, tilt 5 deg\n}}\n\
             retreat 0.05 m speed 0.1 m/s\n",
            Num(30.0 + d),
            Num(0.02 + d * 1e-3),
            Num(8.0 + d),
            Num(10.0 + d),
            y + 0.1,
            Num(0.5 + d * 1e-2)
        );
        n += block.matches('\n').count();
        s.push_str(&block);
        i += 1;
    }
    s
}

pub struct ParseReport {
    pub statements: Statements,
    pub lines: usize,
    pub bytes: usize,
    pub median_s: f64,
    pub min_s: f64,
    /// The process's CPU time per compile, median (every thread: the parse's halves, the
    /// check, and what rayon's idle workers spin): above the wall time when the parse runs
    /// in two halves at once. `None` without a process CPU clock.
    pub median_cpu_s: Option<f64>,
    /// Threads the parse may use: 2 for a script of
    /// [`crate::syntax::parse::PARALLEL_BYTES`] or more with more than one rayon thread,
    /// else 1 (whether the halves were joined is not observed here).
    pub threads: usize,
    pub steps: usize,
}

impl std::fmt::Display for ParseReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "parse+check+compile of {} lines ({} bytes, {} steps), {}",
            self.lines,
            self.bytes,
            self.steps,
            match self.statements {
                Statements::Repeated => "statements repeated as a program repeats them",
                Statements::Distinct => "every statement distinct (no memo can help)",
            }
        )?;
        write!(
            f,
            "  median {:.2} ms   best {:.2} ms",
            self.median_s * 1e3,
            self.min_s * 1e3
        )?;
        if let Some(cpu) = self.median_cpu_s {
            write!(f, "   CPU {:.2} ms (median, every thread)", cpu * 1e3)?;
        }
        writeln!(
            f,
            "; the parse may use {} thread{}",
            self.threads,
            if self.threads == 1 { "" } else { "s (two halves)" }
        )?;
        writeln!(
            f,
            "  {:.0} lines/s   {:.1} MB/s (median)",
            self.lines as f64 / self.median_s,
            self.bytes as f64 / self.median_s / 1e6
        )?;
        // The goal is stated for 10,000 lines; other sizes are scaled linearly.
        let goal_ms = anchor::PARSE_GOAL_MS * self.lines as f64 / 10_000.0;
        write!(
            f,
            "  against the goal: median {:.2} ms = {:.2}× the goal of ≤ {goal_ms:.1} ms ({} ms per 10,000 lines)",
            self.median_s * 1e3,
            self.median_s * 1e3 / goal_ms,
            anchor::PARSE_GOAL_MS
        )
    }
}

pub fn parse_bench(lines: usize, runs: usize, statements: Statements) -> ParseReport {
    let text = generate_script_with(lines, statements);
    let source = SourceFile::new("generated.tact", text);
    let loader = crate::bundled::loader();
    let mut times = Vec::with_capacity(runs);
    let mut cpu = Vec::with_capacity(runs);
    let mut steps = 0;
    for _ in 0..runs {
        let (t, c) = (Instant::now(), crate::log::process_cpu_time());
        let (plan, diags) = crate::plan::compile(&source, &loader);
        times.push(t.elapsed().as_secs_f64());
        if let (Some(c), Some(now)) = (c, crate::log::process_cpu_time()) {
            cpu.push(now - c);
        }
        steps = plan.map_or(0, |p| p.steps.len());
        assert!(diags.is_empty(), "the generated script must be clean");
    }
    times.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    let threads = if source.text.len() >= crate::syntax::parse::PARALLEL_BYTES {
        rayon::current_num_threads().min(2)
    } else {
        1
    };
    ParseReport {
        statements,
        lines: source.text.lines().count(),
        bytes: source.text.len(),
        median_s: times[times.len() / 2],
        min_s: times[0],
        median_cpu_s: cpu.get(cpu.len() / 2).copied(),
        threads,
        steps,
    }
}

/// Physics alone (the arm holding still under zero torque for 2,000 steps, after a settle)
/// and the whole wipe task closed loop, wall time against simulated time.
pub fn sim_bench(runs: usize) {
    use crate::plant::Plant;
    let src = SourceFile::new(crate::bundled::WIPE_WHITEBOARD_NAME, crate::bundled::WIPE_WHITEBOARD);
    let Some(plan) = crate::plan::compile(&src, &crate::bundled::loader()).0 else {
        tell!("error: the bundled program does not compile");
        return;
    };
    let model = plan.robot.model.clone();
    let q0 = crate::runtime::initial_q(&plan, &model);
    let config = crate::sim::SimConfig::default();
    if let Ok(mut world) = crate::sim::World::new(&plan, &q0, config) {
        let zero = crate::robot::dynamics::JointVector::zeros();
        // No warm-up: the timing starts from the settled arm, as it always did.
        let (med, p99, _) = timed_us3(2000, 0, || {
            world.command(&zero);
            let _ = world.next_tick();
        });
        say!(
            "physics step (rapier, {} links + compliant tool, tilt compliance {}, {} solver iteration(s)): median {med:.1} µs, p99 {p99:.1} µs",
            model.dof(),
            if config.tilt_compliance { "on" } else { "off" },
            config.solver_iterations
        );
        let (lo, hi) = anchor::MUJOCO_STEP_US;
        say!(
            "  against MuJoCo's {lo}–{hi} µs step: {:.2}–{:.2}× (goal ≤ {}×, ≤ {:.1} µs)",
            med / hi,
            med / lo,
            anchor::STEP_GOAL_VS_MUJOCO,
            anchor::STEP_GOAL_VS_MUJOCO * lo
        );
    }
    let mut rtf = Vec::new();
    let mut simulated = 0.0;
    for _ in 0..runs {
        let t = Instant::now();
        match crate::runtime::run(&plan, crate::runtime::RunOptions::default()) {
            Ok(summary) => {
                let wall = t.elapsed().as_secs_f64();
                simulated = summary.duration;
                rtf.push(summary.duration / wall);
            }
            Err(e) => {
                tell!("error: {e}");
                return;
            }
        }
    }
    rtf.sort_by(f64::total_cmp);
    let ticks = (simulated / config.dt).round();
    let per_tick = 1e6 / (percentile(&rtf, 0.5) / config.dt);
    say!(
        "closed loop, wipe_whiteboard.tact: {simulated:.2} s simulated ({ticks} ticks), real-time factor median {:.1}× (best {:.1}×), {per_tick:.1} µs per tick",
        percentile(&rtf, 0.5),
        rtf[rtf.len() - 1],
    );
    let goal_rtf = 1e6 * config.dt / anchor::TICK_GOAL_US;
    say!(
        "  against the goal of ≥ {goal_rtf:.0}× (≤ {} µs per tick): {:.2}× the goal's time per tick; MuJoCo with a C controller ≈ 6–8 µs per step",
        anchor::TICK_GOAL_US,
        per_tick / anchor::TICK_GOAL_US
    );
    options_bench(&plan, runs, percentile(&rtf, 0.5));
    super::log_bench::log_bench(&plan, runs);
}

/// rapier settings a 1 kHz arm-and-tool scene might not need, each measured on the same
/// closed loop and not used by any run: the time per tick against the default's, and
/// whether the run's summary stays the same (an option that moves it would move goldens).
fn options_bench(plan: &crate::plan::Plan, runs: usize, default_rtf: f64) {
    let base = crate::runtime::RunOptions::default();
    let Ok(reference) = crate::runtime::run(plan, base) else {
        return;
    };
    let reference = serde_json::to_string(&reference).unwrap_or_default();
    let options: [(&str, crate::sim::SimConfig); 2] = [
        (
            "CCD off (max_ccd_substeps = 0)",
            crate::sim::SimConfig { ccd: false, ..base.sim },
        ),
        (
            "no stabilization iteration",
            crate::sim::SimConfig {
                stabilization_iterations: 0,
                ..base.sim
            },
        ),
    ];
    let default_us = 1e6 * base.sim.dt / default_rtf;
    for (name, sim) in options {
        let options = crate::runtime::RunOptions { sim, ..base };
        let mut rtf = Vec::new();
        let mut same = true;
        for _ in 0..runs {
            let t = Instant::now();
            match crate::runtime::run(plan, options) {
                Ok(summary) => {
                    rtf.push(summary.duration / t.elapsed().as_secs_f64());
                    same &= serde_json::to_string(&summary).unwrap_or_default() == reference;
                }
                Err(e) => {
                    tell!("error: {e}");
                    return;
                }
            }
        }
        rtf.sort_by(f64::total_cmp);
        let us = 1e6 * base.sim.dt / percentile(&rtf, 0.5);
        say!(
            "  measured, not used: {name}: {us:.1} µs per tick ({:+.1} % against {default_us:.1}), summary {}",
            100.0 * (us / default_us - 1.0),
            if same { "byte-identical" } else { "changed" }
        );
    }
}
