//! Stage 2: AST → checked `Plan` (plain serde data, SI units, world frame).

pub mod check;
pub mod law;
pub mod load;
pub mod path;
pub mod profile;
pub mod shape;
pub mod speed;
pub mod step;
pub mod surface;

pub use load::{FsLoader, LoadError, Loader, MemoryLoader};
pub use step::*;

use crate::diag::{Code, Diagnostic, SourceFile};

/// The arm, tool and frames of a script whose commands need not check clean
/// ([`check::Setup`]); the diagnostics when the text or the arm cannot be used.
pub fn setup(source: &SourceFile, loader: &dyn Loader) -> Result<check::Setup, Vec<Diagnostic>> {
    let (program, diags) = crate::syntax::parse(source);
    if diags
        .iter()
        .any(|d| matches!(d.code, Code::E009 | Code::E010 | Code::E070 | Code::E071 | Code::E072))
    {
        return Err(diags);
    }
    check::setup(source, &program, loader).map_err(|mut d| {
        d.splice(0..0, diags);
        d
    })
}

/// Parse and check a script; `loader` reads the files it refers to (the URDF).
/// Returns the plan when there are no errors, and every diagnostic either way.
pub fn compile(source: &SourceFile, loader: &dyn Loader) -> (Option<Plan>, Vec<Diagnostic>) {
    compile_overridden(source, loader, check::Overrides::default())
}

/// [`compile`] with the command line's changes to every step (`tactus run --speed`)
/// applied before the check, so the check sees the plan the arm will run.
pub fn compile_overridden(
    source: &SourceFile,
    loader: &dyn Loader,
    overrides: check::Overrides,
) -> (Option<Plan>, Vec<Diagnostic>) {
    let (program, diags) = crate::syntax::parse(source);
    // Input refused as a whole (too large, too deeply nested, characters or names or lines
    // it cannot hold) has nothing to check.
    if diags
        .iter()
        .any(|d| matches!(d.code, Code::E009 | Code::E010 | Code::E070 | Code::E071 | Code::E072))
    {
        return (None, diags);
    }
    // The checker is told what the parser reported, so it does not report it again.
    check::check_overridden(source, &program, diags, loader, overrides)
}
