//! Ctrl-C and SIGTERM during `tactus run`: the arm stops at the next tick with an E060
//! "interrupted", the outputs are finished (summary JSON, MCAP log with its index) and the
//! exit status is 130 or 143.
#![cfg(unix)]
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The whiteboard program with a ten-minute wait after its first move: still running when
/// the signal comes.
fn long_script(name: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("tactus-signals-{}-{name}", std::process::id()));
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(root.join("programs/robots/rpy6.urdf"), dir.join("robots/rpy6.urdf")).unwrap();
    let text = std::fs::read_to_string(root.join("programs/wipe_whiteboard.tact")).unwrap();
    let first_move = "move to home speed 30 deg/s\n";
    assert!(text.contains(first_move));
    let path = dir.join("long.tact");
    std::fs::write(
        &path,
        text.replacen(first_move, &format!("{first_move}wait 600 s\n"), 1),
    )
    .unwrap();
    path
}

/// Start the run, wait until its first step is reported, send `signal`; the exit status,
/// standard output and standard error.
fn interrupt(script: &Path, extra: &[&str], signal: libc::c_int) -> (Option<i32>, String, String) {
    let mut child: Child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .arg("run")
        .arg(script)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    while !seen.contains("step 1/") {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the run ended early:\n{seen}");
        seen.push_str(&line);
    }
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: a signal to the child this test spawned and still owns.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the run did not stop within 60 s of the signal");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    stderr.read_to_string(&mut seen).unwrap();
    let mut stdout = String::new();
    child.stdout.take().unwrap().read_to_string(&mut stdout).unwrap();
    (status.code(), stdout, seen)
}

#[test]
fn sigint_stops_the_arm_with_e060_and_exit_130() {
    let script = long_script("int");
    let (code, stdout, stderr) = interrupt(&script, &[], libc::SIGINT);
    assert_eq!(code, Some(130), "{stderr}");
    assert!(stderr.contains("error[E060]: interrupted at t = "), "{stderr}");
    assert!(stderr.contains("protective stop during this `wait`"), "{stderr}");
    assert!(
        stderr.contains("the run was interrupted (Ctrl-C or SIGTERM)"),
        "{stderr}"
    );
    assert!(stdout.contains("STOPPED: interrupted"), "{stdout}");
    let last = stdout.lines().last().unwrap();
    assert!(
        last.starts_with("protective stop at t = ") && last.ends_with(": interrupted"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(script.parent().unwrap());
}

/// SIGTERM, with every output on: the summary JSON says so and the MCAP log is complete
/// (its summary section, with the index, is written at the end).
#[test]
fn sigterm_exits_143_and_finishes_the_outputs() {
    terminated_and_finished("term", libc::SIGTERM);
}

/// The other signals that would end the process, the terminal's hang-up among them (a
/// tester's SIGHUP, SIGQUIT, SIGUSR1 and SIGALRM had ended runs where they stood, their
/// logs unreadable to the official reader), are taken as SIGTERM is.
#[test]
fn every_signal_that_ends_a_run_stops_the_arm_and_finishes_the_outputs() {
    for (name, signal) in [
        ("hup", libc::SIGHUP),
        ("quit", libc::SIGQUIT),
        ("alrm", libc::SIGALRM),
        ("usr1", libc::SIGUSR1),
        ("usr2", libc::SIGUSR2),
    ] {
        terminated_and_finished(name, signal);
    }
}

fn terminated_and_finished(name: &str, signal: libc::c_int) {
    let script = long_script(name);
    let dir = script.parent().unwrap();
    let (json, log) = (dir.join("summary.json"), dir.join("run.mcap"));
    let args = ["--summary", json.to_str().unwrap(), "--log", log.to_str().unwrap()];
    let (code, _, stderr) = interrupt(&script, &args, signal);
    assert_eq!(code, Some(128 + signal), "{name}: {stderr}");
    assert!(stderr.contains("error[E060]: interrupted at t = "), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["status"], "stopped");
    assert_eq!(v["stop"]["reason"]["kind"], "interrupted");
    assert_eq!(v["stop"]["command"], "wait");
    let bytes = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap();
    assert!(
        summary.is_some_and(|s| !s.chunk_indexes.is_empty()),
        "the log has no index"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// SIGKILL cannot be caught: the log is cut wherever the writer was. Every chunk written
/// before the kill is readable: the messages of the complete chunks come back, in time
/// order, and chunks are closed at most [`MAX_CHUNK_SPAN_S`] of simulated time apart
/// (docs/log.md), so the kill loses at most that much.
#[test]
fn a_sigkilled_run_leaves_a_log_readable_up_to_its_last_complete_chunk() {
    use mcap::read::{LinearReader, MessageStream, Options};
    use mcap::records::Record;
    const MAX_CHUNK_SPAN_S: f64 = 1.0;
    let script = long_script("kill");
    let log = script.parent().unwrap().join("killed.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(["run", script.to_str().unwrap(), "-q", "--log", log.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for a few chunks (512 KiB, uncompressed by default) to reach the disk, then kill.
    let deadline = Instant::now() + Duration::from_secs(120);
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < 1_700_000 {
        assert!(Instant::now() < deadline, "the log did not grow");
        assert!(child.try_wait().unwrap().is_none(), "the run ended before the kill");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let bytes = std::fs::read(&log).unwrap();
    // Not a finished file: no footer, so a strict reader refuses it ...
    assert!(MessageStream::new(&bytes).is_err() || mcap::Summary::read(&bytes).map_or(true, |s| s.is_none()));
    // ... but every complete chunk reads back.
    let mut chunks = Vec::new();
    for record in LinearReader::new_with_options(&bytes, Options::IgnoreEndMagic.into()).unwrap() {
        match record {
            Ok(Record::Chunk { header, .. }) => chunks.push((header.message_start_time, header.message_end_time)),
            Ok(_) => {}
            Err(_) => break, // the record the kill cut short
        }
    }
    assert!(chunks.len() >= 2, "only {} complete chunks", chunks.len());
    let mut times = Vec::new();
    for m in MessageStream::new_with_options(&bytes, Options::IgnoreEndMagic.into()).unwrap() {
        match m {
            Ok(m) => times.push(m.log_time),
            Err(_) => break,
        }
    }
    let last_chunk_end = chunks.iter().map(|c| c.1).max().unwrap();
    assert!(!times.is_empty());
    assert!(
        times.iter().max().copied() >= Some(last_chunk_end),
        "messages of the last complete chunk are missing"
    );
    for pair in chunks.windows(2) {
        let span = (pair[1].0 as f64 - pair[0].0 as f64) / 1e9;
        assert!(span <= MAX_CHUNK_SPAN_S, "chunks {span} s of simulated time apart");
    }
    eprintln!(
        "{} complete chunks, {} messages, up to t = {:.3} s; chunk starts {:?}",
        chunks.len(),
        times.len(),
        last_chunk_end as f64 / 1e9,
        chunks.iter().map(|c| c.0 as f64 / 1e9).collect::<Vec<_>>()
    );
    let _ = std::fs::remove_dir_all(script.parent().unwrap());
}

/// SIGTERM while `run --plot` draws its figures, after the run: the drawing stops at the
/// next figure, no staged file is left in the folder, and the exit status is 143 (tester
/// round 12: the signal was swallowed, all 100 files drawn, exit 0; under `mesh --out` a
/// staged 37 MB picture was left behind).
#[test]
fn a_signal_while_figures_are_drawn_stops_the_drawing_and_leaves_no_staged_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("tactus-signals-{}-figures", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(root.join("programs/robots/rpy6.urdf"), dir.join("robots/rpy6.urdf")).unwrap();
    let holds = "hold in board { force z 10 N; for 0.2 s }\n".repeat(60);
    let script = format!(
        "{}contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }}\n{holds}",
        crate::common::whiteboard_prelude("figures")
    );
    let path = dir.join("figures.tact");
    std::fs::write(&path, script).unwrap();
    let out = dir.join("plots");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .arg("run")
        .arg(&path)
        .args(["-q", "--plot"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pngs = || {
        std::fs::read_dir(&out).map_or(0, |d| {
            d.filter_map(Result::ok)
                .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
                .count()
        })
    };
    let deadline = Instant::now() + Duration::from_secs(120);
    while pngs() == 0 {
        assert!(Instant::now() < deadline, "no figure drawn");
        assert!(child.try_wait().unwrap().is_none(), "ended before a figure was seen");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: a signal to the child this test spawned and still owns.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let status = child.wait().unwrap();
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(status.code(), Some(143));
    assert!(names.iter().all(|n| !n.starts_with(".tactus-")), "{names:?}");
    assert!(names.len() < 120, "every figure was still drawn: {}", names.len());
}

/// A signal that stops the run still leaves the figures of the steps that ran (README:
/// "the summary, plots and log are still written"): Ctrl-C during a wait after the wipe,
/// exit 130, the wipe's figure drawn whole.
#[test]
fn an_interrupted_run_still_draws_its_figures() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("tactus-signals-{}-drawn", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(root.join("programs/robots/rpy6.urdf"), dir.join("robots/rpy6.urdf")).unwrap();
    let text = std::fs::read_to_string(root.join("programs/wipe_whiteboard.tact")).unwrap();
    let path = dir.join("drawn.tact");
    std::fs::write(&path, format!("{text}\nwait 600 s\n")).unwrap();
    let out = dir.join("plots");
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .arg("run")
        .arg(&path)
        .arg("--plot")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    while !seen.contains("wipe: done") {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the run ended early:\n{seen}");
        seen.push_str(&line);
    }
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: a signal to the child this test spawned and still owns.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let status = child.wait().unwrap();
    let names: Vec<String> = std::fs::read_dir(&out)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(status.code(), Some(130));
    assert!(
        names.iter().any(|n| n.contains("wipe") && n.ends_with(".png")),
        "{names:?}"
    );
    assert!(names.iter().all(|n| !n.starts_with(".tactus-")), "{names:?}");
}
