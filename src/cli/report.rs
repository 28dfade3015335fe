//! `bic report`: the charts, one condition's card (`--card`), or the compact histograms.

use super::args::AmountArgs;
use anyhow::{bail, Result};

#[derive(clap::Args)]
pub struct ReportArgs {
    /// Repository root holding data/ and models/.
    #[arg(long, default_value = ".")]
    root: std::path::PathBuf,
    #[arg(long, default_value = "reports")]
    out: std::path::PathBuf,
    /// Draw one condition's card, OUT/cards/d<d>_n<balls>.png (--d and one of --ff,
    /// --balls, --mass-g), from its committed runs (the design's first).
    #[arg(long, requires = "d")]
    card: bool,
    /// Ball diameter of the card (mm).
    #[arg(long, requires = "card")]
    d: Option<f64>,
    #[command(flatten)]
    amount: AmountArgs,
    /// Write impact_histogram_top.csv from impacts_top.csv for every run under DIR.
    #[arg(long, value_name = "DIR", conflicts_with = "card")]
    histograms: Option<std::path::PathBuf>,
}

pub fn report(a: ReportArgs) -> Result<()> {
    let card = match a.d.filter(|_| a.card) {
        Some(d) => Some((d, a.amount.amount()?)),
        None if a.amount.given() => bail!("--ff, --balls and --mass-g go with --card"),
        None => None,
    };
    for f in bic::report::command(&a.root, &a.out, card, a.histograms.as_deref())? {
        println!("{}", f.display());
    }
    Ok(())
}
