//! Known answers: a cube has 12 sharp edges at 90°, a tessellated cylinder two circular
//! ones and none down its side; every way a file can be broken is refused or repaired.

use super::mesh::{load, Mesh, MeshErrorKind};
use super::*;

/// Binary STL of the given triangles.
pub(crate) fn binary_stl(tris: &[[[f64; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for p in t {
            for x in p {
                b.extend_from_slice(&(*x as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

pub(crate) fn ascii_stl(tris: &[[[f64; 3]; 3]]) -> String {
    let mut s = String::from("solid test\n");
    for t in tris {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for p in t {
            s += &format!("      vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid test\n"
}

/// A unit cube's 12 triangles, wound outward.
pub(crate) fn cube(size: f64) -> Vec<[[f64; 3]; 3]> {
    let v = |i: usize| {
        [
            size * (i & 1) as f64,
            size * ((i >> 1) & 1) as f64,
            size * ((i >> 2) & 1) as f64,
        ]
    };
    // Quads as corner numbers (bit 0 = x, 1 = y, 2 = z), counter-clockwise from outside.
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    quads
        .iter()
        .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
        .collect()
}

/// A closed cylinder of `n` side facets (each two triangles), axis z.
pub(crate) fn cylinder(r: f64, h: f64, n: usize) -> Vec<[[f64; 3]; 3]> {
    let p = |k: usize, z: f64| {
        let a = std::f64::consts::TAU * (k % n) as f64 / n as f64;
        [r * a.cos(), r * a.sin(), z]
    };
    let mut t = Vec::new();
    for k in 0..n {
        t.push([p(k, 0.0), p(k + 1, 0.0), p(k + 1, h)]);
        t.push([p(k, 0.0), p(k + 1, h), p(k, h)]);
        t.push([[0.0, 0.0, h], p(k, h), p(k + 1, h)]);
        t.push([[0.0, 0.0, 0.0], p(k + 1, 0.0), p(k, 0.0)]);
    }
    t
}

fn mesh_of(tris: &[[[f64; 3]; 3]]) -> (Mesh, Repairs) {
    load(&binary_stl(tris), "part.stl").unwrap()
}

#[test]
fn cube_has_twelve_edges_at_ninety_degrees() {
    let (mesh, repairs) = mesh_of(&cube(1.0));
    assert_eq!(repairs, Repairs::default());
    assert_eq!(mesh.vertices.len(), 8);
    let edges = feature_edges(&mesh, DEFAULT_SHARP_DEG);
    assert_eq!(edges.len(), 12);
    for e in &edges {
        assert!((e.dihedral - 90.0).abs() < 1e-6, "{e:?}");
        assert!((e.length - 1.0).abs() < 1e-6);
        assert!(e.convex && !e.boundary && !e.closed);
        assert_eq!(e.points.len(), 2);
        // The two sides' normals are two different axes.
        assert!(super::mesh::dot(e.normals[0], e.normals[1]).abs() < 1e-9);
    }
    // Numbered from the top: the four edges at z = 1 come first.
    assert!(edges[..4].iter().all(|e| e.points.iter().all(|p| p[2] == 1.0)));
    assert!(edges[8..].iter().all(|e| e.points.iter().all(|p| p[2] == 0.0)));
}

#[test]
fn cylinder_has_two_circles_and_no_edge_on_its_side() {
    let (mesh, repairs) = mesh_of(&cylinder(0.5, 2.0, 48));
    assert_eq!(repairs, Repairs::default());
    let edges = feature_edges(&mesh, DEFAULT_SHARP_DEG);
    assert_eq!(
        edges.len(),
        2,
        "{:?}",
        edges.iter().map(|e| e.points.len()).collect::<Vec<_>>()
    );
    for (e, z) in edges.iter().zip([2.0, 0.0]) {
        assert!(e.closed);
        assert_eq!(e.points.len(), 49);
        assert!(e.points.iter().all(|p| (p[2] - z).abs() < 1e-6));
        assert!((e.dihedral - 90.0).abs() < 1e-4);
        let perimeter = 48.0 * 2.0 * 0.5 * (std::f64::consts::PI / 48.0).sin();
        assert!((e.length - perimeter).abs() < 1e-5);
    }
    // A coarse tessellation (8 facets: 45° between side faces) shows its side edges.
    let (coarse, _) = mesh_of(&cylinder(0.5, 2.0, 8));
    assert_eq!(feature_edges(&coarse, DEFAULT_SHARP_DEG).len(), 3 * 8);
    // (each circle split into 8 where a vertical side edge meets it)
}

#[test]
fn threshold_is_settable() {
    // A 48-gon's side faces meet at 7.5°: sharp at a 5° threshold.
    let (mesh, _) = mesh_of(&cylinder(0.5, 2.0, 48));
    assert!(feature_edges(&mesh, 5.0).len() > 2);
}

#[test]
fn numbering_is_the_same_whatever_the_triangle_order() {
    let mut tris = cube(1.0);
    let a = feature_edges(&mesh_of(&tris).0, 30.0);
    tris.reverse();
    tris.rotate_left(5);
    let b = feature_edges(&mesh_of(&tris).0, 30.0);
    assert_eq!(a, b);
}

#[test]
fn ascii_and_obj_read_the_same_cube() {
    let (bin, _) = mesh_of(&cube(1.0));
    let (asc, r) = load(ascii_stl(&cube(1.0)).as_bytes(), "cube.stl").unwrap();
    assert_eq!(r, Repairs::default());
    assert_eq!(feature_edges(&bin, 30.0), feature_edges(&asc, 30.0));
    let obj = "# cube\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n\
               f 1 3 4 2\nf 5 6 8 7\nf 1/1 2/2 6/3 5/4\nf 3 7 8 4\nf 1 5 7 3\nf -7 -5 -1 -3\n";
    let (o, r) = load(obj.as_bytes(), "cube.OBJ").unwrap();
    assert_eq!(r, Repairs::default());
    assert_eq!(feature_edges(&o, 30.0).len(), 12);
}

/// An ASCII STL with a UTF-8 byte order mark, or with its keywords in capitals, is read as
/// the same cube (a tester's was taken for a binary STL of 540 million triangles).
#[test]
fn an_ascii_stl_with_a_byte_order_mark_or_capitals_is_ascii() {
    let (bin, _) = mesh_of(&cube(1.0));
    let text = ascii_stl(&cube(1.0));
    let bom = [b"\xEF\xBB\xBF".as_slice(), text.as_bytes()].concat();
    let upper = text.to_ascii_uppercase();
    for bytes in [bom, upper.into_bytes()] {
        let (m, _) = load(&bytes, "cube.stl").unwrap();
        assert_eq!(feature_edges(&m, 30.0), feature_edges(&bin, 30.0));
    }
}

#[test]
fn inverted_and_inconsistent_windings_are_repaired() {
    let inward: Vec<_> = cube(1.0).into_iter().map(|[a, b, c]| [a, c, b]).collect();
    let (mesh, r) = mesh_of(&inward);
    assert!(r.inverted);
    assert_eq!(r.flipped, 12);
    let (good, _) = mesh_of(&cube(1.0));
    assert_eq!(feature_edges(&mesh, 30.0), feature_edges(&good, 30.0));
    let mut one = cube(1.0);
    one[3].swap(1, 2);
    let (fixed, r) = mesh_of(&one);
    assert_eq!((r.flipped, r.inverted), (1, false));
    assert_eq!(fixed.normal(3), good.normal(3));
}

#[test]
fn open_and_degenerate_meshes_are_reported() {
    let mut open = cube(1.0);
    open.truncate(10);
    let (_, r) = mesh_of(&open);
    assert_eq!(r.boundary_edges, 4);
    let mut with_zero = cube(1.0);
    with_zero.insert(2, [[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]);
    let (m, r) = mesh_of(&with_zero);
    assert_eq!((r.degenerate, r.first_degenerate), (1, Some(3)));
    assert_eq!(m.triangles.len(), 12);
    let e = load(&binary_stl(&[[[0.0; 3]; 3]]), "x.stl").unwrap_err();
    assert_eq!(e.kind, MeshErrorKind::AllDegenerate);
}

#[test]
fn broken_files_are_refused_with_where() {
    let good = binary_stl(&cube(1.0));
    let cases: Vec<(Vec<u8>, MeshErrorKind, &str)> = vec![
        (Vec::new(), MeshErrorKind::Empty, "empty"),
        (
            good[..good.len() - 7].to_vec(),
            MeshErrorKind::Truncated,
            "counts 12 triangles",
        ),
        (good[..50].to_vec(), MeshErrorKind::Truncated, "50 bytes"),
        (
            [good.clone(), vec![0; 3]].concat(),
            MeshErrorKind::HeaderMismatch,
            "longer",
        ),
        (binary_stl(&[]), MeshErrorKind::Empty, "no triangles"),
        (
            binary_stl(&[[[f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]),
            MeshErrorKind::NonFinite,
            "triangle 1 (byte 84)",
        ),
        (
            binary_stl(&[[[1e30, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]),
            MeshErrorKind::Absurd,
            "triangle 1",
        ),
        (
            b"solid x\n  facet normal 0 0 0\n    outer lop\n".to_vec(),
            MeshErrorKind::Syntax,
            "line 3, column 11: found `lop`",
        ),
        (
            b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 1 2 nan\n".to_vec(),
            MeshErrorKind::NonFinite,
            "line 4",
        ),
        (
            b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 1 2 zz\n".to_vec(),
            MeshErrorKind::Syntax,
            "found `zz`",
        ),
        (
            b"solid x\nfacet normal 0 0 0\nouter loop\n".to_vec(),
            MeshErrorKind::Truncated,
            "ends inside",
        ),
        (b"solid x\nendsolid x\n".to_vec(), MeshErrorKind::Empty, "no triangles"),
        (b"   \n\n".to_vec(), MeshErrorKind::Truncated, "not an ASCII STL"),
        (b"solid \xff\xfe\nfacet".to_vec(), MeshErrorKind::Syntax, "line 1"),
    ];
    for (bytes, kind, text) in cases {
        let e = load(&bytes, "part.stl").unwrap_err();
        assert_eq!(e.kind, kind, "{e}");
        assert!(e.message.contains(text), "{e} lacks {text:?}");
    }
    let mut lying = good.clone();
    lying[80..84].copy_from_slice(&5_000_000u32.to_le_bytes());
    assert_eq!(load(&lying, "p.stl").unwrap_err().kind, MeshErrorKind::TooMany);
    for (obj, text) in [
        ("v 0 0 0\nf 1 2 3\n", "line 2, column 5"),
        ("v 0 0\n", "three coordinates"),
        ("bogus 1\n", "`bogus`"),
        ("v 0 0 0\nf 0 1 1\n", "found `0`"),
    ] {
        let e = load(obj.as_bytes(), "p.obj").unwrap_err();
        assert!(e.message.contains(text), "{e} lacks {text:?}");
    }
}

#[test]
fn nearest_edge_and_edge_frame() {
    let (mesh, _) = mesh_of(&cube(1.0));
    let edges = feature_edges(&mesh, 30.0);
    // The top edge along x at y = 0.
    let (e, d) = edges::nearest(&edges, [0.5, -0.01, 1.01]).unwrap();
    assert!((d - 0.01 * 2f64.sqrt()).abs() < 1e-9);
    assert_eq!(e.points, vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]);
    assert!(edges::straightness(e) < 1e-12);
    let (o, [x, y, z]) = edges::edge_frame(e).unwrap();
    assert_eq!(o, [0.0, 0.0, 1.0]);
    assert_eq!(x, [1.0, 0.0, 0.0]);
    let h = std::f64::consts::FRAC_1_SQRT_2;
    // Into the part: down and towards +y, halfway between the top and front faces' normals.
    for (a, b) in z.iter().zip([0.0, h, -h]) {
        assert!((a - b).abs() < 1e-12, "{z:?}");
    }
    assert!((super::mesh::dot(y, super::mesh::cross(z, x)) - 1.0).abs() < 1e-12);
}
