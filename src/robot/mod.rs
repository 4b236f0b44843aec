//! The robot: URDF → kinematic and dynamic model, and the math on it (FK, Jacobian,
//! dynamics, IK of seed eq. 6). Pure math, no I/O except reading the URDF file.

pub mod dynamics;
pub mod ik;
pub mod kinematics;
pub mod model;

pub use model::{Joint, JointKind, ModelError, RobotModel};
