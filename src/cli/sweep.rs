//! `bic sweep` and its `slurm`, `merge`, `status` subcommands.

use super::args::ProtocolArgs;
use super::{stop_flag, Interrupted};
use crate::{Cli, Cmd};
use anyhow::{bail, Result};
use clap::{Parser, Subcommand};

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    cmd: Option<SweepCmd>,
    #[command(flatten)]
    run: SweepRunArgs,
}

#[derive(clap::Args)]
struct SweepRunArgs {
    /// Conditions CSV (name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact[,settle_steps_per_contact][,seed]).
    #[arg(required = true)]
    conditions: Option<std::path::PathBuf>,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Output root; results go to OUT/<law>/<name>/ (OUT/<law>/sweep.json records the sweep).
    #[arg(long, default_value = "data/dem")]
    out: std::path::PathBuf,
    /// Rows to run: positions from 0 (`3`), inclusive ranges (`0..11`, `0-11`), row ids or
    /// names, comma-separated. Default: the row of SLURM_ARRAY_TASK_ID when set, else all.
    #[arg(long)]
    rows: Option<String>,
    /// Only rows whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// Skip rows with these names (comma-separated).
    #[arg(long, value_delimiter = ',')]
    skip: Vec<String>,
    /// Refuse to run unless the conditions file has this SHA-256 (the Slurm script passes
    /// the file's hash at submission).
    #[arg(long)]
    conditions_sha256: Option<String>,
    /// Run rows estimated beyond the cost limit (1e12 particle-steps a row). Tasks of a
    /// Slurm array (SLURM_ARRAY_TASK_ID set) are not checked: `sweep slurm` costed them.
    #[arg(long)]
    yes: bool,
}

// Parsed once per process: the size of the Slurm variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum SweepCmd {
    /// Write OUT/<law>/sweep.sbatch, a Slurm job array over the rows (time limit from a
    /// cost model in particle-steps, --signal=USR1@120 to checkpoint before the limit,
    /// --requeue to resume), and print how to submit it.
    Slurm(SlurmArgs),
    /// Check every row of one or more sweep outputs (missing, failed, duplicated, mixed
    /// versions or settings) and write merged.csv and merged_summaries.json (the
    /// summaries without their wall-clock fields).
    Merge {
        /// Sweep output folders (the --out of the sweeps, or their <law>/ folders).
        #[arg(required = true)]
        dirs: Vec<std::path::PathBuf>,
        /// Folder for the merged files (default: the first sweep's <law>/ folder).
        #[arg(long)]
        to: Option<std::path::PathBuf>,
    },
    /// Progress of every row of a sweep: complete, running, interrupted, failed, pending.
    Status {
        /// The sweep's --out (or its <law>/ folder).
        dir: std::path::PathBuf,
        /// Print one JSON object (the sweep, every row's state and detail, the counts).
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::Args)]
// `--time` is the Slurm time limit here; the rows' vibration time is --vibration-time.
#[command(mut_arg("time", |a| a
    .long("vibration-time")
    .help("Vibration time (s) of the rows without their own (bic sweep's --time)")))]
struct SlurmArgs {
    /// Conditions CSV.
    conditions: std::path::PathBuf,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Output root on a file system the nodes share; results go to OUT/<law>/<name>/.
    #[arg(long)]
    out: std::path::PathBuf,
    /// Slurm partition (default: the cluster's).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of each task, HH:MM:SS or D-HH:MM:SS (default: from the cost model, the
    /// longest row x 1.5 + 5 min). A row longer than it resumes after its requeue.
    #[arg(id = "time_limit", long = "time", value_name = "HH:MM:SS")]
    time_limit: Option<String>,
    /// Cpus of each task (threads of a row's step from 2,000 balls).
    #[arg(long, default_value_t = 1)]
    cpus_per_task: usize,
    /// Tasks of the array running at once (`--array=0-N%K`).
    #[arg(long)]
    max_parallel: Option<usize>,
    /// Cost model: particle-steps per core-second.
    #[arg(long, default_value_t = bic::process::slurm::DEFAULT_RATE)]
    rate: f64,
}

pub fn sweep(a: SweepArgs) -> Result<()> {
    match a.cmd {
        None => sweep_run(a.run),
        Some(SweepCmd::Slurm(s)) => sweep_slurm(s),
        Some(SweepCmd::Merge { dirs, to }) => {
            let m = bic::process::merge::merge(&dirs, to.as_deref())?;
            println!(
                "merged {} rows of {} (sha256 {}, bic {}, law {}) from {}: {} and {} (without the wall-clock fields {})",
                m.rows,
                m.manifest.conditions,
                bic::process::rows::short(&m.manifest.conditions_sha256),
                m.manifest.bic_version,
                m.manifest.law,
                m.law_dirs
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                m.csv.display(),
                m.json.display(),
                bic::process::merge::WALL_CLOCK_FIELDS.join(", ")
            );
            Ok(())
        }
        Some(SweepCmd::Status { dir, json }) => {
            use bic::process::merge::{status, status_json, STATE_WORDS};
            let (law_dir, m, rows) = status(&dir)?;
            if json {
                let v = status_json(&law_dir, &m, &rows);
                println!("{}", serde_json::to_string_pretty(&v)?);
                return Ok(());
            }
            println!(
                "{}: {} rows of {} (sha256 {}), law {}, bic {}",
                law_dir.display(),
                m.rows.len(),
                m.conditions,
                bic::process::rows::short(&m.conditions_sha256),
                m.law,
                m.bic_version
            );
            println!("  row  id                name                      state");
            let mut counts = std::collections::BTreeMap::new();
            for (e, st) in &rows {
                *counts.entry(st.word()).or_insert(0) += 1;
                let detail = st.detail().map(|d| format!(": {d}")).unwrap_or_default();
                println!(
                    "  {:>3}  {}  {:<24}  {}{detail}",
                    e.index,
                    e.id,
                    e.name,
                    st.word()
                );
            }
            println!(
                "{}",
                STATE_WORDS
                    .iter()
                    .map(|w| format!("{} {w}", counts.get(w).copied().unwrap_or(0)))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            Ok(())
        }
    }
}

fn sweep_run(a: SweepRunArgs) -> Result<()> {
    use bic::process::rows::SweepPlan;
    use bic::process::sweep::{sweep_with_progress, RowDone};
    let conditions = a.conditions.expect("clap requires CONDITIONS");
    let plan = SweepPlan::load(&conditions, &a.protocol.protocol()?, &a.out)?;
    if let Some(want) = &a.conditions_sha256 {
        if !want.eq_ignore_ascii_case(&plan.sha256) {
            bail!(
                "{}: the conditions file changed since submission: its sha256 is {} now, {} when the sweep was submitted (--conditions-sha256); restore it, or submit again with another --out",
                conditions.display(),
                plan.sha256,
                want
            );
        }
    }
    let spec = match (&a.rows, std::env::var("SLURM_ARRAY_TASK_ID")) {
        (Some(s), _) => Some(("--rows", s.clone())),
        (None, Ok(t)) => Some(("SLURM_ARRAY_TASK_ID", t)),
        (None, Err(_)) => None,
    };
    let mut selected: Vec<usize> = match &spec {
        Some((from, s)) => plan
            .select(s)
            .map_err(|e| anyhow::anyhow!("{from} = {s}: {e}"))?,
        None => (0..plan.rows.len()).collect(),
    };
    if let Some(o) = &a.only {
        selected.retain(|&k| plan.rows[k].name.contains(o.as_str()));
    }
    selected.retain(|&k| !a.skip.contains(&plan.rows[k].name));
    plan.register()?;
    if let Some((from, s)) = &spec {
        eprintln!(
            "sweep: rows {s} ({from}): {}",
            selected
                .iter()
                .map(|&k| format!("{k} {}", plan.rows[k].name))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if !a.yes && std::env::var_os("SLURM_ARRAY_TASK_ID").is_none() {
        check_row_costs(&plan, &selected)?;
    }
    let stop = stop_flag();
    let t0 = std::time::Instant::now();
    let bar = rows_bar(&plan, &selected);
    let res = sweep_with_progress(
        &plan,
        &selected,
        &stop,
        // suspend, not println: a hidden bar (stderr not a terminal) drops println's lines.
        &|name, msg| bar.suspend(|| eprintln!("[{name}] {msg}")),
        &|k| {
            bar.inc(bar_weight(&plan, k));
            bar.set_message(format!("row {} done", plan.rows[k].name));
        },
    );
    bar.finish_and_clear();
    eprintln!(
        "sweep: {} conditions, {:.0} s wall on {} threads",
        res.len(),
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    let (mut failed, mut stopped) = (0, 0);
    for (name, r) in &res {
        match r {
            Err(e) => {
                eprintln!("[{name}] error: {e}");
                failed += 1;
            }
            Ok(RowDone::Interrupted | RowDone::NotStarted) => stopped += 1,
            Ok(_) => {}
        }
    }
    if failed > 0 {
        bail!("{failed} of {} conditions failed", res.len());
    }
    if stopped > 0 {
        eprintln!("sweep: {stopped} of {} rows not complete", res.len());
        return Err(Interrupted::rerun().into());
    }
    Ok(())
}

/// Refuse the sweep when a selected row is estimated beyond the cost limit, naming it.
fn check_row_costs(plan: &bic::process::rows::SweepPlan, selected: &[usize]) -> Result<()> {
    use bic::process::slurm::{
        format_duration, row_particle_steps, DEFAULT_RATE, MAX_PARTICLE_STEPS,
    };
    for &k in selected {
        if let Some(p) =
            row_particle_steps(plan, k).filter(|p| p.is_nan() || *p > MAX_PARTICLE_STEPS)
        {
            bail!(
                "{}: row {k} ({}) is estimated at {p:.3e} particle-steps (~{} of one core), beyond the limit of {MAX_PARTICLE_STEPS:.0e}; nothing was started. \
                 Check its vibration_s, d_mm and steps_per_contact; if it is meant, give --yes (or run it as a Slurm array: bic sweep slurm)",
                plan.conditions.display(),
                plan.rows[k].name,
                format_duration(p / DEFAULT_RATE)
            );
        }
    }
    Ok(())
}

/// A row's weight in the progress bar: its particle-steps under the slurm cost model, in
/// millions (at least 1), so that the ETA counts a 15,921-ball row as the long one.
fn bar_weight(plan: &bic::process::rows::SweepPlan, k: usize) -> u64 {
    bic::process::slurm::row_particle_steps(plan, k).map_or(1, |p| (p / 1e6).max(1.0) as u64)
}

/// The sweep's progress over rows on a terminal (hidden when stderr is not one), with
/// an ETA weighted by the cost model; the estimate is printed before it.
fn rows_bar(plan: &bic::process::rows::SweepPlan, selected: &[usize]) -> indicatif::ProgressBar {
    let total: u64 = selected.iter().map(|&k| bar_weight(plan, k)).sum();
    eprintln!(
        "sweep: {} rows, cost estimate {:.3e} particle-steps (~{} of one core at {:.1e} particle-steps per core-second)",
        selected.len(),
        total as f64 * 1e6,
        bic::process::slurm::format_duration(total as f64 * 1e6 / bic::process::slurm::DEFAULT_RATE),
        bic::process::slurm::DEFAULT_RATE
    );
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% of the estimated cost, {msg}; elapsed {elapsed} eta {eta}",
        )
        .expect("valid template"),
    );
    bar.set_message(format!("{} rows", selected.len()));
    bar
}

fn sweep_slurm(a: SlurmArgs) -> Result<()> {
    use bic::process::rows::SweepPlan;
    use bic::process::slurm::{describe, format_time, write_sbatch, SlurmOptions};
    let base = a.protocol.protocol()?;
    let flags = a.protocol.to_flags();
    // The tasks must run under exactly these settings: parse the flags back.
    let again = Cli::try_parse_from(
        ["bic", "sweep", "x.csv"]
            .into_iter()
            .map(String::from)
            .chain(flags.iter().cloned()),
    )?;
    match again.cmd {
        Cmd::Sweep(SweepArgs { cmd: None, run })
            if run.protocol.protocol().ok().as_ref() == Some(&base) => {}
        _ => bail!("internal: the sweep flags {flags:?} do not give these settings again"),
    }
    let plan = SweepPlan::load(&a.conditions, &base, &a.out)?;
    let bic = std::env::current_exe()?;
    let opts = SlurmOptions {
        partition: a.partition,
        time: a.time_limit,
        cpus_per_task: a.cpus_per_task,
        max_parallel: a.max_parallel,
        rate: a.rate,
        bic,
        protocol_flags: flags,
    };
    let job = write_sbatch(&plan, &a.out, &opts)?;
    let big = job
        .costs
        .iter()
        .max_by(|x, y| x.wall_hours.total_cmp(&y.wall_hours))
        .expect("a plan has rows");
    println!("wrote {}: {}", job.script.display(), describe(&plan));
    println!(
        "cost model: {:.3} core-hours in all at {:.3e} particle-steps per core-second; longest row {} ({} balls): {:.3} core-hours, {:.3} h wall at {} cpus",
        job.total_core_hours,
        opts.rate,
        big.name,
        big.balls,
        big.core_hours,
        big.wall_hours,
        opts.cpus_per_task
    );
    println!(
        "array {}, time limit {} a task ({}), SIGUSR1 120 s before it: checkpoint, requeue, resume",
        job.array,
        format_time(job.time_limit_s),
        if job.time_from_model {
            "from the cost model"
        } else {
            "--time"
        }
    );
    println!("submit:   sbatch {}", job.script.display());
    println!("progress: bic sweep status {}", a.out.display());
    println!("results:  bic sweep merge {}", a.out.display());
    Ok(())
}
