//! `bic bench`: end-to-end throughput of the vibrating chamber (`bic::bench`).

use anyhow::Result;
use bic::bench::{BenchResult, BenchWindow};
use bic::dem::law::LawKind;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[arg(long, default_value_t = 5.0)]
    d: f64,
    #[arg(long, default_value_t = 125)]
    balls: usize,
    #[arg(long, default_value = "hertz", value_parser = LawKind::value_parser())]
    law: LawKind,
    /// Time step (s); default: the law's default.
    #[arg(long)]
    dt: Option<f64>,
    /// Steps per contact (instead of --dt; default: the law's)
    #[arg(long)]
    steps_per_contact: Option<f64>,
    /// Verlet skin of the timed blocks as a fraction of d (default: the protocol's,
    /// from dt and the reference speed)
    #[arg(long)]
    skin_d: Option<f64>,
    /// Steps per timed block (default: --block-cycles of vibration).
    #[arg(long)]
    steps: Option<u64>,
    /// Vibration cycles per timed block (default: hertz 1, linear 0.05).
    #[arg(long)]
    block_cycles: Option<f64>,
    /// Settle (untimed) at dt x this factor (default: the protocol's settling step).
    #[arg(long)]
    settle_dt_factor: Option<f64>,
    /// Cap on the (untimed) settling time, s (default: the protocol's 1 s).
    #[arg(long)]
    settle_max_s: Option<f64>,
    /// Time alternating blocks under these thread counts, e.g. 1,2 (parallel speed-up).
    #[arg(long, value_delimiter = ',')]
    compare_threads: Vec<usize>,
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Serial code path whatever the ball count (default: parallel from 2,000 balls).
    #[arg(long)]
    serial_path: bool,
    /// After each block, time this many independent one-thread copies of the next
    /// block at once against one alone: what the cores give to independent work, the
    /// ceiling for --compare-threads (0 = off).
    #[arg(long, default_value_t = 0)]
    copies: usize,
    /// With --compare-threads: time each count above 1 also on rayon's shared pool
    /// (work stealing, as `bic sweep` runs a large row) besides the dedicated team.
    #[arg(long)]
    compare_shared: bool,
    /// Start from the checkpoint of this run directory (a `simulate` or `sweep` row
    /// interrupted while vibrating, or a `--save-state` directory; a finished row keeps
    /// no checkpoint): its balls, law, dt and state instead of a newly settled bed
    /// (--d, --balls, --law, --dt and the settle options are then not used).
    #[arg(long)]
    from: Option<std::path::PathBuf>,
    /// Save the state the timed blocks start from as a run directory (for a later
    /// `--from`: the same state again without settling a new bed).
    #[arg(long)]
    save_state: Option<std::path::PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long)]
    json: bool,
}

impl BenchArgs {
    fn window(&self) -> BenchWindow {
        let def = BenchWindow::default_for(self.law);
        BenchWindow {
            dt_s: self.dt,
            steps_per_contact: self.steps_per_contact,
            skin_d: self.skin_d,
            steps: self.steps,
            block_cycles: self.block_cycles.unwrap_or(def.block_cycles),
            repeats: self.repeats,
            settle_dt_factor: self.settle_dt_factor,
            settle_max_s: self.settle_max_s,
            thread_counts: self.compare_threads.clone(),
            serial_path: self.serial_path,
            copies: self.copies,
            compare_shared: self.compare_shared,
            from_run: self.from.clone(),
            save_state: self.save_state.clone(),
        }
    }
}

fn win_copies(r: &BenchResult) -> usize {
    r.copies
        .first()
        .map_or(0, |c| c.each_particle_steps_per_s.len())
}

pub fn bench(a: BenchArgs) -> Result<()> {
    let (d, balls, law, threads, json) = (a.d, a.balls, a.law, a.threads, a.json);
    let win = a.window();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()?;
    let r = pool.install(|| bic::bench::throughput(d * 1e-3, balls, law, win))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "{} balls of {} mm, {} law, dt = {:.3e} s, skin {:.4} d ({:.0} list builds per simulated s), {} threads, settled {:.3} s ({:.3e} particle-steps/s at dt {:.3e} s), timed from t = {:.4} s: median {:.3e} particle-steps/s over {} x {} steps ({:.3} cycles each; {:.2e} simulated s per wall s); engine alone {:.3e}; peak memory {} MB; all: {:?}",
            r.balls,
            r.d_mm,
            r.law,
            r.dt_s,
            r.skin_m / (r.d_mm * 1e-3),
            r.list_builds_per_simulated_s,
            r.threads,
            r.settle_s,
            r.settle_particle_steps_per_s,
            r.settle_dt_s,
            r.timed_from_s,
            r.median_particle_steps_per_s,
            r.repeats,
            r.steps_per_repeat,
            r.block_cycles,
            r.simulated_s_per_wall_s,
            r.engine_only_particle_steps_per_s,
            r.peak_rss_kb / 1024,
            r.particle_steps_per_s.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>()
        );
        if let Some(f) = r.copies_throughput_factor {
            println!(
                "  {} one-thread copies at once: median throughput factor {:.3} (sum of their rates / one alone), blocks {:?}",
                win_copies(&r),
                f,
                r.copies
                    .iter()
                    .map(|c| format!("{:.3}", c.throughput_factor))
                    .collect::<Vec<_>>()
            );
        }
        for tb in &r.by_threads {
            println!(
                "  {} threads{}: median {:.3e} particle-steps/s, paired speed-up {:.3} (median over blocks), blocks {:?}",
                tb.threads,
                if tb.shared { " (shared pool)" } else { "" },
                tb.median_particle_steps_per_s,
                tb.median_speedup_vs_first,
                tb.particle_steps_per_s
                    .iter()
                    .map(|x| format!("{x:.3e}"))
                    .collect::<Vec<_>>()
            );
            if tb.handoff_median_ns.iter().any(|&ns| ns > 0.0) {
                println!(
                    "    phase hand-off medians (ns; ~200-400 cores close, ~1,400 far apart): {:?}",
                    tb.handoff_median_ns
                        .iter()
                        .map(|x| format!("{x:.0}"))
                        .collect::<Vec<_>>()
                );
            }
        }
    }
    Ok(())
}
