//! Workpieces from CAD meshes: read (STL binary and ASCII, OBJ), validate and repair the
//! winding, find the sharp edges a deburring program follows and the surface points a
//! grinding program presses on. Pure: bytes in, plain data out, no I/O and no diagnostics
//! (the checker turns [`MeshError`] and [`Repairs`] into located ones).

pub mod collision;
pub mod edges;
pub mod mesh;
mod obj;
pub mod simplify;
mod stl;
pub mod surface;

pub use collision::{collision_mesh, PLANAR_DISTANCE, PLANAR_RAD};
pub use edges::{feature_edges, FeatureEdge, DEFAULT_SHARP_DEG};
pub use mesh::{load, Mesh, MeshError, MeshErrorKind, Repairs, MAX_MESH_BYTES, MAX_TRIANGLES};
pub use simplify::{collision_within, Collision, DEFAULT_COLLISION_TOLERANCE, MAX_COLLISION_TOLERANCE};

#[cfg(test)]
mod collision_tests;
#[cfg(test)]
mod simplify_tests;
#[cfg(test)]
mod tests;
