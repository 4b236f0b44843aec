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
    /// The file itself: missing, not a regular file, too large.
    #[error("cannot read `{path}`: {why}")]
    Read { path: String, why: String },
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
    /// A limit of `urdf_guard` (size, depth, origins, joint limits), in words.
    #[error("{0}")]
    Limit(String),
    #[error("two {what}s are named `{name}`")]
    Duplicate { what: &'static str, name: String },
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
    ///
    /// The last model read is kept with its text and tip: a REPL session compiles its whole
    /// script at every command, and reading the URDF again was 38 % of that (a tester's
    /// 1,000 piped commands, callgrind). The model is a pure function of the two.
    pub fn from_urdf_str(text: &str, tip: Option<&str>) -> Result<Self, ModelError> {
        type Last = Option<(String, Option<String>, RobotModel)>;
        static LAST: std::sync::Mutex<Last> = std::sync::Mutex::new(None);
        if let Ok(last) = LAST.lock() {
            if let Some((t, k, model)) = last.as_ref() {
                if t == text && k.as_deref() == tip {
                    return Ok(model.clone());
                }
            }
        }
        super::urdf_guard::check_text(text)?;
        let urdf = urdf_rs::read_from_string(text).map_err(|e| ModelError::Xml(e.to_string()))?;
        super::urdf_guard::check_robot(&urdf)?;
        let model = Self::from_urdf(&urdf, tip)?;
        if let Ok(mut last) = LAST.lock() {
            *last = Some((text.to_string(), tip.map(str::to_string), model.clone()));
        }
        Ok(model)
    }

    /// A URDF file: a regular file of at most [`super::urdf_guard::MAX_URDF_BYTES`].
    pub fn from_urdf_file(path: &std::path::Path, tip: Option<&str>) -> Result<Self, ModelError> {
        let text = crate::io::read_text(path, crate::io::Input::Urdf).map_err(|e| ModelError::Read {
            path: path.display().to_string(),
            why: e.to_string(),
        })?;
        Self::from_urdf_str(&text, tip)
    }

    /// The chain from the URDF's root to `tip`: the link tree, the chain's movable joints
    /// with fixed joints folded in, then every link's mass lumped into its body.
    pub fn from_urdf(urdf: &urdf_rs::Robot, tip: Option<&str>) -> Result<Self, ModelError> {
        let tree = LinkTree::new(urdf)?;
        let (root, order, depth) = tree.root_and_order()?;
        let tip_link = match tip {
            Some(t) => *tree
                .index
                .get(t)
                .ok_or_else(|| ModelError::NoSuchTip { tip: t.to_string() })?,
            // The leaf with the most movable joints above it, first in file order on a tie.
            None => order
                .iter()
                .copied()
                .filter(|&l| tree.children[l].is_empty())
                .fold(root, |best, l| if depth[l] > depth[best] { l } else { best }),
        };
        let chain = tree.chain_to(tip_link);
        let (mut joints, mut owner) = tree.movable_joints(root, &chain)?;
        let (tip_owner, tip_offset) = owner.get(&tip_link).copied().unwrap_or((None, Isometry3::identity()));
        if joints.is_empty() || tip_owner.is_none() {
            return Err(ModelError::NoJoints {
                root: urdf.links[root].name.clone(),
                tip: urdf.links[tip_link].name.clone(),
            });
        }
        tree.lump_bodies(&order, &chain, root, &mut owner, &mut joints);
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

/// Which movable joint's body a chain link belongs to (`None`: the ground) and its pose in
/// that body, by link index.
type Owners = HashMap<usize, (Option<usize>, Isometry3<f64>)>;

/// The URDF's links and joints as a tree, checked: every joint's parent and child exist,
/// no link has two parents, numbers are finite.
struct LinkTree<'u> {
    urdf: &'u urdf_rs::Robot,
    index: HashMap<&'u str, usize>,
    bodies: Vec<Body>,
    /// The joint above each link, and the joints below it.
    parent_joint: Vec<Option<usize>>,
    children: Vec<Vec<usize>>,
}

impl<'u> LinkTree<'u> {
    fn new(urdf: &'u urdf_rs::Robot) -> Result<Self, ModelError> {
        let index: HashMap<&str, usize> = urdf
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        let bodies = urdf.links.iter().map(link_body).collect::<Result<Vec<_>, _>>()?;
        let mut parent_joint: Vec<Option<usize>> = vec![None; urdf.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); urdf.links.len()];
        for (ji, j) in urdf.joints.iter().enumerate() {
            let p = *index
                .get(j.parent.link.as_str())
                .ok_or_else(|| ModelError::MissingParent {
                    joint: j.name.clone(),
                    link: j.parent.link.clone(),
                })?;
            let c = *index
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
        Ok(LinkTree {
            urdf,
            index,
            bodies,
            parent_joint,
            children,
        })
    }

    fn link_of(&self, name: &str) -> usize {
        self.index.get(name).copied().unwrap_or(0)
    }

    /// The one root, the links in breadth-first order from it, and each link's depth in
    /// movable joints. Every link must be reachable from the root (else it is on a cycle).
    fn root_and_order(&self) -> Result<(usize, Vec<usize>, Vec<usize>), ModelError> {
        let links = &self.urdf.links;
        let roots: Vec<usize> = (0..links.len()).filter(|&i| self.parent_joint[i].is_none()).collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(match links.first() {
                    Some(l) => ModelError::Cycle { link: l.name.clone() },
                    None => ModelError::NoRoot,
                })
            }
            [r] => *r,
            many => {
                return Err(ModelError::SeveralRoots {
                    roots: many
                        .iter()
                        .map(|&i| format!("`{}`", links[i].name))
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            }
        };
        let mut depth = vec![usize::MAX; links.len()];
        let mut order = vec![root];
        depth[root] = 0;
        let mut k = 0;
        while k < order.len() {
            let l = order[k];
            for &ji in &self.children[l] {
                let j = &self.urdf.joints[ji];
                let c = self.link_of(&j.child.link);
                let movable = usize::from(!matches!(j.joint_type, urdf_rs::JointType::Fixed));
                depth[c] = depth[l] + movable;
                order.push(c);
            }
            k += 1;
        }
        if let Some(i) = (0..links.len()).find(|&i| depth[i] == usize::MAX) {
            return Err(ModelError::Cycle {
                link: links[i].name.clone(),
            });
        }
        Ok((root, order, depth))
    }

    /// The joints from the root down to `tip`, in order.
    fn chain_to(&self, tip: usize) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut l = tip;
        while let Some(ji) = self.parent_joint[l] {
            chain.push(ji);
            l = self.link_of(&self.urdf.joints[ji].parent.link);
        }
        chain.reverse();
        chain
    }

    /// The chain's movable joints, each fixed joint before one folded into its origin, and
    /// which body every chain link belongs to.
    fn movable_joints(&self, root: usize, chain: &[usize]) -> Result<(Vec<Joint>, Owners), ModelError> {
        let mut joints: Vec<Joint> = Vec::new();
        // Fixed transforms since the last movable joint.
        let mut pending = Isometry3::identity();
        let mut owner: Owners = HashMap::new();
        owner.insert(root, (None, Isometry3::identity()));
        for &ji in chain {
            let j = &self.urdf.joints[ji];
            let child = self.link_of(&j.child.link);
            let origin = isometry(j.origin.xyz.0, j.origin.rpy.0);
            if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                pending *= origin;
                let (o, pose) = owner
                    .get(&self.link_of(&j.parent.link))
                    .copied()
                    .unwrap_or((None, Isometry3::identity()));
                owner.insert(child, (o, pose * origin));
                continue;
            }
            let n = joints.len();
            joints.push(movable_joint(j, n, pending * origin)?);
            pending = Isometry3::identity();
            owner.insert(child, (Some(n), Isometry3::identity()));
        }
        Ok((joints, owner))
    }

    /// Lump every link into the body that carries it: chain links into their own joint's
    /// body, others (side branches at zero position, links past the tip) into their
    /// nearest chain ancestor.
    fn lump_bodies(&self, order: &[usize], chain: &[usize], root: usize, owner: &mut Owners, joints: &mut [Joint]) {
        let mut on_chain = vec![false; self.urdf.links.len()];
        on_chain[root] = true;
        for &ji in chain {
            on_chain[self.link_of(&self.urdf.joints[ji].child.link)] = true;
        }
        for &l in order {
            let (o, pose) = if on_chain[l] {
                owner.get(&l).copied().unwrap_or((None, Isometry3::identity()))
            } else {
                let ji = self.parent_joint[l].unwrap_or(0);
                let j = &self.urdf.joints[ji];
                let p = self.link_of(&j.parent.link);
                let (o, pp) = owner.get(&p).copied().unwrap_or((None, Isometry3::identity()));
                let e = pp * isometry(j.origin.xyz.0, j.origin.rpy.0);
                owner.insert(l, (o, e));
                (o, e)
            };
            if let Some(o) = o {
                joints[o].body.lump(&self.bodies[l], &pose);
            }
        }
    }
}

/// One movable URDF joint as a chain joint (the `n`-th), with `origin` already including
/// the fixed joints before it; limits and dynamics checked.
fn movable_joint(j: &urdf_rs::Joint, n: usize, origin: Isometry3<f64>) -> Result<Joint, ModelError> {
    let kind = match j.joint_type {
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
    // Scaled by its largest component before it is normalised: `0 1e308 1e308` has an
    // infinite norm (a tester's axis gave a zero Jacobian column and a non-unit tip
    // quaternion), and its direction is (0, 1, 1)/√2.
    let largest = a.amax();
    if !a.iter().all(|v| v.is_finite()) {
        return Err(ModelError::NotFinite {
            what: "axis",
            name: j.name.clone(),
        });
    }
    if a.norm() < 1e-12 || largest == 0.0 {
        return Err(ModelError::ZeroAxis { joint: j.name.clone() });
    }
    let a = if a.norm().is_finite() { a } else { a / largest };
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
    Ok(Joint {
        name: j.name.clone(),
        kind,
        origin,
        axis: Unit::new_normalize(a),
        lower,
        upper,
        velocity: j.limit.velocity,
        effort: j.limit.effort,
        damping,
        friction,
        armature: DEFAULT_ARMATURE.get(n).copied().unwrap_or(0.01),
        body: Body::zero(),
    })
}

#[cfg(test)]
mod axis_tests {
    use super::*;

    /// An axis with finite but huge components (`0 1e308 1e308`, whose norm overflows) is
    /// the direction it names, not a zero column (tester round 10); an infinite one is refused.
    #[test]
    fn a_huge_axis_is_its_direction() {
        let text = crate::bundled::RPY6_URDF.replacen(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 1e308 1e308"/>"#, 1);
        assert_ne!(text, crate::bundled::RPY6_URDF);
        let model = RobotModel::from_urdf_str(&text, None).expect("model");
        let half = std::f64::consts::FRAC_1_SQRT_2;
        assert!(model
            .joints
            .iter()
            .any(|j| (j.axis.into_inner() - Vector3::new(0.0, half, half)).norm() < 1e-15));
        let inf = crate::bundled::RPY6_URDF.replacen(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 inf 0"/>"#, 1);
        assert!(RobotModel::from_urdf_str(&inf, None).is_err());
    }
}
