//! `tactus robot info|ik`: inspect a URDF the way Tactus sees it.

use crate::plan::step::from_pose;
use crate::robot::ik::IkOptions;
use crate::robot::RobotModel;
use clap::Subcommand;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum RobotCmd {
    /// Joints, limits and, at a configuration, the tip pose, Jacobian, mass matrix and gravity torques.
    #[command(
        after_help = "The Jacobian's rows are linear x, y, z then angular x, y, z, in world-aligned axes, \
with the tip link's origin as reference point. The mass matrix is that of the rigid bodies \
(without armature); gravity is 9.81 m/s² along −z."
    )]
    Info {
        urdf: PathBuf,
        /// Tip link of the chain (default: the deepest leaf).
        #[arg(long)]
        tip: Option<String>,
        /// Joint angles in rad, comma separated (default: all zero).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Option<Vec<f64>>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics (eq. 6, docs/method.md §4): joint angles for a tip pose, or for a
    /// TCP pose in a script's frame.
    #[command(
        after_help = "With URDF, --pose is the tip link's pose in the robot base frame: x,y,z in m, \
roll,pitch,yaw in rad (URDF convention: fixed axes x, then y, then z). With --script FILE \
--frame NAME instead, the script's robot and tool are used and --pose is the tool centre \
point's pose in the frame NAME (or `world`), in the script's units: x,y,z in m and \
roll,pitch,yaw in deg, as in `pose in NAME (x, y, z) m rpy (r, p, y) deg`; the warm start is \
the script's start. The script need not check clean: its robot, tool and frames are used."
    )]
    Ik {
        /// Robot description (not with --script).
        #[arg(required_unless_present = "script", conflicts_with = "script")]
        urdf: Option<PathBuf>,
        #[arg(long, conflicts_with = "script")]
        tip: Option<String>,
        /// Use this script's robot, tool and frames; --pose is then the TCP in --frame, m and deg.
        #[arg(long, requires = "frame")]
        script: Option<PathBuf>,
        /// The script frame --pose is given in (with --script; `world` is the robot base).
        #[arg(long, requires = "script")]
        frame: Option<String>,
        /// Target pose: x,y,z (m), roll,pitch,yaw (rad for a URDF's tip link; deg with --script).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, required = true)]
        pose: Vec<f64>,
        /// Warm-start joint angles in rad (default: mid-range, or the script's start).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        seed_q: Option<Vec<f64>>,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Serialize)]
struct JointInfo {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    lower: f64,
    upper: f64,
}

#[derive(Serialize)]
struct PoseJson {
    position: [f64; 3],
    quaternion: [f64; 4],
}

#[derive(Serialize)]
struct Info {
    joints: Vec<JointInfo>,
    tip: String,
    q: Vec<f64>,
    pose: PoseJson,
    jacobian: Vec<Vec<f64>>,
    mass_matrix: Vec<Vec<f64>>,
    gravity: Vec<f64>,
}

/// What a `--q` held, for its error: how many, and the first that is not a usable angle
/// (a tester's `--q NaN,0,0,0,0,0` was told "got 6").
fn got(q: &[f64]) -> String {
    match q.iter().position(|v| !(v.is_finite() && v.abs() <= MAX_ANGLE)) {
        Some(i) => format!("{} with angle {} = {}", q.len(), i + 1, q[i]),
        None => q.len().to_string(),
    }
}

/// A URDF file's model; the exit status when it cannot be used (2 unreadable, 1 invalid),
/// the error printed. `robot` and `bench ik` alike.
pub(super) fn load(urdf: &std::path::Path, tip: Option<&str>) -> Result<RobotModel, u8> {
    RobotModel::from_urdf_file(urdf, tip).map_err(|e| match e {
        crate::robot::ModelError::Read { .. } => {
            tell!("error: {e}");
            super::EXIT_USAGE
        }
        e => {
            tell!("error: {}: {e}", urdf.display());
            super::EXIT_FAILED
        }
    })
}

/// Everything `robot info` reports, at configuration `q`.
fn info(model: &RobotModel, q: &[f64]) -> Info {
    let n = model.dof();
    let f = model.frames(q);
    let (jac, pose) = model.jacobian(&f, &Isometry3::identity());
    let m = model.crba(&f);
    let g = model.rnea(&f, &vec![0.0; n], &vec![0.0; n], &crate::robot::dynamics::GRAVITY);
    let quat = pose.rotation.coords;
    let s = if quat[3] < 0.0 { -1.0 } else { 1.0 };
    Info {
        joints: model
            .joints
            .iter()
            .map(|j| JointInfo {
                name: j.name.clone(),
                kind: j.kind.urdf_name(),
                lower: j.lower,
                upper: j.upper,
            })
            .collect(),
        tip: model.tip.clone(),
        q: q.to_vec(),
        pose: PoseJson {
            position: pose.translation.vector.into(),
            quaternion: [s * quat[0], s * quat[1], s * quat[2], s * quat[3]],
        },
        jacobian: (0..6).map(|r| (0..n).map(|c| jac[(r, c)]).collect()).collect(),
        mass_matrix: (0..n).map(|r| (0..n).map(|c| m[(r, c)]).collect()).collect(),
        gravity: g.as_slice()[..n].to_vec(),
    }
}

pub fn run(cmd: RobotCmd) -> u8 {
    match cmd {
        RobotCmd::Info { urdf, tip, q, json } => {
            let model = match load(&urdf, tip.as_deref()) {
                Ok(m) => m,
                Err(c) => return c,
            };
            let q = q.unwrap_or_else(|| vec![0.0; model.dof()]);
            if q.len() != model.dof() || !plausible(&q, MAX_ANGLE) {
                tell!(
                    "error: --q needs {} finite joint angles (|q| ≤ {MAX_ANGLE} rad), got {}",
                    model.dof(),
                    got(&q)
                );
                return super::EXIT_USAGE;
            }
            let i = info(&model, &q);
            if json {
                say!("{}", serde_json::to_string(&i).unwrap_or_default());
            } else {
                print_info(&model, &i);
            }
            super::EXIT_OK
        }
        RobotCmd::Ik {
            urdf,
            tip,
            script,
            frame,
            pose,
            seed_q,
            json,
        } => {
            if pose.len() != 6 || !plausible(&pose[..3], MAX_POSITION) || !plausible(&pose[3..], MAX_ANGLE) {
                tell!(
                    "error: --pose needs x,y,z,roll,pitch,yaw (6 finite numbers, |x|, |y|, |z| ≤ {MAX_POSITION} m, \
                     angles ≤ {MAX_ANGLE}), got {}",
                    pose.len()
                );
                return super::EXIT_USAGE;
            }
            let problem = match (script, urdf) {
                (Some(script), _) => script_problem(&script, frame.as_deref().unwrap_or("world"), &pose),
                (None, Some(urdf)) => load(&urdf, tip.as_deref()).map(|model| {
                    let seed = model.neutral_q().as_slice().to_vec();
                    IkProblem {
                        target: isometry(&pose, 1.0),
                        tool: Isometry3::identity(),
                        seed,
                        model,
                    }
                }),
                (None, None) => {
                    tell!("error: give a URDF or --script FILE --frame NAME");
                    Err(super::EXIT_USAGE)
                }
            };
            match problem {
                Ok(p) => solve(p, seed_q, json),
                Err(code) => code,
            }
        }
    }
}

/// Largest joint angle (rad) or pose angle accepted on the command line: beyond it a
/// number is a typo, and the trigonometry loses all precision.
const MAX_ANGLE: f64 = 1e4;
/// Largest position (m) accepted on the command line.
const MAX_POSITION: f64 = 1e3;

/// Every value finite and at most `max` in magnitude (NaN and ±inf are refused).
fn plausible(values: &[f64], max: f64) -> bool {
    values.iter().all(|v| v.is_finite() && v.abs() <= max)
}

/// One IK query: the model, the target of `tool` (relative to the tip link) and the seed.
struct IkProblem {
    model: RobotModel,
    target: Isometry3<f64>,
    tool: Isometry3<f64>,
    seed: Vec<f64>,
}

/// x, y, z, roll, pitch, yaw with the angles in units of `angle` rad.
fn isometry(pose: &[f64], angle: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(pose[0], pose[1], pose[2]),
        UnitQuaternion::from_euler_angles(pose[3] * angle, pose[4] * angle, pose[5] * angle),
    )
}

/// The script's robot and TCP, and `pose` (m, deg) in its frame `frame` in the world.
///
/// The script need not check clean (one reaches for the IK when it does not): its robot,
/// tool and frames are enough; its other problems are printed as a note.
fn script_problem(script: &std::path::Path, frame: &str, pose: &[f64]) -> Result<IkProblem, u8> {
    let source = match super::load_source(script) {
        Ok(s) => s,
        Err(super::LoadError::Io(msg)) => {
            tell!("error: {msg}");
            return Err(super::EXIT_USAGE);
        }
        Err(super::LoadError::Invalid(invalid)) => {
            let (src, d) = *invalid;
            super::print_diags(&[d], &src);
            return Err(super::EXIT_FAILED);
        }
    };
    let loader = crate::plan::FsLoader::for_script(script);
    let plan = match crate::plan::setup(&source, &loader) {
        Ok(setup) => setup,
        Err(diags) => {
            super::print_diags(&diags, &source);
            return Err(super::EXIT_FAILED);
        }
    };
    let (_, diags) = crate::plan::compile(&source, &loader);
    let errors = diags.iter().filter(|d| d.is_error()).count();
    if errors > 0 {
        tell!(
            "note: `{}` does not check clean ({errors} error{}; `tactus check` shows them); its robot, tool and \
             frames are used",
            script.display(),
            if errors == 1 { "" } else { "s" }
        );
    }
    let in_frame = if frame == "world" {
        Some(Isometry3::identity())
    } else {
        plan.frames.iter().find(|f| f.name == frame).map(|f| from_pose(&f.pose))
    };
    let Some(in_frame) = in_frame else {
        let names: Vec<&str> = plan.frames.iter().map(|f| f.name.as_str()).collect();
        tell!(
            "error: `{}` declares no frame `{frame}`; its frames: world, {}",
            script.display(),
            names.join(", ")
        );
        return Err(super::EXIT_USAGE);
    };
    let seed = plan
        .start
        .clone()
        .unwrap_or_else(|| plan.model.neutral_q().as_slice().to_vec());
    Ok(IkProblem {
        target: in_frame * isometry(pose, 1f64.to_radians()),
        tool: from_pose(&plan.tcp),
        seed,
        model: plan.model,
    })
}

fn solve(p: IkProblem, seed_q: Option<Vec<f64>>, json: bool) -> u8 {
    let seed = seed_q.unwrap_or(p.seed);
    if seed.len() != p.model.dof() || !plausible(&seed, MAX_ANGLE) {
        tell!(
            "error: --seed-q needs {} finite joint angles (|q| ≤ {MAX_ANGLE} rad), got {}",
            p.model.dof(),
            got(&seed)
        );
        return super::EXIT_USAGE;
    }
    match p
        .model
        .inverse_kinematics(&p.target, &p.tool, &seed, &IkOptions::default())
    {
        Ok(sol) => {
            if json {
                say!(
                    "{}",
                    serde_json::json!({"q": sol.q, "iterations": sol.iterations, "residual": sol.residual})
                );
            } else {
                say!("q (rad): {}", fmt_list(&sol.q));
                say!(
                    "q (deg): {}",
                    fmt_list(&sol.q.iter().map(|v| v.to_degrees()).collect::<Vec<_>>())
                );
                say!("residual {:.2e} after {} iterations", sol.residual, sol.iterations);
            }
            super::EXIT_OK
        }
        Err(e) => {
            tell!("error: {e}");
            super::EXIT_FAILED
        }
    }
}

fn fmt_list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(", ")
}

fn print_info(model: &RobotModel, i: &Info) {
    say!(
        "robot `{}`: {} joints from `{}` to `{}`",
        model.name,
        model.dof(),
        model.root,
        model.tip
    );
    say!(
        "{:<24} {:<11} {:>10} {:>10} {:>9} {:>9} {:>9}",
        "joint",
        "type",
        "lower°",
        "upper°",
        "vel rad/s",
        "effort",
        "armature"
    );
    for j in &model.joints {
        say!(
            "{:<24} {:<11} {:>10.1} {:>10.1} {:>9.2} {:>9.1} {:>9.3}",
            j.name,
            j.kind.urdf_name(),
            j.lower.to_degrees(),
            j.upper.to_degrees(),
            j.velocity,
            j.effort,
            j.armature
        );
    }
    say!("\nq (rad): {}", fmt_list(&i.q));
    say!("tip position (m): {}", fmt_list(&i.pose.position));
    say!("tip quaternion (x, y, z, w): {}", fmt_list(&i.pose.quaternion));
    say!("\nJacobian (rows vx vy vz wx wy wz):");
    for r in &i.jacobian {
        say!("  {}", r.iter().map(|x| format!("{x:>9.4}")).collect::<String>());
    }
    say!("\nmass matrix (rigid bodies, kg·m²):");
    for r in &i.mass_matrix {
        say!("  {}", r.iter().map(|x| format!("{x:>9.4}")).collect::<String>());
    }
    say!("\ngravity torques (N·m): {}", fmt_list(&i.gravity));
}
