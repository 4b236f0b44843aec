//! `tactus plot LOG --out DIR`: the figures of `tactus run --plot`, drawn from a log.

use super::{EXIT_OK, EXIT_USAGE};
use clap::Args;
use std::path::PathBuf;

/// Draw each `wipe` / `follow edge` step of a `tactus run --log` file into a folder as SVG
/// and PNG, as `tactus run --plot` does, from the logged channels alone.
#[derive(Args, Debug)]
#[command(
    after_help = "Exit status: 0 when the figures were written, 2 when the log cannot be read \
(not MCAP, truncated, not a tactus log) or the folder cannot be written."
)]
pub struct PlotArgs {
    /// The MCAP log (`tactus run --log OUT.mcap`).
    pub log: PathBuf,
    /// The folder to write the figures into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print only errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: &PlotArgs) -> u8 {
    let replay = match crate::log::replay::read(&args.log) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_USAGE;
        }
    };
    let plot =
        crate::log::plot::prepare_dir(&args.out).and_then(|()| crate::log::plot::write_replay(&args.out, &replay));
    match plot {
        Ok(files) => {
            if !args.quiet {
                for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "png")) {
                    eprintln!("plot: `{}` (and .svg)", f.display());
                }
                if files.is_empty() {
                    eprintln!("plot: the log has no hybrid step, nothing to plot");
                }
            }
            EXIT_OK
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_USAGE
        }
    }
}
