//! `cargo bench --bench mesh`: the figures of `tactus bench mesh` and the mesh half of
//! `tactus bench sim` (issue 16, "Performance").
#![allow(clippy::expect_used, clippy::unwrap_used)] // a bench may panic on its own fixtures
fn main() {
    tactus::cli::mesh_bench::mesh_bench(1_000_000, 3).unwrap();
    tactus::cli::mesh_bench::sim_mesh_bench(100_000, None, None).unwrap();
}
