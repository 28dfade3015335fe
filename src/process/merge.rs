//! `bic sweep merge` and `bic sweep status`: the rows of one or more sweep output folders
//! checked against their `sweep.json` and written as one table; the progress of each row.
//!
//! The merged files hold the deterministic part of every summary only: the wall-clock
//! fields [`WALL_CLOCK_FIELDS`] differ from run to run and from machine to machine, so they
//! are left out, and the same rows merged from a Slurm array and from a local sweep give
//! the same bytes (docs/scale-out.md).

use super::error::Error;
use super::rows::{
    lock_file, lock_held, protocol_diff, read_json, read_row_manifest, resolve_sweep_dir,
    row_protocol, short, summary_mismatch, RowEntry, RowFailure, SweepManifest, FAILED_FILE,
    ROW_FILE, STAGING_DIR, SWEEP_FILE,
};
use super::sweep::{read_checkpoint, row_condition, CHECKPOINT_FILE};
use crate::io::{atomic_write, write_json};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Fields of summary.json that measure the machine, not the process: left out of the
/// merged files (a dot path; the whole object for `run.stage_wall_s`).
pub const WALL_CLOCK_FIELDS: [&str; 4] = [
    "run.wall_time_s",
    "run.particle_steps_per_s",
    "run.threads",
    "run.stage_wall_s",
];
/// The merged table, one line per row, in the conditions file's order.
pub const MERGED_CSV: &str = "merged.csv";
/// The merged summaries (each without the wall-clock fields).
pub const MERGED_JSON: &str = "merged_summaries.json";

/// Remove the [`WALL_CLOCK_FIELDS`] from a summary.
pub fn deterministic_summary(v: &mut Value) {
    for f in WALL_CLOCK_FIELDS {
        let (obj, key) = f.rsplit_once('.').unwrap_or(("", f));
        let pointer: String = obj
            .split('.')
            .filter(|s| !s.is_empty())
            .map(|p| format!("/{p}"))
            .collect();
        if let Some(m) = v.pointer_mut(&pointer).and_then(Value::as_object_mut) {
            m.remove(key);
        }
    }
}

#[derive(serde::Serialize)]
struct MergedRow<'a> {
    index: usize,
    id: &'a str,
    name: &'a str,
    series: &'a str,
    summary: Value,
}

#[derive(serde::Serialize)]
struct Merged<'a> {
    format: u32,
    bic_version: &'a str,
    conditions: &'a str,
    conditions_sha256: &'a str,
    law: &'a str,
    left_out: &'a [&'a str],
    rows: Vec<MergedRow<'a>>,
}

/// What `merge` wrote.
#[derive(Clone, Debug)]
pub struct MergeOutcome {
    pub csv: PathBuf,
    pub json: PathBuf,
    pub rows: usize,
    pub law_dirs: Vec<PathBuf>,
    pub manifest: SweepManifest,
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&p, x, out);
            }
        }
        Value::Null => out.push((prefix.to_string(), String::new())),
        Value::String(s) => out.push((prefix.to_string(), s.clone())),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

fn row_label(e: &RowEntry) -> String {
    format!("row {} {:?} (id {})", e.index, e.name, e.id)
}

/// Check a complete row folder `dir` against the sweep's entry `e`; its summary without
/// the wall-clock fields, or the problems found.
fn check_row(m: &SweepManifest, e: &RowEntry, dir: &Path) -> Result<Value, Vec<String>> {
    let mut problems = Vec::new();
    let label = row_label(e);
    let rm = match read_row_manifest(dir) {
        Ok(Some(rm)) => rm,
        Ok(None) => {
            return Err(vec![format!(
                "{label}: {} has no {ROW_FILE} (a run folder from before row ids: run bic sweep over it once to check and adopt it)",
                dir.display()
            )])
        }
        Err(e) => return Err(vec![e.to_string()]),
    };
    if rm.bic_version != m.bic_version {
        problems.push(format!(
            "{label}: mixed versions: {} was run by bic {}, the sweep was set up by bic {}",
            dir.display(),
            rm.bic_version,
            m.bic_version
        ));
    }
    if rm.conditions_sha256 != m.conditions_sha256 {
        problems.push(format!(
            "{label}: {} was run from another conditions file (sha256 {}, the sweep's {})",
            dir.display(),
            short(&rm.conditions_sha256),
            short(&m.conditions_sha256)
        ));
    }
    let want = row_protocol(&rm.row, &m.protocol);
    if rm.id != e.id {
        let mut diff = protocol_diff(&rm.protocol, &want);
        if diff.is_empty() {
            diff.push("the row's parameters".to_string());
        }
        problems.push(format!(
            "{label}: mixed settings: {} holds row id {} run with other settings or parameters ({})",
            dir.display(),
            rm.id,
            diff.join(", ")
        ));
    }
    let summary: Value = match read_json(&dir.join("summary.json")) {
        Ok(v) => v,
        Err(err) => {
            problems.push(format!("{label}: incomplete: {err}"));
            return Err(problems);
        }
    };
    if summary["run"]["version"].as_str() != Some(m.bic_version.as_str()) {
        problems.push(format!(
            "{label}: mixed versions: {}/summary.json says bic {}, the sweep was set up by bic {}",
            dir.display(),
            summary["run"]["version"],
            m.bic_version
        ));
    }
    match row_condition(&rm.row) {
        Ok(c) => {
            let diff = summary_mismatch(&summary, &c, &rm.protocol);
            if !diff.is_empty() {
                problems.push(format!(
                    "{label}: {}/summary.json does not match its {ROW_FILE} ({})",
                    dir.display(),
                    diff.join(", ")
                ));
            }
        }
        Err(err) => problems.push(format!("{label}: {err}")),
    }
    if problems.is_empty() {
        let mut s = summary;
        deterministic_summary(&mut s);
        Ok(s)
    } else {
        Err(problems)
    }
}

/// Why a row has no complete folder: failed, in progress, or never run.
fn absent_problem(law_dirs: &[PathBuf], e: &RowEntry) -> String {
    let label = row_label(e);
    for d in law_dirs {
        let stg = d.join(STAGING_DIR).join(&e.name);
        if let Ok(f) = read_json::<RowFailure>(&stg.join(FAILED_FILE)) {
            return format!(
                "{label}: failed ({}): {}",
                stg.join(FAILED_FILE).display(),
                f.error
            );
        }
    }
    for d in law_dirs {
        let stg = d.join(STAGING_DIR).join(&e.name);
        if stg.join(CHECKPOINT_FILE).exists() {
            return format!(
                "{label}: missing: not complete yet (running or interrupted, checkpoint in {}; resume it with bic sweep --rows {})",
                stg.display(),
                e.index
            );
        }
    }
    format!(
        "{label}: missing: no {} in {}",
        e.name,
        law_dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The folders share one conditions file, one set of settings and one bic version.
fn check_manifests(law_dirs: &[PathBuf], manifests: &[SweepManifest]) -> Result<(), Error> {
    let m0 = &manifests[0];
    for (d, m) in law_dirs.iter().zip(manifests).skip(1) {
        if m.conditions_sha256 != m0.conditions_sha256 {
            return Err(Error::Invalid(format!(
                "merge: the folders come from different conditions files: {} holds a sweep of {} (sha256 {}), {} one of {} (sha256 {})",
                law_dirs[0].display(),
                m0.conditions,
                short(&m0.conditions_sha256),
                d.display(),
                m.conditions,
                short(&m.conditions_sha256)
            )));
        }
        let diff = protocol_diff(&m0.protocol, &m.protocol);
        if !diff.is_empty() {
            return Err(Error::Invalid(format!(
                "merge: mixed settings: {} and {} were set up with different settings ({})",
                law_dirs[0].display(),
                d.display(),
                diff.join(", ")
            )));
        }
        if m.bic_version != m0.bic_version {
            return Err(Error::Invalid(format!(
                "merge: mixed versions: {} was set up by bic {}, {} by bic {}",
                law_dirs[0].display(),
                m0.bic_version,
                d.display(),
                m.bic_version
            )));
        }
    }
    Ok(())
}

/// Every row of the sweep, found once and sound, or every problem found.
fn check_rows<'a>(
    m0: &'a SweepManifest,
    law_dirs: &[PathBuf],
) -> Result<Vec<MergedRow<'a>>, Error> {
    let mut problems = Vec::new();
    let mut rows = Vec::new();
    for (j, e) in m0.rows.iter().enumerate() {
        if let Some(first) = m0.rows[..j].iter().find(|x| x.id == e.id) {
            problems.push(format!(
                "{}: duplicated: the same parameters as {}",
                row_label(e),
                row_label(first)
            ));
            continue;
        }
        let found: Vec<PathBuf> = law_dirs
            .iter()
            .map(|d| d.join(&e.name))
            .filter(|p| p.join("summary.json").exists() || p.join(ROW_FILE).exists())
            .collect();
        match found.as_slice() {
            [] => problems.push(absent_problem(law_dirs, e)),
            [dir] => match check_row(m0, e, dir) {
                Ok(summary) => rows.push(MergedRow {
                    index: e.index,
                    id: &e.id,
                    name: &e.name,
                    series: &e.series,
                    summary,
                }),
                Err(p) => problems.extend(p),
            },
            many => problems.push(format!(
                "{}: duplicated: complete in {} folders ({}); keep one",
                row_label(e),
                many.len(),
                many.iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }
    if !problems.is_empty() {
        return Err(Error::Invalid(format!(
            "merge: {} problem(s) among the {} rows of {} (sha256 {}); nothing written:\n  {}",
            problems.len(),
            m0.rows.len(),
            m0.conditions,
            short(&m0.conditions_sha256),
            problems.join("\n  ")
        )));
    }
    Ok(rows)
}

/// The merged table: index, id, name, series, then every summary field (dot paths).
fn merged_csv(rows: &[MergedRow]) -> Result<Vec<u8>, Error> {
    let mut cols: Vec<String> = Vec::new();
    let mut lines: Vec<Vec<(String, String)>> = Vec::new();
    for r in rows {
        let mut cells = Vec::new();
        flatten("", &r.summary, &mut cells);
        for (k, _) in &cells {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
        lines.push(cells);
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let head: Vec<&str> = ["index", "id", "name", "series"]
        .into_iter()
        .chain(cols.iter().map(String::as_str))
        .collect();
    w.write_record(&head)
        .map_err(|e| Error::Invalid(e.to_string()))?;
    for (r, cells) in rows.iter().zip(&lines) {
        let mut rec = vec![
            r.index.to_string(),
            r.id.to_string(),
            r.name.to_string(),
            r.series.to_string(),
        ];
        for c in &cols {
            rec.push(
                cells
                    .iter()
                    .find(|(k, _)| k == c)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default(),
            );
        }
        w.write_record(&rec)
            .map_err(|e| Error::Invalid(e.to_string()))?;
    }
    w.into_inner().map_err(|e| Error::Invalid(e.to_string()))
}

/// Merge the sweep output folders `dirs` (each the --out of a sweep or its `<law>/`
/// folder; all of one conditions file, settings and bic version): check every row of the
/// sweep (missing, failed, duplicated, run with mixed versions or settings) and, when all
/// are sound, write [`MERGED_CSV`] and [`MERGED_JSON`] into `to` (default: the first
/// folder's `<law>/`). Writes nothing when a row has a problem; the error lists them all.
pub fn merge(dirs: &[PathBuf], to: Option<&Path>) -> Result<MergeOutcome, Error> {
    if dirs.is_empty() {
        return Err(Error::Invalid(
            "merge: give at least one sweep output folder".to_string(),
        ));
    }
    let law_dirs: Vec<PathBuf> = dirs
        .iter()
        .map(|d| resolve_sweep_dir(d))
        .collect::<Result<_, _>>()?;
    let manifests: Vec<SweepManifest> = law_dirs
        .iter()
        .map(|d| read_json(&d.join(SWEEP_FILE)))
        .collect::<Result<_, _>>()?;
    check_manifests(&law_dirs, &manifests)?;
    let m0 = &manifests[0];
    let rows = check_rows(m0, &law_dirs)?;
    let to = to
        .map(Path::to_path_buf)
        .unwrap_or_else(|| law_dirs[0].clone());
    let bytes = merged_csv(&rows)?;
    let csv_path = to.join(MERGED_CSV);
    atomic_write(&csv_path, &bytes).map_err(|e| Error::io(&csv_path, e))?;
    let n = rows.len();
    let merged = Merged {
        format: 1,
        bic_version: &m0.bic_version,
        conditions: &m0.conditions,
        conditions_sha256: &m0.conditions_sha256,
        law: &m0.law,
        left_out: &WALL_CLOCK_FIELDS,
        rows,
    };
    let json_path = to.join(MERGED_JSON);
    write_json(&json_path, &merged).map_err(|e| Error::io(&json_path, e))?;
    Ok(MergeOutcome {
        csv: csv_path,
        json: json_path,
        rows: n,
        law_dirs,
        manifest: m0.clone(),
    })
}

/// Where a row stands.
#[derive(Clone, Debug, PartialEq)]
pub enum RowState {
    Complete,
    /// A process holds the row's lock; progress from its last checkpoint, if any.
    Running(Option<String>),
    /// A checkpoint and no process: resume with `bic sweep --rows`.
    Interrupted(String),
    Failed(String),
    /// Its folder belongs to another row, or cannot be read.
    Conflict(String),
    Pending,
}

impl RowState {
    pub fn word(&self) -> &'static str {
        match self {
            RowState::Complete => "complete",
            RowState::Running(_) => "running",
            RowState::Interrupted(_) => "interrupted",
            RowState::Failed(_) => "failed",
            RowState::Conflict(_) => "conflict",
            RowState::Pending => "pending",
        }
    }
}

impl RowState {
    /// What the state says beyond its word (progress, the failure, the conflict).
    pub fn detail(&self) -> Option<&str> {
        match self {
            RowState::Running(d) => d.as_deref(),
            RowState::Interrupted(d) | RowState::Failed(d) | RowState::Conflict(d) => Some(d),
            RowState::Complete | RowState::Pending => None,
        }
    }
}

/// The words of [`RowState`], in the order `sweep status` counts them.
pub const STATE_WORDS: [&str; 6] = [
    "complete",
    "running",
    "interrupted",
    "failed",
    "conflict",
    "pending",
];

/// `bic sweep status --json`: the sweep (folder, conditions file and hash, law, bic
/// version), every row (index, id, name, series, state, detail) and the counts by state.
pub fn status_json(
    law_dir: &Path,
    m: &SweepManifest,
    rows: &[(RowEntry, RowState)],
) -> serde_json::Value {
    let mut counts = serde_json::Map::new();
    for w in STATE_WORDS {
        let n = rows.iter().filter(|(_, st)| st.word() == w).count();
        counts.insert(w.to_string(), n.into());
    }
    serde_json::json!({
        "law_dir": law_dir.display().to_string(),
        "conditions": m.conditions,
        "conditions_sha256": m.conditions_sha256,
        "law": m.law,
        "bic_version": m.bic_version,
        "rows": rows.iter().map(|(e, st)| serde_json::json!({
            "index": e.index,
            "id": e.id,
            "name": e.name,
            "series": e.series,
            "state": st.word(),
            "detail": st.detail(),
        })).collect::<Vec<_>>(),
        "counts": counts,
    })
}

fn checkpoint_progress(stg: &Path) -> Result<String, Error> {
    use super::protocol::Phase;
    let run = read_checkpoint(stg)?;
    let t = run.world.time_s();
    let phase = match run.phase {
        Phase::Settle => "settling".to_string(),
        Phase::Vibrate { start_s } => format!(
            "vibrating, {:.4} of {} s",
            t - start_s,
            run.protocol.vibration_s
        ),
        Phase::Done { .. } => "done, outputs not yet written".to_string(),
    };
    let age = std::fs::metadata(stg.join(CHECKPOINT_FILE))
        .and_then(|m| m.modified())
        .ok()
        .and_then(|m| m.elapsed().ok())
        .map(|d| format!(", checkpoint {:.0} s old", d.as_secs_f64()))
        .unwrap_or_default();
    Ok(format!(
        "{phase}; {:.0} % of ~{:.4} s simulated, {:.0} s wall so far{age}",
        100.0 * (t / run.planned_end_s()).min(1.0),
        run.planned_end_s(),
        run.wall_time_s
    ))
}

/// A sweep's state: its `<law>/` folder, its `sweep.json`, and every row's state.
pub type SweepStatus = (PathBuf, SweepManifest, Vec<(RowEntry, RowState)>);

/// The state of every row of the sweep in `dir` (its --out or `<law>/` folder), in file
/// order, with the folder and manifest it read.
pub fn status(dir: &Path) -> Result<SweepStatus, Error> {
    let law_dir = resolve_sweep_dir(dir)?;
    let m: SweepManifest = read_json(&law_dir.join(SWEEP_FILE))?;
    let mut out = Vec::new();
    for e in &m.rows {
        let fin = law_dir.join(&e.name);
        let stg = law_dir.join(STAGING_DIR).join(&e.name);
        let state = if fin.join("summary.json").exists() {
            match read_row_manifest(&fin) {
                Ok(Some(rm)) if rm.id == e.id => RowState::Complete,
                Ok(Some(rm)) => RowState::Conflict(format!(
                    "{} holds row id {}, not {}",
                    fin.display(),
                    rm.id,
                    e.id
                )),
                Ok(None) => RowState::Conflict(format!(
                    "{} has no {ROW_FILE} (from before row ids: bic sweep adopts it)",
                    fin.display()
                )),
                Err(err) => RowState::Conflict(err.to_string()),
            }
        } else if lock_held(&lock_file(&law_dir, &e.name)) {
            RowState::Running(
                stg.join(CHECKPOINT_FILE)
                    .exists()
                    .then(|| checkpoint_progress(&stg).unwrap_or_else(|e| e.to_string())),
            )
        } else if let Ok(f) = read_json::<RowFailure>(&stg.join(FAILED_FILE)) {
            RowState::Failed(f.error)
        } else if stg.join(CHECKPOINT_FILE).exists() {
            RowState::Interrupted(checkpoint_progress(&stg).unwrap_or_else(|e| e.to_string()))
        } else {
            RowState::Pending
        };
        out.push((e.clone(), state));
    }
    Ok((law_dir, m, out))
}
