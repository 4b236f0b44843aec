//! `tactus bench policies`: the policy sweep (src/bench, docs/results.md) from the command
//! line — the whole grid in parallel, one cell (`--cell`), the cells as commands for a batch
//! engine (`--list-cells`), or the merge of cells run elsewhere (`--collect`).

use super::{EXIT_FAILED, EXIT_OK, EXIT_USAGE};
use crate::bench::grid::{self, Cell, Friction, Grid, Mismatch, Realism, Scene};
use crate::bench::{report, run_cells};
use crate::plan::{ForceLoop, Policy};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Clone, Debug)]
#[command(after_help = "Examples:\n  tactus bench policies --quick --out bench-quick\n  \
tactus bench policies --out results            # the seed's Table 1: 288 cells × 5 seeds\n  \
tactus bench policies --suite beyond --out beyond\n  \
tactus bench policies --suite ablation --out ablation   # the factorial design of the law's ingredients\n  \
tactus bench policies --cell ID --out DIR --window 0.9,1.1   # one cell's torques and moments around an event\n  \
tactus bench policies --list-cells --out results | parallel\n  \
tactus bench policies --collect results\n\n\
Verdicts, metrics and scene: docs/results.md. Exit status: 0 done, 2 bad usage or an unwritable folder.")]
pub struct PoliciesArgs {
    /// The preset grid: `seed` (every named law × 0.1–1.0 m/s × 4 surfaces × 2 force loops),
    /// `beyond` (other contacts, sensed friction, motion stiffness 4–16 Hz), `ablation` (the
    /// factorial design of the law's ingredients on the seed's board at 0.2 and 1.0 m/s),
    /// `quick` (every named law at 0.2 and 1.0 m/s). Every cell runs `--seeds` noise seeds.
    #[arg(long, default_value = "seed", value_parser = ["seed", "beyond", "ablation", "quick"])]
    pub suite: String,
    /// Same as `--suite quick`: every named law at 0.2 and 1.0 m/s, 1° + 2 mm board, damped loop.
    #[arg(long)]
    pub quick: bool,
    /// Path speeds, m/s (overrides the suite's).
    #[arg(long, value_delimiter = ',', value_parser = parse_speed)]
    pub speeds: Option<Vec<f64>>,
    /// Control laws (overrides the suite's): the named ones (`tactus run --help`) or law_… points.
    #[arg(long, value_delimiter = ',', value_parser = super::parse_policy)]
    pub policies: Option<Vec<Policy>>,
    /// Surface mismatches: exact, tilt1off2, tilt1, tilt2, tilt2off2.
    #[arg(long, value_delimiter = ',', value_parser = parse_mismatch)]
    pub mismatch: Option<Vec<Mismatch>>,
    /// Force loops: damped, literal.
    #[arg(long, value_delimiter = ',', value_parser = parse_loop)]
    pub loops: Option<Vec<ForceLoop>>,
    /// Scenes: whiteboard, horizontal, ball, edge.
    #[arg(long, value_delimiter = ',', value_parser = parse_scene)]
    pub scenes: Option<Vec<Scene>>,
    /// Friction compensation: fixed, sensor.
    #[arg(long, value_delimiter = ',', value_parser = parse_friction)]
    pub friction: Option<Vec<Friction>>,
    /// Motion-loop natural frequencies, Hz (translation; rotation at twice it), or `default`.
    #[arg(long, value_delimiter = ',', value_parser = parse_hz)]
    pub stiffness_hz: Option<Vec<Option<f64>>>,
    /// Parts of the plant made ideal: sensor, model, friction.
    #[arg(long, value_delimiter = ',', value_parser = ["sensor", "model", "friction"])]
    pub ideal: Vec<String>,
    /// The first seed of the sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Noise seeds per cell (`--seed` … `--seed` + N − 1); the tables print the mean and
    /// the range over them and count the seeds completed.
    #[arg(long, default_value_t = grid::DEFAULT_SEEDS, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub seeds: u64,
    /// With `--cell`: keep every tick and draw `mechanism-ID` (torques, moments, force,
    /// tilt) from A to B seconds after the hybrid step's first tick.
    #[arg(long, value_name = "A,B", requires = "cell", value_parser = parse_window)]
    pub window: Option<(f64, f64)>,
    /// Write results.json, results.csv, the figures (SVG, PNG) and every cell's script here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads, 1 to 256 [default: one per core].
    #[arg(long, value_parser = super::bench::count::<256>)]
    pub threads: Option<usize>,
    /// Print one self-contained command per cell (for GNU parallel, a Slurm array, a
    /// Kubernetes indexed Job) instead of running.
    #[arg(long, conflicts_with_all = ["cell", "collect"])]
    pub list_cells: bool,
    /// Run only the cell with this id; its result goes to OUT/cells/ID.json.
    #[arg(long, value_name = "ID", requires = "out", conflicts_with = "collect")]
    pub cell: Option<String>,
    /// Merge DIR/cells/*.json (from `--cell` runs) into the table and DIR's outputs.
    #[arg(long, value_name = "DIR")]
    pub collect: Option<PathBuf>,
}

fn parse_speed(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a speed in m/s"))?;
    if v.is_finite() && v > 0.0 && v <= 2.0 {
        Ok(v)
    } else {
        Err(format!("speed {s} m/s is outside (0, 2] m/s"))
    }
}

fn pick<T: Copy>(s: &str, names: &[(&str, T)]) -> Result<T, String> {
    names
        .iter()
        .find(|(n, _)| *n == s.trim())
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let all: Vec<&str> = names.iter().map(|(n, _)| *n).collect();
            format!("`{s}` is not one of {}", all.join(", "))
        })
}

fn parse_mismatch(s: &str) -> Result<Mismatch, String> {
    pick(
        s,
        &[
            ("exact", Mismatch::Exact),
            ("tilt1off2", Mismatch::Tilt1Offset2),
            ("tilt1", Mismatch::Tilt1),
            ("tilt2", Mismatch::Tilt2),
            ("tilt2off2", Mismatch::Tilt2Offset2),
        ],
    )
}

fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let bad = || format!("`{s}` is not a window A,B in seconds (0 ≤ A < B)");
    let (a, b) = s.split_once(',').ok_or_else(bad)?;
    let (a, b): (f64, f64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if a.is_finite() && b.is_finite() && 0.0 <= a && a < b {
        Ok((a, b))
    } else {
        Err(bad())
    }
}

fn parse_loop(s: &str) -> Result<ForceLoop, String> {
    pick(s, &[("damped", ForceLoop::Damped), ("literal", ForceLoop::Literal)])
}

fn parse_scene(s: &str) -> Result<Scene, String> {
    pick(
        s,
        &[
            ("whiteboard", Scene::Whiteboard),
            ("horizontal", Scene::Horizontal),
            ("ball", Scene::Ball),
            ("edge", Scene::Edge),
        ],
    )
}

fn parse_friction(s: &str) -> Result<Friction, String> {
    pick(s, &[("fixed", Friction::Fixed), ("sensor", Friction::Sensor)])
}

fn parse_hz(s: &str) -> Result<Option<f64>, String> {
    if s.trim() == "default" {
        return Ok(None);
    }
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a frequency in Hz"))?;
    if v.is_finite() && (0.5..=50.0).contains(&v) {
        Ok(Some(v))
    } else {
        Err(format!("{s} Hz is outside 0.5–50 Hz"))
    }
}

impl PoliciesArgs {
    /// The grid these flags describe.
    pub fn grid(&self) -> Grid {
        let mut g = match (self.quick, self.suite.as_str()) {
            (true, _) | (_, "quick") => Grid::quick(),
            (_, "beyond") => Grid::beyond(),
            (_, "ablation") => Grid::ablation(),
            _ => Grid::seed_table(),
        };
        if let Some(v) = &self.speeds {
            g.speeds = v.clone();
        }
        if let Some(v) = &self.policies {
            g.policies = v.clone();
        }
        if let Some(v) = &self.mismatch {
            g.mismatches = v.clone();
        }
        if let Some(v) = &self.loops {
            g.loops = v.clone();
        }
        if let Some(v) = &self.scenes {
            g.scenes = v.clone();
        }
        if let Some(v) = &self.friction {
            g.frictions = v.clone();
        }
        if let Some(v) = &self.stiffness_hz {
            g.motion_hz = v.clone();
        }
        g.realism = Realism {
            sensor: !self.ideal.iter().any(|p| p == "sensor"),
            model: !self.ideal.iter().any(|p| p == "model"),
            friction: !self.ideal.iter().any(|p| p == "friction"),
        };
        g.seed = self.seed;
        g.seeds = self.seeds;
        g
    }
}

/// The flags that name `g` exactly, so a printed command does not depend on the presets.
fn grid_flags(g: &Grid) -> String {
    let join = |v: Vec<String>| v.join(",");
    let mut f = format!(
        "--scenes {} --policies {} --speeds {} --mismatch {} --loops {} --friction {} --stiffness-hz {}",
        join(g.scenes.iter().map(|s| grid::scene_name(*s).to_string()).collect()),
        join(g.policies.iter().map(|p| p.name().to_string()).collect()),
        join(g.speeds.iter().map(|s| s.to_string()).collect()),
        join(
            g.mismatches
                .iter()
                .map(|m| grid::mismatch_name(*m).to_string())
                .collect()
        ),
        join(g.loops.iter().map(|l| grid::loop_name(*l).to_string()).collect()),
        join(
            g.frictions
                .iter()
                .map(|f| grid::friction_name(*f).to_string())
                .collect()
        ),
        join(
            g.motion_hz
                .iter()
                .map(|h| h.map_or("default".to_string(), |v| v.to_string()))
                .collect()
        ),
    );
    let ideal: Vec<&str> = [
        (g.realism.sensor, "sensor"),
        (g.realism.model, "model"),
        (g.realism.friction, "friction"),
    ]
    .iter()
    .filter(|(on, _)| !on)
    .map(|(_, n)| *n)
    .collect();
    if !ideal.is_empty() {
        f.push_str(&format!(" --ideal {}", ideal.join(",")));
    }
    if g.seed != 0 {
        f.push_str(&format!(" --seed {}", g.seed));
    }
    f.push_str(&format!(" --seeds {}", g.seeds));
    f
}

pub fn run(args: &PoliciesArgs) -> u8 {
    if let Some(dir) = &args.collect {
        return collect(dir);
    }
    // The seeds run `--seed` … `--seed` + N − 1: past u64's end they had wrapped round to 0
    // (tester round 10), and a debug build would panic.
    if args.seed.checked_add(args.seeds.saturating_sub(1)).is_none() {
        tell!(
            "error: --seed {} --seeds {} runs past the last seed {}; give a smaller --seed",
            args.seed,
            args.seeds,
            u64::MAX
        );
        return EXIT_USAGE;
    }
    let grid = args.grid();
    let mut cells = grid.cells();
    // A value given twice (`--speeds 0.2,0.2`) would run one cell twice and count it as two
    // seeds' worth (a tester's table said 2/2 for one cell).
    let mut ids = std::collections::HashSet::new();
    if let Some(twice) = cells.iter().map(|c| c.id()).find(|id| !ids.insert(id.clone())) {
        tell!("error: the grid has the cell `{twice}` twice: a value is given twice in --speeds, --policies, --mismatch, --loops, --scenes, --friction or --stiffness-hz");
        return EXIT_USAGE;
    }
    if args.list_cells {
        let out = args.out.as_deref().unwrap_or(Path::new("bench-policies"));
        let flags = grid_flags(&grid);
        for c in &cells {
            say!(
                "tactus bench policies {flags} --cell {} --out {}",
                c.id(),
                out.display()
            );
        }
        return EXIT_OK;
    }
    if let Some(id) = &args.cell {
        cells.retain(|c| c.id() == *id);
        if cells.is_empty() {
            tell!("error: no cell `{id}` in this grid (`--list-cells` prints the ids)");
            return EXIT_USAGE;
        }
    }
    if cells.is_empty() {
        tell!("error: the grid is empty");
        return EXIT_USAGE;
    }
    // The output folder is made and tried before the cells run (a tester's `--out
    // /proc/nope` ran every cell first).
    if let Some(out) = &args.out {
        if let Err(e) = crate::io::writable_folder(out) {
            tell!("error: --out `{}`: {}", out.display(), e.reason);
            return EXIT_USAGE;
        }
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let bar = progress_bar(cells.len());
    let start = Instant::now();
    let outcome = run_cells(&cells, args.threads, args.window.is_some(), &|| {
        if let Some(b) = &bar {
            b.inc(1);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let done = match outcome {
        Ok(d) => d,
        Err(e) => {
            tell!("error: {e}");
            return EXIT_FAILED;
        }
    };
    let wall = start.elapsed().as_secs_f64();
    let traces: Vec<(Cell, Vec<crate::bench::probe::Trace>)> = done
        .iter()
        .filter(|(_, t)| !t.is_empty())
        .map(|(r, t)| (r.cell, t.clone()))
        .collect();
    let cells: Vec<_> = done.into_iter().map(|(r, _)| r).collect();
    let results = report::Results {
        command: format!("tactus bench policies {}", grid_flags(&grid)),
        threads,
        wall_time: wall,
        aggregates: report::aggregate(&cells),
        cells,
    };
    print_tables(&results.cells);
    say!(
        "\n{} cells in {wall:.1} s wall on {threads} thread(s); plant: {}",
        results.cells.len(),
        plant_text(grid.realism)
    );
    match crate::bench::equal_footing() {
        Ok(text) => say!("{text}"),
        Err(e) => tell!("warning: the equal-footing gains could not be computed: {e}"),
    }
    let Some(out) = &args.out else { return EXIT_OK };
    if args.cell.is_some() {
        return write_cell(out, &results, &traces, args.window);
    }
    match crate::bench::write_outputs(out, &results, &traces) {
        Ok(files) => {
            tell!(
                "wrote {} files into `{}`",
                files.len() + results.cells.len(),
                out.display()
            );
            EXIT_OK
        }
        Err(e) => {
            tell!("error: {e}");
            EXIT_USAGE
        }
    }
}

/// The tables of a sweep: per group a row per law; for an ablation also every law with
/// its switches and the effect of each ingredient.
fn print_tables(cells: &[crate::bench::cell::CellResult]) {
    say!("{}", report::table(cells).trim_end());
    if crate::bench::ablation::is_ablation(cells) {
        say!("{}", crate::bench::ablation::laws_table(cells).trim_end());
        say!(
            "{}",
            crate::bench::ablation::effects_table(&crate::bench::ablation::effects(cells)).trim_end()
        );
    }
}

fn plant_text(r: Realism) -> String {
    format!(
        "sensor {}, model {}, controller μ {}",
        if r.sensor {
            "realistic (transmitted wrench, 1 tick late, noise, bias)"
        } else {
            "ideal"
        },
        if r.model { "±5 % masses" } else { "exact" },
        if r.friction {
            "0.30 on a 0.35 board"
        } else {
            "0.35 (exact)"
        }
    )
}

fn progress_bar(n: usize) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(n as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template("cells {pos}/{len} {wide_bar} {elapsed} (eta {eta})") {
        bar.set_style(style);
    }
    Some(bar)
}

/// `--cell ID --out DIR`: the cell's result (and its series, if traced) under DIR/cells;
/// with `--window`, its mechanism figure in DIR.
fn write_cell(
    out: &Path,
    results: &report::Results,
    traces: &[(Cell, Vec<crate::bench::probe::Trace>)],
    window: Option<(f64, f64)>,
) -> u8 {
    let dir = out.join("cells");
    if let Err(e) = crate::io::output_folder(&dir) {
        tell!("error: cannot create `{}`: {e}", dir.display());
        return EXIT_USAGE;
    }
    for r in &results.cells {
        if let Err(e) = report::write_json(&dir.join(format!("{}.json", r.cell.id())), r) {
            tell!("error: {e}");
            return EXIT_USAGE;
        }
    }
    for (c, t) in traces {
        if let Err(e) = report::write_json(&dir.join(format!("{}.trace", c.id())), t) {
            tell!("error: {e}");
            return EXIT_USAGE;
        }
        if let Some(w) = window {
            let r = results.cells.iter().find(|r| r.cell == *c);
            let subtitle = format!(
                "{}; {}{}; tactus bench policies --cell {} --out DIR --window {},{}",
                crate::bench::grid::policy_label(c.policy),
                r.map_or("", |r| r.verdict.name()),
                r.and_then(|r| r.stop.as_deref())
                    .map_or(String::new(), |s| format!(" ({s})")),
                c.id(),
                w.0,
                w.1
            );
            match crate::bench::plot::mechanism(out, &c.id(), &subtitle, t, w) {
                Ok(files) => {
                    for f in files {
                        tell!("wrote `{}`", f.display());
                    }
                }
                Err(e) => {
                    tell!("error: {e}");
                    return EXIT_USAGE;
                }
            }
        }
    }
    EXIT_OK
}

/// `--collect DIR`: merge the cells run one by one, as if the sweep had run them.
fn collect(dir: &Path) -> u8 {
    let cells = match report::collect(dir) {
        Ok(c) => c,
        Err(e) => {
            tell!("error: {e}");
            return EXIT_USAGE;
        }
    };
    let mut traces = Vec::new();
    for r in &cells {
        // `collect` checked that the id is the cell's own: a file name, not a path.
        let path = dir.join("cells").join(format!("{}.trace", r.cell.id()));
        if path.exists() {
            let text = match crate::io::read_text(&path, crate::io::Input::Cell) {
                Ok(t) => t,
                Err(e) => {
                    tell!("error: cannot read `{}`: {e}", path.display());
                    return EXIT_USAGE;
                }
            };
            match serde_json::from_str(&text) {
                Ok(t) => traces.push((r.cell, t)),
                Err(e) => {
                    tell!("error: `{}` is not a cell trace: {e}", path.display());
                    return EXIT_USAGE;
                }
            }
        }
    }
    let results = report::Results {
        command: format!("tactus bench policies --collect {}", dir.display()),
        threads: 0,
        wall_time: 0.0,
        aggregates: report::aggregate(&cells),
        cells,
    };
    print_tables(&results.cells);
    say!("\n{} cells collected from `{}`", results.cells.len(), dir.display());
    match crate::bench::write_outputs(dir, &results, &traces) {
        Ok(_) => EXIT_OK,
        Err(e) => {
            tell!("error: {e}");
            EXIT_USAGE
        }
    }
}
