//! What a run says about itself matches what it did (issue 17, items 5 and 7): a hybrid
//! step's timeline is ramp, then settle, then the measured phase (a path step then holds
//! its end 0.2 s; a hold does not), and a force guard that fires far above its threshold
//! says it overshot.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::{render_all, SourceFile};
use tactus::log::series::SeriesRecorder;
use tactus::plan::Plan;
use tactus::runtime::{RunOptions, RunSummary, Session, StepOutcome};

fn plan(body: &str) -> Plan {
    let src = SourceFile::new(
        "explain.tact",
        format!("{}{body}", common::whiteboard_prelude("explain")),
    );
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    assert!(diags.is_empty(), "{}", render_all(&diags, &src));
    plan.expect("plan")
}

fn run(p: &Plan) -> (RunSummary, SeriesRecorder) {
    let mut series = SeriesRecorder::new(p);
    let mut session = Session::simulated(p, RunOptions::default()).expect("scene");
    session.record_to(&mut series);
    let summary = session.run();
    (summary, series)
}

const CONTACT: &str = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n";

/// `settle` runs after `ramp`, not during it: with a 1 s ramp and a 0.5 s settle the
/// measured phase starts 1.5 s into the step (it started at 1 s, in the ramp's end, when
/// the settle ran alongside the ramp), so the overshoot of the ramp's end is not measured.
/// A hold ends on its time: ramp + settle + `for`, no tail.
#[test]
fn a_hold_ramps_then_settles_then_holds_for_its_time() {
    let p = plan(&format!(
        "{CONTACT}hold in board {{ force z 15 N; ramp 1 s; settle 0.5 s; for 2 s }}\nretreat 30 mm speed 0.05 m/s\n"
    ));
    let (summary, series) = run(&p);
    assert!(summary.ok(), "{summary}");
    let step = &summary.steps[4];
    assert_eq!(step.command, "hold");
    assert!(
        (step.duration - 3.5).abs() < 1.5e-3,
        "ramp 1 + settle 0.5 + for 2 s: {}",
        step.duration
    );
    let s = &series.steps()[0];
    let (from, to) = s.moving_phase().expect("a measured phase");
    assert!(
        (from - s.start - 1.5).abs() < 1.5e-3,
        "measured from {} s into the step",
        from - s.start
    );
    assert!((to - from - 2.0).abs() < 1.5e-3, "measured for {} s", to - from);
}

/// A path step: ramp + settle, the path, then its end held for 0.2 s, unmeasured.
#[test]
fn a_wipe_ramps_then_settles_then_moves_then_holds_its_end() {
    let p = plan(&format!(
        "{CONTACT}wipe in board {{ force z 10 N; path line to (0, -0.20, 0) m; speed 0.05 m/s; accel 1 m/s^2; ramp 0.4 s; settle 0.5 s }}\n"
    ));
    let (summary, series) = run(&p);
    assert!(summary.ok(), "{summary}");
    let step = &summary.steps[4];
    // 0.1 m at 0.05 m/s, accelerating at 1 m/s²: 2 s + 0.05 s.
    let path = 0.1 / 0.05 + 0.05 / 1.0;
    assert!(
        (step.duration - (0.4 + 0.5 + path + 0.2)).abs() < 2e-3,
        "{}",
        step.duration
    );
    let s = &series.steps()[0];
    let (from, to) = s.moving_phase().expect("a measured phase");
    assert!(
        (from - s.start - 0.9).abs() < 1.5e-3,
        "measured from {} s into the step",
        from - s.start
    );
    assert!((to - from - path).abs() < 2e-3, "measured for {} s", to - from);
}

/// A fast approach lands far above its guard's 8 N within one tick: the outcome and a
/// note of the step say so (it looked like a guard that held at its threshold); a slow one
/// says nothing.
#[test]
fn a_force_guard_that_fires_far_above_its_threshold_says_it_overshot() {
    let p = plan("contact in board { approach +z speed 0.15 m/s; until force z >= 8 N within 5 s }\n");
    let (summary, _) = run(&p);
    let step = &summary.steps[3];
    let StepOutcome::GuardFired(text) = &step.outcome else {
        panic!("{summary}");
    };
    assert!(text.contains("overshot by"), "{text}");
    assert_eq!(step.notes.len(), 1, "{summary}");
    assert!(step.notes[0].contains("was overshot"), "{}", step.notes[0]);
    let shown = summary.to_string();
    assert!(shown.contains("note: the guard's 8.0 N was overshot"), "{shown}");
    let json = serde_json::to_value(&summary).unwrap();
    assert!(json["steps"][3]["notes"][0].as_str().unwrap().contains("overshot"));

    let (slow, _) = run(&plan(CONTACT));
    let step = &slow.steps[3];
    assert!(step.notes.is_empty(), "{slow}");
    assert!(!slow.to_string().contains("overshot"), "{slow}");
    let json = serde_json::to_value(&slow).unwrap();
    assert!(json["steps"][3].get("notes").is_none(), "no empty `notes` in the JSON");
}
