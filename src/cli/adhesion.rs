//! `bic illustrative-data`, `fit`, `predict`, `recommend`: the adhesion layer's commands.

use super::args::AmountArgs;
use anyhow::Result;
use bic::adhesion as ad;

#[derive(clap::Args)]
pub struct IllustrativeDataArgs {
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
}

#[derive(clap::Args)]
pub struct FitArgs {
    /// Adhesion CSV files (schema: docs/adhesion.md).
    #[arg(long, default_value = "data/adhesion/illustrative_hap_ti.csv")]
    data: Vec<std::path::PathBuf>,
    /// Directories of DEM summaries of one law (searched recursively), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = bic::adhesion::DEFAULT_DEM_DIRS)]
    dem: Vec<std::path::PathBuf>,
    /// Where to write adhesion.json and dem_surface.json.
    #[arg(long, default_value = "models")]
    out_dir: std::path::PathBuf,
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct PredictArgs {
    #[arg(long)]
    d: f64,
    #[command(flatten)]
    amount: AmountArgs,
    /// Run a fresh DEM simulation (default protocol) instead of the response surface.
    #[arg(long)]
    simulate: bool,
    /// With --simulate: keep the run's files (summary.json, CSVs; a checkpoint when
    /// interrupted) in this directory (default: none kept).
    #[arg(long, requires = "simulate")]
    out: Option<std::path::PathBuf>,
    /// With --simulate: seed of the initial grid's jitter (several seeds give the seed
    /// spread that one fresh run leaves out).
    #[arg(long, requires = "simulate", default_value_t = 1)]
    seed: u64,
    /// With --simulate: vibration time (s) (default 1, as bic simulate).
    #[arg(long, requires = "simulate")]
    time: Option<f64>,
    /// With --simulate: statistics window at the end of the vibration (s) (default 0.5,
    /// or half of a shorter --time).
    #[arg(long, requires = "simulate")]
    window: Option<f64>,
    /// With --simulate: allow a run estimated at up to N time steps (as bic simulate).
    #[arg(long, requires = "simulate", value_name = "N")]
    max_steps: Option<f64>,
    /// With --simulate: start the run whatever its estimated cost.
    #[arg(long, requires = "simulate")]
    yes: bool,
    /// Directory with adhesion.json and dem_surface.json (default: the shipped models
    /// built into the binary).
    #[arg(long)]
    models: Option<std::path::PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct RecommendArgs {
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
    /// Treatment time of the part, minutes: conditions that do not cover the required
    /// share of the substrate in it are excluded.
    #[arg(long, default_value_t = ad::predict::DEFAULT_TREATMENT_S / 60.0)]
    treatment_min: f64,
    /// Required coverage: share of the disc (default: the design's; another share is
    /// recomputed from the substrate maps' rates and the coverage GP refitted).
    #[arg(long)]
    coverage_share: Option<f64>,
    /// Required coverage: impacts per point (default: the design's; recomputed as
    /// --coverage-share is).
    #[arg(long)]
    coverage_k: Option<u32>,
    /// Required coverage: peak-stress threshold, MPa (the design's only: the maps count
    /// hits above it).
    #[arg(long)]
    coverage_stress_mpa: Option<f64>,
    /// Largest uniformity CV of the impact density accepted.
    #[arg(long)]
    max_cv: Option<f64>,
    /// Ranking: `adhesion` (lower bound of the interval) or `coverage-time` (physics
    /// only, no adhesion model: the ranking to trust without measured adhesion).
    #[arg(long, value_enum, default_value = "adhesion")]
    rank_by: RankByArg,
    /// Let conditions outside the model's training range rank above those inside it.
    #[arg(long)]
    allow_extrapolation: bool,
    /// List every excluded condition with its reason.
    #[arg(long)]
    show_excluded: bool,
    /// Directory with adhesion.json and dem_surface.json (default: built-in).
    #[arg(long)]
    models: Option<std::path::PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum RankByArg {
    Adhesion,
    CoverageTime,
}

pub fn illustrative_data(a: IllustrativeDataArgs) -> Result<()> {
    let sums = ad::load_summaries(&a.dem)?;
    let law = ad::IllustrativeLaw {
        intercept_mpa: a.intercept_mpa,
        slope_mpa_per_gpa: a.slope_mpa_per_gpa,
        noise_sd_mpa: a.noise_sd_mpa,
    };
    let rows = ad::write_illustrative_csv(&a.out, &sums, a.seed, &law)?;
    println!(
        "{}: wrote {} rows to {} from {} DEM summaries",
        ad::ILLUSTRATIVE_BANNER,
        rows.len(),
        a.out.display(),
        sums.len()
    );
    Ok(())
}

pub fn fit(a: FitArgs) -> Result<()> {
    let model = a.out_dir.join("adhesion.json");
    let surface = a.out_dir.join("dem_surface.json");
    let m = ad::fit_to_file(&a.data, &a.dem, &model, &ad::FitOptions::default())?;
    let s = ad::surface_to_file(&a.dem, &surface)?;
    println!("{m}");
    println!("{s}");
    println!(
        "wrote {} and {} ({} DEM nodes)",
        model.display(),
        surface.display(),
        s.nodes.len()
    );
    Ok(())
}

pub fn predict(a: PredictArgs) -> Result<()> {
    let d = a.d;
    let (m, s, _) = ad::load_models(a.models.as_deref())?;
    let c = ad::predict::paper_condition(d * 1e-3, a.amount.amount()?).map_err(|e| match e {
        ad::Error::Condition(c) => anyhow::anyhow!(c.with_flag()),
        e => e.into(),
    })?;
    let p = if a.simulate {
        bic::process::feasibility::require(&c)?;
        let mut protocol = ad::predict::simulation_protocol(&m)?;
        protocol.seed = a.seed;
        if let Some(t) = a.time {
            protocol.vibration_s = t;
            protocol.window_s = protocol.window_s.min(0.5 * t);
        }
        if let Some(w) = a.window {
            protocol.window_s = w;
        }
        super::args::check_max_steps(a.max_steps)?;
        let probe = bic::process::protocol::ProcessRun::new(c, protocol.clone())?;
        let cost = bic::process::slurm::CostEstimate::of(&probe, rayon::current_num_threads());
        cost.check(a.max_steps, a.yes)?;
        eprintln!(
            "simulating d = {d} mm, {} balls ({:.1} g), seed {}, {} s of vibration; cost estimate: {cost}...",
            c.balls,
            c.mass_kg * 1e3,
            protocol.seed,
            protocol.vibration_s
        );
        ad::predict_simulated(c, protocol, &m, a.out.as_deref(), &super::stop_flag())?
    } else {
        ad::predict(&c, &m, &s.index()?)?
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&p)?);
    } else {
        println!("{p}");
    }
    Ok(())
}

pub fn recommend(a: RecommendArgs) -> Result<()> {
    let (m, mut s, _) = ad::load_models(a.models.as_deref())?;
    if let Some((k, share)) = ad::predict::check_coverage_definition(
        &s,
        a.coverage_share,
        a.coverage_k,
        a.coverage_stress_mpa,
    )? {
        let r = s.with_coverage(k, share)?;
        eprintln!("{}", r.note());
        s = r.surface;
    }
    let opts = ad::predict::RecommendOptions {
        sizes_m: a.sizes.iter().map(|d| d * 1e-3).collect(),
        min_balls: a.min_balls,
        max_balls: a.max_balls,
        treatment_s: a.treatment_min * 60.0,
        max_cv: a.max_cv,
        rank_by: match a.rank_by {
            RankByArg::Adhesion => ad::predict::RankBy::Adhesion,
            RankByArg::CoverageTime => ad::predict::RankBy::CoverageTime,
        },
        allow_extrapolation: a.allow_extrapolation,
        ..Default::default()
    };
    let mut r = ad::recommend(&m, &s.index()?, &opts)?;
    r.truncate(a.top);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("{r}");
        if a.show_excluded {
            println!("{}", r.excluded_text());
        }
    }
    Ok(())
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SuggestFor {
    /// DEM conditions to simulate next (a conditions CSV for `bic sweep`).
    Dem,
    /// Coating trials to make and measure next.
    Trials,
}

#[derive(clap::Args)]
pub struct SuggestArgs {
    /// What to suggest.
    #[arg(long = "for", value_enum)]
    target: SuggestFor,
    /// How many conditions.
    #[arg(long, default_value_t = 4)]
    k: usize,
    /// Seeds per suggested DEM condition (one row each in the CSV).
    #[arg(long, default_value_t = 3)]
    seeds: u32,
    /// Write the suggestions as a conditions CSV (`bic sweep FILE` runs it as is).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Replace an existing --out file.
    #[arg(long)]
    force: bool,
    /// Trials: the adhesion measurements so far (refitted on the design's DEM
    /// summaries); default: the shipped model.
    #[arg(long)]
    data: Option<std::path::PathBuf>,
    /// Treatment time, minutes (as for `recommend`).
    #[arg(long, default_value_t = ad::predict::DEFAULT_TREATMENT_S / 60.0)]
    treatment_min: f64,
    /// Ball diameters you can buy, mm, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,5,7,10,15,20")]
    sizes: Vec<f64>,
    /// Directory with adhesion.json and dem_surface.json (default: built-in).
    #[arg(long)]
    models: Option<std::path::PathBuf>,
    #[arg(long)]
    json: bool,
}

pub fn suggest(a: SuggestArgs) -> Result<()> {
    if a.k == 0 || a.k > 100 {
        anyhow::bail!("--k: {}; allowed: 1..=100 conditions", a.k);
    }
    if a.seeds == 0 || a.seeds > 20 {
        anyhow::bail!("--seeds: {}; allowed: 1..=20", a.seeds);
    }
    if let Some(out) = &a.out {
        if out.exists() && !a.force {
            anyhow::bail!(
                "{} exists: refusing to replace it (pass --force to replace it)",
                out.display()
            );
        }
    }
    let (mut m, s, _) = ad::load_models(a.models.as_deref())?;
    if let Some(data) = &a.data {
        let d = ad::load_adhesion_csv(data)?;
        let sums = ad::load_summaries_in(std::path::Path::new(""), &ad::default_dem_dirs())?;
        m = ad::fit(&[d], &sums, &ad::FitOptions::default())?;
    }
    let opts = ad::predict::RecommendOptions {
        sizes_m: a.sizes.iter().map(|d| d * 1e-3).collect(),
        treatment_s: a.treatment_min * 60.0,
        ..Default::default()
    };
    let ix = s.index()?;
    let (list, what) = match a.target {
        SuggestFor::Dem => (
            ad::suggest::suggest_dem(&m, &ix, &opts, a.k)?,
            "DEM conditions to simulate next (constrained expected improvement of the adhesion mean; docs/surrogate.md §2)",
        ),
        SuggestFor::Trials => (
            ad::suggest::suggest_trials(&m, &ix, &opts, a.k)?,
            "coating trials to make and measure next (greedy I-optimal for the adhesion model over the covering conditions; docs/surrogate.md §2)",
        ),
    };
    if let Some(out) = &a.out {
        let comment = format!(
            "bic suggest: {what}.\nmodel {}; {}{}",
            &m.id()[..12],
            if m.data_is_illustrative {
                "ILLUSTRATIVE adhesion data (not measured): the adhesion part of the reasons is illustrative. "
            } else {
                ""
            },
            "Run with `bic sweep THIS_FILE --out DIR`."
        );
        let series = match a.target {
            SuggestFor::Dem => "suggest_dem",
            SuggestFor::Trials => "suggest_trials",
        };
        let seeds = match a.target {
            SuggestFor::Dem => a.seeds,
            SuggestFor::Trials => 1,
        };
        bic::io::atomic_write(
            out,
            ad::suggest::conditions_csv(&list, seeds, series, &comment).as_bytes(),
        )?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&list)?);
    } else {
        if m.data_is_illustrative {
            println!("*** {} ***", ad::ILLUSTRATIVE_BANNER);
        }
        println!("{what}:");
        for (i, x) in list.iter().enumerate() {
            println!(
                "{:>2}. d = {} mm x {} balls (ff {:.4}): {}",
                i + 1,
                x.d_mm,
                x.balls,
                x.ff,
                x.reason
            );
        }
        if matches!(a.target, SuggestFor::Dem) && list.iter().all(|x| x.score < 1e-3) {
            println!("note: no simulation is expected to raise the best likely-covering adhesion by 0.001 MPa or more: the DEM part of the uncertainty is small against the regression part here, so coating trials (`bic suggest --for trials`) sharpen the recommendation more; the picks above are the most uncertain covering conditions");
        }
        if let Some(out) = &a.out {
            println!(
                "wrote {} (`bic sweep {}` runs it)",
                out.display(),
                out.display()
            );
        }
    }
    Ok(())
}
