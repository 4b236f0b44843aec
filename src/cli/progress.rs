//! Progress of `tactus run` on standard error, so that standard output keeps only the
//! summary: a bar on a terminal (step n of N, simulated time, real-time factor), one plain
//! line per finished step otherwise (pipes, CI logs, tests), nothing with `--quiet`.

use crate::runtime::{Recorder, RunEvent, TickRecord};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};
use std::io::IsTerminal;
use std::time::Instant;

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Bar,
    Lines,
    Quiet,
}

impl Mode {
    /// A bar when standard error is a terminal (not a dumb one), plain lines when it is not.
    pub fn detect(quiet: bool) -> Mode {
        let dumb = std::env::var_os("TERM").is_some_and(|t| t == "dumb");
        match (quiet, std::io::stderr().is_terminal() && !dumb) {
            (true, _) => Mode::Quiet,
            (false, true) => Mode::Bar,
            (false, false) => Mode::Lines,
        }
    }
}

/// Ticks between updates of the bar's message (the bar itself redraws at most 20 times a
/// second; formatting the message every tick would cost more than the tick).
const UPDATE_TICKS: u64 = 100;

/// A [`Recorder`] that reports the run's progress.
pub struct Progress {
    mode: Mode,
    /// Steps in the plan.
    total: usize,
    bar: Option<ProgressBar>,
    started: Instant,
    ticks: u64,
    /// The running step's number (from 1), command and line.
    current: Option<(usize, &'static str, usize)>,
}

impl Progress {
    pub fn new(mode: Mode, total: usize) -> Progress {
        let bar = (mode == Mode::Bar).then(|| {
            let target = ProgressDrawTarget::term_like(Box::new(Narrow(console::Term::stderr())));
            let bar = ProgressBar::with_draw_target(Some(total as u64), target);
            let style = ProgressStyle::with_template("{spinner} [{bar:28}] {msg}")
                .map(|s| s.progress_chars("=> "))
                .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        Progress {
            mode,
            total,
            bar,
            started: Instant::now(),
            ticks: 0,
            current: None,
        }
    }

    /// Remove the bar before the summary is printed.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }

    /// Simulated seconds per wall-clock second so far.
    fn real_time_factor(&self, time: f64) -> f64 {
        time / self.started.elapsed().as_secs_f64().max(1e-6)
    }

    fn message(&self, time: f64) -> String {
        let (n, command, line) = self.current.unwrap_or((0, "", 0));
        format!(
            "step {n}/{}: line {line} {command} · t = {time:.3} s · {:.0}× real time",
            self.total,
            self.real_time_factor(time)
        )
    }
}

impl Recorder for Progress {
    fn needs_condition(&self) -> bool {
        false
    }

    /// Only the bar shows ticks (their time); quiet and line-by-line progress use events.
    fn needs_ticks(&self) -> bool {
        self.bar.is_some()
    }

    fn tick(&mut self, record: &TickRecord) {
        self.ticks += 1;
        if self.ticks.is_multiple_of(UPDATE_TICKS) {
            if let Some(bar) = &self.bar {
                bar.set_message(self.message(record.time));
                bar.tick();
            }
        }
    }

    fn event(&mut self, event: &RunEvent) {
        match event {
            RunEvent::StepStarted {
                step,
                command,
                source,
                time,
            } => {
                self.current = Some((step + 1, command, source.line));
                if let Some(bar) = &self.bar {
                    bar.set_position(*step as u64);
                    bar.set_message(self.message(*time));
                }
            }
            RunEvent::StepEnded {
                step,
                command,
                source,
                outcome,
                time,
            } => {
                if let Some(bar) = &self.bar {
                    bar.set_position(*step as u64 + 1);
                }
                if self.mode == Mode::Lines {
                    // A closed standard error must not end the run: the summary still matters.
                    // It is remembered, and the run then exits with status 2.
                    tell!(
                        "step {}/{}: line {} {command}: {} (t = {time:.3} s, {:.0}× real time)",
                        step + 1,
                        self.total,
                        source.line,
                        outcome.text(),
                        self.real_time_factor(*time)
                    );
                }
            }
            RunEvent::Recovery { step, recovery } => {
                if self.mode == Mode::Lines {
                    tell!("step {}/{}: contact lost; {}", step + 1, self.total, recovery.text());
                }
            }
            RunEvent::Stopped(_) => {}
        }
    }
}

/// Standard error, reported a few columns narrower than it is. indicatif pads the bar's line
/// to the full width, which leaves the cursor at the edge: the `^C` a terminal echoes for
/// Ctrl-C then wraps to a new line, and clearing the bar would clear that line instead.
#[derive(Debug)]
struct Narrow(console::Term);

impl TermLike for Narrow {
    fn width(&self) -> u16 {
        self.0.size().1.saturating_sub(4).max(20)
    }
    fn height(&self) -> u16 {
        self.0.size().0
    }
    fn move_cursor_up(&self, n: usize) -> std::io::Result<()> {
        self.0.move_cursor_up(n)
    }
    fn move_cursor_down(&self, n: usize) -> std::io::Result<()> {
        self.0.move_cursor_down(n)
    }
    fn move_cursor_right(&self, n: usize) -> std::io::Result<()> {
        self.0.move_cursor_right(n)
    }
    fn move_cursor_left(&self, n: usize) -> std::io::Result<()> {
        self.0.move_cursor_left(n)
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.0.write_line(s)
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.0.write_str(s)
    }
    fn clear_line(&self) -> std::io::Result<()> {
        self.0.clear_line()
    }
    fn flush(&self) -> std::io::Result<()> {
        self.0.flush()
    }
}
