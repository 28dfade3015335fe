//! `bic sweep slurm`: a ready sbatch script for a job array over the rows of a conditions
//! file, with a cost model in particle-steps for each row's time (docs/scale-out.md).
//!
//! Each array task runs `bic sweep CONDITIONS --out OUT` for the row of its
//! `SLURM_ARRAY_TASK_ID`. `--signal=USR1@120` has Slurm tell the task 120 s before its
//! time limit: bic checkpoints and exits with [`EXIT_RESUME`]; the script then requeues
//! the task (`scontrol requeue`), which resumes from the checkpoint. `--requeue` lets
//! Slurm requeue a preempted task (SIGTERM: bic checkpoints the same way).

use super::error::Error;
use super::protocol::ProcessRun;
use super::rows::{row_protocol, short, SweepPlan, EXIT_RESUME};
use crate::io::atomic_write;
use std::path::{Path, PathBuf};

/// Settling time assumed by the cost model (s of simulated time): a little above the
/// median 0.35 s of the shipped runs (0.18-0.58 s, data/dem); settling ends by a kinetic
/// energy criterion, so it is not known in advance (at most the protocol's settle-max).
pub const SETTLE_ESTIMATE_S: f64 = 0.4;
/// Particle-steps per core-second assumed by default: hertz at 20 steps per contact on one
/// core of the 2-core development machine, recorder included (docs/scale-out.md).
pub const DEFAULT_RATE: f64 = 1.2e7;
/// Balls from which a row's step runs on several threads (`SimConfig::parallel_min_balls`).
pub const PARALLEL_MIN_BALLS: usize = 2000;
/// Seconds before the time limit at which Slurm sends SIGUSR1.
pub const SIGNAL_LEAD_S: u64 = 120;
/// Shortest time limit accepted (the checkpoint signal comes 120 s before it).
pub const MIN_TIME_S: u64 = 240;

/// One row's cost under the model.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RowCost {
    pub index: usize,
    pub id: String,
    pub name: String,
    pub balls: usize,
    pub settle_dt_s: f64,
    pub vibration_dt_s: f64,
    /// balls x (settling estimate / settling dt + vibration / vibration dt).
    pub particle_steps: f64,
    /// particle_steps / rate: the row's work in hours of one core.
    pub core_hours: f64,
    /// Wall time at the task's cpus (core_hours / [`speedup`]; the allocation holds
    /// cpus x wall_hours).
    pub wall_hours: f64,
}

/// Speed-up of one row on `cpus` threads assumed by the model: none below
/// [`PARALLEL_MIN_BALLS`] (the serial path), else 0.9 per thread (1.72-1.84x measured on 2
/// threads at 15,921 balls, docs/performance.md), at most one thread per 1,024 balls.
pub fn speedup(cpus: usize, balls: usize) -> f64 {
    if cpus <= 1 || balls < PARALLEL_MIN_BALLS {
        return 1.0;
    }
    (0.9 * cpus as f64).min(balls as f64 / 1024.0).max(1.0)
}

/// The cost of every row of `plan` at `rate` particle-steps per core-second on `cpus`
/// threads a task. Builds each row's initial state (feasibility and the settling step are
/// checked as a run would), so an infeasible row is refused before submission.
pub fn row_costs(plan: &SweepPlan, rate: f64, cpus: usize) -> Result<Vec<RowCost>, Error> {
    (0..plan.rows.len())
        .map(|k| {
            let row = &plan.rows[k];
            let p = row_protocol(row, &plan.base);
            let c = plan
                .condition(k)
                .map_err(|e| Error::Invalid(format!("row {k}: {e}")))?;
            let run = ProcessRun::new(c, p.clone())
                .map_err(|e| Error::Invalid(format!("row {k}: {}: {e}", row.name)))?;
            let balls = run.condition.balls;
            let particle_steps = run_steps(&run) * balls as f64;
            let core_hours = particle_steps / rate / 3600.0;
            Ok(RowCost {
                index: k,
                id: plan.ids[k].clone(),
                name: row.name.clone(),
                balls,
                settle_dt_s: run.settle_dt_s,
                vibration_dt_s: run.vibration_dt_s(),
                particle_steps,
                core_hours,
                wall_hours: core_hours / speedup(cpus, balls),
            })
        })
        .collect()
}

/// Time steps a run has still to take under the model: the rest of the settling
/// estimate ([`SETTLE_ESTIMATE_S`]) at the settling step, then the rest of the vibration
/// at its step (the whole run before its first step).
pub fn run_steps(run: &ProcessRun) -> f64 {
    use super::protocol::Phase;
    let p = &run.protocol;
    let t = run.world.time_s();
    match run.phase {
        Phase::Settle => {
            (SETTLE_ESTIMATE_S.min(p.settle_max_s) - t).max(0.0) / run.settle_dt_s
                + p.vibration_s / run.vibration_dt_s()
        }
        Phase::Vibrate { start_s } => (start_s + p.vibration_s - t).max(0.0) / run.vibration_dt_s(),
        Phase::Done { .. } => 0.0,
    }
}

/// The most particle-steps a run may be estimated at without `--yes` or `--max-steps`:
/// about 5x the largest shipped run (1.84e11, the 15,921 balls of 1 mm: 1.6 h on the
/// development machine), some 23 core-hours at [`DEFAULT_RATE`].
pub const MAX_PARTICLE_STEPS: f64 = 1e12;

/// A run's cost under the model, printed before its first step and checked against a
/// limit, so that a run of years (`--time 1e12`, `--young-gpa 1e30`, balls of 1 nm)
/// never starts without a word.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CostEstimate {
    /// Time steps still to take.
    pub steps: f64,
    pub balls: usize,
    /// steps x balls.
    pub particle_steps: f64,
    /// Wall time at [`DEFAULT_RATE`] on `threads` threads (s).
    pub wall_s: f64,
    pub threads: usize,
}

impl CostEstimate {
    pub fn of(run: &ProcessRun, threads: usize) -> CostEstimate {
        let steps = run_steps(run);
        let balls = run.condition.balls;
        let particle_steps = steps * balls as f64;
        CostEstimate {
            steps,
            balls,
            particle_steps,
            wall_s: particle_steps / DEFAULT_RATE / speedup(threads, balls),
            threads,
        }
    }

    /// Refuse a run beyond the limit: [`MAX_PARTICLE_STEPS`], or `max_steps` time steps
    /// when given (raising or lowering it); `yes` accepts any cost.
    pub fn check(&self, max_steps: Option<f64>, yes: bool) -> Result<(), Error> {
        if yes {
            return Ok(());
        }
        let over = match max_steps {
            Some(n) => self.steps > n,
            None => self.particle_steps > MAX_PARTICLE_STEPS,
        };
        if !over && self.steps.is_finite() {
            return Ok(());
        }
        let limit = match max_steps {
            Some(n) => format!("--max-steps {n:.3e} time steps"),
            None => format!(
                "the limit of {MAX_PARTICLE_STEPS:.0e} particle-steps (~{} at the model's rate)",
                format_duration(MAX_PARTICLE_STEPS / DEFAULT_RATE)
            ),
        };
        Err(Error::Invalid(format!(
            "this run is estimated at {self}, beyond {limit}; nothing was started. \
             Check --time, --d, --young-gpa, --dt and --steps-per-contact; if it is meant, give --max-steps N \
             (allow up to N time steps) or --yes"
        )))
    }
}

impl std::fmt::Display for CostEstimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.3e} steps x {} balls = {:.3e} particle-steps, ~{} on {} thread{} at {:.1e} particle-steps per core-second",
            self.steps,
            self.balls,
            self.particle_steps,
            format_duration(self.wall_s),
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            DEFAULT_RATE
        )
    }
}

/// A duration for people: `42 s`, `3.5 min`, `2.1 h`, `4.0 days`, `3.2e5 years`.
pub fn format_duration(s: f64) -> String {
    if !s.is_finite() {
        return "forever".to_string();
    }
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.1} min", s / 60.0),
        s if s < 2.0 * 86400.0 => format!("{:.1} h", s / 3600.0),
        s if s < 730.0 * 86400.0 => format!("{:.1} days", s / 86400.0),
        s if s < 1e4 * 365.25 * 86400.0 => format!("{:.1} years", s / (365.25 * 86400.0)),
        s => format!("{:.2e} years", s / (365.25 * 86400.0)),
    }
}

/// Row `k`'s particle-steps under the model (the weight of its share of a sweep's
/// progress and ETA); `None` for a row that cannot start (its run reports why).
pub fn row_particle_steps(plan: &SweepPlan, k: usize) -> Option<f64> {
    let c = plan.condition(k).ok()?;
    let run = ProcessRun::new(c, row_protocol(&plan.rows[k], &plan.base)).ok()?;
    Some(run_steps(&run) * run.condition.balls as f64)
}

/// Parse a Slurm time limit given as `HH:MM:SS` or `D-HH:MM:SS` (seconds).
pub fn parse_time(s: &str) -> Result<u64, Error> {
    let bad = || {
        Error::Invalid(format!(
            "--time = {s:?}: give HH:MM:SS or D-HH:MM:SS (e.g. 04:00:00 or 1-12:00:00), at least 00:04:00"
        ))
    };
    let (days, hms) = match s.split_once('-') {
        Some((d, rest)) => (d.parse::<u64>().map_err(|_| bad())?, rest),
        None => (0, s),
    };
    let parts: Vec<&str> = hms.split(':').collect();
    if parts.len() != 3
        || parts
            .iter()
            .any(|p| p.is_empty() || p.len() > 2 && p != &parts[0])
    {
        return Err(bad());
    }
    let num = |p: &str| p.parse::<u64>().map_err(|_| bad());
    let (h, m, sec) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
    if m >= 60 || sec >= 60 || (days > 0 && h >= 24) {
        return Err(bad());
    }
    let t = days * 86400 + h * 3600 + m * 60 + sec;
    if t < MIN_TIME_S {
        return Err(Error::Invalid(format!(
            "--time = {s}: at least 00:04:00 (Slurm asks the task to checkpoint {SIGNAL_LEAD_S} s before the limit)"
        )));
    }
    Ok(t)
}

/// A time limit in Slurm's form.
pub fn format_time(t: u64) -> String {
    let (d, r) = (t / 86400, t % 86400);
    let hms = format!("{:02}:{:02}:{:02}", r / 3600, r % 3600 / 60, r % 60);
    if d > 0 {
        format!("{d}-{hms}")
    } else {
        hms
    }
}

/// The time limit the model suggests for tasks whose longest row takes `wall_hours`:
/// x 1.5 plus 5 minutes (start-up, the checkpoint margin), rounded up to 5 minutes, at
/// least 10 minutes. A row longer than its limit is not lost: it checkpoints at the
/// signal and continues after its requeue.
pub fn suggested_time_s(wall_hours: f64) -> u64 {
    let s = wall_hours * 3600.0 * 1.5 + 300.0;
    ((s / 300.0).ceil() as u64 * 300).max(600)
}

/// Options of `bic sweep slurm`.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// `HH:MM:SS` or `D-HH:MM:SS`; `None`: from the cost model.
    pub time: Option<String>,
    pub cpus_per_task: usize,
    pub max_parallel: Option<usize>,
    /// Particle-steps per core-second of the cost model.
    pub rate: f64,
    /// The bic binary the tasks run (absolute; on a file system the nodes share).
    pub bic: PathBuf,
    /// The sweep's protocol as `bic sweep` flags (they must give `plan.base` again).
    pub protocol_flags: Vec<String>,
}

/// What `bic sweep slurm` wrote.
#[derive(Clone, Debug)]
pub struct SlurmJob {
    pub script: PathBuf,
    pub costs: Vec<RowCost>,
    pub time_limit_s: u64,
    /// Whether the limit came from the cost model (not `--time`).
    pub time_from_model: bool,
    pub total_core_hours: f64,
    pub array: String,
}

/// Quote for a POSIX shell.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/._-+=:,@%".contains(&b))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> Result<PathBuf, Error> {
    std::path::absolute(p).map_err(|e| Error::io(p, e))
}

/// Check the options and every row, record the sweep (`OUT/<law>/sweep.json`, see
/// [`SweepPlan::register`]) and write `OUT/<law>/sweep.sbatch` (and `OUT/<law>/logs/`)
/// for `plan`. `out` is the sweep's --out.
/// The options `write_sbatch` cannot work with, named with their allowed range.
fn check_options(o: &SlurmOptions) -> Result<(), Error> {
    if o.cpus_per_task == 0 || o.cpus_per_task > 4096 {
        return Err(Error::Invalid(format!(
            "--cpus-per-task = {}: must be in 1..=4096",
            o.cpus_per_task
        )));
    }
    if o.max_parallel == Some(0) {
        return Err(Error::Invalid(
            "--max-parallel = 0: must be >= 1 (tasks of the array at once)".to_string(),
        ));
    }
    if !(o.rate.is_finite() && o.rate > 0.0) {
        return Err(Error::Invalid(format!(
            "--rate = {}: must be > 0 (particle-steps per core-second)",
            o.rate
        )));
    }
    if let Some(p) = &o.partition {
        if p.is_empty()
            || !p
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"_-.,".contains(&b))
        {
            return Err(Error::Invalid(format!(
                "--partition = {p:?}: a Slurm partition name (letters, digits, '_', '-', '.', comma-separated)"
            )));
        }
    }
    Ok(())
}

/// `bic-<conditions file stem>`, with characters Slurm's job names do not take as `_`.
fn job_name(plan: &SweepPlan) -> String {
    let stem = plan
        .conditions
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".to_string());
    format!("bic-{stem}")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The script's shell part: run the row under srun, wait through SIGTERM, requeue on
/// the resume status.
fn run_section(cmd: &str, script: &str) -> String {
    format!(
        r#"
set -u
# One thread per allocated cpu (rayon, the pool bic's parallel step uses).
export RAYON_NUM_THREADS=${{SLURM_CPUS_PER_TASK:-1}}
echo "[slurm] array task ${{SLURM_ARRAY_TASK_ID}} (job ${{SLURM_JOB_ID}}, restart ${{SLURM_RESTART_COUNT:-0}}) on $(hostname) at $(date -u +%FT%TZ)"
# SIGTERM (preemption, scancel, the time limit) reaches this shell as well as bic: keep
# waiting for bic, which writes its checkpoint and exits {EXIT_RESUME}.
trap 'echo "[slurm] SIGTERM: waiting for bic to checkpoint"' TERM
# The row comes from SLURM_ARRAY_TASK_ID; bic refuses a conditions file changed since
# submission (--conditions-sha256) and a run folder of another row.
srun --ntasks=1 --cpus-per-task="${{SLURM_CPUS_PER_TASK:-1}}" {cmd} &
pid=$!
rc=0; wait "$pid" || rc=$?
while [ "$rc" -gt 128 ] && kill -0 "$pid" 2>/dev/null; do rc=0; wait "$pid" || rc=$?; done
echo "[slurm] bic exited with status $rc at $(date -u +%FT%TZ)"
if [ "$rc" -eq {EXIT_RESUME} ]; then
  # Checkpointed (SIGUSR1 {SIGNAL_LEAD_S} s before the time limit, or SIGTERM): run again.
  echo "[slurm] requeueing task ${{SLURM_ARRAY_TASK_ID}} to resume from its checkpoint"
  scontrol requeue "$SLURM_JOB_ID" && exit 0
  echo "[slurm] scontrol requeue failed: resubmit with sbatch --array=${{SLURM_ARRAY_TASK_ID}} {script}" >&2
fi
exit "$rc"
"#,
        cmd = cmd,
        script = script
    )
}

pub fn write_sbatch(plan: &SweepPlan, out: &Path, o: &SlurmOptions) -> Result<SlurmJob, Error> {
    check_options(o)?;
    let given = o.time.as_deref().map(parse_time).transpose()?;
    let costs = row_costs(plan, o.rate, o.cpus_per_task)?;
    let longest = costs.iter().map(|c| c.wall_hours).fold(0.0, f64::max);
    let time_limit_s = given.unwrap_or_else(|| suggested_time_s(longest));
    let total_core_hours: f64 = costs.iter().map(|c| c.core_hours).sum();
    let n = plan.rows.len();
    let array = match o.max_parallel {
        Some(k) => format!("0-{}%{k}", n - 1),
        None => format!("0-{}", n - 1),
    };
    let law_dir = absolute(&plan.law_dir)?;
    if law_dir.to_string_lossy().contains(char::is_whitespace) {
        return Err(Error::Invalid(format!(
            "--out = {}: a path with white space cannot go into the script's #SBATCH --output line; choose another",
            out.display()
        )));
    }
    // Everything checked (options, every row's feasibility): record the sweep, or check
    // it against the one recorded (a changed conditions file is refused).
    plan.register()?;
    let logs = law_dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| Error::io(&logs, e))?;
    let conditions = absolute(&plan.conditions)?;
    let out = absolute(out)?;
    let job_name = job_name(plan);
    let q = |p: &Path| sh_quote(&p.display().to_string());
    let mut cmd = vec![
        q(&o.bic),
        "sweep".to_string(),
        q(&conditions),
        "--out".to_string(),
        q(&out),
    ];
    cmd.extend(o.protocol_flags.iter().map(|f| sh_quote(f)));
    cmd.push("--conditions-sha256".to_string());
    cmd.push(plan.sha256.clone());
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# Written by `bic sweep slurm` (bic {}): a job array over the {n} rows of\n# {} (sha256 {}), law {}, results in {}.\n",
        env!("CARGO_PKG_VERSION"),
        conditions.display(),
        plan.sha256,
        plan.base.law.kind.name(),
        law_dir.display()
    ));
    s.push_str(&format!(
        "# Submit: sbatch {}\n# Progress: bic sweep status {}    Results: bic sweep merge {}\n",
        q(&law_dir.join("sweep.sbatch")),
        q(&out),
        q(&out)
    ));
    s.push_str(&format!("#SBATCH --job-name={job_name}\n"));
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str(&format!("#SBATCH --time={}\n", format_time(time_limit_s)));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task));
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    s.push_str(&format!("#SBATCH --signal=USR1@{SIGNAL_LEAD_S}\n"));
    s.push_str("#SBATCH --requeue\n");
    s.push_str("#SBATCH --open-mode=append\n");
    s.push_str(&format!(
        "#SBATCH --output={}\n",
        logs.join("%A_%a.out").display()
    ));
    s.push_str(&format!(
        "#\n# Cost model (docs/scale-out.md): particle-steps = balls x ({SETTLE_ESTIMATE_S} s / settling dt +\n# vibration / dt), at {:.3e} particle-steps per core-second; wall at {} cpus a task.\n# Total {:.3} core-hours; the time limit {} ({}).\n",
        o.rate,
        o.cpus_per_task,
        total_core_hours,
        format_time(time_limit_s),
        if given.is_some() {
            "--time".to_string()
        } else {
            format!(
                "the longest row's {:.3} h x 1.5 + 5 min, rounded up to 5 min",
                longest
            )
        }
    ));
    s.push_str(
        "# row  id                name                       balls  particle-steps   core-h   wall-h\n",
    );
    for c in &costs {
        s.push_str(&format!(
            "# {:>3}  {}  {:<24}  {:>6}  {:>14.4e}  {:>7.4}  {:>7.4}\n",
            c.index, c.id, c.name, c.balls, c.particle_steps, c.core_hours, c.wall_hours
        ));
    }
    s.push_str(&run_section(
        &cmd.join(" "),
        &q(&law_dir.join("sweep.sbatch")),
    ));
    let script = law_dir.join("sweep.sbatch");
    atomic_write(&script, s.as_bytes()).map_err(|e| Error::io(&script, e))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755));
    }
    Ok(SlurmJob {
        script,
        costs,
        time_limit_s,
        time_from_model: given.is_none(),
        total_core_hours,
        array,
    })
}

/// A one-line account of the conditions file for messages.
pub fn describe(plan: &SweepPlan) -> String {
    format!(
        "{} rows of {} (sha256 {}), law {}",
        plan.rows.len(),
        plan.conditions.display(),
        short(&plan.sha256),
        plan.base.law.kind.name()
    )
}
