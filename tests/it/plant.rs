//! The plant seam: a script held in memory (its URDF too) is checked and run against a
//! hand-written plant — a three-axis gantry of point masses pressing a spring surface — with
//! no simulator and no file system involved. If the runtime reached past the `Plant` trait,
//! this would not compile or not run.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use nalgebra::{Rotation3, Vector3, Vector6};
use std::convert::Infallible;
use tactus::diag::SourceFile;
use tactus::plan::{MemoryLoader, Plan};
use tactus::plant::{ArmReading, Plant};
use tactus::robot::dynamics::{JointVector, GRAVITY};
use tactus::runtime::{RunOptions, Session, StepOutcome};

/// A Cartesian gantry (x, y, z prismatic), its flange turned to point the tool down.
const GANTRY_URDF: &str = r#"<?xml version="1.0"?>
<robot name="gantry">
  <link name="base_link"/>
  <joint name="x" type="prismatic">
    <parent link="base_link"/><child link="carriage_x"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="500" velocity="1"/>
    <dynamics damping="2"/>
  </joint>
  <link name="carriage_x"><inertial><mass value="3"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="y" type="prismatic">
    <parent link="carriage_x"/><child link="carriage_y"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="500" velocity="1"/>
    <dynamics damping="2"/>
  </joint>
  <link name="carriage_y"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="z" type="prismatic">
    <parent link="carriage_y"/><child link="quill"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="500" velocity="1"/>
    <dynamics damping="2"/>
  </joint>
  <link name="quill"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="flange" type="fixed">
    <parent link="quill"/><child link="tool0"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 0 0"/>
  </joint>
  <link name="tool0"/>
</robot>
"#;

/// The surface is the plane z = 0.5 m (world); the plate frame's z points down into it.
const SCRIPT: &str = r#"task "press and slide on a spring"
robot gantry from "gantry.urdf"
tool pad {
    mass 0.2 kg
    tcp (0, 0, 0.05) m
    shape box (0.05, 0.05, 0.02) m
}
frame plate at (0, 0, 0.5) m rpy (180, 0, 0) deg
friction 0.3
start joints (0, 0, -30) mm         // the pad 20 mm above the surface

zero sensor
contact in plate {
    approach +z speed 0.02 m/s
    until force z >= 5 N within 5 s
}
wipe in plate {
    force z 10 N
    path line to (0.1, 0, 0) m
    speed 0.05 m/s
    accel 0.5 m/s^2
}
"#;

/// Height of the surface and its stiffness, damping and friction.
const SURFACE_Z: f64 = 0.5;
const SURFACE_K: f64 = 2.0e4;
const SURFACE_C: f64 = 200.0;
const SURFACE_MU: f64 = 0.3;
/// Height of the TCP above the z joint's position: 0.3 + 0.3 − 0.05 m.
const TCP_AT_Q0: f64 = 0.55;

/// Three point masses on prismatic joints (the gantry's generalized inertia is diagonal),
/// integrated semi-implicitly at 1 kHz, pressing a spring-damper surface with Coulomb
/// friction. The wrist sensor reads the contact plus the pad's weight, tool frame.
pub(crate) struct Gantry {
    inertia: [f64; 3],
    damping: [f64; 3],
    /// Weight carried by each axis' drive: only z carries any.
    weight: [f64; 3],
    tool_mass: f64,
    q: Vector3<f64>,
    qd: Vector3<f64>,
    tau: Vector3<f64>,
    contact: Vector3<f64>,
    time: f64,
}

impl Gantry {
    pub(crate) fn new(plan: &Plan, q0: Vector3<f64>) -> Self {
        let m = &plan.robot.model;
        let body = |i: usize| m.joints[i].body.mass;
        let tool = plan.tool.mass;
        let moved = [
            body(0) + body(1) + body(2) + tool,
            body(1) + body(2) + tool,
            body(2) + tool,
        ];
        Gantry {
            inertia: [0, 1, 2].map(|i| moved[i] + m.joints[i].armature),
            damping: [0, 1, 2].map(|i| m.joints[i].damping),
            weight: [0.0, 0.0, -GRAVITY.z * moved[2]],
            tool_mass: tool,
            q: q0,
            qd: Vector3::zeros(),
            tau: Vector3::zeros(),
            contact: Vector3::zeros(),
            time: 0.0,
        }
    }

    /// Force of the surface on the pad, world.
    fn surface_force(&self) -> Vector3<f64> {
        let depth = SURFACE_Z - (TCP_AT_Q0 + self.q.z);
        if depth <= 0.0 {
            return Vector3::zeros();
        }
        let normal = (SURFACE_K * depth - SURFACE_C * self.qd.z).max(0.0);
        let v = Vector3::new(self.qd.x, self.qd.y, 0.0);
        // Coulomb friction, smoothed over 1 mm/s so that rest is well defined.
        let friction = -v * (SURFACE_MU * normal / (v.norm() + 1e-3));
        Vector3::new(friction.x, friction.y, normal)
    }
}

impl Plant for Gantry {
    type Error = Infallible;

    fn reading(&self) -> ArmReading {
        let mut q = JointVector::zeros();
        let mut qd = JointVector::zeros();
        for i in 0..3 {
            q[i] = self.q[i];
            qd[i] = self.qd[i];
        }
        // The sensor carries the contact and the pad's weight; tool frame = world turned
        // half a turn about x. The contact acts at the TCP, the weight along the tool axis:
        // no moment about the TCP.
        let tool_from_world = Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI).inverse();
        let f = tool_from_world * (self.contact + GRAVITY * self.tool_mass);
        ArmReading {
            q,
            qd,
            wrench: Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0),
            time: self.time,
        }
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn period(&self) -> f64 {
        1e-3
    }

    fn command(&mut self, tau: &JointVector) {
        self.tau = Vector3::new(tau[0], tau[1], tau[2]);
    }

    fn next_tick(&mut self) -> Result<(), Infallible> {
        let dt = self.period();
        self.contact = self.surface_force();
        for i in 0..3 {
            // Damping implicit, like the simulator's joints.
            let force = self.tau[i] - self.weight[i] + self.contact[i];
            self.qd[i] = (self.inertia[i] * self.qd[i] + dt * force) / (self.inertia[i] + dt * self.damping[i]);
            self.q[i] += dt * self.qd[i];
        }
        self.time += dt;
        Ok(())
    }
}

pub(crate) fn plan() -> Plan {
    let src = SourceFile::new("memory/press.tact", SCRIPT);
    let loader = MemoryLoader::new().with("gantry.urdf", GANTRY_URDF);
    let (plan, diags) = tactus::plan::compile(&src, &loader);
    assert!(diags.is_empty(), "{}", tactus::diag::render_all(&diags, &src));
    plan.expect("the in-memory script compiles")
}

#[test]
fn a_script_held_in_memory_checks_without_touching_the_disk() {
    let p = plan();
    assert_eq!(p.robot.model.dof(), 3);
    assert_eq!(p.robot.joints, ["x", "y", "z"]);
    // A URDF the loader does not have is a diagnostic naming the path, not an I/O panic.
    let src = SourceFile::new("memory/press.tact", SCRIPT);
    let (none, diags) = tactus::plan::compile(&src, &MemoryLoader::new());
    assert!(none.is_none());
    assert!(diags.iter().any(|d| d.message.contains("gantry.urdf")), "{diags:?}");
}

#[test]
fn a_hybrid_step_runs_against_a_hand_written_plant() {
    let p = plan();
    // The script's `start`: the pad 20 mm above the surface.
    assert_eq!(p.start.len(), 3);
    assert!(
        (p.start[2] + 0.03).abs() < 1e-12 && p.start[0] == 0.0 && p.start[1] == 0.0,
        "{:?}",
        p.start
    );
    let start = Vector3::from_column_slice(&p.start);
    let mut session = Session::new(&p, Gantry::new(&p, start), RunOptions::default());
    let result = session.steps(&p.steps);
    let reports = session.reports();
    assert!(result.is_ok(), "stopped: {result:?}\n{reports:?}");
    assert!(
        matches!(reports[1].outcome, StepOutcome::GuardFired(_)),
        "{:?}",
        reports[1]
    );
    let wipe = reports[2].metrics.as_ref().expect("the wipe's metrics");
    assert_eq!(reports[2].outcome, StepOutcome::Done);
    // The force loop holds 10 N on the spring while the path runs.
    assert!(
        (wipe.mean_force() - 10.0).abs() < 0.3,
        "mean normal force {} N",
        wipe.mean_force()
    );
    assert!(wipe.rms_error() < 1.0, "RMS force error {} N", wipe.rms_error());
    assert_eq!(wipe.contact_loss, 0.0);
    // A plant without an observer cannot tell corners; the summary says so.
    assert_eq!(wipe.min_corners, None);
    // The sensed friction is the surface's: tangential over normal, from the sensor.
    let mu = wipe.friction_ratio().expect("cruise samples");
    assert!((mu - SURFACE_MU).abs() < 0.03, "sensed μ {mu}");
    // The pad travelled the path: 0.1 m along x, and stayed on the surface.
    let end = session.plant().q;
    assert!((end.x - 0.1).abs() < 2e-3, "x = {} m", end.x);
    let depth = SURFACE_Z - (TCP_AT_Q0 + end.z);
    assert!((depth - 10.0 / SURFACE_K).abs() < 2e-4, "penetration {depth} m");
}
