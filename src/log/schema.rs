//! Tactus's own message types for the signal topics (`/wrench/*`, `/joints`, `/controller`).
//!
//! They derive [`foxglove::Encode`]: the SDK generates a protobuf schema from the struct
//! (schema name `<lowercase type>.<Type>`, e.g. `wrench.Wrench`) and encodes without a
//! `.proto` file. Protobuf rather than JSON because it is what the derive supports, it is
//! several times smaller and faster to encode at 1 kHz, and Foxglove plots it by field path
//! (`/wrench/measured.force.z`). The derived schema does not support evolution: reordering,
//! inserting or removing a field silently breaks reading older logs (docs/log.md).

use crate::runtime::{StepSample, TickRecord};
use nalgebra::Vector6;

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
/// a tick for `/controller`) and recounts the lengths of nested fields at every level. The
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

/// `/wrench/*` carry a [`Wrench`] as the whole message: the derived twin's schema, its bytes.
impl foxglove::Encode for Wrench {
    type Error = foxglove::FoxgloveError;
    fn get_schema() -> Option<foxglove::Schema> {
        <derived::Wrench as foxglove::Encode>::get_schema()
    }
    fn get_message_encoding() -> String {
        <derived::Wrench as foxglove::Encode>::get_message_encoding()
    }
    fn encode(&self, buf: &mut impl foxglove::bytes::BufMut) -> Result<(), Self::Error> {
        // The derive checks the room first; a buffer that cannot hold it is an error.
        if buf.remaining_mut() < PAIR_LEN {
            return Err(foxglove::FoxgloveError::EncodeError("insufficient buffer".to_string()));
        }
        put_pair(&self.force, &self.moment, buf);
        Ok(())
    }
    fn encoded_len(&self) -> Option<usize> {
        Some(PAIR_LEN)
    }
}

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

/// The controller's internals of one tick (docs/method.md names each quantity).
#[derive(foxglove::Encode, Clone, Debug, Default, PartialEq)]
pub struct Controller<'a> {
    /// Index of the executing step (repeats unrolled), from 0.
    pub step: u32,
    /// `case1` … `case4`, `conventional`, or `joint` during joint-space moves.
    pub policy: &'a str,
    /// Diagonal of `S = diag(S_f, S_m)` (eq. 7): 1 on force/moment-controlled axes.
    pub s: Vec<f64>,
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
    /// Condition number of the Jacobian.
    pub condition: f64,
    /// Residual of the eq. (6) IK step.
    pub ik_residual: f64,
    /// Contact points carrying load and the loaded face quadrants (bits 0–3), from the
    /// simulator's ground truth; 0 on a real arm.
    pub contact_points: u32,
    pub contact_corners: u32,
}

impl Controller<'static> {
    pub fn new(r: &TickRecord) -> Controller<'static> {
        let mut controller = Controller::default();
        controller.set(r);
        controller
    }

    /// The controller's internals of `r`, in place (the writer reuses one `Controller`).
    pub fn set(&mut self, r: &TickRecord) {
        let contact = r.contact.unwrap_or_default();
        self.step = u32::try_from(r.step).unwrap_or(u32::MAX);
        self.policy = r.policy.map_or("joint", |p| p.name());
        refill(&mut self.s, r.switching.s_diagonal().as_slice());
        self.wrench_ref = Wrench::of(&r.wrench_ref);
        self.force_command = Wrench::of(&r.force_command);
        self.control_wrench = Wrench::of(&r.control_wrench);
        self.force_integral = Wrench::of(&r.force_integral);
        self.xdd_po = Twist::of(&r.xdd_po);
        self.condition = r.condition;
        self.ik_residual = r.ik_residual;
        self.contact_points = u32::try_from(contact.points).unwrap_or(u32::MAX);
        self.contact_corners = u32::from(contact.corners);
    }
}

/// `to` := `from`, keeping `to`'s capacity.
fn refill<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

/// What a hybrid step measured at one tick (`/hybrid/sample`), after the plant moved: the
/// very values its supervision and its metrics saw, so that `tactus plot LOG` reproduces
/// the run summary's figures from the log alone.
#[derive(foxglove::Encode, Clone, Copy, Debug, Default, PartialEq)]
pub struct HybridSample {
    /// Index of the step, as in `/controller`.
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

#[cfg(test)]
mod tests {
    use foxglove::Encode;
    use rand::{RngExt, SeedableRng};

    /// The messages as they were, every nested type derived: what the logs held before the
    /// nested encoders above, and must still hold byte for byte.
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
        pub struct Twist {
            pub linear: Vec3,
            pub angular: Vec3,
        }
        #[derive(foxglove::Encode, Clone)]
        pub struct Controller<'a> {
            pub step: u32,
            pub policy: &'a str,
            pub s: Vec<f64>,
            pub wrench_ref: Wrench,
            pub force_command: Wrench,
            pub control_wrench: Wrench,
            pub force_integral: Wrench,
            pub xdd_po: Twist,
            pub condition: f64,
            pub ik_residual: f64,
            pub contact_points: u32,
            pub contact_corners: u32,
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

    fn bytes(m: &impl Encode) -> Vec<u8> {
        let mut v = Vec::new();
        assert!(m.encode(&mut v).is_ok());
        v
    }

    /// The new types also know their exact size (the derive's undercounts nested messages
    /// by their length prefixes; the SDK only reserves with it).
    fn exact(m: &impl Encode) -> Vec<u8> {
        let v = bytes(m);
        assert_eq!(m.encoded_len(), Some(v.len()), "encoded_len");
        v
    }

    fn schema<T: Encode>() -> (String, String, Vec<u8>) {
        let s = T::get_schema().expect("a schema");
        (s.name, s.encoding, s.data.into_owned())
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

    fn pair(rng: &mut rand::rngs::ChaCha8Rng) -> (super::Wrench, before::Wrench) {
        let v: Vec<f64> = (0..6).map(|_| value(rng)).collect();
        let w = super::Wrench::of(&nalgebra::Vector6::from_column_slice(&v));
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
        (w, b)
    }

    /// Same schema names, encodings and descriptor bytes as the derived types, and the same
    /// message bytes, for `/wrench/*`, `/controller` and `/hybrid/sample`.
    #[test]
    fn nested_encoders_give_the_derived_bytes_and_schemas() {
        assert_eq!(schema::<super::Wrench>(), schema::<before::Wrench>());
        assert_eq!(schema::<super::Controller>(), schema::<before::Controller>());
        assert_eq!(schema::<super::HybridSample>(), schema::<before::HybridSample>());
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for k in 0..500u32 {
            let (w, bw) = pair(&mut rng);
            assert_eq!(exact(&w), bytes(&bw), "wrench {k}");
            let ws: Vec<_> = (0..4).map(|_| pair(&mut rng)).collect();
            let (t, bt) = pair(&mut rng);
            let twist = super::Twist {
                linear: t.force,
                angular: t.moment,
            };
            let bt = before::Twist {
                linear: bt.force,
                angular: bt.moment,
            };
            let s: Vec<f64> = (0..(k as usize % 7)).map(|_| value(&mut rng)).collect();
            let (c, ik) = (value(&mut rng), value(&mut rng));
            let new = super::Controller {
                step: k,
                policy: if k % 2 == 0 { "case1" } else { "" },
                s: s.clone(),
                wrench_ref: ws[0].0,
                force_command: ws[1].0,
                control_wrench: ws[2].0,
                force_integral: ws[3].0,
                xdd_po: twist,
                condition: c,
                ik_residual: ik,
                contact_points: k % 3,
                contact_corners: k % 16,
            };
            let old = before::Controller {
                step: k,
                policy: if k % 2 == 0 { "case1" } else { "" },
                s,
                wrench_ref: ws[0].1,
                force_command: ws[1].1,
                control_wrench: ws[2].1,
                force_integral: ws[3].1,
                xdd_po: bt,
                condition: c,
                ik_residual: ik,
                contact_points: k % 3,
                contact_corners: k % 16,
            };
            assert_eq!(exact(&new), bytes(&old), "controller {k}");
            let (tilt, dev, speed) = (value(&mut rng), value(&mut rng), value(&mut rng));
            let new = super::HybridSample {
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
                applied: bw,
                tilt,
                touching: k % 2 == 1,
                deviation: dev,
                counted: k % 3 == 1,
                speed,
            };
            assert_eq!(exact(&new), bytes(&old), "sample {k}");
        }
    }
}
