//! Paths on a curved mesh face (issue 16 items 4 and 6): `wipe on` a face frame lays a
//! raster onto the casting's cylindrical top and turns the tool with the face's normal, so
//! the disc stays flat on the face where a raster in the frame's plane tilts by the face's
//! slope; and the path is drawn in the log's `/scene` as a line strip.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use common::root;
use nalgebra::{Isometry3, UnitQuaternion};
use prost::Message;
use tactus::diag::{render_all, SourceFile};
use tactus::log::{LogOptions, RunLog};
use tactus::plan::{from_pose, FsLoader, Plan, StepKind};
use tactus::runtime::{RunOptions, RunSummary, Session};

/// `programs/grind_casting.tact` with a smaller raster (three passes of 40 mm, which reach
/// 10 to 30 mm from the crown, where the face turns 4 to 11.5° from level), and `edit`.
fn casting(edit: &dyn Fn(String) -> String) -> Plan {
    let text = std::fs::read_to_string(root().join("programs/grind_casting.tact"))
        .unwrap()
        .replace(
            "raster size (60, 40) mm pitch 5 mm",
            "raster size (40, 10) mm pitch 5 mm",
        );
    let text = edit(text);
    let src = SourceFile::new("programs/casting_test.tact", text);
    let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
    plan.unwrap_or_else(|| panic!("{}", render_all(&diags, &src)))
}

fn hybrid(plan: &Plan) -> (usize, &tactus::plan::HybridStep) {
    plan.steps
        .iter()
        .enumerate()
        .find_map(|(i, s)| match &s.kind {
            StepKind::Hybrid(h) => Some((i, &**h)),
            _ => None,
        })
        .expect("a wipe")
}

/// A logged run: its summary, and from the log the points of each `/scene` path entity,
/// the TCP pose from `/tf` at each of those messages, and how many `/scene` messages had
/// no path.
struct Logged {
    summary: RunSummary,
    drawn: Vec<Vec<[f64; 3]>>,
    tcps: Vec<Isometry3<f64>>,
    without: usize,
}

fn run_logged(plan: &Plan, name: &str) -> Logged {
    let log_path =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("surface-{}-{name}.mcap", std::process::id()));
    let mut log = RunLog::start(
        plan,
        &LogOptions {
            file: Some(log_path.clone()),
            overwrite: tactus::io::Overwrite::Replace,
            live_port: None,
            ..LogOptions::default()
        },
    )
    .unwrap();
    let summary = {
        let mut session = Session::simulated(plan, RunOptions::default()).unwrap();
        session.record_to(&mut log);
        session.run()
    };
    log.finish().unwrap();
    let bytes = std::fs::read(&log_path).unwrap();
    let _ = std::fs::remove_file(&log_path);
    let mut tcp_at = std::collections::BTreeMap::new();
    let mut drawn = Vec::new();
    let mut times = Vec::new();
    let mut without = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        match message.channel.topic.as_str() {
            "/tf" => {
                let tf = foxglove::messages::FrameTransforms::decode(&message.data[..]).unwrap();
                for t in tf.transforms.iter().filter(|t| t.child_frame_id == "tcp") {
                    let (p, q) = (t.translation.unwrap(), t.rotation.unwrap());
                    let pose = Isometry3::from_parts(
                        nalgebra::Translation3::new(p.x, p.y, p.z),
                        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
                    );
                    tcp_at.insert(message.log_time, pose);
                }
            }
            "/scene" => {
                let update = foxglove::messages::SceneUpdate::decode(&message.data[..]).unwrap();
                match update.entities.iter().find(|e| e.id == "path") {
                    Some(e) => {
                        assert_eq!(e.frame_id, "world");
                        drawn.push(e.lines[0].points.iter().map(|p| [p.x, p.y, p.z]).collect());
                        times.push(message.log_time);
                    }
                    None => without += 1,
                }
            }
            _ => {}
        }
    }
    let tcps = times.iter().map(|t| tcp_at[t]).collect();
    Logged {
        summary,
        drawn,
        tcps,
        without,
    }
}

/// The largest angle between the tool's axis and the casting's true face normal under the
/// TCP (the cylinder of radius 150 mm about the part's y, the part 1 mm low as its
/// deviation says), over the poses `tcps`, deg.
fn worst_lean(tcps: &[Isometry3<f64>]) -> f64 {
    let part = nalgebra::Translation3::new(0.62, 0.0, 0.099);
    let r = 0.150;
    tcps.iter()
        .map(|tcp| {
            let x = tcp.translation.vector.x - part.x;
            let inward = -nalgebra::Vector3::new(x / r, 0.0, (r * r - x * x).sqrt() / r);
            (tcp.rotation * nalgebra::Vector3::z()).angle(&inward).to_degrees()
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_raster_on_the_curved_face_keeps_the_disc_on_its_normal() {
    let on = casting(&|t| t);
    let (index, h) = hybrid(&on);
    // The plan: the passes lie on the cylinder (radius 150 mm about the part's y, the
    // crown 48.6 mm up; the face frame's z points down into it), each waypoint with the
    // face's normal there.
    assert_eq!(h.path.normals.len(), h.path.waypoints.len());
    let r = 0.150;
    for (w, n) in h.path.waypoints.iter().zip(&h.path.normals) {
        let sag = r - (r * r - w[0] * w[0]).sqrt();
        assert!((w[2] - sag).abs() < 5e-5, "{w:?}: not on the face (sag {sag})");
        let lean = n[2].acos();
        assert!((lean - (w[0].abs() / r).asin()).abs() < 0.01, "{w:?}: normal {n:?}");
    }
    let steepest = h
        .path
        .normals
        .iter()
        .map(|n| n[2].acos().to_degrees())
        .fold(0.0, f64::max);
    assert!(steepest > 10.0, "the passes reach where the face turns: {steepest:.1}°");

    // The run: the tool's axis stays on the true face normal under it.
    let Logged {
        summary,
        drawn,
        tcps,
        without,
    } = run_logged(&on, "on");
    assert!(summary.ok(), "{summary}");
    let on_lean = worst_lean(&tcps);

    // The same raster in the frame's plane (`wipe in`), landed level in the crown's frame
    // (turning from the corner's normal to the crown's under 15 N trips 40 N): the tool
    // keeps the crown's orientation while the face turns under it. (The summary's tilt is
    // against the step frame, so it does not show this; the true normal does.)
    let flat = casting(&|t| {
        t.replace("wipe on crown", "wipe in crown")
            .replace(
                "move to pose in corner (0, 0, -0.03) m",
                "move to pose in crown (-0.03, -0.02, -0.03) m",
            )
            .replace("contact in corner", "contact in crown")
            .replace("limit force 40 N, tilt 5 deg", "limit force 100 N, tilt 30 deg")
    });
    assert!(hybrid(&flat).1.path.normals.is_empty());
    let flat_run = run_logged(&flat, "in");
    assert!(flat_run.summary.ok(), "{}", flat_run.summary);
    let flat_lean = worst_lean(&flat_run.tcps);
    eprintln!("tool axis to face normal, largest: {on_lean:.3}° on the face, {flat_lean:.3}° in the frame's plane");
    assert!(
        on_lean < 1.0,
        "the tool leans {on_lean:.2}° from the face's normal on the face"
    );
    assert!(
        flat_lean > 8.0,
        "the tool leans {flat_lean:.2}° from the face's normal in the frame's plane"
    );

    // `/scene` draws the path while the wipe runs, through its waypoints on the part.
    let frame = from_pose(&h.frame_pose);
    for line in &drawn {
        assert_eq!(line.len(), h.path.waypoints.len());
        for (p, w) in line.iter().zip(&h.path.waypoints) {
            let q = frame * nalgebra::Point3::from(*w);
            assert!((nalgebra::Vector3::from(*p) - q.coords).norm() < 1e-12);
        }
    }
    let wipe_time = summary.steps[index].duration;
    assert!(
        drawn.len() as f64 >= 0.9 * wipe_time * tactus::log::RATE_3D,
        "{} scenes with the path",
        drawn.len()
    );
    assert!(without > 0, "no path drawn outside the wipe");
}

/// What the checker says about a path on a face it cannot lay, at the `path` clause or the
/// `on` target, each with its code.
#[test]
fn paths_that_cannot_lie_on_the_face_are_refused_where_they_are_written() {
    let cases: [(&str, &str, tactus::diag::Code); 5] = [
        // A point 40 mm above the crown is near no face: it would lay the path on whatever
        // surface happens to be nearest (a tester's finding).
        (
            "casting.face(near (0, 0, 50) mm)",
            "casting.face(near (0, 0, 90) mm)",
            tactus::diag::Code::E088,
        ),
        // 120 mm of passes from 30 mm past the crown: off the body's rim onto its foot.
        (
            "raster size (60, 40) mm",
            "raster size (100, 40) mm",
            tactus::diag::Code::E094,
        ),
        ("wipe on crown", "wipe on casting.edge(3)", tactus::diag::Code::E092),
        ("wipe on crown", "wipe on fixture", tactus::diag::Code::E092),
        (
            "force z 15 N\n    path raster",
            "force y 15 N\n    path raster",
            tactus::diag::Code::E093,
        ),
    ];
    for (from, to, code) in cases {
        let text = std::fs::read_to_string(root().join("programs/grind_casting.tact"))
            .unwrap()
            .replace(from, to);
        assert!(text.contains(to), "{to}");
        let src = SourceFile::new("programs/casting_test.tact", text);
        let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
        assert!(plan.is_none(), "`{to}` checked clean");
        let errors: Vec<_> = diags.iter().filter(|d| d.is_error()).collect();
        assert_eq!(errors.len(), 1, "`{to}`:\n{}", render_all(&diags, &src));
        assert_eq!(errors[0].code, code, "`{to}`:\n{}", render_all(&diags, &src));
        let at = &src.text[errors[0].span.start..errors[0].span.end];
        assert!(
            to.contains(at) || at.starts_with("path") || at.starts_with("force"),
            "`{to}` reported at `{at}`"
        );
    }
}

/// A pressed tool overhanging the housing's pocket, beside it on the top (tester round 2,
/// finding 3; round 4, finding 1). The contact's softness sinks the pressed face about
/// 0.3–0.6 mm into the top, so the tool's side reaches below the rim; the walls below the rim
/// (and the top's slivers beyond a corner fillet, met by a box's leading face), each triangle
/// alone, pushed it sideways there, a hook that held the tool while its reference ran on:
/// a 15 mm disc rastering across the rim stopped at 357 N (14 mm wide: 213 N), a 16 mm box
/// sliding along the rim into the corner fillet at 279 N. They now slide over the rim as
/// over the top (`sim::rim`).
#[test]
fn a_tool_overhanging_a_pocket_slides_over_its_rim() {
    let cases = [
        // A disc rastering across the rim of the pocket's corner fillet, 5 mm over.
        (
            "cylinder radius 0.015 m length 0.01 m",
            "(40, -10, 40) mm) rpy (0, 0, 180) deg",
            "raster size (20, 30) mm pitch 5 mm",
            15,
        ),
        (
            "cylinder radius 0.015 m length 0.01 m",
            "(40, -10, 40) mm) rpy (0, 0, 180) deg",
            "raster size (14, 30) mm pitch 5 mm",
            15,
        ),
        // A box 2 mm over the −y rim, sliding along it into the corner fillet at (20, −24).
        (
            "box (0.016, 0.016, 0.01) m",
            "(0, -30, 40) mm)",
            "line to (0.03, 0, 0) m",
            40,
        ),
        // A box spanning the land from the part's end (flush with it) to 10 mm over the pocket,
        // along the straight rim, and one 10 mm over the −y rim into the (−40, −24) corner
        // (tester round 5: held 4.8 mm of 10 mm; stopped at 225 N): the top's slivers there
        // have corners on the outer edge and on the fillet.
        (
            "box (0.03, 0.01, 0.01) m",
            "(-45, 0, 40) mm)",
            "line to (0, -0.01, 0) m",
            20,
        ),
        (
            "box (0.01, 0.026, 0.01) m",
            "(0, -27, 40) mm)",
            "line to (-0.05, 0, 0) m",
            40,
        ),
    ];
    for (shape, near, path, force) in cases {
        let text = format!(
            r#"task "wipe housing top beside its pocket"
robot rpy6 from "robots/rpy6.urdf"
tool pad {{
    mass 0.5 kg
    tcp (0, 0, 0.08) m
    shape {shape}
    compliance stiffness 30000 N/m damping 300 Ns/m
}}
frame fixture at (0.66, 0, 0.10) m
workpiece housing mesh "parts/housing.stl" units mm at fixture {{ friction 0.3 }}
friction 0.3
frame top at housing.face(near {near}
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in top (0, 0, -0.03) m speed 30 deg/s
zero sensor
contact in top {{
    approach +z speed 0.01 m/s
    until force z >= 8 N within 6 s
}}
wipe in top {{
    force z {force} N
    path {path}
    speed 20 mm/s
    limit force 90 N
}}
retreat 30 mm speed 0.05 m/s
"#
        );
        let case = format!("{shape}, {path}, {force} N");
        let text = if path.starts_with("raster") {
            text.replace("wipe in top", "wipe on top")
        } else {
            text
        };
        let src = SourceFile::new("programs/pocket_test.tact", text);
        let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
        let plan = plan.unwrap_or_else(|| panic!("{case}: {}", render_all(&diags, &src)));
        let summary = tactus::runtime::run(&plan, RunOptions::default()).expect("run");
        assert!(summary.stop.is_none(), "{case}: {:?}", summary.stop);
        let wipe = summary
            .steps
            .iter()
            .find_map(|s| s.metrics.as_ref())
            .expect("the wipe's metrics");
        // Flat on the top as on an open face (0.015° on the same top clear of the pocket),
        // on its path, and dragging the part's own friction: the hook had held the disc
        // 15 mm off its path at a sensed μ of 0.9.
        let tilt = wipe.peak_tilt().to_degrees();
        assert!(tilt < 0.1, "{case}: tilt {tilt:.3}°");
        let off_path = 1e3 * wipe.max_deviation();
        assert!(off_path < 1.0, "{case}: path deviation {off_path:.2} mm");
        let mu = wipe.friction_ratio().expect("a sensed friction");
        assert!((mu - 0.3).abs() < 0.03, "{case}: sensed μ {mu:.3}");
    }
}

/// A tool of `shape` pressed onto the housing at the face picked `near` a point (mm), then
/// `wipe`, the hybrid step.
fn face_frame_script(shape: &str, near: &str, wipe: &str) -> String {
    format!(
        r#"task "wipe in a face frame"
robot rpy6 from "robots/rpy6.urdf"
tool pad {{ mass 0.5 kg; tcp (0, 0, 0.08) m; shape {shape} }}
frame fixture at (0.66, 0, 0.10) m
workpiece housing mesh "parts/housing.stl" units mm at fixture {{ friction 0.3 }}
friction 0.3
frame top at housing.face(near {near} mm)
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in top (0, 0, -0.03) m speed 30 deg/s
zero sensor
contact in top {{ approach +z speed 0.01 m/s; until force z >= 8 N within 6 s }}
{wipe}
"#
    )
}

/// `wipe in` a frame picked on a mesh face runs its path in the frame's plane: where that
/// path leaves the face, `wipe on` would refuse it (E094), and `wipe in` is warned about it
/// (E119), naming what the tool meets there (tester round 4: both runs checked clean and
/// stopped, on contact loss past the top's end and on a 20 mm path deviation against the
/// pocket's wall). A path that stays on the face is not warned about.
#[test]
fn a_wipe_in_a_face_frame_that_leaves_the_face_is_warned_about() {
    let script = |near: &str, path: &str, on: &str| {
        face_frame_script(
            "cylinder radius 0.008 m length 0.01 m",
            near,
            &format!("wipe {on} top {{ force z 15 N; path {path}; speed 20 mm/s }}"),
        )
    };
    let cases = [
        ("(40, 0, 40)", "line to (0.04, 0, 0) m", "runs off `housing`"),
        ("(0, -4, 25)", "line to (0.035, 0, 0) m", "runs into a wall"),
    ];
    for (near, path, what) in cases {
        let check = |on: &str| {
            let src = SourceFile::new("programs/face_frame_test.tact", script(near, path, on));
            let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
            (plan, render_all(&diags, &src), diags)
        };
        let (plan, text, diags) = check("in");
        assert!(plan.is_some(), "{text}");
        let w = diags
            .iter()
            .find(|d| d.code == tactus::diag::Code::E119)
            .unwrap_or_else(|| panic!("no E119: {text}"));
        assert!(w.message.contains(what), "{text}");
        let (plan, text, diags) = check("on");
        assert!(
            plan.is_none() && diags.iter().any(|d| d.code == tactus::diag::Code::E094),
            "{text}"
        );
    }
    let src = SourceFile::new(
        "programs/face_frame_test.tact",
        script("(40, 0, 40)", "line to (0.01, 0, 0) m", "in"),
    );
    let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
    assert!(plan.is_some() && diags.is_empty(), "{}", render_all(&diags, &src));
}

/// E119 tests the tool's face, not its centre (tester round 5): a 50 mm box run from the
/// housing's top over the pocket still rests on the top on both sides of it and keeps its
/// contact (the run: 0.11 mm off the path), so it is not warned about; a 15 mm disc run
/// along the pocket's floor to 2 mm short of its wall has its rim against the wall 13 mm
/// before the centre gets there (the run: held back 12.8 mm of 18 mm), so it is.
#[test]
fn the_face_frame_warning_tests_the_tools_face_not_its_centre() {
    let script = |shape: &str, near: &str, path: &str| {
        face_frame_script(
            shape,
            near,
            &format!("wipe in top {{ force z 20 N; path {path}; speed 20 mm/s; limit force 90 N }}"),
        )
    };
    let warning = |text: String| {
        let src = SourceFile::new("programs/face_frame_test.tact", text);
        let (plan, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
        assert!(plan.is_some(), "{}", render_all(&diags, &src));
        diags
            .into_iter()
            .find(|d| d.code == tactus::diag::Code::E119)
            .map(|d| d.message)
    };
    // The centre crosses the pocket (it would fall 15 mm there), the box's face does not.
    let bridge = script("box (0.05, 0.05, 0.01) m", "(40, -4, 40)", "line to (-0.03, 0, 0) m");
    assert_eq!(warning(bridge), None);
    // The same path with a 10 mm disc, which fits into the pocket: it falls in.
    let small = script(
        "cylinder radius 0.005 m length 0.01 m",
        "(40, -4, 40)",
        "line to (-0.03, 0, 0) m",
    );
    let w = warning(small).expect("a 10 mm disc falls into the pocket");
    assert!(w.contains("falls away by 15.0 mm"), "{w}");
    // The centre stops 2 mm short of the wall, the disc's rim does not.
    let wall = script(
        "cylinder radius 0.015 m length 0.01 m",
        "(0, -4, 25)",
        "line to (0.018, 0, 0) m",
    );
    let w = warning(wall.clone()).expect("the rim meets the wall");
    assert!(w.contains("runs into a wall"), "{w}");
    // The wipe back from there starts at the wall's foot, where the first left the tool, not
    // on its top: it is not warned about (tester round 6: it was warned to fall 15 mm and
    // ran 0.2 mm off its path).
    let back =
        format!("{wall}wipe in top {{ force z 20 N; path line to (0, 0, 0) m; speed 20 mm/s; limit force 90 N }}\n");
    let src = SourceFile::new("programs/face_frame_test.tact", back);
    let (_, diags) = tactus::plan::compile(&src, &FsLoader::new(root().join("programs")));
    let warned: Vec<_> = diags.iter().filter(|d| d.code == tactus::diag::Code::E119).collect();
    assert_eq!(warned.len(), 1, "{}", render_all(&diags, &src));
    // A 2 mm disc, the same path: its centre stops 2 mm short, and so does its rim.
    let clear = script(
        "cylinder radius 0.001 m length 0.01 m",
        "(0, -4, 25)",
        "line to (0.018, 0, 0) m",
    );
    assert_eq!(warning(clear), None);
    // A 20 mm ball, the same path: its side meets the wall (tester round 6: it was held
    // 7.7 mm of 14 mm with its centre alone tested); a 2 mm ball's does not.
    let ball = script("sphere radius 0.01 m", "(0, -4, 25)", "line to (0.018, 0, 0) m");
    let w = warning(ball).expect("the ball's side meets the wall");
    assert!(w.contains("runs into a wall"), "{w}");
    let small = script("sphere radius 0.001 m", "(0, -4, 25)", "line to (0.018, 0, 0) m");
    assert_eq!(warning(small), None);
}
