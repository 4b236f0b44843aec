//! Issue 17.3's last sub-item: `check` foresees the torque a motion needs (E054), so a
//! script it passes does not stop on effort saturation, or on the joint speed a saturated
//! arm then runs into; and E045, which could no longer fire, is retired and never emitted.
//!
//! The scripts carry a heavy tool (a 17 or 20 kg spindle) from `home` to a station in
//! front of the robot. On main before E054 both checked clean; at run the fast one stopped
//! on "joint `joint4` too fast: 4.46 rad/s" (its torques clipped on the way), the heavy one
//! on "joint `joint3` saturated at its effort limit 100 for 0.25 s".
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::{render_all, Code, Diagnostic, SourceFile};
use tactus::plan::Plan;

/// The carrying job: a tool of `mass` kg, the straight move at `pace` (`speed … accel …`).
fn carry(mass: f64, pace: &str) -> String {
    format!(
        r#"task "carry a spindle"
robot rpy6 from "robots/rpy6.urdf"
tool spindle {{
    mass {mass} kg
    tcp (0, 0, 0.045) m
    shape box (0.12, 0.05, 0.03) m
}}
frame station at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
home = joints (0, 40, 85, 0, -35, 0) deg
start = pose in station (0, -0.30, -0.05) m
move to home speed 30 deg/s
move linear to start {pace}
wait 0.5 s
move to home speed 30 deg/s
"#
    )
}

fn compile(text: &str) -> (Option<Plan>, Vec<Diagnostic>, SourceFile) {
    let src = SourceFile::new("carry.tact", text.to_string());
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    (plan, diags, src)
}

/// The one E054 of a script, rendered.
fn effort_error(text: &str) -> (Diagnostic, String) {
    let (plan, diags, src) = compile(text);
    let shown = render_all(&diags, &src);
    assert!(plan.is_none(), "checked clean:\n{shown}");
    let d = diags
        .iter()
        .find(|d| d.code == Code::E054)
        .unwrap_or_else(|| panic!("no E054:\n{shown}"))
        .clone();
    (d, shown)
}

/// Checks clean and runs to the end; the ticks on which the torque was clipped.
fn runs_to_the_end(text: &str) -> usize {
    let (plan, diags, src) = compile(text);
    let plan = plan.unwrap_or_else(|| panic!("does not check:\n{}", render_all(&diags, &src)));
    let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
    assert!(summary.ok(), "{summary}");
    summary.saturated_ticks
}

/// The number in a help's "`accel N …`".
fn suggested_accel(help: &str) -> Option<f64> {
    help.split("`accel ").nth(1)?.split(' ').next()?.parse().ok()
}

/// 17 kg at 1 m/s and 20 m/s²: the torques of the acceleration are too much for the wrist
/// (and the elbow); the fix is the acceleration the checker walked the motion with.
#[test]
fn a_fast_heavy_move_is_refused_with_an_acceleration_that_runs() {
    let (d, shown) = effort_error(&carry(17.0, "speed 1.0 m/s accel 20 m/s^2"));
    let help = d.help.clone().unwrap_or_default();
    // "lower the acceleration to `accel A m/s^2` …" (or the speed and the acceleration).
    let accel = suggested_accel(&help).unwrap_or_else(|| panic!("no acceleration in the help:\n{shown}"));
    assert!(accel > 0.0 && accel < 20.0, "{shown}");
    assert!(d.label.contains("effort limit"), "{shown}");
    let speed = match help.split("lower the speed to ").nth(1) {
        Some(r) => r.split(' ').next().unwrap().parse::<f64>().unwrap(),
        None => 1.0,
    };
    runs_to_the_end(&carry(17.0, &format!("speed {speed} m/s accel {accel} m/s^2")));
}

/// 20 kg: holding it in front of the robot is more than the elbow's 100 N·m at any speed;
/// the checker says so (no speed helps), and the 17 kg tool it suggests lightening to runs.
#[test]
fn a_tool_too_heavy_to_hold_is_refused_and_a_lighter_one_runs() {
    let (d, shown) = effort_error(&carry(20.0, "speed 0.25 m/s"));
    let help = d.help.clone().unwrap_or_default();
    assert!(
        help.contains("no speed helps") && help.contains("lighter tool"),
        "{shown}"
    );
    assert!(d.message.contains("joint3"), "{shown}");
    runs_to_the_end(&carry(17.0, "speed 0.25 m/s"));
}

/// A joint move back home at 140 deg/s and 2000 deg/s² with the 17 kg tool: on main it
/// checked clean and ran with the torque clipped on 240 ticks (10 short of the stop); the
/// checker now refuses it with the acceleration at which nothing is clipped.
#[test]
fn a_violent_joint_move_is_refused_with_an_acceleration_that_runs() {
    let fast = carry(17.0, "speed 0.25 m/s").replace(
        "wait 0.5 s\nmove to home speed 30 deg/s",
        "wait 0.5 s\nmove to home speed 140 deg/s accel 2000 deg/s^2",
    );
    let (d, shown) = effort_error(&fast);
    assert!(d.message.contains("joint move"), "{shown}");
    let accel = suggested_accel(d.help.as_deref().unwrap_or("")).unwrap_or_else(|| panic!("{shown}"));
    assert!(accel > 0.0 && accel < 2000.0, "{shown}");
    let fixed = fast.replace("accel 2000 deg/s^2", &format!("accel {accel} deg/s^2"));
    assert_eq!(runs_to_the_end(&fixed), 0, "clipped with the suggested acceleration");
}

/// A `hold` that twists with 19.5 N·m (which would need `joint6`'s whole 20 N·m, E054) is
/// refused before its torques are estimated, for the reasons the run would meet first: the
/// moment is over the step's 10 N·m moment limit (E111), and under a raised limit no
/// eraser pressed at 10 N can twist with it: friction holds at most µ F × its half-diagonal,
/// 0.35 · 10 N · 65 mm / 1.1 = 0.21 N·m (E113). A 0.1 N·m twist checks clean.
#[test]
fn a_hold_that_twists_with_the_wrists_whole_torque_is_refused() {
    let hold = |moment: f64, limit: &str| {
        common::whiteboard_prelude("twist")
            + &format!(
                "contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }}\n\
                 hold in board {{ force z 10 N; moment x 0 Nm, y 0 Nm, z {moment} Nm; for 1 s{limit} }}\n"
            )
    };
    let first_error = |text: String| {
        let (plan, diags, src) = compile(&text);
        assert!(plan.is_none(), "checked clean:\n{}", render_all(&diags, &src));
        diags.iter().find(|d| d.is_error()).map(|d| d.code)
    };
    assert_eq!(first_error(hold(19.5, "")), Some(Code::E111));
    assert_eq!(first_error(hold(19.5, "; limit moment 25 Nm")), Some(Code::E113));
    let (plan, diags, src) = compile(&hold(0.1, ""));
    assert!(plan.is_some() && diags.is_empty(), "{}", render_all(&diags, &src));
}

/// E045 is documented as retired, and no script — the bundled programs, the new-user jobs,
/// the hostile corpus — gets it; nothing in the source constructs it.
#[test]
fn e045_is_retired_and_never_emitted() {
    let root = common::root();
    let doc = std::fs::read_to_string(root.join("docs/errors.md")).unwrap();
    let section = doc.split("## E045\n").nth(1).unwrap().split("\n## ").next().unwrap();
    assert!(section.contains("retired"), "{section}");
    let mut scripts = Vec::new();
    for dir in ["programs", "tests/new_user", "tests/bad"] {
        scripts.extend(common::files(&root.join(dir), "tact"));
    }
    assert!(scripts.len() > 20, "{} scripts", scripts.len());
    for path in &scripts {
        let Ok(text) = std::fs::read_to_string(path) else {
            continue;
        };
        let src = SourceFile::new(path.display().to_string(), text);
        let dir = path.parent().unwrap();
        let (_, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(dir));
        assert!(
            diags.iter().all(|d| d.code != Code::E045),
            "{}:\n{}",
            path.display(),
            render_all(&diags, &src)
        );
    }
    let mut dirs = vec![root.join("src")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                assert!(!text.contains("Code::E045"), "{} constructs E045", path.display());
            }
        }
    }
}
