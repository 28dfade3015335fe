//! `ke_at_collision.png`: distribution of the kinetic energy each ball brings into its
//! collision with the top surface, over the impacts of the statistics window, in the lab
//! frame and relative to the wall, for d = 5 mm, 125 balls, from the run's compact
//! `impact_histogram_top.csv`; the per-second sums the paper compares (94 J in 1 s) from
//! `summary.json`.

use super::hist_panel::{self, Axes, Line, Range};
use super::inputs::{load_histogram, Run};
use super::motion_cycle::headline_run;
use super::style::{self, frame, text_box, Footer, Heading};
use super::{Ctx, Rendered};
use crate::process::impact_histogram::{self, ImpactHistogram, BINS_PER_DECADE};
use anyhow::Result;
use std::path::Path;

pub const FILE: &str = "ke_at_collision.png";
/// Lowest lower end of the energy axis, J (impacts below it go to the first bin).
pub const FLOOR_J: f64 = 1e-12;

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(headline_run(ctx)?, out)
}

/// The two lines (lab frame, relative to the wall) of a run's histogram, pooled over
/// seeds when several, on a range covering both.
pub fn lines(hists: &[&ImpactHistogram]) -> (Range, Vec<Line>) {
    let lab: Vec<_> = hists.iter().map(|h| h.of("ke_lab")).collect();
    let rel: Vec<_> = hists.iter().map(|h| h.of("ke_rel")).collect();
    let floor_k = (FLOOR_J.log10() * BINS_PER_DECADE as f64).round() as i32;
    let both: Vec<_> = lab.iter().chain(&rel).copied().collect();
    let range = Range::covering(&both, floor_k, 0.0);
    let n: u64 = hists.iter().map(|h| h.impacts).sum();
    let mk = |rows: &[&[_]], label: String, colour, dashed| {
        let (shares, band) = hist_panel::pooled(&range, rows);
        Line {
            label,
            colour,
            dashed,
            shares,
            band,
        }
    };
    let seeds = if hists.len() > 1 {
        format!("{} seeds, band: their range, ", hists.len())
    } else {
        String::new()
    };
    (
        range,
        vec![
            mk(
                &lab,
                format!(
                    "lab frame, ½ m v² ({seeds}n = {})",
                    style::fmt_num(n as f64)
                ),
                style::color(0),
                false,
            ),
            mk(
                &rel,
                "relative to the wall, ½ m (v − v_wall)²".to_string(),
                style::color(1),
                true,
            ),
        ],
    )
}

/// Axis text of the KE panels.
pub const X_DESC: &str = "kinetic energy at collision, J (log scale)";
pub const Y_DESC: &str = "share of impacts per bin, %";

/// Draw the chart for one run.
pub fn draw(run: &Run, out: &Path) -> Result<Rendered> {
    let hist = load_histogram(run)?;
    let c = &run.loaded.summary.condition;
    let (range, lines) = lines(&[&hist]);
    let title = format!(
        "Kinetic energy of balls at collision with the top surface — {} ({} law)",
        run.label(),
        run.law()
    );
    let subtitle = format!(
        "Share of the {} top-surface impacts of the statistics window ({} s, {} Hz) per 1/{BINS_PER_DECADE}-decade bin of the ball's translational kinetic energy at onset; lab frame ½ m v², relative ½ m (v − v_wall)²",
        style::fmt_num(hist.impacts as f64),
        style::fmt_num(run.run().window_s),
        style::fmt_num(c.frequency_hz)
    );
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, style::SIZE, &heading, &footer(run))?;
    let ax = Axes {
        caption: "",
        range,
        y_max: hist_panel::y_max(&lines),
        x_desc: X_DESC,
        y_desc: Y_DESC,
        refs: &[],
        x_tick: hist_panel::sci_tick,
        caption_size: 1.0,
        legend_size: 16.0,
    };
    for t in hist_panel::draw(&fr.body, &ax, &lines)? {
        if !t.is_empty() {
            fr.note(t);
        }
    }
    text_box(&mut fr, &sums_lines(run), (120, 30), 16.0)?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "How much kinetic energy the balls bring into their impacts on the top surface ({}; all impacts of the statistics window), lab frame and relative to the wall, with the per-second sums the paper compares (94 J in 1 s).",
            run.label()
        ),
        texts,
        numbers: numbers(run, &hist),
        empty_panels: vec![],
    })
}

/// The provenance footer: the run's summary and histogram, its bic version and seed.
fn footer(run: &Run) -> Footer {
    let notes = vec![format!(
        "DEM run by bic {}, seed {}; sums per second over the statistics window from summary.json",
        run.run().version,
        run.run().seed,
    )];
    Footer {
        files: vec![run.summary_file(), run.file(impact_histogram::FILE)],
        law: run.law().into(),
        area: run.area().into(),
        notes,
        missing: vec![],
    }
}

/// The box of per-second sums (lab, relative), the impact rate and the paper's 94 J.
fn sums_lines(run: &Run) -> Vec<String> {
    let top = &run.loaded.summary.top;
    vec![
        format!(
            "Σ KE at collision, lab frame: {} J/s",
            style::fmt_num(top.ke_at_collision_lab_j_per_s)
        ),
        format!(
            "Σ KE at collision, relative: {} J/s",
            style::fmt_num(top.ke_at_collision_rel_j_per_s)
        ),
        format!(
            "top impacts: {} /s; paper (5 mm, 19 %): 94 J in 1 s",
            style::fmt_num(top.impacts_per_s())
        ),
    ]
}

/// The README table: the sums, the impact rate and count, and the median bins.
fn numbers(run: &Run, hist: &ImpactHistogram) -> super::Table {
    let top = &run.loaded.summary.top;
    let median = |name: &str| {
        let q = impact_histogram::quantity(name).expect("a KE quantity");
        hist_panel::median_bin(hist.of(name), q)
            .map_or("n/a".into(), |(a, b)| format!("{a:.3e} – {b:.3e} J"))
    };
    super::Table {
        header: vec!["quantity".into(), "value".into()],
        rows: vec![
            vec![
                "Σ KE at collision, lab frame, J/s".into(),
                style::fmt_num(top.ke_at_collision_lab_j_per_s),
            ],
            vec![
                "Σ KE at collision, relative, J/s".into(),
                style::fmt_num(top.ke_at_collision_rel_j_per_s),
            ],
            vec![
                "top impacts per s".into(),
                style::fmt_num(top.impacts_per_s()),
            ],
            vec![
                "impacts in the window (histogram)".into(),
                style::fmt_num(hist.impacts as f64),
            ],
            vec!["median bin, lab frame".into(), median("ke_lab")],
            vec!["median bin, relative".into(), median("ke_rel")],
        ],
    }
}
