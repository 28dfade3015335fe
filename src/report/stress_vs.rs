//! `stress_vs_d.png` and `stress_vs_ff.png`: mean, 99th percentile and maximum of the
//! per-impact peak contact stress on the top surface against ball diameter (ff ≈ 19 %,
//! log d) and against filling fraction (d = 5 mm), each contact law present, with the
//! paper's reported values as reference markers.

use super::inputs::{self, series_gaps, Dem, Run, SeriesGaps, SeriesKind};
use super::style::HouseMesh;
use super::style::{self, font, frame, legend_panel, Area, Footer, Heading, Mark, PlotResult};
use super::{Ctx, Rendered, Table};
use crate::process::stats;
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

/// One statistic of one law: (x, MPa) along the series, the seed mean of each node, and
/// (x, lowest seed, mean, highest seed) where a node has several seeds.
struct Curve {
    law: String,
    stat: &'static str,
    points: Vec<(f64, f64)>,
    bars: Vec<Bar>,
}

/// A node's seed range: (x, lowest seed, mean, highest seed).
type Bar = (f64, f64, f64, f64);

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

/// The curves of one series with their provenance: every law that has runs on it, its
/// nodes (the seeds of each condition) and where they came from.
struct Series<'a> {
    curves: Vec<Curve>,
    files: Vec<String>,
    areas: Vec<String>,
    laws: Vec<String>,
    nodes: Vec<(String, Vec<Vec<&'a Run>>)>,
    sources: Vec<String>,
    /// Laws drawn from the design, whose gaps against the paper's table do not apply.
    from_design: Vec<String>,
}

/// The chart of one series: the curves in the body, the legend in a side panel.
fn draw(ctx: &Ctx, kind: SeriesKind, out: &Path) -> Result<Rendered> {
    let dem = ctx.dem()?;
    let design = inputs::load_runs_if_any(&ctx.root, inputs::DESIGN_DIR)?;
    let timed = inputs::load_runs_if_any(&ctx.root, inputs::TIMED_SWEEP_DIR)?;
    let series = gather(dem, &design, &timed, kind);
    let gaps = gaps_of(&ctx.root, dem, &series, kind);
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
        numbers: numbers(&series),
        empty_panels: vec![],
    })
}

/// Each law's nodes on the series and their curves (one per statistic), with the files
/// and area definitions they come from. A law's nodes are the design's (seeds grouped)
/// once it has at least as many on the series as the paper's cross, else the cross's;
/// on the d series a missing 1 mm node comes from the timed sweep. Laws without a run on
/// the series are left out.
fn gather<'a>(dem: &'a Dem, design: &'a [Run], timed: &'a [Run], kind: SeriesKind) -> Series<'a> {
    let mut s = Series {
        curves: vec![],
        files: vec![],
        areas: vec![],
        laws: vec![],
        nodes: vec![],
        sources: vec![],
        from_design: vec![],
    };
    let mut laws = dem.laws();
    laws.extend(design.iter().map(|r| r.law().to_string()));
    laws.sort();
    laws.dedup();
    for law in laws {
        let Some((mut nodes, source)) = law_nodes(dem, design, &law, kind) else {
            continue;
        };
        if source == inputs::DESIGN_DIR {
            s.from_design.push(law.clone());
        }
        s.sources.push(format!("{law}: {source}"));
        if kind == SeriesKind::D && !nodes.iter().any(|g| g[0].d_mm() < 1.5) {
            let one = timed
                .iter()
                .filter(|r| r.law() == law && r.d_mm() < 1.5 && kind.contains(r.d_mm(), r.ff()));
            if let Some(r) = one.min_by(|a, b| a.d_mm().total_cmp(&b.d_mm())) {
                s.sources.push(format!(
                    "{law} 1 mm: {} (one seed, {} s of vibration, statistics over the last {} s)",
                    r.rel,
                    style::fmt_num(r.run().vibration_s),
                    style::fmt_num(r.run().window_s)
                ));
                nodes.insert(0, vec![r]);
            }
        }
        s.laws.push(law.clone());
        for r in nodes.iter().flatten() {
            s.files.push(r.summary_file());
            if !s.areas.iter().any(|a| a == r.area()) {
                s.areas.push(r.area().to_string());
            }
        }
        for stat in STATS {
            let (points, bars) = stat_points(&nodes, kind, stat);
            s.curves.push(Curve {
                law: law.clone(),
                stat,
                points,
                bars,
            });
        }
        s.nodes.push((law, nodes));
    }
    s
}

/// One law's nodes on the series, ordered along it, and the folder they come from.
fn law_nodes<'a>(
    dem: &'a Dem,
    design: &'a [Run],
    law: &str,
    kind: SeriesKind,
) -> Option<(Vec<Vec<&'a Run>>, &'static str)> {
    let on = |r: &&Run| r.law() == law && kind.contains(r.d_mm(), r.ff());
    let mut ours = inputs::group_by_condition(design.iter().filter(on));
    let cross: Vec<Vec<&Run>> = dem.series(kind, law).into_iter().map(|r| vec![r]).collect();
    let x = |g: &Vec<&Run>| match kind {
        SeriesKind::D => g[0].d_mm(),
        SeriesKind::Ff => g[0].ff(),
    };
    ours.sort_by(|a, b| x(a).total_cmp(&x(b)));
    if !ours.is_empty() && ours.len() >= cross.len() {
        Some((ours, inputs::DESIGN_DIR))
    } else if !cross.is_empty() {
        Some((cross, inputs::DEM_DIR))
    } else {
        None
    }
}

/// One statistic's seed means along the nodes (x is d in mm or ff in %) and the seed
/// range of nodes with several seeds; a node without a positive finite value in every
/// seed is dropped (log axis).
fn stat_points(nodes: &[Vec<&Run>], kind: SeriesKind, stat: &str) -> (Vec<(f64, f64)>, Vec<Bar>) {
    let (mut points, mut bars) = (vec![], vec![]);
    for g in nodes {
        let v: Vec<f64> = g.iter().map(|r| stat_value(r, stat)).collect();
        if !v.iter().all(|v| v.is_finite() && *v > 0.0) {
            continue;
        }
        let x = match kind {
            SeriesKind::D => g[0].d_mm(),
            SeriesKind::Ff => g[0].ff() * 100.0,
        };
        let mean = stats::mean(&v);
        points.push((x, mean));
        if v.len() > 1 {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            bars.push((x, lo, mean, hi));
        }
    }
    (points, bars)
}

/// One run's value of a statistic, MPa (NaN when the summary lacks it).
fn stat_value(r: &Run, stat: &str) -> f64 {
    let top = &r.loaded.summary.top;
    let s = &top.stress_peak_mpa;
    match stat {
        "mean" => s.mean,
        "fast mean" => top.fast_impacts.stress_peak_mpa.mean,
        "p99" => s.p99,
        _ => s.max,
    }
}

/// The series' gaps against the paper's table, for the laws drawn from the cross only
/// (the design has its own plan), and without the 1 mm node once the timed sweep's is
/// drawn.
fn gaps_of(root: &Path, dem: &Dem, series: &Series, kind: SeriesKind) -> SeriesGaps {
    let mut gaps = series_gaps(root, dem, kind);
    for law in &series.from_design {
        let mine = |g: &String| g.starts_with(&format!("{law} "));
        gaps.missing.retain(|g| !mine(g));
        gaps.not_simulated.retain(|g| !mine(g));
    }
    for (law, nodes) in &series.nodes {
        if nodes.iter().any(|g| g[0].d_mm() < 1.5) {
            let prefix = format!("{law} ");
            gaps.not_simulated = (gaps.not_simulated.iter())
                .filter_map(|g| match g.starts_with(&prefix) {
                    true => without_1mm(g),
                    false => Some(g.clone()),
                })
                .collect();
        }
    }
    gaps
}

/// A "not simulated" entry (`law name, name, ...`) without its 1 mm conditions (None:
/// nothing left).
fn without_1mm(entry: &str) -> Option<String> {
    let (law, names) = entry.split_once(' ')?;
    let left: Vec<&str> = names
        .split(", ")
        .filter(|n| !n.starts_with("d1_"))
        .collect();
    (!left.is_empty()).then(|| format!("{law} {}", left.join(", ")))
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
        .chain(std::iter::once(format!(
            "Nodes: {}; points are seed means, bars the seeds' range",
            series.sources.join("; ")
        )))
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

/// The README table: each law's nodes on the series with their seed means.
fn numbers(series: &Series) -> Table {
    let mut numbers = Table::new(&[
        "law",
        "d, mm",
        "balls",
        "ff",
        "seeds",
        "mean, MPa",
        "fast mean, MPa",
        "p99, MPa",
        "max, MPa",
    ]);
    for (law, nodes) in &series.nodes {
        for g in nodes {
            let r = g[0];
            let mean = |stat| {
                let v: Vec<f64> = g.iter().map(|r| stat_value(r, stat)).collect();
                stats::mean(&v)
            };
            let fast = mean("fast mean");
            numbers.rows.push(vec![
                law.clone(),
                style::fmt_num(r.d_mm()),
                r.balls().to_string(),
                format!("{:.3}", r.ff()),
                g.len().to_string(),
                style::fmt_num(mean("mean")),
                if fast.is_finite() {
                    style::fmt_num(fast)
                } else {
                    "n/a".into()
                },
                style::fmt_num(mean("p99")),
                style::fmt_num(mean("max")),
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
    ch.draw_series(c.bars.iter().map(|&(x, lo, mean, hi)| {
        ErrorBar::new_vertical(x, lo, mean, hi, col.stroke_width(2), 12)
    }))
    .plot()?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fixtures;

    fn texts(r: &Rendered) -> String {
        r.texts.join("\n")
    }

    /// The fixture cross (hertz ff series: 64, 125, 188, 250 balls of 5 mm) plus design
    /// runs of hertz at 5 mm: `counts` conditions, two seeds each (stress 3000 and 5000).
    fn tree(root: &Path, counts: &[usize]) {
        fixtures::dem_tree(root);
        for &n in counts {
            for (seed, stress) in [(1, 3000.0), (2, 5000.0)] {
                let rel = format!("data/dem/design/hertz/d5_n{n}_s{seed}");
                fixtures::condition_in(root, &rel, "hertz", 5.0, n, stress, seed);
            }
        }
    }

    #[test]
    fn the_design_replaces_the_cross_once_it_has_as_many_nodes() {
        let dir = tempfile::tempdir().unwrap();
        tree(dir.path(), &[64, 125, 188, 250]);
        let r = render_ff(&Ctx::new(dir.path()), &dir.path().join("ff.png")).unwrap();
        fixtures::assert_png_drawn(&r.file);
        let hertz: Vec<&Vec<String>> = r.numbers.rows.iter().filter(|r| r[0] == "hertz").collect();
        assert_eq!(hertz.len(), 4);
        // Seeds averaged: the fixture's mean stress is the one asked for.
        assert!(
            hertz.iter().all(|r| r[4] == "2" && r[5] == "4,000"),
            "{hertz:?}"
        );
        let t = texts(&r);
        assert!(
            t.contains("hertz: data/dem/design") && t.contains("linear: data/dem/paper-cross"),
            "{t}"
        );
        assert!(t.contains("data/dem/design/hertz/{d5_n64_s1"), "{t}");
    }

    #[test]
    fn a_design_with_fewer_nodes_leaves_the_cross() {
        let dir = tempfile::tempdir().unwrap();
        tree(dir.path(), &[125]);
        let r = render_ff(&Ctx::new(dir.path()), &dir.path().join("ff.png")).unwrap();
        let hertz: Vec<&Vec<String>> = r.numbers.rows.iter().filter(|r| r[0] == "hertz").collect();
        assert_eq!(hertz.len(), 4);
        assert!(hertz.iter().all(|r| r[4] == "1"), "{hertz:?}");
        assert!(texts(&r).contains("hertz: data/dem/paper-cross"));
    }

    #[test]
    fn the_1mm_node_comes_from_the_timed_sweep_and_leaves_the_gaps() {
        let dir = tempfile::tempdir().unwrap();
        tree(dir.path(), &[]);
        let ctx = Ctx::new(dir.path());
        let t = texts(&render_d(&ctx, &dir.path().join("d0.png")).unwrap());
        assert!(t.contains("not simulated: hertz d1_n15921"), "{t}");
        let rel = "data/dem/timed-sweep/hertz/d1_n15921";
        fixtures::condition_in(dir.path(), rel, "hertz", 1.0, 15921, 1000.0, 1);
        let r = render_d(&Ctx::new(dir.path()), &dir.path().join("d.png")).unwrap();
        assert_eq!(r.numbers.rows[0][..3], ["hertz", "1", "15921"]);
        let t = texts(&r);
        assert!(t.contains(&format!("hertz 1 mm: {rel} (one seed")), "{t}");
        let planned = t.lines().find(|l| l.starts_with("Planned")).unwrap();
        let want = "not simulated: linear d3_n590, d10_n16, d1_n15921";
        assert!(planned.ends_with(want), "{planned}");
    }

    #[test]
    fn a_not_simulated_entry_loses_only_its_1mm_names() {
        assert_eq!(without_1mm("hertz d1_n15921"), None);
        assert_eq!(
            without_1mm("linear d1_n15921, d2_n1990").as_deref(),
            Some("linear d2_n1990")
        );
    }
}
