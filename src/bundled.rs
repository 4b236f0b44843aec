//! The programs and robot shipped inside the binary, so `tactus bench`, the REPL's default
//! scene and an installed `tactus` work from any directory (no checkout needed).

use crate::plan::MemoryLoader;

/// `programs/wipe_whiteboard.tact`: the patent's whiteboard experiment (docs/method.md §1, §14).
pub const WIPE_WHITEBOARD: &str = include_str!("../programs/wipe_whiteboard.tact");
/// The name the bundled whiteboard program is reported under.
pub const WIPE_WHITEBOARD_NAME: &str = "programs/wipe_whiteboard.tact";
/// `programs/robots/rpy6.urdf`: the patent's 6-DOF RPY arm (Fig. 1, docs/method.md §4).
pub const RPY6_URDF: &str = include_str!("../programs/robots/rpy6.urdf");

/// The bundled files by the paths the bundled programs use.
pub fn loader() -> MemoryLoader {
    MemoryLoader::new().with("robots/rpy6.urdf", RPY6_URDF)
}
