//! What the pendant shows: `where`, the statement `teach` records, `list` and `show plan`.

use super::jog::{fixed, frame_pose, joints_literal};
use super::session::{first_line, plural, EntryKind, TeachSession};
use crate::plant::Plant;
use nalgebra::{Isometry3, Vector6};

/// The arm now: joints, TCP pose and applied wrench in the frame, contact, time.
struct Reading {
    q: Vec<f64>,
    tcp: Isometry3<f64>,
    wrench: Vector6<f64>,
    contact: Option<crate::plant::ContactReading>,
    time: f64,
}

fn read(session: &mut TeachSession, frame: &Isometry3<f64>) -> Option<Reading> {
    let dof = session.plan.robot.model.dof();
    session.inspect(|s| Reading {
        q: s.plant().reading().q.as_slice()[..dof].to_vec(),
        tcp: frame.inverse() * s.tcp_pose(),
        wrench: s.applied_wrench_in(&frame.rotation),
        contact: s.plant().observer().map(|o| o.contact()),
        time: s.plant().time(),
    })
}

fn pose_text(p: &Isometry3<f64>) -> String {
    let t = p.translation.vector * 1e3;
    let (r, pi, y) = p.rotation.euler_angles();
    format!(
        "({}, {}, {}) mm rpy ({}, {}, {}) deg",
        fixed(t.x, 2),
        fixed(t.y, 2),
        fixed(t.z, 2),
        fixed(r.to_degrees(), 2),
        fixed(pi.to_degrees(), 2),
        fixed(y.to_degrees(), 2)
    )
}

fn wrench_text(w: &Vector6<f64>) -> String {
    format!(
        "force ({}, {}, {}) N, moment ({}, {}, {}) Nm",
        fixed(w[0], 2),
        fixed(w[1], 2),
        fixed(w[2], 2),
        fixed(w[3], 3),
        fixed(w[4], 3),
        fixed(w[5], 3)
    )
}

/// The applied wrench, or why there is none: the sensor reads from the first tick on.
fn applied_text(r: &Reading, frame: &str) -> String {
    if r.time > 0.0 {
        format!("{} applied, {frame} axes", wrench_text(&r.wrench))
    } else {
        "no reading yet (the sensor reads from the first tick on)".to_string()
    }
}

/// `where [in FRAME]`.
pub fn where_text(session: &mut TeachSession, frame: Option<&str>) -> Result<String, String> {
    let f = frame_pose(&session.plan, frame)?;
    let name = frame.unwrap_or("world");
    let r = read(session, &f).ok_or("the arm is not available")?;
    let joints: Vec<String> = r.q.iter().map(|v| fixed(v.to_degrees(), 2)).collect();
    let contact = match r.contact {
        Some(c) if c.touching() => format!(
            "touching: {} contact point{}, {} of 4 face corners loaded",
            c.points,
            plural(c.points),
            c.corner_count()
        ),
        Some(_) => "no contact".to_string(),
        None => "unknown (the plant has no observer)".to_string(),
    };
    Ok(format!(
        "joints  ({}) deg\ntcp     {} in {name}\nwrench  {}\ncontact {contact}\ntime    {:.3} s simulated",
        joints.join(", "),
        pose_text(&r.tcp),
        applied_text(&r, name),
        r.time
    ))
}

/// The declaration `teach NAME [in FRAME]` records: the joint pose (what `move to NAME`
/// returns to exactly), with the Cartesian pose and the measured wrench in a comment.
pub fn taught_pose(session: &mut TeachSession, name: &str, frame: Option<&str>) -> Result<String, String> {
    let f = frame_pose(&session.plan, frame)?;
    let r = read(session, &f).ok_or("the arm is not available")?;
    let joints = joints_literal(&session.plan, &r.q)?;
    let frame = frame.unwrap_or("world");
    Ok(format!(
        "{name} = {joints}  // TCP {} in {frame}; {}",
        pose_text(&r.tcp),
        applied_text(&r, frame)
    ))
}

/// `list`: the taught poses and statements, by the line they have in the session's script.
pub fn list_text(session: &TeachSession) -> String {
    let mut out = Vec::new();
    let mut line = 1;
    for e in &session.entries {
        let lines = e.text.lines().count().max(1);
        match e.kind {
            EntryKind::Scene => out.push(format!("  lines {line}–{}: the scene", line + lines - 1)),
            EntryKind::Loaded => out.push(format!(
                "  lines {line}–{}: the loaded script ({} steps, {} run)",
                line + lines - 1,
                session.plan.steps.len(),
                session.executed
            )),
            EntryKind::Taught | EntryKind::Typed => {
                for (k, text) in e.text.lines().enumerate() {
                    let tag = match (k, e.kind) {
                        (0, EntryKind::Taught) => "taught",
                        (0, _) => "      ",
                        _ => "      ",
                    };
                    out.push(format!("  {tag} {:>4} | {text}", line + k));
                }
            }
        }
        line += lines;
    }
    if session.entries.len() == 1 {
        out.push("  nothing taught or typed yet".into());
    }
    out.join("\n")
}

/// `show plan`: every step by its line, what has run, the next step and the breakpoints.
pub fn plan_text(session: &TeachSession) -> String {
    let source = session.source();
    let steps = &session.plan.steps;
    let mut out = vec![format!(
        "plan: {} step{}, {} run",
        steps.len(),
        plural(steps.len()),
        session.executed
    )];
    for (i, step) in steps.iter().enumerate() {
        let mark = if i < session.executed {
            "done "
        } else if i == session.executed {
            "next "
        } else {
            "     "
        };
        let bp = if session.breakpoints.contains(&step.span.line) {
            "*"
        } else {
            " "
        };
        let text = first_line(source.slice(crate::diag::Span::new(step.span.start, step.span.end)));
        out.push(format!("  {mark}{bp}{:>3}. line {:>3}  {text}", i + 1, step.span.line));
    }
    if !session.breakpoints.is_empty() {
        out.push("  (* breakpoint)".into());
    }
    out.join("\n")
}
