//! `bic` command line: parsing and printing only; the work is in the library.

use anyhow::{bail, Result};
use bic::dem::impact::{run_impact, ImpactSpec, Target};
use bic::dem::law::{DampingRule, LawKind, TensilePolicy};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "bic",
    version,
    about = "Ball-impact coating toolkit: DEM of the ball impact process, adhesion prediction, reports"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// One ball hitting the flat top wall or an identical ball: overlap, force, contact
    /// time, restitution, peak contact stress (also the verification driver).
    Impact(ImpactArgs),
    /// Simulate one operating condition: settle, vibrate, record the substrate contacts.
    ///
    /// Give the amount as exactly one of --ff, --balls, --mass-g. Filling-fraction convention:
    /// ff = N (pi/6) d^3 / V_ref with V_ref = 43.86 cm^3 (the paper's 19 % <-> 50 g pairing:
    /// 50 g / (0.19 * 6000 kg/m^3)), balls = round(ff V_ref / V_ball); it reproduces the
    /// paper's 15,921 balls of 1 mm and gives 127 (paper: 125) of 5 mm.
    Simulate(SimulateArgs),
    /// Run the rows of a conditions CSV (e.g. data/conditions/paper_table2.csv), all or
    /// some (--rows, SLURM_ARRAY_TASK_ID), in parallel across rows, skipping completed ones
    /// and resuming interrupted ones; `sweep slurm` writes a Slurm job array for them,
    /// `sweep status` and `sweep merge` follow and collect it (docs/scale-out.md).
    ///
    /// SIGINT, SIGTERM and SIGUSR1 write the running rows' checkpoints and exit with
    /// status 75 (resume: run the same command again).
    Sweep(SweepArgs),
    /// Progress of an interrupted or running run from its checkpoint (DIR/checkpoint.bin,
    /// written every 1–2 minutes of wall time): phase, simulated time, wall time so far.
    Status {
        /// Run directory (e.g. data/dem/paper-cross/hertz/d5_n125).
        dir: std::path::PathBuf,
    },
    /// End-to-end throughput of the vibrating chamber (particle-steps per second, median
    /// of several repeats).
    Bench {
        #[arg(long, default_value_t = 5.0)]
        d: f64,
        #[arg(long, default_value_t = 125)]
        balls: usize,
        #[arg(long, default_value = "hertz")]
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
    },
    /// Render every chart (PNG) from data/dem, data/adhesion and models into reports/,
    /// with reports/README.md.
    Report {
        /// Repository root holding data/ and models/.
        #[arg(long, default_value = ".")]
        root: std::path::PathBuf,
        #[arg(long, default_value = "reports")]
        out: std::path::PathBuf,
    },
    /// Write the ILLUSTRATIVE (not measured) adhesion dataset from DEM summaries, so the
    /// pipeline runs out of the box; the file and every output made from it say so.
    IllustrativeData {
        #[arg(long, default_value = "data/dem/paper-cross/hertz")]
        dem: std::path::PathBuf,
        #[arg(long, default_value = "data/adhesion/illustrative_hap_ti.csv")]
        out: std::path::PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Assumed law: adhesion = intercept plus slope times the mean per-impact peak
        /// stress (GPa), plus noise. The defaults map the shipped DEM's 0.9-2.4 GPa (hertz,
        /// force_hertz area) onto about 12-25 MPa, inside the 5-35 MPa reported for HAp on
        /// Ti and around the 15 MPa ISO line: an assumption for illustration, not a finding.
        #[arg(long, default_value_t = 5.0)]
        intercept_mpa: f64,
        #[arg(long, default_value_t = 8.0)]
        slope_mpa_per_gpa: f64,
        #[arg(long, default_value_t = 1.0)]
        noise_sd_mpa: f64,
    },
    /// Fit the adhesion model (models/adhesion.json) and the DEM response surface
    /// (models/dem_surface.json) from adhesion CSVs and DEM summaries.
    Fit {
        /// Adhesion CSV files (schema: docs/adhesion.md).
        #[arg(long, default_value = "data/adhesion/illustrative_hap_ti.csv")]
        data: Vec<std::path::PathBuf>,
        /// Directories of DEM summaries of one law (searched recursively), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = bic::adhesion::DEFAULT_DEM_DIRS)]
        dem: Vec<std::path::PathBuf>,
        /// Where to write adhesion.json and dem_surface.json.
        #[arg(long, default_value = "models")]
        out_dir: std::path::PathBuf,
    },
    /// Predict coating adhesion for ball diameter d (mm) and an amount of balls.
    ///
    /// Give the amount as exactly one of --ff, --balls, --mass-g (as for simulate). The
    /// condition must be feasible and inside the simulated design; the interval combines
    /// the regression, the DEM seed spread and the surface's interpolation error.
    Predict {
        #[arg(long)]
        d: f64,
        #[command(flatten)]
        amount: AmountArgs,
        /// Run a fresh DEM simulation (default protocol) instead of the response surface.
        #[arg(long)]
        simulate: bool,
        /// Directory with adhesion.json and dem_surface.json (default: the shipped models
        /// built into the binary).
        #[arg(long)]
        models: Option<std::path::PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Rank feasible, simulated conditions by predicted adhesion (lower bound first).
    Recommend {
        /// Ball diameters you can buy, mm, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1,2,3,5,7,10,15,20")]
        sizes: Vec<f64>,
        #[arg(long, default_value_t = 1)]
        min_balls: usize,
        #[arg(long, default_value_t = 1_000_000)]
        max_balls: usize,
        /// How many to print.
        #[arg(long, default_value_t = 10)]
        top: usize,
        /// Directory with adhesion.json and dem_surface.json (default: built-in).
        #[arg(long)]
        models: Option<std::path::PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

/// The amount of balls: exactly one of --ff, --balls, --mass-g.
#[derive(clap::Args)]
struct AmountArgs {
    /// Filling fraction as a fraction (0.19 = 19 %).
    #[arg(long, conflicts_with_all = ["balls", "mass_g"])]
    ff: Option<f64>,
    /// Number of balls.
    #[arg(long, conflicts_with = "mass_g")]
    balls: Option<usize>,
    /// Total ball mass (g).
    #[arg(long)]
    mass_g: Option<f64>,
}

impl AmountArgs {
    fn amount(&self) -> Result<bic::process::condition::Amount> {
        Ok(bic::process::condition::Amount::from_flags(
            self.ff,
            self.balls,
            self.mass_g,
        )?)
    }
}

fn win_copies(r: &bic::bench::BenchResult) -> usize {
    r.copies
        .first()
        .map_or(0, |c| c.each_particle_steps_per_s.len())
}

fn bench(
    d: f64,
    balls: usize,
    law: LawKind,
    win: bic::bench::BenchWindow,
    threads: Option<usize>,
    json: bool,
) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()?;
    let r = pool
        .install(|| bic::bench::throughput(d * 1e-3, balls, law, win))
        .map_err(anyhow::Error::msg)?;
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

fn adhesion_cmd(cmd: Cmd) -> Result<()> {
    use bic::adhesion as ad;
    match cmd {
        Cmd::IllustrativeData {
            dem,
            out,
            seed,
            intercept_mpa,
            slope_mpa_per_gpa,
            noise_sd_mpa,
        } => {
            let sums = ad::load_summaries(&dem)?;
            let law = ad::IllustrativeLaw {
                intercept_mpa,
                slope_mpa_per_gpa,
                noise_sd_mpa,
            };
            let rows = ad::write_illustrative_csv(&out, &sums, seed, &law)?;
            println!(
                "{}: wrote {} rows to {} from {} DEM summaries",
                ad::ILLUSTRATIVE_BANNER,
                rows.len(),
                out.display(),
                sums.len()
            );
        }
        Cmd::Fit { data, dem, out_dir } => {
            let model = out_dir.join("adhesion.json");
            let surface = out_dir.join("dem_surface.json");
            let m = ad::fit_to_file(&data, &dem, &model, &ad::FitOptions::default())?;
            let s = ad::surface_to_file(&dem, &surface)?;
            println!("{m}");
            println!("{s}");
            println!(
                "wrote {} and {} ({} DEM nodes)",
                model.display(),
                surface.display(),
                s.nodes.len()
            );
        }
        Cmd::Predict {
            d,
            amount,
            simulate,
            models,
            json,
        } => {
            let (m, s, _) = ad::load_models(models.as_deref())?;
            let c = ad::predict::paper_condition(d * 1e-3, amount.amount()?)?;
            let p = if simulate {
                bic::process::feasibility::require(&c)?;
                let law = bic::dem::LawConfig::new(m.dem.law.parse().map_err(anyhow::Error::msg)?);
                let mut proto = bic::process::protocol::Protocol::new(law);
                proto.area = m.dem.area_definition.parse().map_err(anyhow::Error::msg)?;
                eprintln!(
                    "simulating d = {d} mm, {} balls ({:.1} g) with the default protocol...",
                    c.balls,
                    c.mass_kg * 1e3
                );
                let mut run = bic::process::protocol::ProcessRun::new(c, proto)
                    .map_err(anyhow::Error::msg)?;
                let dir = std::path::PathBuf::from(format!("runs/predict_d{d}_n{}", c.balls));
                let stop = stop_flag();
                match bic::process::sweep::run_to_dir(&mut run, &dir, &stop, 60.0, &mut |_, _| {})
                    .map_err(anyhow::Error::msg)?
                {
                    bic::process::sweep::Outcome::Completed(s) => {
                        let bytes = serde_json::to_vec(&*s)?;
                        let ds = ad::parse_summary(&bytes, "fresh simulation")?;
                        ad::predict_from_summary(&ds, None, &m)?
                    }
                    bic::process::sweep::Outcome::Interrupted { .. } => bail!(
                        "interrupted; resume with bic simulate --resume {}",
                        dir.display()
                    ),
                }
            } else {
                ad::predict(&c, &m, &s.index()?)?
            };
            if json {
                println!("{}", serde_json::to_string_pretty(&p)?);
            } else {
                println!("{p}");
            }
        }
        Cmd::Recommend {
            sizes,
            min_balls,
            max_balls,
            top,
            models,
            json,
        } => {
            let (m, s, _) = ad::load_models(models.as_deref())?;
            let opts = ad::predict::RecommendOptions {
                sizes_m: sizes.iter().map(|d| d * 1e-3).collect(),
                min_balls,
                max_balls,
                ..Default::default()
            };
            let mut r = ad::recommend(&m, &s.index()?, &opts)?;
            r.ranked.truncate(top);
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!("{r}");
            }
        }
        _ => unreachable!("adhesion_cmd called with a non-adhesion command"),
    }
    Ok(())
}

#[derive(clap::Args, Clone)]
struct ProtocolArgs {
    /// Contact law: hertz (default) | linear (the paper's Voigt model).
    #[arg(long, default_value = "hertz")]
    law: LawKind,
    /// Tensile normal force at the end of a damped contact: allow | clip.
    #[arg(long, default_value = "allow", value_parser = parse_tensile)]
    tensile: TensilePolicy,
    /// Vibration time (s) (paper: 5).
    #[arg(long, default_value_t = 1.0)]
    time: f64,
    /// Statistics window at the end of the vibration (s).
    #[arg(long, default_value_t = 0.5)]
    window: f64,
    /// Time step (s); default: shortest contact / steps-per-contact.
    #[arg(long)]
    dt: Option<f64>,
    /// Steps across the shortest contact (default: 20 hertz, 200 linear; docs/accuracy.md).
    #[arg(long)]
    steps_per_contact: Option<f64>,
    /// Steps across the fastest settling contact (free fall over the column; default 10).
    #[arg(long)]
    settle_steps_per_contact: Option<f64>,
    /// Settle at the vibration step instead (e.g. to time settling against another code
    /// at one dt).
    #[arg(long, conflicts_with = "settle_steps_per_contact")]
    settle_at_vibration_dt: bool,
    /// Area definition of the headline stress: force_hertz | hertz_overlap | geometric_cap.
    #[arg(long, default_value = "force_hertz")]
    area: bic::dem::stress::AreaDefinition,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Equal-area rings of the substrate map (substrate_map.csv).
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().rings)]
    map_rings: usize,
    /// Equal-angle sectors per ring of the substrate map.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().sectors)]
    map_sectors: usize,
    /// Coverage time: impacts above --coverage-stress-mpa a point needs to count as covered.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().coverage_k)]
    coverage_k: u32,
    /// Coverage time: the peak-stress threshold, MPa.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().coverage_stress_pa * 1e-6)]
    coverage_stress_mpa: f64,
    /// Coverage time: the share of the reachable disc to cover, 0..1.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().coverage_share)]
    coverage_share: f64,
}

impl ProtocolArgs {
    fn protocol(&self) -> bic::process::protocol::Protocol {
        let mut law = bic::dem::LawConfig::new(self.law);
        law.tensile = self.tensile;
        let mut p = bic::process::protocol::Protocol::new(law);
        p.vibration_s = self.time;
        p.window_s = self.window;
        p.dt_s = self.dt;
        if let Some(n) = self.steps_per_contact {
            p.steps_per_contact = n;
        }
        if let Some(n) = self.settle_steps_per_contact {
            p.settle_steps_per_contact = Some(n);
        }
        if self.settle_at_vibration_dt {
            p.settle_steps_per_contact = None;
        }
        p.area = self.area;
        p.seed = self.seed;
        p.map = bic::process::substrate::MapOptions {
            rings: self.map_rings,
            sectors: self.map_sectors,
            coverage_k: self.coverage_k,
            coverage_stress_pa: self.coverage_stress_mpa * 1e6,
            coverage_share: self.coverage_share,
        };
        p
    }
}

#[derive(clap::Args)]
struct SimulateArgs {
    /// Ball diameter (mm).
    #[arg(long, default_value_t = 5.0)]
    d: f64,
    #[command(flatten)]
    amount: AmountArgs,
    /// Chamber inner radius (mm).
    #[arg(long, default_value_t = bic::consts::CHAMBER_RADIUS_M * 1e3)]
    chamber_radius_mm: f64,
    /// Chamber inner height (mm).
    #[arg(long, default_value_t = bic::consts::CHAMBER_HEIGHT_M * 1e3)]
    chamber_height_mm: f64,
    /// Vibration amplitude (mm).
    #[arg(long, default_value_t = bic::consts::VIBRATION_AMPLITUDE_M * 1e3)]
    amplitude_mm: f64,
    /// Vibration frequency (Hz).
    #[arg(long, default_value_t = bic::consts::VIBRATION_FREQUENCY_HZ)]
    frequency_hz: f64,
    /// Ball and wall material: Young's modulus (GPa), default ZrO2 210.
    #[arg(long, default_value_t = bic::consts::ZRO2_YOUNG_PA * 1e-9)]
    young_gpa: f64,
    /// Poisson's ratio, default ZrO2 0.31.
    #[arg(long, default_value_t = bic::consts::ZRO2_POISSON)]
    poisson: f64,
    /// Density (kg/m^3), default 6000.
    #[arg(long, default_value_t = bic::consts::ZRO2_DENSITY_KG_PER_M3)]
    density: f64,
    /// Restitution coefficient, default 0.5.
    #[arg(long, default_value_t = bic::consts::ZRO2_RESTITUTION)]
    e: f64,
    /// Friction coefficient, default 0.6.
    #[arg(long, default_value_t = bic::consts::ZRO2_FRICTION)]
    mu: f64,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Output directory (default runs/d<d>_<amount>).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Continue the interrupted run in this directory.
    #[arg(long, conflicts_with_all = ["ff", "balls", "mass_g", "out"])]
    resume: Option<std::path::PathBuf>,
    /// Print summary.json to stdout.
    #[arg(long)]
    json: bool,
    /// Time the whole run under each of these thread counts, paired: every block runs from
    /// the same state under each count in turn (e.g. 1,2: the run's parallel speed-up on
    /// a noisy machine); writes paired_threads.json; no periodic checkpoints.
    #[arg(long, value_delimiter = ',')]
    compare_threads: Vec<usize>,
    /// Steps per block of --compare-threads.
    #[arg(long, default_value_t = 20_000)]
    block_steps: u64,
    /// Write ParaView files (OUT/vtk/frames.pvd: balls, chamber, substrate map) at the
    /// snapshot phases of the last cycle.
    #[arg(long)]
    vtk: bool,
    /// Also write a VTK frame every N vibration steps (N >= 1).
    #[arg(long)]
    vtk_every: Option<u64>,
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct SweepArgs {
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
}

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

/// A run stopped by a signal after writing its checkpoint: exit status 75.
#[derive(Debug)]
struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted: checkpoint written; run the same command again to resume (exit status {})",
            bic::process::rows::EXIT_RESUME
        )
    }
}

impl std::error::Error for Interrupted {}

/// A flag set by SIGINT (Ctrl-C), SIGTERM (Slurm's preemption, scancel, the time limit)
/// and SIGUSR1 (Slurm's --signal=USR1@120): the run writes its checkpoint and stops.
fn stop_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    match signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGUSR1]) {
        Ok(mut signals) => {
            let s = stop.clone();
            std::thread::spawn(move || {
                for sig in signals.forever() {
                    let name = match sig {
                        SIGUSR1 => "SIGUSR1",
                        SIGTERM => "SIGTERM",
                        _ => "interrupt",
                    };
                    eprintln!("\n{name}: writing checkpoint...");
                    s.store(true, std::sync::atomic::Ordering::SeqCst);
                }
            });
        }
        Err(e) => eprintln!(
            "warning: cannot catch signals ({e}): a signal will stop the run without a checkpoint"
        ),
    }
    stop
}

fn simulate(a: SimulateArgs) -> Result<()> {
    use bic::process::condition::Condition;
    use bic::process::protocol::ProcessRun;
    use bic::process::sweep::{read_checkpoint, run_to_dir, Outcome};
    let (mut run, dir) = if let Some(dir) = a.resume {
        (read_checkpoint(&dir).map_err(anyhow::Error::msg)?, dir)
    } else {
        let amount = a.amount.amount()?;
        let chamber = bic::process::condition::Chamber {
            radius_m: a.chamber_radius_mm * 1e-3,
            height_m: a.chamber_height_mm * 1e-3,
        };
        let vibration = bic::process::condition::Vibration {
            amplitude_m: a.amplitude_mm * 1e-3,
            frequency_hz: a.frequency_hz,
        };
        let material = bic::dem::Material {
            young_pa: a.young_gpa * 1e9,
            poisson: a.poisson,
            density_kg_per_m3: a.density,
            restitution: a.e,
            friction: a.mu,
        };
        let c = Condition::new(a.d * 1e-3, amount, chamber, vibration, material)?;
        bic::process::feasibility::require(&c)?;
        let dir = a
            .out
            .clone()
            .unwrap_or_else(|| format!("runs/d{}_n{}", a.d, c.balls).into());
        (
            ProcessRun::new(c, a.protocol.protocol()).map_err(anyhow::Error::msg)?,
            dir,
        )
    };
    if a.vtk || a.vtk_every.is_some() {
        if a.vtk_every == Some(0) {
            bail!("invalid --vtk-every = 0: give a number of vibration steps >= 1");
        }
        let vdir = dir.join("vtk");
        let series = if run.world.time_s > 0.0 && vdir.join("frames.pvd").exists() {
            bic::process::vtk::VtkSeries::resume(&vdir, "frames", run.world.time_s)?
        } else {
            bic::process::vtk::VtkSeries::new(&vdir, "frames")?
        };
        run.vtk = Some(bic::process::protocol::VtkOutput {
            series,
            at_snapshots: a.vtk,
            every_steps: a.vtk_every,
        });
    }
    let c = &run.condition;
    eprintln!(
        "condition: d = {} mm, {} balls, {:.2} g, ff = {:.4} ({}); law {}, dt = {:.3e} s (settling {:.3e} s), area {}",
        c.diameter_m * 1e3,
        c.balls,
        c.mass_kg * 1e3,
        c.ff,
        bic::process::condition::FF_CONVENTION,
        run.protocol.law.kind.name(),
        run.vibration_dt_s(),
        run.settle_dt_s,
        run.protocol.area.name()
    );
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    let stop = stop_flag();
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% sim {msg} elapsed {elapsed} eta {eta}",
        )
        .expect("valid template"),
    );
    let mut show = |f: f64, t: f64| {
        bar.set_position((f * 1000.0) as u64);
        bar.set_message(format!("{t:.3} s"));
    };
    let outcome = if a.compare_threads.is_empty() {
        run_to_dir(&mut run, &dir, &stop, 60.0, &mut show)
    } else {
        bic::bench::paired_run_to_dir(
            &mut run,
            &dir,
            &a.compare_threads,
            a.block_steps,
            &stop,
            &mut show,
        )
        .map(|(o, p)| {
            print_paired(&p);
            o
        })
    }
    .map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    match outcome {
        Outcome::Interrupted {
            checkpoint,
            simulated_s,
        } => {
            eprintln!(
                "stopped at t = {simulated_s:.4} s; checkpoint {}; continue with: bic simulate --resume {}",
                checkpoint.display(),
                dir.display()
            );
            return Err(Interrupted.into());
        }
        Outcome::Completed(s) => {
            if a.json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                println!("results in {}", dir.display());
                println!(
                    "  top surface: {} impacts ({:.0}/s), peak stress mean {:.0} MPa, p99 {:.0} MPa, max {:.0} MPa ({})",
                    s.top.impacts,
                    s.top.top_impacts_per_s.unwrap_or(0.0),
                    s.top.stress_peak_mpa.mean,
                    s.top.stress_peak_mpa.p99,
                    s.top.stress_peak_mpa.max,
                    s.condition.area_definition
                );
                println!(
                    "  KE at collision with the top: {:.2} J/s (chamber frame), {:.2} J/s (lab frame)",
                    s.top.ke_at_collision_rel_j_per_s, s.top.ke_at_collision_lab_j_per_s
                );
                println!(
                    "  bottom: {:.0} impacts/s; ball-ball: {:.0} impacts/s",
                    s.bottom.bottom_impacts_per_s.unwrap_or(0.0),
                    s.ball_ball.impacts_per_s
                );
                println!(
                    "  {} steps, {:.1} s wall, {:.3e} particle-steps/s",
                    s.run.steps, s.run.wall_time_s, s.run.particle_steps_per_s
                );
                if let Some(st) = &s.run.stage_wall_s {
                    for (name, t) in [("settle", &st.settle), ("vibration", &st.vibration)] {
                        println!("  {name}: {}", stage_line(t));
                    }
                    println!("  recorder: {:.1} s wall", st.record_s);
                }
            }
        }
    }
    Ok(())
}

fn print_paired(p: &bic::bench::PairedRun) {
    eprintln!(
        "paired timing: {} blocks of {} steps ({} steps, {} balls), each block under every thread count from the same state",
        p.blocks, p.block_steps, p.steps, p.balls
    );
    for t in &p.by_threads {
        eprintln!(
            "  {} threads: {:.1} s wall (settle {:.1}, vibration {:.1}); speed-up {:.3} (block median {:.3})",
            t.threads,
            t.total_wall_s,
            t.settle_wall_s,
            t.vibration_wall_s,
            t.speedup_vs_first,
            t.median_block_speedup_vs_first
        );
        for (name, s) in [
            ("settle", &t.settle_stages),
            ("vibration", &t.vibration_stages),
        ] {
            eprintln!("    {name}: {}", stage_line(s));
        }
    }
}

/// One phase's stage times, as `simulate` prints them (with the team's median phase
/// hand-off when one ran: how far apart the host placed the cores).
fn stage_line(t: &bic::dem::world::StageTimes) -> String {
    let handoff = t
        .handoffs
        .median_ns()
        .map(|ns| format!("; phase hand-off median ~{ns:.0} ns"))
        .unwrap_or_default();
    format!(
        "{} steps; wall s: integrate {:.1}, lists {:.1} ({} builds), pairs {:.1}, walls+assembly {:.1}{handoff}",
        t.steps, t.integrate_s, t.lists_s, t.list_builds, t.pairs_s, t.assembly_s
    )
}

fn status(dir: &std::path::Path) -> Result<()> {
    use bic::process::protocol::Phase;
    if dir.join("summary.json").exists() {
        println!("{}: complete (summary.json)", dir.display());
        return Ok(());
    }
    let run = bic::process::sweep::read_checkpoint(dir).map_err(anyhow::Error::msg)?;
    let t = run.world.time_s;
    let phase = match run.phase {
        Phase::Settle => format!(
            "settling (ends by the KE criterion, at most {} s)",
            run.protocol.settle_max_s
        ),
        Phase::Vibrate { start_s } => format!(
            "vibrating since {start_s:.4} s, {:.4} of {} s done",
            t - start_s,
            run.protocol.vibration_s
        ),
        Phase::Done { .. } => "done (outputs not yet written)".to_string(),
    };
    println!(
        "{}: {} balls of {} mm, {phase}; simulated {t:.4} s of ~{:.4} s ({:.0} %), {} steps, dt = {:.3e} s, {:.0} s wall so far",
        dir.display(),
        run.condition.balls,
        run.condition.diameter_m * 1e3,
        run.planned_end_s(),
        100.0 * (t / run.planned_end_s()).min(1.0),
        run.world.step,
        run.world.config.dt_s,
        run.wall_time_s
    );
    Ok(())
}

fn sweep(a: SweepArgs) -> Result<()> {
    match a.cmd {
        None => sweep_run(a.run),
        Some(SweepCmd::Slurm(s)) => sweep_slurm(s),
        Some(SweepCmd::Merge { dirs, to }) => {
            let m = bic::process::merge::merge(&dirs, to.as_deref()).map_err(anyhow::Error::msg)?;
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
        Some(SweepCmd::Status { dir }) => {
            use bic::process::merge::{status, RowState};
            let (law_dir, m, rows) = status(&dir).map_err(anyhow::Error::msg)?;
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
                let detail = match st {
                    RowState::Running(Some(d))
                    | RowState::Interrupted(d)
                    | RowState::Failed(d)
                    | RowState::Conflict(d) => format!(": {d}"),
                    _ => String::new(),
                };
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
                [
                    "complete",
                    "running",
                    "interrupted",
                    "failed",
                    "conflict",
                    "pending"
                ]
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
    use bic::process::sweep::{sweep, RowDone};
    let conditions = a.conditions.expect("clap requires CONDITIONS");
    let plan =
        SweepPlan::load(&conditions, &a.protocol.protocol(), &a.out).map_err(anyhow::Error::msg)?;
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
    plan.register().map_err(anyhow::Error::msg)?;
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
    let stop = stop_flag();
    let t0 = std::time::Instant::now();
    let res = sweep(&plan, &selected, &stop, &|name, msg| {
        eprintln!("[{name}] {msg}")
    });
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
        return Err(Interrupted.into());
    }
    Ok(())
}

impl ProtocolArgs {
    /// The flags that give these settings again (for the Slurm script's `bic sweep`).
    fn to_flags(&self) -> Vec<String> {
        let mut f = vec![
            format!("--law={}", self.law.name()),
            format!("--tensile={}", format!("{:?}", self.tensile).to_lowercase()),
            format!("--time={}", self.time),
            format!("--window={}", self.window),
        ];
        if let Some(dt) = self.dt {
            f.push(format!("--dt={dt}"));
        }
        if let Some(n) = self.steps_per_contact {
            f.push(format!("--steps-per-contact={n}"));
        }
        if let Some(n) = self.settle_steps_per_contact {
            f.push(format!("--settle-steps-per-contact={n}"));
        }
        if self.settle_at_vibration_dt {
            f.push("--settle-at-vibration-dt".to_string());
        }
        f.extend([
            format!("--area={}", self.area.name()),
            format!("--seed={}", self.seed),
            format!("--map-rings={}", self.map_rings),
            format!("--map-sectors={}", self.map_sectors),
            format!("--coverage-k={}", self.coverage_k),
            format!("--coverage-stress-mpa={}", self.coverage_stress_mpa),
            format!("--coverage-share={}", self.coverage_share),
        ]);
        f
    }
}

fn sweep_slurm(a: SlurmArgs) -> Result<()> {
    use bic::process::rows::SweepPlan;
    use bic::process::slurm::{describe, format_time, write_sbatch, SlurmOptions};
    let base = a.protocol.protocol();
    let flags = a.protocol.to_flags();
    // The tasks must run under exactly these settings: parse the flags back.
    let again = Cli::try_parse_from(
        ["bic", "sweep", "x.csv"]
            .into_iter()
            .map(String::from)
            .chain(flags.iter().cloned()),
    )?;
    match again.cmd {
        Cmd::Sweep(SweepArgs { cmd: None, run }) if run.protocol.protocol() == base => {}
        _ => bail!("internal: the sweep flags {flags:?} do not give these settings again"),
    }
    let plan = SweepPlan::load(&a.conditions, &base, &a.out).map_err(anyhow::Error::msg)?;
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
    let job = write_sbatch(&plan, &a.out, &opts).map_err(anyhow::Error::msg)?;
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

#[derive(clap::Args)]
struct ImpactArgs {
    /// Ball diameter (mm).
    #[arg(long, default_value_t = 5.0)]
    d: f64,
    /// Approach speed (m/s).
    #[arg(long, default_value_t = 10.0)]
    v: f64,
    /// What the ball hits: wall | ball.
    #[arg(long, default_value = "wall")]
    target: Target,
    /// Contact law: hertz | linear.
    #[arg(long, default_value = "hertz")]
    law: LawKind,
    /// Restitution coefficient (default: the paper's 0.5).
    #[arg(long)]
    e: Option<f64>,
    /// Friction coefficient (default: the paper's 0.6).
    #[arg(long)]
    mu: Option<f64>,
    /// Incidence angle from the wall normal (degrees).
    #[arg(long, default_value_t = 0.0)]
    angle_deg: f64,
    /// Tensile normal force at the end of a damped contact: allow | clip.
    #[arg(long, default_value = "allow", value_parser = parse_tensile)]
    tensile: TensilePolicy,
    /// Damping rule: calibrated (exact e) | formula (LIGGGHTS beta as is).
    #[arg(long, default_value = "calibrated", value_parser = parse_damping)]
    damping: DampingRule,
    /// Time step (s); default: contact duration / steps-per-contact.
    #[arg(long)]
    dt: Option<f64>,
    /// Use the paper's time step rule dt = 2 sqrt(m / Kn) (linear stiffness).
    #[arg(long)]
    paper_dt: bool,
    /// Steps across the contact (default: the impact resolution, 50 hertz, 200 linear).
    #[arg(long)]
    steps_per_contact: Option<f64>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn parse_tensile(s: &str) -> Result<TensilePolicy, String> {
    match s {
        "allow" => Ok(TensilePolicy::Allow),
        "clip" => Ok(TensilePolicy::Clip),
        _ => Err(format!("tensile = {s:?}: allowed values are allow, clip")),
    }
}

fn parse_damping(s: &str) -> Result<DampingRule, String> {
    match s {
        "calibrated" => Ok(DampingRule::Calibrated),
        "formula" => Ok(DampingRule::Formula),
        _ => Err(format!(
            "damping = {s:?}: allowed values are calibrated, formula"
        )),
    }
}

fn impact(a: ImpactArgs) -> Result<()> {
    let mut spec = ImpactSpec::new(a.d * 1e-3, a.v, a.target, a.law);
    if let Some(e) = a.e {
        spec.material.restitution = e;
    }
    if let Some(mu) = a.mu {
        spec.material.friction = mu;
    }
    spec.angle_deg = a.angle_deg;
    spec.law.tensile = a.tensile;
    spec.law.damping = a.damping;
    if let Some(n) = a.steps_per_contact {
        spec.steps_per_contact = n;
    }
    spec.dt_s = a.dt;
    if a.paper_dt {
        if a.dt.is_some() {
            bail!("give either --dt or --paper-dt, not both");
        }
        let m = bic::dem::material::sphere_mass(spec.diameter_m, spec.material.density_kg_per_m3);
        let e_star = bic::dem::material::effective_young(&spec.material, &spec.material);
        let kn = 4.0 / 3.0 * e_star * (spec.diameter_m / 4.0).sqrt();
        spec.dt_s = Some(bic::dem::timestep::paper_dt(m, kn));
    }
    let r = run_impact(&spec).map_err(anyhow::Error::msg)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{} impact, {} law, d = {} mm, v = {} m/s, angle = {} deg, dt = {:.3e} s ({} steps)",
        a.target_name(),
        r.law.name(),
        a.d,
        a.v,
        a.angle_deg,
        r.dt_s,
        r.steps
    );
    println!("  max overlap        {:.4e} m", r.max_overlap_m);
    println!("  max normal force   {:.4e} N", r.max_force_n);
    println!("  contact time       {:.4e} s", r.contact_time_s);
    println!("  restitution        {:.5}", r.restitution);
    if let Some(t) = r.restitution_tangential {
        println!("  tangential rest.   {t:.5}");
    }
    println!(
        "  rebound spin       {:.4e} rad/s",
        r.rebound_spin_rad_per_s
    );
    for (k, v) in &r.peak_stress_pa {
        println!("  peak stress ({k:<13}) {:.1} MPa", v / 1e6);
    }
    let t = &r.theory;
    if let (Some(a), Some(b), Some(c)) = (
        t.hertz_max_overlap_m,
        t.hertz_max_force_n,
        t.hertz_contact_time_s,
    ) {
        println!("  elastic Hertz theory: overlap {a:.4e} m, force {b:.4e} N, time {c:.4e} s");
    }
    if let (Some(a), Some(b)) = (t.linear_contact_time_s, t.linear_restitution) {
        println!("  damped oscillator theory: time {a:.4e} s, restitution {b:.5}");
    }
    if let (Some(a), Some(b)) = (t.sliding_restitution_tangential, t.sliding_spin_rad_per_s) {
        println!("  rigid-body sliding theory: tangential rest. {a:.5}, spin {b:.4e} rad/s");
    }
    Ok(())
}

impl ImpactArgs {
    fn target_name(&self) -> &'static str {
        match self.target {
            Target::Wall => "ball-wall",
            Target::Ball => "ball-ball",
        }
    }
}

fn main() {
    let cli = Cli::parse();
    let res = match cli.cmd {
        Cmd::Impact(a) => impact(a),
        Cmd::Simulate(a) => simulate(a),
        Cmd::Sweep(a) => sweep(a),
        Cmd::Status { dir } => status(&dir),
        Cmd::Bench {
            d,
            balls,
            law,
            dt,
            steps_per_contact,
            skin_d,
            steps,
            block_cycles,
            settle_dt_factor,
            settle_max_s,
            compare_threads,
            repeats,
            serial_path,
            copies,
            compare_shared,
            from,
            save_state,
            threads,
            json,
        } => {
            let def = bic::bench::BenchWindow::default_for(law);
            let win = bic::bench::BenchWindow {
                dt_s: dt,
                steps_per_contact,
                skin_d,
                steps,
                block_cycles: block_cycles.unwrap_or(def.block_cycles),
                repeats,
                settle_dt_factor,
                settle_max_s,
                thread_counts: compare_threads,
                serial_path,
                copies,
                compare_shared,
                from_run: from,
                save_state,
            };
            bench(d, balls, law, win, threads, json)
        }
        Cmd::Report { root, out } => bic::report::render_all(&root, &out).map(|files| {
            for f in files {
                println!("{}", f.display());
            }
        }),
        c => adhesion_cmd(c),
    };
    if let Err(e) = res {
        if e.is::<Interrupted>() {
            eprintln!("{e}");
            std::process::exit(bic::process::rows::EXIT_RESUME);
        }
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
