//! The direct path on a mesh's feature edge (issue 16 item 4): `follow edge
//! housing.edge(3) { … }` plans exactly the steps of the hand-written lead-in, contact,
//! feed and lead-out in a frame on the edge, so the checker's reach, speed, torque,
//! turning and clearance checks and the runtime are the ones every motion has; and each
//! mistake in it is a located diagnostic (E088/E026 as for a frame on an edge, E097–E103).
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common::root;
use tactus::diag::{render_all, Code, Diagnostic, SourceFile};
use tactus::plan::{FsLoader, Plan, StepKind};

/// The bundled housing program's declarations, then `body`.
fn script(body: &str) -> String {
    format!(
        r#"task "edge path"
robot rpy6 from "robots/rpy6.urdf"
tool file {{
    mass 0.4 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
}}
frame fixture at (0.66, 0, 0.10) m
workpiece housing mesh "parts/housing.stl" units mm at fixture {{ friction 0.25 }}
frame plate_at at (0.5, 0.3, 0.1) m
workpiece plate box (0.2, 0.2, 0.02) m at plate_at
friction 0.25
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
zero sensor
{body}
"#
    )
}

fn compile(text: &str) -> (SourceFile, Option<Plan>, Vec<Diagnostic>) {
    let src = SourceFile::new("programs/edge_path_test.tact", text.to_string());
    let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
    (src, plan, diags)
}

fn plan_of(body: &str) -> Plan {
    let (src, plan, diags) = compile(&script(body));
    plan.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)))
}

/// The errors' codes and the text each points at.
fn errors(body: &str) -> Vec<(Code, String)> {
    let (src, _, diags) = compile(&script(body));
    diags
        .iter()
        .filter(|d| d.is_error())
        .map(|d| (d.code, src.slice(d.span).to_string()))
        .collect()
}

/// What the summary calls a step.
fn name(k: &StepKind) -> &'static str {
    match k {
        StepKind::MoveJoint { .. } => "move",
        StepKind::MoveLinear { .. } => "move linear",
        StepKind::Contact { .. } => "contact",
        StepKind::Hybrid(h) => h.kind.command(),
        StepKind::Retreat { .. } => "retreat",
        StepKind::ZeroSensor => "zero sensor",
        _ => "other",
    }
}

const FEED: &str = "force z 15 N\n    speed 20 mm/s\n    policy case1\n    limit force 40 N\n    ramp 0.3 s";

/// The steps as JSON without their source positions, and with the edge frame's name
/// replaced: what the runtime receives.
fn steps_json(plan: &Plan, frame: &str) -> Vec<String> {
    plan.steps
        .iter()
        .map(|s| serde_json::to_string(&s.kind).unwrap().replace(frame, "EDGE"))
        .collect()
}

#[test]
fn the_direct_path_plans_the_hand_written_steps() {
    let direct = plan_of(&format!("follow edge housing.edge(3) {{\n    {FEED}\n}}"));
    let hand = plan_of(&format!(
        "frame e3 at housing.edge(3)
move linear to pose in e3 (0.005, 0, -0.03) m speed 0.1 m/s
contact in e3 {{
    approach +z speed 0.01 m/s
    until force z >= 10 N within 5 s
}}
follow edge in e3 {{
    {FEED}
    edge from (5, 0, 0) mm to (71, 0, 0) mm
}}
retreat 30 mm"
    ));
    let kinds: Vec<&str> = direct.steps.iter().map(|s| name(&s.kind)).collect();
    assert_eq!(
        kinds,
        [
            "move",
            "zero sensor",
            "move linear",
            "contact",
            "follow edge",
            "retreat"
        ]
    );
    assert_eq!(
        steps_json(&direct, "housing.edge(3)"),
        steps_json(&hand, "e3"),
        "the direct path is the hand-written sequence"
    );
    // Each of its steps points at the `follow edge` line.
    let line = direct.steps[2].span.line;
    assert!(direct.steps[2..].iter().all(|s| s.span.line == line));
}

#[test]
fn lead_trim_working_angle_and_near_change_the_path() {
    let plan = plan_of(&format!(
        "follow edge housing.edge(near (0, 40, 36) mm) rpy (0, 5, 0) deg {{
    {FEED}
    lead in 20 mm
    lead out 40 mm
    trim 10 mm
}}"
    ));
    let step = |k: &str| plan.steps.iter().find(|s| name(&s.kind) == k).unwrap();
    let StepKind::Hybrid(h) = &step("follow edge").kind else {
        panic!("a follow edge")
    };
    // Edge 8 is 120 mm long: the feed runs from 10 to 110 mm along it.
    let xs: Vec<f64> = h.path.waypoints.iter().map(|w| w[0]).collect();
    assert!(
        (xs[0] - 0.010).abs() < 1e-9 && (xs[xs.len() - 1] - 0.110).abs() < 1e-9,
        "{xs:?}"
    );
    assert_eq!(h.frame, "housing.edge(near (0, 40, 36) mm) rpy (0, 5, 0) deg");
    let StepKind::Retreat { distance, .. } = step("retreat").kind else {
        panic!("a retreat")
    };
    assert!((distance - 0.04).abs() < 1e-12);
    let StepKind::Contact { timeout, .. } = &step("contact").kind else {
        panic!("a contact")
    };
    assert!(
        (timeout.unwrap() - 4.0).abs() < 1e-9,
        "20 mm at 10 mm/s + 2 s: {timeout:?}"
    );
}

#[test]
fn a_misplaced_edge_is_located_as_for_a_frame_on_one() {
    let follow =
        |feature: &str, clauses: &str| errors(&format!("follow edge {feature} {{\n    {FEED}\n    {clauses}\n}}"));
    assert_eq!(follow("housing.edge(99)", ""), [(Code::E088, "99".to_string())]);
    assert_eq!(
        follow("housing.edge(near (0, 0, 100) mm)", ""),
        [(Code::E088, "(0, 0, 100) mm".to_string())]
    );
    assert_eq!(follow("plate.edge(1)", ""), [(Code::E026, "plate".to_string())]);
    assert_eq!(
        follow("housing.face(near (0, 0, 40) mm)", ""),
        [(Code::E098, "housing.face(near (0, 0, 40) mm)".to_string())]
    );
    // The pocket's rim: a loop with filleted corners.
    assert_eq!(
        follow("housing.edge(2)", ""),
        [(Code::E101, "housing.edge(2)".to_string())]
    );
    // Edge 6 is the chamfer's 5.7 mm end: the default 5 mm trim leaves nothing.
    assert_eq!(
        follow("housing.edge(6)", ""),
        [(Code::E099, "housing.edge(6)".to_string())]
    );
    assert_eq!(follow("housing.edge(6)", "trim 1 mm").len(), 0);
    assert_eq!(
        follow("housing.edge(3)", "trim 40 mm"),
        [(Code::E099, "40 mm".to_string())]
    );
    assert_eq!(
        follow("housing.edge(3)", "lead in 300 mm"),
        [(Code::E100, "300 mm".to_string())]
    );
    assert_eq!(
        follow("housing.edge(3)", "lead out 1 mm"),
        [(Code::E100, "1 mm".to_string())]
    );
    assert_eq!(
        follow(
            "housing.edge(3)",
            "trim 2 mm\n    edge from (70, 0, 0) mm to (5, 0, 0) mm"
        ),
        [(Code::E102, "trim 2 mm".to_string())]
    );
    assert_eq!(
        follow("housing.edge(3)", "lead in 2 s"),
        [(Code::E020, "s".to_string())]
    );
    assert_eq!(
        errors("follow edge housing.edge(3) {\n    force x 15 N\n    speed 20 mm/s\n}"),
        [(Code::E103, "x 15 N".to_string())]
    );
    assert_eq!(
        errors("frame e3 at housing.edge(3)\nmove linear to pose in e3 (0.005, 0, -0.03) m\ncontact in e3 { approach +z; until force z >= 10 N within 5 s }\nfollow edge in e3 { force z 15 N; speed 20 mm/s; lead in 5 mm }"),
        [(Code::E097, "lead in 5 mm".to_string())]
    );
}

#[test]
fn an_explicit_edge_runs_the_feed_backwards_from_its_own_start() {
    let plan = plan_of(&format!(
        "follow edge housing.edge(5) {{\n    {FEED}\n    edge from (115, 0, 0) mm to (5, 0, 0) mm\n}}"
    ));
    let StepKind::MoveLinear { .. } = plan.steps[2].kind else {
        panic!("the lead-in")
    };
    let StepKind::Hybrid(h) = &plan.steps[4].kind else {
        panic!("the feed")
    };
    assert!((h.path.waypoints[0][0] - 0.115).abs() < 1e-9);
}

/// The default trim keeps the feed off the edge's ends, where the tool's face overhangs
/// the part and the contact sits on the end corner: on the chamfer's upper edge the force
/// error's peak at the ends is gone with it.
#[test]
fn the_default_trim_keeps_the_force_steady_at_the_ends() {
    let run = |trim: &str| {
        let plan = plan_of(&format!("follow edge housing.edge(5) {{\n    {FEED}\n    {trim}\n}}"));
        let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
        assert!(summary.stop.is_none(), "{trim}: {:?}", summary.stop);
        let m = summary
            .steps
            .iter()
            .find_map(|s| s.metrics.clone())
            .expect("the feed's metrics");
        (m.rms_error(), m.max_error())
    };
    let (whole_rms, whole_max) = run("trim 0 mm");
    let (rms, max) = run("");
    assert!(max < 0.5 * whole_max, "peak {max:.3} N trimmed, {whole_max:.3} N whole");
    assert!(rms < whole_rms, "RMS {rms:.3} N trimmed, {whole_rms:.3} N whole");
}

/// An `edge from … to …` point past the edge's ends or beside it sends the feed off the
/// part: refused at the point (E114), not found by a contact-loss stop. Edge 3 is 76 mm long.
#[test]
fn an_edge_point_off_the_edge_is_refused_at_the_point() {
    for (points, at) in [
        ("(-5, 0, 0) mm to (70, 0, 0) mm", "(-5, 0, 0) mm"),
        ("(5, 0, 0) mm to (120, 0, 0) mm", "(120, 0, 0) mm"),
        ("(5, 3, 0) mm to (70, 3, 0) mm", "(5, 3, 0) mm"),
    ] {
        assert_eq!(
            errors(&format!(
                "follow edge housing.edge(3) {{\n    {FEED}\n    edge from {points}\n}}"
            )),
            [(Code::E114, at.to_string())],
            "{points}"
        );
    }
    plan_of(&format!(
        "follow edge housing.edge(3) {{\n    {FEED}\n    edge from (70, 0, 0) mm to (5, 0.5, 0) mm\n}}"
    ));
}

/// A face frame picked near a sharp edge has its face's normal: 2 mm from the housing
/// top's edge at x = 60 mm (and 3 mm from the pocket's rim) the frame once took the mean
/// of every face within 5 mm, the side's too, and leaned 45° (5.8°) off the top (a tester's
/// finding). Now it has the normal a path has there: straight down into the part.
#[test]
fn a_face_frame_near_a_sharp_edge_keeps_its_faces_normal() {
    for near in ["(58, 0, 40)", "(23, 0, 40)", "(40, 0, 40)"] {
        let plan = plan_of(&format!("frame top at housing.face(near {near} mm)"));
        let top = plan.frames.iter().find(|f| f.name == "top").expect("frame top");
        let z = tactus::plan::from_pose(&top.pose).rotation * nalgebra::Vector3::z();
        assert!(
            (z - nalgebra::Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9,
            "{near}: z {z:?}"
        );
    }
}

/// A force along x on a direct edge path is E030 at the force, with advice that names what
/// the script wrote (tester round 5: the help said to set the path's x component to 0.0050,
/// a path the script never wrote).
#[test]
fn a_force_along_the_feed_of_a_direct_path_is_refused_at_the_force() {
    let (src, plan, diags) = compile(&script(
        "follow edge housing.edge(1) {\n    force z 50 N, x 5 N; speed 60 mm/s; limit force 90 N\n}",
    ));
    assert!(plan.is_none());
    let e: Vec<_> = diags.iter().filter(|d| d.is_error()).collect();
    assert_eq!(e.len(), 1, "{}", render_all(&diags, &src));
    assert_eq!((e[0].code, src.slice(e[0].span)), (Code::E030, "x 5 N"));
    let help = e[0].help.as_deref().unwrap_or_default();
    assert!(help.contains("drop `force x`") && !help.contains("component"), "{help}");
}

/// A tester's lead-in (round 10, written out here: the direct path's `rpy (0, 0, 90)` is
/// E122 now): from `ready` the edge's turned frame is exactly 180° away,
/// so the short way from where the arm really stopped could be either; the run had turned
/// joint 4 the other way than the checker walked, past its limit, after a clean check. The
/// plan now states the turn's sense and the run follows it.
#[test]
fn a_lead_in_turning_half_round_turns_the_way_it_was_checked() {
    let stl = root().join("tests/fixtures/step_plate.stl");
    let text = format!(
        r#"task "step plate"
robot rpy6 from "robots/rpy6.urdf"
tool sander {{
    mass 0.6 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
    compliance stiffness 40000 N/m damping 300 Ns/m
}}
frame fixture at (0.55, 0, 0.05) m
workpiece plate mesh "{}" units mm at fixture {{ friction 0.3 }}
friction 0.3
ready = joints (0, 30, 95, 0, 50, 0) deg
frame feed at plate.edge(near (0, 0, 35) mm) rpy (0, 0, 90) deg
move to ready speed 30 deg/s
zero sensor
move linear to pose in feed (0.02, 0, -0.03) m speed 0.1 m/s
"#,
        stl.display()
    );
    let (src, plan, diags) = compile(&text);
    let plan = plan.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)));
    assert!(diags.iter().all(|d| !d.is_error()), "{}", render_all(&diags, &src));
    let lead_in = plan
        .steps
        .iter()
        .position(|s| matches!(s.kind, StepKind::MoveLinear { turn_axis: Some(_), .. }))
        .expect("the lead-in turns more than 90° and says which way");
    let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
    let step = &summary.steps[lead_in];
    assert!(
        matches!(step.outcome, tactus::runtime::StepOutcome::Done),
        "the lead-in: {:?}",
        step.outcome
    );
}

/// E122: a direct edge path feeds along x of its turned frame, so an `rpy` that turns x off
/// the edge sideways sends the feed off the part (a tester's `rpy (0, 0, 90) deg` checked
/// clean and fell off the edge's side). A working angle about the edge, or a travel angle
/// whose departure the force loop presses away, is not refused.
#[test]
fn an_rpy_that_turns_the_feed_off_the_edge_is_refused() {
    let feed = |rpy: &str| format!("follow edge housing.edge(3) rpy ({rpy}) deg {{\n    {FEED}\n}}");
    assert_eq!(errors(&feed("0, 0, 90")), [(Code::E122, "(0, 0, 90) deg".to_string())]);
    assert_eq!(errors(&feed("0, 0, 10")), [(Code::E122, "(0, 0, 10) deg".to_string())]);
    plan_of(&feed("10, 0, 0"));
    plan_of(&feed("0, 5, 0"));
}

/// Tester round 10: a direct edge path's lead-in too fast for a wrist was told "lower the
/// speed to 90 mm/s (it asks for 0.1 m/s)" and "give `rpy (0, 0, 90) deg`": the lead-in's
/// speed is built in, and that `rpy` is E122. The help now names what the script can do.
#[test]
fn a_direct_paths_lead_in_gets_help_the_script_can_follow() {
    let stl = root().join("tests/fixtures/step_plate.stl");
    let text = format!(
        r#"task "step plate"
robot rpy6 from "robots/rpy6.urdf"
tool sander {{ mass 0.6 kg; tcp (0, 0, 0.08) m; shape cylinder radius 0.02 m length 0.01 m }}
frame fixture at (0.55, 0, 0.05) m
workpiece plate mesh "{}" units mm at fixture {{ friction 0.3 }}
ready = joints (0, 30, 95, 0, 50, 0) deg
move to ready speed 30 deg/s
follow edge plate.edge(near (0, 0, 35) mm) {{
    force z 12 N
    speed 20 mm/s
    trim 20 mm
}}
"#,
        stl.display()
    );
    let (src, _, diags) = compile(&text);
    let d = diags
        .iter()
        .find(|d| d.code == Code::E049)
        .unwrap_or_else(|| panic!("{}", render_all(&diags, &src)));
    let help = d.help.clone().unwrap_or_default();
    assert!(help.starts_with("this is the direct path's lead-in"), "{help}");
    assert!(help.contains("start the arm nearer the stand-off"), "{help}");
    assert!(
        help.contains(
            "needs the pass written out in a frame of your own (`frame F at PART.edge(…) rpy (…) deg`, E122)"
        ),
        "{help}"
    );
    assert!(
        !help.contains("lower the speed") && !help.contains("`rpy (0, 0, 90) deg` (a pose)"),
        "{help}"
    );
}
