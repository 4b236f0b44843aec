//! The checker's contract with the parser, and what the typed results made visible.

use crate::diag::{Code, Diagnostic, SourceFile};
use crate::plan::{compile, MemoryLoader, Plan};
use std::path::Path;

fn loader() -> MemoryLoader {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf");
    MemoryLoader::new().with("robots/rpy6.urdf", std::fs::read_to_string(urdf).unwrap())
}

fn grind_plate() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/grind_plate.tact");
    std::fs::read_to_string(path).unwrap()
}

fn compiled(text: &str) -> (Option<Plan>, Vec<Diagnostic>) {
    compile(&SourceFile::new("t.tact", text), &loader())
}

fn codes(diags: &[Diagnostic]) -> Vec<Code> {
    diags.iter().map(|d| d.code).collect()
}

const ARM: &str = "robot rpy6 from \"robots/rpy6.urdf\"\n\
    tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }\n";

#[test]
fn the_bundled_program_checks_cleanly() {
    let (plan, diags) = compiled(&grind_plate());
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

#[test]
fn a_number_the_parser_rejected_is_reported_once() {
    let text = grind_plate().replace("speed 0.05 m/s\n    policy", "speed nan m/s\n    policy");
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E008]);
}

#[test]
fn check_alone_reports_an_unusable_number_itself() {
    // Without the parser's diagnostics the checker cannot skip the NaN silently.
    let text = grind_plate().replace("speed 0.05 m/s\n    policy", "speed nan m/s\n    policy");
    let source = SourceFile::new("t.tact", text);
    let (program, _) = crate::syntax::parse(&source);
    let (plan, diags) = super::check(&source, &program, &loader());
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E008]);
    assert_eq!(source.slice(diags[0].span), "nan m/s");
}

#[test]
fn a_joint_pose_may_come_before_the_robot() {
    let text = format!("home = joints (0, 40, 85, 0, -35, 0) deg\n{ARM}move to home\n");
    let (plan, diags) = compiled(&text);
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

#[test]
fn a_joint_pose_without_any_robot_is_reported_at_the_first_motion() {
    let text = "tool t { mass 1 kg; shape sphere radius 0.01 m }\n\
        home = joints (0, 0, 0, 0, 0, 0) deg\nwait 1 s\nmove to home\n";
    let (_, diags) = compiled(text);
    assert_eq!(codes(&diags), [Code::E024]);
    assert_eq!(diags[0].message, "motion command before any `robot` is declared");
}

#[test]
fn a_robot_clause_given_twice_is_reported() {
    let text = "robot rpy6 from \"robots/rpy6.urdf\" { tip \"tool0\"\n tip \"tool0\" }\n";
    let (_, diags) = compiled(text);
    assert!(diags
        .iter()
        .any(|d| d.code == Code::E035 && d.message == "`tip` is given twice"));
}

#[test]
fn a_raster_too_fine_to_count_is_refused_not_a_panic() {
    let text = grind_plate().replace("pitch 30 mm", "pitch 1e-300 m");
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E033]);
    assert_eq!(diags[0].message, "the path expands to more than 100000 waypoints");
}

#[test]
fn equally_close_names_suggest_the_same_one_every_time() {
    let text = format!("{ARM}frame b at (0.5, 0, 0.2) m\nframe a at (0.5, 0, 0.2) m\ncontact in c {{ }}\n");
    for _ in 0..20 {
        let (_, diags) = compiled(&text);
        let unknown = diags.iter().find(|d| d.code == Code::E022).unwrap();
        assert_eq!(unknown.help.as_deref(), Some("did you mean `a`?"));
    }
}

const BOARD: &str = "frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n";
const HOME_DEG: [f64; 6] = [0.0, 40.0, 85.0, 0.0, -35.0, 0.0];

fn home() -> Vec<f64> {
    HOME_DEG.iter().map(|d| d.to_radians()).collect()
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
}

#[test]
fn a_linear_first_motion_without_a_start_is_refused_at_its_keyword() {
    for first in [
        "move linear to pose in board (0, 0, -0.05) m",
        "contact in board { approach +z; until force z >= 5 N within 5 s }",
        "wipe in board { force z 10 N; path line to (0, 0.1, 0) m; speed 0.1 m/s }",
        "retreat 20 mm along -z in board",
    ] {
        let text = format!("{ARM}{BOARD}wait 1 s\n{first}\nmove to joints (0, 40, 85, 0, -35, 0) deg\n");
        let source = SourceFile::new("t.tact", text.as_str());
        let (plan, diags) = compile(&source, &loader());
        assert!(plan.is_none(), "{first}");
        assert_eq!(codes(&diags), [Code::E044], "{first}: {diags:?}");
        assert_eq!(source.slice(diags[0].span), first.split(' ').next().unwrap());
        assert!(diags[0].help.as_deref().unwrap().contains("`start joints (…) deg`"));
    }
}

#[test]
fn a_declared_start_is_where_the_plan_starts_and_where_the_tool_is() {
    let text = format!(
        "{ARM}{BOARD}start joints (0, 40, 85, 0, -35, 0) deg\n\
         move linear to pose in board (0, -0.3, -0.05) m\nmove to joints (0, 30, 90, 0, -30, 0) deg\n"
    );
    let (plan, diags) = compiled(&text);
    assert!(diags.is_empty(), "{diags:?}");
    let plan = plan.unwrap();
    assert!(close(&plan.start, &home()), "{:?}", plan.start);
    assert!(close(&crate::runtime::initial_q(&plan, &plan.robot.model), &home()));
}

#[test]
fn without_a_start_the_plan_starts_at_the_first_joint_move() {
    let (plan, _) = compiled(&grind_plate());
    let ready: Vec<f64> = [0.0f64, 35.0, 95.0, 0.0, 50.0, 0.0]
        .iter()
        .map(|d| d.to_radians())
        .collect();
    assert!(close(&plan.unwrap().start, &ready));
}

#[test]
fn start_names_a_joint_pose_declared_anywhere_but_not_a_cartesian_one() {
    let named = format!("{ARM}{BOARD}start ready\nready = joints (0, 40, 85, 0, -35, 0) deg\nwait 1 s\n");
    let (plan, diags) = compiled(&named);
    assert!(diags.is_empty(), "{diags:?}");
    assert!(close(&plan.unwrap().start, &home()));

    let cartesian = format!("{ARM}{BOARD}above = pose in board (0, 0, -0.05) m\nstart above\n");
    let (_, diags) = compiled(&cartesian);
    assert_eq!(codes(&diags), [Code::E026]);
    assert_eq!(diags[0].message, "the start needs joint positions");

    let twice = format!("{ARM}start joints (0, 40, 85, 0, -35, 0) deg\nstart joints (0, 0, 90, 0, 0, 0) deg\n");
    let (_, diags) = compiled(&twice);
    assert_eq!(codes(&diags), [Code::E023]);
}

/// The same limit written out, without a `repeat` (tester round 10: 104,000 `wait 0 s`
/// checked clean): refused once, at the command past it.
#[test]
fn a_plan_too_long_written_out_is_refused_where_it_passes_the_limit() {
    let many = |n: usize| format!("{ARM}{}", "wait 1 ms\n".repeat(n));
    let (plan, diags) = compiled(&many(100_002));
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E037]);
    assert_eq!(diags[0].label, "the plan holds 100001 steps here; at most 100000");
    let (plan, diags) = compiled(&many(100_000));
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

#[test]
fn a_repeat_that_would_make_the_plan_too_long_is_refused_at_its_count() {
    let flat = format!("{ARM}repeat 60000 {{\n    wait 1 ms\n    wait 1 ms\n}}\n");
    let (plan, diags) = compiled(&flat);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E037]);
    assert_eq!(diags[0].message, "`repeat 60000` makes the plan too long");
    assert_eq!(diags[0].label, "the plan would hold 120000 steps; at most 100000");
    // Nested, the passes multiply: refused at the outer count, before it unrolls.
    let nested = format!("{ARM}repeat 1000 {{\n    repeat 1000 {{\n        wait 1 ms\n    }}\n}}\n");
    let source = SourceFile::new("t.tact", nested.as_str());
    let (_, diags) = compile(&source, &loader());
    assert_eq!(codes(&diags), [Code::E037]);
    assert_eq!(source.slice(diags[0].span), "1000");
    assert_eq!(diags[0].span.start, nested.find("repeat 1000").unwrap() + 7);
    // A count too large to parse is the parser's error alone.
    let huge = format!("{ARM}repeat 99999999999999999999999 {{\n    wait 1 ms\n}}\n");
    let (_, diags) = compiled(&huge);
    assert_eq!(codes(&diags), [Code::E008]);
}

#[test]
fn a_later_pass_that_leaves_the_reach_is_reported_once_naming_its_pass() {
    // Each pass ends 20 mm further along y: some pass walks out of the arm's reach.
    let text = format!(
        "{ARM}{BOARD}move to joints (0, 40, 85, 0, -35, 0) deg\nmove linear to pose in board (0, -0.3, -0.05) m\n\
         repeat 200 {{\n    wipe in board {{ force z 10 N; path raster size (0.1, 0.02) m pitch 0.02 m; speed 0.1 m/s }}\n}}\n"
    );
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E039], "{diags:?}");
    let pass = &diags[0].secondary[0].text;
    assert!(pass.starts_with("on pass ") && pass.ends_with(" of 200"), "{pass}");
    let k: u64 = pass["on pass ".len()..pass.len() - " of 200".len()].parse().unwrap();
    assert!(k > 1 && k < 200, "{k}");
}

#[test]
fn a_repeated_line_to_a_fixed_point_has_no_length_on_its_second_pass() {
    let text = format!(
        "{ARM}{BOARD}move to joints (0, 40, 85, 0, -35, 0) deg\nmove linear to pose in board (0, -0.3, -0.05) m\n\
         repeat 3 {{\n    wipe in board {{ force z 10 N; path line to (0, -0.2, 0) m; speed 0.1 m/s }}\n}}\n"
    );
    let (_, diags) = compiled(&text);
    assert_eq!(codes(&diags), [Code::E033]);
    assert_eq!(diags[0].message, "the path has zero length");
    assert_eq!(diags[0].secondary[0].text, "on pass 2 of 3");
}

/// A board in front of rpy6, the tool 5 cm off it, and contact made at `(0, -0.3, 0)`.
const ABOVE_BOARD: &str = "start joints (0, 40, 85, 0, -35, 0) deg\n\
    frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
    above = pose in board (0, -0.3, -0.05) m\n\
    move linear to above speed 0.25 m/s\n";

#[test]
fn an_unreachable_edge_point_is_named_with_its_distance() {
    let edge = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n\
        follow edge in board {\n    edge through (0, -0.3, 0) m, (0, 1.5, 0) m, (0, -0.1, 0) m\n    \
        force z 15 N\n    speed 20 mm/s\n}\n";
    let text = format!("{ARM}{ABOVE_BOARD}{edge}");
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E039], "{diags:?}");
    let d = &diags[0];
    assert!(d.message.contains("the edge point 2"), "{}", d.message);
    assert_eq!(&text[d.span.start..d.span.end], "(0, 1.5, 0) m");
    assert!(
        d.label.contains("m in `board`") && d.label.contains(" mm and "),
        "{}",
        d.label
    );
    assert!(d.help.as_deref().is_some_and(|h| h.contains("tactus robot ik")));
}

#[test]
fn a_reachable_edge_checks_clean() {
    let edge = "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n\
        follow edge in board {\n    edge through (0, -0.3, 0) m, (0, -0.2, 0) m, (0, -0.1, 0) m\n    \
        force z 15 N\n    speed 20 mm/s\n}\nretreat 0.05 m\n";
    let (plan, diags) = compiled(&format!("{ARM}{ABOVE_BOARD}{edge}"));
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

#[test]
fn a_target_beyond_reach_names_how_far_the_ik_stays() {
    let (plan, diags) = compiled(&format!(
        "{ARM}{ABOVE_BOARD}move linear to pose in board (0, 0, -3.0) m\n"
    ));
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E039], "{diags:?}");
    assert!(diags[0].message.contains("the target"), "{}", diags[0].message);
}

#[test]
fn a_path_may_keep_the_start_on_a_force_axis() {
    // The tool is 5 cm off the board: a path at z = -0.05 does not move along z.
    let wipe = |z: &str| {
        format!("{ARM}{ABOVE_BOARD}wipe in board {{ force z 10 N; path line to (0, -0.2, {z}) m; speed 0.1 m/s }}\n")
    };
    for z in ["-0.05", "0"] {
        let (plan, diags) = compiled(&wipe(z));
        assert!(diags.is_empty(), "z = {z}: {diags:?}");
        assert!(plan.is_some());
    }
    let (_, diags) = compiled(&wipe("0.02"));
    assert_eq!(codes(&diags), [Code::E030]);
    assert!(diags[0].label.contains("starts at z = -0.05 m"), "{}", diags[0].label);
}

#[test]
fn a_signed_deviation_axis_turns_the_deviation_over() {
    let wp = |dev: &str| {
        let text = format!(
            "{ARM}frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
             workpiece w box (0.9, 1.2, 0.02) m at board {{ deviation {dev} }}\n"
        );
        let (plan, diags) = compiled(&text);
        assert!(diags.is_empty(), "{dev}: {diags:?}");
        plan.map(|p| p.workpieces[0].deviation)
    };
    assert_eq!(
        wp("offset 1.5 mm along -z, tilt 1 deg about -x"),
        wp("offset -1.5 mm along z, tilt -1 deg about x")
    );
    let d = wp("offset 1.5 mm along -z").map(|d| d.offset[2]);
    assert!(d.is_some_and(|z| (z + 0.0015).abs() < 1e-12), "{d:?}");
}

#[test]
fn uses_of_a_declaration_that_did_not_parse_are_not_reported() {
    let text = format!(
        "{ARM}start joints (0, 40, 85, 0, -35, 0) deg\n\
         frame board at (0.80, 0, 0.45 m) m rpy (0, 90, 0) deg\n\
         above = pose in board (0, -0.3, -0.05) m\n\
         home = joints (0, 40, 85 deg, 0, -35, 0) deg\n\
         frame tool_frame at (0, 0, 0.1) m in board\n\
         move to home\nmove linear to above\n\
         contact in board {{ approach +z; until force z >= 8 N }}\n"
    );
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E001, Code::E001], "{diags:?}");
    for d in &diags {
        assert!(d.help.as_deref().is_some_and(|h| h.contains("after the `)`")), "{d:?}");
    }
}

/// Issue 17: a path the arm cannot follow used to leave the cursor where the path started,
/// so the next path back to that start was "zero length"; nor is the unreachable end
/// reported again as the start of the next path.
#[test]
fn a_refused_path_is_reported_once_not_again_by_the_next_command() {
    let wipe = |y: &str| format!("wipe in board {{ force z 10 N; path line to (0, {y}, 0) m; speed 0.1 m/s }}\n");
    let text = format!(
        "{ARM}{ABOVE_BOARD}contact in board {{ approach +z speed 0.02 m/s; until force z >= 5 N within 4 s }}\n{}{}",
        wipe("1.4"),
        wipe("-0.3")
    );
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E039], "{diags:?}");
}

/// Issue 17: a `path` clause the parser could not read is one error, not also "needs a
/// `path` clause".
#[test]
fn a_malformed_path_is_not_also_missing() {
    let text = format!("{ARM}{ABOVE_BOARD}wipe in board {{ force z 10 N; path line (0, 0.3, 0) m; speed 0.1 m/s }}\n");
    let (_, diags) = compiled(&text);
    assert_eq!(codes(&diags), [Code::E003], "{diags:?}");
    let text = format!("{ARM}{ABOVE_BOARD}wipe in board {{ force z 10 N; speed 0.1 m/s }}\n");
    let (_, diags) = compiled(&text);
    assert_eq!(codes(&diags), [Code::E036], "{diags:?}");
}

/// Issue 17: `tcp (0, 0, 0.045) mm` is a 45 µm tool: a warning, the script still compiles.
#[test]
fn a_tool_in_millimetres_where_metres_were_meant_is_warned_about() {
    for (tool, slips) in [
        ("tcp (0, 0, 0.045) mm; shape box (0.12, 0.05, 0.03) m", 1),
        ("tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) mm", 1),
        ("tcp (0, 0, 45) mm; shape box (120, 50, 30) mm", 0),
        ("shape sphere radius 0.003 m", 0),
    ] {
        let text = format!(
            "robot rpy6 from \"robots/rpy6.urdf\"\ntool t {{ mass 0.15 kg; {tool} }}\nmove to joints (0, 40, 85, 0, -35, 0) deg\n"
        );
        let (plan, diags) = compiled(&text);
        assert!(plan.is_some(), "{tool}: {diags:?}");
        assert_eq!(
            diags.iter().filter(|d| d.code == Code::E052).count(),
            slips,
            "{tool}: {diags:?}"
        );
        assert!(diags.iter().all(|d| !d.is_error()), "{tool}: {diags:?}");
    }
}

/// Issue 19: `limit force 40 N, force 50 N` and `expect max duration < -1 s` are refused.
#[test]
fn contradictory_limits_and_impossible_expectations_are_refused() {
    let wipe = |limit: &str| {
        format!(
            "{ARM}{ABOVE_BOARD}wipe in board {{ force z 10 N; path line to (0, -0.2, 0) m; speed 0.1 m/s; {limit} }}\n"
        )
    };
    let (_, diags) = compiled(&wipe("limit force 40 N, force 50 N"));
    assert_eq!(codes(&diags), [Code::E051], "{diags:?}");
    let (_, diags) = compiled(&wipe("limit force 40 N, tilt 5 deg"));
    assert!(diags.is_empty(), "{diags:?}");
    for (expect, refused) in [
        ("max duration < -1 s", true),
        ("rms force_error < 0 N", true),
        ("max tilt <= -1 deg", true),
        ("max tilt <= 0 deg", false),
        ("min force > -1 N", false),
        ("max duration < 30 s", false),
    ] {
        let (_, diags) = compiled(&format!("{}expect {expect}\n", wipe("")));
        assert_eq!(!diags.is_empty(), refused, "{expect}: {diags:?}");
        assert!(diags.iter().all(|d| d.code == Code::E051), "{expect}: {diags:?}");
    }
}

/// Issue 19: a zigzag in a `repeat` is walked once: the same motion from the same joints
/// is not walked again (it took a minute to check).
#[test]
fn a_repeated_motion_is_walked_once() {
    let text = format!(
        "{ARM}{ABOVE_BOARD}contact in board {{ approach +z speed 0.02 m/s; until force z >= 5 N within 4 s }}\n\
         repeat 200 {{\n\
         wipe in board {{ force z 10 N; path zigzag to (0, 0.3, 0) m width 0.2 m pitch 1 mm; speed 0.1 m/s }}\n\
         wipe in board {{ force z 10 N; path zigzag to (0, -0.3, 0) m width 0.2 m pitch 1 mm; speed 0.1 m/s }}\n}}\n"
    );
    let src = SourceFile::new("t.tact", text.as_str());
    let (program, _) = crate::syntax::parse(&src);
    let loader = loader();
    let mut c = super::Checker::new(&src, &loader, Vec::new());
    c.declarations(&program.items);
    c.place_at_start();
    let steps = c.commands(&program.items, true);
    assert_eq!(steps.len(), 2 + 400, "{:?}", c.diags.as_slice());
    // Two zigzags of 600 strokes, about 15 samples a stroke: far fewer than 200 passes' worth.
    assert!(c.memo.samples < 100_000, "{} samples", c.memo.samples);
}

/// Issue 17: `move to pose NAME` (and `move to` a Cartesian pose) is a joint move to the
/// IK's solution, which puts the tool at the pose.
#[test]
fn a_joint_move_to_a_pose_ends_at_the_pose() {
    let (plan, diags) = compiled(&format!(
        "{ARM}{ABOVE_BOARD}move to pose in board (0, 0.2, -0.08) m rpy (0, 0, 30) deg\n"
    ));
    assert!(diags.is_empty(), "{diags:?}");
    let plan = plan.unwrap();
    let crate::plan::StepKind::MoveJoint {
        target,
        pose: Some(pose),
        ..
    } = &plan.steps[1].kind
    else {
        panic!("{:?}", plan.steps[1].kind)
    };
    let model = crate::robot::RobotModel::from_urdf_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf"),
        None,
    )
    .unwrap();
    let at = model.tip_pose(target) * crate::plan::from_pose(&plan.tool.tcp);
    let want = crate::plan::from_pose(pose);
    assert!(
        (at.translation.vector - want.translation.vector).norm() < 1e-4,
        "{at} vs {want}"
    );
}

/// Issue 17: a target the arm reaches on another elbow branch, but whose straight way from
/// where the arm is runs the elbow into its range, is not "out of reach": the checker
/// names the joint, its angle and its limit (E048).
#[test]
fn a_straight_way_into_a_joint_range_names_the_joint() {
    let (plan, diags) = compiled(&format!(
        "{ARM}{ABOVE_BOARD}move linear to pose in board (0, 0, -0.9) m\n"
    ));
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E048], "{diags:?}");
    assert!(diags[0].message.contains("`joint3`"), "{}", diags[0].message);
    assert!(diags[0].label.contains("its limit 150.0°"), "{}", diags[0].label);
}

/// Issue 19.3: the reach checks cost work linear in the script: 3× the distinct motions
/// take about 3× the IK samples (≤ 3.5×; a walk that went back over the motions before
/// it would be ×9). Each wipe ends elsewhere, so none is a memo hit.
#[test]
fn reach_samples_grow_linearly_with_the_motions() {
    let samples = |n: usize| {
        let wipes: String = (0..n)
            .map(|i| {
                let y = if i % 2 == 0 { 1.0 } else { -1.0 } * (0.3 - i as f64 * 0.002);
                format!("wipe in board {{ force z 10 N; path line to (0, {y:.3}, 0) m; speed 0.1 m/s }}\n")
            })
            .collect();
        let text = format!(
            "{ARM}{ABOVE_BOARD}contact in board {{ approach +z speed 0.02 m/s; until force z >= 5 N within 4 s }}\n{wipes}"
        );
        let src = SourceFile::new("t.tact", text.as_str());
        let (program, _) = crate::syntax::parse(&src);
        let loader = loader();
        let mut c = super::Checker::new(&src, &loader, Vec::new());
        c.declarations(&program.items);
        c.place_at_start();
        let steps = c.commands(&program.items, true);
        assert_eq!(steps.len(), 2 + n, "{:?}", c.diags.as_slice());
        c.memo.samples
    };
    let (small, large) = (samples(20), samples(60));
    let ratio = large as f64 / small as f64;
    eprintln!("20 wipes: {small} IK samples; 60 wipes: {large}; ×{ratio:.2}");
    assert!(
        small > 20 && ratio <= 3.5,
        "3× the motions took {ratio:.2}× the samples"
    );
}

/// A `move` whose speed has the wrong unit still has a known target: the commands after it
/// are checked from there. (From where the arm was before it, the sanding job below got a
/// second, false E048 on its raster.)
#[test]
fn a_move_with_a_wrong_speed_still_moves_the_cursor() {
    let text = r#"task "sand a table top"
robot rpy6 from "robots/rpy6.urdf"
tool sander {
    mass 0.8 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.04 m length 0.02 m
}
frame table at (0.55, 0.15, 0.20) m rpy (180, 0, 0) deg
workpiece top box (0.4, 0.3, 0.03) m at table { friction 0.5 }
friction 0.5
home = joints (0, 40, 85, 0, -35, 0) deg
above = pose in table (-0.08, -0.05, -0.04) m rpy (0, 0, 180) deg
move to home speed 30 deg/s
move to above speed 0.2 m/s
zero sensor
contact in table {
    approach +z speed 0.01 m/s
    until force z >= 5 N within 8 s
}
wipe in table {
    force z 15 N
    moment x 0 Nm, y 0 Nm
    path raster size (0.16, 0.10) m pitch 0.03 m
    speed 0.1 m/s
    limit force 40 N, tilt 5 deg
    orientation rpy (0, 0, 180) deg
    ramp 0.3 s
    settle 0.3 s
}
retreat 0.05 m speed 0.1 m/s
move to home speed 30 deg/s
expect rms force_error < 2 N
"#;
    let (plan, diags) = compiled(text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E020], "{diags:?}");
    let fixed = compiled(&text.replace("speed 0.2 m/s", "speed 30 deg/s"));
    assert!(fixed.1.is_empty(), "{:?}", fixed.1);
}

/// A joint move whose arc sweeps the tool through a workpiece is refused (E076): the
/// plate's box stands on its frame up to 0.30 m, where the script's author thought its top
/// was at 0.25 m; in the run the move stalled on it 49 mm short of its target. With the
/// frame turned so the box hangs below its top face the script checks clean.
#[test]
fn a_free_motion_through_a_part_is_refused() {
    let text = r#"task "deburr a plate edge at 45 deg"
robot rpy6 from "robots/rpy6.urdf"
tool burr {
    mass 0.5 kg
    tcp (0, 0, 0.12) m
    shape cylinder radius 0.004 m length 0.03 m
}
// A plate on the table; its near top edge runs along y at x = 0.45, z = 0.25.
frame plate at (0.55, 0, 0.20) m
workpiece part box (0.2, 0.4, 0.1) m at plate { friction 0.3 }
// The edge frame: origin on the edge, z into the part at 45 deg (down and forward).
frame edge at (0.45, -0.15, 0.25) m rpy (0, 135, 0) deg
home = joints (0, 40, 85, 0, -35, 0) deg
move to home speed 30 deg/s
move to pose in edge (0, 0, -0.02) m speed 30 deg/s
zero sensor
contact in edge {
    approach +z speed 5 mm/s
    until force z >= 4 N within 10 s
}
follow edge in edge {
    edge from (0, 0, 0) m to (0, 0.3, 0) m
    force z 10 N
    speed 20 mm/s
    limit force 30 N
}
retreat 30 mm speed 0.05 m/s
move to home speed 30 deg/s
expect rms force_error < 2 N
"#;
    let (plan, diags) = compiled(text);
    assert!(plan.is_none());
    // The pass along the "edge" runs inside the box too (E124, a warning).
    assert_eq!(codes(&diags), [Code::E076, Code::E124, Code::E076], "{diags:?}");
    let fixed = text.replace(
        "frame plate at (0.55, 0, 0.20) m",
        "frame plate at (0.55, 0, 0.25) m rpy (180, 0, 0) deg",
    );
    let (plan, diags) = compiled(&fixed);
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

/// A retreat that backs into a part (here `along +z`, into the board) is refused like a
/// move through one (E076), with advice on the direction; the bundled programs' retreats,
/// which start pressed on a surface, are not.
#[test]
fn a_retreat_into_a_part_is_refused() {
    let text = format!(
        "{ARM}frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
         workpiece whiteboard box (0.9, 1.2, 0.02) m at board\n\
         home = joints (0, 40, 85, 0, -35, 0) deg\n\
         start = pose in board (0, -0.30, -0.05) m\n\
         move to home speed 30 deg/s\n\
         move linear to start speed 0.25 m/s\n\
         retreat 80 mm along +z in board speed 0.05 m/s\n"
    );
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E076], "{diags:?}");
    assert!(
        diags[0].help.as_deref().unwrap().contains("direction away"),
        "{diags:?}"
    );
    let away = compiled(&text.replace("along +z", "along -z"));
    assert!(away.1.is_empty(), "{:?}", away.1);
}

/// Tester round 4: one mistake, one error. A refused `contact` does not make the `retreat`
/// after it complain that it has no direction (E036).
#[test]
fn a_refused_contact_is_not_reported_again_by_the_retreat_after_it() {
    let text = format!(
        "{ARM}{ABOVE_BOARD}contact in board {{ approach +z speed 0.02 m/s; until force z >= 5 N within 4 s; limit force 0 N }}\nretreat 30 mm speed 0.05 m/s\n"
    );
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert!(!codes(&diags).contains(&Code::E036), "{diags:?}");
    assert_eq!(codes(&diags).len(), 1, "{diags:?}");
}

/// E030 speaks the unit the path was written in (tester round 5: a path point written in mm
/// was reported as `0.0115 m`).
#[test]
fn a_path_along_a_force_axis_is_reported_in_its_own_unit() {
    let (_, diags) = compiled(&format!(
        "{ARM}{ABOVE_BOARD}wipe in board {{ force z 10 N, x 5 N; path line to (11.499999, -200, -50) mm; speed 0.1 m/s }}\n"
    ));
    assert_eq!(codes(&diags), [Code::E030], "{diags:?}");
    assert!(
        diags[0].label.contains("x component 11.499999 mm"),
        "{}",
        diags[0].label
    );
}

/// Where the script starts the arm is checked as a joint move's end and a free motion's
/// sample are (tester round 12: both stopped at t = 0 after a clean check): a singular
/// start is E053, a start with the tool inside a part E076; a start clear of both is clean.
#[test]
fn the_start_is_checked_for_singularity_and_clearance() {
    let board = "workpiece whiteboard box (0.9, 1.2, 0.02) m at board { friction 0.35 }\n";
    let script = |start: &str| format!("{ARM}{BOARD}{board}start joints ({start}) deg\nwait 1 s\n");
    let (plan, diags) = compiled(&script("0, 0, 0, 0, 0, 0"));
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E053], "{diags:?}");
    assert!(
        diags[0].message.starts_with("the arm starts at a singularity"),
        "{diags:?}"
    );
    let (plan, diags) = compiled(&script("0, 40, 42.5, 0, -35, 0"));
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E076], "{diags:?}");
    assert!(
        diags[0]
            .message
            .contains("the tool starts inside workpiece `whiteboard`"),
        "{diags:?}"
    );
    let (plan, diags) = compiled(&script("0, 40, 85, 0, -35, 0"));
    assert!(plan.is_some() && diags.is_empty(), "{diags:?}");
}

/// An expectation above every step's limit can never hold in a completed run (E051):
/// tester round 12 wrote `max force > 200 N, max tilt > 90 deg` under 60 N and 5° limits.
#[test]
fn an_expectation_over_every_limit_is_refused() {
    for (expect, refused) in [
        ("max force > 200 N", true),
        ("max tilt >= 90 deg", true),
        ("max force > 5 N", false),
        ("max tilt > 0.1 deg", false),
    ] {
        let (plan, diags) = compiled(&format!("{}\nexpect {expect}\n", grind_plate()));
        assert_eq!(plan.is_none(), refused, "{expect}: {diags:?}");
        assert_eq!(
            diags.iter().any(|d| d.code == Code::E051),
            refused,
            "{expect}: {diags:?}"
        );
    }
}
