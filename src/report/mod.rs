//! Charts (PNG) of the DEM results and the adhesion model, plus a `README.md` that shows
//! each chart with one line of explanation (`bic report`).
//!
//! One file per chart; [`style`] holds the bundled font, colours, number formats and the
//! frame (title, illustrative banner, provenance footer) every chart is drawn in;
//! [`inputs`] reads `data/dem`, `data/conditions` and `models`. The report knows nothing
//! of the physics: it draws what the sweep and the fit wrote. Output is deterministic for
//! the same inputs (no timestamps, no absolute paths, sorted inputs).
//!
//! See `docs/report.md`.

pub mod adhesion_fit;
pub mod adhesion_map;
pub mod card;
pub mod convergence;
pub mod error;
pub mod hist_panel;
pub mod inputs;
pub mod ke_at_collision;
pub mod motion_cycle;
pub mod pareto;
pub mod stress_distribution;
pub mod stress_vs;
pub mod style;
pub mod substrate_map;
pub mod substrate_vs;

#[cfg(test)]
pub(crate) mod fixtures;

use crate::adhesion::{AdhesionModel, DemSurface};
use anyhow::{bail, Context, Result};
pub use error::Error;
use std::cell::OnceCell;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One chart written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rendered {
    pub file: PathBuf,
    pub title: String,
    /// One line for the README.
    pub explanation: String,
    /// Every string drawn on the chart (title, banner, axis labels, legend, footer).
    pub texts: Vec<String>,
    /// The numbers the chart shows, as a table for the README (empty: none given).
    pub numbers: Table,
    /// Panels drawn without any data (named), e.g. a contact law with no histogram: a
    /// committed chart has none (tested).
    pub empty_panels: Vec<String>,
}

/// A small table of a chart's numbers (the README prints it in Markdown).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(header: &[&str]) -> Table {
        Table {
            header: header.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// The Markdown table, or "" when it has no rows.
    pub fn markdown(&self) -> String {
        if self.rows.is_empty() {
            return String::new();
        }
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let mut s = line(&self.header);
        s += &line(&vec!["---".to_string(); self.header.len()]);
        for r in &self.rows {
            s += &line(r);
        }
        s
    }
}

/// A chart that could not be drawn, and why (naming the missing file and the command).
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    pub file: String,
    pub reason: String,
}

/// What [`render_available`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    pub rendered: Vec<Rendered>,
    pub skipped: Vec<Skipped>,
    pub readme: PathBuf,
}

/// Inputs shared by the charts, loaded once on first use.
pub struct Ctx {
    pub root: PathBuf,
    dem: OnceCell<Result<inputs::Dem, Error>>,
    model: OnceCell<Result<AdhesionModel, Error>>,
    surface: OnceCell<Result<DemSurface, Error>>,
}

/// Load the artifact `rel` (under `root`) with `load`; absent, the error names the
/// commands that write it.
fn load_artifact<T>(
    root: &Path,
    rel: &'static str,
    what: &'static str,
    load: impl Fn(&Path) -> crate::adhesion::Result<T>,
) -> Result<T, Error> {
    let p = root.join(rel);
    if !p.is_file() {
        return Err(Error::MissingArtifact { rel, what });
    }
    load(&p).map_err(|e| Error::Artifact {
        rel,
        source: e.into(),
    })
}

impl Ctx {
    pub fn new(root: &Path) -> Ctx {
        Ctx {
            root: root.to_path_buf(),
            dem: OnceCell::new(),
            model: OnceCell::new(),
            surface: OnceCell::new(),
        }
    }

    /// DEM results under `data/dem`.
    pub fn dem(&self) -> Result<&inputs::Dem, Error> {
        self.dem
            .get_or_init(|| inputs::load_dem(&self.root).map_err(Error::dem))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// `models/adhesion.json`.
    pub fn model(&self) -> Result<&AdhesionModel, Error> {
        self.model
            .get_or_init(|| {
                load_artifact(
                    &self.root,
                    crate::adhesion::DEFAULT_MODEL_PATH,
                    "adhesion model",
                    crate::adhesion::load_model,
                )
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// `models/dem_surface.json`.
    pub fn surface(&self) -> Result<&DemSurface, Error> {
        self.surface
            .get_or_init(|| {
                load_artifact(
                    &self.root,
                    crate::adhesion::DEFAULT_SURFACE_PATH,
                    "DEM response surface",
                    crate::adhesion::load_surface,
                )
            })
            .as_ref()
            .map_err(Clone::clone)
    }
}

type ChartFn = fn(&Ctx, &Path) -> Result<Rendered>;

/// Every chart: output file name and the function drawing it.
pub const CHARTS: [(&str, ChartFn); 13] = [
    (motion_cycle::FILE, motion_cycle::render),
    (ke_at_collision::FILE, ke_at_collision::render),
    (stress_distribution::FILE_FF, stress_distribution::render_ff),
    (stress_distribution::FILE_D, stress_distribution::render_d),
    (stress_vs::FILE_D, stress_vs::render_d),
    (stress_vs::FILE_FF, stress_vs::render_ff),
    (adhesion_fit::FILE, adhesion_fit::render),
    (adhesion_map::FILE, adhesion_map::render),
    (pareto::FILE, pareto::render),
    (substrate_map::FILE, substrate_map::render),
    (substrate_vs::FILE_D, substrate_vs::render_d),
    (substrate_vs::FILE_FF, substrate_vs::render_ff),
    (convergence::FILE, convergence::render),
];

/// Draw every chart whose inputs exist into `out` (created if needed) and write
/// `out/README.md`; charts that cannot be drawn are listed with the reason.
pub fn render_available(root: &Path, out: &Path) -> Result<Report> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    style::ensure_font()?;
    let ctx = Ctx::new(root);
    let (mut rendered, mut skipped) = (Vec::new(), Vec::new());
    for (file, f) in CHARTS {
        match f(&ctx, &out.join(file)) {
            Ok(r) => rendered.push(r),
            Err(e) => skipped.push(Skipped {
                file: file.to_string(),
                reason: format!("{e:#}"),
            }),
        }
    }
    // The condition cards already in the report, redrawn from their runs.
    for (file, res) in card::redraw_existing(root, out) {
        match res {
            Ok(r) => rendered.push(r),
            Err(e) => skipped.push(Skipped {
                file: inputs::rel_path(out, &file),
                reason: format!("{e:#}"),
            }),
        }
    }
    let readme = out.join("README.md");
    crate::io::atomic_write(&readme, readme_text(out, &rendered, &skipped).as_bytes())
        .with_context(|| format!("cannot write {}", readme.display()))?;
    Ok(Report {
        rendered,
        skipped,
        readme,
    })
}

/// Draw every chart into `out` and write `out/README.md`; returns the files written
/// (the PNGs, then the README). Charts whose inputs are partly missing are drawn with
/// what exists (their footers say what is missing). Errors when a chart's inputs are
/// missing altogether, naming the file and the command that produces it; the charts that
/// could be drawn are still written.
pub fn render_all(root: &Path, out: &Path) -> Result<Vec<PathBuf>> {
    let r = render_available(root, out)?;
    if !r.skipped.is_empty() {
        let mut msg = format!(
            "{} of {} charts could not be drawn ({} written to {}):",
            r.skipped.len(),
            CHARTS.len(),
            r.rendered.len(),
            out.display()
        );
        for s in &r.skipped {
            let _ = write!(msg, "\n  {}: {}", s.file, s.reason);
        }
        bail!(msg);
    }
    let mut files: Vec<PathBuf> = r.rendered.into_iter().map(|c| c.file).collect();
    files.push(r.readme);
    Ok(files)
}

/// `bic report`: with `card` = (d in mm, amount), draw that condition's card into
/// `out/cards/`; with `histograms`, derive the compact impact histograms of every run
/// under that folder from its `impacts_top.csv`; else [`render_all`]. Returns the files
/// written.
pub fn command(
    root: &Path,
    out: &Path,
    card: Option<(f64, crate::process::condition::Amount)>,
    histograms: Option<&Path>,
) -> Result<Vec<PathBuf>> {
    if let Some(dir) = histograms {
        return Ok(crate::process::impact_histogram::derive_tree(dir)?);
    }
    check_root(root)?;
    match card {
        Some((d, amount)) => Ok(vec![
            card::render(root, &out.join(card::DIR), d, amount)?.file,
        ]),
        None => render_all(root, out),
    }
}

/// Refuse a `--root` that is not a bic repository (no `data/`): the charts and the
/// design's cards are drawn from its data/ and models/, and reports/README.md goes under
/// it, never into whatever folder bic runs in.
pub fn check_root(root: &Path) -> Result<()> {
    if root.join("data").is_dir() {
        return Ok(());
    }
    anyhow::bail!(
        "{}: not a bic repository root (no data/ folder): give --root DIR, the folder holding data/, models/ and reports/; \
         for the card of a run folder of your own, bic report --card --run DIR",
        if root.as_os_str().is_empty() || root == Path::new(".") {
            "the current folder".to_string()
        } else {
            root.display().to_string()
        }
    )
}

fn readme_text(out: &Path, rendered: &[Rendered], skipped: &[Skipped]) -> String {
    let mut s = String::from(
        "# bic report\n\nCharts drawn by `bic report` from `data/dem` (DEM sweep, step-size study) and `models/` \
         (adhesion fit). Each chart's footer names its input files, contact law, stress area \
         definition and the bic version. Charts marked ILLUSTRATIVE use generated, not measured, \
         adhesion data.\n",
    );
    for r in rendered {
        let name = inputs::rel_path(out, &r.file);
        let _ = write!(
            s,
            "\n## {}\n\n![{}]({name})\n\n{}\n",
            r.title, r.title, r.explanation
        );
        let table = r.numbers.markdown();
        if !table.is_empty() {
            let _ = write!(s, "\n{table}");
        }
    }
    if !skipped.is_empty() {
        s.push_str("\n## Not drawn\n\n");
        for k in skipped {
            let _ = writeln!(s, "- `{}`: {}", k.file, k.reason.replace('\n', " "));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adhesion::ILLUSTRATIVE_BANNER;

    /// One fixture tree, two renders: every chart is written, decodes, is not blank,
    /// is the same both times, carries a footer, and carries the illustrative label
    /// exactly when it uses the (illustrative) adhesion model.
    #[test]
    fn renders_every_chart_deterministically_with_labels() {
        let mut t = Table::new(&["a", "b"]);
        assert_eq!(t.markdown(), "");
        t.rows.push(vec!["1".into(), "x".into()]);
        assert_eq!(t.markdown(), "| a | b |\n| --- | --- |\n| 1 | x |\n");
        let dir = tempfile::tempdir().unwrap();
        fixtures::full_tree(dir.path());
        convergence::fixture::tree(dir.path());
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        let files = render_all(dir.path(), &a).unwrap();
        assert_eq!(files.len(), CHARTS.len() + 1);
        for (name, _) in CHARTS {
            let p = a.join(name);
            assert!(files.contains(&p), "{name} not returned");
            fixtures::assert_png_drawn(&p);
        }
        let readme = std::fs::read_to_string(a.join("README.md")).unwrap();
        for (name, _) in CHARTS {
            assert!(readme.contains(&format!("]({name})")), "{readme}");
        }
        assert!(!readme.contains("Not drawn"));
        // The numbers beside the charts that give them, as Markdown tables.
        for row in [
            "| uniformity CV (bins) |",
            "| Σ KE at collision, lab frame, J/s |",
            "| law | d, mm | balls | ff | seeds | mean, MPa |",
            "| law | condition | steps per contact | seeds |",
            "(ILLUSTRATIVE, NOT MEASURED) | sd,",
            "| phase | t, s | chamber z, mm |",
            "| law | d, mm | balls | ff | seeds | impacts | median bin, MPa |",
            "| rank | d, mm | balls | ff | predicted adhesion, MPa (ILLUSTRATIVE, NOT MEASURED) |",
        ] {
            assert!(readme.contains(row), "no `{row}` in the README");
        }

        let r = render_available(dir.path(), &b).unwrap();
        assert!(r.skipped.is_empty(), "{:?}", r.skipped);
        for name in CHARTS.iter().map(|c| c.0).chain(["README.md"]) {
            let (x, y) = (
                std::fs::read(a.join(name)).unwrap(),
                std::fs::read(b.join(name)).unwrap(),
            );
            assert!(x == y, "{name} differs between two renders");
        }
        for c in &r.rendered {
            let name = c.file.file_name().unwrap().to_string_lossy().into_owned();
            let labelled = c.texts.iter().any(|t| t.contains(ILLUSTRATIVE_BANNER));
            assert_eq!(
                labelled,
                name.starts_with("adhesion_") || name == pareto::FILE,
                "{name}: {:?}",
                c.texts
            );
            assert!(
                c.texts.iter().any(|t| t.contains("drawn by bic ")),
                "{name}"
            );
            assert!(c.texts.iter().any(|t| t.starts_with("Data: ")), "{name}");
        }
    }

    #[test]
    fn missing_dem_names_file_and_sweep_command() {
        let dir = tempfile::tempdir().unwrap();
        let e = format!(
            "{:#}",
            render_all(dir.path(), &dir.path().join("r")).unwrap_err()
        );
        assert!(e.contains("data/dem"), "{e}");
        assert!(e.contains(inputs::SWEEP_CMD), "{e}");
        assert!(e.contains("models/adhesion.json"), "{e}");
        assert!(e.contains("`bic fit`"), "{e}");
        assert!(e.contains(inputs::SUBSTRATE_CMD), "{e}");
        assert!(e.contains(inputs::CONVERGENCE_DIR), "{e}");
        assert!(e.contains(inputs::CONVERGENCE_CMD), "{e}");
        // The README still lists what was not drawn.
        let readme = std::fs::read_to_string(dir.path().join("r/README.md")).unwrap();
        assert!(readme.contains("Not drawn") && readme.contains(inputs::SWEEP_CMD));
    }

    #[test]
    fn missing_models_name_fit_command_and_dem_charts_still_drawn() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        convergence::fixture::tree(dir.path());
        let r = render_available(dir.path(), &dir.path().join("r")).unwrap();
        let skipped: Vec<&str> = r.skipped.iter().map(|s| s.file.as_str()).collect();
        assert_eq!(
            skipped,
            [adhesion_fit::FILE, adhesion_map::FILE, pareto::FILE]
        );
        for s in &r.skipped {
            assert!(s.reason.contains("models/adhesion.json"), "{}", s.reason);
            assert!(s.reason.contains("`bic fit`"), "{}", s.reason);
        }
        assert_eq!(r.rendered.len(), CHARTS.len() - 3);
    }

    #[test]
    fn missing_histogram_is_named_with_the_command() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        let run = "data/dem/paper-cross/hertz/d5_n125";
        let hist = format!("{run}/impact_histogram_top.csv");
        std::fs::remove_file(dir.path().join(&hist)).unwrap();
        let ctx = Ctx::new(dir.path());
        let e = format!(
            "{:#}",
            ke_at_collision::render(&ctx, &dir.path().join("ke.png")).unwrap_err()
        );
        assert!(
            e.contains(&hist) && e.contains(&format!("bic report --histograms {run}")),
            "{e}"
        );
        // The distribution chart is drawn without it and says what is missing.
        let r = stress_distribution::render_ff(&ctx, &dir.path().join("sd.png")).unwrap();
        assert!(
            r.texts
                .iter()
                .any(|t| t.starts_with("Missing:") && t.contains(&hist)),
            "{:?}",
            r.texts
        );
        assert!(r.empty_panels.is_empty());
    }

    #[test]
    fn a_law_without_histograms_is_an_empty_panel() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        for d in ["d5_n64", "d5_n125", "d2_n1990"] {
            let p = format!("data/dem/paper-cross/linear/{d}/impact_histogram_top.csv");
            std::fs::remove_file(dir.path().join(p)).unwrap();
        }
        let ctx = Ctx::new(dir.path());
        let r = stress_distribution::render_ff(&ctx, &dir.path().join("sd.png")).unwrap();
        assert_eq!(r.empty_panels, ["linear law"]);
        let m = r.texts.iter().find(|t| t.starts_with("Missing:")).unwrap();
        assert!(m.contains("linear/d5_n64/impact_histogram_top.csv"), "{m}");
    }

    #[test]
    fn histogram_bins_unlike_the_charts_are_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        let rel = "data/dem/paper-cross/hertz/d5_n64/impact_histogram_top.csv";
        let p = dir.path().join(rel);
        // Twenty bins a decade instead of ten: the first bin's upper edge is off the grid.
        let text = std::fs::read_to_string(&p).unwrap();
        let line = text
            .lines()
            .find(|l| l.starts_with("peak_stress_force_hertz,"))
            .unwrap();
        let cells: Vec<&str> = line.split(',').collect();
        let lo: f64 = cells[2].parse().unwrap();
        let bad = format!(
            "{},{},{:.6e},{:.6e},{}",
            cells[0],
            cells[1],
            lo,
            lo * 10f64.powf(0.05),
            cells[4]
        );
        std::fs::write(&p, text.replace(line, &bad)).unwrap();
        let ctx = Ctx::new(dir.path());
        let e = format!(
            "{:#}",
            stress_distribution::render_ff(&ctx, &dir.path().join("sd.png")).unwrap_err()
        );
        assert!(
            e.contains(rel) && e.contains("does not match the chart's bins"),
            "{e}"
        );
        assert!(
            e.contains("bic report --histograms data/dem/paper-cross/hertz/d5_n64"),
            "{e}"
        );
    }

    #[test]
    fn several_seeds_are_pooled_with_their_range() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        let seed2 = "data/dem/seeds/hertz/d5_n125_seed2";
        fixtures::condition_in(dir.path(), seed2, "hertz", 5.0, 125, 2000.0, 2);
        let ctx = Ctx::new(dir.path());
        let r = stress_distribution::render_ff(&ctx, &dir.path().join("sd.png")).unwrap();
        let label = r
            .texts
            .iter()
            .find(|t| t.starts_with("d = 5 mm, 125 balls"))
            .unwrap();
        assert!(label.contains("2 seeds (band: their range)"), "{label}");
        assert!(r.texts.iter().any(|t| t.contains(seed2)), "{:?}", r.texts);
        let row = r
            .numbers
            .rows
            .iter()
            .find(|row| row[0] == "hertz" && row[2] == "125")
            .unwrap();
        assert_eq!(row[4], "1, 2");
        // The pooled histogram counts both seeds' impacts.
        let h = |rel: &str| {
            crate::process::impact_histogram::read(
                &dir.path().join(rel).join("impact_histogram_top.csv"),
                rel,
                "c",
            )
            .unwrap()
            .impacts
        };
        let n = h("data/dem/paper-cross/hertz/d5_n125") + h(seed2);
        assert_eq!(row[5], style::fmt_num(n as f64));
        // One seed alone has no band.
        let ff_one = r
            .texts
            .iter()
            .find(|t| t.starts_with("d = 5 mm, 64 balls"))
            .unwrap();
        assert!(!ff_one.contains("seeds"), "{ff_one}");
    }

    #[test]
    fn a_card_is_drawn_from_the_design_runs_with_the_prediction() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::full_tree(dir.path());
        fixtures::card_tree(dir.path());
        let out = dir.path().join("r");
        let files = command(
            dir.path(),
            &out,
            Some((5.0, crate::process::condition::Amount::Balls(125))),
            None,
        )
        .unwrap();
        let png = out.join("cards/d5_n125.png");
        assert_eq!(files, vec![png.clone()]);
        fixtures::assert_png_drawn(&png);
        let r = card::render(
            dir.path(),
            &out.join("cards"),
            5.0,
            crate::process::condition::Amount::Balls(125),
        )
        .unwrap();
        assert_eq!(
            std::fs::read(&png).unwrap(),
            std::fs::read(&r.file).unwrap()
        );
        let all = r.texts.join("\n");
        for want in [
            ILLUSTRATIVE_BANNER,
            "seeds 1, 2",
            "data/dem/design/hertz/{d5_n125_s1, d5_n125_s2}/impact_histogram_top.csv",
            "data/dem/design/hertz/d5_n125_s1/substrate_map.csv",
            "models/adhesion.json",
            "Contact law: hertz · stress area definition: force_hertz · drawn by bic ",
            "2 seeds, band: their range",
            "ISO 13779-2 (≥ 15 MPa, red dashed): mean ",
            "Condition: d = 5 mm, 125 balls",
        ] {
            assert!(all.contains(want), "no `{want}` in {all}");
        }
        assert!(!all.contains("Missing:"));
        // The same prediction as `bic predict`.
        let ctx = Ctx::new(dir.path());
        let c = crate::adhesion::predict::paper_condition(
            5e-3,
            crate::process::condition::Amount::Balls(125),
        )
        .unwrap();
        let p = crate::adhesion::predict(
            &c,
            ctx.model().unwrap(),
            &ctx.surface().unwrap().index().unwrap(),
        )
        .unwrap();
        let (lo, m, hi) = p.bounds();
        let want = format!(
            "{} [{}, {}]",
            style::fmt_num(m),
            style::fmt_num(lo),
            style::fmt_num(hi)
        );
        assert!(
            r.numbers.rows.iter().any(|row| row[1] == want),
            "{:?} vs {want}",
            r.numbers.rows
        );
        // `bic report` redraws the cards it finds, and lists them in the README.
        let rep = render_available(dir.path(), &out).unwrap();
        assert!(rep.rendered.iter().any(|c| c.file == png));
        let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
        assert!(readme.contains("](cards/d5_n125.png)"), "{readme}");
    }

    #[test]
    fn a_card_without_a_run_names_the_simulate_command() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::full_tree(dir.path());
        use crate::process::condition::Amount;
        let out = dir.path().join("r");
        let e = format!(
            "{:#}",
            card::render(dir.path(), &out, 10.0, Amount::Balls(16)).unwrap_err()
        );
        assert!(
            e.contains("bic simulate --d 10 --balls 16 --out data/dem/card/hertz/d10_n16"),
            "{e}"
        );
        // The paper's run lacks the substrate map: said so.
        assert!(
            e.contains("data/dem/paper-cross/hertz/d10_n16 lacks substrate_map.csv"),
            "{e}"
        );
        // The amount rules of `bic simulate`: infeasible and malformed amounts are refused.
        let e = format!(
            "{:#}",
            card::render(dir.path(), &out, 5.0, Amount::Balls(5000)).unwrap_err()
        );
        assert!(
            e.contains("infeasible") || e.contains("not feasible") || e.contains("at most"),
            "{e}"
        );
        assert!(card::render(dir.path(), &out, 5.0, Amount::FillFraction(-0.1)).is_err());
        assert!(
            !out.join("cards").exists()
                || std::fs::read_dir(out.join("cards"))
                    .unwrap()
                    .next()
                    .is_none()
        );
    }

    #[test]
    fn a_design_on_one_line_is_refused_with_the_reason() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        for sub in ["hertz/d2_n1990", "hertz/d3_n590", "hertz/d10_n16"] {
            std::fs::remove_dir_all(dir.path().join(inputs::DEM_DIR).join(sub)).unwrap();
        }
        let dem = dir.path().join(inputs::DEM_DIR).join("hertz");
        let e = crate::adhesion::surface_to_file(&[dem], &dir.path().join("s.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("do not span an area"), "{e}");
    }

    #[test]
    fn partial_sweep_is_drawn_and_footer_says_what_is_missing() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        std::fs::remove_dir_all(dir.path().join("data/dem/paper-cross/linear")).unwrap();
        let ctx = Ctx::new(dir.path());
        let r = stress_vs::render_d(&ctx, &dir.path().join("s.png")).unwrap();
        fixtures::assert_png_drawn(&r.file);
        let missing = r.texts.iter().find(|t| t.starts_with("Missing:")).unwrap();
        assert!(missing.contains("linear law: no data"), "{missing}");
        assert!(!missing.contains("d1_n15921"), "{missing}");
        // Planned but not simulated conditions are a note, not a missing input.
        let planned = r
            .texts
            .iter()
            .find(|t| t.starts_with("Planned in "))
            .unwrap();
        assert!(
            planned.contains("not simulated: hertz d1_n15921"),
            "{planned}"
        );
    }

    /// The committed report from a clean copy of the committed inputs (the tracked files
    /// of data/, models/ and reports/, as `git ls-files` lists them): every committed
    /// chart and card regenerates byte for byte, the README too, nothing is skipped, no
    /// chart has an empty panel or a `Missing:` footer, and both panels of each
    /// distribution chart carry coloured lines.
    #[test]
    fn committed_charts_regenerate_byte_for_byte_and_are_complete() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let tmp = tempfile::tempdir().unwrap();
        let clone = tmp.path().join("clone");
        let committed = clone_committed(root, &clone);
        let out = clone.join("reports");
        let r = render_available(&clone, &out).unwrap();
        assert!(r.skipped.is_empty(), "{:?}", r.skipped);
        let mut drawn: Vec<String> = r
            .rendered
            .iter()
            .map(|c| format!("reports/{}", inputs::rel_path(&out, &c.file)))
            .collect();
        drawn.push("reports/README.md".into());
        for c in &r.rendered {
            let name = inputs::rel_path(&out, &c.file);
            assert!(
                c.empty_panels.is_empty(),
                "{name}: empty panels {:?}",
                c.empty_panels
            );
            assert!(
                !c.texts.iter().any(|t| t.starts_with("Missing:")),
                "{name}: {:?}",
                c.texts.iter().find(|t| t.starts_with("Missing:"))
            );
        }
        for rel in &committed {
            if !(rel.ends_with(".png") || rel.ends_with("README.md")) {
                continue;
            }
            assert!(
                drawn.contains(rel),
                "{rel} is committed but not drawn by bic report"
            );
            let (a, b) = (
                std::fs::read(root.join(rel)).unwrap(),
                std::fs::read(clone.join(rel)).unwrap(),
            );
            assert!(
                a == b,
                "{rel} does not regenerate byte for byte: run `bic report`"
            );
        }
        assert_distribution_panels_coloured(&out);
    }

    /// Copy the tracked files of data/, models/ and reports/ (as `git ls-files` lists
    /// them, present in the working tree) from `root` to `clone`; returns the reports'.
    fn clone_committed(root: &Path, clone: &Path) -> Vec<String> {
        let ls = std::process::Command::new("git")
            .arg("-C")
            .arg(root)
            .args(["ls-files", "-z", "--", "data", "models", "reports"])
            .output();
        let Some(ls) = ls.ok().filter(|o| o.status.success()) else {
            panic!(
                "git ls-files failed in {}: this test needs the git checkout",
                root.display()
            );
        };
        let mut committed = vec![];
        for f in ls.stdout.split(|&b| b == 0).filter(|f| !f.is_empty()) {
            let rel = String::from_utf8_lossy(f).into_owned();
            let (from, to) = (root.join(&rel), clone.join(&rel));
            if !from.is_file() {
                continue; // deleted in the working tree
            }
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(&from, &to).unwrap();
            if rel.starts_with("reports/") {
                committed.push(rel);
            }
        }
        committed
    }

    /// Both panels of each distribution chart under `out` carry coloured lines.
    fn assert_distribution_panels_coloured(out: &Path) {
        for name in [stress_distribution::FILE_FF, stress_distribution::FILE_D] {
            let img = image::open(out.join(name)).unwrap().to_rgb8();
            let (w, h) = img.dimensions();
            for half in 0..2 {
                let coloured = (half * w / 2..(half + 1) * w / 2)
                    .flat_map(|x| (h / 8..h * 4 / 5).map(move |y| (x, y)))
                    .filter(|&(x, y)| {
                        let p = img.get_pixel(x, y).0;
                        let (mx, mn) = (p.iter().max().unwrap(), p.iter().min().unwrap());
                        mx - mn > 60
                    })
                    .count();
                assert!(
                    coloured > 2000,
                    "{name}: panel {half} has {coloured} coloured pixels"
                );
            }
        }
    }
}
