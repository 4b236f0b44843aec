//! Stage: executes a plan — wires the controller to an arm (the simulator here).

use crate::plan::{check::from_pose, Plan};
use crate::robot::RobotModel;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// The robot model of a plan with the plan's armature and damping (the simulator and the
/// controller must integrate the same values).
pub fn model_for(plan: &Plan, base_dir: &Path) -> Result<RobotModel, String> {
    let path = base_dir.join(&plan.robot.urdf);
    let mut model = RobotModel::from_urdf_file(&path, Some(&plan.robot.tip)).map_err(|e| e.to_string())?;
    for (i, j) in model.joints.iter_mut().enumerate() {
        j.armature = plan.robot.armature.get(i).copied().unwrap_or(j.armature);
        j.damping = plan.robot.damping.get(i).copied().unwrap_or(j.damping);
    }
    Ok(model)
}

/// The tool as a payload of the tip link: mass, centre of mass and inertia about it.
pub fn tool_payload(plan: &Plan) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let pose = plan.tool.shape_pose();
    let principal = plan.tool.shape.inertia(plan.tool.mass);
    let r = pose.rotation.to_rotation_matrix().into_inner();
    let _ = from_pose;
    (
        plan.tool.mass,
        pose.translation.vector,
        r * Matrix3::from_diagonal(&Vector3::from(principal)) * r.transpose(),
    )
}
