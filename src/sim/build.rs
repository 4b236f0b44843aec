//! Building the rapier scene of a plan: the solver settings, the arm multibody, the tool on
//! its compliant felt joint, and the workpieces at their actual pose.

use super::convert::*;
use super::{sensor, ContactReading, SimConfig, SimError, World};
use crate::plan::{Plan, ShapeSpec, WorkpieceSpec};
use crate::robot::dynamics::{JointVector, MAX_DOF};
use crate::robot::{JointKind, RobotModel};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::glamx::DVec3;
use rapier3d_f64::prelude::*;

impl World {
    /// Build the scene of a plan with the arm at joint angles `q0`. The arm is the plan's
    /// checked model (with its armature and damping), the same one the controller uses.
    pub fn new(plan: &Plan, q0: &[f64], config: SimConfig) -> Result<World, SimError> {
        let model = &plan.robot.model;
        let n = model.dof();
        if n > MAX_DOF {
            return Err(SimError::TooManyJoints { dof: n });
        }
        if n == 0 {
            return Err(SimError::NoJoints);
        }
        let mut physics = physics_world(&config);
        let base = physics.insert_body(RigidBodyBuilder::fixed());
        let mut zero_pose = vec![Isometry3::identity(); n];
        model.body_poses(&vec![0.0; n], &mut zero_pose);
        let (links, joint) = build_arm(&mut physics, model, base, &zero_pose)?;

        let tcp = crate::plan::from_pose(&plan.tool.tcp);
        let rest_pose = zero_pose[n - 1] * model.tip_offset * tcp;
        let tool_body = build_felt(
            &mut physics,
            plan,
            links[n - 1],
            model.tip_offset * tcp,
            rest_pose,
            &config,
        );
        let shape_in_tool = plan.tool.shape_in_tcp();
        let tool = physics.insert_collider(tool_collider(plan, &shape_in_tool), Some(tool_body));

        let workpieces = plan
            .workpieces
            .iter()
            .map(|w| {
                let (c, actual) = workpiece_collider(w, config.merge_flat_regions);
                (
                    physics.insert_collider(c, None),
                    crate::plan::from_pose(&w.nominal),
                    actual,
                )
            })
            .collect::<Vec<_>>();
        // Contacts on a mesh as on the surface it tessellates (see `seams`).
        let mut seams = super::seams::SeamFilter::with_prediction(config.mesh_prediction_distance);
        for (c, _, _) in &workpieces {
            if let Some(mesh) = physics.colliders.get(*c).and_then(|c| c.shape().as_trimesh()) {
                seams.add(mesh);
            }
        }
        if !seams.is_empty() {
            physics.narrow_phase.set_query_dispatcher(seams);
        }

        // Until forward kinematics runs, rapier counts the root as a free joint (12 DOF)
        // and the degree-of-freedom offsets are wrong.
        let dof_index = dof_offsets(&mut physics, joint, &links)?;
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
            sensor: sensor::Sensor::new(sensor::SensorConfig {
                dt: config.dt,
                ..config.sensor
            }),
            sensor_transmission: config.sensor.transmission,
            contact: ContactReading::default(),
            tool_inertia: Vector3::from(plan.tool.shape.inertia(plan.tool.mass)),
            tool_velocity: None,
            faults: config.faults,
            sensor_faults: super::fault::SensorFaults::default(),
            wrench: nalgebra::Vector6::zeros(),
            state: (JointVector::zeros(), JointVector::zeros()),
        };
        world.set_armature_and_damping();
        world.teleport(q0);
        Ok(world)
    }
}

/// The solver: fixed dt, Coulomb friction, and the felt's local contact softness.
fn physics_world(config: &SimConfig) -> PhysicsWorld {
    let mut physics = PhysicsWorld::new();
    physics.gravity = vec_to_glam(&crate::robot::dynamics::GRAVITY);
    let p = &mut physics.integration_parameters;
    p.dt = config.dt;
    p.num_solver_iterations = config.solver_iterations.max(1);
    p.num_internal_stabilization_iterations = config.stabilization_iterations;
    if !config.ccd {
        p.max_ccd_substeps = 0;
    }
    // One Coulomb cone per contact point, solved in both passes: otherwise the normal
    // impulse of the penetration-correcting pass carries no friction and the sliding
    // friction falls below μ·N.
    p.friction_model = FrictionModel::Coulomb;
    // The felt's local compliance: soft enough that a face meeting a slightly skewed
    // surface carries load on all four corners instead of rocking between edges.
    let soft = SpringCoefficients::new(config.contact_hz, config.contact_damping_ratio);
    p.contact_softness = soft;
    p.static_contact_softness = soft;
    p.friction_in_bias_pass = config.friction_in_bias_pass;
    // Fresh contacts every step. rapier recycles a pair's contacts while the two colliders
    // drift less than 50 mm apart (`contact_recycle_distance`, scaled for metre-sized game
    // objects), freezing the solver's contact normal and anchors in world space: a
    // speculative contact made within the 20 mm prediction distance of a block's edge
    // then stays as it was while a thin tool slides down beside the block, and pushes the
    // tool once the frozen gap closes, centimetres from the real surface (issue 17.1).
    p.contact_recycling = false;
    physics
}

/// Rotation taking +x to `axis` (rapier's joints turn about their frames' local x).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = −x: half a turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// One dynamic body per joint, chained by multibody joints with no motor (torque control).
fn build_arm(
    physics: &mut PhysicsWorld,
    model: &RobotModel,
    base: RigidBodyHandle,
    zero_pose: &[Isometry3<f64>],
) -> Result<(Vec<RigidBodyHandle>, MultibodyJointHandle), SimError> {
    let mut links = Vec::with_capacity(model.dof());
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
            .pose(pose_to_glam(&zero_pose[i]))
            .additional_mass_properties(MassProperties::with_inertia_matrix(
                vec_to_glam(&b.com),
                mass,
                mat_to_glam(&inertia),
            ))
            .can_sleep(false);
        let handle = physics.insert_body(body);
        // child = parent · origin · R(axis, q) = parent · (origin·A) · Rx(q) · A⁻¹
        let a = Isometry3::from_parts(Translation3::identity(), x_to(&j.axis.into_inner()));
        let mask = match j.kind {
            JointKind::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
            _ => JointAxesMask::LOCKED_REVOLUTE_AXES,
        };
        let data = GenericJointBuilder::new(mask)
            .local_frame1(pose_to_glam(&(j.origin * a)))
            .local_frame2(pose_to_glam(&a))
            .contacts_enabled(false)
            .build();
        joint = physics.insert_multibody_joint(parent, handle, data).or(joint);
        links.push(handle);
        parent = handle;
    }
    let joint = joint.ok_or(SimError::NoJoints)?;
    Ok((links, joint))
}

/// The tool: its own body on a compliant joint at the TCP (the felt or pad), free to move
/// along the tool's z against an implicit spring-damper, so a touchdown is absorbed by the
/// felt instead of stopping the whole arm in one step; optionally also to tilt about x and
/// y, so a face meets a skewed surface flat. Returns the body that carries the collider.
fn build_felt(
    physics: &mut PhysicsWorld,
    plan: &Plan,
    flange: RigidBodyHandle,
    tcp_in_link: Isometry3<f64>,
    rest_pose: Isometry3<f64>,
    config: &SimConfig,
) -> RigidBodyHandle {
    // rapier has no multibody joint with exactly two free rotations, so the felt is a
    // chain of three 1-DOF joints through two very light bodies, all pivoting at the TCP:
    // translation along z, then tilt about x, then tilt about y. Each joint turns or
    // slides along its frames' local x, so the frames map x onto the felt's axis.
    let (k, c) = (plan.tool.compliance.stiffness, plan.tool.compliance.damping);
    let (kx, ky) = face_tilt_stiffness(&plan.tool.shape);
    let x_to_z = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2);
    let x_to_y = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
    let prismatic = JointAxesMask::LOCKED_PRISMATIC_AXES;
    let revolute = JointAxesMask::LOCKED_REVOLUTE_AXES;
    let identity = Isometry3::identity();
    let felt = [
        (prismatic, JointAxis::LinX, x_to_z, k, c, tcp_in_link),
        (
            revolute,
            JointAxis::AngX,
            UnitQuaternion::identity(),
            k * kx,
            c * kx,
            identity,
        ),
        (revolute, JointAxis::AngX, x_to_y, k * ky, c * ky, identity),
    ];
    let mut parent = flange;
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
        let turn = Isometry3::from_parts(Translation3::identity(), turn);
        let joint = GenericJointBuilder::new(mask)
            .local_frame1(pose_to_glam(&(anchor * turn)))
            .local_frame2(pose_to_glam(&turn))
            .contacts_enabled(false)
            .motor_model(axis, MotorModel::ForceBased)
            .motor_position(axis, 0.0, stiffness, damping)
            .build();
        physics.insert_multibody_joint(parent, body, joint);
        parent = body;
    }
    parent
}

/// A rapier collider of `shape` whose centre is at `centre` (the shape's axes; a
/// cylinder along its z): the one translation of the plan's shapes into rapier's.
pub(super) fn shape_collider(shape: &ShapeSpec, centre: &Isometry3<f64>) -> ColliderBuilder {
    let builder = match *shape {
        ShapeSpec::Box { size } => ColliderBuilder::cuboid(0.5 * size[0], 0.5 * size[1], 0.5 * size[2]),
        ShapeSpec::Cylinder { radius, length } => ColliderBuilder::cylinder(0.5 * length, radius),
        ShapeSpec::Sphere { radius } => ColliderBuilder::ball(radius),
        // The grammar has no mesh tool; its bounding box if one ever came.
        ShapeSpec::Mesh(ref m) => {
            let half = [0, 1, 2].map(|i| 0.5 * (m.bounds[1][i] - m.bounds[0][i]));
            ColliderBuilder::cuboid(half[0], half[1], half[2])
        }
    };
    builder.position(pose_to_glam(&(centre * rapier_axes(shape))))
}

/// rapier's cylinders stand along their y, ours along z: a quarter turn about x takes
/// rapier's y onto our z.
pub(super) fn rapier_axes(shape: &ShapeSpec) -> Isometry3<f64> {
    match shape {
        ShapeSpec::Cylinder { .. } => Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2),
        _ => Isometry3::identity(),
    }
}

/// The tool's collider with the tool's mass; its +z face is centred on the TCP.
fn tool_collider(plan: &Plan, shape_in_tool: &Isometry3<f64>) -> Collider {
    let density = plan.tool.mass / plan.tool.shape.volume();
    shape_collider(&plan.tool.shape, shape_in_tool)
        .density(density)
        .friction(1e3)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .build()
}

/// Each joint's offset into the multibody's generalized coordinates, after the forward
/// kinematics that makes them valid.
fn dof_offsets(
    physics: &mut PhysicsWorld,
    joint: MultibodyJointHandle,
    links: &[RigidBodyHandle],
) -> Result<Vec<usize>, SimError> {
    let (mb, _) = physics.multibody_joints.get_mut(joint).ok_or(SimError::NoJoints)?;
    mb.forward_kinematics(&physics.bodies, true);
    Ok(links
        .iter()
        .map(|h| {
            mb.links()
                .find(|l| l.rigid_body_handle() == *h)
                .map_or(0, |l| l.assembly_id())
        })
        .collect())
}

/// Tilt stiffness of a uniformly compliant face per unit normal stiffness, about the tool's
/// x and y: ∫ y² dA / A and ∫ x² dA / A (b²/12 and a²/12 for an a × b box face, r²/4 for a disc).
fn face_tilt_stiffness(shape: &ShapeSpec) -> (f64, f64) {
    match shape {
        ShapeSpec::Box { size } => (size[1] * size[1] / 12.0, size[0] * size[0] / 12.0),
        ShapeSpec::Mesh(m) => {
            let (a, b) = (m.bounds[1][0] - m.bounds[0][0], m.bounds[1][1] - m.bounds[0][1]);
            (b * b / 12.0, a * a / 12.0)
        }
        ShapeSpec::Cylinder { radius, .. } | ShapeSpec::Sphere { radius } => {
            (radius * radius / 4.0, radius * radius / 4.0)
        }
    }
}

/// A workpiece as a fixed collider at its actual pose; returns it with that pose. A mesh
/// collides as its collision mesh (flat faces re-triangulated, `geometry::collision`) unless
/// `merge_flat_regions` is off; the checker's [`super::Clearance`] always builds that one.
pub(super) fn workpiece_collider(w: &WorkpieceSpec, merge_flat_regions: bool) -> (Collider, Isometry3<f64>) {
    let actual = crate::plan::from_pose(&w.actual);
    if let ShapeSpec::Mesh(m) = &w.shape {
        let merged;
        let mesh = if merge_flat_regions {
            merged = crate::geometry::collision_mesh(&m.mesh).mesh;
            &merged
        } else {
            &m.mesh
        };
        return (mesh_collider(mesh, &actual, w.friction), actual);
    }
    let c = shape_collider(&w.shape, &w.solid_pose())
        .friction(w.friction)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .build();
    (c, actual)
}

/// A mesh (a workpiece's collision mesh) as a fixed triangle-mesh collider in the part's frame (the file's
/// origin and axes) at its actual pose: not a convex decomposition, so machined edges stay
/// sharp. `FIX_INTERNAL_EDGES` keeps a tool sliding across triangle seams from catching on
/// the edges between coplanar triangles (rapier #95, parry #101); the checker has already
/// welded the vertices and wound the faces consistently, which that flag needs. A mesh
/// parry refuses (it cannot after the checker's cleaning) becomes a pair of its triangles'
/// bounding box corners' ball — never a panic.
fn mesh_collider(mesh: &crate::geometry::Mesh, actual: &Isometry3<f64>, friction: f64) -> Collider {
    let vertices: Vec<DVec3> = mesh.vertices.iter().map(|v| DVec3::new(v[0], v[1], v[2])).collect();
    let flags = TriMeshFlags::FIX_INTERNAL_EDGES | TriMeshFlags::MERGE_DUPLICATE_VERTICES;
    let builder = ColliderBuilder::trimesh_with_flags(vertices, mesh.triangles.clone(), flags)
        .unwrap_or_else(|_| ColliderBuilder::ball(1e-3));
    builder
        .position(pose_to_glam(actual))
        .friction(friction)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .build()
}
