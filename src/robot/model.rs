//! URDF → a serial kinematic/dynamic chain.
//!
//! Real URDFs carry world roots, fixed side branches (`tool0`, `base`, `ee_link`), meshes,
//! `<gazebo>` and `<transmission>` tags. We take the chain from the root to a tip link,
//! fold fixed joints into the next joint's origin, and lump every link that is not on the
//! chain (side branches, links past the tip) into its nearest chain ancestor at the side
//! joints' zero position. What is malformed (cycles, missing parents, NaN, negative mass,
//! non-positive-definite inertia) is an error naming the link or joint.

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use thiserror::Error;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
}

impl JointKind {
    pub fn urdf_name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// Default armature (reflected rotor inertia, kg·m²) when the script gives none: URDF has no
/// field for it. Values typical of harmonic-drive joints of a 5–10 kg arm, larger at the
/// base; they also keep torque control of the light wrist links stable at 1 kHz.
pub const DEFAULT_ARMATURE: [f64; 6] = [0.5, 0.5, 0.3, 0.05, 0.05, 0.02];

/// One movable joint of the chain with the rigid body it carries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Pose of the joint frame in the previous body's frame (fixed joints folded in).
    pub origin: Isometry3<f64>,
    /// Axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
    /// Viscous damping, N·m·s/rad (`<dynamics damping>`).
    pub damping: f64,
    /// Coulomb friction, N·m (`<dynamics friction>`); the simulator does not model it.
    pub friction: f64,
    pub armature: f64,
    /// The body moved by this joint, with everything rigidly attached to it lumped in.
    pub body: Body,
}

/// Mass properties in the body (joint) frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Body {
    pub mass: f64,
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in the body frame.
    pub inertia: Matrix3<f64>,
}

impl Body {
    pub fn zero() -> Self {
        Body {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// `self + other` where `other` is given in a frame `pose` relative to this body.
    fn lump(&mut self, other: &Body, pose: &Isometry3<f64>) {
        if other.mass <= 0.0 {
            return;
        }
        let r = pose.rotation.to_rotation_matrix().into_inner();
        let c2 = pose * nalgebra::Point3::from(other.com);
        let i2 = r * other.inertia * r.transpose();
        let m = self.mass + other.mass;
        let com = (self.com * self.mass + c2.coords * other.mass) / m;
        let shift = |i: Matrix3<f64>, mass: f64, d: Vector3<f64>| {
            i + mass * (d.norm_squared() * Matrix3::identity() - d * d.transpose())
        };
        self.inertia = shift(self.inertia, self.mass, self.com - com) + shift(i2, other.mass, c2.coords - com);
        self.com = com;
        self.mass = m;
    }
}

/// The arm as checked: plain data (serde), so a plan carries it and nothing downstream
/// reads the URDF again.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotModel {
    pub name: String,
    pub root: String,
    pub tip: String,
    pub joints: Vec<Joint>,
    /// Pose of the tip link in the last joint's body frame.
    pub tip_offset: Isometry3<f64>,
}

#[derive(Debug, Error, PartialEq)]
pub enum ModelError {
    #[error("cannot read the URDF: {0}")]
    Xml(String),
    #[error("joint `{joint}` names parent link `{link}`, which does not exist")]
    MissingParent { joint: String, link: String },
    #[error("joint `{joint}` names child link `{link}`, which does not exist")]
    MissingChild { joint: String, link: String },
    #[error(
        "link `{link}` has two parent joints (`{first}` and `{second}`): the links form a cycle or a closed chain"
    )]
    TwoParents {
        link: String,
        first: String,
        second: String,
    },
    #[error("the links form a cycle (through link `{link}`)")]
    Cycle { link: String },
    #[error("the URDF has no root link")]
    NoRoot,
    #[error("the URDF has several root links: {roots}")]
    SeveralRoots { roots: String },
    #[error("tip link `{tip}` does not exist")]
    NoSuchTip { tip: String },
    #[error("{what} of `{name}` is not a finite number")]
    NotFinite { what: &'static str, name: String },
    #[error("link `{link}` has negative mass {mass}")]
    NegativeMass { link: String, mass: f64 },
    #[error("link `{link}` has an inertia tensor that is not positive definite (eigenvalues {eigen})")]
    BadInertia { link: String, eigen: String },
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis { joint: String },
    #[error("joint `{joint}` has lower limit {lower} above upper limit {upper}")]
    BadLimits { joint: String, lower: f64, upper: f64 },
    #[error("joint `{joint}` is of type {kind}, which a serial arm chain cannot use")]
    UnsupportedJoint { joint: String, kind: String },
    #[error("the chain to `{tip}` has {dof} movable joints; at most {max} are supported")]
    TooManyJoints { tip: String, dof: usize, max: usize },
    #[error("the chain from `{root}` to `{tip}` has no movable joint")]
    NoJoints { root: String, tip: String },
}

pub fn isometry(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn finite3(v: [f64; 3], what: &'static str, name: &str) -> Result<(), ModelError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NotFinite {
            what,
            name: name.to_string(),
        })
    }
}

impl RobotModel {
    /// Parse URDF text and extract the chain from the root to `tip` (or to the default tip:
    /// the leaf with the most movable joints above it, first in file order on a tie).
    pub fn from_urdf_str(text: &str, tip: Option<&str>) -> Result<Self, ModelError> {
        let urdf = urdf_rs::read_from_string(text).map_err(|e| ModelError::Xml(e.to_string()))?;
        Self::from_urdf(&urdf, tip)
    }

    pub fn from_urdf_file(path: &std::path::Path, tip: Option<&str>) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Xml(format!("{}: {e}", path.display())))?;
        Self::from_urdf_str(&text, tip)
    }

    pub fn from_urdf(urdf: &urdf_rs::Robot, tip: Option<&str>) -> Result<Self, ModelError> {
        let link_index: HashMap<&str, usize> = urdf
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        let mut bodies = Vec::with_capacity(urdf.links.len());
        for l in &urdf.links {
            bodies.push(link_body(l)?);
        }
        // parent joint of each link
        let mut parent_joint: Vec<Option<usize>> = vec![None; urdf.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); urdf.links.len()];
        for (ji, j) in urdf.joints.iter().enumerate() {
            let p = *link_index
                .get(j.parent.link.as_str())
                .ok_or_else(|| ModelError::MissingParent {
                    joint: j.name.clone(),
                    link: j.parent.link.clone(),
                })?;
            let c = *link_index
                .get(j.child.link.as_str())
                .ok_or_else(|| ModelError::MissingChild {
                    joint: j.name.clone(),
                    link: j.child.link.clone(),
                })?;
            if let Some(prev) = parent_joint[c] {
                return Err(ModelError::TwoParents {
                    link: j.child.link.clone(),
                    first: urdf.joints[prev].name.clone(),
                    second: j.name.clone(),
                });
            }
            finite3(j.origin.xyz.0, "origin xyz", &j.name)?;
            finite3(j.origin.rpy.0, "origin rpy", &j.name)?;
            finite3(j.axis.xyz.0, "axis", &j.name)?;
            parent_joint[c] = Some(ji);
            children[p].push(ji);
        }
        let roots: Vec<usize> = (0..urdf.links.len()).filter(|&i| parent_joint[i].is_none()).collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(match urdf.links.first() {
                    Some(l) => ModelError::Cycle { link: l.name.clone() },
                    None => ModelError::NoRoot,
                })
            }
            [r] => *r,
            many => {
                return Err(ModelError::SeveralRoots {
                    roots: many
                        .iter()
                        .map(|&i| format!("`{}`", urdf.links[i].name))
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            }
        };
        // Every link must be reachable from the root (otherwise it sits on a cycle).
        let mut depth = vec![usize::MAX; urdf.links.len()];
        let mut order = vec![root];
        depth[root] = 0;
        let mut k = 0;
        while k < order.len() {
            let l = order[k];
            for &ji in &children[l] {
                let c = link_index[urdf.joints[ji].child.link.as_str()];
                let movable = usize::from(!matches!(urdf.joints[ji].joint_type, urdf_rs::JointType::Fixed));
                depth[c] = depth[l] + movable;
                order.push(c);
            }
            k += 1;
        }
        if let Some(i) = (0..urdf.links.len()).find(|&i| depth[i] == usize::MAX) {
            return Err(ModelError::Cycle {
                link: urdf.links[i].name.clone(),
            });
        }
        let tip_link = match tip {
            Some(t) => *link_index
                .get(t)
                .ok_or_else(|| ModelError::NoSuchTip { tip: t.to_string() })?,
            None => {
                let leaves = order.iter().copied().filter(|&l| children[l].is_empty());
                let mut best = root;
                for l in leaves {
                    if depth[l] > depth[best] {
                        best = l;
                    }
                }
                best
            }
        };
        // chain of joints from root to tip
        let mut chain = Vec::new();
        let mut l = tip_link;
        while let Some(ji) = parent_joint[l] {
            chain.push(ji);
            l = link_index[urdf.joints[ji].parent.link.as_str()];
        }
        chain.reverse();
        let on_chain: Vec<bool> = {
            let mut v = vec![false; urdf.links.len()];
            v[root] = true;
            for &ji in &chain {
                v[link_index[urdf.joints[ji].child.link.as_str()]] = true;
            }
            v
        };

        let mut joints: Vec<Joint> = Vec::new();
        let mut pending = Isometry3::identity(); // fixed transforms since the last movable joint
                                                 // chain-link index → (movable joint index owning it or None for ground, pose in that body)
        let mut owner: HashMap<usize, (Option<usize>, Isometry3<f64>)> = HashMap::new();
        owner.insert(root, (None, Isometry3::identity()));
        for &ji in &chain {
            let j = &urdf.joints[ji];
            let child = link_index[j.child.link.as_str()];
            let origin = isometry(j.origin.xyz.0, j.origin.rpy.0);
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    pending *= origin;
                    let (o, pose) = owner
                        .get(&link_index[j.parent.link.as_str()])
                        .copied()
                        .unwrap_or((None, Isometry3::identity()));
                    owner.insert(child, (o, pose * origin));
                    continue;
                }
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(ModelError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            };
            let a = Vector3::from(j.axis.xyz.0);
            if a.norm() < 1e-12 {
                return Err(ModelError::ZeroAxis { joint: j.name.clone() });
            }
            let (mut lower, mut upper) = (j.limit.lower, j.limit.upper);
            for (what, v) in [
                ("lower limit", lower),
                ("upper limit", upper),
                ("effort limit", j.limit.effort),
                ("velocity limit", j.limit.velocity),
            ] {
                if !v.is_finite() {
                    return Err(ModelError::NotFinite {
                        what,
                        name: j.name.clone(),
                    });
                }
            }
            if kind == JointKind::Continuous || (lower == 0.0 && upper == 0.0 && kind == JointKind::Revolute) {
                lower = f64::NEG_INFINITY;
                upper = f64::INFINITY;
            }
            if lower > upper {
                return Err(ModelError::BadLimits {
                    joint: j.name.clone(),
                    lower,
                    upper,
                });
            }
            let (damping, friction) = j.dynamics.as_ref().map_or((0.0, 0.0), |d| (d.damping, d.friction));
            if !damping.is_finite() || !friction.is_finite() {
                return Err(ModelError::NotFinite {
                    what: "dynamics",
                    name: j.name.clone(),
                });
            }
            let n = joints.len();
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                origin: pending * origin,
                axis: Unit::new_normalize(a),
                lower,
                upper,
                velocity: j.limit.velocity,
                effort: j.limit.effort,
                damping,
                friction,
                armature: DEFAULT_ARMATURE.get(n).copied().unwrap_or(0.01),
                body: Body::zero(),
            });
            pending = Isometry3::identity();
            owner.insert(child, (Some(n), Isometry3::identity()));
        }
        let (tip_owner, tip_offset) = owner.get(&tip_link).copied().unwrap_or((None, Isometry3::identity()));
        if joints.is_empty() || tip_owner.is_none() {
            return Err(ModelError::NoJoints {
                root: urdf.links[root].name.clone(),
                tip: urdf.links[tip_link].name.clone(),
            });
        }

        // Lump every link into the body that carries it: chain links into their own joint's
        // body, others (side branches at zero position, links past the tip) into their
        // nearest chain ancestor.
        for &l in &order {
            let (o, pose) = if on_chain[l] {
                owner[&l]
            } else {
                let ji = parent_joint[l].unwrap_or(0);
                let j = &urdf.joints[ji];
                let p = link_index[j.parent.link.as_str()];
                let (o, pp) = owner.get(&p).copied().unwrap_or((None, Isometry3::identity()));
                let e = pp * isometry(j.origin.xyz.0, j.origin.rpy.0);
                owner.insert(l, (o, e));
                (o, e)
            };
            if let Some(o) = o {
                joints[o].body.lump(&bodies[l], &pose);
            }
        }
        if joints.len() > super::dynamics::MAX_DOF {
            return Err(ModelError::TooManyJoints {
                tip: urdf.links[tip_link].name.clone(),
                dof: joints.len(),
                max: super::dynamics::MAX_DOF,
            });
        }
        Ok(RobotModel {
            name: urdf.name.clone(),
            root: urdf.links[root].name.clone(),
            tip: urdf.links[tip_link].name.clone(),
            joints,
            tip_offset,
        })
    }

    /// Rigidly attach a payload (the tool) of `mass` with its centre of mass `com` and
    /// inertia about it, both in the tip-link frame, to the last body.
    pub fn attach_payload(&mut self, mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) {
        let offset = self.tip_offset;
        if let Some(last) = self.joints.last_mut() {
            last.body.lump(&Body { mass, com, inertia }, &offset);
        }
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Straight-line distance from the first joint to the farthest the tip could be: a
    /// coarse reach bound (sum of link offsets).
    pub fn reach_bound(&self) -> f64 {
        // A prismatic joint adds its longest travel to the links' lengths.
        let travel: f64 = self
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .map(|j| j.lower.abs().max(j.upper.abs()))
            .filter(|t| t.is_finite())
            .sum();
        self.joints
            .iter()
            .skip(1)
            .map(|j| j.origin.translation.vector.norm())
            .sum::<f64>()
            + self.tip_offset.translation.vector.norm()
            + travel
    }
}

fn link_body(l: &urdf_rs::Link) -> Result<Body, ModelError> {
    let inert = &l.inertial;
    let m = inert.mass.value;
    if !m.is_finite() {
        return Err(ModelError::NotFinite {
            what: "mass",
            name: l.name.clone(),
        });
    }
    if m < 0.0 {
        return Err(ModelError::NegativeMass {
            link: l.name.clone(),
            mass: m,
        });
    }
    finite3(inert.origin.xyz.0, "inertial origin", &l.name)?;
    finite3(inert.origin.rpy.0, "inertial origin", &l.name)?;
    let i = &inert.inertia;
    let tensor = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    if tensor.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::NotFinite {
            what: "inertia",
            name: l.name.clone(),
        });
    }
    if m > 0.0 {
        let eig = tensor.symmetric_eigenvalues();
        if eig.iter().any(|&e| e <= 0.0) {
            return Err(ModelError::BadInertia {
                link: l.name.clone(),
                eigen: format!("{:.3e}, {:.3e}, {:.3e}", eig[0], eig[1], eig[2]),
            });
        }
    }
    let frame = isometry(inert.origin.xyz.0, inert.origin.rpy.0);
    let r = frame.rotation.to_rotation_matrix().into_inner();
    Ok(Body {
        mass: m,
        com: frame.translation.vector,
        inertia: r * tensor * r.transpose(),
    })
}
