//! The fuzz targets of `fuzz/` (the same functions, `fuzz/src/targets.rs`) on the stable
//! toolchain without AFL++: a mutation fuzzer without coverage feedback (bit flips,
//! interesting bytes and numbers, deletions, duplications, splices between seeds, tokens
//! of the language and the REPL), every input run under `catch_unwind`.
//!
//! - `seeds_pass_every_target` (always run): every seed through its target.
//! - `fuzz` (ignored): `FUZZ_TARGET=log FUZZ_SECONDS=1800 cargo test --release --test
//!   it -- --ignored --nocapture fuzz_stable::fuzz` runs one target (or all, without FUZZ_TARGET)
//!   for that long; a panicking input is written to `fuzz/out/stable-TARGET/` and fails
//!   the test; so is a slow one (over 2 s). fuzz/README.md has the runs.
//! - `replay` (ignored): `FUZZ_TARGET=T FUZZ_REPLAY=PATH` times saved inputs again.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

#[path = "../../fuzz/src/targets.rs"]
mod targets;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn seeds(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds").join(target);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn seeds_pass_every_target() {
    for (name, target) in targets::ALL {
        let seeds = seeds(name);
        assert!(!seeds.is_empty(), "no seeds for {name}");
        for s in &seeds {
            target(s);
        }
    }
}

/// xorshift64*: deterministic from FUZZ_SEED.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "{",
    "}",
    "(",
    ")",
    "\n",
    ";",
    ",",
    " ",
    "1e308",
    "-1e308",
    "5e-324",
    "NaN",
    "nan",
    "inf",
    "0",
    "-0",
    "1e12",
    "1e-12",
    "99999999999999999999",
    "repeat 1000000 ",
    "wait 1e11 s",
    "for 1e11 s",
    "within 1e12 s",
    "speed 1e-12 m/s",
    " m",
    " mm",
    " s",
    " N",
    " deg",
    " m/s",
    "wipe in board { force z 10 N; path line to (0, 0.3, 0) m; speed 0.2 m/s }",
    "hold in board { force z 10 N; for 1 s }",
    "move to home",
    "move linear to start speed 0.25 m/s",
    "jog x +10 mm",
    "jog J3 +5 deg",
    "jog z -1 mm in board",
    "teach p",
    "undo",
    "where",
    "list",
    "help",
    "help jog",
    "policy case1",
    "save x.tact",
    "load x.tact",
    "log start x.mcap",
    "break 3",
    "next",
    "continue",
    "show",
    "zero sensor",
    "on contact_lost skip",
    "limit force 40 N",
    "\u{feff}",
    "\u{200b}",
    "µ",
    "\r",
    "\r\n",
    "\u{0}",
    "/*",
    "*/",
    "//",
    "\"",
    "/plan",
    "/events",
    "/tick",
    "step 0 started",
    "<joint",
    "</robot>",
    "<limit effort=\"1\"/>",
];

const INTERESTING: &[u8] = &[0, 1, 0x7f, 0x80, 0xff, b'\n', b'{', b'}', b'9', b'-', b'e', b'.'];

fn mutate(rng: &mut Rng, input: &[u8], pool: &[Vec<u8>]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let len = v.len();
        match rng.below(9) {
            0 if len > 0 => {
                let i = rng.below(len);
                v[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                v[i] = INTERESTING[rng.below(INTERESTING.len())];
            }
            2 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                v.drain(i..i + n);
            }
            3 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(256));
                let piece = v[i..i + n].to_vec();
                let at = rng.below(len + 1);
                for _ in 0..1 + rng.below(8) {
                    v.splice(at..at, piece.iter().copied());
                }
            }
            4 | 5 => {
                let t = TOKENS[rng.below(TOKENS.len())].as_bytes();
                let at = rng.below(len + 1);
                v.splice(at..at, t.iter().copied());
            }
            6 if !pool.is_empty() => {
                let other = &pool[rng.below(pool.len())];
                if !other.is_empty() {
                    let a = rng.below(other.len());
                    let b = a + rng.below(other.len() - a) + 1;
                    let at = rng.below(len + 1);
                    v.splice(at..at, other[a..b].iter().copied());
                }
            }
            7 if len >= 8 => {
                // A little-endian number somewhere (MCAP lengths, counts, times).
                let i = rng.below(len - 7);
                let n: u64 = [0, 1, u64::MAX, u64::MAX / 2, 1 << 32, 1 << 40, rng.next()][rng.below(7)];
                v[i..i + 8].copy_from_slice(&n.to_le_bytes());
            }
            _ if len > 0 => {
                let i = rng.below(len);
                v.truncate(i);
            }
            _ => v.push(rng.next() as u8),
        }
    }
    v.truncate(1 << 20);
    v
}

#[test]
#[ignore = "long: FUZZ_SECONDS=N cargo test --release --test it -- --ignored fuzz_stable::fuzz"]
fn fuzz() {
    let seconds: u64 = std::env::var("FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let only = std::env::var("FUZZ_TARGET").ok();
    let seed: u64 = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(19);
    // Quiet panics: a finding is reported below, once.
    std::panic::set_hook(Box::new(|_| {}));
    let mut failures = Vec::new();
    for (name, target) in targets::ALL {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let mut pool = seeds(name);
        let mut rng = Rng(seed ^ 0x9e37_79b9_7f4a_7c15 ^ name.len() as u64);
        let out = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fuzz/out")
            .join(format!("stable-{name}"));
        let (start, mut runs, mut crashes, mut slow) = (Instant::now(), 0u64, 0u64, 0u64);
        let mut slowest = Duration::ZERO;
        while start.elapsed() < Duration::from_secs(seconds) {
            let base = pool[rng.below(pool.len())].clone();
            let input = mutate(&mut rng, &base, &pool);
            let t = Instant::now();
            let result = std::panic::catch_unwind(|| target(&input));
            let took = t.elapsed();
            runs += 1;
            slowest = slowest.max(took);
            let finding = match (&result, took > Duration::from_secs(2)) {
                (Err(_), _) => Some("crash"),
                (Ok(()), true) => Some("slow"),
                _ => None,
            };
            if let Some(kind) = finding {
                if kind == "crash" {
                    crashes += 1;
                } else {
                    slow += 1;
                }
                std::fs::create_dir_all(&out).unwrap();
                std::fs::write(out.join(format!("{kind}-{runs}")), &input).unwrap();
            } else if pool.len() < 4096 && rng.below(64) == 0 {
                // Without coverage, keep an occasional survivor to mutate further.
                pool.push(input);
            }
        }
        let line = format!(
            "{name}: {runs} executions in {:.0} s, {crashes} crashes, {slow} slow (> 2 s), slowest {slowest:?}, pool {}",
            start.elapsed().as_secs_f64(),
            pool.len()
        );
        eprintln!("{line}");
        if crashes + slow > 0 {
            failures.push(format!("{line}; inputs in {}", out.display()));
        }
    }
    let _ = std::panic::take_hook();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `FUZZ_TARGET=repl FUZZ_REPLAY=fuzz/out/stable-repl/slow-15 cargo test --release --test
/// it -- --ignored fuzz_stable::replay --nocapture`: one saved input (or every file of a
/// folder) through its target again, timed, to tell a real finding from a starved machine.
#[test]
#[ignore = "a tool: FUZZ_TARGET=T FUZZ_REPLAY=PATH"]
fn replay() {
    let (Ok(name), Ok(path)) = (std::env::var("FUZZ_TARGET"), std::env::var("FUZZ_REPLAY")) else {
        panic!("set FUZZ_TARGET and FUZZ_REPLAY");
    };
    let target = targets::ALL
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .unwrap_or_else(|| panic!("no target {name}"));
    let path = PathBuf::from(path);
    let mut files: Vec<PathBuf> = if path.is_dir() {
        std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()).collect()
    } else {
        vec![path]
    };
    files.sort();
    for f in files {
        let input = std::fs::read(&f).unwrap();
        let t = Instant::now();
        let result = std::panic::catch_unwind(|| target(&input));
        eprintln!(
            "{}: {} in {:?}",
            f.display(),
            if result.is_ok() { "ok" } else { "PANIC" },
            t.elapsed()
        );
    }
}
