//! `tactus plot LOG --out DIR`: the figures of `tactus run --plot`, drawn from a log.

use super::{EXIT_OK, EXIT_USAGE};
use clap::Args;
use std::path::PathBuf;

/// Draw each `wipe` / `follow edge` step of a `tactus run --log` file into a folder as SVG
/// and PNG, as `tactus run --plot` does, from the logged channels alone.
#[derive(Args, Debug)]
#[command(
    after_help = "Exit status: 0 when the figures were written, 2 when the log cannot be read \
(not MCAP, damaged, not a tactus log) or the folder cannot be written. A log that ends early \
(a killed run) is drawn up to its last complete chunk, with a note."
)]
pub struct PlotArgs {
    /// The MCAP log (`tactus run --log OUT.mcap`).
    pub log: PathBuf,
    /// The folder to write the figures into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace figures already in DIR.
    #[arg(long)]
    pub force: bool,
    /// Print only errors.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: &PlotArgs) -> u8 {
    let replay = match crate::log::replay::read(&args.log) {
        Ok(r) => r,
        Err(e) => {
            tell!("error: {e}");
            return EXIT_USAGE;
        }
    };
    if let Some(t) = replay.ends_early {
        tell!(
            "note: `{}` ends early, without its summary section (was its run killed?): drawn from its \
             complete chunks, up to t = {t:.3} s",
            args.log.display()
        );
    }
    let overwrite = super::overwrite(args.force);
    let plot = crate::log::plot::prepare_dir(&args.out)
        .and_then(|()| crate::log::plot::write_replay(&args.out, &replay, overwrite));
    match plot {
        Ok(drawn) => {
            if !args.quiet {
                for f in drawn.files.iter().filter(|f| f.extension().is_some_and(|e| e == "png")) {
                    tell!("plot: `{}` (and .svg)", f.display());
                }
                if drawn.files.is_empty() {
                    tell!("plot: the log has no hybrid step, nothing to plot");
                }
                if drawn.not_drawn > 0 {
                    tell!(
                        "plot: {} more script lines with hybrid steps not drawn (at most {} figures)",
                        drawn.not_drawn,
                        crate::log::plot::MAX_FIGURES
                    );
                }
            }
            EXIT_OK
        }
        Err(e) => {
            tell!("error: {e}");
            EXIT_USAGE
        }
    }
}
