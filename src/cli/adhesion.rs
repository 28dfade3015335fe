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
    /// Directory with adhesion.json and dem_surface.json (default: built-in).
    #[arg(long)]
    models: Option<std::path::PathBuf>,
    #[arg(long)]
    json: bool,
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
    let (m, s, _) = ad::load_models(a.models.as_deref())?;
    let opts = ad::predict::RecommendOptions {
        sizes_m: a.sizes.iter().map(|d| d * 1e-3).collect(),
        min_balls: a.min_balls,
        max_balls: a.max_balls,
        ..Default::default()
    };
    let mut r = ad::recommend(&m, &s.index()?, &opts)?;
    r.truncate(a.top);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("{r}");
    }
    Ok(())
}
