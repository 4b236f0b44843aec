//! The teaching REPL (`tactus repl`): golden transcripts fed from command files, the saved
//! script checked and run, stepping against `tactus run`, and a real terminal under tmux.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tactus::diag::SourceFile;
use tactus::plan::{from_pose, FsLoader, StepKind};
use tactus::runtime::{RunOptions, Session};

/// A REPL in `dir` reading piped commands, its transcript on a piped stdout (stderr
/// inherited), no colours: for tests that type with pauses in between.
fn spawn_repl(args: &[&str], dir: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start tactus")
}

fn tactus(args: &[&str], dir: &Path, stdin: &str) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start tactus");
    // A REPL that exits early (a script that does not load) reads none of it.
    let _ = child.stdin.take().expect("stdin").write_all(stdin.as_bytes());
    child.wait_with_output().expect("run tactus")
}

fn scratch(name: &str) -> common::Scratch {
    common::Scratch::new(&format!("repl-{name}"))
}

fn golden(name: &str) -> (String, PathBuf) {
    let dir = common::root().join("tests/golden/repl");
    let input = std::fs::read_to_string(dir.join(format!("{name}.in"))).expect("input");
    (input, dir.join(format!("{name}.transcript")))
}

/// Jog, teach two poses, move between them, a refused jog, a malformed line, contact, a
/// protective stop, undo, save: the transcript is pinned, the saved file checks and runs,
/// and its run reaches the taught poses within 0.1 mm.
#[test]
fn teaching_transcript_and_the_saved_script() {
    let (input, expected) = golden("teach");
    let dir = scratch("teach");
    let out = tactus(&["repl"], &dir, &input);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let transcript = String::from_utf8(out.stdout).expect("utf-8");
    assert!(!transcript.contains('\x1b'), "escape codes in a plain transcript");
    let mut g = common::Golden::new();
    g.check(&expected, &transcript);
    if let Some(report) = g.report() {
        panic!("{report}");
    }
    // The malformed line was shown, and the session went on.
    assert!(transcript.contains("error[E022]: unknown pose `abov`"), "{transcript}");
    assert!(transcript.contains("protective stop"), "{transcript}");

    let saved = dir.join("taught.tact");
    let check = tactus(&["check", "taught.tact"], &dir, "");
    assert_eq!(
        check.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let run = tactus(&["run", "taught.tact", "-q"], &dir, "");
    assert_eq!(run.status.code(), Some(0), "{}", String::from_utf8_lossy(&run.stderr));
    let text = std::fs::read_to_string(&saved).expect("saved");
    assert!(
        !text.contains("policy conventional"),
        "the stopped wipe was saved:\n{text}"
    );
    assert!(!text.contains("oops"), "the undone pose was saved:\n{text}");

    // Run the saved script step by step: at the end of every move to a taught pose, the
    // TCP is where it was taught.
    let source = SourceFile::new("taught.tact", text.clone());
    let plan = tactus::plan::compile(&source, &FsLoader::for_script(&saved))
        .0
        .expect("plan");
    let taught = taught_poses(&text);
    assert_eq!(taught.len(), 2, "two taught poses in:\n{text}");
    let model = &plan.robot.model;
    let tcp = from_pose(&plan.tool.tcp);
    let mut session = Session::simulated(&plan, RunOptions::default()).expect("session");
    let mut reached = 0;
    let mut worst: f64 = 0.0;
    for step in &plan.steps {
        session.steps(std::slice::from_ref(step)).expect("no stop");
        let StepKind::MoveJoint { target, .. } = &step.kind else {
            continue;
        };
        for (name, q) in &taught {
            if q.iter().zip(target).all(|(a, b)| (a - b).abs() < 1e-12) {
                let err = (session.tcp_pose().translation.vector - (model.tip_pose(q) * tcp).translation.vector).norm();
                assert!(
                    err < 1e-4,
                    "move to {name}: TCP {:.4} mm from the taught pose",
                    err * 1e3
                );
                worst = worst.max(err);
                reached += 1;
            }
        }
    }
    assert!(reached >= 3, "moves to taught poses: {reached}");
    eprintln!("taught poses reached within {:.4} mm", worst * 1e3);
}

/// `NAME = joints (…) deg` declarations of a saved script, in rad.
fn taught_poses(text: &str) -> Vec<(String, Vec<f64>)> {
    text.lines()
        .filter(|l| l.contains("// TCP"))
        .filter_map(|l| {
            let (name, rest) = l.split_once(" = joints (")?;
            let (values, _) = rest.split_once(')')?;
            let q = values
                .split(',')
                .map(|v| v.trim().parse::<f64>().map(f64::to_radians))
                .collect::<Result<Vec<_>, _>>()
                .ok()?;
            Some((name.to_string(), q))
        })
        .collect()
}

/// Stepping the whiteboard program: breakpoints, `where`, commands refused while steps
/// are left, the summary at the end; pinned, and each step's line is the one `tactus run`
/// prints.
#[test]
fn stepping_the_whiteboard_gives_the_run_s_step_results() {
    let (input, expected) = golden("step");
    let root = common::root();
    let out = tactus(&["repl", "programs/wipe_whiteboard.tact"], &root, &input);
    assert_eq!(out.status.code(), Some(0));
    let transcript = String::from_utf8(out.stdout).expect("utf-8");
    let mut g = common::Golden::new();
    g.check(&expected, &transcript);
    if let Some(report) = g.report() {
        panic!("{report}");
    }
    let run = tactus(&["run", "programs/wipe_whiteboard.tact"], &root, "");
    let summary = String::from_utf8(run.stdout).expect("utf-8");
    let is_step = |l: &&str| l.contains(". line ") && l.contains(" s  ");
    let steps: Vec<&str> = summary.lines().filter(is_step).collect();
    assert_eq!(steps.len(), 7, "{summary}");
    // `next` and `continue` printed every step's line as the run did, in order, before
    // the summary repeats them.
    let stepped: Vec<&str> = transcript.lines().filter(is_step).take(steps.len()).collect();
    assert_eq!(stepped, steps);
    assert!(
        transcript.contains(summary.trim_end()),
        "the run's summary is not in the transcript"
    );
    // `next` alone, once per step: the same lines again.
    let out = tactus(
        &["repl", "programs/wipe_whiteboard.tact"],
        &root,
        &"next\n".repeat(steps.len()),
    );
    let nexted = String::from_utf8(out.stdout).expect("utf-8");
    let stepped: Vec<&str> = nexted.lines().filter(is_step).take(steps.len()).collect();
    assert_eq!(stepped, steps);
}

/// The runtime's side of stepping: a session suspended and resumed after every step
/// reports exactly what one uninterrupted run reports.
#[test]
fn suspend_and_resume_between_steps_changes_nothing() {
    let plan = common::program_plan("wipe_whiteboard");
    let whole = tactus::runtime::run(&plan, RunOptions::default()).expect("run");
    let (mut world, mut held) = Session::simulated(&plan, RunOptions::default())
        .expect("session")
        .suspend();
    for step in &plan.steps {
        let mut s = Session::resume(&plan, world, held, RunOptions::default());
        s.steps(std::slice::from_ref(step)).expect("no stop");
        (world, held) = s.suspend();
    }
    assert_eq!(held.reports(), whole.steps.as_slice());
}

/// A line that is not a complete statement and a bad REPL command are diagnosed, and the
/// session answers the next line.
#[test]
fn errors_never_end_the_session() {
    let dir = scratch("errors");
    let out = tactus(
        &["repl"],
        &dir,
        "jog x +5 deg\nmove to\nwipe in board { force z 10 m }\nbreak zero\nload no/such.tact\njog x +2 m\njog J9 +1 deg\njog rz 1e308 deg\nwhere\n",
    );
    assert_eq!(out.status.code(), Some(0));
    let t = String::from_utf8(out.stdout).expect("utf-8");
    assert!(t.contains("is a length"), "{t}");
    assert!(t.contains("error[E"), "{t}");
    assert!(t.contains("cannot read `no/such.tact`"), "{t}");
    assert!(t.contains("refused: the x jog leaves the arm's reach"), "{t}");
    assert!(t.contains("no joint `J9`: the arm has J1 … J6"), "{t}");
    assert!(t.trim_end().ends_with("simulated"), "`where` did not answer last:\n{t}");
}

/// A real terminal: tab completion, history (Up), and Ctrl-C during a wipe stops the arm
/// and returns the prompt. Skips when tmux is not installed.
#[test]
fn a_real_terminal_under_tmux() {
    let dir = scratch("tmux");
    let command = format!(
        "TACTUS_HISTORY={} {} repl --realtime",
        dir.join("history").display(),
        env!("CARGO_BIN_EXE_tactus")
    );
    let Some(t) = common::tmux::Tmux::start("tactus-repl", 160, 50, &command) else {
        return;
    };
    t.wait_for("tactus>", 1);
    // Completion: `wh` + Tab completes to `where`.
    t.keys(&["wh", "Tab"]);
    t.wait_for("tactus> where", 1);
    t.keys(&["Enter"]);
    t.wait_for("simulated", 1);
    // History: Up brings `where` back.
    t.keys(&["Up"]);
    t.wait_for("tactus> where", 2);
    t.keys(&["Enter"]);
    t.wait_for("simulated", 2);
    // Names complete too: `ho` + Tab is the pose `home`.
    t.keys(&["move to ho", "Tab"]);
    t.wait_for("tactus> move to home", 1);
    t.keys(&["Enter"]);
    // (Lines typed while a command runs are dropped when the editor takes the terminal
    // back, so each waits for the step before.)
    t.wait_for("line  26 move", 1);
    t.line("move linear to start speed 0.25 m/s", "line  27 move linear", 1);
    t.line(
        "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }",
        "guard fired",
        1,
    );
    t.keys(&[
        "wipe in board { force z 10 N; path line to (0, 0.3, 0) m; speed 0.02 m/s }",
        "Enter",
    ]);
    std::thread::sleep(std::time::Duration::from_secs(2));
    t.keys(&["C-c"]);
    t.wait_for("interrupted: the arm is at rest", 1);
    t.line("where", "simulated", 3);
    // Between commands the arm stays simulated on a terminal: a second later, `where`
    // shows more simulated time.
    std::thread::sleep(std::time::Duration::from_secs(1));
    t.line("where", "simulated", 4);
    let s = t.screen();
    t.quit();
    drop(t);
    assert!(s.contains("STOPPED"), "{s}");
    let times: Vec<f64> = s
        .lines()
        .filter_map(|l| l.strip_prefix("time    "))
        .filter_map(|l| l.trim_end_matches(" s simulated").trim().parse().ok())
        .collect();
    let last = &times[times.len() - 2..];
    assert!(
        last[1] - last[0] > 0.5,
        "simulated time between the last two `where`s: {times:?}"
    );
    let history = std::fs::read_to_string(dir.join("history")).expect("history file");
    assert!(
        history.contains("where") && history.contains("wipe in board"),
        "{history}"
    );
}

/// The TCP position (mm) and the simulated time (s) of every `where` in a transcript.
fn where_readings(transcript: &str) -> Vec<([f64; 3], f64)> {
    let number = |s: &str| s.trim().parse::<f64>().expect("a number");
    let mut tcp = None;
    let mut out = Vec::new();
    for line in transcript.lines() {
        if let Some(rest) = line.strip_prefix("tcp     (") {
            let xyz: Vec<f64> = rest.split(')').next().expect("tcp").split(',').map(number).collect();
            tcp = Some([xyz[0], xyz[1], xyz[2]]);
        }
        if let Some(rest) = line.strip_prefix("time    ") {
            let time = number(rest.trim_end_matches(" s simulated"));
            out.push((tcp.take().expect("tcp before time"), time));
        }
    }
    out
}

/// Two `where`s half a second apart on a pipe: with `--hold-between-commands` the arm was
/// simulated in between (time advanced by about the pause, never more than the wall time
/// the process lived) and held its pose under gravity within 0.1 mm; without it the
/// transcript shows no time passing, as a golden transcript needs.
#[test]
fn between_commands_the_arm_holds_or_pauses() {
    let dir = scratch("hold");
    let pause = std::time::Duration::from_millis(500);
    let run = |args: &[&str]| {
        let began = std::time::Instant::now();
        let mut child = spawn_repl(args, &dir);
        let mut stdin = child.stdin.take().expect("stdin");
        writeln!(stdin, "where").expect("first where");
        std::thread::sleep(pause);
        writeln!(stdin, "where").expect("second where");
        drop(stdin);
        let out = child.wait_with_output().expect("run tactus");
        assert_eq!(out.status.code(), Some(0));
        let transcript = String::from_utf8(out.stdout).expect("utf-8");
        let readings = where_readings(&transcript);
        assert_eq!(readings.len(), 2, "{transcript}");
        (readings, began.elapsed().as_secs_f64())
    };
    let (held, lived) = run(&["repl", "--hold-between-commands"]);
    let advanced = held[1].1 - held[0].1;
    assert!(
        advanced > 0.5 * pause.as_secs_f64(),
        "only {advanced:.3} s simulated over a {pause:?} pause"
    );
    assert!(
        advanced <= lived + 0.01,
        "{advanced:.3} s simulated in {lived:.3} s of wall time"
    );
    let drift = (0..3)
        .map(|i| (held[1].0[i] - held[0].0[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(drift < 0.1, "the TCP drifted {drift:.3} mm while holding");

    let (paused, _) = run(&["repl"]);
    assert_eq!(paused[0], paused[1], "time passed between commands on a pipe");
}

/// A command that stops the arm (a `hold` taken 30 mm off the board, where the contact it
/// presses is lost at once), with the hold on between commands: exactly one E060, pointing
/// at that command, and the session goes on: `where` answers, and a `retreat` runs from
/// where the arm rests. (A move pushed into the board, which this test used, is refused by
/// the checker now: E076.)
#[test]
fn a_stopped_command_and_the_session_goes_on_while_holding() {
    let dir = scratch("hold-stop");
    let mut child = spawn_repl(&["repl", "--hold-between-commands"], &dir);
    let mut stdin = child.stdin.take().expect("stdin");
    writeln!(
        stdin,
        "move linear to start speed 0.25 m/s\n\
         contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }}\n\
         retreat 30 mm speed 0.05 m/s\n\
         hold in board {{ force z 10 N; for 1 s }}"
    )
    .expect("commands");
    std::thread::sleep(std::time::Duration::from_millis(500));
    writeln!(stdin, "where in board\nretreat 40 mm speed 0.05 m/s\nwhere").expect("more commands");
    drop(stdin);
    let out = child.wait_with_output().expect("run tactus");
    assert_eq!(out.status.code(), Some(0));
    let t = String::from_utf8(out.stdout).expect("utf-8");
    let stop = t
        .find("error[E060]: contact lost")
        .expect("no stop on the hold in the air");
    assert!(t[stop..].contains("hold in board"), "the stop points elsewhere:\n{t}");
    assert_eq!(
        t.matches("error[E060]").count(),
        1,
        "the resting arm stopped again:\n{t}"
    );
    let after = &t[stop..];
    assert!(after.contains("retreat") && after.contains("done"), "{t}");
    assert_eq!(where_readings(after).len(), 2, "{t}");
}

/// With the hold on, `log start` records the time the arm held between commands: the
/// log fills while nobody types.
#[test]
fn the_log_records_the_hold_between_commands() {
    let dir = scratch("hold-log");
    let mut child = spawn_repl(&["repl", "--hold-between-commands"], &dir);
    let mut stdin = child.stdin.take().expect("stdin");
    writeln!(stdin, "log start h.mcap").expect("log start");
    std::thread::sleep(std::time::Duration::from_millis(400));
    writeln!(stdin, "log stop").expect("log stop");
    drop(stdin);
    let out = child.wait_with_output().expect("run tactus");
    let t = String::from_utf8(out.stdout).expect("utf-8");
    assert!(t.contains("log: `h.mcap`"), "{t}");
    let bytes = std::fs::read(dir.join("h.mcap")).expect("log file");
    let times: Vec<f64> = mcap::MessageStream::new(&bytes)
        .expect("mcap")
        .map(|m| m.expect("message"))
        .filter(|m| m.channel.topic == "/tick")
        .map(|m| m.log_time as f64 * 1e-9)
        .collect();
    let span = times.iter().copied().fold(f64::MIN, f64::max) - times.iter().copied().fold(f64::MAX, f64::min);
    assert!(
        times.len() > 100 && span > 0.2,
        "{} poses over {span:.3} s",
        times.len()
    );
}

/// `log start` / `log stop` record the commands between them, and only those.
#[test]
fn log_start_and_stop_record_the_commands_between_them() {
    let dir = scratch("log");
    let out = tactus(
        &["repl"],
        &dir,
        "jog J3 +5 deg\nlog start s.mcap\njog J2 -3 deg\nlog stop\n",
    );
    let t = String::from_utf8(out.stdout).expect("utf-8");
    assert!(t.contains("log: `s.mcap`"), "{t}");
    // The first jog's duration, as its step line gives it.
    let first: f64 = t
        .lines()
        .find(|l| l.contains("1. line"))
        .and_then(|l| l.split_whitespace().nth(4))
        .and_then(|d| d.parse().ok())
        .expect("first step line");
    let bytes = std::fs::read(dir.join("s.mcap")).expect("log file");
    // The ticks (the plan is logged once, at time 0).
    let times: Vec<u64> = mcap::MessageStream::new(&bytes)
        .expect("mcap")
        .map(|m| m.expect("message"))
        .filter(|m| m.channel.topic == "/tick")
        .map(|m| m.log_time)
        .collect();
    assert!(times.len() > 100, "{} messages", times.len());
    let earliest = times.iter().min().copied().unwrap_or(0) as f64 * 1e-9;
    assert!(
        earliest >= first - 1e-9,
        "a message at {earliest} s, before the log started at {first} s"
    );
}

/// A script loaded from another folder, run to its end, extended and saved elsewhere: the
/// saved file finds the robot's URDF (its absolute path) and checks.
#[test]
fn a_loaded_script_saved_elsewhere_still_finds_its_robot() {
    let dir = scratch("elsewhere");
    let script = common::root().join("programs/wipe_whiteboard.tact");
    let saved = dir.join("extended.tact");
    let input = format!("continue\njog J1 -5 deg\nteach done\nsave {}\n", saved.display());
    let out = tactus(&["repl", script.to_str().expect("path")], &dir, &input);
    let t = String::from_utf8(out.stdout).expect("utf-8");
    assert!(t.contains("it checks clean"), "{t}");
    let text = std::fs::read_to_string(&saved).expect("saved");
    let urdf = common::root()
        .join("programs/robots/rpy6.urdf")
        .canonicalize()
        .expect("urdf");
    assert!(text.contains(&format!("{:?}", urdf.display().to_string())), "{text}");
    assert!(text.contains("done = joints ("), "{text}");
    let check = tactus(&["check", saved.to_str().expect("path")], &dir, "");
    assert_eq!(
        check.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}

/// `--live`: a Foxglove client connected to the REPL's live view receives the TCP pose
/// while a jog typed at the prompt runs.
#[test]
fn the_live_view_streams_a_typed_command() {
    use std::io::{BufRead, BufReader};
    use tungstenite::client::IntoClientRequest;
    use tungstenite::Message;
    let dir = scratch("live");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(["repl", "--live", "--port", "0"])
        .current_dir(&dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start tactus");
    let mut stdin = child.stdin.take().expect("stdin");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let mut url = None;
    for _ in 0..20 {
        let mut line = String::new();
        if stdout.read_line(&mut line).expect("read") == 0 {
            break;
        }
        url = line
            .split_whitespace()
            .find(|w| w.starts_with("ws://127.0.0.1:"))
            .map(str::to_string);
        if url.is_some() {
            break;
        }
    }
    let url = url.expect("the live view's address");
    std::thread::spawn(move || std::io::copy(&mut stdout, &mut std::io::sink()));
    let mut request = url.as_str().into_client_request().expect("request");
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().expect("header"));
    let (mut socket, _) = tungstenite::connect(request).expect("connect");
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        tcp.set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .expect("timeout");
    }
    let mut tcp_channel = None;
    let mut jogged = false;
    let mut received = false;
    for _ in 0..2000 {
        let Ok(msg) = socket.read() else { break };
        match msg {
            Message::Text(text) => {
                let v: serde_json::Value = serde_json::from_str(&text).expect("json");
                if v["op"] != "advertise" {
                    continue;
                }
                for c in v["channels"].as_array().expect("channels") {
                    if c["topic"] == "/pose/tcp" {
                        tcp_channel = Some(c["id"].clone());
                    }
                }
                if let (Some(id), false) = (&tcp_channel, jogged) {
                    let subscribe =
                        serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": id}]});
                    socket.send(Message::text(subscribe.to_string())).expect("subscribe");
                    writeln!(stdin, "jog J3 +5 deg").expect("type");
                    jogged = true;
                }
            }
            Message::Binary(data) if data.first() == Some(&1) && data.len() >= 13 => {
                received = u32::from_le_bytes(data[1..5].try_into().expect("id")) == 1;
                if received {
                    break;
                }
            }
            _ => {}
        }
    }
    writeln!(stdin, "quit").expect("quit");
    let status = child.wait().expect("exit");
    assert!(jogged, "the live view advertised no /pose/tcp");
    assert!(received, "no TCP pose arrived while the jog ran");
    assert_eq!(status.code(), Some(0));
}

/// Lines made of the REPL's and the language's words in any order never end the session
/// with a panic, and the session answers `where` after them.
#[test]
fn random_lines_never_panic() {
    use proptest::prelude::*;
    use tactus::repl::session::{bundled_scene, EntryKind, SceneSource, SessionOptions, TeachSession};
    use tactus::repl::transcript::Transcript;
    const WORDS: &[&str] = &[
        "jog", "J3", "J0", "x", "rz", "+5", "-1e308", "NaN", "deg", "mm", "N", "in", "board", "world", "where",
        "teach", "p", "undo", "list", "break", "44", "next", "continue", "show", "plan", "policy", "case4", "move",
        "to", "home", "start", "linear", "{", "}", "wipe", "force", "z", "10", "help", "set", "(", ")", ",",
    ];
    let mut sink = Vec::new();
    let mut t = Transcript::new(&mut sink, false);
    let mut session = TeachSession::open(
        bundled_scene(),
        EntryKind::Scene,
        SceneSource::Bundled,
        SessionOptions::default(),
        &mut t,
    )
    .expect("the bundled scene");
    let line = proptest::collection::vec(proptest::sample::select(WORDS), 1..8).prop_map(|w| w.join(" "));
    {
        // The runner's closure is `Fn`: the session and transcript are borrowed per case.
        let state = std::cell::RefCell::new((&mut session, &mut t));
        proptest!(ProptestConfig::with_cases(64), |(lines in proptest::collection::vec(line, 1..4))| {
            let mut guard = state.borrow_mut();
            let (session, t) = &mut *guard;
            for l in &lines {
                tactus::repl::execute(session, l, t);
            }
        });
    }
    assert!(tactus::repl::execute(&mut session, "where", &mut t));
    let text = String::from_utf8(sink).expect("utf-8");
    let tail: Vec<&str> = text.lines().rev().take(40).collect();
    assert!(text.trim_end().ends_with("simulated"), "{tail:?}");
}

/// `tactus repl SCRIPT` exits 2 for a file it cannot read and 1 for a script with errors
/// (diagnostics printed), like `tactus check`.
#[test]
fn a_script_that_does_not_load_is_an_exit_status() {
    let root = common::root();
    let missing = tactus(&["repl", "no/such.tact"], &root, "");
    assert_eq!(missing.status.code(), Some(2));
    let bad = tactus(&["repl", "tests/golden/diag/four_mistakes.tact"], &root, "where\n");
    assert_eq!(bad.status.code(), Some(1));
    let t = String::from_utf8(bad.stdout).expect("utf-8");
    assert!(t.contains("has 4 errors"), "{t}");
}

/// A command whose tool is held back along its path shows its E121, as `tactus run` does
/// (tester round 6: the REPL printed the "held back" lines and no error).
#[test]
fn a_held_back_command_shows_its_e121() {
    let dir = scratch("held");
    let script = common::held_back_script();
    std::fs::write(dir.join("held.tact"), script).expect("write");
    let out = tactus(&["repl", "held.tact"], &dir, "continue\n");
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("error[E121]: the tool was held back"), "{text}");
}
