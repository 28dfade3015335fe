//! Addressable rows of a sweep (docs/scale-out.md): every row of a conditions file has a
//! stable id derived from its parameters and the sweep's settings, rows are chosen by
//! position (`--rows 3`, `--rows 0..11`, `SLURM_ARRAY_TASK_ID`), id or name, and a sweep's
//! output folder records what it was set up with.
//!
//! Layout under `OUT/<law>/`: `sweep.json` (the conditions file's SHA-256, the settings,
//! the rows in file order with their ids), `<name>/` (a finished row: its outputs and
//! `row.json`), `.partial/<name>/` (a row being run or interrupted: `row.json`,
//! `checkpoint.bin`, or `failed.json`). A row is run in its `.partial` folder and moved
//! into place by one rename when complete, so a `<name>/` folder is always whole.

use super::error::Error;
use super::protocol::Protocol;
use super::sweep::{read_conditions, row_condition, ConditionRow};
use crate::io::{sha256_hex, write_json};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The record of a sweep's set-up in `OUT/<law>/`.
pub const SWEEP_FILE: &str = "sweep.json";
/// The record of one row in its run folder.
pub const ROW_FILE: &str = "row.json";
/// Why a row failed, in its `.partial` folder.
pub const FAILED_FILE: &str = "failed.json";
/// Where rows run before they are complete, under `OUT/<law>/`.
pub const STAGING_DIR: &str = ".partial";
/// Layout of `sweep.json` and `row.json`.
pub const MANIFEST_FORMAT: u32 = 1;
/// Exit status of a `bic` run stopped by SIGINT, SIGTERM or SIGUSR1 after it wrote its
/// checkpoint: run the same command again to resume (EX_TEMPFAIL of sysexits.h).
pub const EXIT_RESUME: i32 = 75;
/// Hex digits of a row id (64 bits of the SHA-256 of its parameters).
pub const ID_LEN: usize = 16;

pub fn file_sha256(path: &Path) -> Result<String, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(sha256_hex(&bytes))
}

/// The protocol a row runs under: the sweep's, with the row's overrides.
pub fn row_protocol(row: &ConditionRow, base: &Protocol) -> Protocol {
    let mut p = base.clone();
    if let Some(v) = row.vibration_s {
        p.vibration_s = v;
    }
    if let Some(v) = row.window_s {
        p.window_s = v;
    }
    if let Some(v) = row.steps_per_contact {
        p.steps_per_contact = v;
    }
    if let Some(v) = row.settle_steps_per_contact {
        p.settle_steps_per_contact = Some(v);
    }
    if let Some(v) = row.seed {
        p.seed = v;
    }
    p
}

/// What a row's id is derived from: the condition as the row gives it and the protocol it
/// runs under (seed, steps, times, law, map and coverage settings). Not its name, series
/// or position in the file.
#[derive(Serialize)]
struct RowKey<'a> {
    d_mm: f64,
    balls: Option<usize>,
    ff: Option<f64>,
    protocol: &'a Protocol,
}

/// The stable id of a row under the sweep's settings `base`: the first [`ID_LEN`] hex
/// digits of the SHA-256 of its parameters.
pub fn row_id(row: &ConditionRow, base: &Protocol) -> String {
    let p = row_protocol(row, base);
    let key = RowKey {
        d_mm: row.d_mm,
        balls: row.balls,
        ff: if row.balls.is_some() { None } else { row.ff },
        protocol: &p,
    };
    let json = serde_json::to_vec(&key).expect("a row serializes");
    sha256_hex(&json)[..ID_LEN].to_string()
}

/// One row as `sweep.json` lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowEntry {
    /// Position in the conditions file (0-based; the Slurm array index).
    pub index: usize,
    pub id: String,
    pub name: String,
    pub series: String,
}

/// `OUT/<law>/sweep.json`: what the sweep was set up with (by `bic sweep slurm` at
/// submission, or by the first `bic sweep` into OUT). Nothing in it depends on the
/// machine, the paths or the time, so every task of an array writes the same bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    pub format: u32,
    pub bic_version: String,
    /// The conditions file's name (informational; the hash is what is checked).
    pub conditions: String,
    pub conditions_sha256: String,
    pub law: String,
    /// The sweep's protocol before the rows' overrides.
    pub protocol: Protocol,
    pub rows: Vec<RowEntry>,
}

/// `row.json` in a row's run folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowManifest {
    pub format: u32,
    pub id: String,
    pub index: usize,
    pub name: String,
    pub conditions_sha256: String,
    pub bic_version: String,
    pub row: ConditionRow,
    /// The protocol the row runs under (the sweep's with the row's overrides).
    pub protocol: Protocol,
    /// Written for a finished run folder from before row ids (checked against its
    /// summary.json, then adopted).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub adopted: bool,
}

/// `failed.json` in a row's `.partial` folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowFailure {
    pub id: String,
    pub name: String,
    pub bic_version: String,
    pub error: String,
}

pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
}

/// The row manifest of a run folder, `None` when it has none.
pub fn read_row_manifest(dir: &Path) -> Result<Option<RowManifest>, Error> {
    let p = dir.join(ROW_FILE);
    if !p.exists() {
        return Ok(None);
    }
    read_json(&p).map(Some)
}

/// Differences between two JSON values, as `path: a vs b` (for the errors that name what
/// differs between two settings).
pub fn json_diff(a: &serde_json::Value, b: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                json_diff(
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    &p,
                    out,
                );
            }
        }
        _ if a != b => out.push(format!("{path}: {a} vs {b}")),
        _ => {}
    }
}

/// What differs between two protocols, e.g. `vibration_s: 1.0 vs 0.5`.
pub fn protocol_diff(a: &Protocol, b: &Protocol) -> Vec<String> {
    let mut out = Vec::new();
    json_diff(
        &serde_json::to_value(a).expect("protocol serializes"),
        &serde_json::to_value(b).expect("protocol serializes"),
        "",
        &mut out,
    );
    out
}

/// A conditions file read for a sweep under given settings: its rows, their ids and the
/// folders they run in.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    pub conditions: PathBuf,
    pub sha256: String,
    pub rows: Vec<ConditionRow>,
    pub ids: Vec<String>,
    pub base: Protocol,
    /// `OUT/<law>`.
    pub law_dir: PathBuf,
}

impl SweepPlan {
    /// Read `conditions` for a sweep into `out` under `base`. Refuses a file with two rows
    /// of one name (they would share a folder) or of the same parameters (one id).
    pub fn load(conditions: &Path, base: &Protocol, out: &Path) -> Result<SweepPlan, Error> {
        let sha256 = file_sha256(conditions)?;
        let rows = read_conditions(conditions)?;
        if rows.is_empty() {
            return Err(Error::Invalid(format!("{}: no rows", conditions.display())));
        }
        base.validate()?;
        let ids: Vec<String> = rows.iter().map(|r| row_id(r, base)).collect();
        for k in 0..rows.len() {
            for j in 0..k {
                if rows[j].name == rows[k].name {
                    return Err(Error::Invalid(format!(
                        "{}: rows {j} and {k} are both named {:?}: names must be unique (a row's results go to OUT/<law>/<name>/)",
                        conditions.display(),
                        rows[k].name
                    )));
                }
                if ids[j] == ids[k] {
                    return Err(Error::Invalid(format!(
                        "{}: rows {j} ({}) and {k} ({}) have the same parameters (row id {}): a duplicated row; give it another seed or remove it",
                        conditions.display(),
                        rows[j].name,
                        rows[k].name,
                        ids[k]
                    )));
                }
            }
            if rows[k].name.is_empty()
                || rows[k].name.starts_with('.')
                || rows[k].name.contains(['/', '\\'])
            {
                return Err(Error::Invalid(format!(
                    "{}: row {k}: name {:?} is not a folder name (non-empty, no '/', not starting with '.')",
                    conditions.display(),
                    rows[k].name
                )));
            }
        }
        Ok(SweepPlan {
            conditions: conditions.to_path_buf(),
            sha256,
            rows,
            ids,
            base: base.clone(),
            law_dir: out.join(base.law.kind.name()),
        })
    }

    pub fn manifest(&self) -> SweepManifest {
        SweepManifest {
            format: MANIFEST_FORMAT,
            bic_version: env!("CARGO_PKG_VERSION").to_string(),
            conditions: self
                .conditions
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            conditions_sha256: self.sha256.clone(),
            law: self.base.law.kind.name().to_string(),
            protocol: self.base.clone(),
            rows: self
                .rows
                .iter()
                .zip(&self.ids)
                .enumerate()
                .map(|(index, (r, id))| RowEntry {
                    index,
                    id: id.clone(),
                    name: r.name.clone(),
                    series: r.series.clone(),
                })
                .collect(),
        }
    }

    pub fn sweep_file(&self) -> PathBuf {
        self.law_dir.join(SWEEP_FILE)
    }

    /// Record the sweep in `OUT/<law>/sweep.json`, or check it against the one there: a
    /// conditions file changed since the sweep was set up (submitted), other settings or
    /// another bic version are refused, naming what differs.
    pub fn register(&self) -> Result<(), Error> {
        let p = self.sweep_file();
        let want = self.manifest();
        if p.exists() {
            let have: SweepManifest = read_json(&p)?;
            check_same_sweep(&have, &want, &p, &self.conditions)?;
            return Ok(());
        }
        write_json(&p, &want).map_err(|e| Error::io(&p, e))
    }

    /// The rows that `spec` names: comma-separated positions (0-based), inclusive ranges
    /// `A..B` or `A-B` (as Slurm's `--array=0-11`), row ids or row names.
    pub fn select(&self, spec: &str) -> Result<Vec<usize>, Error> {
        let n = self.rows.len();
        let allowed = || {
            format!(
                "{} has {n} rows: give positions 0..{}, ranges such as 0..{} (inclusive), row ids or row names",
                self.conditions.display(),
                n - 1,
                n - 1
            )
        };
        let index = |s: &str| -> Result<Option<usize>, Error> {
            if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
                return Ok(None);
            }
            let k: usize = s.parse().map_err(|_| {
                Error::Invalid(format!("rows: {s:?} is not a row position; {}", allowed()))
            })?;
            if k >= n {
                return Err(Error::Invalid(format!("rows: no row {k}: {}", allowed())));
            }
            Ok(Some(k))
        };
        let mut out = Vec::new();
        for tok in spec.split(',').map(str::trim) {
            if tok.is_empty() {
                return Err(Error::Invalid(format!(
                    "rows: empty item in {spec:?}; {}",
                    allowed()
                )));
            }
            let range = tok
                .split_once("..=")
                .or_else(|| tok.split_once(".."))
                .or_else(|| tok.split_once('-'));
            if let Some((a, b)) = range {
                if let (Some(a), Some(b)) = (index(a)?, index(b)?) {
                    if a > b {
                        return Err(Error::Invalid(format!(
                            "rows: range {tok} runs backwards; {}",
                            allowed()
                        )));
                    }
                    out.extend(a..=b);
                    continue;
                }
            }
            if let Some(k) = index(tok)? {
                out.push(k);
                continue;
            }
            match (0..n).find(|&k| self.ids[k] == tok || self.rows[k].name == tok) {
                Some(k) => out.push(k),
                None => {
                    return Err(Error::Invalid(format!(
                        "rows: unknown row {tok:?} (not a position, row id or row name); {}",
                        allowed()
                    )))
                }
            }
        }
        let mut seen = vec![false; n];
        out.retain(|&k| !std::mem::replace(&mut seen[k], true));
        Ok(out)
    }

    /// Where row `k` lives when complete.
    pub fn final_dir(&self, k: usize) -> PathBuf {
        self.law_dir.join(&self.rows[k].name)
    }

    /// Where row `k` runs until it is complete.
    pub fn staging_dir(&self, k: usize) -> PathBuf {
        self.law_dir.join(STAGING_DIR).join(&self.rows[k].name)
    }

    pub fn row_manifest(&self, k: usize) -> RowManifest {
        RowManifest {
            format: MANIFEST_FORMAT,
            id: self.ids[k].clone(),
            index: k,
            name: self.rows[k].name.clone(),
            conditions_sha256: self.sha256.clone(),
            bic_version: env!("CARGO_PKG_VERSION").to_string(),
            row: self.rows[k].clone(),
            protocol: row_protocol(&self.rows[k], &self.base),
            adopted: false,
        }
    }

    /// The error for a run folder that holds another row than row `k`.
    pub fn other_row_error(&self, dir: &Path, k: usize, other: &RowManifest) -> String {
        let mine = self.row_manifest(k);
        let mut what = protocol_diff(&other.protocol, &mine.protocol);
        let (a, b) = (&other.row, &mine.row);
        for (name, x, y) in [
            ("d_mm", format!("{}", a.d_mm), format!("{}", b.d_mm)),
            ("balls", format!("{:?}", a.balls), format!("{:?}", b.balls)),
            ("ff", format!("{:?}", a.ff), format!("{:?}", b.ff)),
        ] {
            if x != y {
                what.push(format!("{name}: {x} vs {y}"));
            }
        }
        if other.conditions_sha256 != self.sha256 {
            what.push(format!(
                "conditions file sha256 {} vs {}",
                short(&other.conditions_sha256),
                short(&self.sha256)
            ));
        }
        format!(
            "{}: this run folder belongs to another row: row id {} ({:?}), not row {k} {:?} (id {}); differs in {}. Nothing was changed: move the folder away or choose another --out",
            dir.display(),
            other.id,
            other.name,
            self.rows[k].name,
            self.ids[k],
            if what.is_empty() { "nothing listed".to_string() } else { what.join(", ") }
        )
    }

    /// Rows' run folders for messages and status: (final, staging).
    pub fn dirs(&self, k: usize) -> (PathBuf, PathBuf) {
        (self.final_dir(k), self.staging_dir(k))
    }

    /// The condition of row `k` (feasibility checked).
    pub fn condition(&self, k: usize) -> Result<super::condition::Condition, Error> {
        row_condition(&self.rows[k])
    }
}

/// The lock file of a row (beside its `.partial` folder; held while a process runs it).
pub fn lock_file(law_dir: &Path, name: &str) -> PathBuf {
    law_dir.join(STAGING_DIR).join(format!("{name}.lock"))
}

/// Whether another process holds the lock at `path` now (the row is running).
pub fn lock_held(path: &Path) -> bool {
    let Ok(f) = std::fs::OpenOptions::new().write(true).open(path) else {
        return false;
    };
    matches!(f.try_lock(), Err(std::fs::TryLockError::WouldBlock))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// How a summary.json (as JSON) differs from the condition `c` run under `p`: d, balls,
/// seed, times, steps per contact, law, area definition (empty: it matches).
pub fn summary_mismatch(
    s: &serde_json::Value,
    c: &super::condition::Condition,
    p: &Protocol,
) -> Vec<String> {
    let num = |a: &str, b: &str| s[a][b].as_f64().unwrap_or(f64::NAN);
    let mut diff = Vec::new();
    for (field, have, want) in [
        ("d_mm", num("condition", "d_mm"), c.diameter_m * 1e3),
        ("balls", num("condition", "balls"), c.balls as f64),
        ("seed", num("run", "seed"), p.seed as f64),
        ("vibration_s", num("run", "vibration_s"), p.vibration_s),
        ("window_s", num("run", "window_s"), p.window_s),
        (
            "steps_per_contact",
            num("run", "steps_per_contact"),
            p.steps_per_contact,
        ),
    ] {
        if !close(have, want) {
            diff.push(format!("{field}: {have} vs {want}"));
        }
    }
    for (field, have, want) in [
        ("law", &s["condition"]["law"], p.law.kind.name()),
        (
            "area_definition",
            &s["condition"]["area_definition"],
            p.area.name(),
        ),
    ] {
        if have.as_str() != Some(want) {
            diff.push(format!("{field}: {have} vs {want:?}"));
        }
    }
    diff
}

pub fn short(sha: &str) -> &str {
    &sha[..sha.len().min(12)]
}

/// Check that `have` (a `sweep.json` at `path`) records the sweep `want`.
pub fn check_same_sweep(
    have: &SweepManifest,
    want: &SweepManifest,
    path: &Path,
    conditions: &Path,
) -> Result<(), Error> {
    if have.conditions_sha256 != want.conditions_sha256 {
        return Err(Error::Invalid(format!(
            "{}: the conditions file changed since this sweep was set up: {} has sha256 {}, the sweep in {} was set up with {} (sha256 {}), so its row positions may now name other rows. Restore the file, or start a new sweep with another --out (finished rows are never overwritten)",
            conditions.display(),
            conditions.display(),
            short(&want.conditions_sha256),
            path.display(),
            have.conditions,
            short(&have.conditions_sha256)
        )));
    }
    let diff = protocol_diff(&have.protocol, &want.protocol);
    if !diff.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: this sweep was set up with other settings ({}); give the same options, or another --out",
            path.display(),
            diff.join(", ")
        )));
    }
    if have.bic_version != want.bic_version {
        return Err(Error::Invalid(format!(
            "{}: this sweep was set up by bic {}, this is bic {}: finish it with that version, or start a new sweep with another --out",
            path.display(),
            have.bic_version,
            want.bic_version
        )));
    }
    if have.format != want.format || have.rows != want.rows {
        return Err(Error::Invalid(format!(
            "{}: does not match this sweep (manifest format {} vs {}, or other rows): start a new sweep with another --out",
            path.display(),
            have.format,
            want.format
        )));
    }
    Ok(())
}

/// The folder of a sweep's output that holds `sweep.json`: `dir` itself, or its only
/// `<law>/` subfolder that has one.
pub fn resolve_sweep_dir(dir: &Path) -> Result<PathBuf, Error> {
    if dir.join(SWEEP_FILE).exists() {
        return Ok(dir.to_path_buf());
    }
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut found: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.join(SWEEP_FILE).exists())
        .collect();
    found.sort();
    match found.len() {
        0 => Err(Error::Invalid(format!(
            "{}: no {SWEEP_FILE} in it or in a law folder under it: not the --out of a bic sweep (bic sweep CONDITIONS --out DIR or bic sweep slurm writes one)",
            dir.display()
        ))),
        1 => Ok(found.remove(0)),
        _ => Err(Error::Invalid(format!(
            "{}: holds sweeps of several laws ({}): give one of those folders",
            dir.display(),
            found
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}
