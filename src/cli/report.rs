//! `bic report`: the charts, one condition's card (`--card`), or the compact histograms.

use super::args::AmountArgs;
use anyhow::{bail, Result};

#[derive(clap::Args)]
pub struct ReportArgs {
    /// Repository root holding data/, models/ and reports/ (refused when it has no
    /// data/).
    #[arg(long, default_value = ".")]
    root: std::path::PathBuf,
    /// Folder of the charts (default ROOT/reports; with --card --run, the run folder).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Draw one condition's card, OUT/cards/d<d>_n<balls>.png (--d and one of --ff,
    /// --balls, --mass-g), from its committed runs (the design's first); or, with --run,
    /// the card of one run folder.
    #[arg(long)]
    card: bool,
    /// Ball diameter of the card (mm).
    #[arg(long, requires = "card")]
    d: Option<f64>,
    /// With --card: draw the card of this run folder (e.g. a `bic simulate --out`
    /// folder), predicting from its own summary; anywhere, no repository needed.
    #[arg(long, value_name = "DIR", requires = "card", conflicts_with = "d")]
    run: Option<std::path::PathBuf>,
    /// With --run: directory with adhesion.json and dem_surface.json (default: the
    /// shipped models built into bic).
    #[arg(long, requires = "run")]
    models: Option<std::path::PathBuf>,
    #[command(flatten)]
    amount: AmountArgs,
    /// Write impact_histogram_top.csv from impacts_top.csv for every run under DIR.
    #[arg(long, value_name = "DIR", conflicts_with = "card")]
    histograms: Option<std::path::PathBuf>,
}

pub fn report(a: ReportArgs) -> Result<()> {
    if let Some(dir) = &a.run {
        if a.amount.given() {
            bail!("--ff, --balls and --mass-g go with --card --d, not --run (the run gives its condition)");
        }
        let out = a.out.clone().unwrap_or_else(|| dir.clone());
        let r = bic::report::card::render_run(
            dir,
            &out.join(bic::report::card::DIR),
            a.models.as_deref(),
        )?;
        println!("{}", r.file.display());
        return Ok(());
    }
    let card = match a.d.filter(|_| a.card) {
        Some(d) => Some((d, a.amount.amount()?)),
        None if a.card => {
            bail!("--card needs --d and an amount (--ff, --balls, --mass-g), or --run DIR")
        }
        None if a.amount.given() => bail!("--ff, --balls and --mass-g go with --card"),
        None => None,
    };
    let out = a.out.clone().unwrap_or_else(|| a.root.join("reports"));
    for f in bic::report::command(&a.root, &out, card, a.histograms.as_deref())? {
        println!("{}", f.display());
    }
    Ok(())
}
