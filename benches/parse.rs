//! `cargo bench --bench parse`: the same figures as `tactus bench parse`.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures
fn main() {
    println!("{}", tactus::cli::bench::parse_bench(10_000, 30));
}
