//! The shapes of the tool and the workpieces, and their geometry: extents, volume, the
//! inertia of a solid, where a shape's centre lies relative to the TCP or a part's surface
//! frame. One source for the simulator's colliders, the log's drawing and the checker.
//! Split from `step` (the plan's data); `step` re-exports the types.

use super::step::{from_pose, ToolSpec, WorkpieceSpec, DEFAULT_COMPLIANCE, MOMENT_DAMPING_INERTIA};
use serde::{Deserialize, Serialize};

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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshShape {
    /// The file as the script wrote it, relative to the script.
    pub file: String,
    /// Metres per unit of the file's numbers (`units mm`: 0.001).
    pub units: f64,
    /// Hash of the checked mesh (FNV-1a of its vertices and triangles, in metres).
    pub hash: String,
    /// Dihedral angle above which an edge is a feature edge, degrees.
    pub sharp_deg: f64,
    /// Smallest and largest corner, m, in the part's frame.
    pub bounds: [[f64; 3]; 2],
    /// Welded, cleaned, wound outward; m, in the part's frame.
    pub mesh: crate::geometry::Mesh,
}

impl MeshShape {
    /// The numbered feature edges (m, part frame): the same on every call.
    pub fn edges(&self) -> Vec<crate::geometry::FeatureEdge> {
        crate::geometry::feature_edges(&self.mesh, self.sharp_deg)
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
