//! `tactus run`: execute a script on the simulated arm and report the run.

use super::{load, run_outcome, EXIT_CODES, EXIT_STOPPED, EXIT_USAGE};
use crate::plan;
use clap::Args;
use std::path::PathBuf;

/// Run a script on the simulated arm (rapier, 1 kHz) and print the run summary.
#[derive(Args, Debug)]
#[command(after_help = EXIT_CODES)]
pub struct RunArgs {
    /// The task script.
    pub file: PathBuf,
    /// Control law for every hybrid step, overriding the script.
    #[arg(long, value_enum)]
    pub policy: Option<plan::Policy>,
    /// Cruise speed of every hybrid step in m/s, overriding the script.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Also model the felt's tilt compliance (more faithful, about 35 % slower).
    #[arg(long)]
    pub tilt_compliance: bool,
}

pub fn run(args: &RunArgs) -> u8 {
    if let Some(v) = args.speed {
        if !(v.is_finite() && v > 0.0) {
            eprintln!("error: --speed must be a positive number of m/s");
            return EXIT_USAGE;
        }
    }
    let (source, plan) = match load(&args.file) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let mut options = crate::runtime::RunOptions {
        policy: args.policy,
        speed: args.speed,
        ..Default::default()
    };
    options.sim.tilt_compliance = args.tilt_compliance;
    let session = match crate::runtime::Session::simulated(&plan, options) {
        Ok(s) => s,
        Err(e) => {
            // The scene could not be built: the plan is fine, the simulator refused it.
            eprintln!("error: the simulated arm cannot be built: {e}");
            return EXIT_STOPPED;
        }
    };
    let summary = session.run();
    println!("{summary}");
    run_outcome(&summary, &source)
}
