//! `tactus run`: execute a script on the simulated arm and report the run.

use super::outputs::Outputs;
use super::{progress, run_outcome, signals, EXIT_CODES, EXIT_STOPPED, EXIT_USAGE};
use crate::plan;
use clap::Args;
use std::path::PathBuf;

/// Run a script on the simulated arm (rapier, 1 kHz) and print the run summary.
#[derive(Args, Debug)]
#[command(after_help = EXIT_CODES)]
pub struct RunArgs {
    /// The task script.
    pub file: PathBuf,
    /// Control law for every hybrid step, overriding the script: case1 (default), case2,
    /// case3, case4, no_separation, joint_hybrid, raibert_craig (`conventional`),
    /// computed_torque, joint_pd, or a point law_… of the ablation space (docs/method.md §11.14).
    #[arg(long, value_parser = super::parse_policy)]
    pub policy: Option<plan::Policy>,
    /// Cruise speed of every hybrid step in m/s (0 < V ≤ 2), overriding the script.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Also model the felt's tilt compliance (more faithful, about 35 % slower).
    #[arg(long)]
    pub tilt_compliance: bool,
    /// The wrist sensor: `ideal` reads the contact impulses plus the tool's weight;
    /// `realistic` reads the wrench transmitted through it (tool inertia and felt included),
    /// one tick late, with 0.1 N / 0.005 Nm noise and a bias `zero sensor` removes.
    #[arg(long, value_enum, default_value_t = SensorKind::Ideal)]
    pub sensor: SensorKind,
    /// The controller's model error in percent: link masses alternately +/−, the tool's +
    /// (what `tactus bench policies` uses: 5).
    #[arg(long, value_name = "PERCENT", default_value_t = 0.0)]
    pub model_error: f64,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write an MCAP log of the run (open it in Foxglove; topics in docs/log.md). An
    /// existing file is replaced only with --force.
    #[arg(long, value_name = "OUT.mcap")]
    pub log: Option<PathBuf>,
    /// How --log compresses its chunks: none (the least CPU: logging stays within 10 % of
    /// a run that shares one core with the writer), lz4 (2.2 times smaller), or zstd
    /// (2.6 times smaller, twice logging's cost; only in a build with `--features zstd`).
    #[arg(long, value_name = "HOW", default_value = "none", requires = "log")]
    pub log_compression: crate::log::mcap::Compression,
    /// Serve the run live to Foxglove over WebSocket on 127.0.0.1 (Open connection ▸
    /// Foxglove WebSocket).
    #[arg(long)]
    pub live: bool,
    /// Port of the live view [default: 8765; 0 picks a free one].
    #[arg(long, requires = "live")]
    pub port: Option<u16>,
    /// Hold the run to the wall clock, to watch it live.
    #[arg(long)]
    pub realtime: bool,
    /// Also write the run summary as JSON (stable keys, SI units), after a stop too.
    #[arg(long, value_name = "OUT.json")]
    pub summary: Option<PathBuf>,
    /// Draw each `wipe` / `follow edge` step into this folder as SVG and PNG: normal force
    /// against its target, moments, tilt, control input.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Let --log, --summary and --plot replace existing files (never the script or its
    /// URDF).
    #[arg(long)]
    pub force: bool,
    /// Print only errors and the final status: no progress, no summary table.
    #[arg(long, short)]
    pub quiet: bool,
    /// Bound on the run's simulated time in seconds, overriding the bound estimated from
    /// the plan (twice its estimated duration plus 10 s); passing it is a protective stop.
    #[arg(long, value_name = "SECONDS")]
    pub max_time: Option<f64>,
    /// Inject a fault into the simulated arm (repeatable, for testing the protective
    /// stops): KIND@SECONDS with KIND one of sensor-nan, sensor-frozen, spike[=N],
    /// drift[=N/s], joint-load[=JOINT:NM:RISE_S], vanish, overrun[=S], unreachable[=M]
    /// (docs/errors.md, E060).
    #[arg(long, value_name = "KIND@T")]
    pub inject: Vec<crate::sim::fault::Fault>,
}

/// The wrist sensor's model (`--sensor`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SensorKind {
    Ideal,
    Realistic,
}

pub fn run(args: &RunArgs) -> u8 {
    if !(args.model_error.is_finite() && (0.0..=50.0).contains(&args.model_error)) {
        eprintln!("error: --model-error must be a percentage from 0 to 50");
        return EXIT_USAGE;
    }
    if let Some(v) = args.speed {
        if !(v.is_finite() && v > 0.0 && v <= crate::plan::check::MAX_LINEAR_SPEED) {
            tell!(
                "error: --speed must be a positive number of m/s, at most {} m/s",
                crate::plan::check::MAX_LINEAR_SPEED
            );
            return EXIT_USAGE;
        }
    }
    if let Some(t) = args.max_time {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("error: --max-time must be a positive number of seconds");
            return EXIT_USAGE;
        }
    }
    let mut faults = crate::sim::fault::FaultPlan::default();
    for f in &args.inject {
        if !faults.push(*f) {
            eprintln!("error: at most {} --inject faults", crate::sim::fault::MAX_FAULTS);
            return EXIT_USAGE;
        }
    }
    let overrides = crate::plan::check::Overrides { speed: args.speed };
    let (source, plan) = match super::load_overridden(&args.file, overrides) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let dof = plan.robot.model.dof();
    let joint_fault = faults.iter().find_map(|f| match f.kind {
        crate::sim::fault::FaultKind::JointLoad { joint, .. } if joint >= dof => Some(joint + 1),
        _ => None,
    });
    if let Some(j) = joint_fault {
        eprintln!("error: --inject joint-load: the arm has joints 1 to {dof}, not {j}");
        return EXIT_USAGE;
    }
    // A fault past the run's time bound can never start: the run would pass untested.
    let bound = crate::runtime::time_bound(&plan, args.speed, args.max_time);
    if let Some(f) = faults.iter().find(|f| f.at >= bound) {
        tell!(
            "error: --inject at t = {:.3} s: the run ends by its time bound of {:.1} s (use an earlier time, or --max-time)",
            crate::number::Num(f.at),
            crate::number::Num(bound)
        );
        return EXIT_USAGE;
    }
    // The figures `--plot` will write are outputs too: a tester's `--summary` named one
    // of them, and the figure replaced the summary (with `--force`).
    let figures = args
        .plot
        .as_deref()
        .map_or_else(Vec::new, |dir| crate::log::plot::figure_paths(dir, &plan));
    let named: Vec<(&str, &std::path::Path)> = [
        ("--log", args.log.as_deref()),
        ("--summary", args.summary.as_deref()),
        ("--plot", args.plot.as_deref()),
    ]
    .into_iter()
    .filter_map(|(flag, p)| p.map(|p| (flag, p)))
    .chain(figures.iter().map(|p| ("a figure of --plot", p.as_path())))
    .collect();
    if let Err(e) = crate::io::distinct_outputs(&named) {
        tell!("error: {e}");
        return EXIT_USAGE;
    }
    let mut outputs = match Outputs::open(
        args.summary.as_deref(),
        args.plot.as_deref(),
        &plan,
        super::overwrite(args.force),
    ) {
        Ok(o) => o,
        Err(code) => return code,
    };
    let mut options = crate::runtime::RunOptions {
        policy: args.policy,
        speed: args.speed,
        max_time: args.max_time,
        ..Default::default()
    };
    options.sim.tilt_compliance = args.tilt_compliance;
    options.sim.faults = faults;
    options.sim.sensor = match args.sensor {
        SensorKind::Ideal => crate::sim::SensorConfig {
            seed: args.seed,
            ..Default::default()
        },
        SensorKind::Realistic => crate::sim::SensorConfig::realistic(args.seed),
    };
    let e = args.model_error / 100.0;
    options.model_error = crate::runtime::ModelError {
        link_mass: e,
        tool_mass: e,
    };
    let session = match crate::runtime::Session::simulated(&plan, options) {
        Ok(s) => s,
        Err(e) => {
            // The scene could not be built: the plan is fine, the simulator refused it.
            tell!("error: the simulated arm cannot be built: {e}");
            return EXIT_STOPPED;
        }
    };
    let mut log = match open_log(args, &plan) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let mut pacer = crate::log::live::Pacer::default();
    let mut progress = progress::Progress::new(progress::Mode::detect(args.quiet), plan.steps.len());
    let mut recorders = crate::runtime::Fanout::default();
    recorders.0.push(&mut progress);
    if let Some(series) = outputs.recorder() {
        recorders.0.push(series);
    }
    if let Some(l) = log.as_mut() {
        recorders.0.push(l);
    }
    if args.realtime {
        recorders.0.push(&mut pacer);
    }
    let mut session = session;
    session.record_to(&mut recorders);
    match signals::install() {
        Ok(flag) => session.interrupt_on(flag),
        Err(e) => tell!("warning: Ctrl-C cannot stop the run cleanly: {e}"),
    }
    let summary = session.run();
    drop(recorders);
    progress.finish();
    if args.quiet {
        say!("{}", summary.status_text());
    } else {
        say!("{summary}");
    }
    // A signal that stopped the run has done its work: the outputs are still written, and
    // another signal stops their drawing.
    signals::rearm();
    let written = outputs.write(&plan, &summary, args.quiet);
    if let Some(code) = finish_log(log, args) {
        return code;
    }
    let mut outcome = run_outcome(&summary, &source);
    // A fault that never started tested nothing: say so, and do not pass the run.
    let end = summary.stop.as_ref().map_or(summary.duration, |s| s.time);
    for f in faults.iter().filter(|f| f.at > end) {
        tell!(
            "error: --inject at t = {:.3} s never started: the run ended at t = {:.3} s",
            crate::number::Num(f.at),
            crate::number::Num(end)
        );
        if outcome == super::EXIT_OK {
            outcome = EXIT_USAGE;
        }
    }
    let interrupted = summary
        .stop
        .as_ref()
        .is_some_and(|s| s.reason == crate::runtime::StopReason::Interrupted);
    // A signal while the figures were drawn, after the run, ends the command too.
    match signals::exit_code() {
        // Either the signal that stopped the run or one while the figures were drawn.
        Some(code) if interrupted || crate::io::cancelled() => code,
        _ => written.err().unwrap_or(outcome),
    }
}

/// Open the MCAP file and the live view the options ask for (`None`: neither).
fn open_log(args: &RunArgs, plan: &plan::Plan) -> Result<Option<crate::log::RunLog>, u8> {
    let options = crate::log::LogOptions {
        file: args.log.clone(),
        overwrite: super::overwrite(args.force),
        live_port: args.live.then(|| args.port.unwrap_or(crate::log::live::DEFAULT_PORT)),
        compression: args.log_compression,
        writer: crate::log::WriterMode::Auto,
    };
    if options.file.is_none() && options.live_port.is_none() {
        return Ok(None);
    }
    let log = crate::log::RunLog::start(plan, &options).map_err(|e| {
        tell!("error: {e}");
        EXIT_USAGE
    })?;
    if let Some(port) = log.live_port() {
        tell!(
            "live view: ws://{}:{port} (Foxglove: Open connection ▸ Foxglove WebSocket)",
            crate::log::live::HOST
        );
    }
    Ok(Some(log))
}

/// Finish the log; an exit code when it could not be written.
fn finish_log(log: Option<crate::log::RunLog>, args: &RunArgs) -> Option<u8> {
    match log?.finish() {
        Ok(report) => {
            if let (Some(path), false) = (&args.log, args.quiet) {
                tell!(
                    "log: `{}`, {} messages, {:.1} MB",
                    path.display(),
                    report.stats.messages(),
                    report.bytes as f64 / 1e6
                );
            }
            None
        }
        Err(e) => {
            tell!("error: {e}");
            Some(EXIT_USAGE)
        }
    }
}
