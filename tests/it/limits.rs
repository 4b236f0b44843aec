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

/// A joint move that ends where joint axes line up is refused (E053): the controller runs
/// its operational-space law in a joint move too, and an arm resting at a singular
/// configuration stops the run at once (a hostile tester's `move to joints (0, …, 0)` then
/// `wait 1 s` checked clean and stopped on "singular configuration", κ = 2.2e6). Its
/// plan, made anyway by moving the target after the check, stops the run as foreseen; a
/// joint move that turns joint 5 through 0 on its way (the bundled grind_casting's first
/// move) is not refused, and runs.
#[test]
fn a_joint_move_that_ends_at_a_singularity_is_refused_and_would_stop() {
    let text = |q: &str| {
        format!(
            "task \"singular\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
             tool t {{ mass 0.5 kg; tcp (0, 0, 0.05) m; shape box (0.05, 0.05, 0.02) m }}\n\
             start joints (0, 40, 85, 0, -35, 0) deg\nmove to joints ({q}) deg speed 20 deg/s\nwait 1 s\n"
        )
    };
    let (plan, diags) = compiled("programs/singular.tact", &text("0, 0, 0, 0, 0, 0"));
    assert!(plan.is_none());
    let e053: Vec<_> = diags.iter().filter(|d| d.code == tactus::diag::Code::E053).collect();
    assert_eq!(e053.len(), 1, "{diags:?}");
    assert!(e053[0].message.contains("ends at a singularity"), "{}", e053[0].message);
    let (plan, diags) = compiled("programs/singular.tact", &text("0, 30, 60, 0, 35, 0"));
    assert!(diags.is_empty(), "{diags:?}");
    let mut plan = plan.expect("a plan");
    let tactus::plan::StepKind::MoveJoint { target, .. } = &mut plan.steps[0].kind else {
        panic!("a joint move: {:?}", plan.steps[0].kind)
    };
    target.iter_mut().for_each(|q| *q = 0.0);
    let summary = tactus::runtime::run(&plan, Default::default()).unwrap();
    let stop = summary.stop.expect("the arm at rest on a singularity");
    assert!(
        matches!(
            stop.reason,
            StopReason::Control(tactus::control::ControlError::Singular { .. })
        ),
        "{}",
        stop.reason
    );
    let casting = tactus::runtime::run(&common::program_plan("grind_casting"), Default::default()).unwrap();
    assert!(casting.stop.is_none(), "{casting}");
}
