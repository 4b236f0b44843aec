//! `tactus mesh FILE --out DIR`: a picture of a part with its numbered feature edges, as
//! SVG and PNG, so a programmer can see which number is which edge before writing
//! `housing.edge(3)`. An isometric view from above (+x +y +z towards the viewer), faces
//! shaded by their normal and painted back to front; convex edges red, concave blue, each
//! labelled at its middle.

use super::{register_fonts, PlotError, FONT};
use crate::geometry::edges::midpoint;
use crate::geometry::{FeatureEdge, Mesh};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

const SIZE: (u32, u32) = (1200, 900);
const MARGIN: f64 = 60.0;

/// The view: screen x, screen y (down), depth (larger is nearer).
fn project(p: [f64; 3]) -> (f64, f64, f64) {
    let (s, c) = (0.5f64, 0.75f64.sqrt()); // sin, cos 30°
                                           // Camera right is (-1, 1, 0)/√2 and up is z for a viewer at +x +y +z.
    let x = (p[1] - p[0]) * c;
    let y = (p[0] + p[1]) * s - p[2];
    let depth = p[0] + p[1] + p[2];
    (x, y, depth)
}

/// Write `<stem>.svg` and `<stem>.png` into `dir`; returns the files.
/// Existing files there are replaced only as `overwrite` allows, and never an input (the
/// part itself).
pub fn write_part(
    dir: &Path,
    stem: &str,
    title: &str,
    (mesh, edges): (&Mesh, &[FeatureEdge]),
    overwrite: crate::io::Overwrite,
) -> Result<Vec<PathBuf>, PlotError> {
    register_fonts();
    super::prepare_dir(dir)?;
    let svg = dir.join(format!("{stem}.svg"));
    let png = dir.join(format!("{stem}.png"));
    let picture = Picture::new(title, mesh, edges);
    super::write_svg_and_png(
        (&svg, &png),
        overwrite,
        |temp| render(&svg, &picture, SVGBackend::new(temp, SIZE).into_drawing_area()),
        |bitmap| render(&png, &picture, bitmap.into_drawing_area()),
    )?;
    Ok(vec![svg, png])
}

/// A numbered edge in pixels: polyline, colour, number, label position, hidden behind the part.
type DrawnEdge = (Vec<(i32, i32)>, RGBColor, String, (i32, i32), bool);
/// A face in pixels with its depth (for the painter's order) and shade.
type DrawnFace = (f64, [(i32, i32); 3], RGBColor);

/// Everything drawn, in pixels, computed before any backend is touched.
struct Picture {
    title: String,
    faces: Vec<([(i32, i32); 3], RGBColor)>,
    edges: Vec<DrawnEdge>,
}

impl Picture {
    fn new(title: &str, mesh: &Mesh, edges: &[FeatureEdge]) -> Picture {
        let projected: Vec<(f64, f64, f64)> = mesh.vertices.iter().map(|&p| project(p)).collect();
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        for &(x, y, _) in &projected {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let (w, h) = (
            f64::from(SIZE.0) - 2.0 * MARGIN,
            f64::from(SIZE.1) - 2.0 * MARGIN - 40.0,
        );
        let scale = (w / (hi.0 - lo.0).max(1e-12)).min(h / (hi.1 - lo.1).max(1e-12));
        let px = |(x, y): (f64, f64)| {
            (
                (MARGIN + (x - lo.0) * scale + 0.5 * (w - (hi.0 - lo.0) * scale)) as i32,
                (MARGIN + 40.0 + (y - lo.1) * scale + 0.5 * (h - (hi.1 - lo.1) * scale)) as i32,
            )
        };
        let view = {
            let n = (1.0f64 / 3.0).sqrt();
            [n, n, n]
        };
        let light = crate::geometry::mesh::normalize([0.3, 0.5, 1.0]);
        let mut faces: Vec<DrawnFace> = Vec::new();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let n = mesh.normal(t);
            if crate::geometry::mesh::dot(n, view) <= 0.0 {
                continue; // facing away
            }
            let depth: f64 = tri.iter().map(|&i| projected[i as usize].2).sum();
            let shade = 0.35 + 0.6 * crate::geometry::mesh::dot(n, light).max(0.0);
            let g = (200.0 * shade) as u8;
            let corners = tri.map(|i| {
                let (x, y, _) = projected[i as usize];
                px((x, y))
            });
            faces.push((depth, corners, RGBColor(g, g, (215.0 * shade) as u8)));
        }
        faces.sort_by(|a, b| a.0.total_cmp(&b.0));
        let edges = edges
            .iter()
            .map(|e| {
                let line = e
                    .points
                    .iter()
                    .map(|&p| {
                        let (x, y, _) = project(p);
                        px((x, y))
                    })
                    .collect();
                let (x, y, _) = project(midpoint(&e.points));
                let color = if e.convex {
                    RGBColor(214, 39, 40)
                } else {
                    RGBColor(31, 119, 180)
                };
                // Behind the part when neither of its faces looks at the viewer: paler.
                let hidden = e.normals.iter().all(|&n| crate::geometry::mesh::dot(n, view) <= 1e-9);
                let color = if hidden { blend(color) } else { color };
                (line, color, e.number.to_string(), px((x, y)), hidden)
            })
            .collect();
        Picture {
            title: title.to_string(),
            faces: faces.into_iter().map(|(_, c, col)| (c, col)).collect(),
            edges,
        }
    }
}

fn render<DB: DrawingBackend>(path: &Path, p: &Picture, root: DrawingArea<DB, Shift>) -> Result<(), PlotError> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    draw(p, &root).map_err(err)?;
    root.present().map_err(err)
}

fn draw<DB: DrawingBackend>(
    p: &Picture,
    root: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    root.draw_text(
        &p.title,
        &(FONT, 24, FontStyle::Bold).into_font().color(&BLACK),
        (24, 14),
    )?;
    root.draw_text(
        "feature edges: red convex, blue concave, pale behind the part; isometric view from +x +y +z",
        &(FONT, 16).into_font().color(&BLACK),
        (24, 46),
    )?;
    for (corners, color) in &p.faces {
        root.draw(&Polygon::new(corners.to_vec(), color.filled()))?;
    }
    for (line, color, _, _, hidden) in &p.edges {
        root.draw(&PathElement::new(
            line.clone(),
            color.stroke_width(if *hidden { 1 } else { 3 }),
        ))?;
    }
    let label = (FONT, 18, FontStyle::Bold).into_font().color(&BLACK);
    for (_, color, text, (x, y), _) in &p.edges {
        root.draw(&Circle::new((*x, *y), 12, WHITE.filled()))?;
        root.draw(&Circle::new((*x, *y), 12, color.stroke_width(2)))?;
        let dx = 5 * text.len() as i32;
        root.draw_text(text, &label, (x - dx, y - 9))?;
    }
    Ok(())
}

/// A colour two thirds of the way to white.
fn blend(c: RGBColor) -> RGBColor {
    let f = |v: u8| ((u16::from(v) + 2 * 255) / 3) as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}
