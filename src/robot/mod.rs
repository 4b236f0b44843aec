//! The robot: URDF → kinematic and dynamic model, and the math on it (FK, Jacobian,
//! dynamics, IK). Pure math, no I/O except reading the URDF file.

pub mod kinematics;
pub mod model;

pub use model::{Joint, JointKind, ModelError, RobotModel};
