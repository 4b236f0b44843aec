//! Stage 1: script text → typed AST with spans.

pub mod ast;
pub mod parse;
mod shift;
pub mod units;

pub use parse::{parse, MAX_LINE_BYTES, MAX_NAME_LEN, MAX_NESTING, MAX_SOURCE_BYTES};
