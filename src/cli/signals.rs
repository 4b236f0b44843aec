//! Ctrl-C (SIGINT) and SIGTERM during `tactus run`: the handler only sets a flag, the
//! session stops the arm at its next tick with reason "interrupted" (E060), the recorders
//! finish (the MCAP log gets its index), and the process exits 130 or 143 like a shell
//! reports a command that a signal ended. A second signal ends the process at once, for a
//! run that does not wind down.
//!
//! The other signals whose default is to end the process are taken as SIGTERM is: SIGHUP
//! (the terminal closed: a tester's tmux session closed while the REPL logged), SIGQUIT,
//! SIGALRM, SIGUSR1 and SIGUSR2. Each had ended the run where it stood, the arm unbraked
//! and the log without its summary section, which the official reader then refused.

use signal_hook::consts::{SIGALRM, SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGUSR1, SIGUSR2};

/// The signals that end a run or a REPL session as SIGTERM does.
const LIKE_TERM: [i32; 6] = [SIGTERM, SIGHUP, SIGQUIT, SIGALRM, SIGUSR1, SIGUSR2];
use signal_hook::flag;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Set by either signal; given to `Session::interrupt_on`.
static INTERRUPT: AtomicBool = AtomicBool::new(false);
/// The last signal that arrived (0: none).
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

/// Install the handlers; the flag they set.
pub fn install() -> std::io::Result<&'static AtomicBool> {
    for signal in std::iter::once(SIGINT).chain(LIKE_TERM) {
        // Registered first, so it sees the flag as the previous signal left it.
        flag::register_conditional_shutdown(signal, 128 + signal, &INTERRUPT)?;
        flag::register_usize(signal, &SIGNAL, signal as usize)?;
        flag::register(signal, &INTERRUPT)?;
    }
    crate::io::cancel_on(&INTERRUPT);
    Ok(&INTERRUPT)
}

/// After a run a signal stopped: the flag cleared, so that the outputs the README promises
/// after an interrupted run (summary, plots, log) are still written, and a further signal
/// while the figures are drawn stops the drawing ([`crate::io::cancelled`]). The exit
/// status stays the first signal's.
pub fn rearm() {
    INTERRUPT.store(false, Ordering::SeqCst);
}

/// The exit status for the signal that interrupted the run: 128 + its number (130 for
/// SIGINT, 143 for SIGTERM, 129 for SIGHUP); `None` when none arrived.
pub fn exit_code() -> Option<u8> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => u8::try_from(128 + s).ok(),
    }
}

/// Set by SIGTERM in the REPL: the session ends (the arm braked, the log finished).
static TERMINATE: AtomicBool = AtomicBool::new(false);

/// The REPL's handlers: SIGINT sets the interrupt flag (the running command stops, the
/// session goes on; a second one while the first is handled ends the process); SIGTERM (and
/// the signals [`LIKE_TERM`] names) sets
/// it too, so a running command stops, and sets [`terminate_flag`], which ends the session,
/// whether a command runs, the prompt waits or a `load` blocks (a second SIGTERM ends the
/// process at once). Returns the interrupt flag.
pub fn install_repl() -> std::io::Result<&'static AtomicBool> {
    flag::register_conditional_shutdown(SIGINT, 128 + SIGINT, &INTERRUPT)?;
    flag::register_usize(SIGINT, &SIGNAL, SIGINT as usize)?;
    flag::register(SIGINT, &INTERRUPT)?;
    for signal in LIKE_TERM {
        flag::register_conditional_shutdown(signal, 128 + signal, &TERMINATE)?;
        flag::register_usize(signal, &SIGNAL, signal as usize)?;
        flag::register(signal, &TERMINATE)?;
        flag::register(signal, &INTERRUPT)?;
    }
    crate::io::cancel_on(&INTERRUPT);
    Ok(&INTERRUPT)
}

/// Run `command` (`tactus plot`, `tactus mesh`: outputs drawn for seconds) with the
/// handlers installed: a signal stops the drawing at the next figure, the staged files are
/// removed, and the exit status is 128 + the signal, as after a run (a tester's SIGTERM
/// during `mesh --out` left its staged 37 MB picture behind).
pub fn guarded(command: impl FnOnce() -> u8) -> u8 {
    if let Err(e) = install() {
        tell!("warning: Ctrl-C cannot stop this cleanly: {e}");
    }
    let code = command();
    exit_code().unwrap_or(code)
}

/// The flag SIGTERM sets under [`install_repl`].
pub fn terminate_flag() -> &'static AtomicBool {
    &TERMINATE
}
