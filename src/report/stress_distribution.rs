//! `stress_distribution_ff.png` and `stress_distribution_d.png`: distribution of the
//! per-impact peak contact stress on the top surface, one line per condition (histogram
//! on a log stress axis, share of impacts per bin), one panel per contact law, from
//! `impacts_top.csv` with each condition's headline area definition.

use super::inputs::{load_impacts, missing_in_series, Run, SeriesKind};
use super::style::HouseMesh;
use super::style::{self, font, frame, Footer, Heading, PlotResult};
use super::{Ctx, Rendered};
use anyhow::{bail, Result};
use plotters::prelude::*;
use std::path::Path;

pub const FILE_FF: &str = "stress_distribution_ff.png";
pub const FILE_D: &str = "stress_distribution_d.png";
/// Histogram bins per decade of stress.
pub const BINS_PER_DECADE: usize = 10;
/// Lowest lower end of the stress axis, MPa; the axis starts at the decade below the
/// smallest 1st percentile of the conditions, and impacts below it go to the first bin.
pub const FLOOR_MPA: f64 = 1.0;

pub fn render_ff(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::Ff, out)
}

pub fn render_d(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::D, out)
}

/// Per law: each run with its per-impact peak stresses (MPa).
type LawRuns<'a> = Vec<(&'a Run, Vec<f64>)>;

struct Line {
    label: String,
    colour: usize,
    /// (bin centre MPa, share %) for every bin of the common range.
    points: Vec<(f64, f64)>,
}

/// Share of `values` (%) per log bin, bins `lo * 10^(k / BINS_PER_DECADE)`.
fn histogram(values: &[f64], lo: f64, bins: usize) -> Vec<(f64, f64)> {
    let mut counts = vec![0usize; bins];
    let per = BINS_PER_DECADE as f64;
    for &v in values {
        let k = if v > lo {
            ((v / lo).log10() * per).floor()
        } else {
            0.0
        };
        counts[(k.max(0.0) as usize).min(bins - 1)] += 1;
    }
    let n = values.len().max(1) as f64;
    counts
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            (
                lo * 10f64.powf((k as f64 + 0.5) / per),
                100.0 * c as f64 / n,
            )
        })
        .collect()
}

fn draw(ctx: &Ctx, kind: SeriesKind, out: &Path) -> Result<Rendered> {
    let dem = ctx.dem()?;
    let laws: Vec<String> = dem
        .laws()
        .into_iter()
        .filter(|l| !dem.series(kind, l).is_empty())
        .collect();
    if laws.is_empty() {
        bail!(
            "no DEM result on the {} under data/dem: run `{}`",
            series_words(kind),
            super::inputs::SWEEP_CMD
        );
    }
    let mut files = vec![];
    let mut missing = missing_in_series(&ctx.root, dem, kind);
    let mut areas: Vec<String> = vec![];
    // Per law: the lines; also the common stress range.
    let mut per_law: Vec<(String, LawRuns)> = vec![];
    let (mut vmax, mut any) = (FLOOR_MPA * 10.0, false);
    for law in &laws {
        let mut v = vec![];
        for run in dem.series(kind, law) {
            files.push(run.summary_file());
            match load_impacts(run, run.area()) {
                Ok(imp) => {
                    files.push(run.file("impacts_top.csv"));
                    if !areas.iter().any(|a| a == run.area()) {
                        areas.push(run.area().to_string());
                    }
                    let s: Vec<f64> = imp
                        .iter()
                        .map(|i| i.stress_mpa)
                        .filter(|x| x.is_finite())
                        .collect();
                    for &x in &s {
                        vmax = vmax.max(x);
                        any = true;
                    }
                    v.push((run, s));
                }
                Err(_) => missing.push(run.file("impacts_top.csv")),
            }
        }
        per_law.push((law.clone(), v));
    }
    if !any {
        bail!(
            "no impacts_top.csv with impacts on the {} (e.g. {}): run `{}`",
            series_words(kind),
            missing.last().cloned().unwrap_or_default(),
            super::inputs::SWEEP_CMD
        );
    }
    // Lower end: the decade below the smallest 1st percentile (at least FLOOR_MPA).
    let q01 = per_law
        .iter()
        .flat_map(|(_, v)| v.iter())
        .filter(|(_, s)| !s.is_empty())
        .map(|(_, s)| {
            let mut s = s.clone();
            s.sort_by(f64::total_cmp);
            s[(s.len() - 1) / 100]
        })
        .fold(f64::INFINITY, f64::min);
    let lo = if q01.is_finite() && q01 > FLOOR_MPA {
        10f64.powf(q01.log10().floor())
    } else {
        FLOOR_MPA
    };
    // Upper end: the decade above the largest stress or the paper's maximum.
    let decades = (vmax.max(14000.0 * 1.05) / lo).log10().ceil().max(1.0) as usize;
    let bins = decades * BINS_PER_DECADE;
    let hi = lo * 10f64.powi(decades as i32);
    // One colour per condition across the panels.
    let mut keys: Vec<(f64, usize)> = per_law
        .iter()
        .flat_map(|(_, v)| v.iter().map(|(r, _)| (r.d_mm(), r.balls())))
        .collect();
    keys.sort_by(|a, b| match kind {
        SeriesKind::Ff => a.1.cmp(&b.1).then(a.0.total_cmp(&b.0)),
        SeriesKind::D => a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)),
    });
    keys.dedup();
    let colour_of = |r: &Run| {
        keys.iter()
            .position(|k| k.0 == r.d_mm() && k.1 == r.balls())
            .unwrap_or(0)
    };
    let mut panels: Vec<(String, Vec<Line>)> = vec![];
    let mut y_max: f64 = 1.0;
    for (law, v) in &per_law {
        let lines: Vec<Line> = v
            .iter()
            .map(|(run, s)| {
                let points = histogram(s, lo, bins);
                y_max = points.iter().map(|p| p.1).fold(y_max, f64::max);
                Line {
                    colour: colour_of(run),
                    label: format!("{} (n = {})", run.label(), s.len()),
                    points,
                }
            })
            .collect();
        panels.push((law.clone(), lines));
    }
    let title = format!(
        "Per-impact peak contact stress on the top surface — {}",
        series_title(kind)
    );
    let subtitle = format!(
        "Share of top-surface impacts per 1/{BINS_PER_DECADE}-decade stress bin (impacts below {} MPa in the first bin); stress = peak over each impact of normal force / instant contact area; one panel per contact law",
        style::fmt_num(lo)
    );
    let footer = Footer {
        files,
        law: laws.join(", "),
        area: areas.join(", "),
        notes: vec![
            "Dashed verticals: the paper's 5 mm / 19 % values, mean 4,300 MPa and maximum 14,000 MPa".into(),
        ],
        missing,
    };
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, style::SIZE, &heading, &footer)?;
    let cells = fr.body.split_evenly((1, panels.len()));
    let xd = "per-impact peak contact stress, MPa (log scale)";
    let yd = "share of impacts per bin, %".to_string();
    let mut legend = vec![];
    for ((law, lines), cell) in panels.iter().zip(&cells) {
        let mut ch = ChartBuilder::on(cell)
            .margin(16)
            .margin_right(50)
            .caption(format!("{law} law"), font(22.0))
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d((lo..hi).log_scale(), 0.0..y_max * 1.4)
            .plot()?;
        ch.configure_mesh()
            .x_desc(xd)
            .y_desc(yd.as_str())
            .x_label_formatter(&|v| style::fmt_log_tick(*v))
            .y_label_formatter(&|v| style::fmt_num(*v))
            .house()
            .draw()
            .plot()?;
        for x in [4300.0, 14000.0] {
            ch.draw_series(DashedLineSeries::new(
                vec![(x, 0.0), (x, y_max * 1.4)],
                8,
                6,
                style::REFERENCE.mix(0.6).stroke_width(2),
            ))
            .plot()?;
        }
        for l in lines {
            let c = style::color(l.colour);
            ch.draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(3)))
                .plot()?
                .label(l.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                });
            legend.push(l.label.clone());
        }
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(style::GREY)
            .label_font(font(15.0))
            .draw()
            .plot()?;
        fr.note(format!("{law} law"));
    }
    fr.note(xd);
    fr.note(yd);
    for l in legend {
        fr.note(l);
    }
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "How the per-impact peak stress on the substrate is distributed for each condition of the {}, on a log stress axis, one panel per contact law.",
            series_words(kind)
        ),
        texts,
        numbers: super::Table::default(),
    })
}

fn series_title(kind: SeriesKind) -> &'static str {
    match kind {
        SeriesKind::Ff => "ff series (d = 5 mm, filling fraction varied)",
        SeriesKind::D => "d series (ff ≈ 19 %, 50 g, ball diameter varied)",
    }
}

fn series_words(kind: SeriesKind) -> &'static str {
    match kind {
        SeriesKind::Ff => "ff series (d = 5 mm)",
        SeriesKind::D => "d series (ff ≈ 19 %)",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_shares_sum_to_100_and_floor_goes_to_first_bin() {
        let v = [0.01, 0.5, 1.5, 15.0, 150.0, 1e9];
        let h = histogram(&v, 1.0, 30);
        let total: f64 = h.iter().map(|p| p.1).sum();
        assert!((total - 100.0).abs() < 1e-9);
        assert!((h[0].1 - 200.0 / 6.0).abs() < 1e-9, "{:?}", h[0]);
        assert!((h[29].1 - 100.0 / 6.0).abs() < 1e-9);
        assert!((h[0].0 - 10f64.powf(0.05)).abs() < 1e-12);
    }
}
