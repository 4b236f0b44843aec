//! Scripts mean what they say: `repeat` is the block written out again, continuing from
//! where the previous pass left the tool; `set` holds from where it stands onward, never
//! for the steps before it; the plan JSON shows both.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use serde_json::Value;
use tactus::diag::{render_all, SourceFile};
use tactus::plan::Plan;

/// The bundled whiteboard's scene, the tool on the board at (0, -0.30, 0).
const PRELUDE: &str = r#"task "meaning"
robot rpy6 from "robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m; compliance stiffness 20000 N/m damping 200 Ns/m }
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
workpiece whiteboard box (0.9, 1.2, 0.02) m at board { friction 0.35 }
friction 0.35
home = joints (0, 40, 85, 0, -35, 0) deg
start = pose in board (0, -0.30, -0.05) m
move to home speed 30 deg/s
move linear to start speed 0.25 m/s
zero sensor
contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }
"#;

/// Two lines 20 mm apart, there and back: it ends 20 mm to the side of where it began.
const RASTER: &str = "wipe in board { force z 10 N; moment x 0 Nm, y 0 Nm; \
    path raster size (0.1, 0.02) m pitch 0.02 m; speed 0.1 m/s }\n";

const WIPE: &str = "wipe in board { force z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, -0.2, 0) m; \
    speed 0.2 m/s; accel 2 m/s^2 }\n";

fn plan(body: &str) -> Plan {
    let src = SourceFile::new("meaning.tact", format!("{PRELUDE}{body}"));
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    assert!(diags.is_empty(), "{}", render_all(&diags, &src));
    plan.expect("plan")
}

/// The plan as JSON, every step's `span` left out (an unrolled script has other lines).
fn without_spans(plan: &Plan) -> Value {
    let mut v = serde_json::to_value(plan).unwrap();
    for step in v["steps"].as_array_mut().unwrap() {
        step.as_object_mut().unwrap().remove("span");
    }
    v
}

/// The steps of the plan JSON whose `command` is `command`.
fn steps_of(plan: &Plan, command: &str) -> Vec<Value> {
    let v = serde_json::to_value(plan).unwrap();
    let steps = v["steps"].as_array().unwrap().clone();
    steps.into_iter().filter(|s| s["command"] == command).collect()
}

fn waypoints(step: &Value) -> Vec<[f64; 3]> {
    serde_json::from_value(step["path"]["waypoints"].clone()).unwrap()
}

#[test]
fn repeat_3_is_its_hand_unrolled_form_step_by_step() {
    // A relative path, a `set` in the body and a plain step: each pass continues from the
    // one before, and the `set` of pass 1 holds for the wipe of pass 2.
    let body = format!("{RASTER}set friction 0.4\nwait 100 ms\n");
    let repeated = plan(&format!("repeat 3 {{\n{body}}}\n"));
    let unrolled = plan(&body.repeat(3));
    assert_eq!(without_spans(&repeated), without_spans(&unrolled));
    assert_eq!(repeated.steps.len(), 4 + 3 * 3);
    // Every step of a pass points at its text in the block.
    let lines: Vec<usize> = repeated.steps[4..].iter().map(|s| s.span.line).collect();
    assert_eq!(lines, [14, 15, 16, 14, 15, 16, 14, 15, 16]);
    let friction: Vec<Value> = steps_of(&repeated, "hybrid")
        .iter()
        .map(|s| s["friction"].clone())
        .collect();
    let mu = |m: f64| serde_json::json!({"type": "fixed", "mu": m});
    assert_eq!(friction, [mu(0.35), mu(0.4), mu(0.4)]);
}

#[test]
fn a_repeated_relative_raster_wipes_three_distinct_strips() {
    let p = plan(&format!("repeat 3 {{\n{RASTER}}}\n"));
    let passes = steps_of(&p, "hybrid");
    assert_eq!(passes.len(), 3, "one hybrid step per pass in the plan");
    let first = waypoints(&passes[0]);
    for (k, pass) in passes.iter().enumerate() {
        let w = waypoints(pass);
        // Pass k is the first pass moved 20 mm along the board's y per pass before it.
        assert_eq!(w.len(), first.len());
        for (a, b) in w.iter().zip(&first) {
            let shifted = [b[0], b[1] + 0.02 * k as f64, b[2]];
            assert!(
                a.iter().zip(shifted).all(|(x, y)| (x - y).abs() < 1e-9),
                "pass {k}: {a:?} vs {shifted:?}"
            );
        }
        // The strip it covers: y from −0.30 + 0.02 k to −0.28 + 0.02 k.
        let (lo, hi) = w
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
        let strip = -0.30 + 0.02 * k as f64;
        assert!(
            (lo - strip).abs() < 1e-9 && (hi - strip - 0.02).abs() < 1e-9,
            "pass {k}: y in [{lo}, {hi}]"
        );
        // And it starts where the pass before ended.
        if k > 0 {
            assert_eq!(w[0], *waypoints(&passes[k - 1]).last().unwrap());
        }
    }
}

#[test]
fn a_set_friction_at_the_end_changes_neither_the_earlier_wipe_nor_its_run() {
    let without = plan(WIPE);
    let with = plan(&format!("{WIPE}set friction 0.9\n"));
    // The plan is the same but for the `set` step at its end.
    let mut trimmed = with.clone();
    let last = trimmed.steps.pop().expect("the set step");
    assert_eq!(last.span.line, 14);
    assert_eq!(trimmed, without);
    assert_eq!(
        steps_of(&with, "hybrid")[0]["friction"],
        serde_json::json!({"type": "fixed", "mu": 0.35})
    );
    // And so is the run, tick for tick.
    let a = tactus::runtime::run(&without, Default::default()).expect("run");
    let b = tactus::runtime::run(&with, Default::default()).expect("run");
    assert!(a.ok() && b.ok(), "{a}\n{b}");
    assert_eq!(a.steps[..], b.steps[..a.steps.len()]);
}

#[test]
fn a_set_between_two_wipes_changes_only_the_second() {
    let back = WIPE.replace("(0, -0.2, 0)", "(0, -0.3, 0)");
    let plain = plan(&format!("{WIPE}{back}"));
    let set = plan(&format!(
        "{WIPE}set friction 0.5\nset gains {{ stiffness 2500 N/m, 250 Nm/rad }}\n{back}"
    ));
    let (p, s) = (steps_of(&plain, "hybrid"), steps_of(&set, "hybrid"));
    assert_eq!(p[0], s[0], "the first wipe is not touched by the `set` after it");
    let mut second = s[1].clone();
    assert_eq!(second["friction"], serde_json::json!({"type": "fixed", "mu": 0.5}));
    assert_eq!(
        second["gains"]["stiffness"],
        serde_json::json!([2500.0, 2500.0, 2500.0, 250.0, 250.0, 250.0])
    );
    // Apart from what the `set` lines say, the second wipe is the same step.
    second["friction"] = p[1]["friction"].clone();
    second["gains"] = p[1]["gains"].clone();
    second["span"] = p[1]["span"].clone();
    assert_eq!(second, p[1]);

    let a = tactus::runtime::run(&plain, Default::default()).expect("run");
    let b = tactus::runtime::run(&set, Default::default()).expect("run");
    assert!(a.ok() && b.ok(), "{a}\n{b}");
    let wipes = |r: &tactus::runtime::RunSummary| -> Vec<tactus::runtime::StepReport> {
        r.steps.iter().filter(|s| s.command == "wipe").cloned().collect()
    };
    let (wa, wb) = (wipes(&a), wipes(&b));
    assert_eq!(wa[0], wb[0], "the first wipe runs the same");
    assert_ne!(
        wa[1].metrics, wb[1].metrics,
        "the second wipe runs with μ 0.5 and the softer gains"
    );
}
