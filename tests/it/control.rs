//! The patent's method (docs/method.md), tested against properties derived from its equations.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use nalgebra::{Isometry3, Matrix6, Rotation3, UnitQuaternion, Vector3, Vector6};
use tactus::control::force::ForceLoop;
use tactus::control::orientation::{decompose, order, recompose, separate};
use tactus::control::policy::{control_wrench, lambda_bar};
use tactus::control::{virtual_target, ArmState, ControlError, Controller, Target};
use tactus::plan::Gains;
use tactus::plan::{Policy, Switching};
use tactus::robot::dynamics::{JointVector, GRAVITY};
use tactus::robot::RobotModel;

fn rot(r: f64, p: f64, y: f64) -> Rotation3<f64> {
    Rotation3::from_euler_angles(r, p, y)
}

const PATTERNS: [[bool; 3]; 6] = [
    [true, false, false],
    [false, true, false],
    [false, false, true],
    [false, true, true],
    [true, false, true],
    [true, true, false],
];

#[test]
fn fig3_orders_follow_the_table() {
    // Fig. 3 table (docs/method.md §6): 100 → Rx Rz Ry, 010 → Ry Rx Rz, 001 → Rz Ry Rx,
    // 011 → Rx Rz Ry, 101 → Ry Rx Rz, 110 → Rz Ry Rx.
    let expected = [[0, 2, 1], [1, 0, 2], [2, 1, 0], [0, 2, 1], [1, 0, 2], [2, 1, 0]];
    for (p, e) in PATTERNS.iter().zip(expected) {
        assert_eq!(order(*p), e, "pattern {p:?}");
    }
}

#[test]
fn decomposition_round_trips_for_every_order() {
    for p in PATTERNS {
        let ord = order(p);
        for angles in [[0.3, -0.2, 0.5], [-1.0, 0.7, 2.0], [0.01, 0.0, -0.02]] {
            let r = recompose(angles, ord);
            let back = decompose(&r, ord);
            for k in 0..3 {
                assert!((back[k] - angles[k]).abs() < 1e-12, "{ord:?}: {back:?} vs {angles:?}");
            }
        }
    }
}

#[test]
fn fig3_patterns_replace_exactly_the_selected_angles() {
    let r_ref = rot(0.2, -0.1, 0.4);
    let r = rot(-0.3, 0.25, 0.1);
    assert!(
        (separate(&r_ref, &r, [false; 3], [0.0; 3]).matrix() - r_ref.matrix()).amax() < 1e-15,
        "000 gives R_ref"
    );
    assert!(
        (separate(&r_ref, &r, [true; 3], [0.0; 3]).matrix() - r.matrix()).amax() < 1e-15,
        "111 gives R"
    );
    for p in PATTERNS {
        let ord = order(p);
        let delta = [0.01, -0.02, 0.03];
        let out = decompose(&separate(&r_ref, &r, p, delta), ord);
        let (t, c) = (decompose(&r_ref, ord), decompose(&r, ord));
        for k in 0..3 {
            let axis = ord[k];
            let want = if p[axis] { c[k] + delta[axis] } else { t[k] };
            assert!((out[k] - want).abs() < 1e-12, "pattern {p:?}, factor {k}");
        }
    }
}

#[test]
fn eq4_takes_current_position_on_force_axes() {
    let s = Switching::from_selected([false, false, true], [true, true, false]);
    let p = virtual_target::position(&s, &Vector3::new(1.0, 2.0, 3.0), &Vector3::new(-1.0, -2.0, -3.0));
    assert_eq!(p, Vector3::new(1.0, 2.0, -3.0));
}

fn spd() -> Matrix6<f64> {
    let a = Matrix6::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.1 + if i == j { 2.0 } else { 0.0 });
    a * a.transpose()
}

#[test]
fn policies_reduce_to_motion_control_without_selection() {
    let lambda = spd();
    let s = Vector6::zeros();
    let (ffm, xdd, gamma) = (
        Vector6::repeat(3.0),
        Vector6::new(1.0, -2.0, 0.5, 0.1, 0.2, -0.3),
        Vector6::repeat(0.7),
    );
    let pure = lambda * xdd + gamma;
    for p in Policy::ALL {
        assert!(
            (control_wrench(p, &lambda, &s, &ffm, &xdd, &gamma).unwrap() - pure).amax() < 1e-12,
            "{p:?}"
        );
    }
}

#[test]
fn lambda_lambda_bar_is_a_projector_onto_the_constrained_subspace() {
    let lambda = spd();
    let s = Vector6::new(0.0, 0.0, 1.0, 1.0, 1.0, 0.0);
    let lb = lambda_bar(&lambda, &s).unwrap();
    let p = lambda * lb;
    assert!((p * p - p).amax() < 1e-12, "idempotent");
    assert!((lb * lambda * lb - lb).amax() < 1e-12);
    // Λ̄ (I − ΛΛ̄) = 0: the decoupled motion term does not reach the constrained subspace.
    assert!((lb * (Matrix6::identity() - p)).amax() < 1e-12);
    // Its range is spanned by Λ's constrained columns: P Λ S = Λ S.
    let sm = Matrix6::from_diagonal(&s);
    assert!((p * lambda * sm - lambda * sm).amax() < 1e-12);
}

/// A constrained block of Λ that cannot be inverted is reported, not replaced by zeros
/// (which would have silently dropped the force command of cases 2 and 4).
#[test]
fn a_singular_constrained_block_is_reported() {
    let mut lambda = spd();
    for i in 0..6 {
        lambda[(2, i)] = 0.0;
        lambda[(i, 2)] = 0.0;
    }
    let s = Vector6::new(0.0, 0.0, 1.0, 1.0, 1.0, 0.0);
    assert!(lambda_bar(&lambda, &s).is_none());
    let f = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
    let z = Vector6::zeros();
    for p in [Policy::Case2, Policy::Case3, Policy::Case4] {
        assert!(control_wrench(p, &lambda, &s, &f, &z, &z).is_none(), "{p:?}");
    }
    // Case 1 needs no Λ̄.
    assert!(control_wrench(Policy::Case1, &lambda, &s, &f, &z, &z).is_some());
}

#[test]
fn case1_motion_term_has_no_selected_component_and_conventional_has() {
    let lambda = spd();
    let s = Vector6::new(0.0, 0.0, 1.0, 1.0, 1.0, 0.0);
    let xdd_selected = Vector6::new(0.0, 0.0, 1.0, 0.5, -0.5, 0.0);
    let z = Vector6::zeros();
    for p in [Policy::Case1, Policy::Case2, Policy::Case3, Policy::Case4] {
        assert!(
            control_wrench(p, &lambda, &s, &z, &xdd_selected, &z).unwrap().amax() < 1e-12,
            "{p:?}"
        );
    }
    assert!(
        control_wrench(Policy::NoSeparation, &lambda, &s, &z, &xdd_selected, &z)
            .unwrap()
            .amax()
            > 0.1
    );
    // Cases 1 and 3 pass S F_fm through unchanged; 2 and 4 shape it by ΛΛ̄.
    let ffm = Vector6::new(5.0, 5.0, 10.0, 1.0, 1.0, 5.0);
    let sf = s.component_mul(&ffm);
    assert!((control_wrench(Policy::Case1, &lambda, &s, &ffm, &z, &z).unwrap() - sf).amax() < 1e-12);
    assert!((control_wrench(Policy::Case3, &lambda, &s, &ffm, &z, &z).unwrap() - sf).amax() < 1e-12);
    let shaped = lambda * lambda_bar(&lambda, &s).unwrap() * sf;
    assert!((control_wrench(Policy::Case4, &lambda, &s, &ffm, &z, &z).unwrap() - shaped).amax() < 1e-12);
}

fn controller() -> Controller {
    let model = RobotModel::from_urdf_file(&common::root().join("programs/robots/rpy6.urdf"), None).expect("urdf");
    let arm: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
    let damp: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
    Controller::new(model, Isometry3::translation(0.0, 0.0, 0.045), &arm, &damp)
}

fn state(q: [f64; 6]) -> ArmState {
    ArmState {
        q: JointVector::from_column_slice(&[q[0], q[1], q[2], q[3], q[4], q[5], 0.0]),
        qd: JointVector::zeros(),
    }
}

fn hold_target(c: &Controller, st: &ArmState, s: Switching) -> Target {
    let pose = c.model.tip_pose(st.q.as_slice()) * c.tool;
    Target {
        task_frame: UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        pose,
        velocity: Vector6::zeros(),
        acceleration: Vector6::zeros(),
        switching: s,
        wrench: Vector6::zeros(),
        friction: Vector6::zeros(),
    }
}

#[test]
fn holding_still_commands_exactly_gravity_compensation() {
    let mut c = controller();
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let t = hold_target(&c, &st, Switching::motion_only());
    let cmd = c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
    let f = c.model.frames(st.q.as_slice());
    let g = c.model.rnea(&f, &[0.0; 6], &[0.0; 6], &GRAVITY);
    for i in 0..6 {
        assert!(
            (cmd.tau[i] - g[i]).abs() < 1e-4 * (1.0 + g[i].abs()),
            "joint {i}: {} vs {}",
            cmd.tau[i],
            g[i]
        );
    }
    assert!(!cmd.any_saturated());
}

#[test]
fn bad_input_and_singularities_stop_with_a_reason() {
    let mut c = controller();
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let t = hold_target(&c, &st, Switching::motion_only());
    let nan = Vector6::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        c.tick(&st, &nan, &t, 1e-3),
        Err(ControlError::NonFinite { .. })
    ));
    let straight = state([0.0; 6]); // arm straight up: J4 and J6 aligned
    let t0 = hold_target(&c, &straight, Switching::motion_only());
    assert!(matches!(
        c.tick(&straight, &Vector6::zeros(), &t0, 1e-3),
        Err(ControlError::Singular { .. })
    ));
}

#[test]
fn effort_saturation_is_reported() {
    let mut c = controller();
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let mut t = hold_target(&c, &st, Switching::from_selected([false, false, true], [false; 3]));
    t.wrench[2] = 5000.0;
    let cmd = c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
    assert!(cmd.any_saturated());
    for i in 0..6 {
        assert!(cmd.tau[i].abs() <= c.effort[i] + 1e-12);
    }
}

#[test]
fn force_loop_integral_raises_the_command_on_a_shortfall_and_only_on_selected_axes() {
    use tactus::plan::ForceLoop as Kind;
    let gains = Gains {
        force_loop: Kind::Literal,
        ..Gains::default()
    };
    let s = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let f_ref = Vector6::new(3.0, 0.0, 10.0, 0.0, 0.0, 0.0);
    let mut fl = ForceLoop::default();
    let mut last = 0.0;
    for k in 1..=100 {
        let out = fl.update(
            &f_ref,
            &Vector6::new(0.0, 0.0, 8.0, 0.0, 0.0, 0.0),
            &s,
            &Vector6::zeros(),
            &gains,
            1e-3,
        );
        // F_fm = F_ref + K_fm ∫ (F_ref − F) dt: grows by K_fm · 2 N · dt each step.
        assert!((out[2] - (10.0 + gains.force_integral * 2.0 * 1e-3 * k as f64)).abs() < 1e-12);
        assert_eq!(out[0], 0.0, "unselected axes carry no force command");
        last = out[2];
    }
    assert!(last > 10.0);
    // The damped loop subtracts D_f Ẋ on the force axes.
    let mut fl = ForceLoop::default();
    let out = fl.update(
        &f_ref,
        &f_ref,
        &s,
        &Vector6::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
        &Gains::default(),
        1e-3,
    );
    assert!((out[2] - (10.0 - Gains::default().force_damping[2] * 0.1)).abs() < 1e-12);
}

/// `K_fm` is per second: the same error for the same time gives the same command at 1 kHz
/// and at 4 kHz (it did not while the integral counted ticks).
#[test]
fn the_force_integral_does_not_depend_on_the_control_rate() {
    let gains = Gains::default();
    let s = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let f_ref = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
    let measured = Vector6::new(0.0, 0.0, 9.0, 0.0, 0.0, 0.0);
    let after = |rate: usize| {
        let mut fl = ForceLoop::default();
        let mut out = Vector6::zeros();
        for _ in 0..rate / 2 {
            out = fl.update(&f_ref, &measured, &s, &Vector6::zeros(), &gains, 1.0 / rate as f64);
        }
        out[2]
    };
    let (slow, fast) = (after(1000), after(4000));
    // Half a second of a 1 N shortfall: K_fm · 1 N · 0.5 s more than the target.
    assert!((slow - (10.0 + gains.force_integral * 0.5)).abs() < 1e-9, "{slow}");
    assert!((slow - fast).abs() < 1e-9, "1 kHz {slow} N, 4 kHz {fast} N");
}

#[test]
fn impedance_loop_pulls_towards_the_target_on_motion_axes_only() {
    let mut c = controller();
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let s = Switching::from_selected([false, false, true], [true, true, false]);
    let hold = hold_target(&c, &st, s);
    let base = c.tick(&st, &Vector6::zeros(), &hold, 1e-3).expect("tick").wrench;
    // Target 1 cm away along the task frame's y (motion axis) and z (force axis).
    let mut t = hold;
    let offset = t.task_frame * Vector3::new(0.0, 0.01, 0.01);
    t.pose.translation.vector += offset;
    c.reset();
    let cmd = c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
    let dw = cmd.wrench - base;
    assert!(dw[1] > 1.0, "pulls along y: {dw}");
    // eq. (4): the virtual target keeps the current position along the force axis z.
    let vt = hold.task_frame.inverse() * (cmd.virtual_pose.translation.vector - cmd.pose.translation.vector);
    assert!(vt.z.abs() < 1e-12 && (vt.y - 0.01).abs() < 1e-12, "{vt}");
}

/// A pressing target 1 cm off on the motion axes, moving, with a 10 N force target.
fn pressing_target(c: &Controller, st: &ArmState, offset: f64) -> Target {
    let mut t = hold_target(
        c,
        st,
        Switching::from_selected([false, false, true], [true, true, false]),
    );
    t.pose.translation.vector += Vector3::new(0.0, offset, 0.0);
    t.velocity = Vector6::new(0.0, 0.1, 0.0, 0.0, 0.0, 0.0);
    t.wrench = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
    t
}

fn moving_state() -> ArmState {
    let mut st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    st.qd = JointVector::from_column_slice(&[0.1, -0.2, 0.15, 0.05, 0.1, -0.1, 0.0]);
    st
}

#[test]
fn case1_is_khatibs_operational_space_hybrid_law() {
    // Khatib (1987): F = Λ(I−S) Ẍ* + S F_fm + μ + p, with p = J̄ᵀ g, μ = J̄ᵀ (C q̇ + D q̇) − Λ J̇ q̇
    // and J̄ = M⁻¹ Jᵀ Λ the dynamically consistent inverse — computed here from the model's
    // pieces, not from the controller.
    let mut c = controller();
    let st = moving_state();
    let t = pressing_target(&c, &st, 0.01);
    let cmd = c
        .tick(&st, &Vector6::new(0.0, 0.0, 9.0, 0.0, 0.0, 0.0), &t, 1e-3)
        .expect("tick");
    let n = 6;
    let q = st.q.as_slice();
    let qd = st.qd.as_slice();
    let f = c.model.frames(q);
    let (jac, pose) = c.model.jacobian(&f, &c.tool);
    let mut m = c.model.crba(&f);
    for i in 0..n {
        m[(i, i)] += c.armature[i];
    }
    let m = m.fixed_view::<6, 6>(0, 0).into_owned();
    let rt = {
        let r = t.task_frame.to_rotation_matrix().transpose();
        let mut rt = Matrix6::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
        rt.fixed_view_mut::<3, 3>(3, 3).copy_from(r.matrix());
        rt
    };
    let j = rt * jac.fixed_view::<6, 6>(0, 0).into_owned();
    let m_inv = m.try_inverse().expect("M invertible");
    let lambda = (j * m_inv * j.transpose()).try_inverse().expect("Λ");
    let j_bar = m_inv * j.transpose() * lambda;
    let g = c.model.rnea(&f, &[0.0; 6], &[0.0; 6], &GRAVITY);
    let cqd = c.model.rnea(&f, qd, &[0.0; 6], &Vector3::zeros());
    let mut h = nalgebra::Vector6::zeros();
    for i in 0..n {
        h[i] = g[i] + cqd[i] + c.joint_damping[i] * qd[i];
    }
    let jdot_qd = rt * c.model.bias_acceleration(&f, qd, &pose.translation.vector);
    let mu_p = j_bar.transpose() * h - lambda * jdot_qd;
    let s = Vector6::new(0.0, 0.0, 1.0, 1.0, 1.0, 0.0);
    let free = Vector6::repeat(1.0) - s;
    let khatib = lambda * free.component_mul(&cmd.xdd_po) + cmd.force_command + mu_p;
    let diff = (khatib - cmd.wrench).amax();
    assert!(
        diff < 1e-6 * (1.0 + khatib.amax()),
        "case 1 {:?} vs Khatib {:?}",
        cmd.wrench,
        khatib
    );
}

#[test]
fn joint_hybrid_servos_to_the_iks_joint_targets_and_reports_non_convergence() {
    let st = moving_state();
    let mut torques = Vec::new();
    for offset in [0.0, 0.01] {
        let mut c = controller();
        c.set_policy(Policy::JointHybrid);
        let t = pressing_target(&c, &st, offset);
        let cmd = c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
        assert!(cmd.ik_residual < 1e-9, "IK residual {}", cmd.ik_residual);
        // The IK's joint target reaches the virtual target (eq. 6, used for real).
        let reached = c.model.tip_pose(cmd.virtual_q.as_slice()) * c.tool;
        assert!((reached.translation.vector - cmd.virtual_pose.translation.vector).norm() < 1e-8);
        torques.push(cmd.tau);
    }
    // Moving the target moves the IK's joint target, and with it the torque.
    assert!((torques[0] - torques[1]).amax() > 1.0, "{:?}", torques);
    // A target far out of reach: the IK does not converge and the controller says so.
    let mut c = controller();
    c.set_policy(Policy::JointHybrid);
    let mut t = pressing_target(&c, &st, 0.0);
    t.pose.translation.vector += Vector3::new(0.0, 3.0, 0.0); // along a motion axis
    assert!(matches!(
        c.tick(&st, &Vector6::zeros(), &t, 1e-3),
        Err(ControlError::IkNotConverged { .. })
    ));
}

#[test]
fn raibert_craig_at_rest_on_target_commands_the_force_through_jt_plus_gravity() {
    let mut c = controller();
    c.set_policy(Policy::RaibertCraig);
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let mut t = pressing_target(&c, &st, 0.0);
    t.velocity = Vector6::zeros();
    let cmd = c
        .tick(&st, &Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0), &t, 1e-3)
        .expect("tick");
    let f = c.model.frames(st.q.as_slice());
    let (jac, _) = c.model.jacobian(&f, &c.tool);
    let g = c.model.rnea(&f, &[0.0; 6], &[0.0; 6], &GRAVITY);
    let rt_w = t.task_frame * Vector3::new(0.0, 0.0, cmd.force_command[2]);
    let expected = jac.transpose() * Vector6::new(rt_w.x, rt_w.y, rt_w.z, 0.0, 0.0, 0.0) + g;
    assert!((cmd.tau - expected).amax() < 1e-6, "{:?} vs {:?}", cmd.tau, expected);
    // `conventional` in a script names this law.
    assert_eq!(Policy::from_name("conventional"), Some(Policy::RaibertCraig));
}

#[test]
fn a_non_finite_torque_is_a_stop_not_a_command() {
    let mut c = controller();
    c.gains.inertia[1] = 0.0; // Ẍ_po = K e / 0
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let t = pressing_target(&c, &st, 0.01);
    assert!(matches!(
        c.tick(&st, &Vector6::zeros(), &t, 1e-3),
        Err(ControlError::NonFinite { what }) if what.contains("torque")
    ));
}

#[test]
fn the_force_integral_does_not_wind_up() {
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    // The tool presses nothing (measured zero): the integral grows only up to its bound.
    let mut c = controller();
    let t = pressing_target(&c, &st, 0.0);
    for _ in 0..200_000 {
        c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
    }
    let share = c.force_loop.integral[2] * c.gains.force_integral;
    let bound = 10.0 + tactus::control::force::WINDUP_MARGIN;
    assert!(
        (share - bound).abs() < 1e-9,
        "integral share {share} N, bound {bound} N"
    );
    // While the actuators saturate, the integral is frozen.
    let mut c = controller();
    c.effort = JointVector::repeat(1e-3);
    let t = pressing_target(&c, &st, 0.0);
    c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
    let after_first = c.force_loop.integral;
    for _ in 0..100 {
        let cmd = c.tick(&st, &Vector6::zeros(), &t, 1e-3).expect("tick");
        assert!(cmd.any_saturated());
    }
    assert_eq!(c.force_loop.integral, after_first, "the integral moved while saturated");
}

/// `F̂_d` with a fixed μ is μ times the *measured* normal load, along the sliding
/// direction, one magnitude for however many force axes (it was μ Σ|F_ref,i|).
#[test]
fn friction_compensation_uses_the_measured_normal_force_along_the_sliding_direction() {
    use tactus::control::friction::compensation;
    use tactus::plan::FrictionModel;
    let mu = 0.35;
    let fixed = FrictionModel::Fixed { mu };
    // Wiping: force on z, sliding along y.
    let s = Switching::from_selected([false, false, true], [true, true, false]);
    let measured = Vector6::new(0.4, -3.0, 12.0, 0.0, 0.0, 0.0);
    let y = Vector3::y();
    let f = compensation(fixed, &s, &measured, &y, 0.5);
    assert!(
        (f - Vector6::new(0.0, mu * 12.0, 0.0, 0.0, 0.0, 0.0)).amax() < 1e-12,
        "{f}"
    );
    // Nothing while the tool does not slide, nor when it is lifted off.
    assert_eq!(compensation(fixed, &s, &measured, &y, 0.0), Vector6::zeros());
    let lifted = Vector6::zeros();
    assert_eq!(compensation(fixed, &s, &lifted, &y, 0.5), Vector6::zeros());
    // A tangent with a component on the force axis slides only along the motion axes.
    let slanted = Vector3::new(0.0, 0.6, 0.8);
    let f = compensation(fixed, &s, &measured, &slanted, 0.5);
    assert!(
        (f - Vector6::new(0.0, mu * 12.0, 0.0, 0.0, 0.0, 0.0)).amax() < 1e-12,
        "{f}"
    );
    // An edge: force on y and z, sliding along x; the normal load is ‖(F_y, F_z)‖, once.
    let edge = Switching::from_selected([false, true, true], [false, false, false]);
    let load = Vector6::new(1.0, 3.0, 4.0, 0.0, 0.0, 0.0);
    let f = compensation(fixed, &edge, &load, &Vector3::x(), 0.2);
    assert!((f[0] - mu * 5.0).abs() < 1e-12, "{f}");
    // Sensed: the measured force along the sliding direction.
    let f = compensation(FrictionModel::Sensor, &s, &measured, &y, 0.5);
    assert!((f - Vector6::new(0.0, 3.0, 0.0, 0.0, 0.0, 0.0)).amax() < 1e-12, "{f}");
}

/// The law adds `F̂_d` exactly once: the control wrench with friction minus the one without
/// is `F̂_d`, for every task-space policy.
#[test]
fn friction_compensation_is_added_once() {
    let st = state([0.2, 0.7, 1.48, 0.1, -0.61, 0.3]);
    let measured = Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0);
    for policy in [
        Policy::Case1,
        Policy::Case2,
        Policy::Case3,
        Policy::Case4,
        Policy::RaibertCraig,
    ] {
        let run = |friction: Vector6<f64>| {
            let mut c = controller();
            c.set_policy(policy);
            let mut t = pressing_target(&c, &st, 0.0);
            t.friction = friction;
            c.tick(&st, &measured, &t, 1e-3).expect("tick").wrench
        };
        let f_d = Vector6::new(0.0, 3.5, 0.0, 0.0, 0.0, 0.0);
        let diff = run(f_d) - run(Vector6::zeros());
        assert!((diff - f_d).amax() < 1e-9, "{policy:?}: {diff}");
    }
}

/// Every free motion runs the same law whatever the policy (docs/method.md §11.6, "Free
/// motion is the same for every policy"): `--policy conventional` on the deburring program
/// once saturated `joint6` in its first `move linear`, before any contact. Now its free
/// steps end where case 1's do, bit for bit, and the run reaches the edge.
#[test]
fn free_motion_is_the_same_under_every_policy() {
    use tactus::plan::{Policy, StepKind};
    use tactus::runtime::{Recorder, RunEvent, RunOptions, Session, TickRecord};
    #[derive(Default)]
    struct Ends(Vec<(usize, Vec<f64>)>);
    impl Recorder for Ends {
        fn tick(&mut self, r: &TickRecord) {
            match self.0.last_mut() {
                Some((step, q)) if *step == r.step => *q = r.q.as_slice().to_vec(),
                _ => self.0.push((r.step, r.q.as_slice().to_vec())),
            }
        }
        fn event(&mut self, _: &RunEvent) {}
    }
    let plan = crate::common::program_plan("deburr_edge");
    let first_hybrid = plan
        .steps
        .iter()
        .position(|s| matches!(s.kind, StepKind::Hybrid(_)))
        .expect("a hybrid step");
    let ends = |policy: Policy| {
        let mut ends = Ends::default();
        let options = RunOptions {
            policy: Some(policy),
            ..Default::default()
        };
        let mut session = Session::simulated(&plan, options).expect("session");
        session.record_to(&mut ends);
        let steps = &plan.steps[..first_hybrid];
        let result = session.steps(steps);
        drop(session);
        assert!(result.is_ok(), "{policy:?}: {:?}", result.err());
        ends.0
    };
    let case1 = ends(Policy::Case1);
    for policy in [
        Policy::RaibertCraig,
        Policy::JointHybrid,
        Policy::JointPd,
        Policy::Case2,
    ] {
        assert_eq!(ends(policy), case1, "{policy:?}");
    }
}
