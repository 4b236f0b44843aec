//! The wrist force/torque sensor, and the mapping of the script's tool compliance onto
//! rapier's contact softness.

pub use crate::plant::ContactReading;
use nalgebra::{Isometry3, Vector3, Vector6};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Sensor imperfections, all off by default; the noise is seeded, so runs repeat exactly.
#[derive(Clone, Copy, Debug)]
pub struct SensorConfig {
    /// Standard deviation of white noise on each force / moment channel, N and N·m.
    pub force_noise: f64,
    pub moment_noise: f64,
    /// Constant offset per channel (tool frame), what `zero sensor` removes.
    pub offset: [f64; 6],
    /// First-order low-pass cut-off, Hz (`None`: unfiltered).
    pub cutoff_hz: Option<f64>,
    pub seed: u64,
    pub dt: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            force_noise: 0.0,
            moment_noise: 0.0,
            offset: [0.0; 6],
            cutoff_hz: None,
            seed: 0,
            dt: 1e-3,
        }
    }
}

pub struct Sensor {
    config: SensorConfig,
    rng: rand::rngs::ChaCha8Rng,
    output: Vector6<f64>,
    primed: bool,
}

impl Sensor {
    pub fn new(config: SensorConfig) -> Self {
        Sensor {
            config,
            rng: rand::rngs::ChaCha8Rng::seed_from_u64(config.seed),
            output: Vector6::zeros(),
            primed: false,
        }
    }

    /// The wrench the sensor carries, tool frame, moment about the TCP: the contact wrench
    /// on the tool plus the tool's weight, as a real wrist sensor sees it (the tool's own
    /// inertial force is neglected: the tool moves slowly compared with its mass).
    pub fn measure(&mut self, contact: &ContactReading, tcp: &Isometry3<f64>, tool_mass: f64, tool_com: &Vector3<f64>) {
        let weight = crate::robot::dynamics::GRAVITY * tool_mass;
        let f_world = contact.force + weight;
        let m_world = contact.moment + (tool_com - tcp.translation.vector).cross(&weight);
        let inv = tcp.rotation.inverse();
        let (f, m) = (inv * f_world, inv * m_world);
        let mut raw = Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z) + Vector6::from(self.config.offset);
        let noise = |std: f64, rng: &mut rand::rngs::ChaCha8Rng| {
            Normal::new(0.0, std).map_or(0.0, |n| if std > 0.0 { n.sample(rng) } else { 0.0 })
        };
        for i in 0..3 {
            raw[i] += noise(self.config.force_noise, &mut self.rng);
            raw[i + 3] += noise(self.config.moment_noise, &mut self.rng);
        }
        self.output = match self.config.cutoff_hz {
            Some(fc) if self.primed => {
                let alpha = 1.0 - (-2.0 * std::f64::consts::PI * fc * self.config.dt).exp();
                self.output + (raw - self.output) * alpha
            }
            _ => raw,
        };
        self.primed = true;
    }

    pub fn output(&self) -> Vector6<f64> {
        self.output
    }
}

/// Rapier's friction directions for a contact whose force on body 1 points along `dir1`:
/// `orthonormal_vector` (the second Pixar basis vector) and `dir1 × it` — mirrored from
/// `rapier3d/src/dynamics/solver/contact_constraint/mod.rs`, which makes them a function of
/// the normal only. A test checks the sensed friction against μ·N.
pub fn rapier_tangents(d: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let sign = 1f64.copysign(d.z);
    let a = -1.0 / (sign + d.z);
    let b = d.x * d.y * a;
    let t1 = Vector3::new(b, sign + d.y * d.y * a, -d.y);
    (t1, d.cross(&t1))
}
