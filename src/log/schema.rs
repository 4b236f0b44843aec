//! Tactus's own message type for the 1 kHz topic `/tick`: one [`Tick`] a control tick
//! carries the joints, the three poses, the wrenches, the controller's internals and, in a
//! hybrid step, its sample (docs/log.md, "One message a tick").
//!
//! The types derive [`foxglove::Encode`] for their schema: the SDK generates a protobuf
//! schema from the struct (schema name `<lowercase type>.<Type>`, here `tick.Tick`) without
//! a `.proto` file, and Foxglove plots it by field path (`/tick.measured.force.z`). The
//! bytes are written by [`encode_tick`] straight from the run's [`TickRecord`]: the message
//! the derive writes for the [`Tick`] built from it, as every proto3 reader decodes it, in
//! proto3's shorter form (zeros left out, repeated fields packed; tests below). The derive
//! would first fill the struct (four vectors), write every nested message into a fresh
//! `Vec` to learn its length, and write every zero. The derived schema does not support evolution: reordering,
//! inserting or removing a field silently breaks reading older logs (docs/log.md).

use crate::robot::dynamics::MAX_DOF;
use crate::runtime::{StepSample, TickRecord};
use nalgebra::{Isometry3, Vector6};

/// A 3-vector (x, y, z).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vec3 {
    fn of(v: &[f64]) -> Vec3 {
        Vec3 {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// Force (N) and moment (N·m, about the TCP), in the task frame of the tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force: Vec3,
    pub moment: Vec3,
}

impl Wrench {
    pub fn of(w: &Vector6<f64>) -> Wrench {
        Wrench {
            force: Vec3::of(&w.as_slice()[..3]),
            moment: Vec3::of(&w.as_slice()[3..]),
        }
    }
}

/// A spatial acceleration (or velocity): translational and rotational halves, task frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist {
    pub linear: Vec3,
    pub angular: Vec3,
}

impl Twist {
    fn of(v: &Vector6<f64>) -> Twist {
        Twist {
            linear: Vec3::of(&v.as_slice()[..3]),
            angular: Vec3::of(&v.as_slice()[3..]),
        }
    }
}

/// The derived encoders of the nested messages [`Vec3`], [`Wrench`] and [`Twist`], named as
/// they are so the schemas keep their names (`vec3.Vec3`, `wrench.Wrench`, …). The derive
/// writes a nested message into a fresh, growing `Vec` to learn its length (18 allocations
/// a tick for the old `/controller` message) and recounts the lengths of nested fields at every level. The
/// types above keep the twins' schemas but write their bytes themselves: the derive writes
/// every field, zero or not, each `f64` as a tag byte and 8 little-endian bytes, so these
/// messages have a fixed size ([`VEC3_LEN`], [`PAIR_LEN`]) and their bytes are the twins'
/// (tests below; docs/performance.md, logging).
mod derived {
    #[derive(foxglove::Encode)]
    pub struct Vec3 {
        pub x: f64,
        pub y: f64,
        pub z: f64,
    }

    #[derive(foxglove::Encode)]
    pub struct Wrench {
        pub force: super::Vec3,
        pub moment: super::Vec3,
    }

    #[derive(foxglove::Encode)]
    pub struct Twist {
        pub linear: super::Vec3,
        pub angular: super::Vec3,
    }
}

/// Protobuf wire types (protobuf.dev, "Message structure").
const FIXED64: u8 = 1;
const LENGTH_DELIMITED: u8 = 2;
/// A [`Vec3`]'s fields: three tagged doubles.
const VEC3_LEN: usize = 3 * (1 + 8);
/// A [`Wrench`]'s or [`Twist`]'s fields: two tagged, length-prefixed [`Vec3`]s (the length,
/// 27, is one varint byte).
const PAIR_LEN: usize = 2 * (1 + 1 + VEC3_LEN);

/// A [`Vec3`]'s fields 1-3, as the derive writes them.
fn put_vec3(v: &Vec3, buf: &mut impl foxglove::bytes::BufMut) {
    for (field, x) in [(1u8, v.x), (2, v.y), (3, v.z)] {
        buf.put_u8((field << 3) | FIXED64);
        buf.put_f64_le(x);
    }
}

/// The fields of a message of two [`Vec3`]s (a [`Wrench`] or a [`Twist`]).
fn put_pair(a: &Vec3, b: &Vec3, buf: &mut impl foxglove::bytes::BufMut) {
    for (field, v) in [(1u8, a), (2, b)] {
        buf.put_u8((field << 3) | LENGTH_DELIMITED);
        buf.put_u8(VEC3_LEN as u8);
        put_vec3(v, buf);
    }
}

/// `ProtobufField` for a nested message type `$t` through its derived twin `$d`: the schema
/// methods are the twin's; `write` puts the length prefix (`$len` < 128: one byte), then the
/// fields through `$put`.
macro_rules! nested_message {
    ($t:ty, $d:ty, $len:expr, $put:expr) => {
        impl foxglove::protobuf::ProtobufField for $t {
            fn field_type() -> foxglove::prost_types::field_descriptor_proto::Type {
                <$d as foxglove::protobuf::ProtobufField>::field_type()
            }
            fn wire_type() -> u32 {
                <$d as foxglove::protobuf::ProtobufField>::wire_type()
            }
            fn write(&self, buf: &mut impl foxglove::bytes::BufMut) {
                const _: () = assert!($len < 128, "a one-byte length prefix");
                buf.put_u8($len as u8);
                $put(self, buf);
            }
            fn type_name() -> Option<String> {
                <$d as foxglove::protobuf::ProtobufField>::type_name()
            }
            fn enum_descriptor() -> Option<foxglove::prost_types::EnumDescriptorProto> {
                <$d as foxglove::protobuf::ProtobufField>::enum_descriptor()
            }
            fn message_descriptor() -> Option<foxglove::prost_types::DescriptorProto> {
                <$d as foxglove::protobuf::ProtobufField>::message_descriptor()
            }
            fn file_descriptor() -> Option<foxglove::prost_types::FileDescriptorProto> {
                <$d as foxglove::protobuf::ProtobufField>::file_descriptor()
            }
            fn file_descriptors() -> Vec<foxglove::prost_types::FileDescriptorProto> {
                <$d as foxglove::protobuf::ProtobufField>::file_descriptors()
            }
            fn repeating() -> bool {
                <$d as foxglove::protobuf::ProtobufField>::repeating()
            }
            /// The length prefix and the fields (the derive counts only the fields).
            fn encoded_len(&self) -> usize {
                1 + $len
            }
        }
    };
}

nested_message!(Vec3, derived::Vec3, VEC3_LEN, put_vec3);
nested_message!(Wrench, derived::Wrench, PAIR_LEN, |w: &Wrench, buf: &mut _| put_pair(
    &w.force, &w.moment, buf
));
nested_message!(Twist, derived::Twist, PAIR_LEN, |t: &Twist, buf: &mut _| put_pair(
    &t.linear, &t.angular, buf
));

/// Joint state and command, one entry per joint of the chain, base first.
#[derive(foxglove::Encode, Clone, Debug, Default, PartialEq)]
pub struct Joints {
    /// rad (m for prismatic joints).
    pub position: Vec<f64>,
    /// rad/s.
    pub velocity: Vec<f64>,
    /// Commanded torque after saturation, N·m.
    pub torque: Vec<f64>,
    /// The commanded torque hit the joint's effort limit.
    pub saturated: Vec<bool>,
}

impl Joints {
    pub fn new(r: &TickRecord) -> Joints {
        let mut joints = Joints::default();
        joints.set(r);
        joints
    }

    /// The joints of `r`, in place: the writer refills one `Joints` a tick instead of
    /// allocating four vectors.
    pub fn set(&mut self, r: &TickRecord) {
        let n = r.dof;
        refill(&mut self.position, &r.q.as_slice()[..n]);
        refill(&mut self.velocity, &r.qd.as_slice()[..n]);
        refill(&mut self.torque, &r.tau.as_slice()[..n]);
        refill(&mut self.saturated, &r.saturated[..n]);
    }
}

/// `to` := `from`, keeping `to`'s capacity.
fn refill<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

/// What a hybrid step measured at one tick (`/tick.sample`), after the plant moved: the
/// very values its supervision and its metrics saw, so that `tactus plot LOG` reproduces
/// the run summary's figures from the log alone.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct HybridSample {
    /// Index of the step, as in the tick's `step`.
    pub step: u32,
    /// The wrench the tool applies after the tick, task frame.
    pub applied: Wrench,
    /// Tilt of the tool face against the (real) surface, rad.
    pub tilt: f64,
    pub touching: bool,
    /// Distance of the TCP from the path on the position-controlled axes, m.
    pub deviation: f64,
    /// The step's metrics counted this tick (its moving phase).
    pub counted: bool,
    /// The step's cruise speed in effect, m/s.
    pub speed: f64,
}

impl HybridSample {
    pub fn new(s: &StepSample) -> HybridSample {
        HybridSample {
            step: u32::try_from(s.step).unwrap_or(u32::MAX),
            applied: Wrench::of(&s.applied),
            tilt: s.tilt,
            touching: s.touching,
            deviation: s.deviation,
            counted: s.counted,
            speed: s.speed,
        }
    }
}

/// A unit quaternion (x, y, z, w), as `foxglove.Quaternion` orders it.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// A pose in the world (the robot base): position, m, and orientation.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub position: Vec3,
    pub orientation: Quaternion,
}

impl Pose {
    pub fn of(p: &Isometry3<f64>) -> Pose {
        let (t, q) = (&p.translation.vector, &p.rotation);
        Pose {
            position: Vec3 { x: t.x, y: t.y, z: t.z },
            orientation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        }
    }
}

/// Everything a control tick logs (`/tick`, 1 kHz), in one message: one SDK call and one
/// MCAP record a tick instead of eight (docs/performance.md, logging on one core). Fields
/// are numbered in this order; append new ones at the end only (docs/log.md).
#[derive(foxglove::Encode, Clone, Debug, Default, PartialEq)]
pub struct Tick {
    /// Index of the executing step (repeats unrolled), from 0.
    pub step: u32,
    /// `case1` … `case4`, `conventional`, or `joint` during joint-space moves.
    pub policy: String,
    pub joints: Joints,
    /// The TCP at the tick (forward kinematics of the measured joints), world.
    pub tcp: Pose,
    /// The path's reference pose `X_ref` (the TCP in a joint-space move), world.
    pub reference: Pose,
    /// The virtual target of eqs. 4–5 (the TCP in a joint-space move), world.
    pub virtual_target: Pose,
    /// The wrench the tool applies, from the sensor, read after the tick, task frame.
    pub measured: Wrench,
    /// The force/moment target of the tick (ramped), task frame.
    pub wrench_ref: Wrench,
    /// The force loop's command `S F_fm`.
    pub force_command: Wrench,
    /// The control wrench `F` of eq. (9)/(10).
    pub control_wrench: Wrench,
    /// The force loop's integral `Σ(F_ref − F)`.
    pub force_integral: Wrench,
    /// The motion loop's impedance acceleration `Ẍ_po` (eq. 10, line 5).
    pub xdd_po: Twist,
    /// Diagonal of `S = diag(S_f, S_m)` (eq. 7): 1 on force/moment-controlled axes.
    pub s: [f64; 6],
    /// Condition number of the Jacobian (docs/log.md says how it is computed).
    pub condition: f64,
    /// Residual of the eq. (6) IK step.
    pub ik_residual: f64,
    /// Contact points carrying load and the loaded face quadrants (bits 0–3), from the
    /// simulator's ground truth; 0 on a real arm.
    pub contact_points: u32,
    pub contact_corners: u32,
    /// What the hybrid step measured after the tick; absent outside `wipe`, `follow edge`
    /// and `hold`.
    pub sample: Option<HybridSample>,
}

impl Tick {
    /// The message of tick `r` and its step's `sample` (what [`encode_tick`] writes).
    pub fn new(r: &TickRecord, sample: Option<&StepSample>) -> Tick {
        let contact = r.contact.unwrap_or_default();
        Tick {
            step: u32::try_from(r.step).unwrap_or(u32::MAX),
            policy: policy(r).to_string(),
            joints: Joints::new(r),
            tcp: Pose::of(&r.tcp),
            reference: Pose::of(&r.reference),
            virtual_target: Pose::of(&r.virtual_target),
            measured: Wrench::of(&r.measured),
            wrench_ref: Wrench::of(&r.wrench_ref),
            force_command: Wrench::of(&r.force_command),
            control_wrench: Wrench::of(&r.control_wrench),
            force_integral: Wrench::of(&r.force_integral),
            xdd_po: Twist::of(&r.xdd_po),
            s: r.switching.s_diagonal(),
            condition: r.condition,
            ik_residual: r.ik_residual,
            contact_points: u32::try_from(contact.points).unwrap_or(u32::MAX),
            contact_corners: u32::from(contact.corners),
            sample: sample.map(HybridSample::new),
        }
    }
}

fn policy(r: &TickRecord) -> &'static str {
    r.policy.map_or("joint", |p| p.name())
}

const VARINT: u8 = 0;

/// Protobuf writing into a byte slice at a cursor, in proto3's own form, which every proto3
/// reader reads as the derive's (the schema is proto3; Foxglove decodes with
/// protobufjs' `defaults: true`, Python's and prost's readers alike): a singular number or
/// bool at its default is left out (a reader sees 0, `false`) — bit for bit only +0.0, so
/// -0.0 is still written; repeated numbers and bools are packed (one tag and length for
/// the lot); a nested message is its tag, its length and its fields, and is written even
/// when empty (a reader sees it present). The slice is sized for the largest message
/// first, so no write checks for room to grow.
struct Out<'a> {
    b: &'a mut [u8],
    i: usize,
}

impl Out<'_> {
    fn byte(&mut self, x: u8) {
        self.b[self.i] = x;
        self.i += 1;
    }
    fn put(&mut self, s: &[u8]) {
        self.b[self.i..self.i + s.len()].copy_from_slice(s);
        self.i += s.len();
    }
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.byte((v as u8) | 0x80);
            v >>= 7;
        }
        self.byte(v as u8);
    }
    fn tag(&mut self, field: u32, wire: u8) {
        self.varint(u64::from((field << 3) | u32::from(wire)));
    }
    fn double(&mut self, field: u32, x: f64) {
        if x.to_bits() != 0 {
            self.tag(field, FIXED64);
            self.put(&x.to_le_bytes());
        }
    }
    fn uint32(&mut self, field: u32, v: u32) {
        if v != 0 {
            self.tag(field, VARINT);
            self.varint(u64::from(v));
        }
    }
    fn boolean(&mut self, field: u32, b: bool) {
        if b {
            self.tag(field, VARINT);
            self.byte(1);
        }
    }
    /// The head of a length-delimited field of `len` bytes (a string, a packed array).
    fn head(&mut self, field: u32, len: usize) {
        self.tag(field, LENGTH_DELIMITED);
        self.varint(len as u64);
    }
    fn packed_doubles(&mut self, field: u32, xs: &[f64]) {
        if !xs.is_empty() {
            self.head(field, 8 * xs.len());
            for x in xs {
                self.put(&x.to_le_bytes());
            }
        }
    }
    fn packed_bools(&mut self, field: u32, bs: &[bool]) {
        if !bs.is_empty() {
            self.head(field, bs.len());
            for b in bs {
                self.byte(u8::from(*b));
            }
        }
    }
    /// A nested message: its fields are written by `body`, then its length is put in front
    /// (one byte kept for it; moved over in the rare case it needs more).
    fn nested(&mut self, field: u32, body: impl FnOnce(&mut Self)) {
        self.tag(field, LENGTH_DELIMITED);
        let at = self.i;
        self.i += 1;
        body(self);
        let len = self.i - at - 1;
        let extra = varint_len(len as u64) - 1;
        if extra > 0 {
            self.b.copy_within(at + 1..self.i, at + 1 + extra);
        }
        let end = self.i + extra;
        self.i = at;
        self.varint(len as u64);
        self.i = end;
    }
    fn vec3(&mut self, field: u32, v: &[f64]) {
        self.nested(field, |o| {
            for (i, x) in v[..3].iter().enumerate() {
                o.double(i as u32 + 1, *x);
            }
        });
    }
    fn pair(&mut self, field: u32, w: &Vector6<f64>) {
        self.nested(field, |o| {
            o.vec3(1, &w.as_slice()[..3]);
            o.vec3(2, &w.as_slice()[3..]);
        });
    }
    fn pose(&mut self, field: u32, p: &Isometry3<f64>) {
        self.nested(field, |o| {
            o.vec3(1, p.translation.vector.as_slice());
            let q = &p.rotation;
            o.nested(2, |o| {
                for (i, x) in [q.i, q.j, q.k, q.w].into_iter().enumerate() {
                    o.double(i as u32 + 1, x);
                }
            });
        });
    }
}

/// A [`Quaternion`]'s fields and a [`Pose`]'s, all written.
const QUATERNION_LEN: usize = 4 * (1 + 8);
const POSE_LEN: usize = 2 + VEC3_LEN + 2 + QUATERNION_LEN;

/// More than the largest `/tick` message but its policy name: step, policy's head, joints
/// (7, unpacked), three poses, six wrenches, `s`, two doubles, two counts, the sample, each
/// with its tag and length at their longest.
const TICK_MAX_LEN: usize =
    6 + 3 + (3 + 7 * 29) + 3 * (2 + POSE_LEN) + 6 * (2 + PAIR_LEN) + 6 * 9 + 2 * 9 + 2 * 7 + 100;

/// Bytes of a varint.
fn varint_len(v: u64) -> usize {
    (64 - (v | 1).leading_zeros() as usize).div_ceil(7)
}

/// Write the `/tick` message of `r` (and its step's `sample`) into `buf`, emptied first:
/// the message the derive writes for [`Tick::new`]`(r, sample)`, field for field as every
/// proto3 reader decodes it (tests below), in proto3's shorter form ([`Out`]): zeros left
/// out, repeated fields packed. About a quarter of a tick's fields are zero (the joint
/// moves' wrenches, the uncontrolled axes), so the whiteboard's `/tick` messages are 24 %
/// smaller than the derive's (docs/performance.md, logging on one core, fourth pass).
pub fn encode_tick(buf: &mut Vec<u8>, r: &TickRecord, sample: Option<&StepSample>) {
    let n = r.dof.min(MAX_DOF);
    let policy = policy(r);
    buf.clear();
    buf.resize(TICK_MAX_LEN + policy.len(), 0);
    let mut o = Out { b: buf, i: 0 };
    o.uint32(1, u32::try_from(r.step).unwrap_or(u32::MAX));
    o.head(2, policy.len());
    o.put(policy.as_bytes());
    o.nested(3, |o| {
        for (field, v) in [(1, &r.q), (2, &r.qd), (3, &r.tau)] {
            o.packed_doubles(field, &v.as_slice()[..n]);
        }
        o.packed_bools(4, &r.saturated[..n]);
    });
    o.pose(4, &r.tcp);
    o.pose(5, &r.reference);
    o.pose(6, &r.virtual_target);
    o.pair(7, &r.measured);
    o.pair(8, &r.wrench_ref);
    o.pair(9, &r.force_command);
    o.pair(10, &r.control_wrench);
    o.pair(11, &r.force_integral);
    o.pair(12, &r.xdd_po);
    o.packed_doubles(13, &r.switching.s_diagonal());
    o.double(14, r.condition);
    o.double(15, r.ik_residual);
    let contact = r.contact.unwrap_or_default();
    o.uint32(16, u32::try_from(contact.points).unwrap_or(u32::MAX));
    o.uint32(17, u32::from(contact.corners));
    if let Some(s) = sample {
        o.nested(18, |o| {
            o.uint32(1, u32::try_from(s.step).unwrap_or(u32::MAX));
            o.pair(2, &s.applied);
            o.double(3, s.tilt);
            o.boolean(4, s.touching);
            o.double(5, s.deviation);
            o.boolean(6, s.counted);
            o.double(7, s.speed);
        });
    }
    let len = o.i;
    buf.truncate(len);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::{Recorder, RunEvent, RunOptions, Session};
    use foxglove::Encode;
    use rand::{RngExt, SeedableRng};

    /// Every tick of the bundled whiteboard run, each with the sample that followed it.
    #[derive(Default)]
    struct Ticks(Vec<(TickRecord, Option<StepSample>)>);

    impl Recorder for Ticks {
        fn tick(&mut self, r: &TickRecord) {
            self.0.push((*r, None));
        }
        fn event(&mut self, _: &RunEvent) {}
        fn sample(&mut self, s: &StepSample) {
            if let Some(last) = self.0.last_mut() {
                last.1 = Some(*s);
            }
        }
    }

    fn whiteboard() -> Vec<(TickRecord, Option<StepSample>)> {
        let src = crate::diag::SourceFile::new(crate::bundled::WIPE_WHITEBOARD_NAME, crate::bundled::WIPE_WHITEBOARD);
        let plan = crate::plan::compile(&src, &crate::bundled::loader())
            .0
            .expect("the bundled program compiles");
        let mut ticks = Ticks::default();
        let mut session = Session::simulated(&plan, RunOptions::default()).expect("scene");
        session.record_to(&mut ticks);
        session.run();
        ticks.0
    }

    fn derived(m: &impl Encode) -> Vec<u8> {
        let mut v = Vec::new();
        assert!(m.encode(&mut v).is_ok());
        v
    }

    /// Values with zeros, negatives, huge and tiny magnitudes, NaN (proto3 may skip defaults).
    fn value(rng: &mut rand::rngs::ChaCha8Rng) -> f64 {
        match rng.random_range(0..6) {
            0 => 0.0,
            1 => -0.0,
            2 => f64::NAN,
            3 => rng.random_range(-1e300..1e300),
            _ => rng.random_range(-10.0..10.0),
        }
    }

    /// A `tick.Tick` as a proto3 reader sees it: (field path, value) in order, packed and
    /// unpacked repeated elements alike, a singular number or bool at zero the same as
    /// absent, nested messages present (`path{}`) or not. Strings by their bytes.
    fn proto3(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
        let mut nested: Vec<String> = [".3", ".18", ".18.2", ".18.2.1", ".18.2.2"].map(String::from).to_vec();
        for f in 4..=12 {
            nested.extend([format!(".{f}"), format!(".{f}.1"), format!(".{f}.2")]);
        }
        let doubles = [".3.1", ".3.2", ".3.3", ".13"];
        let mut out = Vec::new();
        flatten(bytes, "", &nested, &doubles, &mut out);
        out
    }

    fn varint(b: &[u8], i: &mut usize) -> u64 {
        let (mut v, mut shift) = (0u64, 0);
        loop {
            let x = b[*i];
            *i += 1;
            v |= u64::from(x & 0x7f) << shift;
            if x < 0x80 {
                return v;
            }
            shift += 7;
        }
    }

    fn flatten(b: &[u8], path: &str, nested: &[String], doubles: &[&str], out: &mut Vec<(String, Vec<u8>)>) {
        let mut i = 0;
        while i < b.len() {
            let tag = varint(b, &mut i);
            let p = format!("{path}.{}", tag >> 3);
            let repeated = doubles.contains(&p.as_str()) || p == ".3.4";
            let mut scalar = |v: u64| {
                if v != 0 || repeated {
                    out.push((p.clone(), v.to_le_bytes().to_vec()));
                }
            };
            match tag & 7 {
                0 => scalar(varint(b, &mut i)),
                1 => {
                    let v = u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
                    i += 8;
                    scalar(v);
                }
                2 => {
                    let len = varint(b, &mut i) as usize;
                    let body = &b[i..i + len];
                    i += len;
                    if nested.contains(&p) {
                        out.push((format!("{p}{{}}"), Vec::new()));
                        flatten(body, &p, nested, doubles, out);
                    } else if doubles.contains(&p.as_str()) {
                        body.chunks(8).for_each(|c| out.push((p.clone(), c.to_vec())));
                    } else if p == ".3.4" {
                        body.iter()
                            .for_each(|x| out.push((p.clone(), u64::from(*x).to_le_bytes().to_vec())));
                    } else {
                        out.push((p, body.to_vec()));
                    }
                }
                w => panic!("wire type {w} at {p}"),
            }
        }
    }

    /// The direct encoder writes, for every tick of a real run (joint moves and hybrid
    /// steps, with and without their sample) and for those ticks with random values, the
    /// message the derive writes for the [`Tick`] built from them, field for field as a
    /// proto3 reader decodes it, and shorter; a nested type's own encoder (`Vec3`,
    /// `Wrench`, `Twist`) writes its derived twin's bytes.
    #[test]
    fn the_direct_encoder_writes_the_derived_message() {
        let (mut ours, mut theirs) = (0, 0);
        let ticks = whiteboard();
        assert!(ticks.iter().any(|t| t.1.is_some()) && ticks.iter().any(|t| t.1.is_none()));
        let mut buf = Vec::new();
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for (k, (r, s)) in ticks.iter().enumerate() {
            encode_tick(&mut buf, r, s.as_ref());
            (ours, theirs) = (ours + buf.len(), theirs + derived(&Tick::new(r, s.as_ref())).len());
            assert_eq!(proto3(&buf), proto3(&derived(&Tick::new(r, s.as_ref()))), "tick {k}");
            if k % 17 != 0 {
                continue;
            }
            let (mut r, mut s) = (
                *r,
                s.unwrap_or(StepSample {
                    time: r.time,
                    step: r.step,
                    applied: Vector6::zeros(),
                    tilt: 0.0,
                    touching: false,
                    deviation: 0.0,
                    counted: false,
                    speed: 0.0,
                }),
            );
            for v in [&mut r.measured, &mut r.wrench_ref, &mut r.xdd_po, &mut s.applied] {
                v.iter_mut().for_each(|x| *x = value(&mut rng));
            }
            r.q.iter_mut()
                .chain(r.tau.iter_mut())
                .for_each(|x| *x = value(&mut rng));
            (r.condition, s.tilt, s.speed) = (value(&mut rng), value(&mut rng), value(&mut rng));
            r.step = rng.random_range(0..1usize << 40);
            s.step = rng.random_range(0..1usize << 30);
            r.dof = rng.random_range(1..=r.q.len());
            encode_tick(&mut buf, &r, Some(&s));
            assert_eq!(
                proto3(&buf),
                proto3(&derived(&Tick::new(&r, Some(&s)))),
                "random tick {k}"
            );
        }
        assert!(5 * ours < 4 * theirs, "{ours} bytes against the derive's {theirs}");
    }

    /// The nested messages as the derive writes them: what the logs held before their own
    /// encoders, and must still hold byte for byte (`/tick` nests them).
    mod before {
        #[derive(foxglove::Encode, Clone, Copy)]
        pub struct Vec3 {
            pub x: f64,
            pub y: f64,
            pub z: f64,
        }
        #[derive(foxglove::Encode, Clone, Copy)]
        pub struct Wrench {
            pub force: Vec3,
            pub moment: Vec3,
        }
        #[derive(foxglove::Encode, Clone, Copy)]
        pub struct HybridSample {
            pub step: u32,
            pub applied: Wrench,
            pub tilt: f64,
            pub touching: bool,
            pub deviation: f64,
            pub counted: bool,
            pub speed: f64,
        }
    }

    fn schema<T: Encode>() -> (String, String, Vec<u8>) {
        let s = T::get_schema().expect("a schema");
        (s.name, s.encoding, s.data.into_owned())
    }

    /// A message nesting the hand-written `Wrench` has the derived one's schema and bytes.
    #[test]
    fn nested_encoders_give_the_derived_bytes_and_schemas() {
        assert_eq!(schema::<HybridSample>(), schema::<before::HybridSample>());
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for k in 0..500u32 {
            let v: Vec<f64> = (0..6).map(|_| value(&mut rng)).collect();
            let w = Wrench::of(&Vector6::from_column_slice(&v));
            let b = before::Wrench {
                force: before::Vec3 {
                    x: v[0],
                    y: v[1],
                    z: v[2],
                },
                moment: before::Vec3 {
                    x: v[3],
                    y: v[4],
                    z: v[5],
                },
            };
            let (tilt, dev, speed) = (value(&mut rng), value(&mut rng), value(&mut rng));
            let new = HybridSample {
                step: k,
                applied: w,
                tilt,
                touching: k % 2 == 1,
                deviation: dev,
                counted: k % 3 == 1,
                speed,
            };
            let old = before::HybridSample {
                step: k,
                applied: b,
                tilt,
                touching: k % 2 == 1,
                deviation: dev,
                counted: k % 3 == 1,
                speed,
            };
            assert_eq!(derived(&new), derived(&old), "sample {k}");
        }
    }

    #[test]
    fn varint_lengths() {
        for (v, n) in [(0, 1), (127, 1), (128, 2), (16_383, 2), (16_384, 3), (u64::MAX, 10)] {
            assert_eq!(varint_len(v), n, "{v}");
        }
    }
}
