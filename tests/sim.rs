//! Physical validation of the simulated arm, tool and sensor (each could fail).

mod common;

use nalgebra::Vector3;
use tactus::control::ArmInterface;
use tactus::diag::SourceFile;
use tactus::robot::dynamics::{JointVector, GRAVITY};
use tactus::sim::{SimConfig, World};

fn plan(name: &str) -> tactus::plan::Plan {
    let rel = format!("programs/{name}.tact");
    let src = SourceFile::new(
        rel.clone(),
        std::fs::read_to_string(common::root().join(&rel)).expect("program"),
    );
    tactus::plan::compile(&src, &common::root().join("programs"))
        .0
        .expect("plan")
}

const Q: [f64; 6] = [0.2, 0.7, 1.48, 0.1, -0.61, 0.3];

#[test]
fn rapier_arm_matches_our_kinematics() {
    let p = plan("wipe_whiteboard");
    let model = tactus::runtime::model_for(&p, &common::root().join("programs")).expect("model");
    let world = World::new(&p, &model, &Q, SimConfig::default()).expect("world");
    let r = world.reading();
    for i in 0..6 {
        assert!((r.q[i] - Q[i]).abs() < 1e-12, "joint {i}: {} vs {}", r.q[i], Q[i]);
    }
    let ours = model.tip_pose(&Q) * tactus::plan::check::from_pose(&p.tool.tcp);
    let theirs = world.tcp_pose_from_rapier();
    assert!((ours.translation.vector - theirs.translation.vector).amax() < 1e-9);
    assert!(ours.rotation.angle_to(&theirs.rotation) < 1e-9);
}

#[test]
fn free_motion_under_gravity_matches_the_controllers_forward_dynamics() {
    let p = plan("wipe_whiteboard");
    let mut model = tactus::runtime::model_for(&p, &common::root().join("programs")).expect("model");
    let world_model = model.clone();
    let mut world = World::new(&p, &world_model, &Q, SimConfig::default()).expect("world");
    let (mass, com, inertia) = tactus::runtime::tool_payload(&p);
    model.attach_payload(mass, com, inertia);
    // Our forward dynamics, integrated like rapier: armature and damping implicit,
    // (M + A + dt D) q̇⁺ = (M + A) q̇ + dt (−h), q⁺ = q + dt q̇⁺.
    let dt = 1e-3;
    let mut q = JointVector::from_column_slice(&[Q[0], Q[1], Q[2], Q[3], Q[4], Q[5], 0.0]);
    let mut qd = JointVector::zeros();
    for _ in 0..100 {
        world.command(&JointVector::zeros());
        world.step().expect("step");
        let f = model.frames(q.as_slice());
        let mut m = model.crba(&f);
        let h = model.rnea(&f, qd.as_slice(), &[0.0; 6], &GRAVITY);
        let mut lhs = m;
        for i in 0..6 {
            m[(i, i)] += model.joints[i].armature;
            lhs[(i, i)] = m[(i, i)] + dt * model.joints[i].damping;
        }
        let rhs = m * qd - h * dt;
        qd = lhs.lu().solve(&rhs).expect("solve");
        q += qd * dt;
    }
    let r = world.reading();
    let err = (r.q - q).amax();
    let moved = (q - JointVector::from_column_slice(&[Q[0], Q[1], Q[2], Q[3], Q[4], Q[5], 0.0])).amax();
    assert!(moved > 0.01, "the arm should fall noticeably in 0.1 s ({moved})");
    assert!(
        err < 0.02 * moved,
        "rapier and our dynamics differ by {err} rad after 0.1 s (moved {moved})"
    );
    let _ = Vector3::<f64>::zeros();
}
