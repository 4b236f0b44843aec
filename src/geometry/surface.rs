//! Points on a mesh's surface: the nearest point to a given one (to put a frame on a
//! face), and where a line along a direction first meets the surface, with the smoothed
//! normal there (to lay a path onto a curved face: each straight stretch of the path,
//! swept along the face's normal, is a plane, and the path on the part is that plane's
//! section of the mesh).

use super::mesh::{add, cross, dot, mul, norm, normalize, sub, Mesh};

/// Where the line `origin + s·dir` (any `s`) meets the surface, the hit nearest `origin`
/// along the line, as `s`; `None` when it misses.
pub fn hit(mesh: &Mesh, origin: [f64; 3], dir: [f64; 3]) -> Option<f64> {
    line_hit(mesh, 0..mesh.triangles.len(), origin, dir).map(|h| h.along)
}

/// Where a line meets a triangle: how far along it, which triangle, and the point's
/// barycentric weights on the triangle's corners.
#[derive(Clone, Copy, Debug)]
struct Hit {
    along: f64,
    triangle: usize,
    weights: [f64; 3],
}

/// Where the line `origin + s·dir` (any `s`) first meets the triangles `among`, coming from
/// `s = −∞`: the least `s`. Against a part's triangles turned towards a tool that comes
/// along `dir`, the surface the tool rests on at that point.
pub fn first_hit(mesh: &Mesh, among: &[u32], origin: [f64; 3], dir: [f64; 3]) -> Option<f64> {
    hit_by(mesh, among.iter().map(|t| *t as usize), origin, dir, |s, best| s < best).map(|h| h.along)
}

/// Möller–Trumbore over the triangles `among`: the hit nearest `origin` along the line.
fn line_hit(mesh: &Mesh, among: impl Iterator<Item = usize>, origin: [f64; 3], dir: [f64; 3]) -> Option<Hit> {
    hit_by(mesh, among, origin, dir, |s, best| s.abs() < best.abs())
}

/// Möller–Trumbore over the triangles `among`: the hit `better` prefers.
fn hit_by(
    mesh: &Mesh,
    among: impl Iterator<Item = usize>,
    origin: [f64; 3],
    dir: [f64; 3],
    better: impl Fn(f64, f64) -> bool,
) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for t in among {
        let [a, b, c] = mesh.corners(t);
        let (e1, e2) = (sub(b, a), sub(c, a));
        let h = cross(dir, e2);
        let det = dot(e1, h);
        if det.abs() < 1e-15 {
            continue;
        }
        let f = 1.0 / det;
        let s = sub(origin, a);
        let u = f * dot(s, h);
        if !(-1e-12..=1.0 + 1e-12).contains(&u) {
            continue;
        }
        let q = cross(s, e1);
        let v = f * dot(dir, q);
        if v < -1e-12 || u + v > 1.0 + 1e-12 {
            continue;
        }
        let along = f * dot(e2, q);
        if best.is_none_or(|b| better(along, b.along)) {
            best = Some(Hit {
                along,
                triangle: t,
                weights: [1.0 - u - v, u, v],
            });
        }
    }
    best
}

/// A mesh prepared for laying paths onto its faces: which triangles meet at each vertex,
/// so that the normal at a point can be interpolated smoothly across a tessellated curved
/// face (Phong's vertex normals) without being smoothed across the part's sharp edges.
pub struct Surface<'m> {
    mesh: &'m Mesh,
    /// Per vertex, the triangles that use it.
    around: Vec<Vec<u32>>,
    /// Cosine of the sharp-edge angle: faces meeting at a vertex at more than this angle
    /// belong to different faces of the part and are not averaged.
    sharp_cos: f64,
}

/// A point laid onto the surface and the smoothed outward normal there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnSurface {
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

impl<'m> Surface<'m> {
    /// `sharp_deg`: the workpiece's sharp-edge angle (its `edges sharp > …`).
    pub fn new(mesh: &'m Mesh, sharp_deg: f64) -> Surface<'m> {
        let mut around = vec![Vec::new(); mesh.vertices.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for v in tri {
                if let Some(list) = around.get_mut(*v as usize) {
                    list.push(t as u32);
                }
            }
        }
        Surface {
            mesh,
            around,
            sharp_cos: sharp_deg.to_radians().cos(),
        }
    }

    /// The point of the surface nearest `p`, with the normal there as a path laid onto the
    /// face would have it ([`Surface::normal_at`]: smoothed across a tessellated curve,
    /// never across a sharp edge). A frame picked 2 mm from a flat top's sharp edge once
    /// took the mean of every face within 5 mm, the side's too: 45° off the top.
    pub fn nearest(&self, p: [f64; 3]) -> Option<OnSurface> {
        let mut best: Option<(f64, usize, [f64; 3])> = None;
        for t in 0..self.mesh.triangles.len() {
            let q = closest_on_triangle(p, self.mesh.corners(t));
            let d = norm(sub(p, q));
            if best.is_none_or(|(bd, _, _)| d < bd) {
                best = Some((d, t, q));
            }
        }
        let (_, t, point) = best?;
        Some(OnSurface {
            point,
            normal: self.normal_at(t, barycentric(point, self.mesh.corners(t))),
        })
    }

    /// Where the line through `origin` along `dir` meets the surface (the hit nearest
    /// `origin`), among the triangles `among` (all when `None`), with the normal there.
    pub fn project(&self, origin: [f64; 3], dir: [f64; 3], among: Option<&[u32]>) -> Option<OnSurface> {
        let h = match among {
            Some(list) => line_hit(self.mesh, list.iter().map(|t| *t as usize), origin, dir),
            None => line_hit(self.mesh, 0..self.mesh.triangles.len(), origin, dir),
        }?;
        Some(OnSurface {
            point: add(origin, mul(dir, h.along)),
            normal: self.normal_at(h.triangle, h.weights),
        })
    }

    /// The normal at the point of triangle `t` with barycentric `weights`: the corners'
    /// vertex normals blended by the weights (Phong). A corner's normal is the mean of the
    /// normals of the triangles around it that lie within the sharp angle of `t`'s own,
    /// weighted by their angle at the corner (Thürmer and Wüthrich 1998, which does not
    /// depend on how a face is cut into triangles).
    pub fn normal_at(&self, t: usize, weights: [f64; 3]) -> [f64; 3] {
        let own = self.mesh.normal(t);
        let mut n = [0.0; 3];
        for (k, v) in self.mesh.triangles[t].iter().enumerate() {
            let mut corner = [0.0; 3];
            for u in self.around.get(*v as usize).map_or(&[][..], |l| l.as_slice()) {
                let u = *u as usize;
                let nu = self.mesh.normal(u);
                if dot(nu, own) < self.sharp_cos {
                    continue;
                }
                corner = add(corner, mul(nu, self.corner_angle(u, *v)));
            }
            let corner = if norm(corner) > 0.0 { normalize(corner) } else { own };
            n = add(n, mul(corner, weights[k]));
        }
        if norm(n) > 0.0 {
            normalize(n)
        } else {
            own
        }
    }

    /// The angle of triangle `t` at its vertex `v`, rad.
    fn corner_angle(&self, t: usize, v: u32) -> f64 {
        let tri = self.mesh.triangles[t];
        let Some(k) = tri.iter().position(|x| *x == v) else {
            return 0.0;
        };
        let p = self.mesh.vertices[v as usize];
        let a = sub(self.mesh.vertices[tri[(k + 1) % 3] as usize], p);
        let b = sub(self.mesh.vertices[tri[(k + 2) % 3] as usize], p);
        let (na, nb) = (norm(a), norm(b));
        if na == 0.0 || nb == 0.0 {
            return 0.0;
        }
        (dot(a, b) / (na * nb)).clamp(-1.0, 1.0).acos()
    }
}

/// The barycentric weights of `p` (on the triangle's plane) on the corners `a`, `b`, `c`
/// (Ericson §3.4); a degenerate triangle weighs its corners alike.
fn barycentric(p: [f64; 3], [a, b, c]: [[f64; 3]; 3]) -> [f64; 3] {
    let (v0, v1, v2) = (sub(b, a), sub(c, a), sub(p, a));
    let (d00, d01, d11) = (dot(v0, v0), dot(v0, v1), dot(v1, v1));
    let (d20, d21) = (dot(v2, v0), dot(v2, v1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-30 {
        return [1.0 / 3.0; 3];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// The point of triangle `abc` nearest `p` (Ericson, Real-Time Collision Detection §5.1.5).
pub fn closest_on_triangle(p: [f64; 3], [a, b, c]: [[f64; 3]; 3]) -> [f64; 3] {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return add(a, mul(ab, d1 / (d1 - d3)));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return add(a, mul(ac, d2 / (d2 - d6)));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return add(b, mul(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))));
    }
    let denom = 1.0 / (va + vb + vc);
    add(a, add(mul(ab, vb * denom), mul(ac, vc * denom)))
}
