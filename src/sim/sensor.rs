//! The wrist force/torque sensor, and the mapping of the script's tool compliance onto
//! rapier's contact softness.

pub use crate::plant::ContactReading;
use nalgebra::{Isometry3, Vector3, Vector6};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// What the wrist sensor measures and its imperfections, all ideal by default; the noise
/// is seeded, so runs repeat exactly. [`SensorConfig::realistic`] is the benchmark's sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorConfig {
    /// Measure the wrench the tool transmits through the sensor — contact plus weight minus
    /// the tool's inertial wrench, so the felt's spring-damper and the tool's mass filter
    /// what the flange feels, as on a real wrist — instead of the contact impulses plus the
    /// static weight.
    pub transmission: bool,
    /// Control ticks between a physics step and the reading the controller gets (a real
    /// sensor and its bus are about one tick late).
    pub delay_ticks: usize,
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
            transmission: false,
            delay_ticks: 0,
            force_noise: 0.0,
            moment_noise: 0.0,
            offset: [0.0; 6],
            cutoff_hz: None,
            seed: 0,
            dt: 1e-3,
        }
    }
}

impl SensorConfig {
    /// A wrist sensor as bought: the transmitted wrench, one tick late, with white noise
    /// of 0.1 N and 0.005 N·m (an ATI Mini45 class sensor at 1 kHz is 0.05–0.1 N) and a
    /// bias of about 1 N that `zero sensor` removes (docs/method.md §13).
    pub fn realistic(seed: u64) -> Self {
        SensorConfig {
            transmission: true,
            delay_ticks: 1,
            force_noise: 0.1,
            moment_noise: 0.005,
            offset: [0.8, -0.5, 1.2, 0.02, -0.015, 0.01],
            cutoff_hz: None,
            seed,
            dt: 1e-3,
        }
    }
}

/// The wrench the tool body exerts on the sensor, world axes, moment about the nominal
/// TCP: what a wrist sensor carries before its own imperfections.
#[derive(Clone, Copy, Debug, Default)]
pub struct Load {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
}

impl Load {
    /// Newton–Euler on the tool body: the flange holds it with `F_j = m a − F_c − m g`, so
    /// the tool pushes the flange with `−F_j = F_c + m g − m a` (and the matching moment,
    /// `I α + ω × I ω` about the centre of mass). `inertial` is `(m a, I α + ω × I ω)`;
    /// `None` gives the static reading (contact plus weight).
    pub fn on_sensor(
        contact: &ContactReading,
        tcp: &Vector3<f64>,
        tool_mass: f64,
        tool_com: &Vector3<f64>,
        inertial: Option<(Vector3<f64>, Vector3<f64>)>,
    ) -> Self {
        let weight = crate::robot::dynamics::GRAVITY * tool_mass;
        let lever = tool_com - tcp;
        let mut force = contact.force + weight;
        let mut moment = contact.moment + lever.cross(&weight);
        if let Some((ma, spin)) = inertial {
            force -= ma;
            moment -= spin + lever.cross(&ma);
        }
        Load { force, moment }
    }
}

pub struct Sensor {
    config: SensorConfig,
    rng: rand::rngs::ChaCha8Rng,
    output: Vector6<f64>,
    primed: bool,
    /// Readings not yet delivered, oldest first (at most `delay_ticks + 1`).
    pending: std::collections::VecDeque<Vector6<f64>>,
}

/// The REPL's `undo` puts back a copy of the world (sim/snapshot.rs): the copy's noise
/// generator goes on from the same word of the same stream (chacha20 offers no `Clone`,
/// but its state round-trips exactly).
impl Clone for Sensor {
    fn clone(&self) -> Sensor {
        Sensor {
            config: self.config,
            rng: rand::rngs::ChaCha8Rng::deserialize_state(&self.rng.serialize_state()),
            output: self.output,
            primed: self.primed,
            pending: self.pending.clone(),
        }
    }
}

impl Sensor {
    pub fn new(config: SensorConfig) -> Self {
        Sensor {
            config,
            rng: rand::rngs::ChaCha8Rng::seed_from_u64(config.seed),
            output: Vector6::zeros(),
            primed: false,
            pending: std::collections::VecDeque::with_capacity(config.delay_ticks + 1),
        }
    }

    /// Take one reading of `load` (world axes, about the TCP) in the sensor's frame — the
    /// TCP's axes — with bias, noise, filter and delay applied.
    pub fn measure(&mut self, load: &Load, tcp: &Isometry3<f64>) {
        let inv = tcp.rotation.inverse();
        let (f, m) = (inv * load.force, inv * load.moment);
        let mut raw = Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z) + Vector6::from(self.config.offset);
        let noise = |std: f64, rng: &mut rand::rngs::ChaCha8Rng| {
            Normal::new(0.0, std).map_or(0.0, |n| if std > 0.0 { n.sample(rng) } else { 0.0 })
        };
        for i in 0..3 {
            raw[i] += noise(self.config.force_noise, &mut self.rng);
            raw[i + 3] += noise(self.config.moment_noise, &mut self.rng);
        }
        let filtered = match (self.config.cutoff_hz, self.pending.back()) {
            (Some(fc), Some(last)) if self.primed => {
                let alpha = 1.0 - (-2.0 * std::f64::consts::PI * fc * self.config.dt).exp();
                last + (raw - last) * alpha
            }
            _ => raw,
        };
        self.primed = true;
        self.pending.push_back(filtered);
        // Until the pipe is full the oldest reading is repeated (the sensor's first sample).
        while self.pending.len() > self.config.delay_ticks + 1 {
            self.pending.pop_front();
        }
        self.output = self.pending.front().copied().unwrap_or(filtered);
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
