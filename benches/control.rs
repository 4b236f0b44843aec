//! `cargo bench --bench control`: the figures of `tactus bench ik` and `tactus bench tick`.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures
fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf");
    if let Ok(m) = tactus::robot::RobotModel::from_urdf_file(&path, None) {
        tactus::cli::bench::ik_bench(&m, 10_000);
    }
    tactus::cli::bench::tick_bench(20_000, 200_000, None);
    tactus::cli::bench::sim_bench(5);
}
