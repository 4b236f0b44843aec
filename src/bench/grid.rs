//! The sweep's axes and its cells. A cell is one run of one scene script: everything that
//! makes it differ from its neighbours is in [`Cell`], and its id names it on the command
//! line (`--cell`), in file names and in the tables.

use crate::plan::{ForceLoop, Policy};
use serde::{Deserialize, Serialize};

/// The part, tool and contact of a cell (docs/results.md, "Scenes").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scene {
    /// The seed's experiment: an eraser flat on a vertical whiteboard (face contact).
    Whiteboard,
    /// The same eraser on a horizontal board (gravity along the normal).
    Horizontal,
    /// A ball tool on a plate: point contact, force only.
    Ball,
    /// A file fed along the top edge of a block: line contact (`follow edge`).
    Edge,
}

/// How the real surface differs from the one the controller assumes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mismatch {
    /// The surface is where the script says.
    Exact,
    /// Tilted by 1° about the board's x axis (the slope runs along the wipe) and 2 mm farther.
    Tilt1Offset2,
    /// Tilted by 1° and nowhere farther (the offset study).
    Tilt1,
    /// Tilted by 2°, and nowhere farther (the first sweeps' "2° tilt").
    Tilt2,
    /// Tilted by 2° and 2 mm farther, like the 1° board.
    Tilt2Offset2,
}

impl Mismatch {
    /// Every surface a cell can have; each scene's pre-contact pose clears all of them
    /// (`bench::scene`).
    pub const ALL: [Mismatch; 5] = [
        Mismatch::Exact,
        Mismatch::Tilt1Offset2,
        Mismatch::Tilt1,
        Mismatch::Tilt2,
        Mismatch::Tilt2Offset2,
    ];

    /// The real part's tilt about its frame's x axis, deg (the script's `deviation`).
    pub fn tilt_deg(self) -> f64 {
        match self {
            Mismatch::Exact => 0.0,
            Mismatch::Tilt1Offset2 | Mismatch::Tilt1 => 1.0,
            Mismatch::Tilt2 | Mismatch::Tilt2Offset2 => 2.0,
        }
    }

    /// The real part's offset along its frame's z axis (into the part: farther), mm.
    pub fn offset_mm(self) -> f64 {
        match self {
            Mismatch::Tilt1Offset2 | Mismatch::Tilt2Offset2 => 2.0,
            Mismatch::Exact | Mismatch::Tilt1 | Mismatch::Tilt2 => 0.0,
        }
    }
}

/// Which friction the controller compensates (docs/method.md §11.10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Friction {
    /// A pre-measured μ (the seed's method, [0081]).
    Fixed,
    /// The sensed tangential force (`friction sensor`).
    Sensor,
}

/// Which parts of the plant are realistic (all by default) or ideal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Realism {
    /// The sensor reads the transmitted wrench, one tick late, with noise and bias.
    pub sensor: bool,
    /// The controller's link and tool masses are off by ±5 %.
    pub model: bool,
    /// The controller's μ is 0.30 on a 0.35 board (ideal: 0.35).
    pub friction: bool,
}

impl Realism {
    pub const REALISTIC: Realism = Realism {
        sensor: true,
        model: true,
        friction: true,
    };
}

/// One run of the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub scene: Scene,
    pub policy: Policy,
    /// Nominal path speed, m/s.
    pub speed: f64,
    pub mismatch: Mismatch,
    pub force_loop: ForceLoop,
    pub friction: Friction,
    /// Natural frequency of the motion loop's translation, Hz (rotation at twice it);
    /// `None`: the defaults (K = 3000 N/m over M = 2 kg, 6.2 Hz; 12.3 Hz in rotation).
    pub motion_hz: Option<f64>,
    pub realism: Realism,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Cell {
    /// A stable, file-name-safe id: `whiteboard-case1-0.20-tilt1off2-damped-fixed-default`
    /// (plus `-ideal-…` for each part switched to ideal, `-seedN` for another seed).
    /// Injective: the speed is written with two decimals when that reads back as the same
    /// number, else in full (`0.205`), so cells whose speeds differ anywhere get other ids.
    pub fn id(&self) -> String {
        let two = format!("{:.2}", self.speed);
        let speed = if two.parse::<f64>().ok() == Some(self.speed) {
            two
        } else {
            crate::number::Num(self.speed).to_string()
        };
        let mut id = format!(
            "{}-{}-{speed}-{}-{}-{}-{}",
            scene_name(self.scene),
            self.policy.name(),
            mismatch_name(self.mismatch),
            loop_name(self.force_loop),
            friction_name(self.friction),
            self.motion_hz.map_or("default".to_string(), |f| format!("{f}hz")),
        );
        for (on, part) in [
            (self.realism.sensor, "sensor"),
            (self.realism.model, "model"),
            (self.realism.friction, "mu"),
        ] {
            if !on {
                id.push_str("-ideal");
                id.push_str(part);
            }
        }
        if self.seed != 0 {
            id.push_str(&format!("-seed{}", self.seed));
        }
        id
    }
}

pub fn scene_name(s: Scene) -> &'static str {
    match s {
        Scene::Whiteboard => "whiteboard",
        Scene::Horizontal => "horizontal",
        Scene::Ball => "ball",
        Scene::Edge => "edge",
    }
}

pub fn mismatch_name(m: Mismatch) -> &'static str {
    match m {
        Mismatch::Exact => "exact",
        Mismatch::Tilt1Offset2 => "tilt1off2",
        Mismatch::Tilt1 => "tilt1",
        Mismatch::Tilt2 => "tilt2",
        Mismatch::Tilt2Offset2 => "tilt2off2",
    }
}

/// How a table heads the mismatch.
pub fn mismatch_label(m: Mismatch) -> &'static str {
    match m {
        Mismatch::Exact => "exact surface",
        Mismatch::Tilt1Offset2 => "1° tilt + 2 mm",
        Mismatch::Tilt1 => "1° tilt, no offset",
        Mismatch::Tilt2 => "2° tilt, no offset",
        Mismatch::Tilt2Offset2 => "2° tilt + 2 mm",
    }
}

pub fn loop_name(l: ForceLoop) -> &'static str {
    match l {
        ForceLoop::Damped => "damped",
        ForceLoop::Literal => "literal",
    }
}

pub fn friction_name(f: Friction) -> &'static str {
    match f {
        Friction::Fixed => "fixed",
        Friction::Sensor => "sensor",
    }
}

/// The full name every table prints for a law (docs/method.md §11.5, §11.6, §11.14).
pub fn policy_label(p: Policy) -> String {
    match p {
        Policy::Case1 => "case 1 (Khatib operational-space hybrid)".into(),
        Policy::Case2 => "case 2".into(),
        Policy::Case3 => "case 3".into(),
        Policy::Case4 => "case 4".into(),
        Policy::JointHybrid => "joint-hybrid (IK + joint PD + JᵀSF)".into(),
        Policy::RaibertCraig => "raibert-craig (kinematic hybrid)".into(),
        Policy::NoSeparation => "no-separation (eq. 9, virtual targets off)".into(),
        Policy::ComputedTorque => "computed-torque joint-hybrid (Fig. 5 + model)".into(),
        Policy::JointPd => "joint-pd (industrial diagonal joint PD)".into(),
        Policy::Law(l) => l.switches(),
    }
}

/// The laws of `--suite ablation`: the full factorial of the switches (space, gains,
/// feed-forward, filter, virtual targets, force loop; 64 points, case 1 and the baselines
/// among them under their names) and the industrial diagonal joint PD.
pub fn ablation_laws() -> Vec<Policy> {
    let mut laws: Vec<Policy> = crate::plan::Law::all()
        .into_iter()
        .filter(|l| !l.diagonal)
        .map(Policy::from_law)
        .collect();
    laws.push(Policy::JointPd);
    laws
}

/// The values of every axis of a sweep; the cells are their product.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub scenes: Vec<Scene>,
    pub policies: Vec<Policy>,
    pub speeds: Vec<f64>,
    pub mismatches: Vec<Mismatch>,
    pub loops: Vec<ForceLoop>,
    pub frictions: Vec<Friction>,
    pub motion_hz: Vec<Option<f64>>,
    pub realism: Realism,
    /// The first noise seed, and how many seeds every cell runs (`seed … seed + seeds − 1`).
    pub seed: u64,
    pub seeds: u64,
}

/// Noise seeds per cell unless `--seeds` says otherwise.
pub const DEFAULT_SEEDS: u64 = 5;

impl Grid {
    /// The seed's Table 1 sweep: every named law × 0.1–1.0 m/s × four surfaces × both loops
    /// on the vertical whiteboard, with the realistic plant. Not 1.2 m/s: the bench scene at
    /// 1.2 m/s fails the check (E049, joint 4 over 80 % of its speed limit), so its cells
    /// could only be refused (a tester read the default's refused cells as protective
    /// stops; the published sweep ran `--speeds 0.1,0.2,0.5,1.0`). `--speeds` still asks
    /// for it.
    pub fn seed_table() -> Grid {
        Grid {
            scenes: vec![Scene::Whiteboard],
            policies: Policy::ALL.to_vec(),
            speeds: vec![0.1, 0.2, 0.5, 1.0],
            mismatches: vec![
                Mismatch::Exact,
                Mismatch::Tilt1Offset2,
                Mismatch::Tilt2,
                Mismatch::Tilt2Offset2,
            ],
            loops: vec![ForceLoop::Damped, ForceLoop::Literal],
            frictions: vec![Friction::Fixed],
            motion_hz: vec![None],
            realism: Realism::REALISTIC,
            seed: 0,
            seeds: DEFAULT_SEEDS,
        }
    }

    /// `--quick`: every law at 0.2 and 1.0 m/s on the 1° + 2 mm board, damped loop.
    pub fn quick() -> Grid {
        Grid {
            speeds: vec![0.2, 1.0],
            mismatches: vec![Mismatch::Tilt1Offset2],
            loops: vec![ForceLoop::Damped],
            ..Grid::seed_table()
        }
    }

    /// `--suite ablation`: the factorial design of the law's ingredients on the seed's board
    /// (1° + 2 mm, damped loop, fixed μ) at the seed's two speeds.
    pub fn ablation() -> Grid {
        Grid {
            policies: ablation_laws(),
            speeds: vec![0.2, 1.0],
            mismatches: vec![Mismatch::Tilt1Offset2],
            loops: vec![ForceLoop::Damped],
            ..Grid::seed_table()
        }
    }

    /// Beyond the seed: other contacts, sensed friction and the motion-loop stiffness.
    pub fn beyond() -> Grid {
        Grid {
            scenes: vec![Scene::Whiteboard, Scene::Horizontal, Scene::Ball, Scene::Edge],
            speeds: vec![0.2, 1.0],
            mismatches: vec![Mismatch::Tilt1Offset2],
            loops: vec![ForceLoop::Damped],
            frictions: vec![Friction::Fixed, Friction::Sensor],
            motion_hz: vec![Some(4.0), Some(8.0), Some(12.0), Some(16.0)],
            ..Grid::seed_table()
        }
    }

    /// Every cell, in a fixed order (scene, mismatch, loop, friction, stiffness, policy, speed,
    /// seed).
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        for &scene in &self.scenes {
            for &mismatch in &self.mismatches {
                for &force_loop in &self.loops {
                    for &friction in &self.frictions {
                        for &motion_hz in &self.motion_hz {
                            for &policy in &self.policies {
                                for &speed in &self.speeds {
                                    for k in 0..self.seeds.max(1) {
                                        cells.push(Cell {
                                            scene,
                                            policy,
                                            speed,
                                            mismatch,
                                            force_loop,
                                            friction,
                                            motion_hz,
                                            realism: self.realism,
                                            seed: self.seed + k,
                                        });
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        cells
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 19.6: cells whose speeds differ only in the third decimal (or further) get
    /// other ids, so no result overwrites another; the two-decimal ids stay as they were.
    #[test]
    fn cell_ids_differ_when_speeds_differ_in_the_third_decimal() {
        let base = Grid::quick().cells()[0];
        let with = |speed: f64| Cell { speed, ..base }.id();
        let speeds = [0.2, 0.201, 0.202, 0.2001, 0.205, 0.21, 1.0, 1.0000001];
        let ids: std::collections::BTreeSet<String> = speeds.iter().map(|&v| with(v)).collect();
        assert_eq!(ids.len(), speeds.len(), "{ids:?}");
        assert!(with(0.2).contains("-0.20-"), "{}", with(0.2));
        assert!(with(0.201).contains("-0.201-"), "{}", with(0.201));
    }
}
