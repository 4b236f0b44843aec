//! Stage 2: AST → checked `Plan` (plain serde data, SI units, world frame).

pub mod check;
pub mod load;
pub mod step;

pub use load::{FsLoader, LoadError, Loader, MemoryLoader};
pub use step::*;

use crate::diag::{Code, Diagnostic, SourceFile};

/// Parse and check a script; `loader` reads the files it refers to (the URDF).
/// Returns the plan when there are no errors, and every diagnostic either way.
pub fn compile(source: &SourceFile, loader: &dyn Loader) -> (Option<Plan>, Vec<Diagnostic>) {
    let (program, mut diags) = crate::syntax::parse(source);
    // Input refused as a whole (too large, too deeply nested) has nothing to check.
    if diags.iter().any(|d| matches!(d.code, Code::E009 | Code::E010)) {
        return (None, diags);
    }
    let (plan, more) = check::check(source, &program, loader);
    diags.extend(more);
    diags.sort_by_key(|d| (d.span.start, d.span.end));
    let plan = if diags.iter().any(Diagnostic::is_error) {
        None
    } else {
        plan
    };
    (plan, diags)
}
