//! Supervision without holes (issue 19.1). A tare taken in contact cannot blind the force
//! limit: the checker refuses it (E074) and the always-on 100 N limit also holds on the
//! untared reading. Contact loss is watched in every phase of a hybrid step (ramp, settle,
//! the path or the hold, the tail), and a step that begins in the air searches no further
//! than an approach overtravels: the distance the tool travels after its surface vanishes
//! is measured here for each phase and bounded (docs/errors.md, E060).
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::{Point3, Vector3};
use tactus::diag::{render_all, Code, SourceFile};
use tactus::plan::{from_pose, Plan, StepKind};
use tactus::runtime::{Recorder, RunEvent, RunOptions, Session, StopReason, TickRecord};
use tactus::sim::fault::{Fault, FaultKind, FaultPlan};

const CONTACT: &str = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n";

fn compile(body: &str) -> (Option<Plan>, SourceFile, Vec<tactus::diag::Diagnostic>) {
    let src = SourceFile::new(
        "supervision.tact",
        format!("{}{body}", common::whiteboard_prelude("supervision")),
    );
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    (plan, src, diags)
}

fn plan(body: &str) -> Plan {
    let (plan, src, diags) = compile(body);
    assert!(diags.is_empty(), "{}", render_all(&diags, &src));
    plan.expect("plan")
}

/// `zero sensor` after a command that leaves the tool pressed on the part, with no motion
/// away since, is refused at check time (E074), on every pass of a `repeat`; after a
/// `retreat` or a move it is accepted.
#[test]
fn a_tare_in_contact_is_refused_at_check_time() {
    let hold = "hold in board { force z 20 N; for 0.5 s }\n";
    for (body, line) in [
        (format!("{CONTACT}zero sensor\n"), 12),
        (format!("{CONTACT}wait 0.5 s\nzero sensor\n"), 13),
        (format!("{CONTACT}{hold}zero sensor\n"), 13),
        (
            format!("repeat 2 {{\n{CONTACT}{hold}retreat 20 mm\nmove linear to start speed 0.1 m/s\n}}\n{CONTACT}zero sensor\n"),
            18,
        ),
        (format!("repeat 2 {{\nzero sensor\n{CONTACT}{hold}}}\n"), 12),
    ] {
        let (plan, src, diags) = compile(&body);
        let rendered = render_all(&diags, &src);
        assert!(plan.is_none(), "accepted:\n{body}");
        let d = diags.iter().find(|d| d.code == Code::E074).unwrap_or_else(|| panic!("{rendered}"));
        assert_eq!(src.line_col(d.span.start).0, line, "{rendered}");
        assert!(rendered.contains("in contact"), "{rendered}");
    }
    for body in [
        format!("{CONTACT}retreat 20 mm\nzero sensor\n"),
        format!("{CONTACT}move linear to start speed 0.1 m/s\nzero sensor\n"),
    ] {
        plan(&body);
    }
}

/// The largest contact force the simulator saw (ground truth), N.
#[derive(Default)]
struct Peak(f64);

impl Recorder for Peak {
    fn tick(&mut self, r: &TickRecord) {
        if let Some(c) = r.contact {
            self.0 = self.0.max(c.force.norm());
        }
    }
    fn event(&mut self, _: &RunEvent) {}
}

/// The issue's scenario: press to 90 N, `zero sensor`, hold 90 N. The checker refuses it;
/// forced into the plan anyway (as a REPL or a hand-made plan could), the run stops on the
/// always-on limit of the untared reading, before the tool presses much past 100 N (it
/// pressed ~150 N and completed before).
#[test]
fn a_tare_in_contact_cannot_blind_the_always_on_force_limit() {
    let press = "hold in board { force z 90 N; for 1 s }\n";
    let (refused, _, diags) = compile(&format!("{CONTACT}{press}zero sensor\n{press}retreat 30 mm\n"));
    assert!(refused.is_none() && diags.iter().any(|d| d.code == Code::E074));

    // The prelude's tare moved to between the holds: the only one (a second would also be
    // caught as a 90 N drift of the offset).
    // (90 N is within the controller's overshoot of the 100 N limit: E115 warns, and the
    // plan is made.)
    let (p, src, diags) = compile(&format!("{CONTACT}{press}{press}retreat 30 mm\n"));
    assert!(
        diags.iter().all(|d| d.code == Code::E115),
        "{}",
        render_all(&diags, &src)
    );
    let mut p = p.expect("plan");
    let tare = p.steps.remove(2);
    assert_eq!(tare.kind, StepKind::ZeroSensor);
    p.steps.insert(4, tare);
    assert!(matches!(p.steps[3].kind, StepKind::Hybrid(_)) && matches!(p.steps[5].kind, StepKind::Hybrid(_)));
    let mut peak = Peak::default();
    let mut session = Session::simulated(&p, RunOptions::default()).unwrap();
    session.record_to(&mut peak);
    let stop = session.steps(&p.steps).expect_err("the second hold completed");
    drop(session);
    // Either stop is the arm stopping safely. The tared sensor reads the 90 N it presses as
    // 0 N, so the hold's ramp relieves the tool and the reading goes negative: a force
    // controller that goes by its sensor sees no pressing force and stops on contact loss
    // (since tester round 5), before the always-on limit of the untared reading acts.
    match stop.reason {
        StopReason::ForceLimit { limit, measured, .. } => {
            assert_eq!(limit, 100.0);
            assert!(measured > 100.0, "{measured}");
        }
        StopReason::ContactLost => {}
        ref other => panic!("stopped for {other} at {} in {}", stop.time, stop.command),
    }
    assert_eq!(stop.command, "hold");
    println!(
        "stopped at {:.1} N untared; the tool pressed at most {:.1} N",
        stop_force(&stop.reason),
        peak.0
    );
    assert!(peak.0 < 110.0, "the tool pressed {:.1} N", peak.0);
}

fn stop_force(r: &StopReason) -> f64 {
    match r {
        StopReason::ForceLimit { measured, .. } => *measured,
        _ => f64::NAN,
    }
}

/// Where the TCP was at every tick (the real arm's kinematics), with the time.
#[derive(Default)]
struct Track {
    ticks: Vec<(f64, Vector3<f64>)>,
    starts: Vec<f64>,
}

impl Recorder for Track {
    fn tick(&mut self, r: &TickRecord) {
        self.ticks.push((r.time, r.tcp.translation.vector));
    }
    fn event(&mut self, e: &RunEvent) {
        if let RunEvent::StepStarted { time, .. } = e {
            self.starts.push(*time);
        }
    }
}

/// Run `plan`, the workpieces vanishing at `vanish` s if given: the stop's reason, the
/// track, and (with a vanish) the largest distance the TCP went from where it was when the
/// part vanished, in all and along the board's normal, m.
fn run(plan: &Plan, vanish: Option<f64>) -> (Option<StopReason>, Track, f64, f64) {
    let mut options = RunOptions::default();
    if let Some(at) = vanish {
        let mut faults = FaultPlan::default();
        assert!(faults.push(Fault {
            at,
            kind: FaultKind::WorkpieceVanishes
        }));
        options.sim.faults = faults;
    }
    let mut track = Track::default();
    let mut session = Session::simulated(plan, options).unwrap();
    session.record_to(&mut track);
    let stop = session.steps(&plan.steps).err().map(|s| s.reason);
    drop(session);
    let (mut all, mut normal) = (0.0_f64, 0.0_f64);
    if let Some(at) = vanish {
        let from = track.ticks.iter().find(|(t, _)| *t >= at).map(|(_, p)| *p).unwrap();
        let n = from_pose(&plan.frames[0].pose).rotation * Vector3::z();
        for (t, p) in &track.ticks {
            if *t >= at {
                all = all.max((p - from).norm());
                normal = normal.max((p - from).dot(&n));
            }
        }
    }
    (stop, track, all, normal)
}

/// Most the tool may travel after its surface vanishes under a pressing hybrid step, in
/// all and along the surface normal (docs/errors.md, E060, "contact loss"), m.
const LUNGE_BOUND: f64 = 0.010;

/// On a path, the tool may also go on along it at the step's speed for this long: the
/// 50 ms debounce of a loss and the braking (at most 0.3 s), s.
const PATH_COAST: f64 = 0.35;

/// The part vanishes in each phase of a `hold` (ramp, settle, holding, tail) and of a
/// `wipe` (at touchdown, on the path, in the tail): each ends in `contact_lost` with the
/// tool within [`LUNGE_BOUND`] of where it was.
#[test]
fn contact_loss_is_caught_in_every_phase_with_the_lunge_bounded() {
    // hold: ramp 0.2 s, settle to 0.5 s, holding to 1.5 s, tail to 1.7 s.
    let hold = plan(&format!(
        "{CONTACT}hold in board {{ force z 15 N; for 1 s }}\nretreat 30 mm\n"
    ));
    // wipe: 100 mm at 50 mm/s: the path from 0.5 s to about 2.5 s, the tail after it.
    let wipe = plan(&format!(
        "{CONTACT}wipe in board {{ force z 10 N; path line to (0, -0.2, 0) m; speed 50 mm/s }}\nretreat 30 mm\n"
    ));
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for (name, p, phases) in [
        (
            "hold",
            &hold,
            &[("ramp", 0.1), ("settle", 0.35), ("holding", 1.0), ("tail", 1.53)][..],
        ),
        ("wipe", &wipe, &[("touchdown", 0.0), ("path", 1.5), ("tail", -0.17)][..]),
    ] {
        let (none, clean, _, _) = run(p, None);
        assert!(none.is_none(), "{name} without a fault: {none:?}");
        let (start, end) = (clean.starts[4], clean.starts[5]);
        for &(phase, offset) in phases {
            let at = if offset < 0.0 {
                end + offset
            } else {
                start + offset + 1e-4
            };
            let (stop, _, all, normal) = run(p, Some(at));
            report.push(format!(
                "{name} {phase} (vanish at {at:.3} s): {:.2} mm, {:.2} mm along the normal",
                all * 1e3,
                normal * 1e3
            ));
            if !matches!(stop, Some(StopReason::ContactLost)) {
                failures.push(format!("{name} {phase}: stopped for {stop:?}"));
            }
            if all > LUNGE_BOUND || normal > LUNGE_BOUND {
                failures.push(format!("{name} {phase}: went {:.1} mm", all * 1e3));
            }
        }
    }
    println!("{}", report.join("\n"));
    assert!(failures.is_empty(), "{}\n{}", failures.join("\n"), report.join("\n"));
}

/// The bundled wipe (1 m/s) with its board vanishing at touchdown (the tool went ~98 mm
/// before) and on its path: along the normal the lunge is bounded as above; along the path
/// the tool goes on at its speed for the 50 ms the loss takes to count, then brakes.
#[test]
fn the_bundled_wipe_losing_its_board_stops_within_the_bound() {
    let p = common::program_plan("wipe_whiteboard");
    let (_, clean, _, _) = run(&p, None);
    let first_hybrid = p
        .steps
        .iter()
        .position(|s| matches!(s.kind, StepKind::Hybrid(_)))
        .unwrap();
    let StepKind::Hybrid(h) = &p.steps[first_hybrid].kind else {
        unreachable!()
    };
    for (phase, offset, along) in [("touchdown", 1e-4, 0.0), ("path", 0.9, h.speed * PATH_COAST)] {
        let at = clean.starts[first_hybrid] + offset;
        let (stop, _, all, normal) = run(&p, Some(at));
        println!(
            "bundled wipe, vanish {phase}: {:.2} mm, {:.2} mm along the normal",
            all * 1e3,
            normal * 1e3
        );
        assert!(matches!(stop, Some(StopReason::ContactLost)), "{phase}: {stop:?}");
        assert!(normal < LUNGE_BOUND, "{phase}: {:.1} mm along the normal", normal * 1e3);
        assert!(all < LUNGE_BOUND + along, "{phase}: went {:.1} mm", all * 1e3);
    }
}

/// A hybrid step begun 50 mm in front of the board, no `contact` before it: the force loop
/// drives the tool towards the board, and the step stops after the 20 mm an approach may
/// overtravel (plus the braking) rather than search further under force control.
#[test]
fn a_hybrid_step_begun_in_the_air_searches_no_further_than_an_approach() {
    let p = plan("hold in board { force z 15 N; for 2 s }\n");
    let (stop, track, _, _) = run(&p, None);
    assert!(matches!(stop, Some(StopReason::ContactLost)), "{stop:?}");
    let start = track.starts[3];
    let from = track.ticks.iter().find(|(t, _)| *t >= start).unwrap().1;
    let n = from_pose(&p.frames[0].pose).rotation * Vector3::z();
    let went = track.ticks.iter().map(|(_, q)| (q - from).dot(&n)).fold(0.0, f64::max);
    let board = from_pose(&p.frames[0].pose)
        .inverse_transform_point(&Point3::from(from))
        .z;
    assert!(
        (board + 0.05).abs() < 1e-3,
        "began {:.1} mm from the board",
        -board * 1e3
    );
    assert!(
        (0.02..0.02 + LUNGE_BOUND).contains(&went),
        "went {:.1} mm towards the board",
        went * 1e3
    );
}

/// A free motion is done only where it was sent. The plate really stands 50 mm higher
/// than the script declares (which the checker cannot know: the plan is edited after
/// `check`), so the joint move to the edge runs the tool into its top face and stalls about
/// 49 mm short, pressing under the 100 N limit: it was reported done, and the next step's
/// contact "fired" on the plate's top. Now the move stops with `target_not_reached`, naming
/// the force on the tool. (Declared where it really is, the checker refuses the move: E076.)
#[test]
fn a_move_that_runs_into_a_part_is_not_done() {
    let text = r#"task "deburr a plate edge at 45 deg"
robot rpy6 from "robots/rpy6.urdf"
tool burr { mass 0.5 kg; tcp (0, 0, 0.12) m; shape cylinder radius 0.004 m length 0.03 m }
frame plate at (0.55, 0, 0.25) m rpy (180, 0, 0) deg
workpiece part box (0.2, 0.4, 0.1) m at plate { friction 0.3 }
frame edge at (0.45, -0.15, 0.25) m rpy (0, 135, 0) deg
home = joints (0, 40, 85, 0, -35, 0) deg
move to home speed 30 deg/s
move to pose in edge (0, 0, -0.02) m speed 30 deg/s
"#;
    let src = SourceFile::new("plate_edge.tact", text);
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    assert!(diags.iter().all(|d| !d.is_error()), "{}", render_all(&diags, &src));
    let mut plan = plan.unwrap();
    let clear = tactus::runtime::run(&plan, RunOptions::default()).unwrap();
    assert!(clear.stop.is_none(), "where declared, the part is not in the way");
    plan.workpieces[0].actual.position[2] += 0.05;
    let summary = tactus::runtime::run(&plan, RunOptions::default()).unwrap();
    let stop = summary.stop.as_ref().expect("the stalled move stops the run");
    let StopReason::TargetNotReached { distance, force } = stop.reason else {
        panic!("stopped on {}", stop.reason);
    };
    assert!(distance > 0.03 && force > 10.0, "{distance} m, {force} N");
    assert_eq!(summary.steps.len(), 2, "the second move is the stopped step");
    // Moves that meet nothing arrive: every step of the bundled wipe is done.
    let wipe = tactus::runtime::run(&common::program_plan("wipe_whiteboard"), RunOptions::default()).unwrap();
    assert!(wipe.stop.is_none());
}
