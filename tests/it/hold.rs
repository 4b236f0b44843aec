//! Pressing without a path (`hold`), what `wait` does, a guarded approach that runs out
//! of time while touching the part (issue 12, item 7), and speeds reported in the unit the
//! script wrote them in (item 6).
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::{render_all, SourceFile};
use tactus::plan::{HybridKind, PathPattern, Plan, StepKind};
use tactus::runtime::{StepOutcome, StopReason};

const CONTACT: &str = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n";

fn compile(body: &str) -> (Option<Plan>, String) {
    let src = SourceFile::new("hold.tact", format!("{}{body}", common::whiteboard_prelude("hold")));
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    (plan, render_all(&diags, &src))
}

fn plan(body: &str) -> Plan {
    let (plan, diags) = compile(body);
    assert!(diags.is_empty(), "{diags}");
    plan.expect("plan")
}

/// `hold` compiles to a hybrid step without a path (one waypoint: where the contact left
/// the tool) and runs as one: it presses with the force asked for, for the time asked for,
/// and is measured like a wipe over its holding phase.
#[test]
fn hold_presses_where_the_tool_is_for_its_time() {
    let p = plan(&format!(
        "{CONTACT}hold in board {{ force z 15 N; moment x 0 Nm, y 0 Nm; for 2 s }}\nretreat 30 mm speed 0.05 m/s\n\
         expect max force_error < 2 N, max path_error < 1 mm\n"
    ));
    let StepKind::Hybrid(h) = &p.steps[4].kind else {
        panic!("a hybrid step: {:?}", p.steps[4].kind)
    };
    assert_eq!(h.kind, HybridKind::Hold);
    assert_eq!(h.path.pattern, PathPattern::Hold { duration: 2.0 });
    assert_eq!(h.path.waypoints.len(), 1);
    assert_eq!((h.path.length, h.speed), (0.0, 0.0));
    let json = serde_json::to_value(&p).unwrap();
    assert_eq!(json["steps"][4]["path"]["pattern"], "hold");

    let summary = tactus::runtime::run(&p, Default::default()).expect("run");
    assert!(summary.ok(), "{summary}");
    let step = &summary.steps[4];
    assert_eq!(step.command, "hold");
    assert!(step.duration >= 2.0 + h.settle.max(h.ramp), "{}", step.duration);
    let m = step.metrics.as_ref().expect("measured like a wipe");
    // 2 s at 1 kHz, give or take the tick at either end.
    assert!((1999..=2001).contains(&m.samples), "{} ticks", m.samples);
    assert!((m.mean_force() - 15.0).abs() < 0.5, "{}", m.mean_force());
    assert!(m.rms_error() < 0.5 && m.max_deviation() < 1e-3, "{summary}");
    assert_eq!(m.friction_ratio(), None, "no sliding, no sensed friction");
    let text = summary.to_string();
    assert!(text.contains("hold") && text.contains("holding still"), "{text}");
    assert!(!text.contains("at 0.00 m/s"), "{text}");
}

/// `hold` takes the hybrid clauses but no path, speed or accel, and needs `for`; `for`
/// belongs to `hold` only.
#[test]
fn hold_refuses_a_path_and_needs_a_time() {
    for (body, code, text) in [
        (
            "hold in board { force z 15 N; path line to (0, 0.1, 0) m; for 2 s }",
            "E043",
            "takes no path",
        ),
        (
            "hold in board { force z 15 N; speed 0.1 m/s; for 2 s }",
            "E043",
            "takes no path, speed",
        ),
        ("hold in board { force z 15 N }", "E036", "`hold` needs a `for` clause"),
        (
            "hold in board { moment x 0 Nm; for 2 s }",
            "E036",
            "`hold` needs a `force` clause",
        ),
        ("hold in board { force z 15 N; for 0 s }", "E032", "hold time"),
        (
            "wipe in board { force z 10 N; path line to (0, 0.1, 0) m; speed 0.1 m/s; for 1 s }",
            "E043",
            "`for` belongs to `hold`",
        ),
    ] {
        let (plan, diags) = compile(&format!("{CONTACT}{body}\n"));
        assert!(plan.is_none(), "{body}");
        assert!(diags.contains(code) && diags.contains(text), "{body}:\n{diags}");
    }
}

/// A guard that runs out of time while the tool presses on the part says so: it is not
/// "no contact". An approach that never touches still says "no contact".
#[test]
fn a_guard_timeout_in_contact_is_not_no_contact() {
    // (A guard on force and time together pushes on after the touch: E115 warns, and the
    // plan is made.)
    let (touching, diags) = compile(
        "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N and time > 60 s within 2.7 s; limit force 100 N }\n",
    );
    assert!(diags.contains("warning[E115]") && !diags.contains("error["), "{diags}");
    let touching = touching.expect("plan");
    let summary = tactus::runtime::run(&touching, Default::default()).expect("run");
    let stop = summary.stop.as_ref().expect("the guard never held");
    let StopReason::GuardTimeout { within, force } = stop.reason else {
        panic!("{}", stop.reason)
    };
    assert_eq!(within, 2.7);
    assert!(force > 8.0, "pressing: {force} N");
    let text = stop.reason.to_string();
    assert!(text.contains("in contact") && !text.contains("no contact"), "{text}");
    assert!(matches!(
        summary.steps[3].outcome,
        StepOutcome::Stopped(StopReason::GuardTimeout { .. })
    ));

    // Away from the board, nothing to touch: the checker refuses it (E123), and the runtime,
    // given the approach turned round after the check, says "no contact".
    let (refused, diags) =
        compile("contact in board { approach -z speed 0.02 m/s; until force z >= 8 N within 1 s }\n");
    assert!(refused.is_none() && diags.contains("error[E123]"), "{diags}");
    let mut away = plan("contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n");
    let StepKind::Contact { direction, timeout, .. } = &mut away.steps[3].kind else {
        panic!("a contact: {:?}", away.steps[3].kind)
    };
    *direction = direction.map(|c| -c);
    *timeout = Some(1.0);
    let summary = tactus::runtime::run(&away, Default::default()).expect("run");
    assert_eq!(
        summary.stop.as_ref().map(|s| s.reason.clone()),
        Some(StopReason::NoContact { within: 1.0 })
    );
}

/// The TCP and the measured force at the first and last tick of step `index`.
#[derive(Default)]
struct Ends {
    index: usize,
    first: Option<([f64; 3], f64)>,
    last: Option<([f64; 3], f64)>,
}

impl tactus::runtime::Recorder for Ends {
    fn tick(&mut self, r: &tactus::runtime::TickRecord) {
        if r.step == self.index {
            let here = (r.tcp.translation.vector.into(), r.measured.fixed_rows::<3>(0).norm());
            self.first.get_or_insert(here);
            self.last = Some(here);
        }
    }
    fn event(&mut self, _: &tactus::runtime::RunEvent) {}
}

/// `wait` holds the pose where the previous command left the tool, as a position hold
/// under the motion controller (no force control): pressed on the board after a contact,
/// the tool stays where it is, still touching, but the force is not held (it relaxes as
/// the felt pushes the TCP back a fraction of a millimetre); `hold` is for that. A wait is
/// not measured.
#[test]
fn wait_holds_position_under_the_current_controller() {
    let p = plan(&format!("{CONTACT}wait 0.5 s\n"));
    let mut ends = Ends {
        index: 4,
        ..Default::default()
    };
    let summary = {
        let mut session = tactus::runtime::Session::simulated(&p, Default::default()).unwrap();
        session.record_to(&mut ends);
        session.run()
    };
    assert!(summary.ok(), "{summary}");
    assert_eq!(summary.steps[4].command, "wait");
    assert!((summary.steps[4].duration - 0.5).abs() < 2e-3, "{summary}");
    assert!(summary.steps[4].metrics.is_none(), "a wait is not measured");
    let ((a, fa), (b, fb)) = (ends.first.unwrap(), ends.last.unwrap());
    let moved = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    assert!(moved < 0.5e-3, "the TCP held still: {moved} m");
    assert!(fb > 1.0, "still touching: {fa} N then {fb} N");
    assert!(fb < fa - 1.0, "the force is not regulated: {fa} N then {fb} N");
}

/// The summary and the plan say `50.0 mm/s` where the script did; the numbers stay SI.
#[test]
fn speeds_are_reported_in_the_scripts_unit() {
    for (written, shown) in [
        ("50 mm/s", "at 50.0 mm/s"),
        ("5 cm/s", "at 5.0 cm/s"),
        ("0.05 m/s", "at 0.05 m/s"),
    ] {
        let p = plan(&format!(
            "{CONTACT}wipe in board {{ force z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, -0.2, 0) m; speed {written} }}\n"
        ));
        let StepKind::Hybrid(h) = &p.steps[4].kind else {
            panic!()
        };
        assert!((h.speed - 0.05).abs() < 1e-12, "SI in the plan");
        let json = serde_json::to_value(&p).unwrap();
        let unit = &json["steps"][4]["speed_unit"];
        if written.ends_with(" m/s") {
            assert!(unit.is_null(), "m/s is the default: {unit}");
        } else {
            assert_eq!(unit, written.split(' ').nth(1).unwrap());
        }
        let summary = tactus::runtime::run(&p, Default::default()).expect("run");
        let text = summary.to_string();
        assert!(text.contains(&format!("policy case1 {shown}:")), "{text}");
        let speed = serde_json::to_value(&summary).unwrap()["steps"][4]["metrics"]["speed"].clone();
        assert_eq!(speed.as_f64(), Some(h.speed), "the JSON summary stays SI");
    }
}

/// A lighter force after a harder press ramps down to it (tester round 6): a 1 N hold after
/// an 8 N guard had jumped to 1 N, the felt sprang off the part, and the hold stopped on
/// contact loss 0.11 s in. The ramp now starts from what the tool presses with, up to the
/// force the step before left it pressing with (here the guard's 8 N). On the whiteboard's
/// stiff eraser a 2 N hold stopped 0.21 s in and now holds; 1 N still loses its contact
/// there (the force loop's unloading overshoot, not the ramp).
#[test]
fn a_light_hold_after_a_harder_contact_ramps_down_and_keeps_its_contact() {
    let src = tactus::diag::SourceFile::new(
        "light_hold.tact",
        format!(
            "{}contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }}\nhold in board {{ force z 2 N; for 1 s }}\nretreat 30 mm\n",
            crate::common::whiteboard_prelude("light hold")
        ),
    );
    let (plan, diags) = tactus::plan::compile(
        &src,
        &tactus::plan::FsLoader::new(crate::common::root().join("programs")),
    );
    assert!(
        !diags.iter().any(|d| d.is_error()),
        "{}",
        tactus::diag::render_all(&diags, &src)
    );
    let s = tactus::runtime::run(&plan.expect("plan"), Default::default()).expect("run");
    assert!(s.stop.is_none(), "{s}");
    let hold = s.steps.iter().find(|r| r.command == "hold").expect("the hold");
    let m = hold.metrics.as_ref().expect("metrics");
    let mean = m.force.get(tactus::plan::Statistic::Mean).expect("a mean force");
    assert!(m.contact_loss == 0.0 && (mean - 2.0).abs() < 0.3, "{s}");
}
