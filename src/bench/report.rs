//! The sweep's outputs: the printed table, CSV, JSON, and merging cells run elsewhere.

use super::cell::{CellResult, Verdict};
use super::grid::{friction_name, loop_name, mismatch_label, policy_label, scene_name, Cell};
use crate::number::Num;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Everything a sweep wrote, as `results.json` holds it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Results {
    /// The command that made these results.
    pub command: String,
    /// Worker threads and wall time of the sweep, s (not compared between runs).
    pub threads: usize,
    pub wall_time: f64,
    pub cells: Vec<CellResult>,
    /// The cells over their seeds (mean, range, verdict counts).
    #[serde(default)]
    pub aggregates: Vec<Aggregate>,
}

/// A group of cells that differ only by law, speed and seed: one printed table.
fn group_key(c: &Cell) -> String {
    format!(
        "{} · {} · {} force loop · {} friction · motion loop {}",
        scene_name(c.scene),
        mismatch_label(c.mismatch),
        loop_name(c.force_loop),
        friction_name(c.friction),
        c.motion_hz
            .map_or("default (6.2 Hz)".to_string(), |f| format!("{f} Hz")),
    )
}

fn short(v: Verdict) -> &'static str {
    match v {
        Verdict::Stable => "stable",
        Verdict::Oscillating => "OSCILL",
        Verdict::Diverged => "DIVERG",
        Verdict::Stopped => "STOP",
    }
}

/// Mean, minimum and maximum of a figure over the seeds that have it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
    /// How many seeds had the figure (a cell that stopped before its moving phase has none).
    pub n: usize,
}

impl Spread {
    pub fn of(values: impl Iterator<Item = Option<f64>>) -> Option<Spread> {
        let v: Vec<f64> = values.flatten().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        Some(Spread {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            n: v.len(),
        })
    }

    /// "0.28 (0.27–0.30)", or "0.28" when every seed gave the same to the digits shown.
    fn text(s: Option<Spread>, digits: usize) -> String {
        match s {
            None => "—".to_string(),
            Some(s) => {
                let (lo, hi) = (format!("{:.digits$}", Num(s.min)), format!("{:.digits$}", Num(s.max)));
                if lo == hi {
                    format!("{:.digits$}", Num(s.mean))
                } else {
                    format!("{:.digits$} ({lo}–{hi})", Num(s.mean))
                }
            }
        }
    }
}

/// One cell over its seeds: the figures' spread and how the seeds ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// The id of the cell without its seed (`-seedN`).
    pub id: String,
    /// The cell of its first seed.
    pub cell: Cell,
    pub seeds: Vec<u64>,
    /// Seeds whose wipe completed (not stopped, not diverged).
    pub completed: usize,
    /// Seeds per verdict and per amended verdict, in the order stable, oscillating, stopped,
    /// diverged.
    pub verdicts: [usize; 4],
    pub amended: [usize; 4],
    pub force_error_rms: Option<Spread>,
    pub peak_tilt_deg: Option<Spread>,
    /// Whether every completed seed reached 95 % of the nominal speed.
    pub reached_speed: bool,
}

const VERDICT_ORDER: [Verdict; 4] = [
    Verdict::Stable,
    Verdict::Oscillating,
    Verdict::Stopped,
    Verdict::Diverged,
];

fn count(vs: impl Iterator<Item = Verdict>) -> [usize; 4] {
    let mut c = [0; 4];
    for v in vs {
        if let Some(i) = VERDICT_ORDER.iter().position(|o| *o == v) {
            c[i] += 1;
        }
    }
    c
}

/// The id of a cell without its seed.
pub fn seedless_id(c: &Cell) -> String {
    Cell { seed: 0, ..*c }.id()
}

/// The cells grouped over their seeds, in the order of their first seed.
pub fn aggregate(cells: &[CellResult]) -> Vec<Aggregate> {
    let mut groups: Vec<(String, Vec<&CellResult>)> = Vec::new();
    for r in cells {
        let key = seedless_id(&r.cell);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    groups
        .into_iter()
        .map(|(id, rs)| {
            let completed = rs
                .iter()
                .filter(|r| !matches!(r.verdict, Verdict::Stopped | Verdict::Diverged))
                .count();
            Aggregate {
                id,
                cell: rs[0].cell,
                seeds: rs.iter().map(|r| r.cell.seed).collect(),
                completed,
                verdicts: count(rs.iter().map(|r| r.verdict)),
                amended: count(rs.iter().map(|r| r.amended)),
                force_error_rms: Spread::of(rs.iter().map(|r| r.force_error_rms)),
                peak_tilt_deg: Spread::of(rs.iter().map(|r| r.peak_tilt_deg)),
                reached_speed: rs
                    .iter()
                    .filter(|r| !matches!(r.verdict, Verdict::Stopped | Verdict::Diverged))
                    .all(|r| r.reached_speed),
            }
        })
        .collect()
}

/// "OSCILL" when every seed agrees, else "3 stable 2 STOP".
fn verdict_text(c: &[usize; 4]) -> String {
    let kinds: Vec<(usize, Verdict)> = c
        .iter()
        .zip(VERDICT_ORDER)
        .filter(|(n, _)| **n > 0)
        .map(|(n, v)| (*n, v))
        .collect();
    match kinds.as_slice() {
        [(_, v)] => short(*v).to_string(),
        _ => kinds
            .iter()
            .map(|(n, v)| format!("{n} {}", short(*v)))
            .collect::<Vec<_>>()
            .join(" "),
    }
}

/// "0.28 (0.27–0.30) / 0.6 (0.5–0.7) 5/5 OSCILL→stable": the figures' mean and range over
/// the seeds, the seeds completed, the verdict and the amended verdict where it differs.
pub fn entry(a: &Aggregate) -> String {
    let v = verdict_text(&a.verdicts);
    let am = verdict_text(&a.amended);
    let amended = if am == v {
        String::new()
    } else {
        format!("→{}", am.to_lowercase())
    };
    format!(
        "{} / {} {}/{} {v}{amended}{}",
        Spread::text(a.force_error_rms, 2),
        Spread::text(a.peak_tilt_deg, 1),
        a.completed,
        a.seeds.len(),
        if a.completed > 0 && !a.reached_speed { "*" } else { "" }
    )
}

const LEGEND: &str = "  entries: RMS force error N / peak tilt ° (mean over the seeds, min–max in brackets) seeds completed/seeds verdict [→ amended verdict where it differs] (* speed not reached)";

/// The printed tables: per group, a row per law and a column per speed, each entry the
/// cell over its seeds ([`entry`]).
pub fn table(cells: &[CellResult]) -> String {
    let aggregates = aggregate(cells);
    let mut groups: Vec<(String, Vec<&Aggregate>)> = Vec::new();
    for a in &aggregates {
        let key = group_key(&a.cell);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(a),
            None => groups.push((key, vec![a])),
        }
    }
    let mut out = String::new();
    for (key, rows) in groups {
        let mut speeds: Vec<f64> = rows.iter().map(|r| r.cell.speed).collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        let mut policies = Vec::new();
        for r in &rows {
            if !policies.contains(&r.cell.policy) {
                policies.push(r.cell.policy);
            }
        }
        let entries: Vec<Vec<String>> = policies
            .iter()
            .map(|p| {
                speeds
                    .iter()
                    .map(|s| {
                        rows.iter()
                            .find(|r| r.cell.policy == *p && r.cell.speed == *s)
                            .map_or(String::new(), |r| entry(r))
                    })
                    .collect()
            })
            .collect();
        let width = entries
            .iter()
            .flatten()
            .map(|e| e.chars().count())
            .max()
            .unwrap_or(0)
            .max(10)
            + 2;
        let label_width = policies
            .iter()
            .map(|p| policy_label(*p).chars().count())
            .max()
            .unwrap_or(0)
            .max(44);
        let _ = writeln!(out, "\n{key}\n{LEGEND}");
        let _ = write!(out, "  {:<label_width$}", "law");
        for s in &speeds {
            let _ = write!(out, "{:>width$}", format!("{:.2} m/s", Num(*s)));
        }
        out.push('\n');
        for (p, row) in policies.iter().zip(&entries) {
            let _ = write!(out, "  {:<label_width$}", policy_label(*p));
            for e in row {
                let _ = write!(out, "{e:>width$}");
            }
            out.push('\n');
        }
    }
    out
}

/// One CSV row per cell, every figure in SI (tilt in degrees), empty where undefined.
pub fn write_csv(path: &Path, cells: &[CellResult]) -> Result<(), String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = [
        "id",
        "scene",
        "policy",
        "speed",
        "mismatch",
        "force_loop",
        "friction",
        "motion_hz",
        "sensor",
        "model",
        "mu",
        "seed",
        "verdict",
        "oscillation_criteria",
        "amended_verdict",
        "amended_criteria",
        "stop",
        "stopped_in",
        "duration_s",
        "samples",
        "force_target_n",
        "force_error_rms_n",
        "force_error_max_n",
        "peak_tilt_deg",
        "contact_loss_fraction",
        "mx_rms_nm",
        "my_rms_nm",
        "mz_rms_nm",
        "torque_oscillation_nm",
        "cruise_torque_oscillation_nm",
        "force_oscillation_n",
        "moment_oscillation_nm",
        "peak_speed",
        "reached_speed",
    ];
    let io = |e: csv::Error| format!("cannot write `{}`: {e}", path.display());
    w.write_record(header).map_err(io)?;
    for r in cells {
        let c = &r.cell;
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| Num(x).to_string());
        w.write_record([
            r.id.clone(),
            scene_name(c.scene).to_string(),
            c.policy.name().to_string(),
            Num(c.speed).to_string(),
            super::grid::mismatch_name(c.mismatch).to_string(),
            loop_name(c.force_loop).to_string(),
            friction_name(c.friction).to_string(),
            opt(c.motion_hz),
            c.realism.sensor.to_string(),
            c.realism.model.to_string(),
            c.realism.friction.to_string(),
            c.seed.to_string(),
            r.verdict.name().to_string(),
            r.reasons.join("+"),
            r.amended.name().to_string(),
            r.amended_reasons.join("+"),
            r.stop.clone().unwrap_or_default(),
            r.stopped_in.clone().unwrap_or_default(),
            Num(r.duration).to_string(),
            r.samples.to_string(),
            Num(r.force_target).to_string(),
            opt(r.force_error_rms),
            opt(r.force_error_max),
            opt(r.peak_tilt_deg),
            opt(r.contact_loss_fraction),
            Num(r.probe.moment_rms[0]).to_string(),
            Num(r.probe.moment_rms[1]).to_string(),
            Num(r.probe.moment_rms[2]).to_string(),
            Num(r.probe.torque_oscillation).to_string(),
            Num(r.probe.cruise_torque_oscillation).to_string(),
            Num(r.probe.force_oscillation).to_string(),
            Num(r.probe.moment_oscillation).to_string(),
            Num(r.probe.peak_speed).to_string(),
            r.reached_speed.to_string(),
        ])
        .map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
    write_file(path, &bytes)
}

/// The bench's outputs go through the guarded write ([`crate::io`]): whole or not at all,
/// never over an input (a collected cell file); the bench owns its folder, so an earlier
/// output is replaced.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), String> {
    crate::io::write(path, bytes, crate::io::Overwrite::Replace)
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), String> {
    let json = serde_json::to_string_pretty(value).map_err(|e| format!("cannot serialise: {e}"))?;
    write_file(path, (json + "\n").as_bytes())
}

/// Cells `--collect` merges at most (the `beyond` suite has 448).
pub const MAX_CELLS: usize = 100_000;

/// What no run can give: a negative or non-finite duration or error, a tilt outside
/// 0–180°, a loss fraction outside 0–1, oscillation reasons on a verdict that is not
/// `oscillating`, a stop on a verdict that is neither `stopped` nor `diverged` (a tester's
/// edited cell with a force error of 1e308 and reasons on a `stable` verdict went into the
/// table).
fn plausible(r: &CellResult) -> Result<(), String> {
    let finite_positive = |what: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(format!("its {what} is {}", Num(v)))
        }
    };
    finite_positive("duration", r.duration)?;
    finite_positive("force target", r.force_target)?;
    for (what, v) in [
        ("RMS force error", r.force_error_rms),
        ("largest force error", r.force_error_max),
    ] {
        if let Some(v) = v {
            finite_positive(what, v)?;
            if v > 1e6 {
                return Err(format!("its {what} is {} N", Num(v)));
            }
        }
    }
    if let Some(t) = r.peak_tilt_deg {
        if !(0.0..=180.0).contains(&t) {
            return Err(format!("its peak tilt is {}°", Num(t)));
        }
    }
    if let Some(f) = r.contact_loss_fraction {
        if !(0.0..=1.0).contains(&f) {
            return Err(format!("its contact-loss fraction is {}", Num(f)));
        }
    }
    for (verdict, reasons) in [(r.verdict, &r.reasons), (r.amended, &r.amended_reasons)] {
        if verdict != Verdict::Oscillating && !reasons.is_empty() {
            return Err(format!(
                "it gives reasons ({}) for a verdict that is not `oscillating`",
                reasons.join(", ")
            ));
        }
    }
    if r.stop.is_some() && !matches!(r.verdict, Verdict::Stopped | Verdict::Diverged) {
        return Err("it names a stop for a verdict that is neither `stopped` nor `diverged`".into());
    }
    Ok(())
}

/// The results of cells run one by one (`--cell ID --out DIR` writes `DIR/cells/ID.json`),
/// in id order.
pub fn collect(dir: &Path) -> Result<Vec<CellResult>, String> {
    let cells_dir = dir.join("cells");
    let entries = std::fs::read_dir(&cells_dir).map_err(|e| format!("cannot read `{}`: {e}", cells_dir.display()))?;
    let mut paths: Vec<_> = entries
        .take(MAX_CELLS + 1)
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    if paths.len() > MAX_CELLS {
        return Err(format!(
            "`{}` has more than {MAX_CELLS} entries; the limit is {MAX_CELLS} cells",
            cells_dir.display()
        ));
    }
    paths.sort();
    let mut out = Vec::with_capacity(paths.len());
    // A cell counted twice would count its seed twice (a tester's copy of one cell's JSON
    // under another name was reported as 2/2 seeds).
    let mut seen: std::collections::HashMap<String, PathBuf> = std::collections::HashMap::new();
    for p in paths {
        let text = crate::io::read_text(&p, crate::io::Input::Cell)
            .map_err(|e| format!("cannot read `{}`: {e}", p.display()))?;
        let r: CellResult =
            serde_json::from_str(&text).map_err(|e| format!("`{}` is not a cell result: {e}", p.display()))?;
        // The id names files (scripts/ID.tact, cells/ID.trace): it must be the one the
        // cell's own settings give, never a path the file chose.
        if r.id != r.cell.id() {
            return Err(format!(
                "`{}` is not a cell result: its id {:?} is not its cell's id `{}`",
                p.display(),
                r.id,
                r.cell.id()
            ));
        }
        plausible(&r).map_err(|why| format!("`{}` is not a cell result: {why}", p.display()))?;
        if let Some(first) = seen.insert(r.id.clone(), p.clone()) {
            return Err(format!(
                "`{}` and `{}` hold the same cell `{}`: each cell once (keep `{}.json`)",
                first.display(),
                p.display(),
                r.id,
                r.id
            ));
        }
        out.push(r);
    }
    if out.is_empty() {
        return Err(format!("no cell results (`*.json`) in `{}`", cells_dir.display()));
    }
    Ok(out)
}
