//! `tactus bench …`: performance figures, printed, never asserted.

use crate::diag::SourceFile;
use clap::Subcommand;
use std::path::Path;
use std::time::Instant;

#[derive(Subcommand, Clone, Copy)]
pub enum Bench {
    /// Parse + check + compile a generated script; prints lines/s and MB/s.
    Parse {
        /// Lines in the generated script.
        #[arg(long, default_value_t = 10_000)]
        lines: usize,
        /// Timed repetitions (the median is reported).
        #[arg(long, default_value_t = 30)]
        runs: usize,
    },
}

pub fn run(b: Bench) -> u8 {
    match b {
        Bench::Parse { lines, runs } => {
            let r = parse_bench(lines, runs.max(1));
            println!("{r}");
            0
        }
    }
}

/// A realistic script of about `lines` lines: the usual declarations, then blocks of
/// moves, contacts and wipes with comments.
pub fn generate_script(lines: usize) -> String {
    let mut s = String::from(
        "task \"generated\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
         tool eraser {\n    mass 0.15 kg\n    tcp (0, 0, 0.045) m\n    shape box (0.12, 0.05, 0.03) m\n}\n\
         frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
         workpiece whiteboard box (0.9, 1.2, 0.02) m at board { friction 0.35 }\n\
         friction 0.35\nhome = joints (0, 40, 85, 0, -35, 0) deg\n",
    );
    let mut i = 0usize;
    while s.lines().count() < lines {
        let y = -0.25 + 0.05 * (i % 10) as f64;
        s.push_str(&format!(
            "// pass {i}\np{i} = pose in board (0, {y:.2}, -0.05) m\nmove to home speed 30 deg/s\n\
             move linear to p{i} speed 0.25 m/s\nzero sensor\ncontact in board {{\n    approach +z speed 0.02 m/s\n\
             \x20   until force z >= 8 N within 5 s\n}}\nwipe in board {{\n    force z 10 N\n    moment x 0 Nm, y 0 Nm\n\
             \x20   path line to (0, {:.2}, 0) m\n    speed 0.5 m/s\n    policy case1\n    limit force 40 N, tilt 5 deg\n}}\n\
             retreat 0.05 m speed 0.1 m/s\n",
            y + 0.1
        ));
        i += 1;
    }
    s
}

pub struct ParseReport {
    pub lines: usize,
    pub bytes: usize,
    pub median_s: f64,
    pub min_s: f64,
    pub steps: usize,
}

impl std::fmt::Display for ParseReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "parse+check+compile of {} lines ({} bytes, {} steps)",
            self.lines, self.bytes, self.steps
        )?;
        writeln!(
            f,
            "  median {:.2} ms   best {:.2} ms",
            self.median_s * 1e3,
            self.min_s * 1e3
        )?;
        write!(
            f,
            "  {:.0} lines/s   {:.1} MB/s (median)",
            self.lines as f64 / self.median_s,
            self.bytes as f64 / self.median_s / 1e6
        )
    }
}

pub fn parse_bench(lines: usize, runs: usize) -> ParseReport {
    let text = generate_script(lines);
    let source = SourceFile::new("generated.tact", text);
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("programs");
    let mut times = Vec::with_capacity(runs);
    let mut steps = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let (plan, diags) = crate::plan::compile(&source, &base);
        times.push(t.elapsed().as_secs_f64());
        steps = plan.map_or(0, |p| p.steps.len());
        assert!(diags.is_empty(), "the generated script must be clean");
    }
    times.sort_by(f64::total_cmp);
    ParseReport {
        lines: source.text.lines().count(),
        bytes: source.text.len(),
        median_s: times[times.len() / 2],
        min_s: times[0],
        steps,
    }
}
