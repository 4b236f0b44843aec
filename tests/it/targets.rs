//! A step's commanded targets against the limits that will supervise it (E110–E112): a
//! script that checks clean must not stop on a force or moment limit its own numbers
//! already exceed. One test per entry point that commands a force or a moment — `wipe`,
//! `hold`, a direct `follow edge` path, a `contact`'s guard — and a run at the largest
//! accepted target, which must finish without a protective stop.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::{render_all, Code, Diagnostic, Severity, SourceFile};
use tactus::plan::{FsLoader, Plan};
use tactus::runtime::RunOptions;

fn compile(text: String) -> (Option<Plan>, SourceFile, Vec<Diagnostic>) {
    let src = SourceFile::new("targets.tact", text);
    let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(common::root().join("programs")));
    (plan, src, diags)
}

/// The whiteboard scene (friction 0.35) with `body` after its approach.
fn board(body: &str) -> (Option<Plan>, SourceFile, Vec<Diagnostic>) {
    compile(format!("{}{body}", common::whiteboard_prelude("targets")))
}

const CONTACT: &str = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n";

fn wipe(force: &str, extra: &str) -> String {
    format!("{CONTACT}wipe in board {{ force z {force}; path line to (0, 0.1, 0) m; speed 0.2 m/s; policy case1{extra} }}\n")
}

fn hold(force: &str, extra: &str) -> String {
    format!("{CONTACT}hold in board {{ force z {force}; for 1 s; policy case1{extra} }}\n")
}

/// The one error of `diags`, its code and the text its span points at.
fn the_error<'a>(diags: &'a [Diagnostic], src: &'a SourceFile) -> (Code, &'a str, &'a Diagnostic) {
    let errors: Vec<_> = diags.iter().filter(|d| d.severity == Severity::Error).collect();
    assert_eq!(errors.len(), 1, "{}", render_all(diags, src));
    let d = errors[0];
    (d.code, &src.text[d.span.start..d.span.end], d)
}

fn clean(r: (Option<Plan>, SourceFile, Vec<Diagnostic>)) -> Plan {
    let (plan, src, diags) = r;
    assert!(diags.is_empty(), "{}", render_all(&diags, &src));
    plan.expect("plan")
}

/// The one warning of `diags`, its code and the text its span points at.
fn the_warning<'a>(diags: &'a [Diagnostic], src: &'a SourceFile) -> (Code, &'a str) {
    assert_eq!(diags.len(), 1, "{}", render_all(diags, src));
    assert_eq!(diags[0].severity, Severity::Warning, "{}", render_all(diags, src));
    (diags[0].code, &src.text[diags[0].span.start..diags[0].span.end])
}

/// On the board (µ 0.35, `√(1 + µ²)` = 1.0595) a wipe's target settles at 1.0595 times
/// itself: 95 N at 100.65 N, over the always-on 100 N (an error); 70 N is under it but
/// within the 40 % overshoot (a warning, the plan still made); 67 N is clear (100 / (1.4 ·
/// 1.0595) = 67.4 N). Under `limit force 40 N`: 38 N an error, 30 N a warning, 26 N clear.
/// A `hold` does not slide, so nothing drags: 100 N and 40 N are the errors, 75 N and
/// 30 N the warnings, 71 N and 28 N clear (100 / 1.4 = 71.4 N, 40 / 1.4 = 28.6 N).
#[test]
fn a_hybrid_force_target_the_limit_would_stop_is_refused_at_its_clause() {
    type Cmd = fn(&str, &str) -> String;
    let cases: [(&str, Cmd, [&str; 6]); 2] = [
        ("wipe", wipe, ["95 N", "38 N", "70 N", "30 N", "67 N", "26 N"]),
        ("hold", hold, ["100 N", "40 N", "75 N", "30 N", "71 N", "28 N"]),
    ];
    let step_limit = "; limit force 40 N";
    for (name, cmd, [over, over_step, near, near_step, clear, clear_step]) in cases {
        for (force, extra) in [(over, ""), (over_step, step_limit)] {
            let (plan, src, diags) = board(&cmd(force, extra));
            assert!(plan.is_none());
            let (code, at, d) = the_error(&diags, &src);
            let text = render_all(&diags, &src);
            assert_eq!(code, Code::E110, "{name} {force}{extra}: {text}");
            assert_eq!(at, format!("force z {force}"), "{name}");
            assert!(text.contains("would stop the run"), "{text}");
            // With a step limit the diagnostic points at it too, and says how far to raise it.
            if extra.is_empty() {
                assert!(text.contains("no `limit` can raise the always-on 100 N"), "{text}");
            } else {
                assert!(!d.secondary.is_empty(), "{text}");
                assert!(text.contains("raise `limit force`"), "{text}");
            }
        }
        for (force, extra) in [(near, ""), (near_step, step_limit)] {
            let (plan, src, diags) = board(&cmd(force, extra));
            assert!(plan.is_some(), "{}", render_all(&diags, &src));
            let (code, at) = the_warning(&diags, &src);
            assert_eq!((code, at), (Code::E115, format!("force z {force}").as_str()), "{name}");
        }
        clean(board(&cmd(clear, "")));
        clean(board(&cmd(clear_step, step_limit)));
    }
}

#[test]
fn a_moment_target_the_moment_limit_would_stop_is_refused() {
    let body = |limit: &str| {
        format!(
            "{CONTACT}wipe in board {{ force z 20 N; moment x 0.3 Nm, y 0 Nm; path line to (0, 0.1, 0) m; speed 0.2 m/s; policy case1; limit moment {limit} }}\n"
        )
    };
    let (_, src, diags) = board(&body("0.2 Nm"));
    let (code, at, _) = the_error(&diags, &src);
    assert_eq!(code, Code::E111, "{}", render_all(&diags, &src));
    assert!(at.starts_with("moment x 0.3 Nm"), "{at}");
    // 0.3 Nm is within 40 % of 0.4 Nm, and clear of 0.5 Nm.
    let (_, src, diags) = board(&body("0.4 Nm"));
    assert_eq!(the_warning(&diags, &src).0, Code::E115);
    clean(board(&body("0.5 Nm")));
}

/// The eraser's 120 × 50 mm face pressed at 10 N carries at most 10 · 0.025 / 1.1 =
/// 0.227 Nm about x and 10 · 0.06 / 1.1 = 0.545 Nm about y: beyond that it tips.
#[test]
fn a_moment_the_tool_face_cannot_carry_is_refused() {
    let wipe_m = |m: &str| {
        format!("{CONTACT}wipe in board {{ force z 10 N; moment {m}; path line to (0, 0.1, 0) m; speed 0.2 m/s; policy case1 }}\n")
    };
    for m in ["x 0.3 Nm, y 0 Nm", "x 0 Nm, y 0.6 Nm"] {
        let (_, src, diags) = board(&wipe_m(m));
        let (code, at, _) = the_error(&diags, &src);
        assert_eq!(code, Code::E113, "{m}: {}", render_all(&diags, &src));
        assert!(at.starts_with("moment"), "{at}");
    }
    clean(board(&wipe_m("x 0.2 Nm, y 0.5 Nm")));
}

/// A `contact` whose guard needs the force its limit stops at would stop on the limit
/// before the guard holds; within 5 % of it, it may.
#[test]
fn a_contact_guard_beyond_its_force_limit_is_refused() {
    let contact = |guard: &str, limit: &str| {
        format!("contact in board {{ approach +z speed 0.02 m/s; until force z >= {guard} within 5 s{limit} }}\n")
    };
    for (guard, limit) in [("100 N", ""), ("8 N", "; limit force 5 N")] {
        let (_, src, diags) = board(&contact(guard, limit));
        let (code, at, _) = the_error(&diags, &src);
        assert_eq!(code, Code::E110, "{}", render_all(&diags, &src));
        assert_eq!(at, format!("force z >= {guard}"));
    }
    let (_, src, diags) = board(&contact("96 N", ""));
    assert_eq!(the_warning(&diags, &src), (Code::E115, "force z >= 96 N"));
    // An `or` needs only its least branch.
    clean(board(
        "contact in board { approach +z speed 0.02 m/s; until force z >= 100 N or force z >= 8 N within 5 s }\n",
    ));
}

/// A step's `limit force` can lower the always-on limit, never raise it: above it is a
/// warning that says so, and the plan is still made.
#[test]
fn a_limit_force_above_the_always_on_limit_is_warned_about() {
    let (plan, src, diags) = board(&wipe("10 N", "; limit force 150 N"));
    assert!(plan.is_some(), "{}", render_all(&diags, &src));
    assert_eq!(diags.len(), 1, "{}", render_all(&diags, &src));
    assert_eq!((diags[0].code, diags[0].severity), (Code::E112, Severity::Warning));
    assert_eq!(&src.text[diags[0].span.start..diags[0].span.end], "force 150 N");
}

/// The housing of `programs/deburr_housing.tact` at friction `mu`, then `body`.
fn housing(mu: f64, body: &str) -> (Option<Plan>, SourceFile, Vec<Diagnostic>) {
    compile(format!(
        "task \"targets\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
         tool file {{ mass 0.4 kg; tcp (0, 0, 0.08) m; shape cylinder radius 0.02 m length 0.01 m }}\n\
         frame fixture at (0.66, 0, 0.10) m\n\
         workpiece housing mesh \"parts/housing.stl\" units mm at fixture {{ friction {mu} }}\n\
         friction {mu}\nready = joints (0, 30, 95, 0, -40, 0) deg\n\
         move to ready speed 30 deg/s\nzero sensor\n{body}"
    ))
}

fn edge(number: usize, force: &str) -> String {
    format!("follow edge housing.edge({number}) {{ force z {force}; speed 15 mm/s; policy case1 }}\n")
}

/// A direct edge path's feed force is checked once, at its `force z` (not again at the
/// implicit contact's guard it makes from it).
#[test]
fn a_direct_edge_path_feed_force_beyond_the_limit_is_refused_once() {
    // 98 N at µ 0.3 settles at 102.3 N.
    let (_, src, diags) = housing(0.3, &edge(1, "98 N"));
    let (code, at, _) = the_error(&diags, &src);
    assert_eq!(code, Code::E110, "{}", render_all(&diags, &src));
    assert_eq!(at, "98 N");
}

/// The margin is what the runs need. At friction 0.3 the largest target clear of the
/// overshoot is 100 / (1.4 · √1.09) = 68.4 N: on edge 3, whose landing overshoots most
/// (24–32 % in the survey), 68 N checks clean and finishes every step without a protective
/// stop. 87 N on edge 1 is under the limit settled (90.8 N) but warned about, and the
/// warning is earned: its landing peaks at 101 N and stops the run.
#[test]
fn the_largest_target_clear_of_the_overshoot_runs_without_a_stop() {
    let plan = clean(housing(0.3, &edge(3, "68 N")));
    let summary = tactus::runtime::run(&plan, RunOptions::default()).expect("run");
    assert!(summary.stop.is_none(), "stopped: {:?}", summary.stop);
    assert_eq!(summary.steps.len(), plan.steps.len());

    let (plan, src, diags) = housing(0.3, &edge(1, "87 N"));
    assert_eq!(the_warning(&diags, &src), (Code::E115, "force z 87 N"));
    let summary = tactus::runtime::run(&plan.expect("plan"), RunOptions::default()).expect("run");
    let stop = summary.stop.expect("87 N on edge 1 stops on its landing's overshoot");
    assert!(
        matches!(stop.reason, tactus::runtime::StopReason::ForceLimit { measured, .. } if measured > 100.0),
        "{stop:?}"
    );
}

/// Peak force of each step (the norm of the sensed force), N.
#[derive(Default)]
struct Peaks(Vec<f64>);

impl tactus::runtime::Recorder for Peaks {
    fn tick(&mut self, r: &tactus::runtime::TickRecord) {
        if self.0.len() <= r.step {
            self.0.resize(r.step + 1, 0.0);
        }
        let f = r.measured.fixed_rows::<3>(0).norm();
        self.0[r.step] = self.0[r.step].max(f);
    }
    fn event(&mut self, _: &tactus::runtime::RunEvent) {}
}

/// Run `plan`: each step's peak force and the stop, if any.
fn run_peaks(plan: &Plan) -> (Peaks, Option<tactus::runtime::StopReason>) {
    let mut peaks = Peaks::default();
    let mut session = tactus::runtime::Session::simulated(plan, RunOptions::default()).unwrap();
    session.record_to(&mut peaks);
    let stop = session.steps(&plan.steps).err().map(|s| s.reason);
    drop(session);
    (peaks, stop)
}

/// How far the sensed force overshoots a hybrid step's target (its norm with the friction
/// it drags, `√(1 + µ²)`) and a contact's guard: the survey [`OVERSHOOT`] is set from.
/// `cargo test --release --test it -- --ignored targets::overshoot_survey --nocapture`
#[test]
#[ignore = "a calibration survey (about a minute), not a check"]
fn overshoot_survey() {
    let mut worst: (f64, String) = (0.0, String::new());
    let mut worst_guard: (f64, String) = (0.0, String::new());
    let mut cases = Vec::new();
    for e in [1, 3, 5] {
        for sp in [10, 20, 40] {
            for ramp in ["", "; ramp 0.3 s"] {
                for policy in ["case1", "case2", "conventional"] {
                    cases.push((
                        format!("edge {e} {sp} mm/s {policy}{ramp}"),
                        housing(
                            0.3,
                            &format!("follow edge housing.edge({e}) {{ force z 50 N; speed {sp} mm/s; policy {policy}{ramp} }}\n"),
                        ),
                        50.0_f64,
                        0.3_f64,
                    ));
                }
            }
        }
    }
    for sp in ["0.2", "0.5", "1.0"] {
        for policy in ["case1", "case2", "conventional"] {
            cases.push((
                format!("board {sp} m/s {policy}"),
                board(&format!("{CONTACT}wipe in board {{ force z 30 N; moment x 0 Nm, y 0 Nm; path line to (0, 0.3, 0) m; speed {sp} m/s; policy {policy} }}\n")),
                30.0,
                0.35,
            ));
        }
    }
    for (name, compiled, target, mu) in cases {
        let plan = clean(compiled);
        let (peaks, stop) = run_peaks(&plan);
        for (i, s) in plan.steps.iter().enumerate() {
            let peak = peaks.0.get(i).copied().unwrap_or(0.0);
            match &s.kind {
                tactus::plan::StepKind::Hybrid(_) => {
                    let r = peak / (target * (1.0 + mu * mu).sqrt());
                    println!("{name:40} hybrid peak {peak:7.2} N  ratio {r:.3}  {stop:?}");
                    if r > worst.0 {
                        worst = (r, name.clone());
                    }
                }
                tactus::plan::StepKind::Contact { guard, .. } => {
                    let threshold = if name.starts_with("edge") {
                        target * 2.0 / 3.0
                    } else {
                        8.0
                    };
                    let r = peak / threshold;
                    println!("{name:40} contact peak {peak:7.2} N  ratio {r:.3} {guard:?}");
                    if r > worst_guard.0 {
                        worst_guard = (r, name.clone());
                    }
                }
                _ => {}
            }
        }
    }
    println!(
        "worst hybrid ratio {:.3} ({}); worst contact ratio {:.3} ({})",
        worst.0, worst.1, worst_guard.0, worst_guard.1
    );
}

/// The next hybrid step starts pressing with what the command before left: a `contact`
/// stopping at 45 N, then a wipe supervised at 40 N, stops on its first tick (a tester's
/// finding). Refused at the wipe's limit, pointing at the guard; 39 N is within the 5 % a
/// guard passes its threshold by (a warning); 30 N is clear. A wipe after a wipe likewise.
#[test]
fn the_force_a_step_arrives_with_is_checked_against_its_limit() {
    let after = |guard: &str, limit: &str| {
        format!(
            "contact in board {{ approach +z speed 0.02 m/s; until force z >= {guard} within 5 s }}\n\
             wipe in board {{ force z 20 N; path line to (0, 0.1, 0) m; speed 0.2 m/s; policy case1; limit force {limit} }}\n"
        )
    };
    let (_, src, diags) = board(&after("45 N", "40 N"));
    let (code, at, d) = the_error(&diags, &src);
    assert_eq!((code, at), (Code::E110, "force 40 N"), "{}", render_all(&diags, &src));
    assert_eq!(
        &src.text[d.secondary[0].span.start..d.secondary[0].span.end],
        "force z >= 45 N"
    );
    let (_, src, diags) = board(&after("39 N", "40 N"));
    assert_eq!(the_warning(&diags, &src), (Code::E115, "force 40 N"));
    clean(board(&after("30 N", "40 N")));
    let (_, src, diags) = board(&format!(
        "{}wipe in board {{ force z 20 N; path line to (0, 0.2, 0) m; speed 0.2 m/s; policy case1; limit force 15 N }}\n",
        after("8 N", "40 N")
    ));
    assert_eq!(the_error(&diags, &src).0, Code::E110, "{}", render_all(&diags, &src));
}

/// How far a `contact`'s sensed force passes its guard's threshold, by approach speed: the
/// survey [`GUARD_OVERSHOOT`] and the approach-speed rule of E115 are set from.
/// `cargo test --release --test it -- --ignored targets::approach_survey --nocapture`
#[test]
#[ignore = "a calibration survey, not a check"]
fn approach_survey() {
    for speed in ["0.005", "0.01", "0.02", "0.03", "0.05", "0.1"] {
        for guard in [10.0, 30.0] {
            let scenes = [
                ("board", board(&format!("contact in board {{ approach +z speed {speed} m/s; until force z >= {guard} N within 20 s }}\n"))),
                ("housing", housing(0.3, &format!("frame e at housing.edge(3)\nmove linear to pose in e (0.03, 0, -0.03) m speed 0.1 m/s\ncontact in e {{ approach +z speed {speed} m/s; until force z >= {guard} N within 20 s }}\n"))),
            ];
            for (scene, compiled) in scenes {
                let (plan, src, diags) = compiled;
                let Some(plan) = plan else {
                    println!("{scene} {speed} m/s guard {guard} N: {}", render_all(&diags, &src));
                    continue;
                };
                let (peaks, stop) = run_peaks(&plan);
                let i = plan
                    .steps
                    .iter()
                    .rposition(|s| matches!(s.kind, tactus::plan::StepKind::Contact { .. }))
                    .unwrap();
                let peak = peaks.0.get(i).copied().unwrap_or(0.0);
                println!(
                    "{scene:8} {speed:>6} m/s guard {guard:4} N: peak {peak:7.2} N  ratio {:.3}  over {:6.2} N  {stop:?}",
                    peak / guard,
                    peak - guard
                );
            }
        }
    }
}

/// A fast approach strikes the part with the tool's momentum before it can stop: E115
/// when the guard plus `m v / 1 ms` reaches the limit (the eraser's 0.15 kg at 0.1 m/s:
/// 15 N), clear at 0.02 m/s (3 N).
#[test]
fn a_fast_approach_is_warned_about_its_strike() {
    let contact = |speed: &str| {
        format!("contact in board {{ approach +z speed {speed} m/s; until force z >= 30 N within 5 s; limit force 40 N }}\n")
    };
    let (plan, src, diags) = board(&contact("0.1"));
    assert!(plan.is_some());
    assert_eq!(the_warning(&diags, &src), (Code::E115, "force z >= 30 N"));
    let text = render_all(&diags, &src);
    assert!(text.contains("strikes with up to 15 N more"), "{text}");
    // 10 N of room at 1 ms: 0.15 kg may approach at 0.0666 m/s.
    assert!(text.contains("approach at 0.0666 m/s or slower"), "{text}");
    clean(board(&contact("0.02")));
    // A touch ends an `or` at its force term, whatever else the guard waits on: the strike
    // is the same (tester round 12: warned without the `or`, silent with it, then stopped
    // on the force limit).
    for guard in [
        "force z >= 30 N or distance >= 80 mm",
        "force z >= 30 N or (distance >= 80 mm and time > 1 s)",
    ] {
        let (plan, src, diags) = board(&format!(
            "contact in board {{ approach +z speed 0.1 m/s; until {guard} within 5 s; limit force 40 N }}\n"
        ));
        assert!(plan.is_some());
        assert_eq!(the_warning(&diags, &src), (Code::E115, guard));
    }
}

/// What a step leaves the tool pressing with reaches every next command that presses
/// (tester findings, second round): a `contact` after a wipe starts at the wipe's force
/// (E110 against the contact's limit); a hold's moment reaches the next step's moment limit
/// (E111); a contact's strike, not only its guard, reaches the next step's limit (E115).
#[test]
fn what_a_step_leaves_reaches_every_next_pressing_command() {
    let wipe = |force: &str, limit: &str| {
        format!("wipe in board {{ force z {force}; path line to (0, 0.05, 0) m; speed 0.1 m/s; policy case1; limit {limit} }}\n")
    };
    // A contact after a 30 N wipe, under its own 25 N limit.
    let body = format!(
        "{CONTACT}{}contact in board {{ approach +z speed 0.01 m/s; until force z >= 10 N within 5 s; limit force 25 N }}\n",
        wipe("30 N", "force 40 N")
    );
    let (_, src, diags) = board(&body);
    let (code, at, _) = the_error(&diags, &src);
    assert_eq!((code, at), (Code::E110, "force 25 N"), "{}", render_all(&diags, &src));
    // A hold pressing 0.2 Nm, then a wipe limited to 0.1 Nm.
    let body = format!(
        "{CONTACT}hold in board {{ force z 20 N; moment x 0.2 Nm, y 0 Nm; for 1 s; policy case1 }}\n{}",
        wipe("20 N", "moment 0.1 Nm")
    );
    let (_, src, diags) = board(&body);
    let (code, at, _) = the_error(&diags, &src);
    assert_eq!(
        (code, at),
        (Code::E111, "moment 0.1 Nm"),
        "{}",
        render_all(&diags, &src)
    );
    // A 20 N guard approached at 0.1 m/s: the eraser strikes with up to 15 N more than
    // the 30 N the next wipe is limited to leaves room for.
    let body = format!(
        "contact in board {{ approach +z speed 0.1 m/s; until force z >= 20 N within 5 s }}\n{}",
        wipe("20 N", "force 30 N")
    );
    let (plan, src, diags) = board(&body);
    assert!(plan.is_some());
    let (code, at) = the_warning(&diags, &src);
    assert_eq!((code, at), (Code::E115, "force 30 N"), "{}", render_all(&diags, &src));
}

/// A guard that waits on force and time together pushes on after the touch: warned about
/// at the guard, and the next step's limit is checked against the contact's own.
#[test]
fn a_guard_that_pushes_on_after_the_touch_is_warned_about() {
    let body = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N and time > 4 s within 8 s }\n";
    let (plan, src, diags) = board(body);
    assert!(plan.is_some());
    assert_eq!(the_warning(&diags, &src), (Code::E115, "force z >= 8 N and time > 4 s"));
    clean(board(CONTACT));
}

/// An approach whose `within` ends before it can touch (30 mm at 5 mm/s in 3 s) is refused
/// at the `within` (E116), not stopped with "no contact within 3 s".
#[test]
fn an_approach_that_cannot_reach_in_time_is_refused() {
    let contact = |within: &str| {
        format!("move linear to pose in board (0, -0.3, -0.03) m speed 0.1 m/s\ncontact in board {{ approach +z speed 0.005 m/s; until force z >= 8 N within {within} }}\n")
    };
    let (_, src, diags) = board(&contact("3 s"));
    let (code, at, _) = the_error(&diags, &src);
    assert_eq!((code, at), (Code::E116, "3 s"), "{}", render_all(&diags, &src));
    clean(board(&contact("8 s")));
}

/// A `follow edge` presses a face on an edge, which it touches along the edge: a moment
/// about the edge is refused where it is written (E117; tester round 4: `moment x 0 Nm`
/// tipped to the tilt limit in 1.1 s), and a loop across it is warned about, at 0 Nm too
/// (E118: it lets the tool roll onto the line's end).
#[test]
fn a_moment_about_the_edge_a_follow_edge_presses_on_is_refused() {
    let text = std::fs::read_to_string(common::root().join("programs/deburr_housing.tact")).unwrap();
    let with = |moment: &str| {
        let edited = text.replacen(
            "    force z 15 N\n",
            &format!("    force z 15 N\n    moment {moment}\n"),
            1,
        );
        assert_ne!(edited, text);
        compile(edited)
    };
    for moment in ["x 0 Nm", "x 0.05 Nm", "x 0 Nm, y 0 Nm"] {
        let (plan, src, diags) = with(moment);
        assert!(plan.is_none(), "`moment {moment}` checked clean");
        let e = diags.iter().find(|d| d.is_error()).expect("an error");
        assert_eq!(e.code, Code::E117, "{}", render_all(&diags, &src));
        assert!(
            src.text[e.span.start..e.span.end].starts_with("x 0"),
            "{}",
            render_all(&diags, &src)
        );
    }
    let (plan, src, diags) = with("y 0.2 Nm");
    assert!(plan.is_some(), "{}", render_all(&diags, &src));
    assert!(
        diags.iter().any(|d| d.code == Code::E118),
        "{}",
        render_all(&diags, &src)
    );
    // A loop at 0 Nm lets the tool roll too (3.8° measured, 0.3° without one).
    let (plan, src, diags) = with("y 0 Nm");
    assert!(
        plan.is_some() && diags.iter().any(|d| d.code == Code::E118),
        "{}",
        render_all(&diags, &src)
    );
}

/// A part declared tilted by the step's tilt limit or more stops the step as it touches (the
/// tool is pressed flat in the nominal frame): refused at the step, with the deviation shown
/// (E120; tester round 4: 30° about x stopped 0.2 s into the pass). Under a 4° limit, 5° is
/// refused (it stopped 0.3 s into the wipe), 3° runs, and a moment loop about x and y does
/// not save it (a tester's 12° under one stopped at 0.16 s). With a second part in the scene,
/// tilted, the part under the wipe is the one that counts.
#[test]
fn a_part_tilted_past_the_tilt_limit_is_refused_at_the_step() {
    let tilted = |deg: f64, block: f64, body: &str| {
        let prelude = common::whiteboard_prelude("tilted").replace(
            "{ friction 0.35 }",
            &format!(
                "{{ friction 0.35; deviation tilt {deg} deg about x }}\nframe stand at (0.70, 0.30, 0.30) m\nworkpiece block box (0.05, 0.05, 0.02) m at stand {{ deviation tilt {block} deg about x }}"
            ),
        );
        compile(format!("{prelude}{CONTACT}{body}"))
    };
    let wipe =
        "wipe in board { force z 10 N; path line to (0, 0.1, 0) m; speed 0.1 m/s; policy case1; limit tilt 4 deg }\n";
    let (plan, src, diags) = tilted(5.0, 0.0, wipe);
    assert!(plan.is_none(), "{}", render_all(&diags, &src));
    let (code, at, d) = the_error(&diags, &src);
    assert_eq!((code, at), (Code::E120, "board"), "{}", render_all(&diags, &src));
    assert!(render_all(std::slice::from_ref(d), &src).contains("deviation tilt 5 deg about x"));
    let (plan, src, diags) = tilted(3.0, 0.0, wipe);
    assert!(plan.is_some(), "{}", render_all(&diags, &src));
    let free = "wipe in board { force z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, 0.1, 0) m; speed 0.1 m/s; policy case1; limit tilt 4 deg }\n";
    let (_, src, diags) = tilted(5.0, 0.0, free);
    assert!(
        diags.iter().any(|d| d.code == Code::E120),
        "{}",
        render_all(&diags, &src)
    );
    // The block is tilted, not the board the wipe presses on (`sim::clearance::part_under`).
    let (plan, src, diags) = tilted(0.0, 30.0, wipe);
    assert!(plan.is_some(), "{}", render_all(&diags, &src));
}

/// An edge number the parser found out of range (E008, read as 0) is not also "no edge 0"
/// (E088; tester round 4); `edge(0)` written as such still is.
#[test]
fn an_out_of_range_edge_number_is_one_error() {
    let text = std::fs::read_to_string(common::root().join("programs/deburr_housing.tact")).unwrap();
    for (edge, code) in [("18446744073709551617", Code::E008), ("0", Code::E088)] {
        // The command, not the comment that names it.
        let edited = text.replacen(
            "\nfollow edge housing.edge(3) {",
            &format!("\nfollow edge housing.edge({edge}) {{"),
            1,
        );
        let (plan, src, diags) = compile(edited);
        assert!(plan.is_none());
        let errors: Vec<Code> = diags.iter().filter(|d| d.is_error()).map(|d| d.code).collect();
        assert_eq!(errors, [code], "{}", render_all(&diags, &src));
    }
}

/// Tester round 10: a part declared 8 mm further away than its frame says is 8 mm further
/// for the approach's time too. E116 had measured to the nominal plane only (less its 5 mm
/// margin), so `within 2.7 s` checked clean and the run stopped on "no contact within
/// 2.7 s"; the check now measures to the declared surface, and the run agrees both ways.
#[test]
fn an_approach_to_a_part_declared_further_away_is_timed_to_the_part() {
    let contact = |within: &str| {
        format!(
            "{}contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within {within} }}\n",
            common::whiteboard_prelude("deviated approach")
                .replace("{ friction 0.35 }", "{ friction 0.35; deviation offset 8 mm along z }")
        )
    };
    let (_, src, diags) = compile(contact("2.7 s"));
    let (code, at, d) = the_error(&diags, &src);
    assert_eq!((code, at), (Code::E116, "2.7 s"), "{}", render_all(&diags, &src));
    assert!(
        d.message
            .contains("58.0 mm away where `whiteboard`'s declared deviation"),
        "{}",
        d.message
    );
    let (plan, src, diags) = compile(contact("3.5 s"));
    let mut plan = plan.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)));
    let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
    assert!(summary.stop.is_none(), "{:?}", summary.stop);
    // What E116 refused, run anyway (the accepted plan with the refused timeout): it stops.
    for step in &mut plan.steps {
        if let tactus::plan::StepKind::Contact { timeout, .. } = &mut step.kind {
            *timeout = Some(2.7);
        }
    }
    let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
    let stop = summary.stop.expect("a stop");
    assert!(
        format!("{}", stop.reason).contains("no contact within"),
        "{}",
        stop.reason
    );
}

/// Tester round 10: a hybrid step whose moment loop turns the tool onto the real surface puts
/// the arm where the part's declared deviation carries it. A tray declared tilted 2° took the
/// wrist through its singularity after a clean check (q₅ from 3.0° to −0.1°); the path is now
/// walked on the real part too, and the refusal says so. Tilted the other way, or with no
/// deviation, the same job checks clean; the refused one, run anyway, stops.
#[test]
fn a_moment_loop_on_a_part_declared_tilted_is_checked_where_the_tool_goes() {
    let tray = |deviation: &str, moment: &str| {
        format!(
            r#"task "low tray line"
robot rpy6 from "robots/rpy6.urdf"
tool pad {{ mass 0.25 kg; tcp (0, 0, 0.05) m; shape box (0.06, 0.04, 0.02) m; compliance stiffness 15000 N/m damping 150 Ns/m }}
frame tray at (0.42, 0, 0.03) m rpy (180, 0, 0) deg
workpiece tray_bottom box (0.40, 0.30, 0.02) m at tray {{ friction 0.3{deviation} }}
friction 0.3
ready = joints (0, 40, 100, 0, 40, 0) deg
far = pose in tray (0.08, 0, -0.03) m
move to ready speed 30 deg/s
move to pose far speed 30 deg/s
zero sensor
contact in tray {{ approach +z speed 0.01 m/s; until force z >= 6 N within 5 s }}
wipe in tray {{ force z 10 N; path line to (-0.07, 0, 0) m{moment}; speed 40 mm/s; limit force 30 N, tilt 5 deg }}
"#
        )
    };
    let tilted = "; deviation tilt 2 deg about y";
    let loop_xy = "; moment x 0 Nm, y 0 Nm";
    let (_, src, diags) = compile(tray(tilted, loop_xy));
    let (code, _, d) = the_error(&diags, &src);
    assert_eq!(code, Code::E053, "{}", render_all(&diags, &src));
    assert!(
        d.message.contains("where its declared deviation puts it"),
        "{}",
        d.message
    );
    clean(compile(tray("; deviation tilt -2 deg about y", loop_xy)));
    let (plan, src, diags) = compile(tray("", loop_xy));
    let mut plan = plan.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)));
    // Without the moment loop the tool stays flat to the nominal frame: clean, and its plan
    // has the tilted part, which the refused script's run meets.
    let (flat, src, diags) = compile(tray(tilted, ""));
    let flat = flat.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)));
    plan.workpieces = flat.workpieces;
    let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
    let stop = summary.stop.expect("the refused job ran to its end");
    assert!(format!("{}", stop.reason).contains("singular"), "{}", stop.reason);
    // The stop says where to look, not only that the controller cannot go on.
    let help = stop.diagnostic().help.unwrap_or_default();
    assert!(help.contains("`deviation`") && help.contains("E053"), "{help}");
}

/// An approach whose guard holds without a touch (a `distance`, or a `time` at the
/// approach's speed) before the tool can reach the surface ends in the air, and what
/// presses next strikes the part (tester round 12: `or distance >= 10 mm` 30 mm above a
/// plate, then a wipe at 236 N against its 60 N limit): E116. Here the board is 50 mm
/// away; a distance or time that goes past it is clean.
#[test]
fn an_approach_that_ends_in_the_air_is_refused() {
    let contact =
        |guard: &str| format!("contact in board {{ approach +z speed 0.02 m/s; until {guard} within 5 s }}\n");
    for (guard, term) in [
        ("force z >= 8 N or distance >= 10 mm", "distance >= 10 mm"),
        ("force z >= 8 N or time > 1 s", "time > 1 s"),
    ] {
        let (plan, src, diags) = board(&wipe("10 N", "").replace(CONTACT, &contact(guard)));
        assert!(plan.is_none());
        let (code, at, d) = the_error(&diags, &src);
        assert_eq!((code, at), (Code::E116, guard), "{}", render_all(&diags, &src));
        let message = &d.message;
        assert!(message.contains(&format!("its `{term}` holds after")), "{message}");
        assert!(message.contains("the surface is 50.0 mm away"), "{message}");
    }
    for guard in ["force z >= 8 N or distance >= 60 mm", "force z >= 8 N or time > 3 s"] {
        let (plan, src, diags) = board(&wipe("10 N", "").replace(CONTACT, &contact(guard)));
        assert!(plan.is_some(), "{}", render_all(&diags, &src));
    }
}

/// A guard no touch along the approach can make hold is refused (E125): approaching +z a
/// touch loads force z above 0 and leaves x and y near 0 (tester round 12: both pressed
/// on to the 100 N limit after a clean check). The right sign, the magnitude, an `or`
/// with a term that can hold, and a moment are clean.
#[test]
fn a_guard_no_touch_can_make_hold_is_refused() {
    let contact =
        |guard: &str| format!("contact in board {{ approach +z speed 0.02 m/s; until {guard} within 5 s }}\n");
    for guard in [
        "force z <= -8 N",
        "force x >= 8 N",
        "force y <= -3 N and force z >= 8 N",
    ] {
        let (plan, src, diags) = board(&contact(guard));
        assert!(plan.is_none());
        let (code, at, _) = the_error(&diags, &src);
        assert_eq!((code, at), (Code::E125, guard), "{}", render_all(&diags, &src));
    }
    for guard in [
        "force z >= 8 N",
        "force >= 8 N",
        "force x >= 8 N or force z >= 8 N",
        "moment x >= 0.1 Nm",
    ] {
        let (plan, src, diags) = board(&contact(guard));
        assert!(
            plan.is_some() && diags.iter().all(|d| d.code != Code::E125),
            "{guard}: {}",
            render_all(&diags, &src)
        );
    }
}

/// E116 judges the whole way: the board is 50 mm away at 0.02 m/s, 2.5 s, plus half the
/// 0.1 s ramp and the felt's 0.2 mm to 8 N (spring and damper): 2.56 s. `within 2.55 s` is refused (a 5 mm
/// allowance had let up to 0.25 s short pass, then stop: tester round 12), and `within
/// 2.6 s` is not, and its run touches and holds.
#[test]
fn an_approach_within_is_judged_on_the_whole_way() {
    let contact = |within: &str| {
        format!("contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within {within} }}\n")
    };
    let (plan, src, diags) = board(&contact("2.55 s"));
    assert!(plan.is_none());
    assert_eq!(the_error(&diags, &src).0, Code::E116, "{}", render_all(&diags, &src));
    let (plan, src, diags) = board(&contact("2.6 s"));
    let plan = plan.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)));
    let summary = tactus::runtime::run(&plan, Default::default()).unwrap();
    assert!(summary.ok(), "{summary}");
}
