//! A copy of the simulated world, for the REPL's `undo` (src/repl/session/history.rs): the
//! session keeps the world as it was before each command and puts that copy back instead of
//! replaying the session from the start.
//!
//! Everything a tick reads or writes is copied: rapier's sets (bodies, colliders,
//! multibody and impulse joints, soft bodies), its broad and narrow phases (contact pairs
//! and their solver state), the island manager and CCD solver, and the world's own state
//! (time, torque command, sensor with its noise generator and delay line, fault state,
//! cached joint state and contact). rapier's physics and collision pipelines hold only
//! workspace buffers (rapier: "this contains only workspace data"), so the copy gets fresh
//! ones; a pipeline that has not stepped yet invalidates the joint set's memo before its
//! first selection, so the copy steps exactly as the original would. The REPL's
//! determinism test (tests/repl_undo.rs) checks this bit for bit.

use super::World;
use rapier3d_f64::prelude::*;

fn copy_physics(p: &PhysicsWorld) -> PhysicsWorld {
    PhysicsWorld {
        gravity: p.gravity,
        integration_parameters: p.integration_parameters,
        physics_pipeline: PhysicsPipeline::new(),
        collision_pipeline: CollisionPipeline::new(),
        islands: p.islands.clone(),
        broad_phase: p.broad_phase.clone(),
        narrow_phase: p.narrow_phase.clone(),
        bodies: p.bodies.clone(),
        colliders: p.colliders.clone(),
        impulse_joints: p.impulse_joints.clone(),
        multibody_joints: p.multibody_joints.clone(),
        soft_bodies: p.soft_bodies.clone(),
        ccd_solver: p.ccd_solver.clone(),
    }
}

impl Clone for World {
    fn clone(&self) -> World {
        World {
            physics: copy_physics(&self.physics),
            model: self.model.clone(),
            links: self.links.clone(),
            base: self.base,
            joint: self.joint,
            dof_index: self.dof_index.clone(),
            tool: self.tool,
            tool_body: self.tool_body,
            workpieces: self.workpieces.clone(),
            tcp: self.tcp,
            tool_mass: self.tool_mass,
            tool_com_in_tool: self.tool_com_in_tool,
            tau: self.tau,
            time: self.time,
            sensor: self.sensor.clone(),
            sensor_transmission: self.sensor_transmission,
            contact: self.contact,
            tool_inertia: self.tool_inertia,
            tool_velocity: self.tool_velocity,
            faults: self.faults,
            sensor_faults: self.sensor_faults.clone(),
            wrench: self.wrench,
            state: self.state,
        }
    }
}
