//! No input makes `check` panic; every diagnostic points inside the input.
#![allow(clippy::expect_used)] // in the proptest strategies, outside #[test]

use crate::common;

use proptest::prelude::*;
use tactus::diag::{Code, SourceFile};

fn check_text(text: String) -> Vec<tactus::diag::Diagnostic> {
    let src = SourceFile::new("fuzz.tact", text);
    let (_, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    for d in &diags {
        assert!(
            d.span.start <= d.span.end && d.span.end <= src.text.len(),
            "span {:?} outside {} bytes",
            d.span,
            src.text.len()
        );
        for l in &d.secondary {
            assert!(l.span.end <= src.text.len());
        }
        let _ = d.render(&src);
    }
    diags
}

const TOKENS: &[&str] = &[
    "task",
    "robot",
    "tool",
    "frame",
    "workpiece",
    "friction",
    "move",
    "contact",
    "wipe",
    "follow",
    "edge",
    "retreat",
    "wait",
    "set",
    "zero",
    "sensor",
    "repeat",
    "expect",
    "joints",
    "pose",
    "in",
    "at",
    "to",
    "rpy",
    "speed",
    "linear",
    "approach",
    "until",
    "within",
    "force",
    "moment",
    "path",
    "line",
    "zigzag",
    "spiral",
    "raster",
    "policy",
    "case1",
    "gains",
    "limit",
    "ramp",
    "on",
    "contact_lost",
    "retry",
    "and",
    "or",
    "x",
    "y",
    "z",
    "+z",
    "-x",
    "board",
    "home",
    "=",
    "{",
    "}",
    "(",
    ")",
    ",",
    ";",
    ">=",
    "<",
    "0",
    "1.5",
    "-2",
    "1e9",
    "nan",
    "inf",
    "m",
    "mm",
    "deg",
    "N",
    "Nm",
    "m/s",
    "s",
    "kg",
    "\"robots/rpy6.urdf\"",
    "\"",
    "//c\n",
    "/*",
    "\n",
    " ",
    "é",
    "\t",
];

fn programs() -> Vec<String> {
    ["wipe_whiteboard", "grind_plate", "deburr_edge"]
        .iter()
        .map(|p| std::fs::read_to_string(common::root().join(format!("programs/{p}.tact"))).expect("program"))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        match tactus::cli::source_from_bytes("fuzz.tact".into(), bytes) {
            Ok(src) => { check_text(src.text); }
            Err(tactus::cli::LoadError::Invalid(invalid)) => {
                let (src, d) = *invalid;
                prop_assert_eq!(d.code, Code::E011);
                let _ = d.render(&src);
            }
            Err(tactus::cli::LoadError::Io(_)) => prop_assert!(false, "no I/O here"),
        }
    }

    #[test]
    fn token_soup_never_panics(tokens in proptest::collection::vec(0..TOKENS.len(), 0..120)) {
        let text: Vec<&str> = tokens.iter().map(|&i| TOKENS[i]).collect();
        check_text(text.join(" "));
    }

    #[test]
    fn mutated_programs_never_panic(which in 0usize..3, edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..12, 0..TOKENS.len()), 1..6)) {
        let mut text = programs()[which].clone();
        for (at, len, tok) in edits {
            let start = at.index(text.len() + 1);
            let start = (0..=start).rev().find(|i| text.is_char_boundary(*i)).unwrap_or(0);
            let end = (start + len).min(text.len());
            let end = (end..=text.len()).find(|i| text.is_char_boundary(*i)).unwrap_or(text.len());
            text.replace_range(start..end, TOKENS[tok]);
        }
        check_text(text);
    }
}

#[test]
fn deep_nesting_is_refused_before_parsing() {
    let text = format!("repeat 1 {{\n{}", "(".repeat(100_000));
    let diags = check_text(text);
    assert_eq!(diags.len(), 1);
    assert_eq!(diags[0].code, Code::E010);
    let braces = "repeat 2 { ".repeat(tactus::syntax::MAX_NESTING + 1);
    assert_eq!(check_text(braces)[0].code, Code::E010);
}

#[test]
fn oversized_input_is_refused() {
    let diags = check_text(" ".repeat(tactus::syntax::MAX_SOURCE_BYTES + 1));
    assert_eq!(diags.iter().map(|d| d.code).collect::<Vec<_>>(), vec![Code::E009]);
}

#[test]
fn unusable_numbers_are_reported() {
    for bad in ["nan", "inf", "-inf", "1e400", "1e-400"] {
        let diags = check_text(format!("wait {bad} s\n"));
        assert!(
            diags.iter().any(|d| d.code == Code::E008),
            "{bad}: {:?}",
            diags.iter().map(|d| d.code).collect::<Vec<_>>()
        );
    }
}

#[test]
fn unterminated_comment_is_reported() {
    let diags = check_text("task \"t\"\n/* never closed\nmove to home\n".into());
    assert!(diags.iter().any(|d| d.code == Code::E012));
}
