//! Stage: the simulated world (rapier3d-f64, single-threaded, fixed dt, deterministic).
//!
//! The arm is a reduced-coordinate multibody built from the same [`RobotModel`] the
//! controller uses (link frames, masses, inertias, armature, damping): one source of truth.
//! The tool is a collider on the last link with the tool's mass; workpieces are fixed
//! colliders at their *actual* pose (the plan's deviation), which the controller never sees.
//! Joint torques are the only command. The F/T sensor sums the solver's contact impulses.

mod build;
pub mod clearance;
mod convert;
pub mod fault;
mod inspect;
mod rim;
mod seams;
pub mod sensor;
mod snapshot;

pub use crate::plant::ContactReading;
use crate::plant::{ArmReading, Observer, Plant};
use crate::robot::dynamics::{JointVector, MAX_DOF};
use crate::robot::{JointKind, RobotModel};
pub use clearance::tool_clearance;
use convert::*;
pub use inspect::{ColliderView, Owner};
use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::prelude::*;
pub use sensor::SensorConfig;
use thiserror::Error;

/// Simulation settings; the defaults are what the benchmarks and tests use.
#[derive(Clone, Copy, Debug)]
pub struct SimConfig {
    /// Time step, s (1 kHz, the controller's tick).
    pub dt: f64,
    /// Solver iterations (1 gives the same closed-loop force signal as 4 on this scene, about 3× faster).
    pub solver_iterations: usize,
    pub stabilization_iterations: usize,
    /// rapier's continuous collision detection (its default, one CCD substep). Off
    /// (`max_ccd_substeps = 0`) skips its per-step pass over the bodies; measured by
    /// `tactus bench sim`, not used by any run (docs/performance.md, "Physics").
    pub ccd: bool,
    /// Contact softness (rapier scales it by each contact's effective mass): natural
    /// frequency, Hz, and damping ratio. Default 30 Hz (rapier's own frequency) with ζ = 1
    /// (rapier's ζ = 10 is heavily overdamped and lets a rigid face ride on one edge).
    pub contact_hz: f64,
    pub contact_damping_ratio: f64,
    /// Model the felt's tilt compliance (two more joints, about 35 % slower) besides its
    /// normal compliance.
    pub tilt_compliance: bool,
    /// Solve friction in the penetration-correcting pass too (rapier's default: no).
    pub friction_in_bias_pass: bool,
    /// Collide with a mesh workpiece's collision mesh, its flat faces re-triangulated from
    /// their outlines (`geometry::collision`), as the checker's E076 sweep does; off only
    /// to measure or test the tessellation as loaded (`tactus bench sim`'s "as loaded" line).
    pub merge_flat_regions: bool,
    /// A smaller prediction distance for tool–mesh pairs only, m (`None`: rapier's own,
    /// 20 mm, as for every other pair). parry computes a manifold for every triangle within
    /// it of the tool's bounding box; measured by `tactus bench sim`, not used by any run.
    pub mesh_prediction_distance: Option<f64>,
    pub sensor: SensorConfig,
    /// Faults to inject (none by default): see [`fault`].
    pub faults: fault::FaultPlan,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt: 1e-3,
            solver_iterations: 1,
            stabilization_iterations: 1,
            ccd: true,
            friction_in_bias_pass: false,
            merge_flat_regions: true,
            mesh_prediction_distance: None,
            contact_hz: 30.0,
            contact_damping_ratio: 1.0,
            tilt_compliance: false,
            sensor: SensorConfig::default(),
            faults: fault::FaultPlan::default(),
        }
    }
}

#[derive(Debug, Error, PartialEq)]
pub enum SimError {
    #[error("the simulation diverged (non-finite joint state at t = {time:.3} s)")]
    Diverged { time: f64 },
    #[error("the arm has no movable joint")]
    NoJoints,
    #[error("the arm has {dof} joints; the simulator handles at most {MAX_DOF}")]
    TooManyJoints { dof: usize },
}

/// The rapier world with the arm, tool and workpieces.
pub struct World {
    physics: PhysicsWorld,
    model: RobotModel,
    /// Rigid body of each joint's link (index = joint index); `base` is the fixed root.
    links: Vec<RigidBodyHandle>,
    base: RigidBodyHandle,
    joint: MultibodyJointHandle,
    /// Offset into the multibody's generalized coordinates of each joint.
    dof_index: Vec<usize>,
    tool: ColliderHandle,
    tool_body: RigidBodyHandle,
    /// Each workpiece's collider with its nominal and actual surface frame.
    workpieces: Vec<(ColliderHandle, Isometry3<f64>, Isometry3<f64>)>,
    /// TCP relative to the tip link.
    tcp: Isometry3<f64>,
    tool_mass: f64,
    /// Tool centre of mass in the tool body's frame.
    tool_com_in_tool: Vector3<f64>,
    tau: JointVector,
    time: f64,
    sensor: sensor::Sensor,
    /// The sensor measures the transmitted wrench ([`SensorConfig::transmission`]).
    sensor_transmission: bool,
    contact: ContactReading,
    /// The tool body's principal inertia about its centre of mass (its own axes), and its
    /// velocity (centre of mass, world) after the last step: for the transmitted wrench.
    tool_inertia: Vector3<f64>,
    tool_velocity: Option<(Vector3<f64>, Vector3<f64>)>,
    faults: fault::FaultPlan,
    sensor_faults: fault::SensorFaults,
    /// The reading delivered to the controller (the sensor's, after any fault).
    wrench: nalgebra::Vector6<f64>,
    /// Joint positions and velocities, read from the multibody once after each change
    /// (step, teleport) instead of on every [`Plant::reading`]: a tick reads them ten times.
    state: (JointVector, JointVector),
}

impl World {
    fn set_armature_and_damping(&mut self) {
        let Some((mb, _)) = self.physics.multibody_joints.get_mut(self.joint) else {
            return;
        };
        for (i, j) in self.model.joints.iter().enumerate() {
            let k = self.dof_index[i];
            mb.armature_mut()[k] = j.armature;
            mb.damping_mut()[k] = j.damping;
        }
    }

    /// Put the arm at `q` at rest (rapier: displacements, zero velocity, forward
    /// kinematics, then rigid-body poses).
    pub fn teleport(&mut self, q: &[f64]) {
        let Some((mb, _)) = self.physics.multibody_joints.get_mut(self.joint) else {
            return;
        };
        let current = joint_positions(mb, &self.model, &self.dof_index);
        let mut disp = vec![0.0; mb.ndofs()];
        for i in 0..self.model.dof() {
            disp[self.dof_index[i]] = q[i] - current[i];
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&self.physics.bodies, true);
        mb.update_rigid_bodies(&mut self.physics.bodies, true);
        self.tool_velocity = None;
        self.state = self.read_joint_state();
    }

    /// The joint state as of the last step or teleport.
    fn joint_state(&self) -> (JointVector, JointVector) {
        self.state
    }

    /// Joint state read from the multibody.
    fn read_joint_state(&self) -> (JointVector, JointVector) {
        let mut q = JointVector::zeros();
        let mut qd = JointVector::zeros();
        if let Some((mb, _)) = self.physics.multibody_joints.get(self.joint) {
            let pos = joint_positions(mb, &self.model, &self.dof_index);
            let vel = mb.generalized_velocity();
            for i in 0..self.model.dof() {
                q[i] = pos[i];
                qd[i] = vel[self.dof_index[i]];
            }
        }
        (q, qd)
    }

    /// The tool face (TCP of the compliant tool body) as it really is, world.
    fn face_pose(&self) -> Isometry3<f64> {
        pose_from_glam(self.physics.bodies[self.tool_body].position())
    }

    /// The nominal TCP (rigidly on the flange) from rapier's own link poses.
    pub fn tcp_pose_from_rapier(&self) -> Isometry3<f64> {
        let last = self.links[self.links.len() - 1];
        pose_from_glam(self.physics.bodies[last].position()) * self.model.tip_offset * self.tcp
    }

    /// Sum the solver's impulses over the tool–workpiece contacts of the last step:
    /// the wrench the workpieces exert on the tool, world axes, moment about the TCP.
    fn contact_wrench(&self) -> ContactReading {
        let dt = self.physics.integration_parameters.dt;
        let tcp = self.tcp_pose_from_rapier().translation.vector;
        let face = self.face_pose();
        let mut out = ContactReading::default();
        // Moments about the nominal TCP on the flange, where the sensor's frame is.
        for (wp, _, _) in &self.workpieces {
            let Some(pair) = self.physics.narrow_phase.contact_pair(self.tool, *wp) else {
                continue;
            };
            let tool_is_first = pair.collider1 == self.tool;
            let c1 = &self.physics.colliders[pair.collider1];
            for m in pair.solver_manifolds() {
                // Force on collider 1 points along −normal (rapier's convention); the
                // friction impulses are along rapier's deterministic tangent basis of it.
                let dir1 = vec_from_glam(-m.data.normal);
                let (t1, t2) = sensor::rapier_tangents(&dir1);
                // Only the points the solver solved this step (at most four per manifold,
                // `data.solver_contacts`): a composite shape's contact clusters (a mesh
                // workpiece) also hold points left out of the constraints that still carry
                // warm-start impulses moved over from the last step, which were never applied.
                // Summing those read a seam-riddled wrench on a finely tessellated face
                // (tests/mesh.rs: μ 0.17 sensed for 0.35, and a tilt stop).
                let solved = m.data.solver_contacts.iter().map(|c| c.contact_indices()[0] as usize);
                for p in solved.filter_map(|i| m.points.get(i)) {
                    let impulse =
                        dir1 * p.data.impulse + t1 * p.data.tangent_impulse[0] + t2 * p.data.tangent_impulse[1];
                    if impulse.norm_squared() == 0.0 {
                        continue;
                    }
                    let f1 = impulse / dt;
                    let f = if tool_is_first { f1 } else { -f1 };
                    let at = vec_from_glam(c1.position().transform_point(p.local_p1));
                    out.force += f;
                    out.moment += (at - tcp).cross(&f);
                    out.points += 1;
                    out.corners |=
                        ContactReading::quadrant(&face.inverse_transform_point(&nalgebra::Point3::from(at)).coords);
                }
            }
        }
        out
    }
}

impl World {
    /// Faults on the scene itself: a vanished workpiece stops colliding.
    fn apply_scene_faults(&mut self) {
        let vanished = self
            .faults
            .active(self.time)
            .any(|f| matches!(f.kind, fault::FaultKind::WorkpieceVanishes));
        if vanished {
            for (wp, _, _) in &self.workpieces {
                if let Some(c) = self.physics.colliders.get_mut(*wp) {
                    c.set_enabled(false);
                }
            }
        }
    }

    /// The tool body's `(m a, I α + ω × I ω)` over the last step (world, about its centre
    /// of mass), from its velocity change; `None` on the first step. rapier integrates
    /// `m Δv = (ΣF) dt`, so this is exactly the wrench its solver applied to the body.
    fn tool_inertial_wrench(&mut self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let body = &self.physics.bodies[self.tool_body];
        let (v, w) = (vec_from_glam(body.linvel()), vec_from_glam(body.angvel()));
        let previous = self.tool_velocity.replace((v, w));
        let (v0, w0) = previous?;
        let dt = self.physics.integration_parameters.dt;
        let r = self.face_pose().rotation.to_rotation_matrix();
        let inertia = r.matrix() * nalgebra::Matrix3::from_diagonal(&self.tool_inertia) * r.matrix().transpose();
        let ma = (v - v0) * (self.tool_mass / dt);
        let spin = inertia * ((w - w0) / dt) + w.cross(&(inertia * w));
        Some((ma, spin))
    }
}

fn joint_positions(mb: &Multibody, model: &RobotModel, dof_index: &[usize]) -> JointVector {
    let mut q = JointVector::zeros();
    for link in mb.links() {
        let k = link.assembly_id();
        if let Some(i) = dof_index.iter().position(|d| *d == k) {
            if link.joint().ndofs() == 0 {
                continue;
            }
            let c = link.joint().coords();
            q[i] = match model.joints[i].kind {
                JointKind::Prismatic => c[0],
                _ => c[3],
            };
        }
    }
    q
}

impl Plant for World {
    type Error = SimError;

    fn time(&self) -> f64 {
        self.time
    }

    fn period(&self) -> f64 {
        self.physics.integration_parameters.dt
    }

    fn observer(&self) -> Option<&dyn Observer> {
        Some(self)
    }

    fn sensor_sequence(&self) -> Option<u64> {
        Some(self.sensor_faults.sequence())
    }

    fn cycle_time(&self) -> Option<f64> {
        Some(fault::compute_time(&self.faults, self.time))
    }

    /// The brakes: the arm stops dead where it is.
    fn engage_brakes(&mut self) {
        let (q, _) = self.joint_state();
        self.teleport(&q.as_slice()[..self.model.dof()]);
    }

    fn reading(&self) -> ArmReading {
        let (q, qd) = self.joint_state();
        ArmReading {
            q,
            qd,
            wrench: self.wrench,
            time: self.time,
        }
    }

    fn command(&mut self, tau: &JointVector) {
        self.tau = *tau;
    }

    /// Apply the torques for one step: `+τ·axis` on the child link and `−τ·axis` on the
    /// parent, which is exactly joint torque τ (docs/method.md §13); forces persist in rapier,
    /// so every link's forces and torques are reset first.
    fn next_tick(&mut self) -> Result<(), SimError> {
        for h in self.links.iter().chain([&self.base, &self.tool_body]) {
            let b = &mut self.physics.bodies[*h];
            b.reset_forces(false);
            b.reset_torques(false);
        }
        let (q, _) = self.joint_state();
        let axes = self.model.joint_axes(q.as_slice());
        self.apply_scene_faults();
        for (i, &a) in axes.iter().enumerate().take(self.model.dof()) {
            let tau = self.tau[i] + fault::joint_load(&self.faults, i, self.time);
            let (child, parent) = (self.links[i], if i == 0 { self.base } else { self.links[i - 1] });
            match self.model.joints[i].kind {
                JointKind::Prismatic => {
                    self.physics.bodies[child].add_force(vec_to_glam(&(a * tau)), true);
                    self.physics.bodies[parent].add_force(vec_to_glam(&(-a * tau)), true);
                }
                _ => {
                    self.physics.bodies[child].add_torque(vec_to_glam(&(a * tau)), true);
                    self.physics.bodies[parent].add_torque(vec_to_glam(&(-a * tau)), true);
                }
            }
        }
        self.physics.step();
        self.time += self.physics.integration_parameters.dt;
        self.state = self.read_joint_state();
        let (q, qd) = self.joint_state();
        if q.iter().chain(qd.iter()).any(|v| !v.is_finite()) {
            return Err(SimError::Diverged { time: self.time });
        }
        self.contact = self.contact_wrench();
        let tcp_pose = self.tcp_pose_from_rapier();
        let com_world = self.face_pose() * nalgebra::Point3::from(self.tool_com_in_tool);
        let inertial = self.tool_inertial_wrench();
        let load = sensor::Load::on_sensor(
            &self.contact,
            &tcp_pose.translation.vector,
            self.tool_mass,
            &com_world.coords,
            inertial.filter(|_| self.sensor_transmission),
        );
        self.sensor.measure(&load, &tcp_pose);
        let dt = self.physics.integration_parameters.dt;
        self.wrench = self
            .sensor_faults
            .apply(&self.faults, self.time, dt, self.sensor.output());
        Ok(())
    }
}

impl Observer for World {
    fn contact(&self) -> ContactReading {
        self.contact
    }

    fn tool_face_pose(&self) -> Isometry3<f64> {
        self.face_pose()
    }

    /// The real part is the workpiece whose surface is nearest the given frame's origin
    /// ([`clearance::part_under`], the checker's rule too); the frame moves with that part's
    /// deviation.
    fn actual_surface(&self, nominal: &Isometry3<f64>) -> Isometry3<f64> {
        let colliders = self.workpieces.iter().map(|(h, _, _)| &self.physics.colliders[*h]);
        clearance::part_under(colliders, &nominal.translation.vector)
            .and_then(|i| self.workpieces.get(i))
            .map_or(*nominal, |(_, n, a)| a * n.inverse() * nominal)
    }
}
