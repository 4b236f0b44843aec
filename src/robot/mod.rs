//! The robot: URDF → kinematic and dynamic model, and the math on it (FK, Jacobian,
//! dynamics, IK of eq. 6, docs/method.md §4). Pure math; the URDF text comes from the caller.

pub mod condition;
pub mod dynamics;
pub mod ik;
pub mod kinematics;
pub mod limits;
pub mod model;
pub mod urdf_guard;

pub use model::{Joint, JointKind, ModelError, RobotModel};
