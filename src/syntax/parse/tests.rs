//! The builder and the grammar must agree; when they drift apart the statement is reported
//! as an internal error (E000), never dropped in silence.

use super::builder::Builder;
use super::{Rule, TactusParser};
use crate::diag::{Checked, Code, Diagnostic, Diagnostics, SourceFile, Span};
use pest::iterators::Pair;
use pest::Parser;
use std::cell::RefCell;

/// Parse `text` with `rule`, as a grammar that drifted from the builder would hand it over.
fn pair(rule: Rule, text: &str) -> Pair<'_, Rule> {
    match TactusParser::parse(rule, text).map(|mut pairs| pairs.next()) {
        Ok(Some(p)) => p,
        other => panic!("`{text}` does not parse as {rule:?}: {other:?}"),
    }
}

/// Run one builder function on `text`; it must fail, and what it reported is returned.
fn drift<T: std::fmt::Debug>(text: &str, run: impl FnOnce(Builder<'_>) -> Checked<T>) -> Vec<Diagnostic> {
    let diags = RefCell::new(Diagnostics::new());
    let built = run(Builder::new(0, text, &diags));
    assert!(built.is_err(), "a drift was built into {built:?}");
    diags.into_inner().into_vec()
}

fn only_internal_error(diags: &[Diagnostic]) -> &Diagnostic {
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert_eq!(diags[0].code, Code::E000, "{diags:?}");
    &diags[0]
}

#[test]
fn a_statement_of_an_unknown_rule_is_an_internal_error_at_its_span() {
    let text = "10 N";
    let diags = drift(text, |b| b.statement(pair(Rule::quantity, text)));
    let d = only_internal_error(&diags);
    assert_eq!(d.span, Span::new(0, 4));
    assert_eq!(d.message, "internal error: expected a `statement`, found `quantity`");
}

#[test]
fn a_child_of_another_rule_names_the_rule_expected_the_parent_and_the_rule_found() {
    // A builder that reads `force_clause` like `speed_clause = { "speed" ~ quantity }`.
    let text = "force z 10 N";
    let diags = drift(text, |b| b.quantity_of(pair(Rule::force_clause, text)));
    let d = only_internal_error(&diags);
    assert_eq!(d.span, Span::new(0, text.len()));
    assert_eq!(
        d.message,
        "internal error: expected a `quantity` inside `force_clause`, found `axis_value`"
    );
}

#[test]
fn a_child_left_over_is_an_internal_error() {
    // `vector` handed to the `quantity` builder: the second number is not read.
    let text = "(1, 2) m";
    let diags = drift(text, |b| b.quantity(pair(Rule::vector, text)));
    let d = only_internal_error(&diags);
    assert_eq!(d.span, Span::new(0, text.len()));
    assert_eq!(d.message, "internal error: unexpected `number` inside `vector`");
}

#[test]
fn a_child_missing_is_an_internal_error() {
    // `zero_cmd = { "zero" ~ "sensor" }` has no children; a `wait` needs a quantity.
    let text = "zero sensor";
    let diags = drift(text, |b| b.quantity_of(pair(Rule::zero_cmd, text)));
    let d = only_internal_error(&diags);
    assert_eq!(
        d.message,
        "internal error: expected a `quantity` inside `zero_cmd`, found nothing"
    );
}

#[test]
fn a_token_of_unknown_text_is_an_internal_error() {
    // An axis letter the builder has no case for (as if the grammar added `w`).
    let text = "w";
    let diags = drift(text, |b| b.axis(pair(Rule::word, text)));
    let d = only_internal_error(&diags);
    assert_eq!(d.span, Span::new(0, 1));
    assert_eq!(
        d.message,
        "internal error: expected `x`, `y` or `z` in `word`, found `w`"
    );
}

/// Every script the project ships, good and bad, is built without an internal error: the
/// builder covers every rule those scripts use.
#[test]
fn the_bundled_and_golden_scripts_build_without_internal_errors() {
    let scripts = corpus();
    assert!(scripts.len() >= 40, "only {} scripts found", scripts.len());
    for text in scripts {
        let (_, diags) = super::parse(&SourceFile::new("corpus.tact", text.as_str()));
        let internal: Vec<_> = diags.iter().filter(|d| d.code == Code::E000).collect();
        assert!(internal.is_empty(), "{text}\n{internal:?}");
    }
}

/// The scripts the project ships, for the tests above and below.
fn corpus() -> Vec<String> {
    scripts_in(&["programs", "tests/golden/diag"])
        .into_iter()
        .map(|(_, text)| text)
        .collect()
}

/// Words and signs that make the grammar take its rarer paths when spliced into a script.
const SPLICE: &[&str] = &[
    "}",
    "{",
    "(",
    ")",
    ",",
    ";",
    "\n",
    "=",
    "in",
    "to",
    "at",
    "rpy (0, 0, 0) deg",
    "x",
    "+z",
    ">=",
    "1",
    "2 mm",
    "(0; 1) m",
    "\"",
    "linear",
    "speed 1 m/s",
    "force z 5 N",
    "and",
    "or",
    "retry 2",
    "frame",
    "wipe",
    "repeat 2 {",
    "tilt 1 deg about x",
    "offset 1 mm",
    "sensor",
    "nan",
];

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 400, failure_persistence: None, ..Default::default() })]

    /// Whatever a user types, the builder never meets a pair it does not know.
    #[test]
    fn spliced_scripts_never_meet_a_drift(
        which in proptest::prelude::any::<proptest::sample::Index>(),
        edits in proptest::collection::vec((proptest::prelude::any::<proptest::sample::Index>(), 0usize..8, 0..SPLICE.len()), 1..5),
    ) {
        let scripts = corpus();
        let mut text = scripts[which.index(scripts.len())].clone();
        for (at, len, word) in edits {
            let start = (0..=at.index(text.len() + 1)).rev().find(|i| text.is_char_boundary(*i)).unwrap_or(0);
            let end = ((start + len).min(text.len())..=text.len()).find(|i| text.is_char_boundary(*i)).unwrap_or(text.len());
            text.replace_range(start..end, SPLICE[word]);
        }
        let (_, diags) = super::parse(&SourceFile::new("spliced.tact", text.as_str()));
        let internal: Vec<_> = diags.iter().filter(|d| d.code == Code::E000).collect();
        proptest::prop_assert!(internal.is_empty(), "{text}\n{internal:?}");
    }
}

/// The ordered lists of keywords `reserved` and `name_reserved` were written as before they
/// became tries (issue 20: the trie fails a unit or a name after one or two string tests).
const OLD_RESERVED: &[&str] = &[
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
    "retreat",
    "wait",
    "set",
    "zero",
    "repeat",
    "expect",
    "joints",
    "pose",
    "in",
    "at",
    "to",
    "from",
    "rpy",
    "speed",
    "accel",
    "within",
    "until",
    "and",
    "or",
    "linear",
    "approach",
    "force",
    "moment",
    "path",
    "edge",
    "policy",
    "gains",
    "limit",
    "ramp",
    "settle",
    "on",
    "orientation",
    "width",
    "pitch",
    "radius",
    "length",
    "size",
    "angle",
    "through",
    "along",
    "about",
    "tilt",
    "offset",
    "deviation",
    "sensor",
    "distance",
    "time",
    "thickness",
    "hold",
    "for",
];
const OLD_NAME_RESERVED: &[&str] = &[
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
    "retreat",
    "wait",
    "set",
    "zero",
    "repeat",
    "expect",
    "joints",
    "pose",
    "in",
    "at",
    "to",
    "from",
    "rpy",
    "speed",
    "accel",
    "linear",
    "world",
    "hold",
];

/// What the old rule `(w1 | w2 | …) ~ !ident_char` matched on `text`: the first word that
/// starts `text`, and only if no identifier character follows it (PEG does not go back to
/// try a later word).
fn old_rule_matches(words: &[&str], text: &str) -> bool {
    let Some(w) = words.iter().find(|w| text.starts_with(**w)) else {
        return false;
    };
    !text[w.len()..].starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
}

/// Every keyword, its prefixes, and each with an identifier character, a space or a `/`
/// after it, read by the trie exactly as by the old list (so `orientation` and `settle`,
/// which the old list's `or` and `set` shadowed, stay unreserved).
fn same_language(rule: Rule, words: &[&str]) {
    let mut probes = vec![
        "".to_string(),
        "x".into(),
        "N".into(),
        "mm".into(),
        "m/s".into(),
        "µm".into(),
    ];
    for w in OLD_RESERVED.iter().chain(words) {
        for end in 1..=w.len() {
            let stem = &w[..end];
            for tail in ["", "x", "_", "1", " ", "/s", "(", "é"] {
                probes.push(format!("{stem}{tail}"));
            }
        }
    }
    for p in &probes {
        let new = TactusParser::parse(rule, p).is_ok();
        assert_eq!(new, old_rule_matches(words, p), "{rule:?} on `{p}`");
    }
}

#[test]
fn reserved_words_are_the_old_list() {
    same_language(Rule::reserved, OLD_RESERVED);
    assert!(TactusParser::parse(Rule::reserved, "orientation").is_err());
    assert!(TactusParser::parse(Rule::reserved, "force").is_ok());
}

#[test]
fn name_reserved_words_are_the_old_list() {
    same_language(Rule::name_reserved, OLD_NAME_RESERVED);
}

/// The `.tact` scripts of the repository's `dirs`, by path, with their text.
fn scripts_in(dirs: &[&str]) -> Vec<(String, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scripts = Vec::new();
    for dir in dirs {
        let mut names: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap_or_else(|e| panic!("{dir}: {e}"))
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "tact"))
            .collect();
        names.sort();
        for p in names {
            let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            scripts.push((p.display().to_string(), text));
        }
    }
    scripts
}

/// Every script of the repository, the parse benchmark's and one that writes each kind of
/// statement twice (with comments, blank lines and `;` in between), parsed with the memo
/// of statements written again and with every statement built afresh: the same program and
/// the same diagnostics, spans included.
#[test]
fn a_statement_written_again_is_built_alike() {
    let mut scripts = scripts_in(&["programs", "tests/new_user", "tests/golden/diag", "fuzz/seeds/script"]);
    scripts.push(("bench".into(), crate::cli::bench::generate_script(2_000)));
    let twice = "task \"t\"\nrobot r from \"robots/rpy6.urdf\" { tip \"tool0\" }\n\
        tool t { mass 1 kg; tcp (0, 0, 0.1) m rpy (0, 0, 90) deg\n shape cylinder radius 2 cm length 4 cm }\n\
        frame f at (1, 0, 0) m rpy (0, 90, 0) deg in world\n\
        workpiece w plate (1, 1) m thickness 2 cm at f deviation tilt 1 deg about -x { friction 0.3; edges sharp > 40 deg }\n\
        home = joints (0, 40, 85, 0, -35, 0) deg\n\
        move to home speed 30 deg/s accel 100 deg/s^2 // a comment\n\
        move to home speed 30 deg/s accel 100 deg/s^2 // a comment\n\
        contact in f {\n  approach +z speed 2 cm/s\n  until (force z >= 8 N and time > 1 s) or distance >= 5 mm within 5 s\n  limit force 40 N\n}\n\
        contact in f {\n  approach +z speed 2 cm/s\n  until (force z >= 8 N and time > 1 s) or distance >= 5 mm within 5 s\n  limit force 40 N\n}\n\
        wipe in f { force z 10 N; moment x 0 Nm, y 0 Nm\n path raster size (0.2, 0.1) m pitch 1 cm angle 30 deg\n speed 0.1 m/s; policy case1\n\
          gains { kp 100 N/m, 1 N/m; kd (1, 2, 3) Ns/m }\n on contact_lost retry 2\n ramp 1 s; settle 0.5 s; orientation rpy (0, 0, 1) deg }\n\n\
        wipe in f { force z 10 N; moment x 0 Nm, y 0 Nm\n path raster size (0.2, 0.1) m pitch 1 cm angle 30 deg\n speed 0.1 m/s; policy case1\n\
          gains { kp 100 N/m, 1 N/m; kd (1, 2, 3) Ns/m }\n on contact_lost retry 2\n ramp 1 s; settle 0.5 s; orientation rpy (0, 0, 1) deg }\n\n\
        hold in f { force z 5 N; for 2 s }\nhold in f { force z 5 N; for 2 s }\n\
        retreat 5 cm along -z in f speed 0.1 m/s\nretreat 5 cm along -z in f speed 0.1 m/s\n\
        repeat 2 { wait 1 s\n set policy case1\n zero sensor }\nrepeat 2 { wait 1 s\n set policy case1\n zero sensor }\n\
        set gains { kp 10 N/m }\nset gains { kp 10 N/m }\nset friction sensor\nset friction sensor\n\
        expect rms force_error < 2 N, max tilt < 5 deg\nexpect rms force_error < 2 N, max tilt < 5 deg\n\
        move linear to pose in f (0, 0, -5) cm rpy (0, 0, 0) deg\nmove linear to pose in f (0, 0, -5) cm rpy (0, 0, 0) deg\n\
        move to x3\nmove to x3\nmove to oops oops\nmove to oops oops\nwait 1 furlong\nwait 1 furlong\n";
    scripts.push(("twice".into(), twice.into()));
    let parse_with = |text: &str, memo: bool| {
        super::NO_MEMO.with(|off| off.set(!memo));
        let parsed = crate::syntax::parse(&SourceFile::new("t.tact", text.to_string()));
        super::NO_MEMO.with(|off| off.set(false));
        parsed
    };
    let mut statements = 0;
    for (name, text) in &scripts {
        let (fresh, fresh_diags) = parse_with(text, false);
        let (memo, memo_diags) = parse_with(text, true);
        // As text: a number the parser could not use is NaN, never equal to itself.
        assert_eq!(format!("{memo:?}"), format!("{fresh:?}"), "{name}");
        assert_eq!(format!("{memo_diags:?}"), format!("{fresh_diags:?}"), "{name}");
        statements += fresh.items.len();
    }
    assert!(statements > 1000, "{statements}");
    // The memo is used: each statement of the twice-written script written again is a copy
    // but `wait 1 furlong` (the builder reports the unit; the declarations are not repeated).
    super::COPIED.with(|n| n.set(0));
    let (p, _) = parse_with(twice, true);
    let copied = super::COPIED.with(|n| n.get());
    assert_eq!(copied, 12, "{copied} of {} statements copied", p.items.len());
}

/// The recovery loop split anywhere gives the one-thread loop's program, diagnostics and
/// failed names: at about 60 evenly spaced line starts of the repository's scripts and of scripts with
/// mistakes (inside blocks, comments and failed statements, where the halves cannot be
/// joined), and at the guess of long ones, where they are.
#[test]
fn a_script_split_anywhere_parses_alike() {
    let scripts = scripts_in(&["programs", "tests/golden/diag"]);
    let bench = crate::cli::bench::generate_script(3_000);
    let broken = format!(
        "{}\nmove to nowhere oops\n/* a comment\nmove to home\n*/\nwipe in f {{ force z 10 N\n  path oops\n}}\n}}\n{}",
        &bench[..bench.len() / 3],
        &bench[bench.len() / 3..]
    );
    let parse = |text: &str, split: Option<usize>| {
        let diags = RefCell::new(Diagnostics::new());
        let mut failed = Vec::new();
        let items = super::statements_split(text, split, &diags, &mut failed);
        format!("{items:?}\n{:?}\n{failed:?}", diags.into_inner().into_vec())
    };
    super::JOINED.with(|n| n.set(0));
    let mut tried = 0;
    for (name, text) in scripts
        .iter()
        .chain([("bench".to_string(), bench.clone()), ("broken".to_string(), broken)].iter())
    {
        let alone = parse(text, None);
        let lines: Vec<usize> = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        let every = (lines.len() / 60).max(1);
        let mut at: Vec<usize> = lines.iter().copied().step_by(every).collect();
        at.extend(super::split_guess(text));
        at.push(text.len() / 2 + 1);
        for split in at.into_iter().filter(|i| text.is_char_boundary(*i)) {
            assert_eq!(parse(text, Some(split)), alone, "{name} split at byte {split}");
            tried += 1;
        }
    }
    let joined = super::JOINED.with(|n| n.get());
    // Both ways are taken: halves joined, and halves missed (the second stopped, dropped).
    assert!(
        tried > 500 && joined > 100 && tried - joined > 100,
        "{joined} of {tried} splits joined"
    );
    // A guess inside a block comment (its lines look like statements) is no guess: the
    // second half would parse the comment's 900 nested blocks for nothing.
    let half = bench[..bench.len() / 2].rfind('\n').map_or(0, |i| i + 1);
    let bomb = format!(
        "{}/*\n{}*/\n{}",
        &bench[..half],
        "repeat 1 {\n".repeat(900),
        &bench[half..]
    );
    let comment_end = half + 3 + 11 * 900 + 3;
    assert!(super::split_guess(&bomb).is_none_or(|at| at >= comment_end));
    assert_eq!(parse(&bomb, super::split_guess(&bomb)), parse(&bomb, None));
    // A long script is split by `parse` itself, at its guess, and joined there.
    super::JOINED.with(|n| n.set(0));
    assert!(bench.len() >= super::PARALLEL_BYTES);
    let (program, diags) = crate::syntax::parse(&SourceFile::new("t.tact", bench.clone()));
    assert!(diags.is_empty() && program.items.len() > 1000);
    assert_eq!(super::JOINED.with(|n| n.get()), 1);
}
