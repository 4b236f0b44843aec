//! The `tactus` command line: thin wrappers over the library stages.

/// `println!` that never panics: a closed or full standard output is remembered and ends
/// the command with exit status 2 ([`output_failed`]).
macro_rules! say {
    ($($arg:tt)*) => { $crate::cli::write_line(false, format_args!($($arg)*)) };
}
/// `eprintln!` that never panics (see [`say`]).
macro_rules! tell {
    ($($arg:tt)*) => { $crate::cli::write_line(true, format_args!($($arg)*)) };
}

pub mod bench;
mod log_bench;
mod mesh;
pub mod mesh_bench;
mod outputs;
mod plot;
mod policies;
mod progress;
mod repl;
mod robot;
mod run;
mod signals;
pub mod tick_bench;

use crate::diag::{summary_line, Code, Diagnostic, SourceFile, Span};
use crate::plan;
use annotate_snippets::Renderer;
use clap::{Parser, Subcommand};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Exit status: the task ran to the end, every step did its path and every `expect` holds, or
/// the script is clean.
pub const EXIT_OK: u8 = 0;
/// The script has errors (nothing was run).
pub const EXIT_FAILED: u8 = 1;
/// Bad command line, a file that cannot be read or written, or a broken output stream.
pub const EXIT_USAGE: u8 = 2;
/// The run ended in a protective stop (`E060`): a limit was violated or the arm could not go on.
pub const EXIT_STOPPED: u8 = 3;
/// The run completed but did not do what the script says: a step's tool was held back along
/// its path (`E121`), or an `expect` did not hold (`E061`).
pub const EXIT_EXPECT_FAILED: u8 = 4;
/// Ctrl-C (SIGINT) stopped the run (`E060`, "interrupted"): 128 + 2, as shells report it.
pub const EXIT_INTERRUPTED: u8 = 130;
/// SIGTERM stopped the run (`E060`, "interrupted"): 128 + 15.
pub const EXIT_TERMINATED: u8 = 143;

/// The exit codes as `--help` and the README state them.
const EXIT_CODES: &str =
    "Exit status:\n    0  done: the script is clean, or the run completed, every step did its path and every `expect` holds\n    \
1  errors in the script\n    2  bad usage, or a file that cannot be read or written\n    \
3  protective stop during the run (error E060)\n    4  the run completed but a step was held back along its path (error E121) or an `expect` failed (error E061)\n  \
130  interrupted by Ctrl-C (SIGINT; error E060 \"interrupted\")\n  143  interrupted by SIGTERM (error E060 \"interrupted\"); 128 + N for SIGHUP,\n       SIGQUIT, SIGALRM, SIGUSR1 or SIGUSR2, which stop the arm as SIGTERM does";

#[derive(Parser)]
#[command(
    name = "tactus",
    version,
    about = "Program robot contact work — wiping, grinding, deburring — in a small task language",
    long_about = "Tactus checks and compiles task scripts (`*.tact`) with `move`, `contact` and `wipe` \
commands into a step plan, and runs them with a decoupled hybrid force/position controller \
on a simulated arm.\n\n\
Exit status: 0 done, 1 errors in the script, 2 bad usage or an unreadable file, 3 protective stop, \
4 a step held back along its path or a failed `expect`, 130/143 interrupted by SIGINT/SIGTERM.",
    after_help = "Examples:\n  tactus run programs/wipe_whiteboard.tact\n  tactus run programs/wipe_whiteboard.tact --policy conventional --speed 0.2\n  tactus check programs/*.tact\n  tactus compile programs/wipe_whiteboard.tact -o plan.json\n  tactus robot info programs/robots/rpy6.urdf --json\n  tactus bench sim"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check scripts for errors without running them; prints every diagnostic.
    #[command(
        after_help = "Exit status: 0 when every file is clean, 1 when any has an error, 2 when a file cannot be read."
    )]
    Check {
        /// Task scripts to check.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Compile a script to its step plan as pretty JSON (SI units, world frame, spans).
    Compile {
        /// The task script.
        file: PathBuf,
        /// Write the plan here instead of standard output (never over the script or its URDF;
        /// over another existing file only with --force).
        #[arg(short, long, value_name = "OUT.json")]
        output: Option<PathBuf>,
        /// Replace an existing OUT.json.
        #[arg(long, requires = "output")]
        force: bool,
    },
    /// Run a script on the simulated arm (rapier, 1 kHz) and print the run summary.
    #[command(after_help = EXIT_CODES)]
    Run(run::RunArgs),
    /// Teach on the simulated arm: jog, teach poses, try statements live, step through a script, save it.
    Repl(repl::ReplArgs),
    /// Draw the figures of `tactus run --plot` from a `tactus run --log` file.
    Plot(plot::PlotArgs),
    /// List a part's numbered feature edges (STL or OBJ) and draw them: the numbers `part.edge(N)` uses.
    Mesh(mesh::MeshArgs),
    /// Inspect a robot description (URDF): joints, kinematics, dynamics, inverse kinematics.
    Robot {
        #[command(subcommand)]
        what: robot::RobotCmd,
    },
    /// Measure performance; prints figures (no pass/fail).
    Bench {
        #[command(subcommand)]
        what: bench::Bench,
    },
}

/// Set once writing to standard output or standard error failed (a closed pipe, a full
/// disk): the command then ends with [`EXIT_USAGE`] whatever it did.
static OUTPUT_FAILED: AtomicBool = AtomicBool::new(false);

/// One line to standard output (`to_stderr` false) or standard error, flushed; a failure is
/// remembered, never a panic. The first failure of standard output is reported on
/// standard error, if that still works.
pub(crate) fn write_line(to_stderr: bool, args: std::fmt::Arguments) {
    let written = if to_stderr && stderr_closed() {
        Err(std::io::Error::from_raw_os_error(libc::EBADF))
    } else if to_stderr {
        let mut e = std::io::stderr().lock();
        writeln!(e, "{args}").and_then(|()| e.flush())
    } else if stdout_closed() {
        // The standard library takes writes to a closed descriptor as done (EBADF).
        Err(std::io::Error::from_raw_os_error(libc::EBADF))
    } else {
        let mut o = std::io::stdout().lock();
        writeln!(o, "{args}").and_then(|()| o.flush())
    };
    if let Err(e) = written {
        if !OUTPUT_FAILED.swap(true, Ordering::Relaxed) && !to_stderr && !stderr_closed() {
            let _ = writeln!(std::io::stderr(), "error: cannot write to standard output: {e}");
        }
    }
}

/// Whether the standard output was closed when the command started (`tactus compile F >&-`):
/// Rust's standard output then drops every write as if it were written, and the plan would
/// be lost with exit status 0.
pub(crate) fn stdout_closed() -> bool {
    static CLOSED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *CLOSED.get_or_init(|| closed_and_filled(1))
}

/// The same for the standard error (a `tactus run F 2>&-`).
fn stderr_closed() -> bool {
    static CLOSED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *CLOSED.get_or_init(|| closed_and_filled(2))
}

/// Whether descriptor `fd` was closed when the process started. The standard library opens
/// `/dev/null` read-write on a closed 0, 1 or 2 before `main` (so that no file the command
/// opens takes its number); a shell's `> /dev/null` opens it write-only. So a read-write
/// `/dev/null` on 1 or 2 is a closed stream.
fn closed_and_filled(fd: libc::c_int) -> bool {
    #[cfg(unix)]
    // SAFETY: F_GETFL and fstat only read the descriptor's flags and status.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        if flags == -1 {
            return true;
        }
        let mut st: libc::stat = std::mem::zeroed();
        if libc::fstat(fd, &mut st) != 0 {
            return true;
        }
        let null = (st.st_mode & libc::S_IFMT) == libc::S_IFCHR && st.st_rdev == libc::makedev(1, 3);
        null && (flags & libc::O_ACCMODE) == libc::O_RDWR
    }
    #[cfg(not(unix))]
    {
        let _ = fd;
        false
    }
}

fn set_sigpipe(disposition: libc::sighandler_t) {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition, at start-up before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, disposition);
    }
}

/// Whether any output of this command was lost.
pub fn output_failed() -> bool {
    OUTPUT_FAILED.load(Ordering::Relaxed)
}

pub fn main() -> ExitCode {
    // Rust ignores SIGPIPE and main.rs restores the default, which ends the process
    // silently; here a closed pipe is instead an error on the write (exit status 2).
    set_sigpipe(libc::SIG_IGN);
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // `--help`, `--version` and usage errors: clap prints them; if that fails, exit 2.
        Err(e) => {
            let code = if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
            return ExitCode::from(if e.print().is_err() { EXIT_USAGE } else { code });
        }
    };
    let code = match cli.command {
        Command::Check { files } => check(&files),
        Command::Compile { file, output, force } => compile(&file, output.as_deref(), overwrite(force)),
        Command::Run(args) => run::run(&args),
        Command::Repl(args) => repl::run(&args),
        Command::Plot(args) => signals::guarded(|| plot::run(&args)),
        Command::Mesh(args) => signals::guarded(|| mesh::run(&args)),
        Command::Robot { what } => robot::run(what),
        Command::Bench { what } => bench::run(what),
    };
    // A closed stream loses what the command would have written there: every write through
    // `say!`/`tell!` notes it (`output_failed`), and a failing command's message on a closed
    // standard error is lost even where it was written with `eprintln!`.
    let lost = output_failed() || (stderr_closed() && code != EXIT_OK);
    ExitCode::from(if lost { EXIT_USAGE } else { code })
}

fn renderer() -> Renderer {
    if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        Renderer::styled()
    } else {
        Renderer::plain()
    }
}

fn print_diags(diags: &[Diagnostic], source: &SourceFile) {
    print_diags_closing(diags, source, summary_line(diags, source));
}

/// The diagnostics, then `closing` (rustc's "`file` has N errors" for a script's errors;
/// a run's stop or failed expectations are not errors in the file).
fn print_diags_closing(diags: &[Diagnostic], source: &SourceFile, closing: Option<String>) {
    let r = renderer();
    let (first, note) = crate::diag::shown(diags);
    for d in first {
        tell!("{}\n", d.render_with(source, &r));
    }
    if let Some(note) = note {
        tell!("{note}");
    }
    if let Some(line) = closing {
        tell!("{line}");
    }
}

/// Read a script through the guarded open ([`crate::io`]): a regular file of at most one
/// byte past the size limit (the parser then reports E009 with its position), a UTF-8
/// check with a positioned diagnostic.
pub fn load_source(path: &Path) -> Result<SourceFile, LoadError> {
    let name = path.display().to_string();
    let bytes = crate::io::read(path, crate::io::Input::Script).map_err(|e| match e.kind {
        crate::io::FileErrorKind::TooLarge(size) => {
            let d = Diagnostic::error(
                Code::E009,
                Span::new(0, 0),
                format!(
                    "script is {size} bytes; the limit is {} bytes",
                    crate::syntax::MAX_SOURCE_BYTES
                ),
            )
            .help("split the task into several scripts");
            LoadError::Invalid(Box::new((SourceFile::new(name.clone(), ""), d)))
        }
        _ => LoadError::Io(format!("cannot read `{name}`: {e}")),
    })?;
    source_from_bytes(name, bytes)
}

/// Bytes → source, refusing non-UTF-8 with a diagnostic at the first bad byte.
pub fn source_from_bytes(name: String, bytes: Vec<u8>) -> Result<SourceFile, LoadError> {
    match String::from_utf8(bytes) {
        Ok(text) => Ok(SourceFile::new(name, text)),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let lossy = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let d = Diagnostic::error(
                Code::E011,
                Span::new(at, at + 1),
                format!("the file is not valid UTF-8 (byte {at})"),
            )
            .label("invalid byte here")
            .help("save the script as UTF-8");
            Err(LoadError::Invalid(Box::new((SourceFile::new(name, lossy), d))))
        }
    }
}

pub enum LoadError {
    Io(String),
    Invalid(Box<(SourceFile, Diagnostic)>),
}

/// Load and compile; diagnostics are printed. `Err(exit code)` when there is no plan.
fn load_plan(file: &Path) -> Result<plan::Plan, u8> {
    load(file).map(|(_, plan)| plan)
}

/// Load and compile, keeping the source for run-time diagnostics.
pub(crate) fn load(file: &Path) -> Result<(SourceFile, plan::Plan), u8> {
    load_overridden(file, plan::check::Overrides::default())
}

/// [`load`] with the command line's changes to every step checked as part of the script.
pub(crate) fn load_overridden(file: &Path, overrides: plan::check::Overrides) -> Result<(SourceFile, plan::Plan), u8> {
    let source = match load_source(file) {
        Ok(s) => s,
        Err(LoadError::Io(msg)) => {
            tell!("error: {msg}");
            return Err(EXIT_USAGE);
        }
        Err(LoadError::Invalid(invalid)) => {
            let (src, d) = *invalid;
            print_diags(&[d], &src);
            return Err(EXIT_FAILED);
        }
    };
    let (plan, diags) = plan::compile_overridden(&source, &plan::FsLoader::for_script(file), overrides);
    print_diags(&diags, &source);
    if let (None, Some(v)) = (&plan, overrides.speed) {
        tell!(
            "note: checked with every path at --speed {} m/s, as the run would drive it",
            crate::number::Num(v)
        );
    }
    plan.map(|p| (source, p)).ok_or(EXIT_FAILED)
}

fn check(files: &[PathBuf]) -> u8 {
    let mut worst = EXIT_OK;
    for f in files {
        match load_plan(f) {
            Ok(p) => tell!("ok: `{}` ({} steps)", f.display(), p.steps.len()),
            Err(code) => worst = worst.max(code),
        }
    }
    worst
}

/// The one overwrite rule of the command-line outputs (`--log`, `--summary`, `--plot`,
/// `compile -o`): an existing file is replaced only with `--force`.
pub(crate) fn overwrite(force: bool) -> crate::io::Overwrite {
    if force {
        crate::io::Overwrite::Replace
    } else {
        crate::io::Overwrite::Refuse {
            hint: crate::io::FORCE_HINT,
        }
    }
}

fn compile(file: &Path, output: Option<&Path>, overwrite: crate::io::Overwrite) -> u8 {
    if let Some(out) = output {
        // Before compiling, so a refused output costs nothing; checked again when written.
        if let Err(e) = crate::io::check_output(out, overwrite) {
            tell!("error: cannot write `{}`: {e}", out.display());
            return EXIT_USAGE;
        }
    }
    let plan = match load_plan(file) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let json = match serde_json::to_string_pretty(&plan) {
        Ok(j) => j + "\n",
        Err(e) => {
            tell!("error: cannot serialise the plan: {e}");
            return EXIT_FAILED;
        }
    };
    match output {
        Some(out) => match crate::io::write(out, json.as_bytes(), overwrite) {
            Ok(()) => EXIT_OK,
            Err(e) => {
                tell!("error: cannot write `{}`: {e}", out.display());
                EXIT_USAGE
            }
        },
        None => {
            say!("{}", json.trim_end_matches('\n'));
            EXIT_OK
        }
    }
}

/// `--policy NAME`: a named law, `conventional`, or a point `law_…` of the ablation space.
pub(crate) fn parse_policy(s: &str) -> Result<plan::Policy, String> {
    plan::Policy::from_name(s.trim()).ok_or_else(|| {
        let names: Vec<&str> = plan::Policy::ALL.iter().map(|p| p.name()).collect();
        format!(
            "`{s}` is not a control law: {}, conventional, or law_<task|joint>_<tracked|frozen>_<ff|noff>_<filter|coupled>_<vt|novt>_<int|pi>[_diag] (docs/method.md §11.14)",
            names.join(", ")
        )
    })
}

/// A run's exit status, with the stop or each failed expectation as a diagnostic pointing
/// into the script.
pub(crate) fn run_outcome(summary: &crate::runtime::RunSummary, source: &SourceFile) -> u8 {
    // The script checked clean: its closing line says what happened to the run, not that
    // the file "has 1 error".
    if let Some(stop) = &summary.stop {
        let closing = format!(
            "error: the run of `{}` ended in a protective stop at t = {:.3} s (line {})",
            source.name, stop.time, stop.source.line
        );
        // A step held back before the stop is reported too: the stop's exit status says
        // the run did not complete, the E121 what an earlier step did not do.
        let diags: Vec<Diagnostic> = summary.held_back_steps().chain([stop.diagnostic()]).collect();
        print_diags_closing(&diags, source, Some(closing));
        return EXIT_STOPPED;
    }
    let held: Vec<Diagnostic> = summary.held_back_steps().collect();
    let expected: Vec<Diagnostic> = summary.failed_expectations().collect();
    if held.is_empty() && expected.is_empty() {
        EXIT_OK
    } else {
        let plural = |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        let what: Vec<String> = [
            (!held.is_empty()).then(|| {
                plural(
                    held.len(),
                    "step was held back along its path",
                    "steps were held back along their paths",
                )
            }),
            (!expected.is_empty())
                .then(|| plural(expected.len(), "expectation was not met", "expectations were not met")),
        ]
        .into_iter()
        .flatten()
        .collect();
        let closing = format!(
            "error: the run of `{}` completed, but {}",
            source.name,
            what.join(" and ")
        );
        let failed: Vec<Diagnostic> = held.into_iter().chain(expected).collect();
        print_diags_closing(&failed, source, Some(closing));
        EXIT_EXPECT_FAILED
    }
}
