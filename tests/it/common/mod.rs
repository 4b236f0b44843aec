//! The one golden-file helper. `UPDATE_GOLDEN=1 cargo test` rewrites the files; review the
//! change with `git diff tests/golden`.
// Test helpers may panic: a failed read is a failed test.
#![allow(dead_code, clippy::expect_used, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

pub mod tmux;

/// A bundled program (`programs/NAME.tact`) compiled from disk; panics on any error.
pub fn program_plan(name: &str) -> tactus::plan::Plan {
    let rel = format!("programs/{name}.tact");
    let text = std::fs::read_to_string(root().join(&rel)).expect("program");
    let src = tactus::diag::SourceFile::new(rel, text);
    tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("programs")))
        .0
        .expect("plan")
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Golden-file comparisons for one test. Every file is checked before the test fails, so
/// one run shows every file that changed, each as a unified diff; with `UPDATE_GOLDEN` set
/// the files are rewritten instead.
pub struct Golden {
    update: bool,
    /// One entry per file that differs: its path and the diff.
    mismatches: Vec<String>,
}

impl Golden {
    /// Compare, or rewrite when the `UPDATE_GOLDEN` environment variable is set.
    pub fn new() -> Self {
        Self::with_update(std::env::var_os("UPDATE_GOLDEN").is_some())
    }

    /// Compare (`false`) or rewrite (`true`) whatever the environment says.
    pub fn with_update(update: bool) -> Self {
        Golden {
            update,
            mismatches: Vec::new(),
        }
    }

    /// Compare `actual` with the golden file at `path` (or rewrite the file).
    pub fn check(&mut self, path: &Path, actual: &str) {
        if self.update {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).expect("create golden dir");
            }
            std::fs::write(path, actual).expect("write golden file");
            return;
        }
        let shown = path.strip_prefix(root()).unwrap_or(path).display().to_string();
        match std::fs::read_to_string(path) {
            Err(_) => self.mismatches.push(format!("{shown}: no golden file\n")),
            Ok(expected) if expected != actual => {
                let diff = similar::TextDiff::from_lines(expected.as_str(), actual)
                    .unified_diff()
                    .context_radius(3)
                    .header(&format!("{shown} (golden)"), &format!("{shown} (actual)"))
                    .to_string();
                self.mismatches.push(format!("{shown} differs:\n{diff}"));
            }
            Ok(_) => {}
        }
    }

    /// Every mismatch so far, or `None` when all files matched.
    pub fn report(&self) -> Option<String> {
        if self.mismatches.is_empty() {
            return None;
        }
        Some(format!(
            "{} golden file{} differ{}:\n\n{}\nrun `UPDATE_GOLDEN=1 cargo test` if the change is intended, then review `git diff tests/golden`",
            self.mismatches.len(),
            if self.mismatches.len() == 1 { "" } else { "s" },
            if self.mismatches.len() == 1 { "s" } else { "" },
            self.mismatches.join("\n")
        ))
    }

    /// Fail the test, listing every file that differed.
    pub fn finish(mut self) {
        let report = self.report();
        self.mismatches.clear();
        if let Some(report) = report {
            panic!("{report}");
        }
    }
}

impl Default for Golden {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for Golden {
    /// A `Golden` dropped without [`Golden::finish`] must not hide its mismatches.
    fn drop(&mut self) {
        if let Some(report) = self.report() {
            if !std::thread::panicking() {
                panic!("Golden dropped without finish():\n{report}");
            }
        }
    }
}

/// Files with the given extension in a folder, sorted.
pub fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("read dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    v.sort();
    v
}

/// The bundled whiteboard's scene as a script's first lines, the eraser tared 50 mm in
/// front of the board at (0, -0.30) in its frame: tests/it/hold.rs, explain.rs and
/// supervision.rs append their commands to it.
#[allow(dead_code)] // not every test binary with `mod common` uses it
pub fn whiteboard_prelude(task: &str) -> String {
    format!(
        r#"task "{task}"
robot rpy6 from "robots/rpy6.urdf"
tool eraser {{ mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m; compliance stiffness 20000 N/m damping 200 Ns/m }}
frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg
workpiece whiteboard box (0.9, 1.2, 0.02) m at board {{ friction 0.35 }}
home = joints (0, 40, 85, 0, -35, 0) deg
start = pose in board (0, -0.30, -0.05) m
move to home speed 30 deg/s
move linear to start speed 0.25 m/s
zero sensor
"#
    )
}

/// A scratch directory under the system's temporary directory, emptied when made and removed
/// when dropped (a test that makes one per run left a dozen behind in /tmp each time).
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("tactus-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Scratch(dir)
    }
}

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A 40 mm disc follows an 8 mm stretch of the housing's pocket rim while its face rests on
/// the top beyond it (tester round 4, t21): nothing stops the arm, but the tool falls 7.8 mm
/// behind its path (E121). The follow edge is on line 17. Paths are absolute, so the script
/// runs from any folder.
pub fn held_back_script() -> String {
    let programs = root().join("programs");
    format!(
        r#"task "held back"
robot rpy6 from "{robots}/rpy6.urdf"
tool file {{
    mass 0.4 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.02 m length 0.01 m
}}
frame fixture at (0.66, 0, 0.10) m
workpiece housing mesh "{parts}/housing.stl" units mm at fixture {{ friction 0.25 }}
friction 0.25
frame rimx at (20, -4, 40) mm rpy (135, 0, 90) deg in fixture
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move linear to pose in rimx (0, 0, -0.03) m speed 0.1 m/s
zero sensor
contact in rimx {{ approach +z speed 0.01 m/s; until force z >= 8 N within 6 s }}
follow edge in rimx {{
    edge from (0, 0, 0) m to (8, 0, 0) mm
    force z 15 N
    speed 20 mm/s
    limit force 80 N
}}
retreat 30 mm
move to ready speed 30 deg/s
"#,
        robots = programs.join("robots").display(),
        parts = programs.join("parts").display()
    )
}
