//! `stress_vs_d.png` and `stress_vs_ff.png`: mean, 99th percentile and maximum of the
//! per-impact peak contact stress on the top surface against ball diameter (ff ≈ 19 %,
//! log d) and against filling fraction (d = 5 mm), each contact law present, with the
//! paper's reported values as reference markers.

use super::inputs::{series_gaps, Dem, Run, SeriesGaps, SeriesKind};
use super::style::HouseMesh;
use super::style::{self, font, frame, legend_panel, Area, Footer, Heading, Mark, PlotResult};
use super::{Ctx, Rendered, Table};
use anyhow::{bail, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::CoordTranslate;
use plotters::prelude::*;
use std::path::Path;

pub const FILE_D: &str = "stress_vs_d.png";
pub const FILE_FF: &str = "stress_vs_ff.png";

/// The paper's reported values (reference.md, "Headline results").
pub const PAPER_MEAN_5MM_MPA: f64 = 4300.0;
pub const PAPER_MAX_5MM_MPA: f64 = 14000.0;
pub const PAPER_PLATEAU_MPA: f64 = 6000.0;
pub const PAPER_PLATEAU_FROM_MM: f64 = 7.0;

pub fn render_d(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::D, out)
}

pub fn render_ff(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::Ff, out)
}

/// One statistic of one law: (x, MPa) along the series.
struct Curve {
    law: String,
    stat: &'static str,
    points: Vec<(f64, f64)>,
}

/// "fast mean": mean over impacts arriving at >= 1 m/s (summary `fast_impacts`), the
/// statistic closest to the paper's (docs/reproduction.md).
const STATS: [&str; 4] = ["mean", "fast mean", "p99", "max"];

fn stat_color(stat: &str) -> RGBColor {
    match stat {
        "mean" => style::color(0),
        "fast mean" => style::color(1),
        "p99" => style::color(2),
        _ => style::color(3),
    }
}

/// The curves of one series with their provenance: every law that has runs on it.
struct Series {
    curves: Vec<Curve>,
    files: Vec<String>,
    areas: Vec<String>,
    laws: Vec<String>,
}

/// The chart of one series: the curves in the body, the legend in a side panel.
fn draw(ctx: &Ctx, kind: SeriesKind, out: &Path) -> Result<Rendered> {
    let dem = ctx.dem()?;
    let gaps = series_gaps(&ctx.root, dem, kind);
    let series = gather(dem, kind);
    if series.laws.is_empty() {
        bail!(
            "no DEM result on the {} under data/dem: run `{}`",
            match kind {
                SeriesKind::D => "d series (ff ≈ 19 %)",
                SeriesKind::Ff => "ff series (d = 5 mm)",
            },
            super::inputs::SWEEP_CMD
        );
    }
    let (title, subtitle, xd) = words(kind);
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let footer = footer(&series, gaps);
    let mut fr = frame(out, style::SIZE, &heading, &footer)?;
    let yd = "per-impact peak contact stress, MPa (log scale)";
    let (body, side) = fr.body.split_horizontally(fr.body.dim_in_pixel().0 - 330);
    let legend = draw_panel(&body, kind, &series.curves, xd, yd)?;
    fr.note(xd);
    fr.note(yd);
    for l in legend_panel(&side, &legend, 40)?.0 {
        fr.note(l);
    }
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: match kind {
            SeriesKind::D => "Mean, p99 and maximum per-impact peak stress on the substrate against ball diameter at ff ≈ 19 %, for each contact law, against the paper's 4,300 / 14,000 MPa (5 mm) and ~6,000 MPa plateau (d ≥ 7 mm).".into(),
            SeriesKind::Ff => "Mean, p99 and maximum per-impact peak stress on the substrate against filling fraction at d = 5 mm, for each contact law, against the paper's 4,300 / 14,000 MPa at 19 %.".into(),
        },
        texts,
        numbers: numbers(dem, kind, &series.laws),
        empty_panels: vec![],
    })
}

/// Each law's curves along the series (one per statistic), with the files and area
/// definitions they come from; laws without a run on the series are left out.
fn gather(dem: &Dem, kind: SeriesKind) -> Series {
    let mut s = Series {
        curves: vec![],
        files: vec![],
        areas: vec![],
        laws: vec![],
    };
    for law in dem.laws() {
        let runs = dem.series(kind, &law);
        if runs.is_empty() {
            continue;
        }
        s.laws.push(law.clone());
        for r in &runs {
            s.files.push(r.summary_file());
            if !s.areas.iter().any(|a| a == r.area()) {
                s.areas.push(r.area().to_string());
            }
        }
        for stat in STATS {
            s.curves.push(Curve {
                law: law.clone(),
                stat,
                points: stat_points(&runs, kind, stat),
            });
        }
    }
    s
}

/// (x, MPa) of one statistic along the runs: x is d in mm or ff in %; points without
/// a positive finite value are dropped (log axis).
fn stat_points(runs: &[&Run], kind: SeriesKind, stat: &str) -> Vec<(f64, f64)> {
    let x = |r: &Run| match kind {
        SeriesKind::D => r.d_mm(),
        SeriesKind::Ff => r.ff() * 100.0,
    };
    runs.iter()
        .map(|r| {
            let top = &r.loaded.summary.top;
            let s = &top.stress_peak_mpa;
            let v = match stat {
                "mean" => s.mean,
                "fast mean" => top
                    .fast_impacts
                    .as_ref()
                    .map_or(f64::NAN, |f| f.stress_peak_mpa.mean),
                "p99" => s.p99,
                _ => s.max,
            };
            (x(r), v)
        })
        .filter(|p| p.1.is_finite() && p.1 > 0.0)
        .collect()
}

/// Title, subtitle and x-axis words of a series' chart.
fn words(kind: SeriesKind) -> (String, String, &'static str) {
    match kind {
        SeriesKind::D => (
            "Per-impact peak contact stress on the top surface vs ball diameter (ff ≈ 19 %, 50 g)".to_string(),
            "Mean, 99th percentile and maximum over all top-surface impacts of each condition, and the mean over impacts at >= 1 m/s (fast mean); black: the paper's values (5 mm: mean 4,300 and max 14,000 MPa; d ≥ 7 mm: mean ≈ 6,000 MPa)".to_string(),
            "ball diameter d, mm (log scale)",
        ),
        SeriesKind::Ff => (
            "Per-impact peak contact stress on the top surface vs filling fraction (d = 5 mm)".to_string(),
            "Mean, 99th percentile and maximum over all top-surface impacts of each condition, and the mean over impacts at >= 1 m/s (fast mean); black: the paper's values at 19 % (mean 4,300 MPa, max 14,000 MPa)".to_string(),
            "filling fraction ff, % (bic convention, V_ref = 43.86 cm³)",
        ),
    }
}

/// The provenance footer: files, laws (and their line styles), areas, the series' gaps.
fn footer(series: &Series, gaps: SeriesGaps) -> Footer {
    let laws = &series.laws;
    Footer {
        files: series.files.clone(),
        law: laws.join(", "),
        area: series.areas.join(", "),
        notes: std::iter::once(format!(
            "Statistics from summary.json top.stress_peak_mpa (per-impact peak, headline area definition); lines: {}",
            laws.iter()
                .map(|l| format!("{l} {}", if l == "hertz" { "solid" } else { "dashed" }))
                .collect::<Vec<_>>()
                .join(", ")
        ))
        .chain(gaps.note())
        .collect(),
        missing: gaps.missing,
    }
}

/// The axis ranges, x (d or ff) and y (MPa), covering the curves and the paper's values.
fn ranges(kind: SeriesKind, curves: &[Curve]) -> ((f64, f64), (f64, f64)) {
    let all = curves.iter().flat_map(|c| c.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        PAPER_MAX_5MM_MPA,
    );
    for &(x, y) in all {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    y0 = y0.min(PAPER_MEAN_5MM_MPA);
    let ref_x = paper_x(kind);
    let (x0, x1) = (x0.min(ref_x), x1.max(ref_x));
    let x1 = match kind {
        SeriesKind::D => x1.max(25.0),
        SeriesKind::Ff => x1,
    };
    ((x0, x1), (y0, y1))
}

/// Where the paper's 5 mm / 19 % point lies on the x axis.
fn paper_x(kind: SeriesKind) -> f64 {
    match kind {
        SeriesKind::D => 5.0,
        SeriesKind::Ff => 19.0,
    }
}

/// The plot in `body`, log d (with the house d ticks) or linear ff on x, log MPa on y,
/// padded around [`ranges`]; returns the legend entries.
fn draw_panel(
    body: &Area,
    kind: SeriesKind,
    curves: &[Curve],
    xd: &str,
    yd: &str,
) -> Result<Vec<(Mark, String)>> {
    let ((x0, x1), (y0, y1)) = ranges(kind, curves);
    let y_range = (y0 / 1.6)..(y1 * 1.6);
    match kind {
        SeriesKind::D => {
            let pad = 1.12;
            let (a, b) = (x0 / pad, x1 * pad);
            let x = (a..b).log_scale().with_key_points(style::log_ticks_d(a, b));
            plot(body, x, y_range, xd, yd, curves, kind)
        }
        SeriesKind::Ff => {
            let pad = (x1 - x0).max(1.0) * 0.06;
            plot(body, (x0 - pad)..(x1 + pad), y_range, xd, yd, curves, kind)
        }
    }
}

/// The README table: each law's runs on the series with their statistics.
fn numbers(dem: &Dem, kind: SeriesKind, laws: &[String]) -> Table {
    let mut numbers = Table::new(&[
        "law",
        "d, mm",
        "balls",
        "ff",
        "mean, MPa",
        "fast mean, MPa",
        "p99, MPa",
        "max, MPa",
    ]);
    for law in laws {
        for r in dem.series(kind, law) {
            let top = &r.loaded.summary.top;
            let s = &top.stress_peak_mpa;
            let fast = top.fast_impacts.as_ref().map(|f| f.stress_peak_mpa.mean);
            numbers.rows.push(vec![
                law.clone(),
                style::fmt_num(r.d_mm()),
                r.balls().to_string(),
                format!("{:.3}", r.ff()),
                style::fmt_num(s.mean),
                fast.map_or("n/a".into(), style::fmt_num),
                style::fmt_num(s.p99),
                style::fmt_num(s.max),
            ]);
        }
    }
    numbers
}

/// Build the axes in `area` and draw the curves and the paper's values; returns the
/// legend entries.
#[allow(clippy::too_many_arguments)]
fn plot<X>(
    area: &Area,
    x_spec: X,
    y_range: std::ops::Range<f64>,
    xd: &str,
    yd: &str,
    curves: &[Curve],
    kind: SeriesKind,
) -> Result<Vec<(Mark, String)>>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let mut ch = ChartBuilder::on(area)
        .margin(20)
        .margin_right(40)
        .x_label_area_size(60)
        .y_label_area_size(100)
        .build_cartesian_2d(x_spec, y_range.log_scale())
        .plot()?;
    ch.configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(&|v| style::fmt_log_tick(*v))
        .house()
        .draw()
        .plot()?;
    let mut legend = vec![];
    for c in curves {
        legend.push(draw_curve(&mut ch, c)?);
    }
    legend.extend(draw_paper(&mut ch, kind)?);
    Ok(legend)
}

/// A chart in (x, MPa) of any x axis kind.
type Chart<'a, 'b, CT> = ChartContext<'a, BitMapBackend<'b>, CT>;

/// One curve: hertz solid with circles, other laws dashed with triangles, in the
/// statistic's colour; returns its legend entry.
fn draw_curve<CT>(ch: &mut Chart<CT>, c: &Curve) -> Result<(Mark, String)>
where
    CT: CoordTranslate<From = (f64, f64)>,
{
    let col = stat_color(c.stat);
    let label = format!("{} law, {}", c.law, c.stat);
    let solid = c.law == "hertz";
    if solid {
        ch.draw_series(LineSeries::new(
            c.points.iter().copied(),
            col.stroke_width(2),
        ))
        .plot()?;
    } else {
        ch.draw_series(DashedLineSeries::new(
            c.points.iter().copied(),
            10,
            6,
            col.stroke_width(2),
        ))
        .plot()?;
    }
    if solid {
        ch.draw_series(c.points.iter().map(|&p| Circle::new(p, 6, col.filled())))
            .plot()?;
    } else {
        ch.draw_series(
            c.points
                .iter()
                .map(|&p| TriangleMarker::new(p, 7, col.filled())),
        )
        .plot()?;
    }
    Ok((
        Mark::Line {
            color: col,
            dashed: !solid,
            marker: if solid { 1 } else { 2 },
        },
        label,
    ))
}

/// The paper's values in black: the 5 mm / 19 % mean (star) and maximum (cross), and on
/// the d series the plateau of d ≥ 7 mm; returns their legend entries.
fn draw_paper<CT>(ch: &mut Chart<CT>, kind: SeriesKind) -> Result<Vec<(Mark, String)>>
where
    CT: CoordTranslate<From = (f64, f64)>,
{
    let black = style::REFERENCE;
    let rx = paper_x(kind);
    ch.draw_series(std::iter::once(Cross::new(
        (rx, PAPER_MAX_5MM_MPA),
        9,
        black.stroke_width(3),
    )))
    .plot()?;
    ch.draw_series(std::iter::once(
        EmptyElement::at((rx, PAPER_MEAN_5MM_MPA))
            + Polygon::new(style::star(0, 0), black.filled()),
    ))
    .plot()?;
    let mut legend = vec![
        (Mark::Star, "paper, 5 mm / 19 %: mean 4,300 MPa".into()),
        (Mark::Cross, "paper, 5 mm / 19 %: maximum 14,000 MPa".into()),
    ];
    if kind == SeriesKind::D {
        let l2 = "paper, d ≥ 7 mm: mean ≈ 6,000 MPa".to_string();
        ch.draw_series(std::iter::once(PathElement::new(
            vec![
                (PAPER_PLATEAU_FROM_MM, PAPER_PLATEAU_MPA),
                (25.0, PAPER_PLATEAU_MPA),
            ],
            black.stroke_width(4),
        )))
        .plot()?;
        ch.draw_series(std::iter::once(Text::new(
            "paper: ≈ 6,000 MPa (d ≥ 7 mm)",
            (PAPER_PLATEAU_FROM_MM, PAPER_PLATEAU_MPA * 1.12),
            font(16.0),
        )))
        .plot()?;
        legend.push((Mark::Thick(black), l2));
    }
    Ok(legend)
}
