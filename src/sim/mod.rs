//! Stage: the simulated world (rapier3d-f64, single-threaded, fixed dt, deterministic).
//!
//! The arm is a reduced-coordinate multibody built from the same [`RobotModel`] the
//! controller uses (link frames, masses, inertias, armature, damping): one source of truth.
//! The tool is a collider on the last link with the tool's mass; workpieces are fixed
//! colliders at their *actual* pose (the plan's deviation), which the controller never sees.
//! Joint torques are the only command. The F/T sensor sums the solver's contact impulses.

mod convert;
pub mod sensor;

use crate::control::{ArmInterface, ArmReading};
use crate::plan::{Plan, ShapeSpec, WorkpieceSpec};
use crate::robot::dynamics::{JointVector, MAX_DOF};
use crate::robot::{JointKind, RobotModel};
use convert::*;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::DVec3;
use rapier3d_f64::prelude::*;
pub use sensor::{ContactReading, SensorConfig};
use thiserror::Error;

/// Simulation settings; the defaults are what the benchmarks and tests use.
#[derive(Clone, Copy, Debug)]
pub struct SimConfig {
    /// Time step, s (1 kHz, the controller's tick).
    pub dt: f64,
    /// Solver iterations (simulation.md: 1 is as accurate for this scene and 3× faster).
    pub solver_iterations: usize,
    pub stabilization_iterations: usize,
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
    pub sensor: SensorConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt: 1e-3,
            solver_iterations: 1,
            stabilization_iterations: 1,
            friction_in_bias_pass: false,
            contact_hz: 30.0,
            contact_damping_ratio: 1.0,
            tilt_compliance: false,
            sensor: SensorConfig::default(),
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
    workpieces: Vec<(ColliderHandle, Isometry3<f64>)>,
    /// TCP relative to the tip link.
    tcp: Isometry3<f64>,
    tool_mass: f64,
    /// Tool centre of mass in the tool body's frame.
    tool_com_in_tool: Vector3<f64>,
    tau: JointVector,
    time: f64,
    sensor: sensor::Sensor,
    contact: ContactReading,
}

/// Rotation taking +x to `axis` (rapier's joints turn about their frames' local x).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = −x: half a turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

impl World {
    /// Build the scene of a plan with the arm at joint angles `q0`. `model` must carry the
    /// plan's armature and damping (see [`crate::runtime::model_for`]).
    pub fn new(plan: &Plan, model: &RobotModel, q0: &[f64], config: SimConfig) -> Result<World, SimError> {
        let n = model.dof();
        if n > MAX_DOF {
            return Err(SimError::TooManyJoints { dof: n });
        }
        let mut physics = PhysicsWorld::new();
        physics.gravity = vec_to_glam(&crate::robot::dynamics::GRAVITY);
        physics.integration_parameters.dt = config.dt;
        physics.integration_parameters.num_solver_iterations = config.solver_iterations.max(1);
        physics.integration_parameters.num_internal_stabilization_iterations = config.stabilization_iterations;
        // One Coulomb cone per contact point, solved in both passes: otherwise the normal
        // impulse of the penetration-correcting pass carries no friction and the sliding
        // friction falls below μ·N.
        physics.integration_parameters.friction_model = FrictionModel::Coulomb;
        // The felt's local compliance: soft enough that a face meeting a slightly skewed
        // surface carries load on all four corners instead of rocking between edges.
        let soft = SpringCoefficients::new(config.contact_hz, config.contact_damping_ratio);
        physics.integration_parameters.contact_softness = soft;
        physics.integration_parameters.static_contact_softness = soft;
        physics.integration_parameters.friction_in_bias_pass = config.friction_in_bias_pass;

        let base = physics.insert_body(RigidBodyBuilder::fixed());
        let mut links = Vec::with_capacity(n);
        let zero = vec![0.0; n];
        let mut poses = vec![Isometry3::identity(); n];
        model.body_poses(&zero, &mut poses);
        let mut parent = base;
        let mut joint = None;
        for (i, j) in model.joints.iter().enumerate() {
            let b = &j.body;
            let mass = b.mass.max(1e-4);
            let inertia = if b.mass > 0.0 {
                b.inertia
            } else {
                nalgebra::Matrix3::identity() * 1e-8
            };
            let body = RigidBodyBuilder::dynamic()
                .pose(pose_to_glam(&poses[i]))
                .additional_mass_properties(MassProperties::with_inertia_matrix(
                    vec_to_glam(&b.com),
                    mass,
                    mat_to_glam(&inertia),
                ))
                .can_sleep(false);
            let handle = physics.insert_body(body);
            // child = parent · origin · R(axis, q) = parent · (origin·A) · Rx(q) · A⁻¹
            let a = x_to(&j.axis.into_inner());
            let frame1 = j.origin * Isometry3::from_parts(nalgebra::Translation3::identity(), a);
            let frame2 = Isometry3::from_parts(nalgebra::Translation3::identity(), a);
            let mask = match j.kind {
                JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
                _ => JointAxesMask::LOCKED_REVOLUTE_AXES,
            };
            let data = GenericJointBuilder::new(mask)
                .local_frame1(pose_to_glam(&frame1))
                .local_frame2(pose_to_glam(&frame2))
                .contacts_enabled(false)
                .build();
            joint = physics.insert_multibody_joint(parent, handle, data).or(joint);
            links.push(handle);
            parent = handle;
        }
        let Some(joint) = joint else {
            return Err(SimError::NoJoints);
        };

        // The tool: its own body on a compliant joint at the TCP (the felt or pad): free to
        // move along the tool's z against an implicit spring-damper, so a touchdown is
        // absorbed by the felt instead of stopping the whole arm in one step; optionally
        // also to tilt about x and y, so a face meets a skewed surface flat.
        let tcp = crate::plan::from_pose(&plan.tool.tcp);
        let tcp_in_link = model.tip_offset * tcp;
        // rapier has no multibody joint with exactly two free rotations, so the felt is a
        // chain of three 1-DOF joints through two very light bodies, all pivoting at the TCP:
        // translation along z, then tilt about x, then tilt about y. Each joint turns or
        // slides along its frames' local x, so the frames map x onto the felt's axis.
        let (k, c) = (plan.tool.compliance.stiffness, plan.tool.compliance.damping);
        let (kx, ky) = face_tilt_stiffness(&plan.tool.shape);
        let rest_pose = poses[n - 1] * tcp_in_link;
        let x_to_z = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2);
        let x_to_y = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let felt = [
            (
                JointAxesMask::LOCKED_PRISMATIC_AXES,
                JointAxis::LinX,
                x_to_z,
                k,
                c,
                tcp_in_link,
            ),
            (
                JointAxesMask::LOCKED_REVOLUTE_AXES,
                JointAxis::AngX,
                UnitQuaternion::identity(),
                k * kx,
                c * kx,
                Isometry3::identity(),
            ),
            (
                JointAxesMask::LOCKED_REVOLUTE_AXES,
                JointAxis::AngX,
                x_to_y,
                k * ky,
                c * ky,
                Isometry3::identity(),
            ),
        ];
        let mut parent_body = links[n - 1];
        let mut tool_body = parent_body;
        // Tilt compliance costs two more multibody links: 23 µs instead of 17 µs per step.
        let joints = if config.tilt_compliance { 3 } else { 1 };
        for (i, (mask, axis, turn, stiffness, damping, anchor)) in felt.into_iter().take(joints).enumerate() {
            let last = i + 1 == joints;
            let mut b = RigidBodyBuilder::dynamic()
                .pose(pose_to_glam(&rest_pose))
                .can_sleep(false);
            if !last {
                b = b.additional_mass_properties(MassProperties::new(DVec3::ZERO, 1e-3, DVec3::splat(1e-7)));
            }
            let body = physics.insert_body(b);
            let turn = Isometry3::from_parts(nalgebra::Translation3::identity(), turn);
            let joint = GenericJointBuilder::new(mask)
                .local_frame1(pose_to_glam(&(anchor * turn)))
                .local_frame2(pose_to_glam(&turn))
                .contacts_enabled(false)
                .motor_model(axis, MotorModel::ForceBased)
                .motor_position(axis, 0.0, stiffness, damping)
                .build();
            physics.insert_multibody_joint(parent_body, body, joint);
            parent_body = body;
            tool_body = body;
        }
        let shape_in_tool = Isometry3::translation(0.0, 0.0, -0.5 * plan.tool.shape.depth());
        let density = plan.tool.mass / plan.tool.shape.volume();
        let builder = match plan.tool.shape {
            ShapeSpec::Box { size } => ColliderBuilder::cuboid(0.5 * size[0], 0.5 * size[1], 0.5 * size[2]),
            // rapier's cylinders stand along y; ours along z.
            ShapeSpec::Cylinder { radius, length } => ColliderBuilder::cylinder(0.5 * length, radius),
            ShapeSpec::Sphere { radius } => ColliderBuilder::ball(radius),
        };
        let local = match plan.tool.shape {
            ShapeSpec::Cylinder { .. } => {
                shape_in_tool * Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2)
            }
            _ => shape_in_tool,
        };
        let tool_collider = builder
            .position(pose_to_glam(&local))
            .density(density)
            .friction(1e3)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .build();
        let tool = physics.insert_collider(tool_collider, Some(tool_body));

        let mut workpieces = Vec::new();
        for w in &plan.workpieces {
            let (c, pose) = workpiece_collider(w);
            let h = physics.insert_collider(c, None);
            workpieces.push((h, pose));
        }

        // Until forward kinematics runs, the root counts as a free joint (simulation.md)
        // and the degree-of-freedom offsets are wrong.
        if let Some((mb, _)) = physics.multibody_joints.get_mut(joint) {
            mb.forward_kinematics(&physics.bodies, true);
        }
        let dof_index = {
            let (mb, _) = physics
                .multibody_joints
                .get(joint)
                .ok_or(SimError::TooManyJoints { dof: n })?;
            links
                .iter()
                .map(|h| {
                    mb.links()
                        .find(|l| l.rigid_body_handle() == *h)
                        .map_or(0, |l| l.assembly_id())
                })
                .collect::<Vec<_>>()
        };
        let mut world = World {
            physics,
            model: model.clone(),
            links,
            base,
            joint,
            dof_index,
            tool,
            tool_body,
            workpieces,
            tcp,
            tool_mass: plan.tool.mass,
            tool_com_in_tool: shape_in_tool.translation.vector,
            tau: JointVector::zeros(),
            time: 0.0,
            sensor: sensor::Sensor::new(config.sensor),
            contact: ContactReading::default(),
        };
        world.set_armature_and_damping();
        world.teleport(q0);
        Ok(world)
    }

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

    /// Put the arm at `q` at rest (simulation.md: displacements, zero velocity, forward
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
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The contact state after the last step.
    pub fn contact(&self) -> &ContactReading {
        &self.contact
    }

    /// Joint state read from the multibody.
    fn joint_state(&self) -> (JointVector, JointVector) {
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
    pub fn tool_face_pose(&self) -> Isometry3<f64> {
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
        let face = self.tool_face_pose();
        let mut out = ContactReading::default();
        // Moments about the nominal TCP on the flange, where the sensor's frame is.
        for (wp, _) in &self.workpieces {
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
                for p in &m.points {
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

/// Tilt stiffness of a uniformly compliant face per unit normal stiffness, about the tool's
/// x and y: ∫ y² dA / A and ∫ x² dA / A (b²/12 and a²/12 for an a × b box face, r²/4 for a disc).
fn face_tilt_stiffness(shape: &ShapeSpec) -> (f64, f64) {
    match shape {
        ShapeSpec::Box { size } => (size[1] * size[1] / 12.0, size[0] * size[0] / 12.0),
        ShapeSpec::Cylinder { radius, .. } | ShapeSpec::Sphere { radius } => {
            (radius * radius / 4.0, radius * radius / 4.0)
        }
    }
}

fn workpiece_collider(w: &WorkpieceSpec) -> (Collider, Isometry3<f64>) {
    let actual = crate::plan::from_pose(&w.actual);
    // The frame's origin is on the surface and z points into the part.
    let depth = w.shape.depth();
    let centre = actual * Isometry3::translation(0.0, 0.0, 0.5 * depth);
    let builder = match w.shape {
        ShapeSpec::Box { size } => ColliderBuilder::cuboid(0.5 * size[0], 0.5 * size[1], 0.5 * size[2]),
        ShapeSpec::Cylinder { radius, length } => ColliderBuilder::cylinder(0.5 * length, radius),
        ShapeSpec::Sphere { radius } => ColliderBuilder::ball(radius),
    };
    let pose = match w.shape {
        ShapeSpec::Cylinder { .. } => centre * Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2),
        _ => centre,
    };
    let c = builder
        .position(pose_to_glam(&pose))
        .friction(w.friction)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .build();
    (c, actual)
}

impl ArmInterface for World {
    type Error = SimError;

    fn reading(&self) -> ArmReading {
        let (q, qd) = self.joint_state();
        ArmReading {
            q,
            qd,
            wrench: self.sensor.output(),
            time: self.time,
        }
    }

    fn command(&mut self, tau: &JointVector) {
        self.tau = *tau;
    }

    /// Apply the torques for one step: `+τ·axis` on the child link and `−τ·axis` on the
    /// parent, which is exactly joint torque τ (simulation.md); forces persist in rapier,
    /// so every link's forces and torques are reset first.
    fn step(&mut self) -> Result<(), SimError> {
        for h in self.links.iter().chain([&self.base, &self.tool_body]) {
            let b = &mut self.physics.bodies[*h];
            b.reset_forces(false);
            b.reset_torques(false);
        }
        let (q, _) = self.joint_state();
        let frames = self.model.frames(q.as_slice());
        for i in 0..self.model.dof() {
            let a = frames.axis[i];
            let (child, parent) = (self.links[i], if i == 0 { self.base } else { self.links[i - 1] });
            match self.model.joints[i].kind {
                JointKind::Prismatic => {
                    self.physics.bodies[child].add_force(vec_to_glam(&(a * self.tau[i])), true);
                    self.physics.bodies[parent].add_force(vec_to_glam(&(-a * self.tau[i])), true);
                }
                _ => {
                    self.physics.bodies[child].add_torque(vec_to_glam(&(a * self.tau[i])), true);
                    self.physics.bodies[parent].add_torque(vec_to_glam(&(-a * self.tau[i])), true);
                }
            }
        }
        self.physics.step();
        self.time += self.physics.integration_parameters.dt;
        let (q, qd) = self.joint_state();
        if q.iter().chain(qd.iter()).any(|v| !v.is_finite()) {
            return Err(SimError::Diverged { time: self.time });
        }
        self.contact = self.contact_wrench();
        let tcp_pose = self.tcp_pose_from_rapier();
        let com_world = self.tool_face_pose() * nalgebra::Point3::from(self.tool_com_in_tool);
        self.sensor
            .measure(&self.contact, &tcp_pose, self.tool_mass, &com_world.coords);
        Ok(())
    }
}
