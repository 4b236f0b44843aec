//! The checker's contract with the parser, and what the typed results made visible.

use crate::diag::{Code, Diagnostic, SourceFile};
use crate::plan::{compile, MemoryLoader, Plan};
use std::path::Path;

fn loader() -> MemoryLoader {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf");
    MemoryLoader::new().with("robots/rpy6.urdf", std::fs::read_to_string(urdf).unwrap())
}

fn grind_plate() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/grind_plate.tact");
    std::fs::read_to_string(path).unwrap()
}

fn compiled(text: &str) -> (Option<Plan>, Vec<Diagnostic>) {
    compile(&SourceFile::new("t.tact", text), &loader())
}

fn codes(diags: &[Diagnostic]) -> Vec<Code> {
    diags.iter().map(|d| d.code).collect()
}

const ARM: &str = "robot rpy6 from \"robots/rpy6.urdf\"\n\
    tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }\n";

#[test]
fn the_bundled_program_checks_cleanly() {
    let (plan, diags) = compiled(&grind_plate());
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

#[test]
fn a_number_the_parser_rejected_is_reported_once() {
    let text = grind_plate().replace("speed 0.05 m/s\n    policy", "speed nan m/s\n    policy");
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E008]);
}

#[test]
fn check_alone_reports_an_unusable_number_itself() {
    // Without the parser's diagnostics the checker cannot skip the NaN silently.
    let text = grind_plate().replace("speed 0.05 m/s\n    policy", "speed nan m/s\n    policy");
    let source = SourceFile::new("t.tact", text);
    let (program, _) = crate::syntax::parse(&source);
    let (plan, diags) = super::check(&source, &program, &loader());
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E008]);
    assert_eq!(source.slice(diags[0].span), "nan m/s");
}

#[test]
fn a_joint_pose_may_come_before_the_robot() {
    let text = format!("home = joints (0, 40, 85, 0, -35, 0) deg\n{ARM}move to home\n");
    let (plan, diags) = compiled(&text);
    assert!(diags.is_empty(), "{diags:?}");
    assert!(plan.is_some());
}

#[test]
fn a_joint_pose_without_any_robot_is_reported_at_the_first_motion() {
    let text = "tool t { mass 1 kg; shape sphere radius 0.01 m }\n\
        home = joints (0, 0, 0, 0, 0, 0) deg\nwait 1 s\nmove to home\n";
    let (_, diags) = compiled(text);
    assert_eq!(codes(&diags), [Code::E024]);
    assert_eq!(diags[0].message, "motion command before any `robot` is declared");
}

#[test]
fn a_robot_clause_given_twice_is_reported() {
    let text = "robot rpy6 from \"robots/rpy6.urdf\" { tip \"tool0\"\n tip \"tool0\" }\n";
    let (_, diags) = compiled(text);
    assert!(diags
        .iter()
        .any(|d| d.code == Code::E035 && d.message == "`tip` is given twice"));
}

#[test]
fn a_raster_too_fine_to_count_is_refused_not_a_panic() {
    let text = grind_plate().replace("pitch 30 mm", "pitch 1e-300 m");
    let (plan, diags) = compiled(&text);
    assert!(plan.is_none());
    assert_eq!(codes(&diags), [Code::E033]);
    assert_eq!(diags[0].message, "the path expands to more than 100000 waypoints");
}

#[test]
fn equally_close_names_suggest_the_same_one_every_time() {
    let text = format!("{ARM}frame b at (0.5, 0, 0.2) m\nframe a at (0.5, 0, 0.2) m\ncontact in c {{ }}\n");
    for _ in 0..20 {
        let (_, diags) = compiled(&text);
        let unknown = diags.iter().find(|d| d.code == Code::E022).unwrap();
        assert_eq!(unknown.help.as_deref(), Some("did you mean `a`?"));
    }
}
