//! What `tactus run` writes besides the summary: `--summary OUT.json`, `--plot DIR`, the
//! progress lines on standard error, `--quiet`.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use std::path::PathBuf;
use std::process::{Command, Output};

fn tactus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run tactus")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tactus-run-outputs-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Standard output is exactly the summary (the progress goes to standard error), the JSON
/// is the golden one, and the plot is there.
#[test]
fn summary_json_plots_and_progress_of_a_completed_run() {
    let dir = temp("ok");
    let json = dir.join("summary.json");
    let plots = dir.join("plots");
    let out = tactus(&[
        "run",
        "programs/wipe_whiteboard.tact",
        "--summary",
        json.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let golden = |f: &str| std::fs::read_to_string(common::root().join("tests/golden/runs").join(f)).unwrap();
    assert_eq!(text(&out.stdout), golden("wipe_whiteboard.summary"));
    assert_eq!(
        std::fs::read_to_string(&json).unwrap(),
        golden("wipe_whiteboard.summary.json")
    );
    // Not a terminal: one plain line per step.
    assert!(
        stderr.contains("step 1/7: line 44 move: done (t = 0.200 s, ")
            && stderr.contains("step 5/7: line 56 wipe: done (t = ")
            && stderr.contains("step 7/7: line 71 move: done"),
        "{stderr}"
    );
    assert!(stderr.contains("plot: `") && stderr.contains("wipe_whiteboard-step5-wipe-line56.png` (and .svg)"));
    for ext in ["svg", "png"] {
        assert!(plots.join(format!("wipe_whiteboard-step5-wipe-line56.{ext}")).is_file());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_json_of_a_stopped_run_names_the_stop_and_its_place() {
    let dir = temp("stopped");
    let json = dir.join("summary.json");
    let out = tactus(&[
        "run",
        "programs/wipe_whiteboard.tact",
        "--policy",
        "case2",
        "--summary",
        json.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["status"], "stopped");
    let stop = &v["stop"];
    assert_eq!(stop["code"], "E060");
    assert_eq!(stop["reason"]["kind"], "tilt_limit");
    assert!(stop["message"]
        .as_str()
        .unwrap()
        .starts_with("tilt limit 5.0° exceeded ("));
    assert_eq!(
        (stop["span"]["line"].as_u64(), stop["span"]["column"].as_u64()),
        (Some(56), Some(1))
    );
    assert_eq!(stop["command"], "wipe");
    let wipe = &v["steps"][4];
    assert_eq!(wipe["outcome"]["kind"], "stopped");
    assert_eq!(wipe["metrics"]["policy"], "case2");
    for e in v["expectations"].as_array().unwrap() {
        assert_eq!(e["verdict"], "not_evaluated");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quiet_prints_only_errors_and_the_final_status() {
    let ok = tactus(&["run", "programs/wipe_whiteboard.tact", "--quiet"]);
    assert_eq!(ok.status.code(), Some(0));
    assert_eq!(text(&ok.stdout), "completed\n");
    assert_eq!(text(&ok.stderr), "");
    let stopped = tactus(&["run", "programs/wipe_whiteboard.tact", "-q", "--policy", "case2"]);
    assert_eq!(stopped.status.code(), Some(3));
    let stdout = text(&stopped.stdout);
    assert!(
        stdout.starts_with("protective stop at t = ") && stdout.lines().count() == 1,
        "{stdout}"
    );
    let stderr = text(&stopped.stderr);
    assert!(stderr.starts_with("error[E060]: tilt limit 5.0° exceeded"), "{stderr}");
}

/// A destination that cannot be written is refused before anything runs.
#[test]
fn unwritable_outputs_are_usage_errors_before_the_run() {
    let dir = temp("unwritable");
    let file = dir.join("a-file");
    std::fs::write(&file, "").unwrap();
    let under_file = file.join("plots");
    let out = tactus(&[
        "run",
        "programs/wipe_whiteboard.tact",
        "--plot",
        under_file.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.starts_with("error: cannot create the plot folder `"), "{stderr}");
    assert!(out.stdout.is_empty() && !stderr.contains("step 1/"), "nothing ran");
    let json = dir.join("no/such/folder/summary.json");
    let out = tactus(&[
        "run",
        "programs/wipe_whiteboard.tact",
        "--summary",
        json.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).starts_with("error: cannot write `"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_help_names_the_outputs_and_the_signal_exit_codes() {
    let help = text(&tactus(&["run", "--help"]).stdout);
    for word in [
        "--summary <OUT.json>",
        "--plot <DIR>",
        "-q, --quiet",
        "130  interrupted by Ctrl-C (SIGINT",
        "143  interrupted by SIGTERM",
    ] {
        assert!(help.contains(word), "`{word}` missing from run --help:\n{help}");
    }
}
