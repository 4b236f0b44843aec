//! Physical validation of the simulated arm, tool and sensor (each could fail).
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::Vector3;
use tactus::diag::SourceFile;
use tactus::plant::Plant;
use tactus::robot::dynamics::{JointVector, GRAVITY};
use tactus::sim::{SimConfig, World};

use crate::common::program_plan as plan;

const Q: [f64; 6] = [0.2, 0.7, 1.48, 0.1, -0.61, 0.3];

#[test]
fn rapier_arm_matches_our_kinematics() {
    let p = plan("wipe_whiteboard");
    let model = p.robot.model.clone();
    let world = World::new(&p, &Q, SimConfig::default()).expect("world");
    let r = world.reading();
    for (i, q) in Q.iter().enumerate() {
        assert!((r.q[i] - q).abs() < 1e-12, "joint {i}: {} vs {q}", r.q[i]);
    }
    let ours = model.tip_pose(&Q) * tactus::plan::from_pose(&p.tool.tcp);
    let theirs = world.tcp_pose_from_rapier();
    assert!((ours.translation.vector - theirs.translation.vector).amax() < 1e-9);
    assert!(ours.rotation.angle_to(&theirs.rotation) < 1e-9);
}

#[test]
fn free_motion_under_gravity_matches_the_controllers_forward_dynamics() {
    let p = plan("wipe_whiteboard");
    let mut model = p.robot.model.clone();
    let mut world = World::new(&p, &Q, SimConfig::default()).expect("world");
    let (mass, com, inertia) = tactus::runtime::tool_payload(&p);
    model.attach_payload(mass, com, inertia);
    // Our forward dynamics, integrated like rapier: armature and damping implicit,
    // (M + A + dt D) q̇⁺ = (M + A) q̇ + dt (−h), q⁺ = q + dt q̇⁺.
    let dt = 1e-3;
    let mut q = JointVector::from_column_slice(&[Q[0], Q[1], Q[2], Q[3], Q[4], Q[5], 0.0]);
    let mut qd = JointVector::zeros();
    for _ in 0..100 {
        world.command(&JointVector::zeros());
        world.next_tick().expect("step");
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

/// A board the controller knows exactly (no deviation), μ = 0.35.
const EXACT_BOARD: &str = r#"task "validation"
robot rpy6 from "robots/rpy6.urdf"
tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m; compliance stiffness 20000 N/m damping 200 Ns/m }
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
workpiece whiteboard box (0.9, 1.2, 0.02) m at board { friction 0.35 }
friction 0.35
home = joints (0, 40, 85, 0, -35, 0) deg
start = pose in board (0, -0.10, -0.02) m
move to home speed 30 deg/s
move linear to start speed 0.1 m/s
zero sensor
contact in board { approach +z speed 0.02 m/s; until force z >= 5 N within 5 s }
"#;

fn exact_plan(extra: &str) -> tactus::plan::Plan {
    let src = SourceFile::new("validation.tact", format!("{EXACT_BOARD}{extra}"));
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    assert!(diags.is_empty(), "{}", tactus::diag::render_all(&diags, &src));
    plan.expect("plan")
}

fn board_rotation(p: &tactus::plan::Plan) -> nalgebra::UnitQuaternion<f64> {
    tactus::plan::from_pose(&p.frames[0].pose).rotation
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn pressing_10_n_at_rest_reads_10_n_and_the_contact_forces_balance_the_command() {
    use nalgebra::Vector6;
    use tactus::plan::Switching;
    let p = exact_plan("");
    let mut s = tactus::runtime::Session::simulated(&p, Default::default()).expect("session");
    s.steps(&p.steps).expect("approach");
    let frame = board_rotation(&p);
    let sw = Switching::from_selected([false, false, true], [true, true, false]);
    let samples = s
        .press(&frame, &frame, sw, &Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0), 2.0)
        .expect("press");
    let last = &samples[samples.len() - 500..];
    let sensed = mean(&last.iter().map(|x| x.applied[2]).collect::<Vec<_>>());
    assert!((sensed - 10.0).abs() < 0.2, "sensor reads {sensed} N, not 10 N ± 2 %");
    // The solver's contact force on the tool balances the commanded normal force.
    let n = frame * Vector3::z();
    let contact = mean(&last.iter().map(|x| -x.contact.force.dot(&n)).collect::<Vec<_>>());
    let command = mean(&last.iter().map(|x| x.command[2]).collect::<Vec<_>>());
    assert!((contact - 10.0).abs() < 0.2, "contact normal force {contact} N");
    assert!(
        (contact - command).abs() < 0.02 * command.abs(),
        "contact {contact} N vs command {command} N"
    );
}

#[test]
fn sliding_at_constant_speed_gives_the_friction_coefficient() {
    let p = exact_plan(
        "wipe in board { force z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, 0.10, 0) m; speed 0.1 m/s; accel 1 m/s^2 }\n",
    );
    let summary = tactus::runtime::run(&p, Default::default()).expect("run");
    assert!(summary.stop.is_none(), "{summary}");
    let m = summary
        .steps
        .iter()
        .find_map(|s| s.metrics.as_ref())
        .expect("wipe metrics");
    let mu = m.friction_ratio().expect("cruise samples");
    assert!((mu - 0.35).abs() < 0.05 * 0.35, "tangential/normal = {mu}, μ = 0.35");
}

#[test]
fn one_edge_contact_gives_force_times_half_width() {
    use nalgebra::{UnitQuaternion, Vector6};
    use tactus::plan::Switching;
    let p = exact_plan("");
    let mut s = tactus::runtime::Session::simulated(&p, Default::default()).expect("session");
    s.steps(&p.steps).expect("approach");
    let frame = board_rotation(&p);
    // Tilt the eraser 8° about its long (x) axis: only one long edge, at y = ±25 mm, touches.
    let tilted = frame * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 8f64.to_radians());
    let sw = Switching::from_selected([false, false, true], [false; 3]);
    let samples = s
        .press(&frame, &tilted, sw, &Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0), 2.0)
        .expect("press");
    let last = &samples[samples.len() - 300..];
    let inv = frame.inverse();
    let normal = mean(&last.iter().map(|x| (inv * x.contact.force).z.abs()).collect::<Vec<_>>());
    let mx = mean(
        &last
            .iter()
            .map(|x| (inv * x.contact.moment).x.abs())
            .collect::<Vec<_>>(),
    );
    let expected = normal * 0.025 * 8f64.to_radians().cos();
    assert!(normal > 5.0, "pressing: {normal} N");
    assert!(
        (mx - expected).abs() < 0.05 * expected,
        "edge moment {mx} N·m, expected {expected} N·m (F · half-width)"
    );
}

#[test]
fn two_runs_are_bit_identical() {
    let p = plan("wipe_whiteboard");
    let a = tactus::runtime::run(&p, Default::default()).expect("run");
    let b = tactus::runtime::run(&p, Default::default()).expect("run");
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(a.to_string(), b.to_string());
}

#[test]
fn the_whiteboard_task_completes_with_the_eraser_on_the_board() {
    let p = plan("wipe_whiteboard");
    let summary = tactus::runtime::run(&p, Default::default()).expect("run");
    assert!(summary.ok(), "{summary}");
    let m = summary
        .steps
        .iter()
        .find_map(|s| s.metrics.as_ref())
        .expect("wipe metrics");
    assert_eq!(m.policy, tactus::plan::Policy::Case1);
    assert!(m.rms_error() < 0.1 * m.target(), "RMS force error {} N", m.rms_error());
    assert_eq!(m.contact_loss, 0.0);
    assert!(m.samples > 300, "the wipe must actually move ({} samples)", m.samples);
}

#[test]
fn nan_in_the_sensor_stops_the_arm_with_a_reason() {
    // A sensor offset of NaN poisons every reading: the sensor check stops the arm.
    let p = plan("wipe_whiteboard");
    let mut options = tactus::runtime::RunOptions::default();
    options.sim.sensor.offset[2] = f64::NAN;
    let summary = tactus::runtime::run(&p, options).expect("run");
    let stop = summary.stop.as_ref().expect("a protective stop");
    assert!(
        matches!(
            stop.reason,
            tactus::runtime::StopReason::SensorFault {
                fault: tactus::runtime::SensorFault::NonFinite
            }
        ),
        "{}",
        stop.reason
    );
    assert!(!summary.ok());
}

/// Counts what a run shows a recorder.
#[derive(Default)]
struct Tally {
    ticks: usize,
    last_time: f64,
    started: Vec<&'static str>,
    ended: usize,
    max_force_command: f64,
}

impl tactus::runtime::Recorder for Tally {
    fn tick(&mut self, r: &tactus::runtime::TickRecord) {
        assert!(r.time > self.last_time, "ticks arrive in time order");
        self.last_time = r.time;
        self.ticks += 1;
        self.max_force_command = self.max_force_command.max(r.force_command[2]);
    }
    fn event(&mut self, e: &tactus::runtime::RunEvent) {
        match e {
            tactus::runtime::RunEvent::StepStarted { command, .. } => self.started.push(command),
            tactus::runtime::RunEvent::StepEnded { .. } => self.ended += 1,
            tactus::runtime::RunEvent::Stopped(_) | tactus::runtime::RunEvent::Recovery { .. } => {}
        }
    }
}

#[test]
fn a_recorder_sees_every_tick_and_step_and_changes_nothing() {
    let p = plan("wipe_whiteboard");
    let plain = tactus::runtime::run(&p, Default::default()).expect("run");
    let mut tally = Tally::default();
    let mut session = tactus::runtime::Session::simulated(&p, Default::default()).expect("session");
    session.record_to(&mut tally);
    let recorded = session.run();
    assert_eq!(plain.to_string(), recorded.to_string(), "recording changed the run");
    assert_eq!(tally.ticks, (recorded.duration / 1e-3).round() as usize);
    assert_eq!(
        tally.started,
        [
            "move",
            "move linear",
            "zero sensor",
            "contact",
            "wipe",
            "retreat",
            "move"
        ]
    );
    assert_eq!(tally.ended, tally.started.len());
    assert!(
        (tally.max_force_command - 10.0).abs() < 2.0,
        "{}",
        tally.max_force_command
    );
}

#[test]
fn expect_statistics_compute_what_they_name() {
    // The whiteboard wipe's normal force swings around its 10 N target: its minimum is
    // below 11 N even though its maximum is above (the old summary reported the max).
    let text = std::fs::read_to_string(common::root().join("programs/wipe_whiteboard.tact")).expect("program")
        + "expect min force > 11 N, max force > 11 N, mean force > 9 N, final tilt < 1 deg, max moment < 10 Nm\n";
    let src = SourceFile::new("programs/wipe_whiteboard.tact", text);
    let loader = tactus::plan::FsLoader::new(common::root().join("programs"));
    let (plan, diags) = tactus::plan::compile(&src, &loader);
    assert!(diags.is_empty(), "{}", tactus::diag::render_all(&diags, &src));
    let summary = tactus::runtime::run(&plan.expect("plan"), Default::default()).expect("run");
    let m = summary
        .steps
        .iter()
        .find_map(|s| s.metrics.as_ref())
        .expect("wipe metrics");
    let e = &summary.expectations;
    let (min, max) = (m.force.min, m.force.max);
    assert!(min < 11.0 && max > 11.0, "force range {min}..{max} N");
    assert_eq!(e[2].measured, Some(min));
    assert!(!e[2].holds, "min force {min} N is not > 11 N");
    assert_eq!(e[3].measured, Some(max));
    assert!(e[3].holds);
    assert_eq!(e[4].measured, Some(m.mean_force()));
    assert_eq!(e[5].measured, Some(m.tilt.last));
    assert!(
        m.moment.count == m.samples && m.moment.max > 0.0,
        "the moment is measured"
    );
    assert_eq!(e[6].measured, Some(m.moment.max));
    assert!(!summary.ok());
}

#[test]
fn two_force_axes_report_each_axis_and_no_friction_ratio() {
    // Pressing 10 N into the board and 2 N along its x while sliding along y: the force
    // error is reported per axis, and "sensed friction" (tangential over normal) is not
    // defined with two force axes, so it is not printed.
    let p = exact_plan(
        "wipe in board { force x 2 N, z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, 0.0, 0) m; speed 0.05 m/s; accel 0.5 m/s^2 }\n",
    );
    let summary = tactus::runtime::run(&p, Default::default()).expect("run");
    let text = summary.to_string();
    let m = summary
        .steps
        .iter()
        .find_map(|s| s.metrics.as_ref())
        .expect("wipe metrics");
    assert_eq!(m.force_axes(), 2);
    assert!(m.axis_error[0].count > 0 && m.axis_error[2].count > 0 && m.axis_error[1].count == 0);
    assert!(text.contains("force error per axis: x RMS"), "{text}");
    assert!(text.contains("; z RMS"), "{text}");
    assert_eq!(m.friction_ratio(), None);
    assert!(!text.contains("sensed friction"), "{text}");
}

#[test]
fn a_stopped_step_reports_where_the_arm_stopped() {
    let p = plan("wipe_whiteboard");
    let options = tactus::runtime::RunOptions {
        policy: Some(tactus::plan::Policy::Case2),
        ..Default::default()
    };
    let summary = tactus::runtime::run(&p, options).expect("run");
    let stop = summary.stop.as_ref().expect("case 2 tips over");
    assert_eq!(stop.arm.q.len(), 6);
    let text = summary.to_string();
    assert!(text.contains("STOPPED: tilt limit"), "{text}");
    assert!(text.contains("stopped at joints ("), "{text}");
    // The statistics gathered up to the stop are still reported.
    let m = summary.steps.iter().find_map(|s| s.metrics.as_ref()).expect("metrics");
    assert!(m.samples > 0 && text.contains("policy case2"), "{text}");
}
