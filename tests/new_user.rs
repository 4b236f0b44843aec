//! Issue 17's promise, on jobs written as a new user writes them (`tests/new_user/*.tact`:
//! tilted panels, a far-edge deburr, box lids, a window, three whiteboard strips, spiral
//! sanding, each with and without `move to pose`): what `check` passes, the run can do.
//! Every script either gets a kinematic diagnostic from the checker (reach, branch, joint
//! range, joint speed, singularity, a turn in contact: E039, E047, E048, E049, E053, E075), or it runs in the
//! simulator without stopping on a joint range, a joint speed, the reach or a singularity.
//! Several of these checked clean and then stopped on `joint4` before the checker walked
//! each motion at its programmed speed.

mod common;

use tactus::diag::{render_all, Code, SourceFile};
use tactus::runtime::StopReason;

const KINEMATIC: [Code; 6] = [Code::E039, Code::E047, Code::E048, Code::E049, Code::E053, Code::E075];

#[test]
fn what_check_passes_the_run_can_do() {
    let dir = common::root().join("tests/new_user");
    let mut scripts: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "tact"))
        .collect();
    scripts.sort();
    assert!(scripts.len() >= 10, "{} scripts", scripts.len());
    let (mut refused, mut completed) = (0, 0);
    for path in scripts {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let src = SourceFile::new(name.clone(), std::fs::read_to_string(&path).unwrap());
        let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(&dir));
        let Some(plan) = plan else {
            let errors: Vec<_> = diags.iter().filter(|d| d.is_error()).collect();
            assert!(
                errors.iter().all(|d| KINEMATIC.contains(&d.code)),
                "{name}: not a kinematic diagnostic:\n{}",
                render_all(&diags, &src)
            );
            // Every kinematic error says what to do.
            assert!(errors.iter().all(|d| d.help.is_some()), "{name}");
            refused += 1;
            continue;
        };
        let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
        if let Some(stop) = &summary.stop {
            let kinematic = matches!(
                stop.reason,
                StopReason::JointLimit { .. }
                    | StopReason::JointVelocity { .. }
                    | StopReason::OutOfReach { .. }
                    | StopReason::Control(_)
            );
            assert!(!kinematic, "{name} checked clean but stopped: {}", stop.reason);
            panic!("{name} checked clean but stopped (not kinematically): {}", stop.reason);
        }
        completed += 1;
    }
    eprintln!("{refused} refused with a kinematic diagnostic, {completed} completed");
    assert!(
        refused >= 3 && completed >= 3,
        "{refused} refused, {completed} completed"
    );
}

/// A sanding disc that arrives turned 180° about its axis, under a wipe that holds the
/// frame's orientation: on old main it checked clean and stopped 0.2 s into the wipe ("the
/// target is out of reach"); the checker now says so (E075) and offers the orientation the
/// disc arrives with, and the script with that fix completes (the test above runs it).
#[test]
fn a_wipe_does_not_turn_the_tool_in_contact() {
    let dir = common::root().join("tests/new_user");
    let name = "table_sand_turned_tool.tact";
    let src = SourceFile::new(name, std::fs::read_to_string(dir.join(name)).unwrap());
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(&dir));
    assert!(plan.is_none());
    let errors: Vec<_> = diags.iter().filter(|d| d.is_error()).collect();
    assert_eq!(errors.len(), 1, "{}", render_all(&diags, &src));
    assert_eq!(errors[0].code, Code::E075);
    assert_eq!(src.line_col(errors[0].span.start).0, 24, "at the wipe's frame");
    let help = errors[0].help.as_deref().unwrap();
    assert!(
        help.contains("orientation rpy (0.0, 0.0, 180.0) deg")
            || help.contains("orientation rpy (0.0, 0.0, -180.0) deg"),
        "{help}"
    );
}
