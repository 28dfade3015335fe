//! Running conditions to completion with checkpoints, one or many (a sweep over a CSV of
//! conditions, in parallel across conditions, skipping finished ones, resuming the rest).

use super::condition::{Amount, Condition};
use super::output::Summary;
use super::protocol::{Checkpoint, ProcessRun, Protocol};
use crate::io::atomic_write;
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

/// A checkpoint file starts with this tag and [`CHECKPOINT_FORMAT`] (little-endian u32),
/// then the bincode of [`Checkpoint`].
pub const CHECKPOINT_MAGIC: &[u8; 4] = b"BICK";
/// The layout of [`Checkpoint`] (bincode is not self-describing): raised whenever a
/// field of the run's state, protocol or recorder changes, independently of the crate
/// version. 2: impact points and footprints, substrate map options (format 1 had no
/// header).
pub const CHECKPOINT_FORMAT: u32 = 2;

pub fn write_checkpoint(run: &ProcessRun, dir: &Path) -> Result<PathBuf, String> {
    let mut bytes = CHECKPOINT_MAGIC.to_vec();
    bytes.extend_from_slice(&CHECKPOINT_FORMAT.to_le_bytes());
    bincode::serialize_into(&mut bytes, &run.checkpoint()).map_err(|e| e.to_string())?;
    let p = dir.join(CHECKPOINT_FILE);
    atomic_write(&p, &bytes).map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(p)
}

pub fn read_checkpoint(dir: &Path) -> Result<ProcessRun, String> {
    let p = dir.join(CHECKPOINT_FILE);
    let bytes =
        std::fs::read(&p).map_err(|e| format!("{}: {e} (nothing to resume)", p.display()))?;
    let format = match bytes.get(..8) {
        Some(h) if &h[..4] == CHECKPOINT_MAGIC => u32::from_le_bytes([h[4], h[5], h[6], h[7]]),
        _ => 1,
    };
    if format != CHECKPOINT_FORMAT {
        return Err(format!(
            "{}: checkpoint format {format}, this bic reads format {CHECKPOINT_FORMAT}: resume it with the bic that wrote it, or start the run again",
            p.display()
        ));
    }
    let c: Checkpoint = bincode::deserialize(&bytes[8..])
        .map_err(|e| format!("{}: not a bic checkpoint ({e})", p.display()))?;
    if c.version != env!("CARGO_PKG_VERSION") {
        return Err(format!(
            "{}: written by bic {}, this is {}",
            p.display(),
            c.version,
            env!("CARGO_PKG_VERSION")
        ));
    }
    ProcessRun::from_checkpoint(c)
}

/// Run to completion (or until `stop`), checkpointing every `checkpoint_every_s` of wall time
/// and on stop; `progress(fraction, simulated_s)` is called between chunks.
pub fn run_to_dir(
    run: &mut ProcessRun,
    dir: &Path,
    stop: &AtomicBool,
    checkpoint_every_s: f64,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<Outcome, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut last = Instant::now();
    let chunk = 2000;
    while !run.is_done() {
        run.advance(chunk, stop)?;
        progress(
            (run.world.time_s / run.planned_end_s()).min(1.0),
            run.world.time_s,
        );
        if stop.load(Ordering::Relaxed) {
            let checkpoint = write_checkpoint(run, dir)?;
            return Ok(Outcome::Interrupted {
                checkpoint,
                simulated_s: run.world.time_s,
            });
        }
        if last.elapsed().as_secs_f64() > checkpoint_every_s {
            write_checkpoint(run, dir)?;
            last = Instant::now();
        }
    }
    let s = run
        .write_outputs(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(dir.join(CHECKPOINT_FILE));
    Ok(Outcome::Completed(Box::new(s)))
}

/// One row of a conditions file.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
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
}

pub fn read_conditions(path: &Path) -> Result<Vec<ConditionRow>, String> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (k, r) in rdr.deserialize::<ConditionRow>().enumerate() {
        let row = r.map_err(|e| format!("{}: row {}: {e}", path.display(), k + 1))?;
        if row.balls.is_none() && row.ff.is_none() {
            return Err(format!(
                "{}: row {} ({}): give balls or ff",
                path.display(),
                k + 1,
                row.name
            ));
        }
        out.push(row);
    }
    Ok(out)
}

pub fn row_condition(row: &ConditionRow) -> Result<Condition, String> {
    let amount = match (row.balls, row.ff) {
        (Some(b), _) => Amount::Balls(b),
        (None, Some(f)) => Amount::FillFraction(f),
        (None, None) => return Err(format!("{}: give balls or ff", row.name)),
    };
    let c = Condition::paper(row.d_mm * 1e-3, amount).map_err(|e| format!("{}: {e}", row.name))?;
    super::feasibility::require(&c).map_err(|e| format!("{}: {e}", row.name))?;
    Ok(c)
}

/// A row's outcome: its summary, `None` when skipped (complete) or interrupted.
pub type RowResult = Result<Option<Summary>, String>;

/// Rough relative cost of a row (particle-steps): balls x simulated time / dt, with
/// dt proportional to d / steps-per-contact and ~0.3 s of settling. Used only to start
/// the most expensive rows first.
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

/// Run every row not yet complete under `out/<law>/<name>/`, in parallel across rows:
/// one worker per thread takes the most expensive remaining row (largest first, so that
/// the large systems do not start last); a large system's step uses the threads that
/// have run out of rows. Returns (name, result) per row in file order.
pub fn sweep(
    rows: &[ConditionRow],
    base: &Protocol,
    out: &Path,
    stop: &AtomicBool,
    report: &(dyn Fn(&str, &str) + Sync),
) -> Vec<(String, RowResult)> {
    let mut order: Vec<usize> = (0..rows.len()).collect();
    let cost: Vec<f64> = rows.iter().map(|r| row_cost(r, base)).collect();
    order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]).then(a.cmp(&b)));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<RowResult>>> =
        Mutex::new((0..rows.len()).map(|_| None).collect());
    let run_row = |row: &ConditionRow| -> RowResult {
        let dir = out.join(base.law.kind.name()).join(&row.name);
        let res = (|| {
            if dir.join("summary.json").exists() {
                report(&row.name, "already complete, skipped");
                return Ok(None);
            }
            let mut run = if dir.join(CHECKPOINT_FILE).exists() {
                report(&row.name, "resuming from checkpoint");
                read_checkpoint(&dir)?
            } else {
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
                ProcessRun::new(row_condition(row)?, p)?
            };
            // Several rows run at once: a large row's step shares the threads (work
            // stealing) instead of holding a team of its own.
            run.world.share_threads(true);
            report(
                &row.name,
                &format!(
                    "running: {} balls, dt = {:.3e} s (settling {:.3e} s)",
                    run.condition.balls,
                    run.vibration_dt_s(),
                    run.settle_dt_s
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
            match run_to_dir(&mut run, &dir, stop, 120.0, &mut progress)? {
                Outcome::Completed(s) => {
                    report(
                        &row.name,
                        &format!(
                            "done in {:.0} s: mean peak stress {:.0} MPa, {:.0} top impacts/s",
                            s.run.wall_time_s,
                            s.top.stress_peak_mpa.mean,
                            s.top.top_impacts_per_s.unwrap_or(0.0)
                        ),
                    );
                    Ok(Some(*s))
                }
                Outcome::Interrupted { simulated_s, .. } => {
                    report(
                        &row.name,
                        &format!("interrupted at {simulated_s:.4} s, checkpoint written"),
                    );
                    Ok(None)
                }
            }
        })();
        res
    };
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads().max(1) {
            s.spawn(|_| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(&r) = order.get(k) else { break };
                let res = run_row(&rows[r]);
                results.lock().unwrap()[r] = Some(res);
            });
        }
    });
    let results = results.into_inner().unwrap();
    rows.iter()
        .zip(results)
        .map(|(row, r)| {
            (
                row.name.clone(),
                r.unwrap_or_else(|| Err("not run".to_string())),
            )
        })
        .collect()
}
