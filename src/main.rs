//! `bic` command line: clap parsing and dispatch. Each command's flags, its call into the
//! library and its printing live in `cli/`; the work is in the library.

mod cli;

use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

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
    Impact(cli::impact::ImpactArgs),
    /// Simulate one operating condition: settle, vibrate, record the substrate contacts.
    ///
    /// Give the amount as exactly one of --ff, --balls, --mass-g. Filling-fraction convention:
    /// ff = N (pi/6) d^3 / V_ref with V_ref = 43.86 cm^3 (the paper's 19 % <-> 50 g pairing:
    /// 50 g / (0.19 * 6000 kg/m^3)), balls = round(ff V_ref / V_ball); it reproduces the
    /// paper's 15,921 balls of 1 mm and gives 127 (paper: 125) of 5 mm.
    Simulate(cli::simulate::SimulateArgs),
    /// Run the rows of a conditions CSV (e.g. data/conditions/paper_table2.csv), all or
    /// some (--rows, SLURM_ARRAY_TASK_ID), in parallel across rows, skipping completed ones
    /// and resuming interrupted ones; `sweep slurm` writes a Slurm job array for them,
    /// `sweep status` and `sweep merge` follow and collect it (docs/scale-out.md).
    ///
    /// SIGINT, SIGTERM and SIGUSR1 write the running rows' checkpoints and exit with
    /// status 75 (resume: run the same command again).
    Sweep(cli::sweep::SweepArgs),
    /// State of a run folder: complete, running (before its first checkpoint too),
    /// interrupted, with the progress of its last checkpoint (DIR/checkpoint.bin, see
    /// docs/process.md for the interval): phase, simulated time, wall time so far.
    Status {
        /// Run directory (e.g. data/dem/paper-cross/hertz/d5_n125).
        dir: std::path::PathBuf,
        /// Print the status as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Shrink an interrupted run's checkpoint to carry it to another machine: drop the
    /// recorded impacts before the statistics window, which no summary, histogram or map
    /// uses (only the full impacts_*.csv would list them); the run resumes as before.
    Trim {
        /// Run directory holding checkpoint.bin.
        dir: std::path::PathBuf,
    },
    /// End-to-end throughput of the vibrating chamber (particle-steps per second, median
    /// of several repeats).
    Bench(cli::bench::BenchArgs),
    /// Render every chart (PNG) from data/dem, data/adhesion and models into reports/,
    /// with reports/README.md; or one condition's card (--card), or a run's compact
    /// histograms (--histograms).
    Report(cli::report::ReportArgs),
    /// Write the ILLUSTRATIVE (not measured) adhesion dataset from DEM summaries, so the
    /// pipeline runs out of the box; the file and every output made from it say so.
    IllustrativeData(cli::adhesion::IllustrativeDataArgs),
    /// Fit the adhesion model (models/adhesion.json) and the DEM response surface
    /// (models/dem_surface.json) from adhesion CSVs and DEM summaries.
    Fit(cli::adhesion::FitArgs),
    /// Predict coating adhesion for ball diameter d (mm) and an amount of balls.
    ///
    /// Give the amount as exactly one of --ff, --balls, --mass-g (as for simulate). The
    /// condition must be feasible and inside the simulated design; the interval combines
    /// the regression, the DEM seed spread and the surface's interpolation error.
    Predict(cli::adhesion::PredictArgs),
    /// Rank feasible, simulated conditions by predicted adhesion (lower bound first).
    Recommend(cli::adhesion::RecommendArgs),
    /// Suggest what to run next: DEM conditions (`--for dem`, a conditions CSV for
    /// `bic sweep`) or coating trials (`--for trials`).
    Suggest(cli::adhesion::SuggestArgs),
}

fn run(cmd: Cmd, given: &[String]) -> Result<()> {
    match cmd {
        Cmd::Impact(a) => cli::impact::impact(a),
        Cmd::Simulate(a) => cli::simulate::simulate(a, given),
        Cmd::Sweep(a) => cli::sweep::sweep(a),
        Cmd::Status { dir, json } => cli::status::status(&dir, json),
        Cmd::Trim { dir } => cli::status::trim(&dir),
        Cmd::Bench(a) => cli::bench::bench(a),
        Cmd::Report(a) => cli::report::report(a),
        Cmd::IllustrativeData(a) => cli::adhesion::illustrative_data(a),
        Cmd::Fit(a) => cli::adhesion::fit(a),
        Cmd::Predict(a) => cli::adhesion::predict(a),
        Cmd::Recommend(a) => cli::adhesion::recommend(a),
        Cmd::Suggest(a) => cli::adhesion::suggest(a),
    }
}

/// A closed pipe (`bic recommend | head -2`) ends `bic` quietly, as it ends `cat`: Rust
/// ignores SIGPIPE, so every `println!` after the reader left would panic; resetting it
/// to the default once, here, covers every command's output (exit by the signal, status
/// 141 in a shell). bic writes only stdout and stderr to pipes, never its result files.
fn quiet_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread starts; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    quiet_on_broken_pipe();
    let m = Cli::command().get_matches();
    let given = cli::given_flags(&m);
    let cmd = Cli::from_arg_matches(&m).unwrap_or_else(|e| e.exit()).cmd;
    if let Err(e) = run(cmd, &given) {
        if e.is::<cli::Interrupted>() {
            eprintln!("{e}");
            std::process::exit(bic::process::rows::EXIT_RESUME);
        }
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
