//! A triangle mesh read from a file, welded (STL repeats every corner), cleaned of
//! degenerate faces and wound consistently outward, with what had to be repaired.

use std::collections::HashMap;

/// Files larger than this are refused unread (a 1 M-triangle binary STL is 50 MB).
pub const MAX_MESH_BYTES: usize = 128 << 20;
/// Most triangles a mesh may have (a machined part's CAD export has 10⁴–10⁶).
pub const MAX_TRIANGLES: usize = 2_000_000;
/// Largest coordinate magnitude in the file's own units: beyond it the numbers are
/// garbage whatever the units (the extent in metres is checked with the units).
pub const MAX_COORDINATE: f64 = 1e9;

/// Why a mesh file cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshErrorKind {
    /// No bytes, or a well-formed file without a single triangle.
    Empty,
    /// The file ends inside the data its header or syntax promises.
    Truncated,
    /// A binary STL whose triangle count disagrees with the file's length.
    HeaderMismatch,
    /// Text that is not STL or OBJ syntax.
    Syntax,
    /// A NaN or infinite coordinate.
    NonFinite,
    /// A coordinate beyond [`MAX_COORDINATE`].
    Absurd,
    /// More than [`MAX_TRIANGLES`] triangles.
    TooMany,
    /// Every triangle is degenerate (zero area).
    AllDegenerate,
}

/// A mesh file that cannot be used: what, and where in the file (a line for text, a
/// byte offset for binary STL).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct MeshError {
    pub kind: MeshErrorKind,
    pub message: String,
}

/// The lines of a text mesh file (OBJ, ASCII STL) with their numbers from 1; a line that
/// is not UTF-8 is a syntax error at its line and column.
pub(super) fn text_lines(bytes: &[u8]) -> impl Iterator<Item = Result<(usize, &str), MeshError>> {
    bytes.split(|&b| b == b'\n').enumerate().map(|(ln, raw)| {
        let line_no = ln + 1;
        std::str::from_utf8(raw).map(|line| (line_no, line)).map_err(|e| {
            MeshError::new(
                MeshErrorKind::Syntax,
                format!(
                    "line {line_no}, column {}: not text (a byte that is not UTF-8)",
                    e.valid_up_to() + 1
                ),
            )
        })
    })
}

/// `line L, column C: found `tok`, expected WANTED`, for a token `tok` inside `line`.
pub(super) fn unexpected(line_no: usize, line: &str, tok: &str, wanted: &str) -> MeshError {
    let shown: String = tok.chars().take(40).collect();
    let column = tok.as_ptr() as usize - line.as_ptr() as usize + 1;
    MeshError::new(
        MeshErrorKind::Syntax,
        format!("line {line_no}, column {column}: found `{shown}`, expected {wanted}"),
    )
}

impl MeshError {
    pub(super) fn new(kind: MeshErrorKind, message: impl Into<String>) -> Self {
        MeshError {
            kind,
            message: message.into(),
        }
    }
}

/// Vertices (file units until [`Mesh::scale`]) and triangles wound counter-clockwise seen
/// from outside, so the right-hand normal points out of the part.
///
/// In a plan each vertex and triangle is one line of text (`"0.06 -0.04 0.04"`), written
/// with the shortest digits that read back to the same `f64`, so a plan stays exact and a
/// golden file stays readable.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Mesh {
    #[serde(with = "rows")]
    pub vertices: Vec<[f64; 3]>,
    #[serde(with = "rows")]
    pub triangles: Vec<[u32; 3]>,
}

/// Three numbers per line of text, for [`Mesh`]'s fields.
mod rows {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serializer};
    use std::fmt::Display;
    use std::str::FromStr;

    pub fn serialize<S: Serializer, T: Display>(rows: &[[T; 3]], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(rows.iter().map(|[a, b, c]| format!("{a} {b} {c}")))
    }

    pub fn deserialize<'de, D: Deserializer<'de>, T: FromStr + Copy + Default>(d: D) -> Result<Vec<[T; 3]>, D::Error> {
        let lines = Vec::<String>::deserialize(d)?;
        lines
            .iter()
            .map(|line| {
                let mut row = [T::default(); 3];
                let mut parts = line.split(' ');
                for x in &mut row {
                    *x = parts
                        .next()
                        .and_then(|t| t.parse().ok())
                        .ok_or_else(|| D::Error::custom(format!("bad mesh row `{line}`")))?;
                }
                match parts.next() {
                    Some(_) => Err(D::Error::custom(format!("bad mesh row `{line}`"))),
                    None => Ok(row),
                }
            })
            .collect()
    }
}

/// What the validation found and repaired; each non-empty item is a warning.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Repairs {
    /// Zero-area faces removed: how many, and the first one's number in the file (from 1).
    pub degenerate: usize,
    pub first_degenerate: Option<usize>,
    /// Faces wound against their neighbours, turned over.
    pub flipped: usize,
    /// Every face of a closed mesh was wound inward (inverted normals): all turned over.
    pub inverted: bool,
    /// Edges with one face (the mesh is open, not watertight).
    pub boundary_edges: usize,
    /// Edges with three or more faces (not a manifold).
    pub nonmanifold_edges: usize,
    /// A face whose neighbours disagree on its side (a Möbius-like mesh): left as read.
    pub unorientable: bool,
}

impl Mesh {
    pub fn corners(&self, t: usize) -> [[f64; 3]; 3] {
        self.triangles[t].map(|i| self.vertices[i as usize])
    }

    /// Unit outward normal of triangle `t` (zero for a degenerate one).
    pub fn normal(&self, t: usize) -> [f64; 3] {
        let [a, b, c] = self.corners(t);
        normalize(cross(sub(b, a), sub(c, a)))
    }

    /// Multiply every coordinate by `s` (the script's `units`: 0.001 for mm).
    pub fn scale(&mut self, s: f64) {
        for v in &mut self.vertices {
            *v = v.map(|x| x * s);
        }
    }

    /// Smallest and largest corner.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in &self.vertices {
            for i in 0..3 {
                lo[i] = lo[i].min(v[i]);
                hi[i] = hi[i].max(v[i]);
            }
        }
        (lo, hi)
    }

    /// FNV-1a over the vertices and triangles: names the checked mesh in the plan and log.
    pub fn content_hash(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for b in bytes {
                h ^= u64::from(*b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        for v in &self.vertices {
            for x in v {
                eat(&x.to_le_bytes());
            }
        }
        for t in &self.triangles {
            for i in t {
                eat(&i.to_le_bytes());
            }
        }
        format!("{h:016x}")
    }
}

/// Read `bytes` as the mesh file `path` (OBJ by its extension, else STL, binary or ASCII),
/// then weld, clean and orient it.
pub fn load(bytes: &[u8], path: &str) -> Result<(Mesh, Repairs), MeshError> {
    if bytes.is_empty() {
        return Err(MeshError::new(MeshErrorKind::Empty, "the file is empty"));
    }
    let mut w = Welder::default();
    if path.to_ascii_lowercase().ends_with(".obj") {
        super::obj::parse(bytes, &mut w)?;
    } else {
        super::stl::parse(bytes, &mut w)?;
    }
    if w.read == 0 {
        return Err(MeshError::new(MeshErrorKind::Empty, "the file holds no triangles"));
    }
    let mut repairs = Repairs {
        degenerate: w.degenerate,
        first_degenerate: w.first_degenerate,
        ..Repairs::default()
    };
    let mut mesh = w.mesh;
    if mesh.triangles.is_empty() {
        return Err(MeshError::new(
            MeshErrorKind::AllDegenerate,
            format!("all {} triangles have zero area", repairs.degenerate),
        ));
    }
    orient(&mut mesh, &mut repairs);
    Ok((mesh, repairs))
}

/// Collects triangles from a parser: checks each coordinate, merges equal corners, and
/// drops faces of zero area (counted).
#[derive(Default)]
pub(super) struct Welder {
    mesh: Mesh,
    index: HashMap<[u64; 3], u32, std::hash::BuildHasherDefault<CornerHasher>>,
    /// Triangles read from the file, degenerate ones included.
    pub(super) read: usize,
    degenerate: usize,
    first_degenerate: Option<usize>,
}

impl Welder {
    /// Check one coordinate triple; `at` says where it is for the message.
    pub(super) fn point(p: [f64; 3], at: &dyn Fn() -> String) -> Result<[f64; 3], MeshError> {
        if let Some(x) = p.iter().find(|x| !x.is_finite()) {
            return Err(MeshError::new(
                MeshErrorKind::NonFinite,
                format!("{}: the coordinate {x} is not a finite number", at()),
            ));
        }
        if let Some(x) = p.iter().find(|x| x.abs() > MAX_COORDINATE) {
            return Err(MeshError::new(
                MeshErrorKind::Absurd,
                format!(
                    "{}: the coordinate {x:e} is beyond ±{MAX_COORDINATE:e} in any units",
                    at()
                ),
            ));
        }
        Ok(p)
    }

    /// Add a triangle whose corners were checked with [`Welder::point`].
    pub(super) fn triangle(&mut self, corners: [[f64; 3]; 3]) -> Result<(), MeshError> {
        self.read += 1;
        if self.read > MAX_TRIANGLES {
            return Err(too_many(self.read));
        }
        let [a, b, c] = corners;
        let n = cross(sub(b, a), sub(c, a));
        let longest = [dist2(a, b), dist2(b, c), dist2(c, a)].into_iter().fold(0.0, f64::max);
        // Zero area, or a needle whose corners lie on one line (to rounding).
        if norm(n) <= 1e-10 * longest || longest == 0.0 {
            self.degenerate += 1;
            self.first_degenerate.get_or_insert(self.read);
            return Ok(());
        }
        let t = corners.map(|p| self.vertex(p));
        if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
            self.degenerate += 1;
            self.first_degenerate.get_or_insert(self.read);
            return Ok(());
        }
        self.mesh.triangles.push(t);
        Ok(())
    }

    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        // -0.0 and 0.0 are one corner.
        let key = p.map(|x| (x + 0.0).to_bits());
        let next = self.mesh.vertices.len() as u32;
        *self.index.entry(key).or_insert_with(|| {
            self.mesh.vertices.push(p);
            next
        })
    }
}

/// A fast hash of a corner's coordinate bits for the welder's map (FxHash's rotate and
/// multiply, then a finaliser): the map's lookups were most of the load time of a
/// 1 M-triangle STL (`tactus bench mesh`). Only lookups use it; the vertex numbering is the
/// order of first appearance, whatever the hash.
#[derive(Default)]
pub(super) struct CornerHasher(u64);

impl std::hash::Hasher for CornerHasher {
    /// splitmix64's finaliser: a corner's bits come from f32 values, whose low 29 mantissa
    /// bits are zero, and the map picks buckets by the low bits of the hash.
    fn finish(&self) -> u64 {
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub(super) fn too_many(n: usize) -> MeshError {
    MeshError::new(
        MeshErrorKind::TooMany,
        format!("it has {n} triangles or more; the limit is {MAX_TRIANGLES}"),
    )
}

/// A mesh of some of `mesh`'s triangles with only the vertices they use, numbered in order
/// of first use, and each old vertex's new number (`u32::MAX`: unused).
pub(crate) fn compact(mesh: &Mesh, triangles: &[[u32; 3]]) -> (Mesh, Vec<u32>) {
    let mut id = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let triangles = triangles
        .iter()
        .map(|t| {
            t.map(|v| {
                let n = &mut id[v as usize];
                if *n == u32::MAX {
                    *n = vertices.len() as u32;
                    vertices.push(mesh.vertices[v as usize]);
                }
                *n
            })
        })
        .collect();
    (Mesh { vertices, triangles }, id)
}

/// The faces around each edge: `(a, b, face)` with `a < b`, sorted, so the faces of one
/// edge stand together.
pub(crate) fn edge_uses(mesh: &Mesh) -> Vec<(u32, u32, u32)> {
    let mut uses = Vec::with_capacity(mesh.triangles.len() * 3);
    for (f, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            uses.push((a.min(b), a.max(b), f as u32));
        }
    }
    uses.sort_unstable();
    uses
}

/// Runs of [`edge_uses`] with the same edge, as index ranges.
pub(crate) fn edge_groups(uses: &[(u32, u32, u32)]) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    let mut i = 0;
    std::iter::from_fn(move || {
        if i >= uses.len() {
            return None;
        }
        let start = i;
        while i < uses.len() && (uses[i].0, uses[i].1) == (uses[start].0, uses[start].1) {
            i += 1;
        }
        Some(start..i)
    })
}

/// Whether face `t` runs along the edge from `a` to `b` (rather than from `b` to `a`).
pub(crate) fn runs(t: &[u32; 3], a: u32, b: u32) -> bool {
    (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)
}

/// Wind every face like its neighbours across manifold edges (a breadth-first walk per
/// connected piece), then turn each closed piece outward (positive volume); an open
/// piece keeps the winding most of its faces had in the file.
fn orient(mesh: &mut Mesh, repairs: &mut Repairs) {
    let n = mesh.triangles.len();
    let uses = edge_uses(mesh);
    // Neighbour across each manifold edge, and whether the two faces run it the same way: at
    // most three per face (one per edge), kept in place rather than in a list per face.
    let mut links: Vec<Links> = vec![Links::default(); n];
    for g in edge_groups(&uses) {
        match g.len() {
            1 => repairs.boundary_edges += 1,
            2 => {
                let (a, b, f) = uses[g.start];
                let h = uses[g.start + 1].2;
                let same = runs(&mesh.triangles[f as usize], a, b) == runs(&mesh.triangles[h as usize], a, b);
                links[f as usize].push((h, same));
                links[h as usize].push((f, same));
            }
            _ => repairs.nonmanifold_edges += 1,
        }
    }
    let mut flip: Vec<Option<bool>> = vec![None; n];
    let mut queue = std::collections::VecDeque::new();
    for seed in 0..n {
        if flip[seed].is_some() {
            continue;
        }
        let mut piece = vec![seed];
        flip[seed] = Some(false);
        queue.push_back(seed);
        while let Some(f) = queue.pop_front() {
            let ff = flip[f].unwrap_or(false);
            for &(g, same) in links[f].as_slice() {
                let want = ff ^ same;
                match flip[g as usize] {
                    None => {
                        flip[g as usize] = Some(want);
                        piece.push(g as usize);
                        queue.push_back(g as usize);
                    }
                    Some(have) if have != want => repairs.unorientable = true,
                    Some(_) => {}
                }
            }
        }
        // Closed piece: outward means positive volume (Σ a·(b×c) / 6 over its faces).
        let closed = piece.iter().all(|&f| links[f].len == 3);
        let turn_all = if closed {
            let volume: f64 = piece
                .iter()
                .map(|&f| {
                    let [a, b, c] = mesh.corners(f);
                    let v = dot(a, cross(b, c));
                    if flip[f] == Some(true) {
                        -v
                    } else {
                        v
                    }
                })
                .sum();
            volume < 0.0
        } else {
            2 * piece.iter().filter(|&&f| flip[f] == Some(true)).count() > piece.len()
        };
        if turn_all {
            for &f in &piece {
                flip[f] = flip[f].map(|v| !v);
            }
        }
    }
    let flipped = flip.iter().filter(|f| **f == Some(true)).count();
    repairs.inverted = flipped == n && repairs.boundary_edges == 0;
    repairs.flipped = flipped;
    for (t, f) in mesh.triangles.iter_mut().zip(&flip) {
        if *f == Some(true) {
            t.swap(1, 2);
        }
    }
}

/// The faces across a face's manifold edges (a degenerate face sharing one edge twice with
/// the same neighbour still has only three edges).
#[derive(Clone, Copy, Default)]
struct Links {
    to: [(u32, bool); 3],
    len: u8,
}

impl Links {
    fn push(&mut self, link: (u32, bool)) {
        if let Some(slot) = self.to.get_mut(usize::from(self.len)) {
            *slot = link;
            self.len += 1;
        }
    }
    fn as_slice(&self) -> &[(u32, bool)] {
        &self.to[..usize::from(self.len)]
    }
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn mul(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
pub(crate) fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}
pub(crate) fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = norm(a);
    if n > 0.0 {
        mul(a, 1.0 / n)
    } else {
        [0.0; 3]
    }
}

impl Repairs {
    /// One sentence per thing found, for warnings (`tactus mesh`, E083, E085, E086).
    pub fn notes(&self) -> Vec<(RepairKind, String)> {
        let mut notes = Vec::new();
        if self.degenerate > 0 {
            notes.push((
                RepairKind::Degenerate,
                format!(
                    "{} zero-area triangle{} removed (the first is triangle {} of the file)",
                    self.degenerate,
                    if self.degenerate == 1 { "" } else { "s" },
                    self.first_degenerate.unwrap_or(0)
                ),
            ));
        }
        if self.inverted {
            notes.push((
                RepairKind::Winding,
                "every face is wound inward (the normals point into the part): all turned over".into(),
            ));
        } else if self.flipped > 0 {
            notes.push((
                RepairKind::Winding,
                format!("{} face(s) wound against their neighbours: turned over", self.flipped),
            ));
        }
        if self.unorientable {
            notes.push((
                RepairKind::Winding,
                "the faces cannot all be wound one way (a one-sided surface): some are left as read".into(),
            ));
        }
        if self.boundary_edges > 0 {
            notes.push((
                RepairKind::Open,
                format!(
                    "the mesh is open (not watertight): {} edge(s) have one face; they count as feature edges",
                    self.boundary_edges
                ),
            ));
        }
        if self.nonmanifold_edges > 0 {
            notes.push((
                RepairKind::Open,
                format!(
                    "{} edge(s) have three or more faces (not a manifold); they count as feature edges",
                    self.nonmanifold_edges
                ),
            ));
        }
        notes
    }
}

/// What a repair note is about (each has its diagnostic code).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RepairKind {
    Degenerate,
    Winding,
    Open,
}
