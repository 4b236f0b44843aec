//! The seam between the runtime and an arm: what the runtime may ask of any arm, real or
//! simulated ([`Plant`]), and what only a simulator can tell ([`Observer`]).
//!
//! A plant reports joint state and the wrist sensor's wrench, takes joint torques, and
//! waits for the next control tick. That is all UR's RTDE or Franka's FCI offer too, so a
//! driver for a real arm is one new type implementing [`Plant`]. The simulator's ground
//! truth (the contact as the solver resolved it, the tool face's real pose, the real
//! surface) sits behind [`Observer`], which the runtime uses only for metrics; a real arm
//! returns no observer and the runtime falls back to what the sensor and the kinematics say.

use crate::robot::dynamics::JointVector;
use nalgebra::{Isometry3, Vector3, Vector6};

/// What an arm reports each tick.
#[derive(Clone, Copy, Debug)]
pub struct ArmReading {
    /// Joint positions (rad or m) and velocities; entries past the arm's joints are zero.
    pub q: JointVector,
    pub qd: JointVector,
    /// The wrist sensor's wrench: the load the sensor carries (contact plus the tool's
    /// weight), tool frame, force in N then moment about the TCP in N·m.
    pub wrench: Vector6<f64>,
    /// Time since the plant started, s.
    pub time: f64,
}

/// An arm the runtime can drive: state and wrench in, joint torques out, one tick at a time.
pub trait Plant {
    type Error: std::error::Error;
    /// The state as of the last tick.
    fn reading(&self) -> ArmReading;
    /// Time since the plant started, s (cheaper than a whole [`Plant::reading`]).
    fn time(&self) -> f64;
    /// Control period, s.
    fn period(&self) -> f64;
    /// The joint torques to apply from the next tick on.
    fn command(&mut self, tau: &JointVector);
    /// Apply the last command and wait for the next tick (a simulator advances one step;
    /// a real arm blocks until its controller's next cycle).
    fn next_tick(&mut self) -> Result<(), Self::Error>;
    /// Ground truth, if this plant is a simulator. Used for metrics only.
    fn observer(&self) -> Option<&dyn Observer> {
        None
    }
    /// The wrist sensor's sequence counter (readings delivered so far), if the arm reports
    /// one: a counter that stops means stale readings (the runtime's sensor watchdog).
    fn sensor_sequence(&self) -> Option<u64> {
        None
    }
    /// How long the last control cycle took to compute, s, if the plant can tell: longer
    /// than [`Plant::period`] is a missed deadline (the runtime's deadline monitor).
    fn cycle_time(&self) -> Option<f64> {
        None
    }
    /// Hold the arm where it is (a protective stop's last act). A plant without brakes
    /// does nothing.
    fn engage_brakes(&mut self) {}
}

/// Contact with the workpieces during the last tick, as the simulator's solver resolved it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactReading {
    /// Force the workpieces exert on the tool, world axes, N.
    pub force: Vector3<f64>,
    /// Its moment about the TCP, world axes, N·m.
    pub moment: Vector3<f64>,
    /// Contact points carrying load.
    pub points: usize,
    /// Which quadrants of the tool's working face carry load: bit 0 (−x, −y), 1 (+x, −y),
    /// 2 (−x, +y), 3 (+x, +y) in the tool frame. A flat face touches with all four corners,
    /// an edge with two, a corner with one.
    pub corners: u8,
}

impl ContactReading {
    pub fn touching(&self) -> bool {
        self.points > 0
    }

    /// Number of face corners carrying load.
    pub fn corner_count(&self) -> u32 {
        self.corners.count_ones()
    }

    /// Quadrant bit of a contact point given in the tool (TCP) frame.
    pub fn quadrant(p: &Vector3<f64>) -> u8 {
        1 << (usize::from(p.x > 0.0) + 2 * usize::from(p.y > 0.0))
    }
}

/// What a simulator knows and a real arm does not.
pub trait Observer {
    /// The contact of the last tick.
    fn contact(&self) -> ContactReading;
    /// The tool's working face as it really is (with the felt's compliance), world.
    fn tool_face_pose(&self) -> Isometry3<f64>;
    /// A nominal work frame carried onto the real part under it (its deviation), world.
    fn actual_surface(&self, nominal: &Isometry3<f64>) -> Isometry3<f64>;
}
