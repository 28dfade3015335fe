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
pub mod convergence;
pub mod inputs;
pub mod ke_at_collision;
pub mod motion_cycle;
pub mod stress_distribution;
pub mod stress_vs;
pub mod style;
pub mod substrate_map;

#[cfg(test)]
pub(crate) mod fixtures;

use crate::adhesion::{AdhesionModel, DemSurface};
use anyhow::{bail, Context, Result};
use std::cell::OnceCell;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One chart written.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    pub file: PathBuf,
    pub title: String,
    /// One line for the README.
    pub explanation: String,
    /// Every string drawn on the chart (title, banner, axis labels, legend, footer).
    pub texts: Vec<String>,
    /// The numbers the chart shows, as a table for the README (empty: none given).
    pub numbers: Table,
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
    dem: OnceCell<Result<inputs::Dem, String>>,
    model: OnceCell<Result<AdhesionModel, String>>,
    surface: OnceCell<Result<DemSurface, String>>,
}

fn load_artifact<T>(
    root: &Path,
    rel: &str,
    what: &str,
    load: impl Fn(&Path) -> Result<T>,
) -> Result<T, String> {
    let p = root.join(rel);
    if !p.is_file() {
        return Err(format!(
            "{rel} ({what}) not found: run `{}` to produce it (after `{}`)",
            inputs::FIT_CMD,
            inputs::SWEEP_CMD
        ));
    }
    load(&p).map_err(|e| format!("{rel}: {e:#}"))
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
    pub fn dem(&self) -> Result<&inputs::Dem> {
        self.dem
            .get_or_init(|| inputs::load_dem(&self.root).map_err(|e| format!("{e:#}")))
            .as_ref()
            .map_err(|e| anyhow::anyhow!("{e}"))
    }

    /// `models/adhesion.json`.
    pub fn model(&self) -> Result<&AdhesionModel> {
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
            .map_err(|e| anyhow::anyhow!("{e}"))
    }

    /// `models/dem_surface.json`.
    pub fn surface(&self) -> Result<&DemSurface> {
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
            .map_err(|e| anyhow::anyhow!("{e}"))
    }
}

type ChartFn = fn(&Ctx, &Path) -> Result<Rendered>;

/// Every chart: output file name and the function drawing it.
pub const CHARTS: [(&str, ChartFn); 10] = [
    (motion_cycle::FILE, motion_cycle::render),
    (ke_at_collision::FILE, ke_at_collision::render),
    (stress_distribution::FILE_FF, stress_distribution::render_ff),
    (stress_distribution::FILE_D, stress_distribution::render_d),
    (stress_vs::FILE_D, stress_vs::render_d),
    (stress_vs::FILE_FF, stress_vs::render_ff),
    (adhesion_fit::FILE, adhesion_fit::render),
    (adhesion_map::FILE, adhesion_map::render),
    (substrate_map::FILE, substrate_map::render),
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
    let readme = out.join("README.md");
    std::fs::write(&readme, readme_text(&rendered, &skipped))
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

fn readme_text(rendered: &[Rendered], skipped: &[Skipped]) -> String {
    let mut s = String::from(
        "# bic report\n\nCharts drawn by `bic report` from `data/dem` (DEM sweep, step-size study) and `models/` \
         (adhesion fit). Each chart's footer names its input files, contact law, stress area \
         definition and the bic version. Charts marked ILLUSTRATIVE use generated, not measured, \
         adhesion data.\n",
    );
    for r in rendered {
        let name = r
            .file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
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
            "| law | d, mm | balls | ff | mean, MPa |",
            "| law | condition | steps per contact | seeds |",
            "(ILLUSTRATIVE, NOT MEASURED) | sd,",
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
                name.starts_with("adhesion_"),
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
        assert_eq!(skipped, [adhesion_fit::FILE, adhesion_map::FILE]);
        for s in &r.skipped {
            assert!(s.reason.contains("models/adhesion.json"), "{}", s.reason);
            assert!(s.reason.contains("`bic fit`"), "{}", s.reason);
        }
        assert_eq!(r.rendered.len(), CHARTS.len() - 2);
    }

    #[test]
    fn missing_impacts_file_is_named_with_the_command() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::dem_tree(dir.path());
        let p = dir
            .path()
            .join("data/dem/paper-cross/hertz/d5_n125/impacts_top.csv");
        std::fs::remove_file(p).unwrap();
        let ctx = Ctx::new(dir.path());
        let e = format!(
            "{:#}",
            ke_at_collision::render(&ctx, &dir.path().join("ke.png")).unwrap_err()
        );
        assert!(
            e.contains("data/dem/paper-cross/hertz/d5_n125/impacts_top.csv")
                && e.contains(inputs::SWEEP_CMD),
            "{e}"
        );
        // The distribution chart is drawn without it and says what is missing.
        let r = stress_distribution::render_ff(&ctx, &dir.path().join("sd.png")).unwrap();
        assert!(
            r.texts
                .iter()
                .any(|t| t.starts_with("Missing:") && t.contains("d5_n125/impacts_top.csv")),
            "{:?}",
            r.texts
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
        assert!(missing.contains("d1_n15921"), "{missing}");
    }
}
