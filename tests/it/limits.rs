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

fn plan_of(script: &str) -> tactus::plan::Plan {
    let path = common::root().join(script);
    let src = tactus::diag::SourceFile::new(script.to_string(), std::fs::read_to_string(&path).unwrap());
    let dir = path.parent().unwrap().to_path_buf();
    tactus::plan::compile(&src, &tactus::plan::FsLoader::new(dir))
        .0
        .expect("plan")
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
        assert_eq!(out.status.code(), Some(3), "{script}: {stdout}");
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
