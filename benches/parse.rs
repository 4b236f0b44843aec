//! `cargo bench --bench parse`: the same figures as `tactus bench parse`.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures
use tactus::cli::bench::{parse_bench, Statements};

fn main() {
    for statements in [Statements::Repeated, Statements::Distinct] {
        println!("{}", parse_bench(10_000, 30, statements));
    }
}
