//! The shapes of the tool and the workpieces, and their geometry: extents, volume, the
//! inertia of a solid, where a shape's centre lies relative to the TCP or a part's surface
//! frame. One source for the simulator's colliders, the log's drawing and the checker.
//! Split from `step` (the plan's data); `step` re-exports the types.

use super::step::{from_pose, ToolSpec, WorkpieceSpec, DEFAULT_COMPLIANCE, MOMENT_DAMPING_INERTIA};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, Weak};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ShapeSpec {
    /// Full extents along x, y, z, m.
    Box {
        size: [f64; 3],
    },
    /// Axis along z.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A part from CAD (workpieces only), in its own frame: the file's origin and axes.
    Mesh(Box<MeshShape>),
}

/// A checked mesh workpiece: the triangles travel in the plan, so nothing after `check`
/// reads the file (docs/meshes.md).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MeshShape {
    /// The file as the script wrote it, relative to the script.
    pub file: String,
    /// Metres per unit of the file's numbers (`units mm`: 0.001).
    pub units: f64,
    /// Hash of the checked mesh (FNV-1a of its vertices and triangles, in metres).
    pub hash: String,
    /// Dihedral angle above which an edge is a feature edge, degrees.
    pub sharp_deg: f64,
    /// How far the collision mesh's simplified curved faces may lie from the mesh, m
    /// (`collision tolerance 10 um`; 0 keeps them as loaded).
    #[serde(default = "default_collision_tolerance")]
    pub collision_tolerance: f64,
    /// Smallest and largest corner, m, in the part's frame.
    pub bounds: [[f64; 3]; 2],
    /// Welded, cleaned, wound outward; m, in the part's frame. Shared: a clone of the shape
    /// (the checker takes one per feature reference) does not copy the triangles.
    #[serde(with = "shared_mesh")]
    pub mesh: Arc<crate::geometry::Mesh>,
    /// The feature edges and the collision mesh, each computed once per mesh content and
    /// shared by every copy of the shape (see [`Derived`]); never serialized.
    #[serde(skip)]
    derived: Derived,
}

fn default_collision_tolerance() -> f64 {
    crate::geometry::DEFAULT_COLLISION_TOLERANCE
}

/// Equal when the serialized fields are: the cache is what they determine.
impl PartialEq for MeshShape {
    fn eq(&self, o: &Self) -> bool {
        self.file == o.file
            && self.units == o.units
            && self.hash == o.hash
            && self.sharp_deg == o.sharp_deg
            && self.collision_tolerance == o.collision_tolerance
            && self.bounds == o.bounds
            && self.mesh == o.mesh
    }
}

/// A plan's mesh through serde as the mesh itself (serde's `rc` feature is off).
mod shared_mesh {
    use crate::geometry::Mesh;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use std::sync::Arc;

    pub fn serialize<S: Serializer>(m: &Arc<Mesh>, s: S) -> Result<S::Ok, S::Error> {
        m.as_ref().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Arc<Mesh>, D::Error> {
        Mesh::deserialize(d).map(Arc::new)
    }
}

/// What a mesh workpiece's consumers derive from it, computed on first use and kept: the
/// feature edges (the checker's edge and face references, the log's drawing) and the
/// collision mesh (the checker's E076 sweep and the simulator). The checker takes it from a
/// process-wide table keyed by the mesh's content, its sharp angle and its collision
/// tolerance, so a REPL session that compiles the script again for every command, and a
/// `tactus run` that checks and then simulates, build each once; the table holds the
/// entries weakly, so a dropped plan frees them.
#[derive(Clone, Default)]
pub struct Derived(Arc<DerivedParts>);

#[derive(Default)]
struct DerivedParts {
    edges: OnceLock<Vec<crate::geometry::FeatureEdge>>,
    collision: OnceLock<crate::geometry::Collision>,
    /// How often each was computed (at most once each): for the tests.
    edge_builds: AtomicUsize,
    collision_builds: AtomicUsize,
}

impl std::fmt::Debug for Derived {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Derived")
    }
}

/// The content hash, the sharp angle's and the tolerance's bits, and the mesh's size.
type DerivedKey = (String, u64, u64, usize, usize);

static DERIVED: Mutex<Vec<(DerivedKey, Weak<DerivedParts>)>> = Mutex::new(Vec::new());

impl Derived {
    fn shared(key: DerivedKey) -> Derived {
        let mut table = DERIVED.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        table.retain(|(_, w)| w.strong_count() > 0);
        if let Some(parts) = table.iter().find(|(k, _)| *k == key).and_then(|(_, w)| w.upgrade()) {
            return Derived(parts);
        }
        let parts = Arc::new(DerivedParts::default());
        table.push((key, Arc::downgrade(&parts)));
        Derived(parts)
    }
}

impl MeshShape {
    /// A checked mesh (m, part frame) as the plan carries it, sharing what is derived from it
    /// with every other shape of the same content, sharp angle and tolerance in the process.
    pub fn new(
        file: String,
        units: f64,
        sharp_deg: f64,
        collision_tolerance: f64,
        mesh: crate::geometry::Mesh,
    ) -> Self {
        let hash = mesh.content_hash();
        let (lo, hi) = mesh.bounds();
        let key = (
            hash.clone(),
            sharp_deg.to_bits(),
            collision_tolerance.to_bits(),
            mesh.vertices.len(),
            mesh.triangles.len(),
        );
        MeshShape {
            file,
            units,
            hash,
            sharp_deg,
            collision_tolerance,
            bounds: [lo, hi],
            mesh: Arc::new(mesh),
            derived: Derived::shared(key),
        }
    }

    /// The numbered feature edges (m, part frame): the same on every call, found once.
    pub fn edges(&self) -> &[crate::geometry::FeatureEdge] {
        self.derived.0.edges.get_or_init(|| {
            self.derived.0.edge_builds.fetch_add(1, Ordering::Relaxed);
            crate::geometry::feature_edges(&self.mesh, self.sharp_deg)
        })
    }

    /// The collision mesh (`geometry::collision_within`): flat faces merged, curved ones
    /// simplified to `collision_tolerance`; built once.
    pub fn collision(&self) -> &crate::geometry::Collision {
        self.derived.0.collision.get_or_init(|| {
            self.derived.0.collision_builds.fetch_add(1, Ordering::Relaxed);
            crate::geometry::collision_within(&self.mesh, self.sharp_deg, self.collision_tolerance)
        })
    }

    /// How many times the feature edges and the collision mesh of this shape's content have
    /// been computed (each at most once while a shape of it lives).
    pub fn builds(&self) -> (usize, usize) {
        (
            self.derived.0.edge_builds.load(Ordering::Relaxed),
            self.derived.0.collision_builds.load(Ordering::Relaxed),
        )
    }
}

impl ShapeSpec {
    /// Extent along the shape's own z axis (the tool's pressing direction).
    pub fn depth(&self) -> f64 {
        match self {
            ShapeSpec::Box { size } => size[2],
            ShapeSpec::Cylinder { length, .. } => *length,
            ShapeSpec::Sphere { radius } => 2.0 * radius,
            ShapeSpec::Mesh(m) => m.bounds[1][2] - m.bounds[0][2],
        }
    }

    /// Largest extent, m.
    pub fn largest(&self) -> f64 {
        match self {
            ShapeSpec::Box { size } => size.iter().copied().fold(0.0, f64::max),
            ShapeSpec::Cylinder { radius, length } => (2.0 * radius).max(*length),
            ShapeSpec::Sphere { radius } => 2.0 * radius,
            ShapeSpec::Mesh(m) => (0..3).map(|i| m.bounds[1][i] - m.bounds[0][i]).fold(0.0, f64::max),
        }
    }

    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        match self {
            ShapeSpec::Box { size } => size[0] * size[1] * size[2],
            ShapeSpec::Cylinder { radius, length } => std::f64::consts::PI * radius * radius * length,
            ShapeSpec::Sphere { radius } => 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
            // Its bounding box: a workpiece's volume is never used (tools are not meshes).
            ShapeSpec::Mesh(m) => (0..3).map(|i| m.bounds[1][i] - m.bounds[0][i]).product(),
        }
    }

    /// Half extents along the world axes of the shape turned by `rotation` (its axes in the
    /// world; a cylinder along its z): half the size of its world bounding box, m.
    pub fn world_half_extents(&self, rotation: &nalgebra::UnitQuaternion<f64>) -> nalgebra::Vector3<f64> {
        let r = rotation.to_rotation_matrix().into_inner();
        match *self {
            ShapeSpec::Box { size } => r.abs() * nalgebra::Vector3::from(size) * 0.5,
            ShapeSpec::Cylinder { radius, length } => r
                .column(2)
                .map(|a| a.abs() * 0.5 * length + radius * (1.0 - a * a).max(0.0).sqrt()),
            ShapeSpec::Sphere { radius } => nalgebra::Vector3::repeat(radius),
            // Its bounding box, centred where `shape_in_frame` puts a mesh.
            ShapeSpec::Mesh(ref m) => {
                let size = nalgebra::Vector3::from(m.bounds[1]) - nalgebra::Vector3::from(m.bounds[0]);
                r.abs() * size * 0.5
            }
        }
    }

    /// Inertia tensor of a solid of `mass` about its centre, axes of the shape (cylinder along z).
    pub fn inertia(&self, mass: f64) -> [f64; 3] {
        match self {
            ShapeSpec::Box { size: [a, b, c] } => [
                mass * (b * b + c * c) / 12.0,
                mass * (a * a + c * c) / 12.0,
                mass * (a * a + b * b) / 12.0,
            ],
            ShapeSpec::Cylinder { radius: r, length: l } => {
                let across = mass * (3.0 * r * r + l * l) / 12.0;
                [across, across, mass * r * r / 2.0]
            }
            ShapeSpec::Sphere { radius } => [0.4 * mass * radius * radius; 3],
            // As its bounding box (tools are not meshes; the grammar has no tool mesh).
            ShapeSpec::Mesh(m) => ShapeSpec::Box {
                size: [0, 1, 2].map(|i| m.bounds[1][i] - m.bounds[0][i]),
            }
            .inertia(mass),
        }
    }
}

impl ToolSpec {
    /// The tool's rotational inertia about the TCP, about the face's x or y axis (the
    /// larger), kg·m²: its shape's about the centre plus `m d²`, the centre half a depth
    /// behind the TCP.
    pub fn tilt_inertia(&self) -> f64 {
        let [ix, iy, _] = self.shape.inertia(self.mass);
        let d = 0.5 * self.shape.depth();
        ix.max(iy) + self.mass * d * d
    }

    /// How much the default rotational `D_f` grows for this tool (≥ 1):
    /// `J / J₀ · √(k₀ / k)` with `J₀` = [`MOMENT_DAMPING_INERTIA`] and `k₀` the default
    /// felt's stiffness (docs/method.md §11.13).
    pub fn moment_damping_scale(&self) -> f64 {
        let softness = (DEFAULT_COMPLIANCE.stiffness / self.compliance.stiffness.max(1e-9)).sqrt();
        let scale = self.tilt_inertia() / MOMENT_DAMPING_INERTIA * softness;
        if scale.is_finite() {
            scale.max(1.0)
        } else {
            1.0
        }
    }

    /// The tool as a payload of the flange: its mass, its centre and its inertia about the
    /// centre (a solid of its shape), both in the flange frame. The runtime's controller and
    /// the checker's torques carry the same tool.
    pub fn payload(&self) -> (f64, nalgebra::Vector3<f64>, nalgebra::Matrix3<f64>) {
        let pose = self.shape_pose();
        let principal = self.shape.inertia(self.mass);
        let r = pose.rotation.to_rotation_matrix().into_inner();
        (
            self.mass,
            pose.translation.vector,
            r * nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::from(principal)) * r.transpose(),
        )
    }

    /// Pose of the tool's shape centre in the flange frame: the shape's +z face is centred on
    /// the TCP, so the centre lies half a depth behind it.
    pub fn shape_pose(&self) -> nalgebra::Isometry3<f64> {
        from_pose(&self.tcp) * self.shape_in_tcp()
    }

    /// Pose of the tool's shape centre in the TCP frame (half a depth along −z). The
    /// simulator's collider and the log's drawing both come from here.
    pub fn shape_in_tcp(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::translation(0.0, 0.0, -0.5 * self.shape.depth())
    }
}

impl WorkpieceSpec {
    /// Pose of the part's shape centre in its surface frame: the surface is at the frame's
    /// origin and z points into the part, so the centre lies half a thickness along +z.
    /// The simulator's collider and the log's drawing both come from here.
    pub fn shape_in_frame(&self) -> nalgebra::Isometry3<f64> {
        match &self.shape {
            // A mesh keeps the file's origin and axes as the part's frame: its centre is its
            // bounding box's.
            ShapeSpec::Mesh(m) => {
                let c = (nalgebra::Vector3::from(m.bounds[0]) + nalgebra::Vector3::from(m.bounds[1])) * 0.5;
                nalgebra::Isometry3::translation(c.x, c.y, c.z)
            }
            _ => nalgebra::Isometry3::translation(0.0, 0.0, 0.5 * self.shape.depth()),
        }
    }

    /// Where the part's shape centre really is (world): the actual frame, deviation included.
    pub fn solid_pose(&self) -> nalgebra::Isometry3<f64> {
        from_pose(&self.actual) * self.shape_in_frame()
    }
}
