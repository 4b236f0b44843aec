//! Stage 1: script text → typed AST with spans.

pub mod ast;
pub mod parse;
pub mod units;

pub use parse::{parse, MAX_NESTING, MAX_SOURCE_BYTES};
