//! What `tactus run` writes besides the printed summary: the summary as JSON
//! (`--summary OUT.json`) and a figure per hybrid step (`--plot DIR`). Both destinations are
//! opened before the run, so a bad path costs no simulated run; both are written after it,
//! also when it stopped.

use super::EXIT_USAGE;
use crate::log::{plot, series::SeriesRecorder};
use crate::plan::Plan;
use crate::runtime::RunSummary;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

pub struct Outputs {
    summary: Option<(PathBuf, File)>,
    plot: Option<(PathBuf, SeriesRecorder)>,
}

impl Outputs {
    /// Create the summary file and the plot folder; on failure the error is printed and the
    /// exit status returned.
    pub fn open(summary: Option<&Path>, plot_dir: Option<&Path>, plan: &Plan) -> Result<Outputs, u8> {
        let summary = match summary {
            // Not truncated yet: a run that never starts leaves an old summary as it was.
            Some(path) => match OpenOptions::new().write(true).create(true).truncate(false).open(path) {
                Ok(f) => Some((path.to_path_buf(), f)),
                Err(e) => {
                    tell!("error: cannot write `{}`: {e}", path.display());
                    return Err(EXIT_USAGE);
                }
            },
            None => None,
        };
        let plot = match plot_dir {
            Some(dir) => match plot::prepare_dir(dir) {
                Ok(()) => Some((dir.to_path_buf(), SeriesRecorder::new(plan))),
                Err(e) => {
                    tell!("error: {e}");
                    return Err(EXIT_USAGE);
                }
            },
            None => None,
        };
        Ok(Outputs { summary, plot })
    }

    /// The recorder the plots need, if plots were asked for.
    pub fn recorder(&mut self) -> Option<&mut SeriesRecorder> {
        self.plot.as_mut().map(|(_, r)| r)
    }

    /// Write the JSON summary and the plots; `Err(exit status)` after printing what failed.
    /// `quiet` leaves out the list of plot files.
    pub fn write(self, plan: &Plan, summary: &RunSummary, quiet: bool) -> Result<(), u8> {
        let mut failed = false;
        if let Some((path, mut file)) = self.summary {
            let written = serde_json::to_string_pretty(summary)
                .map_err(std::io::Error::other)
                .and_then(|json| {
                    file.set_len(0)?;
                    file.write_all(format!("{json}\n").as_bytes())
                });
            if let Err(e) = written {
                tell!("error: cannot write `{}`: {e}", path.display());
                failed = true;
            }
        }
        if let Some((dir, series)) = self.plot {
            match plot::write(&dir, plan, series.steps(), summary) {
                Ok(files) if !quiet => {
                    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "png")) {
                        tell!("plot: `{}` (and .svg)", f.display());
                    }
                    if files.is_empty() {
                        tell!("plot: no hybrid step ran, nothing to plot");
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    tell!("error: {e}");
                    failed = true;
                }
            }
        }
        if failed {
            Err(EXIT_USAGE)
        } else {
            Ok(())
        }
    }
}
