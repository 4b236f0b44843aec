//! The fuzz targets' bodies: one function per target, from bytes to a checked outcome; a
//! panic (an `assert!` here, or one inside Tactus) is a finding. Shared by the AFL++
//! binaries (`src/bin/*.rs`, through cargo-afl) and the stable-Rust mutation harness of
//! the main crate (`tests/it/fuzz_stable.rs`, which includes this file), so both run exactly
//! the same code.

use std::path::Path;
use std::sync::OnceLock;
use tactus::diag::SourceFile;
use tactus::plan::{MemoryLoader, Plan};

const RPY6: &str = include_str!("../../programs/robots/rpy6.urdf");

/// The targets by name, for the harness.
/// A target: bytes in, a panic on a finding.
pub type Target = fn(&[u8]);

pub const ALL: [(&str, Target); 4] = [("script", script), ("urdf", urdf), ("log", log), ("repl", repl)];

fn script_loader() -> &'static MemoryLoader {
    static LOADER: OnceLock<MemoryLoader> = OnceLock::new();
    LOADER.get_or_init(|| {
        MemoryLoader::new()
            .with("robots/rpy6.urdf", RPY6)
            .with("rpy6.urdf", RPY6)
    })
}

/// Every diagnostic's span lies inside the text and renders; a plan exists exactly when
/// there is no error.
fn check_compiled(source: &SourceFile, plan: Option<&Plan>, diags: &[tactus::diag::Diagnostic]) {
    for d in diags {
        let inside = |s: tactus::diag::Span| s.start <= s.end && s.end <= source.text.len();
        assert!(inside(d.span), "span {:?} outside {} bytes", d.span, source.text.len());
        assert!(d.secondary.iter().all(|l| inside(l.span)));
        let _ = d.render(source);
    }
    assert_eq!(plan.is_some(), !diags.iter().any(|d| d.is_error()));
}

/// Script bytes → parse → check → compile, with the bundled rpy6 arm available as
/// `robots/rpy6.urdf`; a plan must serialise.
pub fn script(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let src = SourceFile::new("fuzz.tact", text);
    let (plan, diags) = tactus::plan::compile(&src, script_loader());
    check_compiled(&src, plan.as_ref(), &diags);
    if let Some(plan) = plan {
        assert!(serde_json::to_string(&plan).is_ok());
    }
}

/// URDF bytes → the robot model (XML limits, link tree, joints, limits, inertias); a
/// model must have finite numbers and its mass matrix must compute.
pub fn urdf(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(model) = tactus::robot::RobotModel::from_urdf_str(text, None) {
        assert!(model.dof() > 0);
        for j in &model.joints {
            assert!(j.body.mass.is_finite() && j.velocity.is_finite() && j.effort.is_finite());
        }
        let q = vec![0.0; model.dof()];
        let f = model.frames(&q);
        let _ = model.crba(&f);
    }
}

/// Bytes → `tactus plot`'s log reader (MCAP summary, chunk indexes, the `/plan` message,
/// the per-tick topics and the step events) → the figures' SVG text of the first two
/// lines read. The reader's row budget must hold whatever the log says.
pub fn log(data: &[u8]) {
    let Ok(replay) = tactus::log::replay::from_bytes(Path::new("fuzz.mcap"), data) else {
        return;
    };
    let rows: usize = replay.steps.iter().map(|(s, _)| s.rows.len()).sum();
    assert!(rows <= tactus::log::series::MAX_KEPT_ROWS + 1, "{rows} rows kept");
    for (series, info) in replay.steps.iter().take(2) {
        let _ = tactus::log::plot::svg_text(&replay.plan, series, Some(*info));
    }
}

/// The REPL's bundled scene compiled, and the arm's `home`.
type Scene = Option<(String, MemoryLoader, Plan, Vec<f64>)>;

fn repl_scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(|| {
        let scene = tactus::repl::session::bundled_scene();
        let loader = tactus::bundled::loader();
        let (plan, _) = tactus::plan::compile(&SourceFile::new("scene.tact", scene.as_str()), &loader);
        let plan = plan?;
        let home = plan.start.clone();
        Some((scene, loader, plan, home))
    })
}

/// Bytes → the REPL's line handling without the simulator: the piped line reader
/// ([`tactus::repl::line::PlainLines`], which a non-UTF-8 line ends) gathers lines, a
/// block while its braces are open; each entry goes to the command parser; a REPL
/// command's words are checked as the dispatcher would (a jog becomes its statement
/// against the bundled scene at `home`, `help TOPIC` its text); any other line is checked
/// as a statement appended to the scene, as `TeachSession::statement` does before it runs
/// anything. `save`, `load` and `log` touch files and are parsed only.
pub fn repl(data: &[u8]) {
    use tactus::repl::command::{self, ReplCommand};
    use tactus::repl::line::{LineSource, PlainLines, Read};
    let Some((scene, loader, plan, home)) = repl_scene() else {
        return;
    };
    let mut lines = PlainLines::new(std::io::Cursor::new(data), std::io::sink());
    let mut block = String::new();
    for _ in 0..64 {
        let Read::Line(line) = lines.read(tactus::repl::line::PROMPT) else {
            break;
        };
        block.push_str(&line);
        block.push('\n');
        if tactus::repl::line::open_braces(&block) > 0 {
            continue;
        }
        let entry = std::mem::take(&mut block);
        match command::parse(entry.trim()) {
            Some(Ok(ReplCommand::Jog(jog))) => {
                if let Ok(statement) = tactus::repl::jog::statement(plan, home, &jog) {
                    statement_checks(scene, &statement, loader);
                }
            }
            Some(Ok(ReplCommand::Help(topic))) => {
                let _ = tactus::repl::help::text(topic.as_deref());
            }
            Some(_) => {}
            None => statement_checks(scene, entry.trim(), loader),
        }
    }
}

fn statement_checks(scene: &str, statement: &str, loader: &MemoryLoader) {
    let source = SourceFile::new("session.tact", format!("{scene}\n{statement}"));
    let (plan, diags) = tactus::plan::compile(&source, loader);
    check_compiled(&source, plan.as_ref(), &diags);
}
