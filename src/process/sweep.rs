//! Running conditions to completion with checkpoints, one or many (a sweep over a CSV of
//! conditions, in parallel across conditions, skipping finished ones, resuming the rest).

use super::condition::{Amount, Condition};
use super::error::Error;
use super::protocol::{Checkpoint, ProcessRun, Protocol};
use super::rows::{
    lock_file, protocol_diff, read_json, read_row_manifest, row_protocol, summary_mismatch,
    RowFailure, RowManifest, SweepPlan, FAILED_FILE, ROW_FILE,
};
use super::summary_schema::Summary;
use crate::io::{atomic_write, write_json};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// How a run ended.
#[derive(Debug)]
pub enum Outcome {
    Completed(Box<Summary>),
    Interrupted {
        checkpoint: PathBuf,
        simulated_s: f64,
    },
}

/// A checkpoint file starts with this tag, [`CHECKPOINT_FORMAT`] (little-endian u32),
/// the payload's length (little-endian u64) and its SHA-256 (32 bytes), then the payload,
/// the bincode of [`Checkpoint`] ([`CHECKPOINT_HEADER_LEN`] bytes before it). A file
/// without the tag is "not a bic checkpoint"; one whose length or checksum disagrees
/// (truncated, a flipped bit) is refused before its payload is decoded.
pub const CHECKPOINT_MAGIC: &[u8; 4] = b"BICK";
/// The layout of [`Checkpoint`] (bincode is not self-describing): raised whenever a
/// field of the run's state, protocol or recorder changes, independently of the crate
/// version. 5: the pairs' normal state (`WorldSnapshot::pair_dmax`, the largest
/// overlap of a hysteretic ball law); 4: the payload's length and SHA-256 in the header; 3: the substrate
/// (protocol, materials' yield stress, the wall state's largest overlap, the recorder's
/// plastic fields); 2: impact points and footprints, substrate map options (format 1
/// had no header). Fields that checkpoints hold never skip serialization (bincode cannot
/// default a missing field).
///
/// Compatibility: this format alone decides whether a checkpoint resumes. A checkpoint
/// of the same format resumes under any crate version (the writer's version is kept in
/// [`Checkpoint::version`] for provenance); one of another format is refused, never
/// converted (a run restarts in minutes to hours, a converter would have to be kept
/// and tested for every layout).
pub const CHECKPOINT_FORMAT: u32 = 5;
/// Bytes before the payload: tag, format, length, SHA-256.
pub const CHECKPOINT_HEADER_LEN: usize = 4 + 4 + 8 + 32;
/// Wall-clock seconds between two checkpoints of a running `simulate`, `sweep` row or
/// `predict --simulate` (and the most a kill -9 can cost); a signal writes one at once.
pub const CHECKPOINT_INTERVAL_S: f64 = 60.0;

pub fn write_checkpoint(run: &ProcessRun, dir: &Path) -> Result<PathBuf, Error> {
    write_checkpoint_data(&run.checkpoint(), dir).map(|(p, _)| p)
}

pub fn read_checkpoint(dir: &Path) -> Result<ProcessRun, Error> {
    ProcessRun::from_checkpoint(read_checkpoint_data(dir)?)
}

/// What [`trim_checkpoint`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trimmed {
    pub impacts_dropped: usize,
    pub bytes_before: usize,
    pub bytes_after: usize,
}

/// Rewrite `dir`'s checkpoint without the impacts before the statistics window
/// ([`Checkpoint::drop_impacts_before_window`]), atomically and in the same format, so
/// that an interrupted large run travels to another machine (or a commit) as its state:
/// every output but the full `impacts_*.csv` is unchanged.
pub fn trim_checkpoint(dir: &Path) -> Result<Trimmed, Error> {
    let bytes_before = std::fs::metadata(dir.join(CHECKPOINT_FILE))
        .map(|m| m.len() as usize)
        .unwrap_or(0);
    let mut c = read_checkpoint_data(dir)?;
    let impacts_dropped = c.drop_impacts_before_window();
    let (_, bytes_after) = write_checkpoint_data(&c, dir)?;
    Ok(Trimmed {
        impacts_dropped,
        bytes_before,
        bytes_after,
    })
}

/// The bytes of a checkpoint file holding `c`: header (tag, format, length, SHA-256)
/// and the bincode payload.
pub fn checkpoint_bytes(c: &Checkpoint) -> Result<Vec<u8>, Error> {
    let payload = bincode::serialize(c).map_err(|e| Error::Invalid(e.to_string()))?;
    let mut bytes = Vec::with_capacity(CHECKPOINT_HEADER_LEN + payload.len());
    bytes.extend_from_slice(CHECKPOINT_MAGIC);
    bytes.extend_from_slice(&CHECKPOINT_FORMAT.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&Sha256::digest(&payload));
    bytes.extend_from_slice(&payload);
    Ok(bytes)
}

/// The checkpoint in the bytes of a checkpoint file at `path` (named in the errors):
/// the tag, the format, the length and the checksum checked before decoding.
pub fn checkpoint_from_bytes(path: &Path, bytes: &[u8]) -> Result<Checkpoint, Error> {
    let not_ours = |reason: &str| Error::NotCheckpoint {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    let damaged = |reason: String| Error::CheckpointDamaged {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.is_empty() {
        return Err(not_ours("the file is empty"));
    }
    if bytes.len() < 4 || &bytes[..4] != CHECKPOINT_MAGIC {
        return Err(not_ours(
            "no BICK tag at its start: another file, or a format-1 checkpoint from before the header",
        ));
    }
    let Some(h) = bytes.get(4..8) else {
        return Err(damaged(format!(
            "truncated: {} bytes, the header alone has {CHECKPOINT_HEADER_LEN}",
            bytes.len()
        )));
    };
    let format = u32::from_le_bytes([h[0], h[1], h[2], h[3]]);
    if format != CHECKPOINT_FORMAT {
        return Err(Error::CheckpointFormat {
            path: path.to_path_buf(),
            found: format,
            expected: CHECKPOINT_FORMAT,
        });
    }
    if bytes.len() < CHECKPOINT_HEADER_LEN {
        return Err(damaged(format!(
            "truncated: {} bytes, the header alone has {CHECKPOINT_HEADER_LEN}",
            bytes.len()
        )));
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[8..16]);
    let len = u64::from_le_bytes(len);
    let payload = &bytes[CHECKPOINT_HEADER_LEN..];
    if payload.len() as u64 != len {
        return Err(damaged(format!(
            "{} payload bytes where its header says {len} ({})",
            payload.len(),
            if (payload.len() as u64) < len {
                "truncated"
            } else {
                "bytes appended"
            }
        )));
    }
    if Sha256::digest(payload).as_slice() != &bytes[16..CHECKPOINT_HEADER_LEN] {
        return Err(damaged(
            "its SHA-256 does not match its header: the file was changed after it was written"
                .to_string(),
        ));
    }
    bincode::deserialize(payload).map_err(|e| {
        damaged(format!(
            "the checksum matches but the payload does not decode as format {CHECKPOINT_FORMAT} ({e})"
        ))
    })
}

/// The one writer of `dir`'s checkpoint file (header, bincode, atomic); its path and size.
fn write_checkpoint_data(c: &Checkpoint, dir: &Path) -> Result<(PathBuf, usize), Error> {
    let bytes = checkpoint_bytes(c)?;
    let p = dir.join(CHECKPOINT_FILE);
    atomic_write(&p, &bytes).map_err(|e| Error::io(&p, e))?;
    Ok((p, bytes.len()))
}

fn read_checkpoint_data(dir: &Path) -> Result<Checkpoint, Error> {
    let p = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&p)
        .map_err(|e| Error::Invalid(format!("{}: {e} (nothing to resume)", p.display())))?;
    checkpoint_from_bytes(&p, &bytes)
}

/// Run to completion (or until `stop`), checkpointing every `checkpoint_every_s` of wall time
/// and on stop; `progress(fraction, simulated_s)` is called between chunks.
pub fn run_to_dir(
    run: &mut ProcessRun,
    dir: &Path,
    stop: &AtomicBool,
    checkpoint_every_s: f64,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<Outcome, Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut last = Instant::now();
    let chunk = 2000;
    while !run.is_done() {
        run.advance(chunk, stop)?;
        progress(
            (run.world.time_s() / run.planned_end_s()).min(1.0),
            run.world.time_s(),
        );
        if stop.load(Ordering::Relaxed) {
            let checkpoint = write_checkpoint(run, dir)?;
            return Ok(Outcome::Interrupted {
                checkpoint,
                simulated_s: run.world.time_s(),
            });
        }
        if last.elapsed().as_secs_f64() > checkpoint_every_s {
            write_checkpoint(run, dir)?;
            last = Instant::now();
        }
    }
    let s = run.write_outputs(dir).map_err(|e| Error::io(dir, e))?;
    let _ = std::fs::remove_file(dir.join(CHECKPOINT_FILE));
    Ok(Outcome::Completed(Box::new(s)))
}

/// One row of a conditions file.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
pub struct ConditionRow {
    pub name: String,
    pub series: String,
    pub d_mm: f64,
    /// Ball count (the paper's Table 2 counts); empty = use ff.
    pub balls: Option<usize>,
    pub ff: Option<f64>,
    /// Per-row overrides of the protocol (empty = the sweep's).
    pub vibration_s: Option<f64>,
    pub window_s: Option<f64>,
    pub steps_per_contact: Option<f64>,
    /// Steps across the fastest settling contact (protocol `settle_steps_per_contact`).
    #[serde(default)]
    pub settle_steps_per_contact: Option<f64>,
    /// Seed of the initial grid's jitter (protocol `seed`; several seeds of one condition
    /// give its seed spread).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Why the row is there (`bic suggest` writes it); the run ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Read a sweep's conditions file, strictly (`process::conditions_csv`).
pub fn read_conditions(path: &Path) -> Result<Vec<ConditionRow>, Error> {
    super::conditions_csv::read_conditions(path)
}

pub fn row_condition(row: &ConditionRow) -> Result<Condition, Error> {
    let amount = match (row.balls, row.ff) {
        (Some(b), _) => Amount::Balls(b),
        (None, Some(f)) => Amount::FillFraction(f),
        (None, None) => return Err(Error::Invalid(format!("{}: give balls or ff", row.name))),
    };
    let c = Condition::paper(row.d_mm * 1e-3, amount)
        .map_err(|e| Error::Invalid(format!("{}: {e}", row.name)))?;
    super::feasibility::require(&c).map_err(|e| Error::Invalid(format!("{}: {e}", row.name)))?;
    Ok(c)
}

/// How a row of a sweep ended.
#[derive(Debug)]
pub enum RowDone {
    /// Complete before this run: its folder was there (nothing was rerun).
    Skipped,
    Completed(Box<Summary>),
    /// Stopped by a signal; its checkpoint is in its `.partial` folder.
    Interrupted,
    /// Not started: the sweep was stopped before this row's turn.
    NotStarted,
}

/// A row's outcome.
pub type RowResult = Result<RowDone, Error>;

/// Rough relative cost of a row (particle-steps): balls x simulated time / dt, with
/// dt proportional to d / steps-per-contact and ~0.3 s of settling. Used only to start
/// the most expensive rows first (`process::slurm` has the cost model in particle-steps).
fn row_cost(row: &ConditionRow, base: &Protocol) -> f64 {
    let balls = row
        .balls
        .unwrap_or_else(|| row_condition(row).map(|c| c.balls).unwrap_or(1)) as f64;
    let spc = row.steps_per_contact.unwrap_or(base.steps_per_contact);
    let settle_spc = row
        .settle_steps_per_contact
        .or(base.settle_steps_per_contact)
        .unwrap_or(spc);
    let vib = row.vibration_s.unwrap_or(base.vibration_s);
    balls * (vib * spc + 0.3 * settle_spc) / row.d_mm.max(1e-3)
}

fn is_empty_dir(p: &Path) -> bool {
    std::fs::read_dir(p).is_ok_and(|mut d| d.next().is_none())
}

fn io_err(p: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::io(p, e)
}

/// Take the row's lock (a few tries: `bic sweep status` probes it for an instant);
/// removed when the row is done with.
fn lock_row(plan: &SweepPlan, k: usize) -> Result<crate::io::FileLock, Error> {
    let p = lock_file(&plan.law_dir, &plan.rows[k].name);
    crate::io::FileLock::try_acquire(&p, 20)
        .map_err(io_err(&p))?
        .ok_or_else(|| {
            Error::Invalid(format!(
        "row {} ({}) is being run by another process (its lock {} is held): nothing was changed",
        k,
        plan.rows[k].name,
        p.display()
    ))
        })
}

/// A finished run folder from before row ids: how its summary.json differs from row `k`.
fn legacy_summary_mismatch(plan: &SweepPlan, k: usize, dir: &Path) -> Result<Vec<String>, Error> {
    let s: serde_json::Value = read_json(&dir.join("summary.json"))?;
    let p = row_protocol(&plan.rows[k], &plan.base);
    Ok(summary_mismatch(&s, &plan.condition(k)?, &p))
}

/// Move a complete row from its `.partial` folder into place (one rename). Refuses when
/// the final folder has appeared meanwhile: both stay.
fn publish(stg: &Path, fin: &Path) -> Result<(), Error> {
    if fin.exists() {
        if !is_empty_dir(fin) {
            return Err(Error::Invalid(format!(
                "{} appeared while this row ran (another process finished it?): this run's complete results stay in {}; compare the two and remove one",
                fin.display(),
                stg.display()
            )));
        }
        std::fs::remove_dir(fin).map_err(io_err(fin))?;
    }
    std::fs::rename(stg, fin)
        .map_err(|e| Error::Invalid(format!("{} -> {}: {e}", stg.display(), fin.display())))
}

/// Whether row `k`'s final folder holds it complete (`Ok(true)`); refuses a folder of
/// another row; adopts a finished folder from before row ids whose summary matches; moves
/// an interrupted one from before row ids to the `.partial` folder to resume.
fn check_final(
    plan: &SweepPlan,
    k: usize,
    report: &(dyn Fn(&str, &str) + Sync),
) -> Result<bool, Error> {
    let (fin, stg) = plan.dirs(k);
    let name = &plan.rows[k].name;
    if !fin.exists() {
        return Ok(false);
    }
    if let Some(m) = read_row_manifest(&fin)? {
        if m.id != plan.ids[k] {
            return Err(Error::Invalid(plan.other_row_error(&fin, k, &m)));
        }
        if fin.join("summary.json").exists() {
            return Ok(true);
        }
        return Err(Error::Invalid(format!(
            "{}: has {ROW_FILE} but no summary.json: not a complete run folder; nothing was changed: move it away",
            fin.display()
        )));
    }
    if fin.join("summary.json").exists() {
        let diff = legacy_summary_mismatch(plan, k, &fin)?;
        if !diff.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: this run folder belongs to another row: its summary.json differs from row {k} {name:?} (id {}) in {}. Nothing was changed: move it away or choose another --out",
                fin.display(),
                plan.ids[k],
                diff.join(", ")
            )));
        }
        let m = RowManifest {
            adopted: true,
            ..plan.row_manifest(k)
        };
        write_json(&fin.join(ROW_FILE), &m).map_err(io_err(&fin))?;
        report(
            name,
            "already complete (a run folder from before row ids; its summary matches this row: adopted)",
        );
        return Ok(true);
    }
    if fin.join(CHECKPOINT_FILE).exists() {
        let run = read_checkpoint(&fin)?;
        let p = row_protocol(&plan.rows[k], &plan.base);
        let c = plan.condition(k)?;
        let mut diff = protocol_diff(&run.protocol, &p);
        if run.condition != c {
            diff.push("condition".to_string());
        }
        if !diff.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: this interrupted run belongs to another row: its checkpoint differs from row {k} {name:?} in {}. Nothing was changed",
                fin.display(),
                diff.join(", ")
            )));
        }
        if stg.exists() {
            return Err(Error::Invalid(format!(
                "both {} (an interrupted run from before row ids) and {} exist for row {k} {name:?}: keep one",
                fin.display(),
                stg.display()
            )));
        }
        std::fs::rename(&fin, &stg)
            .map_err(|e| Error::Invalid(format!("{} -> {}: {e}", fin.display(), stg.display())))?;
        report(
            name,
            &format!(
                "moved the interrupted run to {} to resume it",
                stg.display()
            ),
        );
        return Ok(false);
    }
    if is_empty_dir(&fin) {
        std::fs::remove_dir(&fin).map_err(io_err(&fin))?;
        return Ok(false);
    }
    Err(Error::Invalid(format!(
        "{}: exists but is not a run folder of row {k} {name:?} (no {ROW_FILE}, summary.json or {CHECKPOINT_FILE}); nothing was changed: move it away or choose another --out",
        fin.display()
    )))
}

/// Run row `k` of `plan` in its `.partial` folder and move it into place when complete.
fn run_row(
    plan: &SweepPlan,
    k: usize,
    stop: &AtomicBool,
    report: &(dyn Fn(&str, &str) + Sync),
) -> RowResult {
    let row = &plan.rows[k];
    let (fin, stg) = plan.dirs(k);
    // The common case of a rerun: complete, nothing to lock.
    if fin.join(ROW_FILE).exists() && check_final(plan, k, report)? {
        report(&row.name, "already complete, skipped");
        return Ok(RowDone::Skipped);
    }
    if stop.load(Ordering::Relaxed) {
        return Ok(RowDone::NotStarted);
    }
    let _lock = lock_row(plan, k)?;
    if check_final(plan, k, report)? {
        report(&row.name, "already complete, skipped");
        return Ok(RowDone::Skipped);
    }
    if let Some(m) = read_row_manifest(&stg)? {
        if m.id != plan.ids[k] {
            return Err(Error::Invalid(plan.other_row_error(&stg, k, &m)));
        }
    }
    let has_checkpoint = stg.join(CHECKPOINT_FILE).exists();
    if stg.join("summary.json").exists() && !has_checkpoint {
        publish(&stg, &fin)?;
        report(&row.name, "complete from an earlier run: moved into place");
        return Ok(RowDone::Skipped);
    }
    std::fs::create_dir_all(&stg).map_err(io_err(&stg))?;
    write_json(&stg.join(ROW_FILE), &plan.row_manifest(k)).map_err(io_err(&stg))?;
    let failed = stg.join(FAILED_FILE);
    if failed.exists() {
        std::fs::remove_file(&failed).map_err(io_err(&failed))?;
    }
    let res = (|| {
        let p = row_protocol(row, &plan.base);
        let mut run = if has_checkpoint {
            report(&row.name, "resuming from checkpoint");
            let run = read_checkpoint(&stg)?;
            let diff = protocol_diff(&run.protocol, &p);
            if !diff.is_empty() {
                return Err(Error::Invalid(format!(
                    "{}: the checkpoint was written under other settings ({}): nothing was changed",
                    stg.display(),
                    diff.join(", ")
                )));
            }
            run
        } else {
            ProcessRun::new(row_condition(row)?, p)?
        };
        // Several rows run at once: a large row's step shares the threads (work
        // stealing) instead of holding a team of its own.
        run.world.share_threads(true);
        report(
            &row.name,
            &format!(
                "running: {} balls, dt = {:.3e} s (settling {:.3e} s), row {k}, id {}",
                run.condition.balls,
                run.vibration_dt_s(),
                run.settle_dt_s,
                plan.ids[k]
            ),
        );
        // Progress of long rows, about once a minute of wall time.
        let mut last = Instant::now();
        let mut progress = |frac: f64, t_s: f64| {
            if last.elapsed().as_secs_f64() >= 60.0 {
                last = Instant::now();
                report(
                    &row.name,
                    &format!("{:.0} % ({t_s:.4} s simulated)", 100.0 * frac),
                );
            }
        };
        match run_to_dir(&mut run, &stg, stop, CHECKPOINT_INTERVAL_S, &mut progress)? {
            Outcome::Completed(s) => {
                publish(&stg, &fin)?;
                report(
                    &row.name,
                    &format!(
                        "done in {:.0} s: mean peak stress {:.0} MPa, {:.0} top impacts/s",
                        s.run.wall_time_s,
                        s.top.stress_peak_mpa.mean,
                        s.top.top_impacts_per_s.unwrap_or(0.0)
                    ),
                );
                Ok(RowDone::Completed(s))
            }
            Outcome::Interrupted { simulated_s, .. } => {
                report(
                    &row.name,
                    &format!("interrupted at {simulated_s:.4} s, checkpoint written"),
                );
                Ok(RowDone::Interrupted)
            }
        }
    })();
    if let Err(e) = &res {
        let f = RowFailure {
            id: plan.ids[k].clone(),
            name: row.name.clone(),
            bic_version: env!("CARGO_PKG_VERSION").to_string(),
            error: e.to_string(),
        };
        if stg.exists() {
            let _ = write_json(&failed, &f);
        }
    }
    res
}

/// Run the rows `selected` of `plan` (positions in its file) that are not yet complete,
/// each in `OUT/<law>/.partial/<name>/`, moved to `OUT/<law>/<name>/` when complete; in
/// parallel across rows: one worker per thread takes the most expensive remaining row
/// (largest first, so that the large systems do not start last); a large system's step
/// uses the threads that have run out of rows. Call `plan.register()` first. Returns
/// (name, result) per selected row, in the order of `selected`.
pub fn sweep(
    plan: &SweepPlan,
    selected: &[usize],
    stop: &AtomicBool,
    report: &(dyn Fn(&str, &str) + Sync),
) -> Vec<(String, RowResult)> {
    sweep_with_progress(plan, selected, stop, report, &|_| {})
}

/// [`sweep`], calling `row_done(k)` as each row `k` ends (run, skipped, failed or
/// stopped), for a progress bar.
pub fn sweep_with_progress(
    plan: &SweepPlan,
    selected: &[usize],
    stop: &AtomicBool,
    report: &(dyn Fn(&str, &str) + Sync),
    row_done: &(dyn Fn(usize) + Sync),
) -> Vec<(String, RowResult)> {
    let mut order: Vec<usize> = (0..selected.len()).collect();
    let cost: Vec<f64> = selected
        .iter()
        .map(|&k| row_cost(&plan.rows[k], &plan.base))
        .collect();
    order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]).then(a.cmp(&b)));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<RowResult>>> =
        Mutex::new((0..selected.len()).map(|_| None).collect());
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads().max(1) {
            s.spawn(|_| loop {
                let j = next.fetch_add(1, Ordering::SeqCst);
                let Some(&r) = order.get(j) else { break };
                let res = run_row(plan, selected[r], stop, report);
                results.lock().unwrap()[r] = Some(res);
                row_done(selected[r]);
            });
        }
    });
    let results = results.into_inner().unwrap();
    selected
        .iter()
        .zip(results)
        .map(|(&k, r)| {
            (
                plan.rows[k].name.clone(),
                r.unwrap_or_else(|| Err(Error::Invalid("not run".to_string()))),
            )
        })
        .collect()
}
