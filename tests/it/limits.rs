//! The always-on protective limits and the run's time bound (src/runtime/guard.rs): a
//! `move` or `retreat` into a surface is a protective stop, never "completed".
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use std::process::Command;
use tactus::runtime::{StopReason, DEFAULT_FORCE_LIMIT};

fn tactus(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn compiled(script: &str, text: &str) -> (Option<tactus::plan::Plan>, Vec<tactus::diag::Diagnostic>) {
    let path = common::root().join(script);
    let src = tactus::diag::SourceFile::new(script.to_string(), text.to_string());
    let dir = path.parent().unwrap().to_path_buf();
    tactus::plan::compile(&src, &tactus::plan::FsLoader::new(dir))
}

/// The plan of `script`. One the checker refuses because its last motion sweeps the tool
/// through the board (E076: the run-time limit is the second line of defence, for a part
/// that is not where the script says) is put together as the runtime would meet it: the
/// commands compiled without the board, the board from the script without that command.
fn plan_of(script: &str) -> tactus::plan::Plan {
    let text = std::fs::read_to_string(common::root().join(script)).unwrap();
    let (plan, diags) = compiled(script, &text);
    if let Some(plan) = plan {
        return plan;
    }
    assert!(diags.iter().all(|d| d.code == tactus::diag::Code::E076), "{diags:?}");
    let lines: Vec<&str> = text.lines().collect();
    let last = lines
        .iter()
        .rposition(|l| l.starts_with("move") || l.starts_with("retreat"))
        .unwrap();
    let without_part: String = lines
        .iter()
        .filter(|l| !l.starts_with("workpiece"))
        .map(|l| format!("{l}\n"))
        .collect();
    let without_move: String = lines
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != last)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let mut plan = compiled(script, &without_part)
        .0
        .expect("the commands without the board");
    plan.workpieces = compiled(script, &without_move).0.expect("the board").workpieces;
    plan
}

#[test]
fn a_move_or_retreat_into_a_surface_is_a_protective_stop() {
    for (script, command) in [
        ("tests/fixtures/move_into_surface.tact", "move linear"),
        ("tests/fixtures/retreat_into_surface.tact", "retreat"),
    ] {
        let summary = tactus::runtime::run(&plan_of(script), Default::default()).unwrap();
        let stop = summary.stop.as_ref().expect("a protective stop");
        assert_eq!(stop.command, command, "{script}");
        assert!(
            matches!(stop.reason, StopReason::ForceLimit { limit, measured, .. } if limit == DEFAULT_FORCE_LIMIT && measured > limit),
            "{script}: {}",
            stop.reason
        );
        let out = tactus(&["run", script, "-q"]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        // `check` refuses both now (E076); the run's limit is for a part not where declared.
        assert_eq!(out.status.code(), Some(1), "{script}: {stdout}");
        assert!(!stdout.contains("completed"), "{script}: {stdout}");
    }
}

#[test]
fn the_estimated_time_bound_covers_the_bundled_runs() {
    for name in ["wipe_whiteboard", "grind_plate", "deburr_edge"] {
        let plan = common::program_plan(name);
        let estimate = tactus::runtime::estimate_duration(&plan, None);
        let summary = tactus::runtime::run(&plan, Default::default()).unwrap();
        assert!(summary.stop.is_none(), "{name}");
        assert!(
            estimate >= summary.duration && estimate.is_finite(),
            "{name}: estimate {estimate} s, ran {} s",
            summary.duration
        );
    }
}

#[test]
fn max_time_bounds_the_run() {
    let plan = common::program_plan("wipe_whiteboard");
    let options = tactus::runtime::RunOptions {
        max_time: Some(1.0),
        ..Default::default()
    };
    let summary = tactus::runtime::run(&plan, options).unwrap();
    let stop = summary.stop.as_ref().expect("stopped");
    assert_eq!(stop.reason, StopReason::RunTooLong { limit: 1.0 });
    assert!((stop.time - 1.0).abs() < 0.01, "stopped at {}", stop.time);
    let out = tactus(&["run", "programs/wipe_whiteboard.tact", "-q", "--max-time", "1"]);
    assert_eq!(out.status.code(), Some(3));
    for bad in ["0", "-1", "nan", "inf"] {
        let out = tactus(&["run", "programs/wipe_whiteboard.tact", "-q", "--max-time", bad]);
        assert_eq!(out.status.code(), Some(2), "--max-time {bad}");
    }
}
