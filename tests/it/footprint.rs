//! Whether the tool's face rests on a part along a `wipe in` a frame of one's own (E119), on
//! the parts as declared and where their deviation puts them, and whether a guarded
//! approach meets a part at all (E123). Tester round 11: a wipe 75 mm past a plate's edge,
//! one on a sheet declared 60 mm off sideways and an approach onto a sheet declared 200 mm
//! off had all checked clean, then stopped on contact loss or an approach that went its
//! bound.

use crate::common;
use tactus::diag::{render_all, Code, Diagnostic, SourceFile};
use tactus::plan::{FsLoader, Plan};
use tactus::runtime::{RunOptions, StopReason};

/// A 50 mm pad pressed on a 300 × 250 mm plate whose frame `top` has z down into it, then
/// wiped along `path`. `extra`: more in the plate's block (a deviation) and more lines
/// after the plate (another part).
fn plate_script(deviation: &str, extra: &str, approach: &str, path: &str) -> String {
    format!(
        r#"task "wipe a plate"
robot rpy6 from "robots/rpy6.urdf"
tool pad {{ mass 0.5 kg; tcp (0, 0, 0.07) m; shape cylinder radius 0.025 m length 0.015 m }}
frame table at (0.60, 0, 0.12) m
frame top at (0, 0, 0) m rpy (180, 0, 0) deg in table
workpiece sheet plate (0.30, 0.25) m thickness 0.01 m at top {{ friction 0.3 {deviation} }}
{extra}
friction 0.3
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in top (0, 0, -0.04) m speed 30 deg/s
zero sensor
contact in top {{ approach +z speed 0.01 m/s; until {approach} within 6 s }}
wipe in top {{ force z 10 N; path {path}; speed 30 mm/s; limit force 40 N }}
"#
    )
}

fn compile(text: String) -> (Option<Plan>, Vec<Diagnostic>, String) {
    let src = SourceFile::new("programs/footprint_test.tact", text);
    let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(common::root().join("programs")));
    let shown = render_all(&diags, &src);
    (plan, diags, shown)
}

fn messages(diags: &[Diagnostic], code: Code) -> Vec<String> {
    diags
        .iter()
        .filter(|d| d.code == code)
        .map(|d| d.message.clone())
        .collect()
}

/// On the plate as declared: a path past its edge is warned about where the pad's face
/// leaves it (the plate ends at y = −125 mm, the pad's radius is 25 mm), and the run does
/// stop on contact loss there; the same path kept on the plate is not warned about.
#[test]
fn a_wipe_off_a_declared_plate_is_warned_about_and_stops_as_warned() {
    let (plan, diags, shown) = compile(plate_script("", "", "force z >= 6 N", "line to (0, -0.2, 0) m"));
    let warned = messages(&diags, Code::E119);
    assert_eq!(warned.len(), 1, "{shown}");
    assert!(warned[0].contains("runs off `sheet` at (0.0, -1"), "{shown}");
    let summary = tactus::runtime::run(&plan.expect("a warning only"), RunOptions::default()).unwrap();
    let stop = summary.stop.expect("the pad runs off the plate");
    assert!(
        matches!(stop.reason, StopReason::ContactLost),
        "stopped on {}",
        stop.reason
    );
    let (plan, diags, shown) = compile(plate_script("", "", "force z >= 6 N", "line to (0, -0.09, 0) m"));
    assert!(plan.is_some() && diags.is_empty(), "{shown}");
}

/// A block standing on the plate across the path: the flat face under the pad is not one
/// face any more (the quick test must not accept it), and the walk finds the wall.
#[test]
fn a_block_on_the_plate_across_the_path_is_a_wall() {
    let block = "frame on_top at (0, -0.07, -0.02) m in top\nworkpiece block box (0.2, 0.02, 0.02) m at on_top { friction 0.3 }";
    let (_, diags, shown) = compile(plate_script("", block, "force z >= 6 N", "line to (0, -0.09, 0) m"));
    let warned = messages(&diags, Code::E119);
    assert_eq!(warned.len(), 1, "{shown}");
    assert!(warned[0].contains("runs into a wall"), "{shown}");
}

/// Where the plate's declared deviation puts it 60 mm along y, a path that stays on the
/// declared plate leaves the real one: warned about, naming the deviation; 20 mm is not.
#[test]
fn a_wipe_off_the_real_plate_is_warned_about_where_the_deviation_puts_it() {
    let script = |offset: &str| {
        plate_script(
            &format!("; deviation offset {offset} mm along y"),
            "",
            "force z >= 6 N",
            "line to (0, -0.11, 0) m",
        )
    };
    let (plan, diags, shown) = compile(script("60"));
    let warned = messages(&diags, Code::E119);
    assert_eq!(warned.len(), 1, "{shown}");
    assert!(
        warned[0].contains("where `sheet`'s declared deviation puts it, the path runs off `sheet`"),
        "{shown}"
    );
    let summary = tactus::runtime::run(&plan.expect("a warning only"), RunOptions::default()).unwrap();
    let stop = summary.stop.expect("the pad runs off the real plate");
    assert!(
        matches!(stop.reason, StopReason::ContactLost),
        "stopped on {}",
        stop.reason
    );
    let (_, diags, shown) = compile(script("-20"));
    assert!(diags.is_empty(), "{shown}");
}

/// A guarded approach with no part in its way is refused (E123): the sheet declared 200 mm
/// off sideways. One that a distance or a time can end is not (it ends there, whatever it
/// meets), nor one over the real sheet.
#[test]
fn an_approach_that_meets_no_part_is_refused() {
    let off = "; deviation offset 200 mm along y";
    let (plan, diags, shown) = compile(plate_script(off, "", "force z >= 6 N", "line to (0, -0.01, 0) m"));
    assert!(plan.is_none(), "{shown}");
    let refused = messages(&diags, Code::E123);
    assert_eq!(refused.len(), 1, "{shown}");
    assert!(refused[0].contains("the approach meets no part"), "{shown}");
    let (_, diags, shown) = compile(plate_script(
        off,
        "",
        "force z >= 6 N or distance >= 30 mm",
        "line to (0, -0.01, 0) m",
    ));
    assert!(messages(&diags, Code::E123).is_empty(), "{shown}");
    // A guard that holds in free air ends the approach at once, touching nothing.
    let (_, diags, shown) = compile(plate_script(off, "", "force z <= 1 N", "line to (0, -0.01, 0) m"));
    assert!(messages(&diags, Code::E123).is_empty(), "{shown}");
    let (plan, diags, shown) = compile(plate_script(
        "; deviation offset 20 mm along y",
        "",
        "force z >= 6 N",
        "line to (0, -0.01, 0) m",
    ));
    assert!(plan.is_some() && diags.is_empty(), "{shown}");
}

/// A `follow edge` pass whose tool's body meets the part away from its face is warned
/// about (E124): tester round 11's 20 mm disc deburring the rim of a 10 mm deep, 80 × 50 mm
/// pocket at 45° reaches 14 mm down, its rim meets the pocket's end wall, and the run stops
/// on its force limit (or is held back) after a clean check. A 12 mm disc trimmed 13 mm
/// from the edge's ends fits, and runs.
#[test]
fn a_follow_edge_whose_tool_body_meets_the_part_is_warned_about() {
    let script = |radius: &str, trim: &str| {
        format!(
            r#"task "deburr a pocket's rim"
robot rpy6 from "../../programs/robots/rpy6.urdf"
tool file {{ mass 0.4 kg; tcp (0, 0, 0.08) m; shape cylinder radius {radius} m length 0.01 m }}
frame fixture at (0.62, 0, 0.10) m
workpiece plate mesh "pocket_plate.stl" units mm at fixture {{ friction 0.25 }}
friction 0.25
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
zero sensor
follow edge plate.edge(2) {{ force z 12 N; speed 20 mm/s; limit force 40 N{trim} }}
"#
        )
    };
    let compile = |text: String| {
        let src = SourceFile::new("tests/fixtures/pocket.tact", text);
        let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(common::root().join("tests/fixtures")));
        let shown = render_all(&diags, &src);
        (plan, diags, shown)
    };
    let (plan, diags, shown) = compile(script("0.02", ""));
    let warned = messages(&diags, Code::E124);
    assert_eq!(warned.len(), 1, "{shown}");
    assert!(warned[0].contains("the tool's body runs into `plate`"), "{shown}");
    let summary = tactus::runtime::run(&plan.expect("a warning only"), RunOptions::default()).unwrap();
    assert!(!summary.ok(), "the wall holds the disc: {summary}");
    // Without a trim its rim meets the end walls too; 13 mm in from either end it does not.
    let (_, diags, shown) = compile(script("0.012", ""));
    assert_eq!(messages(&diags, Code::E124).len(), 1, "{shown}");
    let (plan, diags, shown) = compile(script("0.012", "; trim 13 mm"));
    assert!(messages(&diags, Code::E124).is_empty(), "{shown}");
    let summary = tactus::runtime::run(&plan.expect("a plan"), RunOptions::default()).unwrap();
    assert!(summary.ok(), "{summary}");
}

/// A part declared deviated so far across an edge's pass that the edge lies past the tool's
/// face is warned about, and its run does press the side face (the sensed friction reads
/// about 1, not the part's 0.25: tester round 11's plate declared 25 mm higher); a smaller
/// shift along the same direction is not warned about and its run stays on the edge.
#[test]
fn a_deviation_that_moves_the_edge_off_the_pass_is_warned_about() {
    let script = |up_mm: u32| {
        format!(
            r#"task "deburr a plate that stands higher"
robot rpy6 from "../../programs/robots/rpy6.urdf"
tool file {{ mass 0.4 kg; tcp (0, 0, 0.08) m; shape cylinder radius 0.012 m length 0.01 m }}
frame fixture at (0.62, 0, 0.10) m
workpiece plate mesh "pocket_plate.stl" units mm at fixture {{ friction 0.25; deviation offset {up_mm} mm along z }}
friction 0.25
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
zero sensor
follow edge plate.edge(1) {{ force z 12 N; speed 20 mm/s; limit force 40 N }}
"#
        )
    };
    let compile = |text: String| {
        let src = SourceFile::new("tests/fixtures/shim.tact", text);
        let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(common::root().join("tests/fixtures")));
        let shown = render_all(&diags, &src);
        (plan, diags, shown)
    };
    let sensed_mu = |plan: &Plan| {
        let summary = tactus::runtime::run(plan, RunOptions::default()).unwrap();
        assert!(summary.ok(), "{summary}");
        let edge = summary.steps.iter().find_map(|s| s.metrics.as_ref()).expect("the pass");
        edge.friction_ratio().expect("a sensed friction")
    };
    let (plan, diags, shown) = compile(script(18));
    let warned = messages(&diags, Code::E124);
    assert_eq!(warned.len(), 1, "{shown}");
    assert!(
        warned[0].starts_with("where `plate`'s declared deviation puts it, the edge lies 12.7 mm beside"),
        "{shown}"
    );
    let mu = sensed_mu(&plan.expect("a warning only"));
    assert!(mu > 0.8, "the face, not the edge: μ {mu}");
    let (plan, diags, shown) = compile(script(10));
    assert!(messages(&diags, Code::E124).is_empty(), "{shown}");
    let mu = sensed_mu(&plan.expect("a plan"));
    assert!(mu < 0.4, "the edge: μ {mu}");
}

/// A `hold in` a frame of one's own with a moment loop about x and y turns the tool flat
/// onto the surface, and the tilt is measured against the frame: where the surface under
/// the tool turns from the frame's plane by the tilt limit or more, the run stops while
/// the tool lies flat (tester round 12: a hold after a spiral on a dome, 10.62° against a
/// 10° limit). Refused (E120) with a face frame to press in instead; under a raised
/// limit the run's tilt does pass 10°, and in the face frame offered the hold runs.
#[test]
fn a_hold_where_the_surface_turns_past_the_tilt_limit_is_refused() {
    let script = |x_mm: u32, hold_in: &str, limit: &str| {
        format!(
            r#"task "hold on the casting's crown"
robot rpy6 from "robots/rpy6.urdf"
tool grinder {{ mass 0.8 kg; tcp (0, 0, 0.08) m; shape cylinder radius 0.02 m length 0.01 m; compliance stiffness 50000 N/m damping 400 Ns/m }}
frame fixture at (0.62, 0, 0.10) m
workpiece casting mesh "parts/casting.stl" units mm at fixture {{ friction 0.4 }}
friction 0.4
frame crown at casting.face(near (0, 0, 40) mm) rpy (0, 0, 180) deg
HELD
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in {hold_in} (0.0{x_mm:02}, 0, -0.03) m speed 30 deg/s
zero sensor
contact in {hold_in} {{ approach +z speed 0.01 m/s; until force z >= 6 N within 8 s }}
hold in {hold_in} {{ force z 10 N; moment x 0 Nm, y 0 Nm; for 1 s{limit} }}
"#
        )
    };
    let (plan, diags, shown) = compile(script(30, "crown", "").replace("HELD", ""));
    assert!(plan.is_none(), "{shown}");
    let refused = messages(&diags, Code::E120);
    assert_eq!(refused.len(), 1, "{shown}");
    assert!(
        refused[0].contains("from the frame's plane, at or over this `hold`'s tilt limit of 10.0°"),
        "{shown}"
    );
    let help = diags
        .iter()
        .find(|d| d.code == Code::E120)
        .and_then(|d| d.help.clone())
        .unwrap_or_default();
    let offered = help
        .split('`')
        .find(|s| s.starts_with("frame F at casting.face(near ("))
        .unwrap_or_else(|| panic!("no face frame offered: {help}"))
        .to_string();
    // The refusal was right: with the limit raised, the flat tool reads over 10°.
    let (plan, _, shown) = compile(script(30, "crown", "; limit tilt 15 deg").replace("HELD", ""));
    let summary = tactus::runtime::run(&plan.unwrap_or_else(|| panic!("{shown}")), RunOptions::default()).unwrap();
    let hold = summary.steps.iter().find_map(|s| s.metrics.as_ref()).expect("the hold");
    assert!(hold.peak_tilt().to_degrees() > 10.0, "{summary}");
    // In the face frame offered (and approached in it), the hold runs under the 10° limit.
    let (plan, diags, shown) = compile(script(0, "F", "").replace("HELD", &offered));
    assert!(diags.iter().all(|d| d.code != Code::E120), "{shown}");
    let summary = tactus::runtime::run(&plan.unwrap_or_else(|| panic!("{shown}")), RunOptions::default()).unwrap();
    assert!(summary.ok(), "{summary}");
    // Landed flat in `crown` on the slope and then held in the face frame: the tool
    // arrives tilted from it by the slope, and the run would stop on its first tick.
    let landed = script(30, "crown", "")
        .replace("HELD", &offered)
        .replace("hold in crown", "hold in F");
    let (plan, diags, shown) = compile(landed);
    assert!(plan.is_none(), "{shown}");
    assert!(
        messages(&diags, Code::E075)
            .iter()
            .any(|m| m.contains("with its face turned 11.")),
        "{shown}"
    );
    // Nearer the crown the surface is turned 3.8°: not refused.
    let (plan, _, shown) = compile(script(10, "crown", "").replace("HELD", ""));
    let summary = tactus::runtime::run(&plan.unwrap_or_else(|| panic!("{shown}")), RunOptions::default()).unwrap();
    assert!(summary.ok(), "{summary}");
}
