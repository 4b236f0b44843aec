//! The scene script of a cell. Every cell is an ordinary task script — the same scene, path,
//! acceleration limit and supervision for every law; only the policy, speed, surface,
//! force loop, friction source and motion stiffness differ — so any cell can be re-run
//! with `tactus run` (its script is written next to the results).

use super::grid::{Cell, Friction, Mismatch, Scene};
use crate::plan::ForceLoop;

/// The board's friction; the controller's μ is 0.30 with a realistic plant (docs/results.md).
pub const BOARD_MU: f64 = 0.35;
pub const CONTROLLER_MU: f64 = 0.30;
/// The impedance's inertia (the defaults): the stiffness axis sets `K = M ω²`.
const MASS: f64 = 2.0;
const ROT_INERTIA: f64 = 0.05;

/// The script of `cell`, named `<id>.tact`.
pub fn script(cell: &Cell) -> String {
    let mut s = format!(
        "// tactus bench policies, cell {}\n// Re-run it: tactus run {}.tact{}\ntask \"bench {}\"\nrobot rpy6 from \"robots/rpy6.urdf\"\n",
        cell.id(),
        cell.id(),
        run_flags(cell),
        cell.id()
    );
    s.push_str(match cell.scene {
        Scene::Whiteboard | Scene::Horizontal => ERASER,
        Scene::Ball => BALL,
        Scene::Edge => FILE,
    });
    s.push_str(&scene_body(cell));
    s
}

/// The `tactus run` flags that give a cell's plant.
pub fn run_flags(cell: &Cell) -> String {
    let r = cell.realism;
    let mut f = String::new();
    if r.sensor {
        f.push_str(" --sensor realistic");
    }
    if r.model {
        f.push_str(" --model-error 5");
    }
    if cell.seed != 0 {
        f.push_str(&format!(" --seed {}", cell.seed));
    }
    f
}

const ERASER: &str = "tool eraser {\n    mass 0.15 kg\n    tcp (0, 0, 0.045) m\n    shape box (0.12, 0.05, 0.03) m\n    compliance stiffness 20000 N/m damping 200 Ns/m\n}\n";
/// Half the eraser's width (its 0.05 m side runs along the wipe) and the ball's and the
/// file's radius, m: how far the tools reach along a tilted part's slope.
const ERASER_HALF_WIDTH: f64 = 0.025;
const ROUND_TOOL_RADIUS: f64 = 0.02;
const BALL: &str = "tool ball {\n    mass 0.2 kg\n    tcp (0, 0, 0.06) m\n    shape sphere radius 0.02 m\n    compliance stiffness 20000 N/m damping 200 Ns/m\n}\n";
const FILE: &str =
    "tool file {\n    mass 0.4 kg\n    tcp (0, 0, 0.08) m\n    shape cylinder radius 0.02 m length 0.01 m\n}\n";

/// The `deviation` clause of the real part, from the mismatch's declared tilt and offset.
fn deviation(m: Mismatch) -> String {
    let mut parts = Vec::new();
    if m.tilt_deg() != 0.0 {
        parts.push(format!("tilt {} deg about x", m.tilt_deg()));
    }
    if m.offset_mm() != 0.0 {
        parts.push(format!("offset {} mm along z", m.offset_mm()));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!("\n    deviation {}", parts.join(", "))
    }
}

/// How far the tool's working face is from the *declared* surface when the sensor is tared:
/// the seed's 1 cm ("1 cm off the board").
pub const CLEARANCE: f64 = 0.01;

/// The stand-off of the pre-contact pose, along the approach, m: `CLEARANCE` off the declared
/// surface, plus as much as the worst real surface of [`Mismatch::ALL`] comes closer. Every
/// mismatch tilts the part about its frame's x axis (through the frame's origin) and offsets it
/// along z; a face point `reach` from that axis along the slope, tilted by θ and offset by d,
/// is `y sin θ + (s + d) cos θ` off the real plane at stand-off `s`, so `s = (CLEARANCE + reach
/// sin θ) / cos θ − d` keeps it `CLEARANCE` off. `approach_cos` is the cosine between the
/// approach and the face's normal (1 on a board; the edge's faces are 45° off its bisector):
/// the extra stand-off is divided by it. The same stand-off for every mismatch, so that
/// cells differ only in the real part (the script does not know which one it meets); rounded
/// up to 0.1 mm.
fn stand_off(reach: f64, approach_cos: f64) -> f64 {
    let worst = Mismatch::ALL
        .iter()
        .map(|m| {
            let (t, d) = (m.tilt_deg().to_radians(), m.offset_mm() * 1e-3);
            (CLEARANCE + reach * t.sin()) / t.cos() - d - CLEARANCE
        })
        .fold(0.0, f64::max);
    ((CLEARANCE + worst / approach_cos) * 1e4).ceil() / 1e4
}

fn friction_line(cell: &Cell) -> String {
    match cell.friction {
        Friction::Sensor => "friction sensor\n".to_string(),
        Friction::Fixed if cell.realism.friction => format!("friction {CONTROLLER_MU}\n"),
        Friction::Fixed => format!("friction {BOARD_MU}\n"),
    }
}

/// The `gains { … }` clause: the force loop, and the motion stiffness when it is an axis.
fn gains(cell: &Cell) -> String {
    let mut g = format!(
        "gains {{ force_loop {}",
        match cell.force_loop {
            ForceLoop::Damped => "damped",
            ForceLoop::Literal => "literal",
        }
    );
    if let Some(hz) = cell.motion_hz {
        let w = 2.0 * std::f64::consts::PI * hz;
        let k = MASS * w * w;
        let kr = ROT_INERTIA * (2.0 * w) * (2.0 * w);
        g.push_str(&format!("; stiffness {k:.1} N/m, {kr:.2} Nm/rad"));
    }
    g.push_str(" }");
    g
}

/// A flat part wiped along its y axis through its centre: the whiteboard, the table-top
/// board and the ball's plate differ only in these.
struct Board {
    /// `NAME at … rpy …`: the frame's name is the first word.
    frame: &'static str,
    /// `NAME box (…) m`.
    workpiece: &'static str,
    /// Joint angles, deg.
    start: &'static str,
    /// The wipe runs from y = −half to +half, m.
    half_length: f64,
    /// The tool's half-extent along the wipe (the slope of a tilted board), m.
    tool_half_width: f64,
    /// The moment clause (empty for a tool without a face).
    moments: &'static str,
    tilt_limit: u32,
}

fn board_wipe(cell: &Cell, b: &Board) -> String {
    let (policy, speed, dev, fr, gains) = (
        cell.policy.name(),
        cell.speed,
        deviation(cell.mismatch),
        friction_line(cell),
        gains(cell),
    );
    let name = b.frame.split_whitespace().next().unwrap_or("board");
    let (frame, workpiece, start, half, moments, tilt) =
        (b.frame, b.workpiece, b.start, b.half_length, b.moments, b.tilt_limit);
    let s = stand_off(half + b.tool_half_width, 1.0);
    format!(
        "frame {frame}\n\
         workpiece {workpiece} at {name} {{\n    friction {BOARD_MU}{dev}\n}}\n{fr}\
         start joints {start} deg\n\
         first = pose in {name} (0, -{half:.2}, -{s:.4}) m\n\
         move linear to first speed 0.25 m/s\nzero sensor\n\
         contact in {name} {{\n    approach +z speed 0.02 m/s\n    until force z >= 8 N within 3 s\n}}\n\
         wipe in {name} {{\n    force z 10 N{moments}\n    path line to (0, {half:.2}, 0) m\n    speed {speed} m/s\n    accel 5 m/s^2\n    policy {policy}\n    {gains}\n    limit force 40 N, tilt {tilt} deg\n    ramp 0.2 s\n    settle 0.3 s\n    on contact_lost abort\n}}\n"
    )
}

/// Where the file starts along the edge, m (it is fed from −this to +this).
const EDGE_START: f64 = 0.12;

fn scene_body(cell: &Cell) -> String {
    let policy = cell.policy.name();
    let speed = cell.speed;
    let dev = deviation(cell.mismatch);
    let fr = friction_line(cell);
    let gains = gains(cell);
    match cell.scene {
        // The seed's board (programs/wipe_whiteboard.tact): upright in front of the arm.
        Scene::Whiteboard => board_wipe(
            cell,
            &Board {
                frame: "board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg",
                workpiece: "whiteboard box (0.9, 1.2, 0.02) m",
                start: "(0, 40, 85, 0, -35, 0)",
                half_length: 0.30,
                tool_half_width: ERASER_HALF_WIDTH,
                moments: "\n    moment x 0 Nm, y 0 Nm",
                tilt_limit: 5,
            },
        ),
        // The same eraser on a table-top board, z pointing down into it.
        Scene::Horizontal => board_wipe(
            cell,
            &Board {
                frame: "board at (0.60, 0, 0.15) m rpy (180, 0, 0) deg",
                workpiece: "whiteboard box (0.6, 0.9, 0.02) m",
                start: "(0, 35, 95, 0, 50, 0)",
                half_length: 0.25,
                tool_half_width: ERASER_HALF_WIDTH,
                moments: "\n    moment x 0 Nm, y 0 Nm",
                tilt_limit: 5,
            },
        ),
        // A ball rolling-sliding on a plate: only the normal force is controlled.
        Scene::Ball => board_wipe(
            cell,
            &Board {
                frame: "plate at (0.60, 0, 0.15) m rpy (180, 0, 0) deg",
                workpiece: "plate box (0.6, 0.9, 0.02) m",
                start: "(0, 35, 95, 0, 50, 0)",
                half_length: 0.25,
                tool_half_width: ROUND_TOOL_RADIUS,
                moments: "",
                tilt_limit: 45,
            },
        ),
        // programs/deburr_edge.tact's block, the file fed along its edge.
        Scene::Edge => {
            let s = stand_off(EDGE_START + ROUND_TOOL_RADIUS, std::f64::consts::FRAC_1_SQRT_2);
            format!(
            "frame part at (0.72, 0, 0.20) m rpy (180, 0, 0) deg\n\
             frame edge at (-0.05, 0, 0) m rpy (0, 45, 0) deg in part\n\
             workpiece block box (0.10, 0.30, 0.10) m at part {{\n    friction {BOARD_MU}{dev}\n}}\n{fr}\
             start joints (0, 30, 95, 0, -40, 0) deg\n\
             above = pose in edge (0, -{EDGE_START:.2}, -{s:.4}) m\n\
             move linear to above speed 0.1 m/s\nzero sensor\n\
             contact in edge {{\n    approach +z speed 0.01 m/s\n    until force z >= 10 N within 3 s\n}}\n\
             follow edge in edge {{\n    edge from (0, -0.12, 0) m to (0, 0.12, 0) m\n    force z 15 N\n    speed {speed} m/s\n    accel 5 m/s^2\n    policy {policy}\n    {gains}\n    limit force 60 N\n    ramp 0.3 s\n    settle 0.2 s\n}}\n"
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::grid::{Friction, Realism};
    use crate::plan::{from_pose, Policy, StepKind};

    /// The least gap between the tool and the real part when the sensor is tared, m: half the
    /// seed's 1 cm, so that the pose's tracking error (well under a millimetre after the
    /// move) cannot bring the tool into contact.
    const MARGIN: f64 = 0.005;

    const SCENES: [Scene; 4] = [Scene::Whiteboard, Scene::Horizontal, Scene::Ball, Scene::Edge];

    fn cell(scene: Scene, mismatch: Mismatch) -> Cell {
        Cell {
            scene,
            policy: Policy::Case1,
            speed: 0.2,
            mismatch,
            force_loop: ForceLoop::Damped,
            friction: Friction::Fixed,
            motion_hz: None,
            realism: Realism::REALISTIC,
            seed: 0,
        }
    }

    /// The gap between the tool and the real part at the pose where `script` tares the sensor
    /// (the target of the last linear move before `zero sensor`), and how many tares it has.
    fn tare_clearance(script: &str) -> (f64, usize) {
        let source = crate::diag::SourceFile::new("scene.tact", script.to_string());
        let (plan, diags) = crate::plan::compile(&source, &crate::bundled::loader());
        let plan = plan.unwrap_or_else(|| panic!("{script}\n{diags:?}"));
        let (mut at, mut gap, mut tares) = (None, f64::INFINITY, 0);
        for step in &plan.steps {
            match &step.kind {
                StepKind::MoveLinear { target, .. } => at = Some(from_pose(target)),
                StepKind::ZeroSensor => {
                    let pose = at.expect("a linear move before the tare");
                    gap = gap.min(crate::sim::tool_clearance(&plan, &pose));
                    tares += 1;
                }
                _ => {}
            }
        }
        (gap, tares)
    }

    #[test]
    fn every_scene_tares_out_of_contact_on_every_real_surface() {
        for scene in SCENES {
            for m in Mismatch::ALL {
                let (gap, tares) = tare_clearance(&script(&cell(scene, m)));
                assert_eq!(tares, 1, "{scene:?}");
                assert!(
                    gap >= MARGIN,
                    "{scene:?} on {m:?}: the tool is {:.2} mm off the real part at the tare (< {:.1} mm)",
                    gap * 1e3,
                    MARGIN * 1e3
                );
            }
        }
    }

    #[test]
    fn on_the_declared_board_the_tool_is_the_stand_off_away() {
        // The clearance is measured on the simulator's colliders, the stand-off derived from
        // the geometry: on an exact board they agree, face parallel to the board.
        for (scene, half, width) in [
            (Scene::Whiteboard, 0.30, ERASER_HALF_WIDTH),
            (Scene::Horizontal, 0.25, ERASER_HALF_WIDTH),
            (Scene::Ball, 0.25, ROUND_TOOL_RADIUS),
        ] {
            let (gap, _) = tare_clearance(&script(&cell(scene, Mismatch::Exact)));
            let s = stand_off(half + width, 1.0);
            assert!((gap - s).abs() < 1e-4, "{scene:?}: {gap} m vs {s} m");
            assert!(s > CLEARANCE, "{scene:?}");
        }
    }

    #[test]
    fn the_old_one_centimetre_stand_off_tared_in_contact_on_the_two_degree_board() {
        // The scene before the stand-off was derived: 1 cm off the declared board. On the 2°
        // board without the offset the eraser's far edge was 1.3 mm inside the real board,
        // and with the 2 mm offset it cleared it by 0.7 mm, under the margin.
        // The checker now refuses the first: its move to the stand-off sweeps the eraser
        // into the board (E076).
        let old = |m| {
            let s = script(&cell(Scene::Whiteboard, m));
            let new = format!("(0, -0.30, -{:.4}) m", stand_off(0.30 + ERASER_HALF_WIDTH, 1.0));
            assert!(s.contains(&new));
            s.replace(&new, "(0, -0.30, -0.01) m")
        };
        let source = crate::diag::SourceFile::new("scene.tact", old(Mismatch::Tilt2));
        let (plan, diags) = crate::plan::compile(&source, &crate::bundled::loader());
        assert!(plan.is_none());
        assert!(
            diags.iter().all(|d| d.code == crate::diag::Code::E076) && format!("{diags:?}").contains("1.3 mm inside"),
            "{diags:?}"
        );
        let tilt2off2 = tare_clearance(&old(Mismatch::Tilt2Offset2)).0;
        assert!(tilt2off2 > 0.0 && tilt2off2 < MARGIN, "{tilt2off2}");
    }
}
