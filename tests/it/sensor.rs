//! The simulated wrist sensor: what it measures (the transmitted wrench), its delay, noise
//! and bias — each against an independent computation.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::{Point3, Vector3, Vector6};
use tactus::plant::Plant;
use tactus::robot::dynamics::JointVector;
use tactus::sim::{SensorConfig, SimConfig, World};

const Q: [f64; 6] = [0.2, 0.7, 1.48, 0.1, -0.61, 0.3];

fn world(sensor: SensorConfig) -> (World, tactus::plan::Plan) {
    let p = common::program_plan("wipe_whiteboard");
    let w = World::new(
        &p,
        &Q,
        SimConfig {
            sensor,
            ..SimConfig::default()
        },
    )
    .expect("world");
    (w, p)
}

/// Let the arm fall under zero torque and return, per tick, the reading and the tool's
/// centre of mass (world) and the TCP rotation.
fn fall(sensor: SensorConfig, ticks: usize) -> Vec<(Vector6<f64>, Vector3<f64>, nalgebra::UnitQuaternion<f64>)> {
    let (mut w, p) = world(sensor);
    let com_in_face = Vector3::new(0.0, 0.0, -0.5 * p.tool.shape.depth());
    (0..ticks)
        .map(|_| {
            w.command(&JointVector::zeros());
            w.next_tick().expect("step");
            let face = w.observer().expect("observer").tool_face_pose();
            let com = (face * Point3::from(com_in_face)).coords;
            (w.reading().wrench, com, w.tcp_pose_from_rapier().rotation)
        })
        .collect()
}

/// In free motion the transmitted wrench differs from the static one (weight only) by the
/// tool's inertial force `−m a`, with `a` the second difference of its centre of mass.
#[test]
fn the_transmitted_wrench_includes_the_tools_inertia() {
    let ticks = 120;
    let statics = fall(SensorConfig::default(), ticks);
    let transmitted = fall(
        SensorConfig {
            transmission: true,
            ..SensorConfig::default()
        },
        ticks,
    );
    let mass = common::program_plan("wipe_whiteboard").tool.mass;
    let dt = 1e-3;
    let mut checked = 0;
    for k in 2..ticks {
        let a = (statics[k].1 - 2.0 * statics[k - 1].1 + statics[k - 2].1) / (dt * dt);
        let expected = statics[k].2.inverse() * (-a * mass);
        let diff = transmitted[k].0 - statics[k].0;
        let got = Vector3::new(diff[0], diff[1], diff[2]);
        // The fall accelerates the tool by several m/s²: m a is ~1 N, well above the tolerance.
        if (a * mass).norm() > 0.2 {
            assert!(
                (got - expected).norm() < 0.05 * expected.norm() + 2e-3,
                "tick {k}: transmitted − static {got:?}, −m a {expected:?}"
            );
            checked += 1;
        }
    }
    assert!(checked > 50, "the tool should accelerate noticeably ({checked} ticks)");
}

/// `delay_ticks` hands the controller the reading of that many ticks before.
#[test]
fn a_delayed_sensor_gives_the_previous_ticks_reading() {
    let now = fall(SensorConfig::default(), 40);
    let late = fall(
        SensorConfig {
            delay_ticks: 1,
            ..SensorConfig::default()
        },
        40,
    );
    for k in 1..40 {
        assert_eq!(late[k].0, now[k - 1].0, "tick {k}");
    }
    assert_eq!(late[0].0, now[0].0, "the first reading is held until the pipe fills");
}

/// Noise and bias are what the configuration says, and seeded.
#[test]
fn noise_and_bias_have_the_configured_size_and_repeat_with_the_seed() {
    let ideal = fall(SensorConfig::default(), 2000);
    let noisy = |seed| {
        fall(
            SensorConfig {
                force_noise: 0.1,
                moment_noise: 0.005,
                offset: [0.8, -0.5, 1.2, 0.02, -0.015, 0.01],
                seed,
                ..SensorConfig::default()
            },
            2000,
        )
    };
    let a = noisy(7);
    let d: Vec<Vector6<f64>> = a.iter().zip(&ideal).map(|(n, i)| n.0 - i.0).collect();
    let n = d.len() as f64;
    let mean = d.iter().sum::<Vector6<f64>>() / n;
    let var = d
        .iter()
        .map(|x| (x - mean).component_mul(&(x - mean)))
        .sum::<Vector6<f64>>()
        / n;
    let bias = [0.8, -0.5, 1.2, 0.02, -0.015, 0.01];
    for i in 0..6 {
        let std = if i < 3 { 0.1 } else { 0.005 };
        assert!(
            (mean[i] - bias[i]).abs() < 4.0 * std / n.sqrt() + 1e-12,
            "bias {i}: {}",
            mean[i]
        );
        assert!((var[i].sqrt() / std - 1.0).abs() < 0.1, "noise {i}: {}", var[i].sqrt());
    }
    let b = noisy(7);
    assert!(a.iter().zip(&b).all(|(x, y)| x.0 == y.0), "same seed, same readings");
    let c = noisy(8);
    assert!(a.iter().zip(&c).any(|(x, y)| x.0 != y.0), "another seed, other noise");
}
