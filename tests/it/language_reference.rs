//! Every `tactus` example in the README's language reference compiles without a diagnostic,
//! so the reference cannot drift from what the parser and checker accept.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::{render_all, SourceFile};

const ROBOT: &str = "robot rpy6 from \"robots/rpy6.urdf\"\n";
const TOOL: &str = "tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }\n";
const SCENE: &str = "frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
    home = joints (0, 40, 85, 0, -35, 0) deg\nstart = pose in board (0, -0.30, -0.05) m\n";
const APPROACH: &str = "move to home\nmove linear to start speed 0.25 m/s\n\
    contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n";

fn examples() -> Vec<String> {
    let readme = std::fs::read_to_string(common::root().join("README.md")).expect("README.md");
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    for line in readme.lines() {
        match (&mut cur, line.trim_start()) {
            (None, "```tactus") => cur = Some(String::new()),
            (Some(_), "```") => out.extend(cur.take()),
            (Some(block), _) => {
                block.push_str(line);
                block.push('\n');
            }
            _ => {}
        }
    }
    out
}

#[test]
fn every_reference_example_compiles_cleanly() {
    let examples = examples();
    assert!(
        examples.len() >= 15,
        "the reference lost its examples ({})",
        examples.len()
    );
    let constructs = [
        "task",
        "robot",
        "tool",
        "frame",
        "workpiece",
        "friction",
        "joints",
        "pose in",
        "move to",
        "move linear",
        "zero sensor",
        "wait",
        "contact",
        "wipe",
        "zigzag",
        "spiral",
        "raster",
        "follow edge",
        "wipe on",
        "mesh",
        ".face(near",
        ".edge(",
        "follow edge housing.edge(",
        "lead in",
        "trim",
        "hold in",
        "set policy",
        "set gains",
        "set friction",
        "repeat",
        "start joints",
        "retreat",
        "expect",
        "deviation",
        "on contact_lost",
    ];
    let all: String = examples.concat();
    for c in constructs {
        assert!(all.contains(c), "no README example shows `{c}`");
    }
    for (i, ex) in examples.iter().enumerate() {
        let declares = |w: &str| ex.lines().any(|l| l.starts_with(w));
        let mut text = String::new();
        if !declares("robot ") {
            text.push_str(ROBOT);
        }
        if !declares("tool ") {
            text.push_str(TOOL);
        }
        // The arm is declared before any motion (E024): an example that declares the robot
        // or the tool comes before the approach, the others after it.
        let declares_arm = declares("robot ") || declares("tool ");
        if declares_arm {
            text.push_str(ex);
        }
        text.push_str(SCENE);
        // Where the example declares parts, the board the approach meets is one of them
        // (E123 refuses an approach with parts in the scene and none in its way).
        if declares("workpiece ") {
            text.push_str("workpiece board_itself box (0.9, 1.2, 0.02) m at board { friction 0.35 }\n");
        }
        text.push_str(APPROACH);
        if declares("workpiece ") {
            // Off the board again before the example's own motions.
            text.push_str("retreat 0.05 m\n");
        }
        if !declares_arm {
            text.push_str(ex);
        }
        let src = SourceFile::new(format!("README example {}", i + 1), text);
        let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
        assert!(
            diags.is_empty(),
            "README example {}:\n{ex}\n{}",
            i + 1,
            render_all(&diags, &src)
        );
        assert!(plan.is_some());
    }
}

/// The README's examples call `tactus …`: before the first, it says how to get the binary
/// on the `PATH` or what to type instead (issue 17.7).
#[test]
fn the_readme_says_how_to_call_tactus_before_its_examples_do() {
    let readme = std::fs::read_to_string(common::root().join("README.md")).expect("README.md");
    let first_call = readme
        .lines()
        .position(|l| l.trim_start().starts_with("tactus "))
        .expect("the README calls tactus");
    let before: String = readme.lines().take(first_call).collect::<Vec<_>>().join("\n");
    for how in ["cargo install --path .", "cargo run --release --"] {
        assert!(
            before.contains(how),
            "`{how}` is not said before README line {}",
            first_call + 1
        );
    }
}
