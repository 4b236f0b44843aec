//! Robust defaults for heavy tools (issue 12, item 9): a 2 kg or 3 kg pad on a soft felt
//! under moment control presses and wipes instead of diverging at touchdown, with the
//! defaults the tool implies (docs/method.md §11.13); the bundled tools keep theirs; and a
//! stop on a force or moment limit names the axis that carried it.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::{render_all, SourceFile};
use tactus::plan::{Gains, Plan, StepKind};
use tactus::runtime::StopReason;

/// The whiteboard scene with a pad of `mass` on a felt of `stiffness` and `damping`,
/// wiping 0.4 m with the moments about x and y controlled to zero.
fn pad_plan(mass: f64, stiffness: f64, damping: f64) -> Plan {
    let text = format!(
        r#"task "heavy pad"
robot rpy6 from "robots/rpy6.urdf"
tool pad {{ mass {mass} kg; tcp (0, 0, 0.06) m; shape box (0.15, 0.15, 0.04) m; compliance stiffness {stiffness} N/m damping {damping} Ns/m }}
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
workpiece whiteboard box (0.9, 1.2, 0.02) m at board {{ friction 0.35 }}
home = joints (0, 40, 85, 0, -35, 0) deg
start = pose in board (0, -0.30, -0.05) m
move to home speed 30 deg/s
move linear to start speed 0.25 m/s
zero sensor
contact in board {{ approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }}
wipe in board {{ force z 10 N; moment x 0 Nm, y 0 Nm; path line to (0, 0.1, 0) m; speed 0.1 m/s }}
"#
    );
    let src = SourceFile::new("heavy.tact", text);
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    assert!(diags.is_empty(), "{}", render_all(&diags, &src));
    plan.unwrap()
}

fn wipe_gains(plan: &Plan) -> Gains {
    plan.steps
        .iter()
        .find_map(|s| match &s.kind {
            StepKind::Hybrid(h) => Some(h.gains),
            _ => None,
        })
        .unwrap()
}

/// Before: a 2 kg pad on 3000 N/m stopped 0.1 s into the wipe (force limit 100 N,
/// 101.7 N), a 3 kg pad whatever its rotational damping — the force ramp started from the
/// touchdown's impact spike (about m v / dt) and the moment loop's 1 N·m·s/rad was too
/// little for the pad's inertia on a soft felt.
#[test]
fn a_heavy_pad_on_a_soft_felt_wipes_under_moment_control() {
    for (mass, stiffness, damping) in [(2.0, 3000.0, 100.0), (3.0, 3000.0, 95.0)] {
        let plan = pad_plan(mass, stiffness, damping);
        let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
        assert!(summary.ok(), "{mass} kg on {stiffness} N/m:\n{summary}");
        let m = summary.steps[4].metrics.as_ref().unwrap();
        assert!(m.rms_error() < 0.5, "{summary}");
        assert!(m.peak_tilt().to_degrees() < 1.0, "{summary}");
        assert_eq!(m.contact_loss, 0.0, "{summary}");
    }
}

/// The rule: the rotational `D_f` grows with the tool's inertia about the TCP and the
/// felt's softness, never below the default; the translational gains stay.
#[test]
fn the_default_moment_damping_follows_the_tool() {
    let base = Gains::default();
    let heavy = wipe_gains(&pad_plan(2.0, 3000.0, 100.0));
    let tool = pad_plan(2.0, 3000.0, 100.0).tool;
    // J = m (a² + c²)/12 + m (c/2)² for the 0.15 × 0.15 × 0.04 m pad.
    let j = 2.0 * (0.15f64.powi(2) + 0.04f64.powi(2)) / 12.0 + 2.0 * 0.02f64.powi(2);
    assert!((tool.tilt_inertia() - j).abs() < 1e-12);
    let expected = j / tactus::plan::MOMENT_DAMPING_INERTIA * (20000.0f64 / 3000.0).sqrt();
    assert!(
        (heavy.force_damping[3] - expected).abs() < 1e-9,
        "{:?}",
        heavy.force_damping
    );
    assert_eq!(heavy.force_damping[3], heavy.force_damping[5]);
    assert_eq!(heavy.force_damping[..3], base.force_damping[..3]);
    assert_eq!((heavy.stiffness, heavy.damping), (base.stiffness, base.damping));
    // Softer felt, more damping; a stiffer or lighter one never below the default.
    assert!(wipe_gains(&pad_plan(2.0, 1500.0, 100.0)).force_damping[3] > heavy.force_damping[3]);
    assert_eq!(wipe_gains(&pad_plan(0.2, 50000.0, 100.0)).force_damping[3], 1.0);
    // The bundled tools keep the default: their results do not change.
    for name in ["wipe_whiteboard", "grind_plate", "deburr_edge"] {
        let plan = common::program_plan(name);
        assert_eq!(plan.tool.moment_damping_scale(), 1.0, "{name}");
    }
}

/// A limit stop says which axis carried it: the whiteboard wipe pressing 10 N along the
/// board's normal z with `limit force 9 N`, and the tilt of a tipping eraser.
#[test]
fn a_limit_stop_names_the_axis() {
    let mut plan = common::program_plan("wipe_whiteboard");
    for s in &mut plan.steps {
        if let StepKind::Hybrid(h) = &mut s.kind {
            h.limits.force = 9.0;
        }
    }
    let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
    let stop = summary.stop.as_ref().expect("the force limit");
    let StopReason::ForceLimit { axis, .. } = stop.reason else {
        panic!("{}", stop.reason)
    };
    assert_eq!(axis, 'z');
    assert!(stop.reason.to_string().contains("mostly along z"), "{}", stop.reason);
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(json["stop"]["reason"]["axis"], "z", "{json}");

    // Case 2 tips the eraser over about the board's x: the wipe slides along y, and the
    // friction's moment turns it about x.
    let options = tactus::runtime::RunOptions {
        policy: Some(tactus::plan::Policy::Case2),
        ..Default::default()
    };
    let summary = tactus::runtime::run(&common::program_plan("wipe_whiteboard"), options).expect("run");
    let stop = summary.stop.as_ref().expect("case 2 tips over");
    assert!(
        matches!(stop.reason, StopReason::TiltLimit { axis: 'x', .. }),
        "{}",
        stop.reason
    );
    assert!(stop.reason.to_string().contains("° about x)"), "{}", stop.reason);
}
