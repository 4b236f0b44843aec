//! Every integration test in one binary: one module per test file, `common` shared.
//!
//! One binary instead of one per file: each was its own ~100 MB release link of the whole
//! crate and its dependencies (docs/performance.md, "First build"). Run one file's tests
//! with its module's name as the filter, e.g. `cargo test --release --test it golden::`.
//! The tests share one process: none changes the working directory, an environment
//! variable or a signal disposition of its own process, and each names its scratch files
//! after its module.

mod common;

mod alloc_free;
mod bench;
mod bounds;
mod cli;
mod control;
mod edge_path;
mod effort;
mod explain;
mod faults;
mod footprint;
mod fuzz_stable;
mod geometry;
mod golden;
mod hardening;
mod heavy_tool;
mod hold;
mod language_reference;
mod limits;
mod log;
mod log_readback;
mod meaning;
mod mesh;
mod new_user;
mod paths_and_bounds;
mod plant;
mod plot;
mod recovery;
mod repl;
mod repl_undo;
mod robot;
mod robustness;
mod run_outputs;
mod sensor;
mod signals;
mod sim;
mod supervision;
mod surface;
mod targets;
