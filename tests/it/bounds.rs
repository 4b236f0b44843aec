//! Every guarded motion is bounded (issue 17.2): an approach whose `until` never holds
//! stops at its distance bound (the frame's surface plane as declared + 20 mm, or its own
//! `distance`), with a typed reason and in the time that distance takes, without a
//! `within`; the workspace limit has a floor under the plan's geometry.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::Point3;
use tactus::diag::SourceFile;
use tactus::plan::{from_pose, Plan};
use tactus::runtime::{RunOptions, Session, Stop, StopReason};

/// A 40 × 40 × 30 mm block whose top is the frame `top` (z down, into it), a 3 mm pin
/// 20 mm above the point (x, y) of the frame, and `approach` from there.
fn script(part: &str, x: f64, y: f64, approach: &str) -> String {
    format!(
        "task \"bounds\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
         tool pin {{ mass 0.1 kg; tcp (0, 0, 0.10) m; shape cylinder radius 0.003 m length 0.05 m }}\n\
         frame top at (0.60, 0, 0.20) m rpy (180, 0, 0) deg\n\
         workpiece block box (0.04, 0.04, 0.03) m at top {part}\n\
         ready = joints (0, 30, 95, 0, -35, 0) deg\n\
         above = pose in top ({x}, {y}, -0.02) m\n\
         move to ready speed 30 deg/s\nmove to above speed 30 deg/s\nzero sensor\n\
         contact in top {{ {approach} }}\n"
    )
}

fn compile(text: &str) -> Plan {
    let src = SourceFile::new("bounds.tact", text.to_string());
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    let errors: Vec<String> = diags.iter().map(|d| d.render(&src)).collect();
    assert!(errors.is_empty(), "{}\n{text}", errors.join("\n"));
    plan.expect("plan")
}

/// Run the plan: the stop (if any), how far below the approach's start (20 mm above the
/// frame) the TCP came to rest, m, and how long the approach (the last step) took, s.
fn run(plan: &Plan) -> (Option<Stop>, f64, f64) {
    let mut session = Session::simulated(plan, RunOptions::default()).unwrap();
    let stop = session.steps(&plan.steps).err();
    let top = from_pose(&plan.frames[0].pose);
    let tcp = session.plant().tcp_pose_from_rapier().translation.vector;
    let depth = top.inverse_transform_point(&Point3::from(tcp)).z + 0.02;
    let took = session.reports().last().unwrap().duration;
    (stop, depth, took)
}

/// The approach, `until force z >= 5 N` and no `within`, over no part (beside the
/// block, and over a block 30 mm lower than declared): it stops at the frame's plane +
/// 20 mm (40 mm from its start) with `approach_too_far`, in the 8 s that distance takes at
/// 5 mm/s, not on a joint's range 0.46 m further down (nor after a 30 s default timeout).
#[test]
fn an_approach_without_within_stops_at_its_distance_bound() {
    let approach = "approach +z speed 5 mm/s; until force z >= 5 N";
    for (what, part, y, moved) in [
        ("beside the block", "", -0.06, [0.0, -0.06, 0.0]),
        (
            "over a block 30 mm lower",
            "{ deviation offset 30 mm along z }",
            0.0,
            [0.0, 0.0, 0.03],
        ),
    ] {
        // The checker sees both (E123); the runtime's bound is what is tested here, on the
        // plan of the approach over the block with the block moved after the check.
        let text = script(part, 0.0, y, approach);
        let src = SourceFile::new("bounds.tact", text.clone());
        let (refused, diags) =
            tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
        assert!(
            refused.is_none() && diags.iter().any(|d| d.code == tactus::diag::Code::E123),
            "{what}: not refused\n{text}"
        );
        let mut plan = compile(&script("", 0.0, 0.0, approach));
        // `top` is turned 180° about x: its y and z are the world's -y and -z.
        for (p, (m, sign)) in plan.workpieces[0]
            .actual
            .position
            .iter_mut()
            .zip(moved.iter().zip([1.0, -1.0, -1.0]))
        {
            *p += m * sign;
        }
        let plan = plan;
        let (stop, depth, took) = run(&plan);
        let stop = stop.unwrap_or_else(|| panic!("{what}: the approach completed"));
        match stop.reason {
            StopReason::ApproachTooFar { distance, .. } => {
                assert!((distance - 0.04).abs() < 1e-6, "{what}: bound {distance}")
            }
            ref other => panic!("{what}: stopped for {other}"),
        }
        assert!(
            (0.038..0.042).contains(&depth),
            "{what}: went {:.1} mm, not to its 40 mm bound",
            depth * 1e3
        );
        assert!(took < 8.0 + 0.1 + 0.31 + 0.05, "{what}: the approach took {took} s");
        let summary = tactus::runtime::run(&plan, RunOptions::default()).unwrap();
        let json = serde_json::to_value(&summary).unwrap();
        assert_eq!(json["stop"]["reason"]["kind"], "approach_too_far", "{json}");
    }
}

/// A part lower than declared by less than the overtravel is still found; an approach
/// with its own longer `distance` goes that far (its guard ends it first).
#[test]
fn the_bound_still_finds_a_lower_part_and_yields_to_a_longer_distance_guard() {
    let plan = compile(&script(
        "{ deviation offset 10 mm along z }",
        0.0,
        0.0,
        "approach +z speed 5 mm/s; until force z >= 5 N",
    ));
    let (stop, depth, _) = run(&plan);
    assert!(stop.is_none(), "{stop:?}");
    assert!((0.029..0.0315).contains(&depth), "stopped {:.1} mm down", depth * 1e3);
    // 60 mm of `distance`, beside the block: 20 mm further than the plane + 20 mm, and
    // still above the floor (20 mm under the block's bottom, 70 mm down).
    let plan = compile(&script(
        "",
        0.0,
        -0.06,
        "approach +z speed 20 mm/s; until force z >= 5 N or distance >= 60 mm within 10 s",
    ));
    let (stop, depth, _) = run(&plan);
    assert!(stop.is_none(), "{stop:?}");
    assert!((0.0595..0.0615).contains(&depth), "went {:.1} mm", depth * 1e3);
}

/// The workspace's floor: 20 mm under the lowest point of the plan's geometry (here the
/// block's bottom, 50 mm under the approach's start). A guarded approach whose own
/// `distance` would take it 100 mm down, through the table the part stands on, stops there.
#[test]
fn the_workspace_floor_lies_under_the_plans_geometry() {
    let plan = compile(&script(
        "",
        0.0,
        -0.06,
        "approach +z speed 20 mm/s; until force z >= 5 N or distance >= 100 mm within 10 s",
    ));
    let (stop, depth, _) = run(&plan);
    let stop = stop.expect("the approach went through the floor");
    assert!(
        matches!(stop.reason, StopReason::Workspace { .. }),
        "stopped for {}",
        stop.reason
    );
    assert!(
        (0.069..0.073).contains(&depth),
        "stopped {:.1} mm down, not at the floor 70 mm down",
        depth * 1e3
    );
}

/// A joint move's own arc is supervised region: a half-turn of joint 1 between two poses
/// the plan names swings the tool 0.7 m from both, outside the box around them (tester
/// round 12: it stopped on "the tool left the workspace" after a clean check); it
/// completes. A motion outside both still stops (the floor's test above).
#[test]
fn a_joint_moves_own_arc_is_inside_the_workspace() {
    let plan = compile(
        "task \"arc\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
         tool pen { mass 0.1 kg; tcp (0, 0, 0.05) m; shape cylinder radius 0.01 m length 0.05 m }\n\
         start joints (90, 40, 85, 0, -35, 0) deg\n\
         move to joints (-90, 40, 85, 0, -35, 0) deg speed 60 deg/s\n",
    );
    let summary = tactus::runtime::run(&plan, tactus::runtime::RunOptions::default()).unwrap();
    assert!(summary.ok(), "{summary}");
}
