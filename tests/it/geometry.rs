//! The simulator collides exactly what the script declares (issue 17.1): rapier's own
//! colliders (shape, pose, bounding box, owner) equal the plan's solids for every shape
//! kind in rotated and deviated frames, a probe lowered beside a small block feels
//! nothing until its distance guard, and a peg enters a pocket with 1 mm clearance.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::{Isometry3, Point3, Vector3};
use tactus::diag::SourceFile;
use tactus::plan::{from_pose, Plan, ShapeSpec};
use tactus::plant::Observer;
use tactus::runtime::{RunOptions, Session, StepOutcome};
use tactus::sim::{Owner, SimConfig, World};

fn compile(text: &str) -> Plan {
    let src = SourceFile::new("geometry.tact", text.to_string());
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    let errors: Vec<String> = diags.iter().map(|d| d.render(&src)).collect();
    plan.unwrap_or_else(|| panic!("script does not compile:\n{}\n{text}", errors.join("\n")))
}

/// The world bounding box of a plan solid, computed from the declaration alone.
fn declared_aabb(shape: &ShapeSpec, pose: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let r = pose.rotation.to_rotation_matrix().into_inner();
    let half = match *shape {
        ShapeSpec::Box { size } => r.abs() * Vector3::from(size) * 0.5,
        ShapeSpec::Cylinder { radius, length } => {
            let axis = r.column(2).into_owned();
            axis.map(|a| a.abs() * 0.5 * length + radius * (1.0 - a * a).max(0.0).sqrt())
        }
        ShapeSpec::Sphere { radius } => Vector3::repeat(radius),
        ShapeSpec::Mesh(_) => panic!("mesh workpieces are compared in tests/it/mesh.rs"),
    };
    let c = pose.translation.vector;
    (c - half, c + half)
}

fn same_pose(a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
    (a.translation.vector - b.translation.vector).amax() < 1e-9 && a.rotation.angle_to(&b.rotation) < 1e-9
}

const TOOLS: [&str; 3] = [
    "shape cylinder radius 0.003 m length 0.05 m",
    "shape sphere radius 0.004 m",
    "shape box (0.006, 0.008, 0.03) m",
];

const PARTS: [&str; 3] = [
    "box (0.04, 0.05, 0.03) m",
    "plate (0.2, 0.1) m thickness 0.004 m",
    "cylinder radius 0.03 m length 0.02 m",
];

/// Every collider rapier holds is a declared solid, with the declared shape, pose and
/// bounding box; nothing else collides (no hidden floor or link colliders).
#[test]
fn rapier_holds_exactly_the_declared_solids() {
    let frames = [
        "(0.60, 0, 0.20) m rpy (180, 0, 0) deg",
        "(0.55, 0.1, 0.3) m rpy (30, -20, 45) deg",
        "(0.7, -0.1, 0.25) m rpy (0, 90, 0) deg",
    ];
    for tool in TOOLS {
        for (i, part) in PARTS.iter().enumerate() {
            let frame = frames[i];
            let text = format!(
                "task \"g\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
                 tool t {{ mass 0.2 kg; tcp (0.01, -0.02, 0.10) m rpy (0, 0, 30) deg; {tool} }}\n\
                 frame f at {frame}\nframe g at (0.1, 0.05, 0) m rpy (0, 0, 20) deg in f\n\
                 workpiece a {part} at f {{ deviation tilt 2 deg about x, tilt 3 deg about z, offset 3 mm along y }}\n\
                 workpiece b box (0.03, 0.02, 0.01) m at g\n\
                 move to joints (0, 30, 95, 0, -35, 0) deg speed 30 deg/s\n"
            );
            let plan = compile(&text);
            let q0 = tactus::runtime::initial_q(&plan, &plan.robot.model);
            let world = World::new(&plan, &q0, SimConfig::default()).expect("world");
            let colliders = world.colliders();
            assert_eq!(
                colliders.len(),
                1 + plan.workpieces.len(),
                "{tool} / {part}: {colliders:#?}"
            );
            for c in &colliders {
                assert!(c.enabled);
                let (shape, pose, attached) = match c.owner {
                    Owner::Tool => (
                        &plan.tool.shape,
                        world.tool_face_pose() * plan.tool.shape_in_tcp(),
                        c.on_tool_body,
                    ),
                    Owner::Workpiece(i) => (&plan.workpieces[i].shape, plan.workpieces[i].solid_pose(), c.fixed),
                    Owner::Undeclared => panic!("{tool} / {part}: an undeclared collider {c:?}"),
                };
                assert!(attached, "{tool} / {part}: {c:?} on the wrong body");
                assert_eq!(c.shape.as_ref(), Some(shape), "{tool} / {part}: {:?}", c.owner);
                assert!(
                    same_pose(&c.pose, &pose),
                    "{tool} / {part}: {:?} at {} not {}",
                    c.owner,
                    c.pose,
                    pose
                );
                let (lo, hi) = declared_aabb(shape, &pose);
                assert!(
                    (c.aabb.0 - lo).amax() < 1e-9 && (c.aabb.1 - hi).amax() < 1e-9,
                    "{tool} / {part}: {:?} bounding box {:?} is not the declared {:?}",
                    c.owner,
                    c.aabb,
                    (lo, hi)
                );
            }
            // The tool at rest sits on the nominal TCP, and the deviated part really moved.
            assert!(same_pose(&world.tool_face_pose(), &world.tcp_pose_from_rapier()));
            let a = &plan.workpieces[0];
            assert!(!same_pose(&from_pose(&a.actual), &from_pose(&a.nominal)));
        }
    }
}

/// A probe lowered at 5 mm/s from 20 mm above a 40 × 40 × 30 mm block, beside its side
/// face with `clearance` of air, after a move that passes by the block's edge.
fn probe_beside_block(tool: &str, half_width: f64, clearance: f64) -> String {
    let y = -(0.02 + clearance + half_width);
    format!(
        "task \"probe\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
         tool pin {{ mass 0.1 kg; tcp (0, 0, 0.10) m; {tool} }}\n\
         frame top at (0.60, 0, 0.20) m rpy (180, 0, 0) deg\n\
         workpiece block box (0.04, 0.04, 0.03) m at top\n\
         ready = joints (0, 30, 95, 0, -35, 0) deg\n\
         above = pose in top (0, {y}, -0.02) m\n\
         move to ready speed 30 deg/s\nmove to above speed 30 deg/s\nzero sensor\n\
         contact in top {{ approach +z speed 5 mm/s; until force z >= 5 N or distance >= 40 mm within 12 s }}\n"
    )
}

#[test]
fn a_probe_lowered_beside_a_small_block_reaches_its_distance_guard() {
    // Half widths towards the block: radius 3 mm, radius 4 mm, half of 8 mm.
    let tools = [(TOOLS[0], 0.003), (TOOLS[1], 0.004), (TOOLS[2], 0.004)];
    let mut failures = Vec::new();
    for (tool, half) in tools {
        for clearance in [0.002, 0.005, 0.013] {
            let plan = compile(&probe_beside_block(tool, half, clearance));
            let summary = tactus::runtime::run(&plan, RunOptions::default()).expect("run");
            let contact = summary.steps.last().expect("steps");
            match &contact.outcome {
                StepOutcome::GuardFired(g) if g.starts_with("distance") => {}
                other => failures.push(format!("{tool}, {:.0} mm of air: {other:?}", clearance * 1e3)),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "contact felt beside the block:\n{}",
        failures.join("\n")
    );
}

/// A 12 mm peg lowered into a 14 mm pocket (1 mm of air each side) built of four boxes on
/// a floor 20 mm below the pocket's rim reaches the floor.
#[test]
fn a_peg_enters_a_pocket_with_1_mm_clearance() {
    let text = "task \"peg\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n\
        tool peg { mass 0.1 kg; tcp (0, 0, 0.10) m; shape cylinder radius 0.006 m length 0.05 m }\n\
        frame top at (0.60, 0, 0.20) m rpy (180, 0, 0) deg\n\
        frame left at (-0.017, 0, 0) m in top\nframe right at (0.017, 0, 0) m in top\n\
        frame front at (0, -0.017, 0) m in top\nframe back at (0, 0.017, 0) m in top\n\
        frame floor at (0, 0, 0.02) m in top\n\
        workpiece wall_left box (0.02, 0.054, 0.02) m at left\n\
        workpiece wall_right box (0.02, 0.054, 0.02) m at right\n\
        workpiece wall_front box (0.014, 0.02, 0.02) m at front\n\
        workpiece wall_back box (0.014, 0.02, 0.02) m at back\n\
        workpiece bottom box (0.054, 0.054, 0.01) m at floor\n\
        ready = joints (0, 30, 95, 0, -35, 0) deg\n\
        above = pose in top (0, 0, -0.01) m\n\
        move to ready speed 30 deg/s\nmove to above speed 30 deg/s\nzero sensor\n\
        contact in floor { approach +z speed 5 mm/s; until force z >= 5 N within 12 s }\n";
    let plan = compile(text);
    let mut session = Session::simulated(&plan, RunOptions::default()).expect("session");
    let result = session.steps(&plan.steps);
    let outcome = &session.reports().last().expect("reports").outcome;
    assert!(result.is_ok(), "the peg stopped: {outcome:?}");
    let top = from_pose(&plan.frames[0].pose);
    let depth = top
        .inverse_transform_point(&Point3::from(session.plant().tcp_pose_from_rapier().translation.vector))
        .z;
    assert!(
        depth > 0.018,
        "the peg stopped {:.1} mm below the rim, not on the floor 20 mm down ({outcome:?})",
        depth * 1e3
    );
}
