//! Robot model, kinematics, dynamics and IK: checked against Pinocchio (an independent
//! rigid-body library, reference values in tests/fixtures) and against their definitions.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tactus::robot::dynamics::{JointVector, GRAVITY};
use tactus::robot::ik::IkOptions;
use tactus::robot::{ModelError, RobotModel};

fn model(rel: &str, tip: Option<&str>) -> RobotModel {
    RobotModel::from_urdf_file(&common::root().join(rel), tip).expect("model loads")
}

fn rpy6() -> RobotModel {
    model("programs/robots/rpy6.urdf", None)
}

#[test]
fn agrees_with_pinocchio() {
    let text =
        std::fs::read_to_string(common::root().join("tests/fixtures/pinocchio_reference.json")).expect("fixture");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let cases = v["cases"].as_array().expect("cases");
    assert!(cases.len() >= 8);
    let num = |x: &serde_json::Value| x.as_f64().expect("number");
    let mut worst = [0.0f64; 4];
    for c in cases {
        let m = model(c["urdf"].as_str().expect("urdf"), c["tip"].as_str());
        let q: Vec<f64> = c["q"].as_array().expect("q").iter().map(num).collect();
        let f = m.frames(&q);
        let (jac, pose) = m.jacobian(&f, &Isometry3::identity());
        let mm = m.crba(&f);
        let g = m.rnea(&f, &[0.0; 6], &[0.0; 6], &GRAVITY);
        for k in 0..3 {
            worst[0] = worst[0].max((pose.translation.vector[k] - num(&c["position"][k])).abs());
        }
        let qr = pose.rotation.coords;
        let s = if qr[3] < 0.0 { -1.0 } else { 1.0 };
        for k in 0..4 {
            worst[0] = worst[0].max((s * qr[k] - num(&c["quaternion"][k])).abs());
        }
        for r in 0..6 {
            for k in 0..6 {
                worst[1] = worst[1].max((jac[(r, k)] - num(&c["jacobian"][r][k])).abs());
                worst[2] = worst[2].max((mm[(r, k)] - num(&c["mass_matrix"][r][k])).abs());
            }
            worst[3] = worst[3].max((g[r] - num(&c["gravity"][r])).abs());
        }
    }
    assert!(worst[0] < 1e-9, "pose differs by {:e}", worst[0]);
    assert!(worst[1] < 1e-8, "Jacobian differs by {:e}", worst[1]);
    assert!(worst[2] < 1e-8, "mass matrix differs by {:e}", worst[2]);
    assert!(worst[3] < 1e-8, "gravity differs by {:e}", worst[3]);
}

fn configs() -> Vec<[f64; 6]> {
    vec![
        [0.3, -0.7, 1.1, -0.4, 0.9, 0.2],
        [-1.2, 0.5, -0.8, 2.0, -1.3, 2.5],
        [0.0, 0.7, 1.48, 0.0, -0.61, 0.0],
    ]
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let m = rpy6();
    let tool = Isometry3::translation(0.0, 0.0, 0.045);
    for q in configs() {
        let (jac, _) = m.jacobian(&m.frames(&q), &tool);
        let h = 1e-7;
        for i in 0..6 {
            let (mut qp, mut qm) = (q, q);
            qp[i] += h;
            qm[i] -= h;
            let (tp, tm) = (m.tip_pose(&qp) * tool, m.tip_pose(&qm) * tool);
            let dp = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let dr = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for k in 0..3 {
                assert!((jac[(k, i)] - dp[k]).abs() < 1e-6, "linear J[{k},{i}]");
                assert!((jac[(k + 3, i)] - dr[k]).abs() < 1e-6, "angular J[{k},{i}]");
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_matches_rnea() {
    let m = rpy6();
    for q in configs() {
        let f = m.frames(&q);
        let mm = m.crba(&f);
        assert!((mm - mm.transpose()).amax() < 1e-12);
        assert!(mm.cholesky().is_some(), "M must be positive definite");
        // RNEA(q, 0, q̈) − RNEA(q, 0, 0) = M q̈
        let qdd = JointVector::from_column_slice(&[0.3, -1.0, 0.5, 2.0, -0.7, 1.1, 0.0]);
        let zero = [0.0; 6];
        let t1 = m.rnea(&f, &zero, qdd.as_slice(), &GRAVITY);
        let t0 = m.rnea(&f, &zero, &zero, &GRAVITY);
        assert!(((t1 - t0) - mm * qdd).amax() < 1e-10);
    }
}

#[test]
fn rnea_velocity_terms_match_the_time_derivative_of_momentum() {
    // C(q, q̇) q̇ from RNEA equals Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q (Lagrange), checked numerically.
    let m = rpy6();
    let q = configs()[0];
    let qd = [0.4, -0.3, 0.8, 1.0, -0.5, 0.9];
    let f = m.frames(&q);
    let c = m.rnea(&f, &qd, &[0.0; 6], &Vector3::zeros());
    let h = 1e-6;
    let mut q_next = q;
    for i in 0..6 {
        q_next[i] += h * qd[i];
    }
    let qdv = JointVector::from_column_slice(&[qd[0], qd[1], qd[2], qd[3], qd[4], qd[5], 0.0]);
    let m0 = m.crba(&f);
    let m1 = m.crba(&m.frames(&q_next));
    let mdot_qd = (m1 - m0) * qdv / h;
    for i in 0..6 {
        let (mut qp, mut qm) = (q, q);
        qp[i] += h;
        qm[i] -= h;
        let ke = |qq: &[f64; 6]| (qdv.transpose() * m.crba(&m.frames(qq)) * qdv)[0] * 0.5;
        let dke = (ke(&qp) - ke(&qm)) / (2.0 * h);
        assert!(
            (c[i] - (mdot_qd[i] - dke)).abs() < 1e-4,
            "joint {i}: {} vs {}",
            c[i],
            mdot_qd[i] - dke
        );
    }
}

#[test]
fn bias_acceleration_is_jdot_qdot() {
    let m = rpy6();
    let tool = Isometry3::translation(0.0, 0.0, 0.045);
    let q = configs()[1];
    let qd = [0.4, -0.3, 0.8, 1.0, -0.5, 0.9];
    let f = m.frames(&q);
    let (j0, pose) = m.jacobian(&f, &tool);
    let bias = m.bias_acceleration(&f, &qd, &pose.translation.vector);
    let h = 1e-7;
    let mut q1 = q;
    for i in 0..6 {
        q1[i] += h * qd[i];
    }
    let (j1, _) = m.jacobian(&m.frames(&q1), &tool);
    let qdv = nalgebra::SVector::<f64, 7>::from_column_slice(&[qd[0], qd[1], qd[2], qd[3], qd[4], qd[5], 0.0]);
    let jdot_qd = (j1 - j0) * qdv / h;
    assert!((bias - jdot_qd).amax() < 1e-5, "{bias} vs {jdot_qd}");
}

#[test]
fn ik_round_trips_from_a_warm_start_and_reports_failure() {
    let m = rpy6();
    let tool = Isometry3::translation(0.0, 0.0, 0.045);
    let opts = IkOptions::default();
    for q in configs() {
        let target = m.tip_pose(&q) * tool;
        let warm: Vec<f64> = q.iter().map(|v| v + 0.1).collect();
        let sol = m.inverse_kinematics(&target, &tool, &warm, &opts).expect("reachable");
        let reached = m.tip_pose(&sol.q) * tool;
        assert!((reached.translation.vector - target.translation.vector).amax() < 1e-5);
        assert!(sol.q.iter().zip(&m.joints).all(|(v, j)| *v >= j.lower && *v <= j.upper));
    }
    let far = Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.5), UnitQuaternion::identity());
    let err = m
        .inverse_kinematics(&far, &tool, &[0.0; 6], &IkOptions { restarts: 2, ..opts })
        .expect_err("out of reach");
    assert!(matches!(err, tactus::robot::ik::IkError::NoConvergence { residual, .. } if residual > 1.0));
}

#[test]
fn messy_urdfs_are_read_and_malformed_ones_rejected_with_names() {
    // UR5: world root, meshes, fixed side branches (base, ee_link, tool0).
    let ur5 = model("tests/fixtures/ur5_robot.urdf", Some("tool0"));
    assert_eq!(ur5.dof(), 6);
    assert_eq!(ur5.root, "world");
    let base = r#"<robot name="r"><link name="a"/><link name="b"><inertial><mass value="MASS"/><inertia ixx="IXX" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="j" type="revolute"><parent link="PARENT"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>EXTRA</robot>"#;
    let make = |mass: &str, ixx: &str, parent: &str, extra: &str| {
        RobotModel::from_urdf_str(
            &base
                .replace("MASS", mass)
                .replace("IXX", ixx)
                .replace("PARENT", parent)
                .replace("EXTRA", extra),
            None,
        )
    };
    assert!(make("1", "1", "a", "").is_ok());
    assert!(matches!(make("-1", "1", "a", ""), Err(ModelError::NegativeMass { link, .. }) if link == "b"));
    assert!(matches!(make("1", "-1", "a", ""), Err(ModelError::BadInertia { link, .. }) if link == "b"));
    assert!(matches!(make("1", "1", "nowhere", ""), Err(ModelError::MissingParent { joint, .. }) if joint == "j"));
    assert!(matches!(
        make("NaN", "1", "a", ""),
        Err(ModelError::NotFinite { .. }) | Err(ModelError::Xml(_))
    ));
    let cycle = r#"<joint name="back" type="fixed"><parent link="b"/><child link="a"/></joint>"#;
    assert!(matches!(make("1", "1", "a", cycle), Err(ModelError::Cycle { .. })));
    let two = r#"<link name="c"/><joint name="k" type="fixed"><parent link="c"/><child link="b"/></joint>"#;
    assert!(matches!(make("1", "1", "a", two), Err(ModelError::TwoParents { .. })));
}
