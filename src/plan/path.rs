//! Path geometry: a `path` or `edge` clause expanded to waypoints in the step's frame, so
//! that the runtime only interpolates straight segments.
//!
//! Pure functions of numbers whose units are already checked: nothing here reports a
//! diagnostic. A path that cannot be built is a [`PathError`], which the checker words at
//! the clause.

use super::step::{clean, PathPattern, PathPlan};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Longest chord of a discretised spiral past its first step, m (see [`spiral`]).
pub const SPIRAL_CHORD: f64 = 0.005;
/// Most waypoints one path may expand to.
pub const MAX_WAYPOINTS: usize = 100_000;

/// The step frame's axes under force control (x, y, z). The force decides where the tool
/// is along them, so paths keep them at 0 and planar patterns run in the other two.
pub type ForceAxes = [bool; 3];

/// Why a path cannot be expanded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathError {
    /// The path ends where it starts.
    ZeroLength,
    /// The pattern needs `n` waypoints, more than `max` (for a spiral, `n` is the count at
    /// which expansion stopped).
    TooManyWaypoints { n: usize, max: usize },
    /// A size or pitch is zero, negative or not a number.
    NonPositive { what: Param },
    /// A planar pattern needs exactly two position-controlled axes; the step has `axes`.
    NotPlanar { axes: usize },
}

/// The pattern parameter a [`PathError::NonPositive`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    Width,
    Pitch,
    Radius,
    /// A side of a raster patch.
    Size,
}

impl Param {
    pub fn name(self) -> &'static str {
        match self {
            Param::Width => "width",
            Param::Pitch => "pitch",
            Param::Radius => "radius",
            Param::Size => "size",
        }
    }
}

/// Where a path starts in the step's frame: the TCP's position-controlled components (the
/// origin when nothing is known), 0 on the force-controlled axes (the surface plane).
pub fn on_surface(tcp: Option<Vector3<f64>>, force: ForceAxes) -> Vector3<f64> {
    let mut s = tcp.unwrap_or_else(Vector3::zeros);
    for (i, f) in force.iter().enumerate() {
        if *f {
            s[i] = 0.0;
        }
    }
    s
}

/// The two position-controlled axes a planar pattern runs in, in x, y, z order.
pub fn surface_plane(force: ForceAxes) -> Result<[usize; 2], PathError> {
    let free: Vec<usize> = (0..3).filter(|i| !force[*i]).collect();
    match free.as_slice() {
        [a, b] => Ok([*a, *b]),
        _ => Err(PathError::NotPlanar { axes: free.len() }),
    }
}

/// A straight line from `start` to `end`.
pub fn line(start: Vector3<f64>, end: Vector3<f64>) -> Result<PathPlan, PathError> {
    finish(PathPattern::Line, vec![start, end])
}

/// A zigzag from `start` to `end`: one corner every `pitch` along the line, alternately
/// `width / 2` to the left and right of it in the surface plane.
pub fn zigzag(
    start: Vector3<f64>,
    end: Vector3<f64>,
    width: f64,
    pitch: f64,
    force: ForceAxes,
) -> Result<PathPlan, PathError> {
    positive(width, Param::Width)?;
    positive(pitch, Param::Pitch)?;
    let plane = surface_plane(force)?;
    let d = end - start;
    let len = d.norm();
    if len < 1e-9 {
        return Err(PathError::ZeroLength);
    }
    let dir = d / len;
    let side = plane_normal(plane).cross(&dir);
    // The cap counts corners; the path has the start and the end besides.
    let corners = (len / pitch).ceil() as usize;
    if corners > MAX_WAYPOINTS {
        return Err(PathError::TooManyWaypoints {
            n: corners.saturating_add(2),
            max: MAX_WAYPOINTS,
        });
    }
    let mut pts = Vec::with_capacity(corners + 2);
    pts.push(start);
    for k in 0..corners {
        let along = ((k as f64 + 0.5) * pitch).min(len);
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        pts.push(start + dir * along + side * (0.5 * width * sign));
    }
    pts.push(end);
    finish(PathPattern::Zigzag { width, pitch }, pts)
}

/// An Archimedean spiral r(θ) = pitch·θ/2π outward from `start` to `radius`, in the surface
/// plane. Steps of `SPIRAL_CHORD / r` keep the chords near 5 mm; the first step, taken
/// from a radius floored at 1 mm, is longer for a coarse pitch.
pub fn spiral(start: Vector3<f64>, radius: f64, pitch: f64, force: ForceAxes) -> Result<PathPlan, PathError> {
    positive(radius, Param::Radius)?;
    positive(pitch, Param::Pitch)?;
    let plane = surface_plane(force)?;
    let (u, v) = (axis(plane[0]), axis(plane[1]));
    let theta_end = 2.0 * PI * radius / pitch;
    let mut pts = vec![start];
    let mut theta = 0.0;
    while theta < theta_end {
        let rr = (pitch * theta / (2.0 * PI)).max(1e-3);
        theta = (theta + SPIRAL_CHORD / rr).min(theta_end);
        let rad = pitch * theta / (2.0 * PI);
        pts.push(start + (u * theta.cos() + v * theta.sin()) * rad);
        if pts.len() > MAX_WAYPOINTS {
            return Err(PathError::TooManyWaypoints {
                n: pts.len(),
                max: MAX_WAYPOINTS,
            });
        }
    }
    finish(PathPattern::Spiral { radius, pitch }, pts)
}

/// A raster (boustrophedon) over a `size[0]` × `size[1]` patch from `start`: lines of
/// `size[0]` along the first plane axis turned by `angle`, `pitch` apart, each run the
/// other way.
pub fn raster(
    start: Vector3<f64>,
    size: [f64; 2],
    pitch: f64,
    angle: f64,
    force: ForceAxes,
) -> Result<PathPlan, PathError> {
    positive(size[0], Param::Size)?;
    positive(size[1], Param::Size)?;
    positive(pitch, Param::Pitch)?;
    let plane = surface_plane(force)?;
    let (u0, v0) = (axis(plane[0]), axis(plane[1]));
    let (u, v) = (u0 * angle.cos() + v0 * angle.sin(), v0 * angle.cos() - u0 * angle.sin());
    let lines = ((size[1] / pitch).floor() as usize).saturating_add(1);
    let n = lines.saturating_mul(2);
    if n > MAX_WAYPOINTS {
        return Err(PathError::TooManyWaypoints { n, max: MAX_WAYPOINTS });
    }
    let mut pts = Vec::with_capacity(n);
    for k in 0..lines {
        let y = v * (k as f64 * pitch);
        let (a0, a1) = if k % 2 == 0 { (0.0, size[0]) } else { (size[0], 0.0) };
        pts.push(start + y + u * a0);
        pts.push(start + y + u * a1);
    }
    finish(PathPattern::Raster { size, pitch, angle }, pts)
}

/// A polyline through `points`; from `start` first when the tool is known to be elsewhere.
pub fn edge(start: Option<Vector3<f64>>, points: &[Vector3<f64>]) -> Result<PathPlan, PathError> {
    let mut pts = Vec::with_capacity(points.len() + 1);
    if let Some(s) = start {
        if points.first().is_none_or(|f| (f - s).norm() > 1e-6) {
            pts.push(s);
        }
    }
    pts.extend_from_slice(points);
    finish(PathPattern::Edge, pts)
}

/// Total length of a polyline, m.
pub fn length(points: &[Vector3<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The plan's form of a polyline (dust removed), refused when it has no length.
fn finish(pattern: PathPattern, points: Vec<Vector3<f64>>) -> Result<PathPlan, PathError> {
    let length = length(&points);
    if length < 1e-6 {
        return Err(PathError::ZeroLength);
    }
    Ok(PathPlan {
        pattern,
        waypoints: points.iter().map(|p| [clean(p.x), clean(p.y), clean(p.z)]).collect(),
        length: clean(length),
        normals: Vec::new(),
    })
}

/// `x > 0`, and not NaN.
fn positive(x: f64, what: Param) -> Result<(), PathError> {
    if x > 0.0 {
        Ok(())
    } else {
        Err(PathError::NonPositive { what })
    }
}

fn axis(i: usize) -> Vector3<f64> {
    let mut v = Vector3::zeros();
    v[i] = 1.0;
    v
}

fn plane_normal(plane: [usize; 2]) -> Vector3<f64> {
    axis(plane[0]).cross(&axis(plane[1]))
}

#[cfg(test)]
mod tests;
