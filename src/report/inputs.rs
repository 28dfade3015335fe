//! Reading the report's inputs: DEM condition directories (`summary.json` through the
//! adhesion module's loader, plus `impacts_top.csv` and `snapshots.csv`), the sweep's
//! condition table, and the adhesion artifacts. Every missing file is reported with the
//! command that produces it.

use crate::adhesion::summary::LoadedSummary;
use crate::process::impact_histogram::{self, ImpactHistogram};
use crate::process::summary_schema::{ConditionOut, RunOut, SubstrateOut, Summary};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// Where the report reads its DEM runs: the paper's cross, one directory per law.
pub const DEM_DIR: &str = "data/dem/paper-cross";
/// The command that writes [`DEM_DIR`].
pub const SWEEP_CMD: &str = "bic sweep data/conditions/paper_table2.csv --out data/dem/paper-cross";
/// The command that writes `models/*.json`.
pub const FIT_CMD: &str = "bic fit";
/// The sweep's condition table.
pub const TABLE_PATH: &str = "data/conditions/paper_table2.csv";
/// Where the report reads the substrate maps: `<law>/<condition>/substrate_map.csv`.
pub const SUBSTRATE_DIR: &str = "data/dem/substrate";
/// The run `substrate_map.png` draws (5 mm, 125 balls, default protocol).
pub const SUBSTRATE_RUN: &str = "data/dem/substrate/hertz/d5_n125";
/// The command that writes [`SUBSTRATE_RUN`].
pub const SUBSTRATE_CMD: &str =
    "bic simulate --d 5 --balls 125 --out data/dem/substrate/hertz/d5_n125";
/// Where the report reads the step-size convergence study:
/// `<law>/<condition>_spc<N>_seed<S>/summary.json`.
pub const CONVERGENCE_DIR: &str = "data/dem/convergence";
/// The script that writes [`CONVERGENCE_DIR`].
pub const CONVERGENCE_CMD: &str = "bench/convergence/run.sh";
/// Contact laws the sweep is expected to cover.
pub const EXPECTED_LAWS: [&str; 2] = ["hertz", "linear"];

/// One simulated condition: its directory and summary.
#[derive(Clone, Debug)]
pub struct Run {
    /// Directory holding `summary.json`.
    pub dir: PathBuf,
    /// The directory relative to the repository root (for footers), `/`-separated.
    pub rel: String,
    pub loaded: LoadedSummary,
}

impl Run {
    pub fn law(&self) -> &str {
        self.loaded.summary.condition.law.name()
    }
    /// The summary's `run` block.
    pub fn run(&self) -> &RunOut {
        &self.loaded.summary.run
    }
    /// Chamber radius, m.
    pub fn radius_m(&self) -> f64 {
        self.loaded.summary.condition.chamber_radius_m
    }
    /// Chamber height, m.
    pub fn height_m(&self) -> f64 {
        self.loaded.summary.condition.chamber_height_m
    }
    pub fn area(&self) -> &str {
        self.loaded.summary.condition.area_definition.name()
    }
    pub fn d_mm(&self) -> f64 {
        self.loaded.summary.condition.d_mm
    }
    pub fn balls(&self) -> usize {
        self.loaded.summary.condition.balls
    }
    pub fn ff(&self) -> f64 {
        self.loaded.summary.condition.ff
    }
    /// Directory name (e.g. `d5_n125`), for short references only.
    pub fn name(&self) -> String {
        self.dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
    /// Condition in words: `d = 5 mm, 125 balls, ff = 18.7 %`.
    pub fn label(&self) -> String {
        format!(
            "d = {} mm, {} ball{}, ff = {:.1} %",
            super::style::fmt_num(self.d_mm()),
            self.balls(),
            if self.balls() == 1 { "" } else { "s" },
            self.ff() * 100.0
        )
    }
    /// `rel/file`.
    pub fn file(&self, name: &str) -> String {
        format!("{}/{name}", self.rel)
    }
    pub fn summary_file(&self) -> String {
        self.file("summary.json")
    }
}

/// All DEM conditions under `data/dem/paper-cross`, sorted by law, d, balls.
#[derive(Clone, Debug)]
pub struct Dem {
    pub runs: Vec<Run>,
}

/// `path` relative to `root`, `/`-separated (or as given when outside root).
pub fn rel_path(root: &Path, path: &Path) -> String {
    let p = path.strip_prefix(root).unwrap_or(path);
    p.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// Load every `summary.json` under `root/data/dem/paper-cross`.
pub fn load_dem(root: &Path) -> Result<Dem> {
    let dir = root.join(DEM_DIR);
    if !dir.is_dir() {
        bail!(
            "{} not found (DEM results: data/dem/paper-cross/<law>/<condition>/summary.json): run `{SWEEP_CMD}` to produce it",
            dir.display()
        );
    }
    let runs = load_runs(root, DEM_DIR).with_context(|| {
        format!("reading DEM results under {DEM_DIR} (written by `{SWEEP_CMD}`)")
    })?;
    Ok(Dem { runs })
}

/// Every run (`summary.json`) under `root/rel`, sorted by law, d, balls, directory.
pub fn load_runs(root: &Path, rel: &str) -> Result<Vec<Run>> {
    let loaded = crate::adhesion::load_summaries(&root.join(rel))?;
    let mut runs: Vec<Run> = loaded
        .into_iter()
        .map(|l| {
            let d = l.path.parent().map(Path::to_path_buf).unwrap_or_default();
            Run {
                rel: rel_path(root, &d),
                dir: d,
                loaded: l,
            }
        })
        .collect();
    runs.sort_by(|a, b| {
        a.law()
            .cmp(b.law())
            .then(a.d_mm().total_cmp(&b.d_mm()))
            .then(a.balls().cmp(&b.balls()))
            .then(a.rel.cmp(&b.rel))
    });
    Ok(runs)
}

/// The decision design's runs (issue 20, `bench/design/run.sh`): `<law>/<row>/`, three
/// seeds per condition.
pub const DESIGN_DIR: &str = "data/dem/design";
/// The command that fills [`DESIGN_DIR`] (resumable, in the background).
pub const DESIGN_CMD: &str = "bench/design/run.sh";
/// The timed sweep of the paper's cross, the only one holding the 1 mm run:
/// `<law>/<condition>/`.
pub const TIMED_SWEEP_DIR: &str = "data/dem/timed-sweep";

/// Every run under `root/rel`, or none when the folder is absent.
pub fn load_runs_if_any(root: &Path, rel: &str) -> Result<Vec<Run>> {
    if !root.join(rel).is_dir() {
        return Ok(vec![]);
    }
    load_runs(root, rel)
}

/// Runs grouped by condition (same d and ball count: the seeds of one node), in the
/// order of their first run.
pub fn group_by_condition<'a>(runs: impl IntoIterator<Item = &'a Run>) -> Vec<Vec<&'a Run>> {
    let mut groups: Vec<Vec<&Run>> = vec![];
    for r in runs {
        match groups
            .iter_mut()
            .find(|g| g[0].balls() == r.balls() && g[0].d_mm() == r.d_mm())
        {
            Some(g) => g.push(r),
            None => groups.push(vec![r]),
        }
    }
    groups
}

/// Folders whose runs stand in for, or add seeds to, the paper's cross in the
/// distribution charts when they carry an impact histogram: extra seeds, and reruns of
/// committed runs whose per-impact tables were not kept (data/dem/PROVENANCE.md).
pub const EXTRA_HIST_DIRS: [&str; 2] = ["data/dem/seeds", RERUN_DIR];
/// Reruns (same protocol, a later engine) of committed runs whose per-impact tables were
/// not kept, for their compact histograms: `<law>/<row>/`.
pub const RERUN_DIR: &str = "data/dem/reruns";

/// The command that (re)builds a run's compact impact histogram from its
/// `impacts_top.csv`.
pub fn histogram_cmd(rel: &str) -> String {
    format!("bic report --histograms {rel}")
}

/// A run's `impact_histogram_top.csv` (bins checked against the charts').
pub fn load_histogram(run: &Run) -> Result<ImpactHistogram> {
    let file = impact_histogram::FILE;
    let p = run.dir.join(file);
    let cmd = histogram_cmd(&run.rel);
    if !p.is_file() {
        bail!(
            "{} not found: run `{cmd}` (from the run's impacts_top.csv) or rerun the run with this bic",
            run.file(file)
        );
    }
    Ok(impact_histogram::read(&p, &run.file(file), &cmd)?)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Which series of the paper's cross a condition belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeriesKind {
    /// d = 5 mm, ff varied.
    Ff,
    /// ff = 19 %, d varied.
    D,
}

impl SeriesKind {
    /// Does (d, ff) lie on this series? The ff series is d = 5 mm (within 1 %), the d
    /// series ff = 0.19 within 8 % (whole-ball rounding of "50 g" moves ff to 0.201 for
    /// 5 balls of 15 mm and 0.187 for 1 ball of 25 mm).
    pub fn contains(self, d_mm: f64, ff: f64) -> bool {
        match self {
            SeriesKind::Ff => rel(d_mm, 5.0) <= 0.01,
            SeriesKind::D => rel(ff, 0.19) <= 0.08,
        }
    }
    pub fn tag(self) -> &'static str {
        match self {
            SeriesKind::Ff => "ff",
            SeriesKind::D => "d",
        }
    }
}

impl Dem {
    /// Laws present, sorted.
    pub fn laws(&self) -> Vec<String> {
        let mut v: Vec<String> = self.runs.iter().map(|r| r.law().to_string()).collect();
        v.dedup();
        v
    }

    /// Conditions of one series and law, ordered along the series.
    pub fn series(&self, kind: SeriesKind, law: &str) -> Vec<&Run> {
        let mut v: Vec<&Run> = self
            .runs
            .iter()
            .filter(|r| r.law() == law && kind.contains(r.d_mm(), r.ff()))
            .collect();
        match kind {
            SeriesKind::Ff => v.sort_by(|a, b| a.ff().total_cmp(&b.ff())),
            SeriesKind::D => v.sort_by(|a, b| a.d_mm().total_cmp(&b.d_mm())),
        }
        v
    }

    /// The run at (d, balls), preferring laws in the order given.
    pub fn find(&self, d_mm: f64, balls: usize, laws: &[&str]) -> Option<&Run> {
        laws.iter().find_map(|law| {
            self.runs
                .iter()
                .find(|r| r.law() == *law && r.balls() == balls && rel(r.d_mm(), d_mm) < 1e-6)
        })
    }
}

/// One row of the sweep's condition table.
#[derive(Clone, Debug, PartialEq)]
pub struct Planned {
    pub name: String,
    pub series: String,
    pub d_mm: f64,
    pub balls: Option<usize>,
}

/// The sweep's planned conditions (`data/conditions/paper_table2.csv`); empty when the
/// table is absent or unreadable (it only feeds the "missing" notes).
pub fn planned(root: &Path) -> Vec<Planned> {
    let Ok(mut rdr) = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .flexible(true)
        .from_path(root.join(TABLE_PATH))
    else {
        return vec![];
    };
    let Ok(h) = rdr.headers().cloned() else {
        return vec![];
    };
    let col = |n: &str| h.iter().position(|c| c.trim() == n);
    let (Some(cn), Some(cs), Some(cd), cb) =
        (col("name"), col("series"), col("d_mm"), col("balls"))
    else {
        return vec![];
    };
    rdr.records()
        .filter_map(|r| r.ok())
        .filter_map(|r| {
            Some(Planned {
                name: r.get(cn)?.trim().to_string(),
                series: r.get(cs)?.trim().to_string(),
                d_mm: r.get(cd)?.trim().parse().ok()?,
                balls: cb
                    .and_then(|c| r.get(c))
                    .and_then(|b| b.trim().parse().ok()),
            })
        })
        .collect()
}

/// What one series lacks against the condition table: `missing` = an expected law with no
/// data at all (a missing input, the footer's `Missing:` line); `not_simulated` = planned
/// conditions without a run, per law (a fact about the design, a footer note).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SeriesGaps {
    pub missing: Vec<String>,
    pub not_simulated: Vec<String>,
}

impl SeriesGaps {
    /// The footer note of the planned conditions not simulated (None: all simulated).
    pub fn note(&self) -> Option<String> {
        (!self.not_simulated.is_empty()).then(|| {
            format!(
                "Planned in {TABLE_PATH}, not simulated: {}",
                self.not_simulated.join("; ")
            )
        })
    }
}

/// The gaps of one series, per expected law.
pub fn series_gaps(root: &Path, dem: &Dem, kind: SeriesKind) -> SeriesGaps {
    let plan: Vec<Planned> = planned(root)
        .into_iter()
        .filter(|p| p.series.split('+').any(|s| s == kind.tag()))
        .collect();
    let laws = dem.laws();
    let mut out = SeriesGaps::default();
    for law in EXPECTED_LAWS {
        if !laws.iter().any(|l| l == law) {
            out.missing
                .push(format!("{law} law: no data (data/dem/paper-cross/{law})"));
            continue;
        }
        let lacking: Vec<&str> = plan
            .iter()
            .filter(|p| {
                !dem.runs.iter().any(|r| {
                    r.law() == law
                        && rel(r.d_mm(), p.d_mm) < 1e-6
                        && p.balls.is_none_or(|b| b == r.balls())
                })
            })
            .map(|p| p.name.as_str())
            .collect();
        if !lacking.is_empty() {
            out.not_simulated
                .push(format!("{law} {}", lacking.join(", ")));
        }
    }
    out
}

fn missing_file(file: &str) -> String {
    format!("{file} not found: run `{SWEEP_CMD}` to produce it (the sweep writes it beside summary.json)")
}

/// Read named numeric columns of a CSV (comment lines `#`); errors name file and line.
pub fn read_columns(path: &Path, shown: &str, cols: &[&str]) -> Result<Vec<Vec<f64>>> {
    if !path.is_file() {
        bail!(missing_file(shown));
    }
    read_columns_made_by(path, shown, cols, SWEEP_CMD)
}

/// [`read_columns`] of a file `cmd` writes (named in the errors).
fn read_columns_made_by(
    path: &Path,
    shown: &str,
    cols: &[&str],
    cmd: &str,
) -> Result<Vec<Vec<f64>>> {
    if !path.is_file() {
        bail!("{shown} not found: run `{cmd}` to produce it");
    }
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .with_context(|| format!("cannot read {shown}"))?;
    let h = rdr
        .headers()
        .with_context(|| format!("{shown}: cannot read the header row"))?
        .clone();
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| {
            h.iter().position(|x| x.trim() == *c).with_context(|| {
                format!(
                    "{shown}: no column `{c}` (has: {}); rerun `{cmd}` with this bic",
                    h.iter().collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect::<Result<_>>()?;
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.with_context(|| format!("{shown}: malformed row"))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let row = idx
            .iter()
            .zip(cols)
            .map(|(&i, c)| {
                let s = rec.get(i).unwrap_or("").trim();
                s.parse::<f64>()
                    .with_context(|| format!("{shown} line {line}: `{c}` = {s:?} is not a number"))
            })
            .collect::<Result<Vec<f64>>>()?;
        out.push(row);
    }
    Ok(out)
}

/// Ball positions at one phase of the last cycle (chamber frame) and the chamber's lab
/// displacement.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub time_s: f64,
    pub phase: f64,
    pub chamber_z_m: f64,
    /// (x, y, z) per ball, m.
    pub balls: Vec<(f64, f64, f64)>,
}

/// `snapshots.csv` of a run, grouped by time (sorted).
pub fn load_snapshots(run: &Run) -> Result<Vec<Snapshot>> {
    let rows = read_columns(
        &run.dir.join("snapshots.csv"),
        &run.file("snapshots.csv"),
        &crate::process::output::SNAPSHOT_COLUMNS,
    )?;
    let mut out: Vec<Snapshot> = Vec::new();
    for r in rows {
        let same = out
            .last()
            .is_some_and(|s| s.time_s == r[0] && s.phase == r[1]);
        if !same {
            out.push(Snapshot {
                time_s: r[0],
                phase: r[1],
                chamber_z_m: r[2],
                balls: vec![],
            });
        }
        if let Some(s) = out.last_mut() {
            s.balls.push((r[4], r[5], r[6]));
        }
    }
    out.sort_by(|a, b| {
        a.time_s
            .total_cmp(&b.time_s)
            .then(a.phase.total_cmp(&b.phase))
    });
    if out.is_empty() {
        bail!(
            "{} has no rows: rerun `{SWEEP_CMD}`",
            run.file("snapshots.csv")
        );
    }
    Ok(out)
}

/// One bin of `substrate_map.csv` (the columns the report draws).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubstrateBin {
    pub r_inner_m: f64,
    pub r_outer_m: f64,
    pub theta_lo_rad: f64,
    pub theta_hi_rad: f64,
    pub ring: usize,
    pub sector: usize,
    pub impacts: usize,
    /// Impact density, impacts per second per m^2.
    pub onsets_per_m2_per_s: f64,
    /// Mean per-impact peak stress, MPa (0 for an empty bin).
    pub stress_peak_mean_mpa: f64,
    /// Rate at which a point of the bin is hit above the coverage threshold (1/s);
    /// None in maps from before the coverage time.
    pub coverage_rate_per_s: Option<f64>,
}

/// A run's substrate map: its bins and `summary.json`'s blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct Substrate {
    /// The run directory relative to the repository root, `/`-separated.
    pub rel: String,
    pub condition: ConditionOut,
    pub run: RunOut,
    pub summary: SubstrateOut,
    pub bins: Vec<SubstrateBin>,
}

impl Substrate {
    /// `rel/file`.
    pub fn file(&self, name: &str) -> String {
        format!("{}/{name}", self.rel)
    }
}

/// `substrate_map.csv` and `summary.json` of `root/rel` (written by `cmd`); a missing
/// file is named with the command.
pub fn load_substrate(root: &Path, rel: &str, cmd: &str) -> Result<Substrate> {
    let dir = root.join(rel);
    let shown = format!("{rel}/summary.json");
    let p = dir.join("summary.json");
    if !p.is_file() {
        bail!("{shown} not found: run `{cmd}` to produce it");
    }
    let bytes = std::fs::read(&p).with_context(|| format!("cannot read {shown}"))?;
    let raw: Summary = serde_json::from_slice(&bytes)
        .with_context(|| format!("{shown}: not a bic summary; rerun `{cmd}` with this bic"))?;
    let Some(summary) = raw.substrate else {
        bail!("{shown} has no `substrate` block (the map could not be made, see run.warnings): rerun `{cmd}`");
    };
    let csv_shown = format!("{rel}/substrate_map.csv");
    let cols = [
        "r_inner_m",
        "r_outer_m",
        "theta_lo_rad",
        "theta_hi_rad",
        "ring",
        "sector",
        "impacts",
        "onsets_per_m2_per_s",
        "stress_peak_mean_mpa",
    ];
    let rows = read_columns_made_by(&dir.join("substrate_map.csv"), &csv_shown, &cols, cmd)?;
    if rows.is_empty() {
        bail!("{csv_shown} has no rows: rerun `{cmd}`");
    }
    let rates = read_columns_made_by(
        &dir.join("substrate_map.csv"),
        &csv_shown,
        &["coverage_rate_per_s"],
        cmd,
    )
    .ok()
    .filter(|r| r.len() == rows.len());
    let bins = rows
        .into_iter()
        .enumerate()
        .map(|(i, r)| SubstrateBin {
            coverage_rate_per_s: rates.as_ref().map(|x| x[i][0]),
            r_inner_m: r[0],
            r_outer_m: r[1],
            theta_lo_rad: r[2],
            theta_hi_rad: r[3],
            ring: r[4] as usize,
            sector: r[5] as usize,
            impacts: r[6] as usize,
            onsets_per_m2_per_s: r[7],
            stress_peak_mean_mpa: r[8],
        })
        .collect();
    Ok(Substrate {
        rel: rel.to_string(),
        condition: raw.condition,
        run: raw.run,
        summary,
        bins,
    })
}
