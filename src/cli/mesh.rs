//! `tactus mesh FILE`: read a part's mesh as a script's `workpiece … mesh` would, list its
//! numbered feature edges and draw them, so the numbers a script uses can be looked up.

use super::{EXIT_FAILED, EXIT_OK, EXIT_USAGE};
use crate::geometry::{self, FeatureEdge};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    after_help = "Exit status: 0 when the mesh is usable (warnings are printed), 1 when it is not \
(malformed, non-finite, too large), 2 when it cannot be read or the picture cannot be written."
)]
pub struct MeshArgs {
    /// The part: STL (binary or ASCII) or OBJ.
    pub file: PathBuf,
    /// The units the file's numbers are in (STL has none): m, cm, mm or um (µm); the listing is in them.
    #[arg(long, default_value = "mm")]
    pub units: String,
    /// Dihedral angle above which an edge is sharp, degrees (`30` or `30deg`).
    #[arg(long, default_value = "30")]
    pub sharp: String,
    /// Draw the part with its numbered edges into this folder (SVG and PNG).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the edges as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Replace the pictures if they exist (never the part itself).
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: &MeshArgs) -> u8 {
    let scale = match crate::syntax::units::lookup(&args.units) {
        Some(u) if u.dimension == crate::syntax::units::Dimension::Length => u.to_si,
        _ => {
            tell!("error: `--units {}` is not a length unit (m, cm, mm or um)", args.units);
            return EXIT_USAGE;
        }
    };
    let sharp = match args.sharp.trim_end_matches("deg").trim().parse::<f64>() {
        Ok(d) if (0.0..180.0).contains(&d) => d,
        _ => {
            tell!("error: `--sharp {}` is not an angle from 0 to 180 degrees", args.sharp);
            return EXIT_USAGE;
        }
    };
    let name = args.file.display().to_string();
    let bytes = match crate::io::read_capped(&args.file, geometry::MAX_MESH_BYTES) {
        Ok(b) => b,
        Err(e) => {
            tell!("error: cannot read `{name}`: {e}");
            return EXIT_USAGE;
        }
    };
    let (mesh, repairs) = match geometry::load(&bytes, &name) {
        Ok(m) => m,
        Err(e) => {
            tell!("error: `{name}` is not a usable mesh: {e}");
            return EXIT_FAILED;
        }
    };
    for (_, note) in repairs.notes() {
        tell!("warning: `{name}`: {note}");
    }
    let (lo, hi) = mesh.bounds();
    let extent = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max) * scale;
    if extent > crate::plan::check::MAX_WORKPIECE_SIZE {
        tell!(
            "warning: `{name}` is {extent:.1} m across in {}: a script would refuse it (E082); are the numbers in another unit?",
            args.units
        );
    }
    let edges = geometry::feature_edges(&mesh, sharp);
    if args.json {
        match serde_json::to_string_pretty(&edges) {
            Ok(j) => say!("{j}"),
            Err(e) => {
                tell!("error: {e}");
                return EXIT_USAGE;
            }
        }
    } else {
        print_table(&name, &mesh, &edges, &args.units, sharp, repairs.boundary_edges == 0);
    }
    if let Some(dir) = &args.out {
        let stem = args.file.file_stem().and_then(|s| s.to_str()).unwrap_or("part");
        let title = format!("{name}: {} feature edges above {sharp}°", edges.len());
        match crate::log::plot::part::write_part(dir, stem, &title, (&mesh, &edges), super::overwrite(args.force)) {
            Ok(files) => {
                for f in files {
                    tell!("picture: `{}`", f.display());
                }
            }
            Err(e) => {
                tell!("error: {e}");
                return EXIT_USAGE;
            }
        }
    }
    EXIT_OK
}

fn print_table(name: &str, mesh: &geometry::Mesh, edges: &[FeatureEdge], units: &str, sharp: f64, closed: bool) {
    let (lo, hi) = mesh.bounds();
    say!(
        "{name}: {} triangles, {} vertices, {}; size {:.1} x {:.1} x {:.1} {units}, from ({:.1}, {:.1}, {:.1}) to ({:.1}, {:.1}, {:.1})",
        mesh.triangles.len(),
        mesh.vertices.len(),
        if closed { "closed" } else { "open" },
        hi[0] - lo[0],
        hi[1] - lo[1],
        hi[2] - lo[2],
        lo[0],
        lo[1],
        lo[2],
        hi[0],
        hi[1],
        hi[2]
    );
    say!(
        "{} feature edges (dihedral above {sharp}°, and open rims):",
        edges.len()
    );
    say!(
        "{:>4} {:>9} {:>9} {:<8} {:<7} {:<26} {:<26}",
        "edge",
        format!("length {units}"),
        "dihedral",
        "kind",
        "shape",
        format!("from (x, y, z) {units}"),
        format!("to (x, y, z) {units}")
    );
    let p = |v: [f64; 3]| format!("({:.1}, {:.1}, {:.1})", v[0], v[1], v[2]);
    for e in edges {
        let kind = if e.boundary {
            "open rim"
        } else if e.convex {
            "convex"
        } else {
            "concave"
        };
        let shape = if e.closed {
            "loop"
        } else if geometry::edges::straightness(e) <= 1e-6 * e.length.max(1.0) {
            "line"
        } else {
            "curve"
        };
        let (first, last) = (
            e.points.first().copied().unwrap_or_default(),
            e.points.last().copied().unwrap_or_default(),
        );
        say!(
            "{:>4} {:>9.1} {:>8.1}° {:<8} {:<7} {:<26} {:<26}",
            e.number,
            e.length,
            e.dihedral,
            kind,
            shape,
            p(first),
            p(last)
        );
    }
}
