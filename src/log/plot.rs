//! `tactus run --plot DIR`: one figure per hybrid step (`wipe`, `follow edge`), as SVG and
//! PNG, of the kind of the seed's Figs. 8–9 (docs/method.md §14): the normal force against
//! its target, the moments, the tool's tilt against the surface and the control input over
//! the step, with its moving phase — the ticks the run summary's figures are over — shaded.
//!
//! Text is drawn with the DejaVu Sans font built into the binary, so plots render the same
//! on a headless machine without fonts or fontconfig.

use super::series::{Row, StepSeries};
use crate::number::Num;
use crate::plan::{Plan, Policy, SourceRef, SpeedUnit, StepKind};
use crate::runtime::RunSummary;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;
use thiserror::Error;

pub mod part;
pub(crate) mod raster;

/// Figure size, pixels (the SVG's user units).
const SIZE: (u32, u32) = (1200, 1500);
/// Height of the header with the title and the step's figures.
const HEADER: u32 = 110;
/// Points drawn per line at most: min/max per bucket keeps every peak visible.
const MAX_POINTS: usize = 2400;
pub(crate) const FONT: &str = "sans-serif";
/// Tick labels per axis, about.
const X_LABELS: usize = 12;
const Y_LABELS: usize = 6;

#[derive(Debug, Error)]
pub enum PlotError {
    #[error("cannot create the plot folder `{}`: {source}", path.display())]
    Folder { path: PathBuf, source: std::io::Error },
    #[error("cannot write plots into `{}`: {source}", path.display())]
    Unwritable { path: PathBuf, source: std::io::Error },
    #[error("cannot draw `{}`: {message}", path.display())]
    Draw { path: PathBuf, message: String },
}

/// Create `dir` and make sure files can be written into it, before a run that would
/// otherwise find out only at its end.
pub fn prepare_dir(dir: &Path) -> Result<(), PlotError> {
    crate::io::output_folder(dir).map_err(|e| PlotError::Folder {
        path: dir.to_path_buf(),
        source: std::io::Error::other(e.reason),
    })?;
    crate::io::takes_files(dir).map_err(|e| PlotError::Unwritable {
        path: dir.to_path_buf(),
        source: std::io::Error::other(e.reason),
    })
}

/// Figures one run or log draws at most; steps past them are counted, not drawn. With
/// the repeats of a line drawn as one figure ([`group_repeats`]) this bounds a plot's
/// output (two files of about 0.3 MB each) whatever the script or log.
pub const MAX_FIGURES: usize = 50;

/// What [`write`] drew.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawn {
    /// The files written, an SVG and a PNG per figure.
    pub files: Vec<PathBuf>,
    /// Script lines with hybrid steps past [`MAX_FIGURES`], not drawn.
    pub not_drawn: usize,
}

/// `<script>-step<N>-<command>-line<L>`: a figure's file name without extension.
fn figure_name(plan: &Plan, step: usize, command: &str, line: usize) -> String {
    let stem = Path::new(&plan.source)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("run");
    format!("{stem}-step{}-{}-line{line}", step + 1, command.replace(' ', "-"))
}

/// Every file the figures of `plan` may be written to in `dir`: an SVG and a PNG per
/// script line of a hybrid step, up to [`MAX_FIGURES`] lines.
pub fn figure_paths(dir: &Path, plan: &Plan) -> Vec<std::path::PathBuf> {
    let mut lines = Vec::new();
    let mut paths = Vec::new();
    for (i, s) in plan.steps.iter().enumerate() {
        let StepKind::Hybrid(h) = &s.kind else { continue };
        if lines.contains(&s.span) {
            continue;
        }
        if lines.len() == MAX_FIGURES {
            break;
        }
        lines.push(s.span);
        for ext in ["svg", "png"] {
            paths.push(dir.join(format!("{}.{ext}", figure_name(plan, i, h.kind.command(), s.span.line))));
        }
    }
    paths
}

/// Before a run: every figure its plan can draw may be written into `dir` (an existing
/// one only as `overwrite` allows).
pub fn check_figures(dir: &Path, plan: &Plan, overwrite: crate::io::Overwrite) -> Result<(), PlotError> {
    for path in figure_paths(dir, plan) {
        crate::io::check_output(&path, overwrite).map_err(|e| PlotError::Draw {
            path: path.clone(),
            message: e.reason,
        })?;
    }
    Ok(())
}

/// One run of a step as a figure draws it.
type Run<'a> = (&'a StepSeries, Option<StepInfo>);

/// The runs of each script line, in order of their first run: a step repeated (`repeat`,
/// or the same step started again in a log) is one figure of all its runs, each drawn as
/// its own stretch of the lines. At most [`MAX_FIGURES`]; the second value counts the rest.
fn group_repeats<'a>(steps: impl Iterator<Item = (&'a StepSeries, Option<StepInfo>)>) -> (Vec<Vec<Run<'a>>>, usize) {
    let mut groups: Vec<Vec<(&StepSeries, Option<StepInfo>)>> = Vec::new();
    let mut not_drawn: std::collections::HashSet<SourceRef> = std::collections::HashSet::new();
    for (s, info) in steps {
        if let Some(g) = groups.iter_mut().find(|g| g[0].0.source == s.source) {
            g.push((s, info));
        } else if groups.len() < MAX_FIGURES {
            groups.push(vec![(s, info)]);
        } else {
            not_drawn.insert(s.source);
        }
    }
    (groups, not_drawn.len())
}

/// What a figure's header says of its step besides the series: the control law and the
/// cruise speed in effect, and the normal force target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    pub policy: Policy,
    /// m/s, shown in `speed_unit`.
    pub speed: f64,
    pub speed_unit: SpeedUnit,
    /// Magnitude of the force target on the force-controlled axes, N.
    pub target: f64,
}

/// Draw every recorded hybrid step into `dir` as `<script>-step<N>-<command>-line<L>.svg`
/// and `.png` (the repeats of a line as one figure, at most [`MAX_FIGURES`]), each file
/// written whole or not at all, an existing one replaced only as `overwrite` allows.
pub fn write(
    dir: &Path,
    plan: &Plan,
    steps: &[StepSeries],
    summary: &RunSummary,
    overwrite: crate::io::Overwrite,
) -> Result<Drawn, PlotError> {
    let info = |s: &StepSeries| {
        let m = summary.steps.get(s.step).and_then(|r| r.metrics.as_ref())?;
        Some(StepInfo {
            policy: m.policy,
            speed: m.speed,
            speed_unit: m.speed_unit,
            target: m.target(),
        })
    };
    write_steps(dir, plan, steps.iter().map(|s| (s, info(s))), overwrite)
}

/// The same figures from a log read back (`tactus plot LOG`).
pub fn write_replay(
    dir: &Path,
    replay: &super::replay::Replay,
    overwrite: crate::io::Overwrite,
) -> Result<Drawn, PlotError> {
    write_steps(
        dir,
        &replay.plan,
        replay.steps.iter().map(|(s, i)| (s, Some(*i))),
        overwrite,
    )
}

fn write_steps<'a>(
    dir: &Path,
    plan: &Plan,
    steps: impl Iterator<Item = (&'a StepSeries, Option<StepInfo>)>,
    overwrite: crate::io::Overwrite,
) -> Result<Drawn, PlotError> {
    register_fonts();
    let (groups, not_drawn) = group_repeats(steps);
    let mut files = Vec::new();
    for group in &groups {
        let (s, _) = group[0];
        let figure = Figure::of_runs(plan, group);
        let name = figure_name(plan, s.step, s.command, s.source.line);
        let svg = dir.join(format!("{name}.svg"));
        let png = dir.join(format!("{name}.png"));
        write_svg_and_png(
            (&svg, &png),
            overwrite,
            |temp| render(&svg, &figure, SVGBackend::new(temp, SIZE).into_drawing_area()),
            |bitmap| render(&png, &figure, bitmap.into_drawing_area()),
        )?;
        files.extend([svg, png]);
    }
    Ok(Drawn { files, not_drawn })
}

/// Write a figure as `svg` and `png`, each staged ([`crate::io::Staged`]: never over an
/// input, an existing file only as `overwrite` allows, whole or not at all): every picture
/// Tactus draws goes through here (a tester's `tactus mesh part.svg --out .` had written its
/// picture over the part it drew).
pub(crate) fn write_svg_and_png(
    (svg, png): (&Path, &Path),
    overwrite: crate::io::Overwrite,
    draw_svg: impl FnOnce(&Path) -> Result<(), PlotError>,
    draw_png: impl FnOnce(raster::Raster<plotters::backend::BitMapBackend<'_>>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    let stage = |path: &Path| {
        crate::io::Staged::new(path, overwrite).map_err(|e| PlotError::Draw {
            path: path.to_path_buf(),
            message: e.reason,
        })
    };
    let commit = |staged: crate::io::Staged, path: &Path| {
        staged.commit().map_err(|e| PlotError::Draw {
            path: path.to_path_buf(),
            message: e.reason,
        })
    };
    let interrupted = |path: &Path| {
        crate::io::cancelled().then(|| PlotError::Draw {
            path: path.to_path_buf(),
            message: "interrupted by a signal: not drawn".to_string(),
        })
    };
    if let Some(e) = interrupted(svg) {
        return Err(e);
    }
    // Both checked before either is drawn.
    let (staged_svg, staged_png) = (stage(svg)?, stage(png)?);
    draw_svg(staged_svg.temp_path())?;
    // Dropped uncommitted, the staged files are removed.
    if let Some(e) = interrupted(png) {
        return Err(e);
    }
    let mut canvas = raster::PngCanvas::new(SIZE);
    let draw_error = |message: String| PlotError::Draw {
        path: png.to_path_buf(),
        message,
    };
    let bitmap = canvas.backend().map_err(|e| draw_error(e.to_string()))?;
    draw_png(bitmap)?;
    canvas.write(staged_png.temp_path()).map_err(draw_error)?;
    commit(staged_svg, svg)?;
    commit(staged_png, png)
}

/// The figure of one step's SVG as text, without touching the disk (the log reader's
/// fuzz target draws with it).
pub fn svg_text(plan: &Plan, s: &StepSeries, info: Option<StepInfo>) -> Result<String, PlotError> {
    register_fonts();
    let figure = Figure::of_runs(plan, &[(s, info)]);
    let mut text = String::new();
    render(
        Path::new("memory.svg"),
        &figure,
        SVGBackend::with_string(&mut text, SIZE).into_drawing_area(),
    )?;
    Ok(text)
}

pub(crate) fn register_fonts() {
    static FONTS: Once = Once::new();
    FONTS.call_once(|| {
        // The bundled fonts are valid TrueType files: these cannot fail.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// One line of a panel: a stretch of points per run of the step.
struct Line {
    label: String,
    color: RGBColor,
    dashed: bool,
    runs: Vec<Vec<(f64, f64)>>,
}

/// One chart of the figure: a title, the unit of its y axis and its lines.
struct Panel {
    title: String,
    unit: &'static str,
    lines: Vec<Line>,
    /// Keep 0 inside the y range (magnitudes such as the tilt).
    from_zero: bool,
}

/// Everything drawn for one step, computed before any backend is touched.
struct Figure {
    header: Vec<String>,
    time: (f64, f64),
    /// Each run's moving phase.
    moving: Vec<(f64, f64)>,
    stop: Option<f64>,
    panels: Vec<Panel>,
}

const BLUE_: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const GREEN_: RGBColor = RGBColor(44, 160, 44);
const RED_: RGBColor = RGBColor(214, 39, 40);
const PURPLE: RGBColor = RGBColor(148, 103, 189);
const BROWN: RGBColor = RGBColor(140, 86, 75);
const GREY: RGBColor = RGBColor(90, 90, 90);
const AXES: [&str; 3] = ["x", "y", "z"];
const AXIS_COLORS: [RGBColor; 3] = [RED_, GREEN_, PURPLE];
const JOINT_COLORS: [RGBColor; 7] = [BLUE_, ORANGE, GREEN_, RED_, PURPLE, BROWN, RGBColor(227, 119, 194)];

impl Figure {
    /// The figure of the runs of one script line (`runs` is not empty; one, unless the
    /// line is repeated).
    fn of_runs(plan: &Plan, runs: &[(&StepSeries, Option<StepInfo>)]) -> Figure {
        // The runs that kept their rows (the first always does): the others are counted.
        let series: Vec<&StepSeries> = runs.iter().map(|(s, _)| *s).filter(|s| s.rows_kept).collect();
        let (first, info) = runs[0];
        let mut header = header(plan, first, info);
        if runs.len() > 1 {
            let drawn = runs.iter().filter(|(s, _)| s.rows_kept).count();
            let which = if drawn == runs.len() {
                "all drawn".to_string()
            } else {
                format!(
                    "the first {drawn} drawn (a plot keeps the ticks of at most {} runs)",
                    super::series::MAX_RUNS_KEPT
                )
            };
            header.insert(
                1,
                format!(
                    "this line ran {} times, {which}; the figures below are its first run's",
                    runs.len()
                ),
            );
        }
        Figure {
            header,
            time: time_axis(&series),
            moving: series.iter().filter_map(|s| s.moving_phase()).collect(),
            stop: series.iter().find_map(|s| s.stop.as_ref().map(|st| st.time)),
            panels: vec![
                force_panel(&series),
                moment_panel(&series),
                tilt_panel(&series),
                command_panel(&series),
                torque_panel(&series),
            ],
        }
    }
}

/// The runs' time span; after a stop a little more, so that the stop's line shows.
fn time_axis(runs: &[&StepSeries]) -> (f64, f64) {
    let start = runs.iter().map(|s| s.start).fold(f64::INFINITY, f64::min);
    let end = runs.iter().map(|s| s.end).fold(f64::NEG_INFINITY, f64::max);
    let stopped = runs.iter().any(|s| s.stop.is_some());
    let (lo, hi) = crate::number::axis_range([start, end], false, 0.0);
    let (lo, hi) = if start.is_finite() && end > start && hi - lo >= 1e-3 {
        (lo, hi)
    } else {
        (lo, hi.max(lo + 1e-3))
    };
    let pad = if stopped { 0.015 * (hi - lo) } else { 0.0 };
    (lo, hi + pad)
}

/// Title, the step's settings, and the figures of its moving phase (which the run summary
/// reports too).
pub fn header(plan: &Plan, s: &StepSeries, info: Option<StepInfo>) -> Vec<String> {
    let mut lines = vec![format!(
        "{} — step {}: {} (line {})",
        plan.task,
        s.step + 1,
        s.command,
        s.source.line
    )];
    if let Some(m) = info {
        lines.push(format!(
            "{} · policy {} · {} · normal force target {:.1} N",
            plan.source,
            m.policy.name(),
            if m.speed > 0.0 {
                format!("speed {}", m.speed_unit.show(m.speed))
            } else {
                "holding still (no path)".to_string()
            },
            Num(m.target)
        ));
    }
    match (s.moving_phase(), s.rms_force_error(), s.peak_tilt()) {
        (Some((a, b)), Some(rms), Some(tilt)) => {
            let target = info.map_or(0.0, |m| m.target).max(1e-9);
            // A `hold` has no path: its measured phase is the holding.
            let phase = if info.is_some_and(|m| m.speed == 0.0) {
                "holding"
            } else {
                "moving"
            };
            lines.push(format!(
                "{phase} phase (shaded, {:.3} s, {} ticks): RMS force error {:.3} N ({:.1} %), peak tilt {:.3}°",
                Num(b - a),
                s.stats.counted,
                Num(rms),
                Num(100.0 * rms / target),
                Num(tilt.to_degrees())
            ));
        }
        _ => lines.push("the step stopped before it moved: no moving phase".to_string()),
    }
    if let Some(stop) = &s.stop {
        lines.push(format!("PROTECTIVE STOP (red line): {}", stop.text));
    }
    lines
}

fn force_panel(runs: &[&StepSeries]) -> Panel {
    let s = runs[0];
    let mut lines = Vec::new();
    for i in (0..3).filter(|&i| s.switching.s_f[i] == 1) {
        lines.push(line(runs, format!("F{} measured", AXES[i]), BLUE_, false, |r| {
            r.applied[i]
        }));
        lines.push(line(runs, format!("F{} target", AXES[i]), GREY, true, |r| r.target[i]));
    }
    Panel {
        title: "Normal force on the force-controlled axes (task frame)".into(),
        unit: "force (N)",
        lines,
        from_zero: false,
    }
}

fn moment_panel(runs: &[&StepSeries]) -> Panel {
    let s = runs[0];
    let mut lines: Vec<Line> = (0..3)
        .map(|i| {
            line(runs, format!("M{} measured", AXES[i]), AXIS_COLORS[i], false, |r| {
                r.applied[3 + i]
            })
        })
        .collect();
    for i in (0..3).filter(|&i| s.switching.s_m[i] == 1) {
        lines.push(line(runs, format!("M{} target", AXES[i]), AXIS_COLORS[i], true, |r| {
            r.target[3 + i]
        }));
    }
    Panel {
        title: "Moments about the TCP (task frame)".into(),
        unit: "moment (N·m)",
        lines,
        from_zero: false,
    }
}

fn tilt_panel(runs: &[&StepSeries]) -> Panel {
    let s = runs[0];
    let mut lines = vec![line(runs, "tilt".into(), ORANGE, false, |r| r.tilt.to_degrees())];
    let peak = runs
        .iter()
        .flat_map(|s| s.rows.iter().map(|r| r.tilt))
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    let mut title = "Tilt of the tool face against the surface".to_string();
    if let Some(limit) = s.limits.map(|l| l.tilt) {
        title.push_str(&format!(" (limit {:.1}°)", Num(limit.to_degrees())));
        // The limit line only where the tilt comes near it: else it squashes the curve.
        if peak > 0.4 * limit {
            let (a, b) = time_axis(runs);
            lines.push(Line {
                label: "tilt limit".into(),
                color: RED_,
                dashed: true,
                runs: vec![vec![(a, limit.to_degrees()), (b, limit.to_degrees())]],
            });
        }
    }
    Panel {
        title,
        unit: "tilt (°)",
        lines,
        from_zero: true,
    }
}

fn command_panel(runs: &[&StepSeries]) -> Panel {
    let s = runs[0];
    let lines = (0..3)
        .filter(|&i| s.switching.s_f[i] == 1)
        .map(|i| {
            line(runs, format!("S·F_fm {}", AXES[i]), BLUE_, false, |r| {
                r.force_command[i]
            })
        })
        .collect();
    Panel {
        title: "Control input: the force loop's command S·F_fm on the force axes".into(),
        unit: "force (N)",
        lines,
        from_zero: false,
    }
}

fn torque_panel(runs: &[&StepSeries]) -> Panel {
    let s = runs[0];
    let lines = (0..s.dof.min(JOINT_COLORS.len()))
        .map(|j| line(runs, format!("τ{}", j + 1), JOINT_COLORS[j], false, |r| r.tau[j]))
        .collect();
    Panel {
        title: "Control input: joint torques".into(),
        unit: "torque (N·m)",
        lines,
        from_zero: false,
    }
}

fn line(runs: &[&StepSeries], label: String, color: RGBColor, dashed: bool, value: impl Fn(&Row) -> f64) -> Line {
    // The runs share the line's budget of points (each keeps its minimum and maximum).
    let budget = (MAX_POINTS / runs.len().max(1)).max(2);
    Line {
        label,
        color,
        dashed,
        runs: runs.iter().map(|s| decimate(&s.rows, budget, &value)).collect(),
    }
}

/// At most `budget` points: each bucket of rows gives its minimum and its maximum, in
/// time order, so spikes and the peak survive; non-finite values are left out.
fn decimate(rows: &[Row], budget: usize, value: &impl Fn(&Row) -> f64) -> Vec<(f64, f64)> {
    let bucket = rows.len().div_ceil((budget / 2).max(1)).max(1);
    if bucket <= 2 {
        return rows
            .iter()
            .map(|r| (r.time, value(r)))
            .filter(|p| p.1.is_finite())
            .collect();
    }
    let mut out = Vec::with_capacity(MAX_POINTS);
    for chunk in rows.chunks(bucket) {
        let v = |r: &&Row| value(r);
        // A NaN would be every bucket's maximum: only finite values compete.
        let finite = || chunk.iter().filter(|r| value(r).is_finite());
        let lo = finite().min_by(|a, b| v(a).total_cmp(&v(b)));
        let hi = finite().max_by(|a, b| v(a).total_cmp(&v(b)));
        if let (Some(lo), Some(hi)) = (lo, hi) {
            let (first, second) = if lo.time <= hi.time { (lo, hi) } else { (hi, lo) };
            out.push((first.time, value(first)));
            out.push((second.time, value(second)));
        }
    }
    out
}

/// The corner of the chart where the fewest points lie, for the legend (upper right when
/// all are equal).
fn legend_corner(p: &Panel, (t0, t1): (f64, f64), (lo, hi): (f64, f64)) -> SeriesLabelPosition {
    let (w, h) = (0.25 * (t1 - t0), 0.35 * (hi - lo));
    let corners = [
        (SeriesLabelPosition::UpperRight, t1 - w, t1, hi - h, hi),
        (SeriesLabelPosition::UpperLeft, t0, t0 + w, hi - h, hi),
        (SeriesLabelPosition::LowerRight, t1 - w, t1, lo, lo + h),
        (SeriesLabelPosition::LowerLeft, t0, t0 + w, lo, lo + h),
    ];
    let count = |&(_, a, b, c, d): &(SeriesLabelPosition, f64, f64, f64, f64)| {
        p.lines
            .iter()
            .flat_map(|l| l.runs.iter().flatten())
            .filter(|(t, v)| (a..=b).contains(t) && (c..=d).contains(v))
            .count()
    };
    let best = corners.iter().min_by_key(|c| count(c)).map(|c| c.0.clone());
    best.unwrap_or(SeriesLabelPosition::UpperRight)
}

/// A tick label with as many decimals as the tick spacing (about `step`) needs, and no
/// "-0.0" ([`crate::number::Num`]: scientific for huge values).
fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step.is_finite() && step > 0.0 {
        (-step.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        0
    };
    format!("{:.decimals$}", Num(v))
}

/// The y range of a panel with a margin; a flat signal gets a visible band
/// ([`crate::number::axis_range`]: finite whatever the values).
fn y_range(p: &Panel) -> (f64, f64) {
    let values = p.lines.iter().flat_map(|l| l.runs.iter().flatten().map(|q| q.1));
    crate::number::axis_range(values, p.from_zero, 0.08)
}

fn render<DB: DrawingBackend>(path: &Path, f: &Figure, root: DrawingArea<DB, Shift>) -> Result<(), PlotError> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Draw {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    draw(f, &root).map_err(err)?;
    root.present().map_err(err)
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(f: &Figure, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(HEADER);
    for (i, text) in f.header.iter().enumerate() {
        let style = if i == 0 {
            (FONT, 26, FontStyle::Bold).into_font().color(&BLACK)
        } else if text.starts_with("PROTECTIVE STOP") {
            (FONT, 17, FontStyle::Bold).into_font().color(&RED_)
        } else {
            (FONT, 17).into_font().color(&BLACK)
        };
        let y = if i == 0 { 10 } else { 22 + 21 * i as i32 };
        header.draw_text(text, &style, (24, y))?;
    }
    let areas = body.split_evenly((f.panels.len(), 1));
    for (i, (p, area)) in f.panels.iter().zip(&areas).enumerate() {
        draw_panel(f, p, area, i + 1 == f.panels.len())?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(f: &Figure, p: &Panel, area: &DrawingArea<DB, Shift>, last: bool) -> DrawResult<DB> {
    let (lo, hi) = y_range(p);
    let mut chart = ChartBuilder::on(area)
        .margin_left(16)
        .margin_right(24)
        .margin_top(6)
        .caption(&p.title, (FONT, 18, FontStyle::Bold))
        .x_label_area_size(if last { 48 } else { 26 })
        .y_label_area_size(78)
        .build_cartesian_2d(f.time.0..f.time.1, lo..hi)?;
    let (y_step, x_step) = ((hi - lo) / Y_LABELS as f64, (f.time.1 - f.time.0) / X_LABELS as f64);
    let y_label = |v: &f64| tick_label(*v, y_step);
    let x_label = |v: &f64| tick_label(*v, x_step);
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(p.unit)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .x_labels(X_LABELS)
        .y_labels(Y_LABELS)
        .y_label_formatter(&y_label)
        .x_label_formatter(&x_label);
    if last {
        mesh.x_desc("run time t (s)");
    }
    mesh.draw()?;
    for &(a, b) in &f.moving {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(a, lo), (b, hi)],
            RGBColor(70, 130, 220).mix(0.10).filled(),
        )))?;
    }
    for l in &p.lines {
        let style = l.color.stroke_width(2);
        // The later runs unlabelled, then the first with the legend's label.
        for run in l.runs.iter().skip(1) {
            if l.dashed {
                chart.draw_series(DashedLineSeries::new(run.iter().copied(), 8, 5, style))?;
            } else {
                chart.draw_series(LineSeries::new(run.iter().copied(), style))?;
            }
        }
        let first = l.runs.first().map_or(&[][..], Vec::as_slice);
        let anno = if l.dashed {
            chart.draw_series(DashedLineSeries::new(first.iter().copied(), 8, 5, style))?
        } else {
            chart.draw_series(LineSeries::new(first.iter().copied(), style))?
        };
        let (color, dashed) = (l.color, l.dashed);
        anno.label(l.label.as_str()).legend(move |(x, y)| {
            let style = color.stroke_width(3);
            // A dashed line's sample is dashed too: two strokes with a gap.
            let (first, gap) = if dashed { (9, 13) } else { (22, 22) };
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (first, 0)], style)
                + PathElement::new(vec![(gap, 0), (22, 0)], style)
        });
    }
    if let Some(t) = f.stop {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(t, lo), (t, hi)],
            RED_.stroke_width(2),
        )))?;
    }
    chart
        .configure_series_labels()
        .position(legend_corner(p, f.time, (lo, hi)))
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .draw()
}
