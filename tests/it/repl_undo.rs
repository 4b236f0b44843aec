//! The REPL's `undo` (issue 19.3): its cost does not grow with the session, and a session
//! that undid a command goes on bit for bit as one that never ran it.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use tactus::repl::session::{SessionOptions, TeachSession, Work};
use tactus::repl::transcript::Transcript;

/// A session on the bundled whiteboard, fed `lines` one by one as the prompt would; its
/// transcript and what it cost.
fn session(lines: &[&str]) -> (TeachSession, String) {
    session_with(lines, SessionOptions::default())
}

fn session_with(lines: &[&str], options: SessionOptions) -> (TeachSession, String) {
    let mut out = Vec::new();
    let session = {
        let mut t = Transcript::new(&mut out, false);
        let mut s = tactus::repl::open(None, options, &mut t).expect("session");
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

fn lines(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("tactus-repl-undo-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

const PREFIX: [&str; 4] = [
    "move linear to start speed 0.25 m/s",
    "zero sensor",
    "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }",
    "wipe in board { force z 10 N; path line to (0, -0.2, 0) m; speed 0.05 m/s }",
];

/// What runs after the undo (or in its place): a logged wipe under contact, a retreat,
/// `where`, and `save`.
fn suffix(dir: &std::path::Path, name: &str) -> Vec<String> {
    let p = |ext: &str| dir.join(format!("{name}.{ext}")).display().to_string();
    vec![
        format!("log start {}", p("mcap")),
        "wipe in board { force z 10 N; path line to (0, 0.1, 0) m; speed 0.05 m/s }".into(),
        "where in board".into(),
        "retreat 20 mm speed 0.05 m/s".into(),
        "log stop".into(),
        format!("save {}", p("tact")),
    ]
}

/// After `undo`, the session goes on bit for bit as one that never ran the undone
/// command: the same transcript, step reports, joint angles, simulated time, log bytes and
/// saved script. The undone command is a wipe under contact with a noisy sensor, so the
/// copy must carry the contact pairs, the sensor's noise generator and delay line, and the
/// press the hold keeps.
#[test]
fn after_undo_the_session_is_the_one_that_never_ran_the_command() {
    let (da, db) = (scratch("determinism-a"), scratch("determinism-b"));
    let undone = "wipe in board { force z 12 N; path line to (0, -0.05, 0) m; speed 0.08 m/s }";
    let mut a: Vec<String> = PREFIX.iter().map(|s| s.to_string()).collect();
    a.extend([undone.to_string(), "undo".into()]);
    a.extend(suffix(&da, "s"));
    let mut b: Vec<String> = PREFIX.iter().map(|s| s.to_string()).collect();
    b.extend(suffix(&db, "s"));
    // The realistic sensor: noise (its generator's state must be copied), a delay line, a
    // bias that `zero sensor` removes, the transmitted wrench.
    let mut options = SessionOptions::default();
    options.run.sim.sensor = tactus::sim::SensorConfig::realistic(7);
    let (mut sa, ta) = session_with(&lines(&a), options);
    let (mut sb, tb) = session_with(&lines(&b), options);
    let (_, tp) = session_with(&PREFIX, options);
    assert!(ta.contains("undone: wipe in board"), "{ta}");
    assert!(ta.contains("the arm is back where it was before it"), "{ta}");
    assert!(!ta.contains("replayed the session"), "{ta}");
    assert!(!ta.contains("error[") && !ta.contains("STOP"), "{ta}");
    // What each session printed after the common prefix (and, for a, the undo).
    let after_undo = &ta[ta.find("undone: ").expect("undone")..];
    let after_undo = &after_undo[after_undo.find('\n').expect("line") + 1..];
    let after_prefix = tb
        .strip_prefix(tp.as_str())
        .expect("b begins with the prefix's transcript");
    let (na, nb) = (da.display().to_string(), db.display().to_string());
    assert_eq!(after_undo.replace(&na, "DIR"), after_prefix.replace(&nb, "DIR"));
    let (ra, time_a, sat_a) = sa.reports();
    let (rb, time_b, sat_b) = sb.reports();
    assert_eq!(ra, rb);
    assert_eq!((time_a.to_bits(), sat_a), (time_b.to_bits(), sat_b));
    let bits = |q: Vec<f64>| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(sa.q()), bits(sb.q()));
    let read = |d: &std::path::Path, n: &str| std::fs::read(d.join(n)).expect(n);
    let log = read(&da, "s.mcap");
    assert!(log.len() > 10_000);
    assert!(log == read(&db, "s.mcap"), "the logs differ");
    assert_eq!(read(&da, "s.tact"), read(&db, "s.tact"));
    eprintln!(
        "after undo: {} steps, {time_a:.3} s simulated, log {} bytes, identical",
        ra.len(),
        log.len()
    );
    let _ = std::fs::remove_dir_all(&da);
    let _ = std::fs::remove_dir_all(&db);
}

/// The memory is bounded: at most `UNDO_SNAPSHOTS` commands are kept; an undo past them
/// replays the session from the start (and says so), as every undo did before.
#[test]
fn undo_keeps_a_bounded_number_of_snapshots() {
    let n = tactus::repl::session::UNDO_SNAPSHOTS + 2;
    let mut lines = vec!["wait 0.002 s"; n];
    lines.extend(vec!["undo"; n]);
    let mut out = Vec::new();
    let mut deepest = 0;
    let mut s = {
        let mut t = Transcript::new(&mut out, false);
        let mut s = tactus::repl::open(None, SessionOptions::default(), &mut t).expect("session");
        for line in &lines {
            tactus::repl::execute(&mut s, line, &mut t);
            deepest = deepest.max(s.undo_depth());
        }
        s
    };
    let t = String::from_utf8(out).expect("utf-8");
    assert_eq!(deepest, tactus::repl::session::UNDO_SNAPSHOTS);
    assert_eq!(
        t.matches("the arm is back where it was before it").count(),
        n - 2,
        "{t}"
    );
    assert_eq!(t.matches("replayed the session from the start").count(), 2, "{t}");
    assert_eq!(t.matches("this one is older").count(), 2, "{t}");
    assert_eq!(s.time(), 0.0, "every wait undone");
}

/// As a user would, in a real terminal (tmux): teach two poses, move to both, `undo` the
/// two moves, `next` (nothing to step), `save`; then load the saved script and step it
/// with `next`. The saved script checks clean and runs. Skips when tmux is not installed.
#[test]
fn teach_undo_twice_next_save_in_a_real_terminal() {
    use std::process::Command;
    let dir = scratch("tmux");
    let command = format!(
        "cd {} && TACTUS_HISTORY={} {} repl",
        dir.display(),
        dir.join("history").display(),
        env!("CARGO_BIN_EXE_tactus")
    );
    let Some(t) = crate::common::tmux::Tmux::start("tactus-undo", 200, 60, &command) else {
        return;
    };
    t.wait_for("tactus>", 1);
    t.line("jog J1 +10 deg", " done", 1);
    t.line("teach p1", "taught: p1", 1);
    t.line("jog J2 +5 deg", " done", 2);
    t.line("teach p2", "taught: p2", 1);
    t.line("move to home", " done", 3);
    t.line("move to p1", " done", 4);
    t.line("undo", "undone: move to p1", 1);
    t.line("undo", "undone: move to home", 1);
    t.line("next", "nothing to run", 1);
    t.line("where", "simulated", 1);
    t.line("save taught.tact", "saved `taught.tact`", 1);
    t.line("load taught.tact", "loaded `taught.tact`", 1);
    t.line("next", " done", 5);
    t.line("next", " done", 6);
    let s = t.screen();
    t.quit();
    drop(t);
    assert_eq!(s.matches("the arm is back where it was before it").count(), 2, "{s}");
    assert!(s.contains("it checks clean"), "{s}");
    assert!(!s.contains("error"), "{s}");
    let text = std::fs::read_to_string(dir.join("taught.tact")).expect("saved");
    assert!(text.contains("p1 = joints") && text.contains("p2 = joints"), "{text}");
    assert!(!text.contains("move to p1"), "an undone move was saved:\n{text}");
    let tactus = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_tactus"))
            .args(args)
            .current_dir(&dir)
            .output()
            .expect("tactus")
    };
    let check = tactus(&["check", "taught.tact"]);
    assert_eq!(
        check.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let run = tactus(&["run", "taught.tact", "-q"]);
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
