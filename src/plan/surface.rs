//! Paths on a curved face of a mesh (`wipe on casting.face(near (0, 0, 34) mm)`): a planar
//! pattern laid out in the face frame's tangent plane (plan/path.rs) is draped onto the
//! part, and the task frame turns along it so that its z stays on the face's normal.
//!
//! Draping: each straight stretch of the flat path is cut into samples at most
//! [`SURFACE_CHORD`] apart, and each sample is carried along the face frame's z onto the
//! mesh. The stretch and z span a plane, so the draped stretch is that plane's section of
//! the part (a raster's passes are plane sections, as CAM tools lay them). At each sample
//! the smoothed normal ([`Surface::normal_at`], not smoothed across the part's sharp edges)
//! gives the tool's axis there.
//!
//! Pure: numbers in, [`DrapeError`] out; the checker words it at the clause.

use super::step::{clean, PathPlan};
use crate::geometry::mesh::Mesh;
use crate::geometry::surface::{first_hit, Surface};
use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};

/// Longest straight stretch of a draped path, m: a chord this long on a face of radius
/// 20 mm strays 25 µm from it.
pub const SURFACE_CHORD: f64 = 0.002;
/// Largest angle between the face's normal somewhere on the path and the face frame's z,
/// deg: beyond it the path, laid out in the frame's plane, is carried onto the part too
/// obliquely (its spacing stretches by 1/cos) and the tool stands steeply on the face.
pub const MAX_SURFACE_TURN_DEG: f64 = 45.0;
/// Most line–triangle tests one draped path may cost (samples × candidate triangles):
/// about a second of checking.
pub const MAX_DRAPE_WORK: u64 = 200_000_000;
/// Most samples of one draped path.
pub const MAX_SURFACE_SAMPLES: usize = 20_000;

/// Why a path cannot be laid onto the face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DrapeError {
    /// Along the face frame's z, the path at `at` (frame x, y; m) meets no face of the part
    /// turned towards the tool: it runs off the part.
    OffPart { at: [f64; 2] },
    /// The face turns by `angle` (deg) from the frame's z at `at`.
    Steep { at: [f64; 2], angle: f64 },
    /// Between two samples the normal jumps by `angle` (deg), more than the part's sharp
    /// angle: the path crosses a sharp edge onto another face, at `at`.
    Edge { at: [f64; 2], angle: f64 },
    /// Between two samples the surface drops or rises by `height` (m), more than a face
    /// steeper than [`MAX_SURFACE_TURN_DEG`] could: the path falls off the face onto
    /// another one below or runs into a wall, at `at`.
    Drop { at: [f64; 2], height: f64 },
    /// The path needs `samples` samples over `triangles` candidate triangles: too much work.
    TooMuch { samples: usize, triangles: usize },
}

/// The rotation that turns the frame's z onto `normal` (frame coordinates) by the shortest
/// way, so the frame's x stays as near the path's as the face allows.
pub fn turn(normal: [f64; 3]) -> UnitQuaternion<f64> {
    let n = Vector3::from(normal);
    UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap_or_else(|| {
        // Antiparallel (never on a checked path: the turn is at most 45°).
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::x()), std::f64::consts::PI)
    })
}

/// Lay the flat path `flat` (step-frame coordinates, the face frame `local` in the part's
/// frame) onto the mesh: the draped waypoints with their normals, step frame.
pub fn drape(mesh: &Mesh, sharp_deg: f64, local: &Isometry3<f64>, flat: &PathPlan) -> Result<PathPlan, DrapeError> {
    let flat_pts: Vec<Vector3<f64>> = flat.waypoints.iter().map(|w| Vector3::new(w[0], w[1], 0.0)).collect();
    let samples = resample(&flat_pts);
    if samples.len() > MAX_SURFACE_SAMPLES {
        return Err(DrapeError::TooMuch {
            samples: samples.len(),
            triangles: mesh.triangles.len(),
        });
    }
    let into = local.rotation * Vector3::z();
    let candidates = candidates(mesh, local, &samples, into);
    let work = samples.len() as u64 * candidates.len() as u64;
    if work > MAX_DRAPE_WORK {
        return Err(DrapeError::TooMuch {
            samples: samples.len(),
            triangles: candidates.len(),
        });
    }
    let surface = Surface::new(mesh, sharp_deg);
    let cos_steep = MAX_SURFACE_TURN_DEG.to_radians().cos();
    let mut points: Vec<Vector3<f64>> = Vec::with_capacity(samples.len());
    let mut normals: Vec<Vector3<f64>> = Vec::with_capacity(samples.len());
    for s in &samples {
        let at = [s.x, s.y];
        let origin = (local * Point3::from(*s)).coords;
        let hit = surface
            .project(origin.into(), into.into(), Some(&candidates))
            .ok_or(DrapeError::OffPart { at })?;
        let point = local.inverse_transform_point(&Point3::from(hit.point)).coords;
        // Into the part, step frame.
        let n = -(local.rotation.inverse() * Vector3::from(hit.normal));
        if n.z < cos_steep {
            return Err(DrapeError::Steep {
                at,
                angle: n.z.clamp(-1.0, 1.0).acos().to_degrees(),
            });
        }
        if let Some(prev) = normals.last() {
            let jump = prev.angle(&n).to_degrees();
            if jump > sharp_deg {
                return Err(DrapeError::Edge { at, angle: jump });
            }
        }
        if let Some(prev) = points.last() {
            let across = Vector3::new(point.x - prev.x, point.y - prev.y, 0.0).norm();
            let height = point.z - prev.z;
            if steps_off(across, height) {
                return Err(DrapeError::Drop { at, height });
            }
        }
        if points.last().is_some_and(|p| (p - point).norm() < 1e-7) {
            continue;
        }
        points.push(point);
        normals.push(n);
    }
    let length = super::path::length(&points);
    let c3 = |v: &Vector3<f64>| [clean(v.x), clean(v.y), clean(v.z)];
    Ok(PathPlan {
        pattern: flat.pattern.clone(),
        waypoints: points.iter().map(c3).collect(),
        length: clean(length),
        normals: normals.iter().map(c3).collect(),
    })
}

/// Run the flat path `flat` in the face frame's plane (`local`, in the part's frame) with a
/// tool face whose outline is `footprint` (points in the frame's plane, relative to the path
/// point, each with how far the face there stands back from its lowest point: 0 on a flat
/// face, `r − √(r² − d²)` on a ball), pressed along the frame's z: what it meets
/// (E119). At each sample the tool rests on the highest point of the part under its face;
/// it loses contact where no point of the part is under it ([`DrapeError::OffPart`]), and
/// falls away or is held back by a wall where that resting height drops or rises between
/// two samples by more than a face within [`MAX_SURFACE_TURN_DEG`] could
/// ([`DrapeError::Drop`], as [`drape`] reports it). A face that still rests on the part
/// past the edge its centre crossed keeps its contact (a disc bridging a pocket), and one
/// whose rim reaches a wall before its centre does is held there (tester round 5).
pub fn footprint_run(
    mesh: &Mesh,
    local: &Isometry3<f64>,
    flat: &PathPlan,
    footprint: &[[f64; 3]],
    held_start: bool,
) -> Result<(), DrapeError> {
    let flat_pts: Vec<Vector3<f64>> = flat.waypoints.iter().map(|w| Vector3::new(w[0], w[1], 0.0)).collect();
    let samples = resample(&flat_pts);
    let too_much = |triangles: usize| DrapeError::TooMuch {
        samples: samples.len() * footprint.len(),
        triangles,
    };
    if samples.len() * footprint.len() > MAX_SURFACE_SAMPLES * 64 {
        return Err(too_much(mesh.triangles.len()));
    }
    let into = local.rotation * Vector3::z();
    // The shadow of the whole face along the path picks the candidate triangles.
    let reach = footprint.iter().map(|f| f[0].hypot(f[1])).fold(0.0, f64::max);
    let corners: Vec<Vector3<f64>> = samples
        .iter()
        .flat_map(|s| [[-1.0, -1.0], [1.0, 1.0]].map(|[a, b]| s + Vector3::new(a * reach, b * reach, 0.0)))
        .collect();
    let candidates = candidates(mesh, local, &corners, into);
    if (samples.len() * footprint.len()) as u64 * candidates.len() as u64 > MAX_DRAPE_WORK {
        return Err(too_much(candidates.len()));
    }
    let hit = |x: f64, y: f64| {
        let origin = (local * Point3::new(x, y, 0.0)).coords;
        first_hit(mesh, &candidates, origin.into(), into.into())
    };
    walk(&samples, footprint, held_start, hit)
}

/// [`footprint_run`] on whatever surface `hit` describes: `hit(x, y)` is where the line
/// through `(x, y, 0)` of the step frame along its z first meets a part, coming from far
/// behind the frame's plane (m along z, `None` where no part is): the declared or the real
/// parts of a scene as the simulator builds them (`sim::clearance::Clearance::surface_along`)
/// for a `wipe in` a frame of one's own. A line `flat` path is sampled as
/// [`footprint_run`] samples it.
pub fn footprint_walk(
    flat: &PathPlan,
    footprint: &[[f64; 3]],
    held_start: bool,
    hit: impl FnMut(f64, f64) -> Option<f64>,
) -> Result<(), DrapeError> {
    let flat_pts: Vec<Vector3<f64>> = flat.waypoints.iter().map(|w| Vector3::new(w[0], w[1], 0.0)).collect();
    let samples = resample(&flat_pts);
    if samples.len() * footprint.len() > MAX_SURFACE_SAMPLES * 64 {
        return Err(DrapeError::TooMuch {
            samples: samples.len() * footprint.len(),
            triangles: 0,
        });
    }
    walk(&samples, footprint, held_start, hit)
}

/// The walk of [`footprint_run`] over `samples`, the surface given by `hit`.
fn walk(
    samples: &[Vector3<f64>],
    footprint: &[[f64; 3]],
    held_start: bool,
    mut hit: impl FnMut(f64, f64) -> Option<f64>,
) -> Result<(), DrapeError> {
    let mut prev: Option<(Vector3<f64>, f64)> = None;
    let mut skipping = held_start;
    for s in samples {
        let at = [s.x, s.y];
        let rest = footprint
            .iter()
            .filter_map(|f| {
                // The whole line, from above the part: its first hit is where the face
                // comes down on the part, as far along z (frame) as the hit is along it.
                // The face's own height there (`f[2]`: a ball's surface rises from its
                // lowest point, a flat face's does not).
                hit(s.x + f[0], s.y + f[1]).map(|z| z - f[2])
            })
            .fold(None, |lo: Option<f64>, z| Some(lo.map_or(z, |lo| lo.min(z))))
            .ok_or(DrapeError::OffPart { at })?;
        if skipping {
            // Where an earlier path was held by a wall the tool stands at the wall's foot,
            // not on its top as the face's outline there would have it: the run is measured
            // from where the face has left the wall (tester round 6: the wipe back after a
            // held one was warned to fall 15 mm, and ran 0.2 mm off its path).
            if hit(s.x, s.y).is_some_and(|z| z - rest > 1e-4) {
                continue;
            }
            skipping = false;
        }
        if let Some((p, z)) = prev {
            let across = Vector3::new(s.x - p.x, s.y - p.y, 0.0).norm();
            let height = rest - z;
            if steps_off(across, height) {
                return Err(DrapeError::Drop { at, height });
            }
        }
        prev = Some((*s, rest));
    }
    Ok(())
}

/// Whether the surface rises or falls by `height` over `across` (m, in the frame's plane)
/// more than a face within [`MAX_SURFACE_TURN_DEG`] could, with 0.1 mm for the chord's
/// error: a step onto another face, a drop or a wall.
fn steps_off(across: f64, height: f64) -> bool {
    height.abs() > across * MAX_SURFACE_TURN_DEG.to_radians().tan() + 1e-4
}

/// The flat path's corners with samples between them at most [`SURFACE_CHORD`] apart.
fn resample(points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for (i, p) in points.iter().enumerate() {
        if let Some(prev) = i.checked_sub(1).map(|j| points[j]) {
            let d = p - prev;
            let n = (d.norm() / SURFACE_CHORD).ceil().min(1e6) as usize;
            for k in 1..n {
                out.push(prev + d * (k as f64 / n as f64));
            }
        }
        out.push(*p);
    }
    out
}

/// The triangles a sample can land on: those turned towards the tool (outward normal
/// against the frame's z) whose shadow on the frame's plane overlaps the path's.
fn candidates(mesh: &Mesh, local: &Isometry3<f64>, samples: &[Vector3<f64>], into: Vector3<f64>) -> Vec<u32> {
    const MARGIN: f64 = 1e-3;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for s in samples {
        for i in 0..2 {
            lo[i] = lo[i].min(s[i] - MARGIN);
            hi[i] = hi[i].max(s[i] + MARGIN);
        }
    }
    let inv = local.inverse();
    (0..mesh.triangles.len())
        .filter(|t| Vector3::from(mesh.normal(*t)).dot(&into) < 0.0)
        .filter(|t| {
            let c = mesh.corners(*t).map(|v| (inv * Point3::from(v)).coords);
            (0..2).all(|i| {
                let (a, b) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v[i]), b.max(v[i]))
                });
                b >= lo[i] && a <= hi[i]
            })
        })
        .map(|t| t as u32)
        .collect()
}

/// The step frame's rotation at each waypoint of a draped path: the frame turned so that
/// its z is the face's normal there ([`turn`]); none for a flat path.
pub fn turns(path: &PathPlan) -> Vec<UnitQuaternion<f64>> {
    path.normals.iter().map(|n| turn(*n)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::step::PathPattern;

    /// A cylinder of radius `r` about y (axis at z = -r + h) as a height field over
    /// x in [-w, w], y in [-w, w]: the top, the bottom and the sides, closed.
    fn cylinder_top(r: f64, w: f64, n: usize) -> Mesh {
        let z = |x: f64| (r * r - x * x).sqrt() - r + 0.03;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for i in 0..=n {
            let x = -w + 2.0 * w * i as f64 / n as f64;
            vertices.push([x, -w, z(x)]);
            vertices.push([x, w, z(x)]);
        }
        for i in 0..n as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
        Mesh { vertices, triangles }
    }

    fn flat(points: &[[f64; 3]]) -> PathPlan {
        PathPlan {
            pattern: PathPattern::Line,
            waypoints: points.to_vec(),
            length: 0.0,
            normals: Vec::new(),
        }
    }

    /// The face frame at the cylinder's crown: origin on it, z into the part (down).
    fn crown() -> Isometry3<f64> {
        Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 0.03),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    #[test]
    fn a_pass_across_a_cylinder_is_its_circle_and_the_normal_is_radial() {
        let r = 0.3;
        let mesh = cylinder_top(r, 0.05, 40);
        let path = drape(&mesh, 30.0, &crown(), &flat(&[[-0.04, 0.0, 0.0], [0.04, 0.0, 0.0]])).unwrap();
        assert!(path.waypoints.len() >= 40, "{}", path.waypoints.len());
        // Frame x is the part's x, frame z the part's -z: a point at part height z(x) is at
        // frame z = 0.03 - z(x) = r - sqrt(r² - x²) (the sag), within the chord error.
        for (w, n) in path.waypoints.iter().zip(&path.normals) {
            let sag = r - (r * r - w[0] * w[0]).sqrt();
            assert!((w[2] - sag).abs() < 2e-5, "{w:?} sag {sag}");
            // The radial direction into the part, step frame: (-x, 0, sqrt(r² - x²)) / r.
            let want = Vector3::new(-w[0], 0.0, (r * r - w[0] * w[0]).sqrt()) / r;
            assert!(Vector3::from(*n).angle(&want) < 0.002, "{n:?} vs {want:?}");
        }
        // At the pass's ends the tool leans by asin(40/300) = 7.7°.
        let end = Vector3::from(*path.normals.last().unwrap());
        assert!((end.angle(&Vector3::z()).to_degrees() - 7.66).abs() < 0.1);
    }

    #[test]
    fn a_path_off_the_part_is_refused_where_it_leaves() {
        let mesh = cylinder_top(0.3, 0.05, 40);
        let e = drape(&mesh, 30.0, &crown(), &flat(&[[0.0, 0.0, 0.0], [0.08, 0.0, 0.0]])).unwrap_err();
        match e {
            DrapeError::OffPart { at } => assert!((at[0] - 0.05).abs() < SURFACE_CHORD + 1e-9, "{at:?}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_steep_face_is_refused() {
        // Radius 60 mm over ±50 mm: 56° at the sides.
        let mesh = cylinder_top(0.06, 0.05, 60);
        let e = drape(&mesh, 30.0, &crown(), &flat(&[[0.0, 0.0, 0.0], [0.049, 0.0, 0.0]])).unwrap_err();
        assert!(matches!(e, DrapeError::Steep { angle, .. } if angle > 45.0), "{e:?}");
    }

    #[test]
    fn a_path_that_falls_off_the_face_onto_one_below_is_refused() {
        // Two level faces, the one at x > 0 20 mm lower (the wall between them is parallel
        // to the frame's z, so no sample lands on it).
        let vertices = vec![
            [-0.05, -0.05, 0.03],
            [0.0, -0.05, 0.03],
            [0.0, 0.05, 0.03],
            [-0.05, 0.05, 0.03],
            [0.0, -0.05, 0.01],
            [0.05, -0.05, 0.01],
            [0.05, 0.05, 0.01],
            [0.0, 0.05, 0.01],
        ];
        let triangles = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let mesh = Mesh { vertices, triangles };
        let e = drape(&mesh, 30.0, &crown(), &flat(&[[-0.04, 0.0, 0.0], [0.04, 0.0, 0.0]])).unwrap_err();
        match e {
            DrapeError::Drop { at, height } => {
                assert!(at[0].abs() < SURFACE_CHORD + 1e-9, "{at:?}");
                assert!((height - 0.02).abs() < 1e-9, "{height}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_turn_takes_z_onto_the_normal() {
        let n = Vector3::new(0.1, -0.2, 0.97).normalize();
        let q = turn(n.into());
        assert!((q * Vector3::z() - n).norm() < 1e-12);
    }
}
