//! The sweep's figures (SVG and PNG): force error and tilt against speed per law, one
//! panel per surface mismatch, and the seed's Figs. 8–9 — normal force, moments and the
//! control input over time — for case 1 against the baselines at one speed.

use super::cell::{CellResult, Verdict};
use super::grid::{mismatch_label, policy_label, Mismatch};
use super::probe::Trace;
use crate::log::plot::{raster::PngCanvas, register_fonts, FONT};
use crate::plan::Policy;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One colour per named law (`Policy::ALL` has nine), so no two laws share a line colour.
const COLORS: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

fn color(p: Policy) -> RGBColor {
    let i = Policy::ALL.iter().position(|q| *q == p).unwrap_or(0);
    COLORS[i % COLORS.len()]
}

/// One polyline of a chart: its legend label, colour, and whether it is drawn last (on top).
struct Line {
    label: String,
    color: RGBColor,
    on_top: bool,
    pts: Vec<(f64, f64)>,
}

impl Line {
    fn of(p: Policy, pts: Vec<(f64, f64)>) -> Line {
        Line {
            label: policy_label(p),
            color: color(p),
            on_top: p == Policy::Case1,
            pts,
        }
    }
}

/// A chart: title, axis names, and per law (or signal) a polyline (gaps where a value is
/// missing).
struct Chart {
    title: String,
    x_desc: &'static str,
    y_desc: &'static str,
    lines: Vec<Line>,
    /// Mark points (speed sweeps) or draw plain lines (time series).
    markers: bool,
    /// Draw the legend in this panel.
    legend: bool,
    /// Points (x, y) of cells that ended in a stop: drawn as crosses in their line's colour.
    stopped: Vec<(RGBColor, (f64, f64))>,
}

struct Figure {
    title: String,
    subtitle: String,
    charts: Vec<Chart>,
    /// Panels per row.
    columns: usize,
}

fn range(charts: &[&Chart], pick: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let values = charts
        .iter()
        .flat_map(|c| c.lines.iter().flat_map(|l| l.pts.iter().map(&pick)));
    crate::number::axis_range(values, false, 0.05)
}

/// `text` in lines of at most `width` characters, broken at spaces (a longer word stands alone).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match lines.last_mut() {
            Some(line) if line.chars().count() + 1 + word.chars().count() <= width => {
                line.push(' ');
                line.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(f: &Figure, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    // A subtitle wider than the figure (a one-panel figure is 600 px) is wrapped, not cut.
    let lines = wrap(
        &f.subtitle,
        (root.dim_in_pixel().0.saturating_sub(40) / 8).max(20) as usize,
    );
    let (header, body) = root.split_vertically(53 + 17 * lines.len().max(1) as u32);
    header.draw_text(
        &f.title,
        &(FONT, 24, FontStyle::Bold).into_font().color(&BLACK),
        (20, 8),
    )?;
    for (i, line) in lines.iter().enumerate() {
        header.draw_text(line, &(FONT, 15).into_font().color(&BLACK), (20, 42 + 17 * i as i32))?;
    }
    let rows = f.charts.len().div_ceil(f.columns);
    let areas = body.split_evenly((rows, f.columns));
    for (c, area) in f.charts.iter().zip(&areas) {
        let x = range(&[c], |p| p.0);
        let y = range(&[c], |p| p.1);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .caption(&c.title, (FONT, 17, FontStyle::Bold))
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        chart
            .configure_mesh()
            .x_desc(c.x_desc)
            .y_desc(c.y_desc)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&|v| format!("{:.2}", crate::number::Num(*v)))
            .y_label_formatter(&|v| format!("{:.2}", crate::number::Num(*v)))
            .draw()?;
        // Case 1 last, so that the method's line is on top.
        let mut order: Vec<&Line> = c.lines.iter().collect();
        order.sort_by_key(|l| l.on_top);
        for line in order {
            let (col, pts) = (line.color, &line.pts);
            // Split at missing values so a stopped cell leaves a gap.
            let mut segment = Vec::new();
            let mut labelled = false;
            for pt in pts.iter().chain(std::iter::once(&(f64::NAN, f64::NAN))) {
                if pt.1.is_finite() {
                    segment.push(*pt);
                    continue;
                }
                if !segment.is_empty() {
                    let anno = chart.draw_series(LineSeries::new(segment.iter().copied(), col.stroke_width(2)))?;
                    if !labelled {
                        anno.label(line.label.clone())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
                        labelled = true;
                    }
                    if c.markers {
                        chart.draw_series(segment.iter().map(|q| Circle::new(*q, 4, col.filled())))?;
                    }
                    segment.clear();
                }
            }
        }
        chart.draw_series(
            c.stopped
                .iter()
                .filter(|(_, q)| q.1.is_finite())
                .map(|(col, q)| Cross::new(*q, 7, col.stroke_width(3))),
        )?;
        if !c.legend {
            continue;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;
    }
    Ok(())
}

fn render(dir: &Path, name: &str, f: &Figure, size: (u32, u32)) -> Result<Vec<PathBuf>, String> {
    register_fonts();
    let svg = dir.join(format!("{name}.svg"));
    let png = dir.join(format!("{name}.png"));
    let fail = |p: &Path, e: String| format!("cannot draw `{}`: {e}", p.display());
    // Each file drawn beside its place and moved there whole (the bench owns its folder:
    // an earlier figure is replaced).
    let stage = |p: &Path| crate::io::Staged::new(p, crate::io::Overwrite::Replace).map_err(|e| fail(p, e.to_string()));
    {
        let staged = stage(&svg)?;
        let root = SVGBackend::new(staged.temp_path(), size).into_drawing_area();
        draw(f, &root).map_err(|e| fail(&svg, e.to_string()))?;
        root.present().map_err(|e| fail(&svg, e.to_string()))?;
        drop(root);
        staged.commit().map_err(|e| fail(&svg, e.to_string()))?;
    }
    {
        let staged = stage(&png)?;
        let mut canvas = PngCanvas::new(size);
        let backend = canvas.backend().map_err(|e| fail(&png, e.to_string()))?;
        let root = backend.into_drawing_area();
        draw(f, &root).map_err(|e| fail(&png, e.to_string()))?;
        root.present().map_err(|e| fail(&png, e.to_string()))?;
        drop(root);
        canvas.write(staged.temp_path()).map_err(|e| fail(&png, e))?;
        staged.commit().map_err(|e| fail(&png, e.to_string()))?;
    }
    Ok(vec![svg, png])
}

/// `<metric>_vs_speed-<group>`: one panel per mismatch, a line per law; missing points
/// (a cell that stopped before its moving phase) leave gaps.
pub fn versus_speed(
    dir: &Path,
    group: &str,
    cells: &[&CellResult],
    metric: &str,
    y_desc: &'static str,
    value: impl Fn(&CellResult) -> Option<f64>,
) -> Result<Vec<PathBuf>, String> {
    // The mean over a cell's seeds (the seeds that have the figure).
    let mean = |these: &[&CellResult]| {
        let v: Vec<f64> = these
            .iter()
            .filter_map(|c| value(c))
            .filter(|x| x.is_finite())
            .collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let mut mismatches: Vec<Mismatch> = Vec::new();
    let mut policies: Vec<Policy> = Vec::new();
    for c in cells {
        if !mismatches.contains(&c.cell.mismatch) {
            mismatches.push(c.cell.mismatch);
        }
        if !policies.contains(&c.cell.policy) {
            policies.push(c.cell.policy);
        }
    }
    let charts = mismatches
        .iter()
        .map(|m| Chart {
            title: mismatch_label(*m).to_string(),
            x_desc: "speed (m/s)",
            y_desc,
            markers: true,
            legend: true,
            stopped: policies
                .iter()
                .flat_map(|p| {
                    let mean = &mean;
                    speeds(cells, *m, *p).into_iter().filter_map(move |s| {
                        let these = at(cells, *m, *p, s);
                        these
                            .iter()
                            .any(|c| matches!(c.verdict, Verdict::Stopped | Verdict::Diverged))
                            .then(|| (color(*p), (s, mean(&these))))
                    })
                })
                .collect(),
            lines: policies
                .iter()
                .map(|p| {
                    let pts = speeds(cells, *m, *p)
                        .into_iter()
                        .map(|s| (s, mean(&at(cells, *m, *p, s))))
                        .collect();
                    Line::of(*p, pts)
                })
                .collect(),
        })
        .collect::<Vec<_>>();
    let columns = charts.len().clamp(1, 3);
    let figure = Figure {
        title: format!("{metric} against speed"),
        subtitle: format!(
            "{group}; mean over the noise seeds; × marks a cell in which a seed ended in a protective stop (its figure is up to the stop); a gap, one that stopped before its moving phase"
        ),
        charts,
        columns,
    };
    render(
        dir,
        &format!("{}_vs_speed-{}", metric.replace(' ', "_"), group_file(group)),
        &figure,
        (600 * columns as u32, 560),
    )
}

/// The speeds of one law on one surface, ascending.
fn speeds(cells: &[&CellResult], m: Mismatch, p: Policy) -> Vec<f64> {
    let mut v: Vec<f64> = cells
        .iter()
        .filter(|c| c.cell.mismatch == m && c.cell.policy == p)
        .map(|c| c.cell.speed)
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The seeds of one law on one surface at one speed.
fn at<'a>(cells: &[&'a CellResult], m: Mismatch, p: Policy, s: f64) -> Vec<&'a CellResult> {
    cells
        .iter()
        .filter(|c| c.cell.mismatch == m && c.cell.policy == p && c.cell.speed == s)
        .copied()
        .collect()
}

fn group_file(group: &str) -> String {
    group
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '.' { c } else { '-' })
        .collect::<String>()
        .split('-')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// The seed's Figs. 8–9 for one speed: normal force, the tilting moments Mx, My, the
/// twist Mz and the wrist torque τ5 over the hybrid step, one line per law.
pub fn figs_8_9(dir: &Path, speed: f64, subtitle: &str, traces: &[(Policy, &[Trace])]) -> Result<Vec<PathBuf>, String> {
    type Pick = fn(&Trace) -> f64;
    let panels: [(&str, &'static str, Pick); 5] = [
        ("normal force", "N", |t| t.force),
        ("moment Mx", "N·m", |t| t.moment[0]),
        ("moment My", "N·m", |t| t.moment[1]),
        ("moment Mz", "N·m", |t| t.moment[2]),
        ("control input: wrist torque τ5", "N·m", |t| t.tau[4]),
    ];
    let charts = panels
        .iter()
        .enumerate()
        .map(|(i, (title, unit, pick))| Chart {
            title: (*title).to_string(),
            x_desc: "time in the wipe (s)",
            y_desc: unit,
            markers: false,
            legend: i == 0,
            stopped: Vec::new(),
            lines: traces
                .iter()
                .map(|(p, tr)| Line::of(*p, tr.iter().map(|t| (t.t, pick(t))).collect()))
                .collect(),
        })
        .collect();
    let figure = Figure {
        title: format!("Figs. 8–9 at {speed:.2} m/s: case 1 against the baselines"),
        subtitle: subtitle.to_string(),
        charts,
        columns: 1,
    };
    render(dir, &format!("fig8_9-{speed:.2}"), &figure, (1200, 1500))
}

/// One cell's mechanism around an event (`tactus bench policies --cell ID --window A,B`):
/// the six joint torques, the tilting moments Mx, My against the face's capacity, the
/// moment the law itself commands on those axes (the term a filter removes), the normal
/// force and the tilt, over `window` (s since the hybrid step's first tick).
pub fn mechanism(
    dir: &Path,
    id: &str,
    subtitle: &str,
    trace: &[Trace],
    window: (f64, f64),
) -> Result<Vec<PathBuf>, String> {
    let inside: Vec<&Trace> = trace.iter().filter(|t| t.t >= window.0 && t.t <= window.1).collect();
    let series = |pick: &dyn Fn(&Trace) -> f64| inside.iter().map(|t| (t.t, pick(t))).collect::<Vec<_>>();
    let signal = |label: String, i: usize, pts: Vec<(f64, f64)>| Line {
        label,
        color: COLORS[i % COLORS.len()],
        on_top: false,
        pts,
    };
    let flat = |label: &str, v: f64, i: usize| {
        signal(
            label.to_string(),
            i,
            vec![(window.0, v), (inside.last().map_or(window.1, |t| t.t), v)],
        )
    };
    let chart = |title: &str, y_desc: &'static str, lines: Vec<Line>| Chart {
        title: title.to_string(),
        x_desc: "time in the hybrid step (s)",
        y_desc,
        markers: false,
        legend: true,
        stopped: Vec::new(),
        lines,
    };
    let torques = |joints: std::ops::Range<usize>| {
        joints
            .map(|j| signal(format!("τ{}", j + 1), j, series(&|t: &Trace| t.tau[j])))
            .collect()
    };
    let charts = vec![
        chart(
            "path reference speed",
            "m/s",
            vec![signal("reference".into(), 5, series(&|t: &Trace| t.ref_speed))],
        ),
        chart("joint torques τ1–τ3", "N·m", torques(0..3)),
        chart("wrist torques τ4–τ6", "N·m", torques(3..6)),
        chart(
            "tilting moments (the face holds |Mx| ≤ 0.25 N·m at 10 N)",
            "N·m",
            vec![
                signal("Mx".into(), 0, series(&|t: &Trace| t.moment[0])),
                signal("My".into(), 1, series(&|t: &Trace| t.moment[1])),
                flat("+0.25", 0.25, 3),
                flat("−0.25", -0.25, 3),
            ],
        ),
        chart(
            "the law's own moment command besides the moment loop (F − S F_fm about x, y; Λ's coupling rows)",
            "N·m",
            vec![
                signal("law Mx".into(), 0, series(&|t: &Trace| t.law_moment[0])),
                signal("law My".into(), 1, series(&|t: &Trace| t.law_moment[1])),
            ],
        ),
        chart(
            "normal force",
            "N",
            vec![signal("F_z".into(), 2, series(&|t: &Trace| t.force))],
        ),
        chart(
            "tilt of the face",
            "°",
            vec![signal("tilt".into(), 4, series(&|t: &Trace| t.tilt_deg))],
        ),
    ];
    let figure = Figure {
        title: format!("{id}: {:.3}–{:.3} s", window.0, window.1),
        subtitle: subtitle.to_string(),
        charts,
        columns: 1,
    };
    render(dir, &format!("mechanism-{id}"), &figure, (1500, 2200))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_long_subtitle_wraps_at_spaces_and_keeps_every_word() {
        assert_eq!(super::wrap("a bb ccc", 4), ["a bb", "ccc"]);
        assert_eq!(super::wrap("tiny", 80), ["tiny"]);
        // A word longer than the line stands alone rather than being cut.
        assert_eq!(
            super::wrap("x --cell=a-very-long-id y", 6),
            ["x", "--cell=a-very-long-id", "y"]
        );
    }
}
