//! The 3D topics: `/tf` (where every frame is) and `/scene` (what to draw in those frames),
//! built from the plan's robot model, tool and workpieces and one tick's record.
//!
//! Geometry is attached to the frames (`frame_locked`), so the arm moves with `/tf`; every
//! `/scene` message carries the whole scene but the mesh parts, so a viewer that joins late
//! sees everything; the mesh parts, as large as their files, are on `/parts`, once.
//! While a hybrid step runs, its path (as planned, on the nominal part) is drawn as a line
//! strip in the world (entity `path`), so one sees where the tool is meant to go.

use crate::plan::{from_pose, Plan, ShapeSpec};
use crate::robot::RobotModel;
use crate::runtime::TickRecord;
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, LinePrimitive, Point3,
    Pose, Quaternion, SceneEntity, SpherePrimitive, TextPrimitive, Timestamp, TriangleListPrimitive, Vector3,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3 as V3};

/// The root of the frame tree: the robot base.
pub const WORLD: &str = "world";
/// Arrow length per newton of force in `/scene`, m/N (10 N draws 10 cm).
pub const ARROW_M_PER_N: f64 = 0.01;
/// Forces below this are not drawn, N.
const ARROW_MIN_N: f64 = 0.05;
/// Radius of the contact markers, m.
const CONTACT_MARKER: f64 = 0.006;

const ARM: Color = rgba(0.55, 0.62, 0.72, 1.0);
const HUB: Color = rgba(0.35, 0.40, 0.48, 1.0);
const TOOL: Color = rgba(0.95, 0.55, 0.15, 1.0);
const PART: Color = rgba(0.92, 0.92, 0.88, 0.85);
const EDGE: Color = rgba(0.85, 0.15, 0.15, 1.0);
const CONCAVE: Color = rgba(0.15, 0.45, 0.85, 1.0);
const CONTACT: Color = rgba(0.90, 0.10, 0.10, 1.0);
const MEASURED: Color = rgba(0.10, 0.75, 0.25, 1.0);
const COMMANDED: Color = rgba(0.15, 0.35, 0.95, 1.0);
const PATH: Color = rgba(0.85, 0.20, 0.75, 1.0);
/// Most points of a path drawn in `/scene` (one message every 20 ms carries it): a longer
/// path is drawn through every k-th waypoint, its last one always.
pub const MAX_PATH_POINTS_DRAWN: usize = 2000;

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// A straight piece of the arm between two joint origins, drawn as a cylinder in `frame`.
struct Segment {
    frame: String,
    from: V3<f64>,
    to: V3<f64>,
    radius: f64,
}

/// Everything about the scene that the plan fixes, prepared once per run.
pub struct Scene {
    model: RobotModel,
    links: Vec<String>,
    segments: Vec<Segment>,
    /// Joint axes in their body frames, for the hubs drawn at each joint.
    hubs: Vec<(V3<f64>, f64)>,
    tool_shape: ShapeSpec,
    tool_pose: Isometry3<f64>,
    /// Corners of the tool's working face in the TCP frame, by quadrant bit (see
    /// [`crate::plant::ContactReading::corners`]).
    face_corners: [V3<f64>; 4],
    /// Work frames as declared (nominal) and workpieces where they really are (actual).
    fixed: Vec<(String, Isometry3<f64>)>,
    /// Each part's shape with its centre in the part's frame (as the simulator collides it).
    parts: Vec<(String, ShapeSpec, Isometry3<f64>)>,
    /// A mesh workpiece's drawing, by part id, prepared once: its triangles, its numbered
    /// feature edges as line strips (convex red, concave blue) and their numbers.
    meshes: Vec<(String, MeshDrawing)>,
    /// Per plan step, the path of a hybrid step as a line strip in the world.
    paths: Vec<Option<LinePrimitive>>,
    bodies: Vec<Isometry3<f64>>,
    /// The entities the plan fixes (the arm, the tool, the parts), each encoded once
    /// without its timestamp, the only field of theirs that changes: a `/scene` message is
    /// these with the tick's timestamp put in front, then the entities that move
    /// ([`Scene::encode_update`]).
    fixed_bytes: Vec<Vec<u8>>,
}

#[derive(Clone)]
struct MeshDrawing {
    triangles: TriangleListPrimitive,
    edges: Vec<LinePrimitive>,
    labels: Vec<TextPrimitive>,
}

impl MeshDrawing {
    /// In the part's frame (the file's origin and axes), as the simulator places it.
    fn new(m: &crate::plan::MeshShape) -> MeshDrawing {
        let point = |p: &[f64; 3]| Point3 {
            x: p[0],
            y: p[1],
            z: p[2],
        };
        let at = |p: &[f64; 3]| Some(pose(&Isometry3::translation(p[0], p[1], p[2])));
        let edges = m.edges();
        MeshDrawing {
            triangles: TriangleListPrimitive {
                pose: Some(pose(&Isometry3::identity())),
                points: m.mesh.vertices.iter().map(point).collect(),
                color: Some(PART),
                colors: Vec::new(),
                indices: m.mesh.triangles.iter().flatten().copied().collect(),
            },
            edges: edges
                .iter()
                .map(|e| LinePrimitive {
                    r#type: 0, // LINE_STRIP
                    pose: Some(pose(&Isometry3::identity())),
                    thickness: 3.0,
                    scale_invariant: true,
                    points: e.points.iter().map(point).collect(),
                    color: Some(if e.convex { EDGE } else { CONCAVE }),
                    colors: Vec::new(),
                    indices: Vec::new(),
                })
                .collect(),
            labels: edges
                .iter()
                .map(|e| TextPrimitive {
                    pose: at(&crate::geometry::edges::midpoint(&e.points)),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: Some(rgba(0.1, 0.1, 0.1, 1.0)),
                    text: format!("edge {}", e.number),
                })
                .collect(),
        }
    }
}

impl Scene {
    pub fn new(plan: &Plan) -> Scene {
        let model = plan.robot.model.clone();
        let n = model.dof();
        let links: Vec<String> = (1..=n).map(|i| format!("link{i}")).collect();
        // Thicker at the base, thinner at the wrist, like the bundled URDF's visuals.
        let radius = |i: usize| 0.06 - 0.025 * i as f64 / n.max(1) as f64;
        let mut segments = Vec::with_capacity(n + 1);
        let first = model
            .joints
            .first()
            .map_or(V3::zeros(), |j| j.origin.translation.vector);
        segments.push(Segment {
            frame: WORLD.into(),
            from: V3::zeros(),
            to: first,
            radius: radius(0) + 0.01,
        });
        for (i, link) in links.iter().enumerate() {
            let next = model
                .joints
                .get(i + 1)
                .map_or(model.tip_offset.translation.vector, |j| j.origin.translation.vector);
            segments.push(Segment {
                frame: link.clone(),
                from: V3::zeros(),
                to: next,
                radius: radius(i),
            });
        }
        let hubs = model
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.axis.into_inner(), radius(i) * 1.2))
            .collect();
        let fixed = plan
            .frames
            .iter()
            .map(|f| (frame_id(&f.name), from_pose(&f.pose)))
            .chain(
                plan.workpieces
                    .iter()
                    .map(|w| (workpiece_id(&w.name), from_pose(&w.actual))),
            )
            .collect();
        let parts = plan
            .workpieces
            .iter()
            .map(|w| (workpiece_id(&w.name), w.shape.clone(), w.shape_in_frame()))
            .collect();
        let meshes = plan
            .workpieces
            .iter()
            .filter_map(|w| match &w.shape {
                ShapeSpec::Mesh(m) => Some((workpiece_id(&w.name), MeshDrawing::new(m))),
                _ => None,
            })
            .collect();
        let (hx, hy) = face_half_extents(&plan.tool.shape);
        let mut scene = Scene {
            meshes,
            paths: plan.steps.iter().map(path_strip).collect(),
            bodies: vec![Isometry3::identity(); n],
            model,
            links,
            segments,
            hubs,
            tool_shape: plan.tool.shape.clone(),
            tool_pose: plan.tool.shape_pose(),
            face_corners: [
                V3::new(-hx, -hy, 0.0),
                V3::new(hx, -hy, 0.0),
                V3::new(-hx, hy, 0.0),
                V3::new(hx, hy, 0.0),
            ],
            fixed,
            parts,
            fixed_bytes: Vec::new(),
        };
        scene.fixed_bytes = scene
            .fixed_entities(timestamp(0.0))
            .into_iter()
            .map(|mut e| {
                e.timestamp = None;
                prost::Message::encode_to_vec(&e)
            })
            .collect();
        scene
    }

    /// Every frame in the world at this tick: the links at the record's joint angles, the
    /// flange, the TCP, the tool face as it really is (simulator only), the nominal work
    /// frames and the actual workpieces.
    pub fn transforms(&mut self, r: &TickRecord) -> FrameTransforms {
        let stamp = timestamp(r.time);
        let n = self.model.dof();
        self.model.body_poses(&r.q.as_slice()[..n], &mut self.bodies);
        let flange = self
            .bodies
            .last()
            .map_or(self.model.tip_offset, |b| b * self.model.tip_offset);
        let mut transforms = Vec::with_capacity(n + 4 + self.fixed.len());
        let mut push = |child: &str, pose: &Isometry3<f64>| {
            transforms.push(FrameTransform {
                timestamp: Some(stamp),
                parent_frame_id: WORLD.into(),
                child_frame_id: child.into(),
                translation: Some(vector(&pose.translation.vector)),
                rotation: Some(quaternion(&pose.rotation)),
            })
        };
        for (link, pose) in self.links.iter().zip(&self.bodies) {
            push(link, pose);
        }
        push("flange", &flange);
        push("tcp", &r.tcp);
        if let Some(face) = &r.tool_face {
            push("tool_face", face);
        }
        for (name, pose) in &self.fixed {
            push(name, pose);
        }
        FrameTransforms { transforms }
    }

    /// The whole scene at this tick: arm, tool, workpieces, the loaded corners of the tool
    /// face, and the measured (green) and commanded (blue) force at the TCP. The writer
    /// logs its encoding, [`Scene::encode_update`]; this is what that encoding is checked
    /// against.
    #[cfg(test)]
    pub fn update(&self, r: &TickRecord) -> foxglove::messages::SceneUpdate {
        let stamp = timestamp(r.time);
        let mut entities = self.fixed_entities(stamp);
        entities.extend(self.moving_entities(r, stamp));
        foxglove::messages::SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// [`Scene::update`]'s message, encoded into `buf` (emptied first) byte for byte as the
    /// SDK encodes it (a test), without building or encoding the fixed entities again: a
    /// whiteboard message's arm, tool and board are 1.9 of its 2.1 kB, and a mesh part's
    /// triangles would be copied at every message.
    pub fn encode_update(&self, r: &TickRecord, buf: &mut Vec<u8>) {
        use prost::encoding::{encode_varint, encoded_len_varint};
        use prost::Message;
        /// `SceneUpdate.entities` (field 2) and `SceneEntity.timestamp` (field 1), both
        /// length-delimited.
        const ENTITY: u8 = (2 << 3) | 2;
        const TIMESTAMP: u8 = (1 << 3) | 2;
        let stamp = timestamp(r.time);
        let stamp_len = stamp.encoded_len();
        buf.clear();
        for rest in &self.fixed_bytes {
            let len = 1 + encoded_len_varint(stamp_len as u64) + stamp_len + rest.len();
            buf.push(ENTITY);
            encode_varint(len as u64, buf);
            buf.push(TIMESTAMP);
            encode_varint(stamp_len as u64, buf);
            stamp.encode_raw(buf);
            buf.extend_from_slice(rest);
        }
        for e in self.moving_entities(r, stamp) {
            buf.push(ENTITY);
            // A `Vec` always has room: encoding cannot fail.
            let _ = e.encode_length_delimited(buf);
        }
    }

    /// The arm, the tool and the parts: what the plan fixes, stamped `stamp`.
    fn fixed_entities(&self, stamp: Timestamp) -> Vec<SceneEntity> {
        let mut entities = Vec::with_capacity(self.segments.len() + self.parts.len() + 1);
        for (i, s) in self.segments.iter().enumerate() {
            let mut e = entity(stamp, &format!("arm/{i}"), &s.frame);
            e.cylinders.push(segment_cylinder(s));
            if let Some((axis, r)) = i.checked_sub(1).and_then(|j| self.hubs.get(j)) {
                e.cylinders.push(hub(axis, *r));
            }
            entities.push(e);
        }
        let mut tool = entity(stamp, "tool", "flange");
        push_shape(&mut tool, &self.tool_shape, &self.tool_pose, TOOL);
        entities.push(tool);
        for (id, shape, centre) in &self.parts {
            if self.meshes.iter().any(|(mid, _)| mid == id) {
                continue;
            }
            let mut e = entity(stamp, id, id);
            push_shape(&mut e, shape, centre, PART);
            entities.push(e);
        }
        entities
    }

    /// `/parts`, logged once at the start of a log (and sent to each live client that
    /// subscribes): the mesh workpieces, their triangles, numbered edges and labels, in their
    /// own frames. A mesh's drawing is as large as the part (53 MB for a tester's 2-million-
    /// triangle dome), so on `/scene` at 50 messages a second it made 2.7 GB of log per
    /// simulated second; an entity with no lifetime stays drawn until replaced, and a viewer
    /// that seeks is given the last message of each topic, this one.
    pub fn parts_update(&self) -> foxglove::messages::SceneUpdate {
        let stamp = timestamp(0.0);
        let entities = self
            .meshes
            .iter()
            .map(|(id, m)| {
                let mut e = entity(stamp, id, id);
                e.triangles.push(m.triangles.clone());
                e.lines.extend(m.edges.iter().cloned());
                e.texts.extend(m.labels.iter().cloned());
                e
            })
            .collect();
        foxglove::messages::SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// What moves or changes with the tick: the step's path, the loaded corners, the forces.
    fn moving_entities(&self, r: &TickRecord, stamp: Timestamp) -> Vec<SceneEntity> {
        let mut entities = Vec::with_capacity(3);
        if let Some(Some(line)) = self.paths.get(r.step) {
            let mut e = entity(stamp, "path", WORLD);
            e.lines.push(line.clone());
            entities.push(e);
        }
        if r.tool_face.is_some() {
            let mut contact = entity(stamp, "contact", "tool_face");
            let loaded = r.contact.map_or(0, |c| if c.touching() { c.corners } else { 0 });
            for (bit, corner) in self.face_corners.iter().enumerate() {
                if loaded & (1 << bit) != 0 {
                    contact.spheres.push(SpherePrimitive {
                        pose: Some(pose(&Isometry3::translation(corner.x, corner.y, corner.z))),
                        size: Some(vec3(V3::repeat(2.0 * CONTACT_MARKER))),
                        color: Some(CONTACT),
                    });
                }
            }
            entities.push(contact);
        }
        let mut forces = entity(stamp, "forces", WORLD);
        let at = r.tcp.translation.vector;
        for (wrench, color) in [(&r.measured, MEASURED), (&r.force_command, COMMANDED)] {
            let f = r.task_frame * V3::new(wrench[0], wrench[1], wrench[2]);
            if let Some(a) = arrow(&at, &f, color) {
                forces.arrows.push(a);
            }
        }
        entities.push(forces);
        entities
    }
}

/// An empty entity `id` stamped `stamp`, locked to `frame`.
fn entity(stamp: Timestamp, id: &str, frame: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: frame.into(),
        id: id.into(),
        frame_locked: true,
        ..Default::default()
    }
}

/// A hybrid step's path as a line strip in the world: its waypoints in the step's frame
/// (on a face, already on the part) placed by the frame's nominal pose; `None` for other
/// steps and for a `hold`.
fn path_strip(step: &crate::plan::Step) -> Option<LinePrimitive> {
    let crate::plan::StepKind::Hybrid(h) = &step.kind else {
        return None;
    };
    let w = &h.path.waypoints;
    if w.len() < 2 {
        return None;
    }
    let frame = from_pose(&h.frame_pose);
    let every = w.len().div_ceil(MAX_PATH_POINTS_DRAWN).max(1);
    let point = |p: &[f64; 3]| {
        let q = frame * nalgebra::Point3::new(p[0], p[1], p[2]);
        Point3 { x: q.x, y: q.y, z: q.z }
    };
    let mut points: Vec<Point3> = w.iter().step_by(every).map(point).collect();
    if (w.len() - 1) % every != 0 {
        points.extend(w.last().map(point));
    }
    Some(LinePrimitive {
        r#type: 0, // LINE_STRIP
        pose: Some(pose(&Isometry3::identity())),
        thickness: 2.0,
        scale_invariant: true,
        points,
        color: Some(PATH),
        colors: Vec::new(),
        indices: Vec::new(),
    })
}

/// Frame id of a work frame, as the script names it.
pub fn frame_id(name: &str) -> String {
    format!("frame/{name}")
}

/// Frame id of a workpiece's real surface frame.
pub fn workpiece_id(name: &str) -> String {
    format!("workpiece/{name}")
}

/// Half extents of the tool's working face (its +z face) along the tool's x and y.
fn face_half_extents(shape: &ShapeSpec) -> (f64, f64) {
    match shape {
        ShapeSpec::Box { size } => (0.5 * size[0], 0.5 * size[1]),
        // The quadrant markers sit on the rim, at 45°.
        ShapeSpec::Cylinder { radius, .. } => (radius / 2f64.sqrt(), radius / 2f64.sqrt()),
        ShapeSpec::Sphere { radius } => (0.2 * radius, 0.2 * radius),
        ShapeSpec::Mesh(m) => (
            0.5 * (m.bounds[1][0] - m.bounds[0][0]),
            0.5 * (m.bounds[1][1] - m.bounds[0][1]),
        ),
    }
}

fn push_shape(e: &mut SceneEntity, shape: &ShapeSpec, at: &Isometry3<f64>, color: Color) {
    let p = Some(pose(at));
    match shape {
        ShapeSpec::Box { size } => e.cubes.push(CubePrimitive {
            pose: p,
            size: Some(vec3(V3::from(*size))),
            color: Some(color),
        }),
        ShapeSpec::Cylinder { radius, length } => e.cylinders.push(CylinderPrimitive {
            pose: p,
            size: Some(vec3(V3::new(2.0 * radius, 2.0 * radius, *length))),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(color),
        }),
        ShapeSpec::Sphere { radius } => e.spheres.push(SpherePrimitive {
            pose: p,
            size: Some(vec3(V3::repeat(2.0 * radius))),
            color: Some(color),
        }),
        // Drawn from its prepared triangles (`MeshDrawing`), never through here.
        ShapeSpec::Mesh(_) => {}
    }
}

/// A cylinder from `from` to `to` (a cylinder primitive's axis is its z).
fn segment_cylinder(s: &Segment) -> CylinderPrimitive {
    let d = s.to - s.from;
    let length = d.norm().max(1e-3);
    let rotation = UnitQuaternion::rotation_between(&V3::z(), &d)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&V3::x_axis(), std::f64::consts::PI));
    let centre = Isometry3::from_parts(Translation3::from(s.from + 0.5 * d), rotation);
    CylinderPrimitive {
        pose: Some(pose(&centre)),
        size: Some(vec3(V3::new(2.0 * s.radius, 2.0 * s.radius, length))),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(ARM),
    }
}

/// A short, wider cylinder along a joint's axis at its origin: where the joint turns.
fn hub(axis: &V3<f64>, radius: f64) -> CylinderPrimitive {
    let rotation = UnitQuaternion::rotation_between(&V3::z(), axis).unwrap_or_else(UnitQuaternion::identity);
    CylinderPrimitive {
        pose: Some(pose(&Isometry3::from_parts(Translation3::identity(), rotation))),
        size: Some(vec3(V3::new(2.0 * radius, 2.0 * radius, 2.0 * radius))),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(HUB),
    }
}

/// An arrow with its tail at `at` along the force `f` (world), or none for a negligible force.
fn arrow(at: &V3<f64>, f: &V3<f64>, color: Color) -> Option<ArrowPrimitive> {
    let magnitude = f.norm();
    if !(magnitude.is_finite() && magnitude > ARROW_MIN_N) {
        return None;
    }
    // An arrow primitive points along its pose's +x.
    let rotation = UnitQuaternion::rotation_between(&V3::x(), f)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&V3::z_axis(), std::f64::consts::PI));
    let length = magnitude * ARROW_M_PER_N;
    Some(ArrowPrimitive {
        pose: Some(pose(&Isometry3::from_parts(Translation3::from(*at), rotation))),
        shaft_length: 0.8 * length,
        shaft_diameter: 0.004,
        head_length: 0.2 * length,
        head_diameter: 0.010,
        color: Some(color),
    })
}

/// Simulated time as a Foxglove timestamp (seconds since the run's start, read as since 1970).
pub fn timestamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    Timestamp::new(
        u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
        (ns % 1_000_000_000) as u32,
    )
}

/// Simulated time in nanoseconds since the run's start: the log time of every message.
pub fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

pub fn pose(p: &Isometry3<f64>) -> Pose {
    Pose {
        position: Some(vector(&p.translation.vector)),
        orientation: Some(quaternion(&p.rotation)),
    }
}

fn vector(v: &V3<f64>) -> Vector3 {
    Vector3 { x: v.x, y: v.y, z: v.z }
}

fn vec3(v: V3<f64>) -> Vector3 {
    vector(&v)
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::messages::SceneUpdate;

    fn encoded(m: &SceneUpdate) -> Vec<u8> {
        let mut v = Vec::new();
        assert!(foxglove::Encode::encode(m, &mut v).is_ok());
        v
    }

    /// The fixed entities encoded once give the SDK's bytes for the whole message: at
    /// every step of the bundled whiteboard (paths and none), at times whose timestamps
    /// are zero, short and long, with and without the tool face, the contact and forces.
    #[test]
    fn the_update_encoded_from_its_fixed_entities_is_the_sdks_encoding() {
        let src = crate::diag::SourceFile::new(crate::bundled::WIPE_WHITEBOARD_NAME, crate::bundled::WIPE_WHITEBOARD);
        let plan = crate::plan::compile(&src, &crate::bundled::loader())
            .0
            .expect("the bundled program compiles");
        let scene = Scene::new(&plan);
        assert!(!scene.fixed_bytes.is_empty());
        let mut buf = Vec::new();
        let mut r = TickRecord::zeroed(plan.robot.model.dof());
        for step in 0..plan.steps.len() + 2 {
            for (k, time) in [0.0, 1e-3, 0.02, 1.0, 4.321, 1234.5678].into_iter().enumerate() {
                r.step = step;
                r.time = time;
                r.tool_face = (k % 2 == 0).then(Isometry3::identity);
                r.contact = (k % 3 != 0).then(|| crate::plant::ContactReading {
                    points: k,
                    corners: (k as u8) & 0xf,
                    ..Default::default()
                });
                r.measured[2] = k as f64 * 3.0;
                r.force_command[2] = -(k as f64);
                scene.encode_update(&r, &mut buf);
                assert_eq!(buf, encoded(&scene.update(&r)), "step {step}, t = {time}");
            }
        }
    }
}
