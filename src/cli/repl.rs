//! `tactus repl [SCRIPT]`: the teaching REPL on the simulated arm (src/repl, docs/repl.md).

use super::{signals, EXIT_FAILED, EXIT_OK, EXIT_USAGE};
use crate::repl::line::{history_path, LineSource, PlainLines, Reader, Terminal, Vocabulary};
use crate::repl::session::SessionOptions;
use crate::repl::transcript::Transcript;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Teach on the simulated arm: jog, teach poses, run statements live, step through a script.
#[derive(Args, Debug)]
#[command(after_help = REPL_HELP)]
pub struct ReplArgs {
    /// A script to step through (`next`, `continue`); without one, the bundled whiteboard scene.
    pub script: Option<PathBuf>,
    /// Serve the session live to Foxglove over WebSocket on 127.0.0.1.
    #[arg(long)]
    pub live: bool,
    /// Port of the live view [default: 8765; 0 picks a free one].
    #[arg(long, requires = "live")]
    pub port: Option<u16>,
    /// Hold every command to the wall clock (to watch it; implied by --live).
    #[arg(long)]
    pub realtime: bool,
    /// Keep the arm simulated, holding its pose, while the prompt waits [default on a terminal].
    #[arg(long, conflicts_with = "pause_between_commands")]
    pub hold_between_commands: bool,
    /// Pause the simulation between commands [default when standard input is not a terminal].
    #[arg(long)]
    pub pause_between_commands: bool,
    /// Bound on each command's simulated time in seconds [default: twice the session's
    /// estimated duration plus 10 s]; passing it is a protective stop. Waiting at the
    /// prompt never counts.
    #[arg(long, value_name = "SECONDS")]
    pub max_time: Option<f64>,
}

const REPL_HELP: &str = "\
Commands at the prompt: any statement of the language (run at once), and
  jog J3 +5 deg | jog x +10 mm [in FRAME] | jog rz -2 deg [in FRAME]
  where [in FRAME] · teach NAME [in FRAME] · list · undo · policy NAME
  save FILE · load FILE · next · continue · break LINE · show plan
  log start FILE.mcap · log stop · help [TOPIC] · quit (or Ctrl-D)
Ctrl-C stops the running command (protective stop, \"interrupted\") and the session goes on;
SIGTERM ends the session (the arm braked, the log finished; exit status 143).
Between commands the arm holds its pose: on a terminal the simulation goes on at the
wall clock's pace, from a pipe it is paused (the flags above choose). On a terminal: history in
$TACTUS_HISTORY or $XDG_STATE_HOME/tactus/history, tab completion, hints. With standard
input not a terminal, the lines are read and a plain transcript is printed.
Exit status: 0 after `quit` or the end of the input, 1 when SCRIPT does not check, 2 when
it cannot be read or the live view cannot start.";

pub fn run(args: &ReplArgs) -> u8 {
    if let Some(t) = args.max_time {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("error: --max-time must be a positive number of seconds");
            return EXIT_USAGE;
        }
    }
    let terminal = std::io::stdin().is_terminal() && std::io::stdout().is_terminal();
    let styled = terminal && std::env::var_os("NO_COLOR").is_none();
    let mut stdout = std::io::stdout();
    let mut t = Transcript::new(&mut stdout, styled);
    let interrupt = match signals::install_repl() {
        Ok(flag) => Some(flag),
        Err(e) => {
            t.line(format!("warning: Ctrl-C cannot stop a command cleanly: {e}"));
            None
        }
    };
    let options = SessionOptions {
        run: crate::runtime::RunOptions {
            max_time: args.max_time,
            ..Default::default()
        },
        interrupt,
        terminate: Some(signals::terminate_flag()),
        realtime: args.realtime || args.live,
        hold_between: args.hold_between_commands || (terminal && !args.pause_between_commands),
    };
    if let Some(script) = &args.script {
        // What `check` and `run` say of a file they cannot read, and their exit status
        // (a tester's unreadable script gave 1, a FIFO or folder no reason).
        if let Err(e) = crate::io::read_text(script, crate::io::Input::Script) {
            t.line(format!("error: cannot read `{}`: {e}", script.display()));
            return EXIT_USAGE;
        }
    }
    let Some(mut session) = crate::repl::open(args.script.as_deref(), options, &mut t) else {
        return EXIT_FAILED;
    };
    if args.live {
        let log_options = crate::log::LogOptions {
            live_port: Some(args.port.unwrap_or(crate::log::live::DEFAULT_PORT)),
            ..Default::default()
        };
        match crate::log::RunLog::start(&session.plan, &log_options) {
            Ok(live) => {
                if let Some(port) = live.live_port() {
                    t.line(format!(
                        "live view: ws://{}:{port} (Foxglove: Open connection ▸ Foxglove WebSocket)",
                        crate::log::live::HOST
                    ));
                }
                session.live = Some(live);
            }
            Err(e) => {
                t.line(format!("error: {e}"));
                return EXIT_USAGE;
            }
        }
    }
    let vocabulary = Arc::new(Mutex::new(Vocabulary::default()));
    let words = vocabulary.clone();
    let input = if terminal {
        Reader::spawn(move || {
            Terminal::new(words, history_path())
                .map(|t| Box::new(t) as Box<dyn LineSource>)
                .map_err(|e| format!("the terminal cannot be read: {e}"))
        })
    } else {
        Reader::spawn(|| {
            Ok(Box::new(PlainLines::new(std::io::stdin().lock(), std::io::stdout())) as Box<dyn LineSource>)
        })
    };
    let input = match input {
        Ok(i) => i,
        Err(e) => {
            t.line(format!("error: {e}"));
            return EXIT_USAGE;
        }
    };
    let mode = terminal.then(TerminalMode::save).flatten();
    let restore = || {
        if let Some(m) = &mode {
            m.restore();
        }
    };
    // Names for Tab completion only where there is a line editor to complete with: working
    // them out parses the whole session again after every command.
    let completion = terminal.then_some(&vocabulary);
    let ended = crate::repl::run(session, &input, &mut t, completion, &restore);
    // A transcript that could not be written (a closed pipe, a full disk, a closed
    // descriptor) is lost output: exit status 2, as for every command.
    if t.broken || super::stdout_closed() {
        eprintln!("error: cannot write to standard output: the session's transcript is incomplete");
        return EXIT_USAGE;
    }
    match ended {
        crate::repl::Ended::Quit => EXIT_OK,
        crate::repl::Ended::Terminated => signals::exit_code().unwrap_or(128 + 15),
    }
}

/// The terminal's mode before the line editor touched it: a SIGTERM that ends the session
/// while the editor waits in raw mode (on its own thread) puts it back.
struct TerminalMode(libc::termios);

impl TerminalMode {
    fn save() -> Option<TerminalMode> {
        // SAFETY: tcgetattr only writes the termios it is handed, which lives here.
        unsafe {
            let mut mode: libc::termios = std::mem::zeroed();
            (libc::tcgetattr(libc::STDIN_FILENO, &mut mode) == 0).then_some(TerminalMode(mode))
        }
    }

    fn restore(&self) {
        // SAFETY: the termios was filled by tcgetattr on the same descriptor.
        unsafe {
            libc::tcsetattr(libc::STDIN_FILENO, libc::TCSANOW, &self.0);
        }
        // Bracketed paste off, the cursor on a fresh line.
        print!("\x1b[?2004l\r\n");
    }
}
