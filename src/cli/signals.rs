//! Ctrl-C (SIGINT) and SIGTERM during `tactus run`: the handler only sets a flag, the
//! session stops the arm at its next tick with reason "interrupted" (E060), the recorders
//! finish (the MCAP log gets its index), and the process exits 130 or 143 like a shell
//! reports a command that a signal ended. A second signal ends the process at once, for a
//! run that does not wind down.

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Set by either signal; given to `Session::interrupt_on`.
static INTERRUPT: AtomicBool = AtomicBool::new(false);
/// The last signal that arrived (0: none).
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

/// Install the handlers; the flag they set.
pub fn install() -> std::io::Result<&'static AtomicBool> {
    for signal in [SIGINT, SIGTERM] {
        // Registered first, so it sees the flag as the previous signal left it.
        flag::register_conditional_shutdown(signal, 128 + signal, &INTERRUPT)?;
        flag::register_usize(signal, &SIGNAL, signal as usize)?;
        flag::register(signal, &INTERRUPT)?;
    }
    Ok(&INTERRUPT)
}

/// The exit status for the signal that interrupted the run: 128 + its number (130 for
/// SIGINT, 143 for SIGTERM); `None` when none arrived.
pub fn exit_code() -> Option<u8> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => u8::try_from(128 + s).ok(),
    }
}
