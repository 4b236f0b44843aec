//! `cargo bench --bench parse`: the same figures as `tactus bench parse`.
fn main() {
    println!("{}", tactus::cli::bench::parse_bench(10_000, 30));
}
