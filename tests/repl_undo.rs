//! The REPL's `undo` (issue 19.3): its cost does not grow with the session, and a session
//! that undid a command goes on bit for bit as one that never ran it.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use tactus::repl::session::{SessionOptions, TeachSession, Work};
use tactus::repl::transcript::Transcript;

/// A session on the bundled whiteboard, fed `lines` one by one as the prompt would; its
/// transcript and what it cost.
fn session(lines: &[&str]) -> (TeachSession, String) {
    let mut out = Vec::new();
    let session = {
        let mut t = Transcript::new(&mut out, false);
        let mut s = tactus::repl::open(None, SessionOptions::default(), &mut t).expect("session");
        for line in lines {
            tactus::repl::execute(&mut s, line, &mut t);
        }
        s
    };
    (session, String::from_utf8(out).expect("utf-8"))
}

/// One round of teaching: two moves, the second undone and typed again. Every round ends
/// at `home`, where the session starts, so that each costs the same.
const ROUND: [&str; 4] = ["move to start", "move to home", "undo", "move to home"];

fn rounds(n: usize) -> Work {
    let lines: Vec<&str> = ROUND.iter().copied().cycle().take(ROUND.len() * n).collect();
    let (s, t) = session(&lines);
    assert_eq!(t.matches("undone: move to home").count(), n, "{t}");
    assert!(!t.contains("error"), "{t}");
    s.work()
}

/// 3× the rounds costs about 3× the simulated ticks (≤ 3.5×). When `undo` replayed the
/// session from the start, the k-th undo simulated every move before it: the work grew
/// with the square of the session (here ×7 for 4 → 12 rounds, ×9 in the limit).
#[test]
fn a_session_with_undos_costs_linear_work() {
    let (small, large) = (rounds(4), rounds(12));
    let ratio = large.ticks as f64 / small.ticks as f64;
    eprintln!(
        "4 rounds: {} ticks, {} bytes compiled; 12 rounds: {} ticks, {} bytes compiled; ticks ×{ratio:.2}",
        small.ticks, small.compiled_bytes, large.ticks, large.compiled_bytes
    );
    assert!(small.ticks > 0);
    assert!(ratio <= 3.5, "3× the session took {ratio:.2}× the ticks");
}
