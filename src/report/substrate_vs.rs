//! `substrate_vs_d.png` and `substrate_vs_ff.png`: how evenly and how fast the substrate
//! is hammered against ball diameter (ff ≈ 19 %, log d) and against filling fraction
//! (d = 5 mm): the uniformity CV of the impact density over the substrate map's bins and
//! over its rings, and the coverage time (`summary.json` `substrate`), seeds averaged.
//!
//! Runs per law: the decision design's (`data/dem/design/<law>`) where it has any with a
//! substrate block, else the reruns and the substrate-map run (one seed each).

use super::inputs::{self, Run, SeriesKind, DESIGN_CMD, DESIGN_DIR};
use super::style::{self, frame, legend_panel, Footer, Heading, HouseMesh, Mark};
use super::style::{Area, PlotResult};
use super::{Ctx, Rendered, Table};
use crate::process::stats::mean;
use crate::process::substrate::{CoverageTime, SubstrateSummary};
use anyhow::{bail, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

pub const FILE_D: &str = "substrate_vs_d.png";
pub const FILE_FF: &str = "substrate_vs_ff.png";
/// Where a law's runs come from when the design has none of it.
pub const FALLBACK_DIRS: [&str; 2] = [inputs::RERUN_DIR, inputs::SUBSTRATE_DIR];

pub fn render_d(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::D, out)
}

pub fn render_ff(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::Ff, out)
}

/// A seed mean with the range its bar spans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
}

impl Spread {
    /// Mean of `v`, bar from `lo` to `hi` (None when `v` is empty).
    fn of(v: &[f64], lo: f64, hi: f64) -> Option<Spread> {
        (!v.is_empty()).then(|| Spread {
            mean: mean(v),
            lo,
            hi,
        })
    }
    /// Mean of `v`, bar over its range.
    fn range(v: &[f64]) -> Option<Spread> {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Spread::of(v, lo, hi)
    }
    fn text(&self, digits: usize) -> String {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            self.mean, self.lo, self.hi
        )
    }
}

/// One condition of a series: its seeds' uniformity and coverage time.
#[derive(Clone, Debug)]
pub struct Node<'a> {
    pub law: String,
    pub runs: Vec<&'a Run>,
    /// Position along the series: d in mm, or ff in %.
    pub x: f64,
    pub cv: Spread,
    pub cv_rings: Option<Spread>,
    /// Seed mean of the coverage time (s); bar: the lowest 95 % lower bound to the highest
    /// upper bound of the seeds (window length and seed spread together). None when a
    /// seed's share is never covered.
    pub coverage: Option<Spread>,
}

/// The nodes of one series from `runs` (one law, each with a substrate block), grouped by
/// (d, balls), ordered along the series.
pub fn nodes<'a>(runs: &[&'a Run], kind: SeriesKind) -> Vec<Node<'a>> {
    let on = runs
        .iter()
        .copied()
        .filter(|r| kind.contains(r.d_mm(), r.ff()));
    let groups = inputs::group_by_condition(on);
    let mut out: Vec<Node> = groups.into_iter().filter_map(|g| node(g, kind)).collect();
    out.sort_by(|a, b| a.x.total_cmp(&b.x));
    out
}

/// A run's substrate map summary (None: the map could not be made).
fn sub(r: &Run) -> Option<&SubstrateSummary> {
    r.loaded.summary.substrate.as_ref().map(|s| &s.map)
}

fn node(runs: Vec<&Run>, kind: SeriesKind) -> Option<Node<'_>> {
    let cv: Vec<f64> = runs
        .iter()
        .filter_map(|r| sub(r).map(|s| s.uniformity_cv))
        .collect();
    let rings: Vec<f64> = runs
        .iter()
        .filter_map(|r| sub(r).map(|s| s.uniformity_cv_rings))
        .collect();
    let values: Vec<Option<f64>> = runs
        .iter()
        .map(|r| sub(r).and_then(|s| s.coverage_time_s.value))
        .collect();
    let coverage = if values.iter().all(Option::is_some) {
        let v: Vec<f64> = values.into_iter().flatten().collect();
        let bound = |f: fn(&CoverageTime) -> Option<f64>| {
            runs.iter()
                .map(|r| sub(r).and_then(|s| f(&s.coverage_time_s)))
                .collect::<Option<Vec<f64>>>()
        };
        match (bound(|b| b.lower), bound(|b| b.upper)) {
            (Some(lo), Some(hi)) => Spread::of(
                &v,
                lo.into_iter().fold(f64::INFINITY, f64::min),
                hi.into_iter().fold(f64::NEG_INFINITY, f64::max),
            ),
            _ => Spread::range(&v),
        }
    } else {
        None
    };
    let first = runs[0];
    Some(Node {
        law: first.law().to_string(),
        x: match kind {
            SeriesKind::D => first.d_mm(),
            SeriesKind::Ff => first.ff() * 100.0,
        },
        cv: Spread::range(&cv)?,
        cv_rings: (rings.len() == cv.len())
            .then(|| Spread::range(&rings))
            .flatten(),
        coverage,
        runs,
    })
}

/// The runs with a substrate block: the design's and the fallback folders'.
pub struct Sources {
    pub design: Vec<Run>,
    pub fallback: Vec<Run>,
}

impl Sources {
    pub fn load(root: &Path) -> Result<Sources> {
        let load = |rel: &str| -> Result<Vec<Run>> {
            let runs = inputs::load_runs_if_any(root, rel)?;
            Ok(runs
                .into_iter()
                .filter(|r| r.loaded.summary.substrate.is_some())
                .collect())
        };
        let mut fallback = vec![];
        for dir in FALLBACK_DIRS {
            fallback.extend(load(dir)?);
        }
        Ok(Sources {
            design: load(DESIGN_DIR)?,
            fallback,
        })
    }

    /// One law's nodes on a series, and where they came from: the design's when it has
    /// any there, else the fallback folders' (None: neither has any).
    pub fn series(&self, law: &str, kind: SeriesKind) -> Option<(&'static str, Vec<Node<'_>>)> {
        fn of<'a>(runs: &'a [Run], law: &str, kind: SeriesKind) -> Vec<Node<'a>> {
            let mine: Vec<&Run> = runs.iter().filter(|r| r.law() == law).collect();
            nodes(&mine, kind)
        }
        let design = of(&self.design, law, kind);
        if !design.is_empty() {
            return Some((DESIGN_DIR, design));
        }
        let rest = of(&self.fallback, law, kind);
        (!rest.is_empty()).then_some(("reruns and the substrate-map run", rest))
    }
}

/// One law's nodes on a series: (law, where its runs came from, nodes).
type LawNodes<'a> = (&'static str, &'static str, Vec<Node<'a>>);

/// One line of a panel: a statistic of one law, (x, spread) per node.
struct Curve {
    law: String,
    stat: &'static str,
    color: RGBColor,
    points: Vec<(f64, Spread)>,
}

fn curves(nodes: &[Node]) -> (Vec<Curve>, Vec<Curve>) {
    let law = nodes.first().map(|n| n.law.clone()).unwrap_or_default();
    let line = |stat, color, f: &dyn Fn(&Node) -> Option<Spread>| Curve {
        law: law.clone(),
        stat,
        color,
        points: nodes.iter().filter_map(|n| Some((n.x, f(n)?))).collect(),
    };
    (
        vec![
            line("CV over bins", style::color(0), &|n| Some(n.cv)),
            line("CV over rings", style::color(1), &|n| n.cv_rings),
        ],
        vec![line("coverage time", style::color(2), &|n| n.coverage)],
    )
}

fn draw(ctx: &Ctx, kind: SeriesKind, out: &Path) -> Result<Rendered> {
    let src = Sources::load(&ctx.root)?;
    let sets: Vec<LawNodes> = inputs::EXPECTED_LAWS
        .iter()
        .filter_map(|&law| src.series(law, kind).map(|(from, n)| (law, from, n)))
        .collect();
    if sets.is_empty() {
        bail!(
            "no DEM run with a substrate block on the {} under {DESIGN_DIR} or {}: run `{DESIGN_CMD}` (or `{}`)",
            series_words(kind),
            FALLBACK_DIRS.join(", "),
            inputs::SUBSTRATE_CMD
        );
    }
    let (mut cv_curves, mut cov_curves) = (vec![], vec![]);
    for (_, _, nodes) in &sets {
        let (a, b) = curves(nodes);
        cv_curves.extend(a);
        cov_curves.extend(b);
    }
    let footer = footer(&sets);
    let (title, subtitle, xd) = headings(kind, &sets);
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, style::SIZE, &heading, &footer)?;
    let (body, side) = fr.body.split_horizontally(fr.body.dim_in_pixel().0 - 330);
    let (left, right) = body.split_horizontally(body.dim_in_pixel().0 / 2);
    let xs: Vec<f64> = sets.iter().flat_map(|s| &s.2).map(|n| n.x).collect();
    let cv_yd = "coefficient of variation of the impact density";
    let cov_yd = "coverage time, s (log scale)";
    let mut legend = panel_x(&left, kind, &xs, &cv_curves, cv_yd, false)?;
    legend.extend(panel_x(&right, kind, &xs, &cov_curves, cov_yd, true)?);
    for t in [xd, cv_yd, cov_yd] {
        fr.note(t);
    }
    for l in legend_panel(&side, &legend, 40)?.0 {
        fr.note(l);
    }
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: match kind {
            SeriesKind::D => "Uniformity (CV of the impact density over the substrate map's bins and rings) and coverage time of the substrate against ball diameter at ff ≈ 19 %, seeds averaged, for each contact law.".into(),
            SeriesKind::Ff => "Uniformity (CV of the impact density over the substrate map's bins and rings) and coverage time of the substrate against filling fraction at d = 5 mm, seeds averaged, for each contact law.".into(),
        },
        texts,
        numbers: numbers(&sets),
        empty_panels: vec![],
    })
}

fn series_words(kind: SeriesKind) -> &'static str {
    match kind {
        SeriesKind::D => "d series (ff ≈ 19 %)",
        SeriesKind::Ff => "ff series (d = 5 mm)",
    }
}

/// Title, subtitle (with the coverage thresholds of the runs drawn) and x description.
fn headings(kind: SeriesKind, sets: &[LawNodes]) -> (String, String, &'static str) {
    let mut defs: Vec<String> = vec![];
    for n in sets.iter().flat_map(|s| &s.2) {
        for r in &n.runs {
            let c = sub(r).map(|s| &s.coverage_time_s);
            if let Some(c) = c {
                let d = format!(
                    "{} % of the reachable disc hit by k = {} impact{} of peak stress ≥ {} MPa",
                    style::fmt_num(c.area_share * 100.0),
                    c.k_impacts,
                    if c.k_impacts == 1 { "" } else { "s" },
                    style::fmt_num(c.stress_threshold_mpa)
                );
                if !defs.contains(&d) {
                    defs.push(d);
                }
            }
        }
    }
    let (what, xd) = match kind {
        SeriesKind::D => (
            "ball diameter (ff ≈ 19 %)",
            "ball diameter d, mm (log scale)",
        ),
        SeriesKind::Ff => (
            "filling fraction (d = 5 mm)",
            "filling fraction ff, % (bic convention, V_ref = 43.86 cm³)",
        ),
    };
    let title = format!("Substrate uniformity and coverage time vs {what}");
    let subtitle = format!(
        "Left: CV of the impact density over the substrate map's bins (rings × sectors) and over its rings alone (0 = even). Right: time until {} (Avrami model, summary.json substrate.coverage_time_s). Points: seed means; bars: the seeds' range (CV) and their lowest to highest 95 % window bound (coverage).",
        if defs.is_empty() { "the share is covered".to_string() } else { defs.join("; ") }
    );
    (title, subtitle, xd)
}

fn footer(sets: &[LawNodes]) -> Footer {
    let mut files = vec![];
    let mut areas: Vec<String> = vec![];
    let mut notes = vec![];
    for (law, source, nodes) in sets {
        for n in nodes {
            for r in &n.runs {
                files.push(r.summary_file());
                if !areas.iter().any(|a| a == r.area()) {
                    areas.push(r.area().to_string());
                }
            }
        }
        let never: Vec<String> = nodes
            .iter()
            .filter(|n| n.coverage.is_none())
            .map(|n| format!("{} (attainable {})", n.runs[0].label(), attainable(n)))
            .collect();
        notes.push(format!(
            "{law} ({}) from {source}{}",
            if *law == "hertz" { "solid" } else { "dashed" },
            if never.is_empty() {
                String::new()
            } else {
                format!("; share not reached, not drawn: {}", never.join(", "))
            }
        ));
    }
    let laws: Vec<&str> = sets.iter().map(|s| s.0).collect();
    let missing = inputs::EXPECTED_LAWS
        .iter()
        .filter(|l| !laws.contains(l))
        .map(|l| format!("{l} law: no run with a substrate block on this series (`{DESIGN_CMD}`)"))
        .collect();
    Footer {
        files,
        law: laws.join(", "),
        area: areas.join(", "),
        notes,
        missing,
    }
}

/// The lowest share of the disc a node's seeds can cover at all, in %.
fn attainable(n: &Node) -> String {
    let share = n
        .runs
        .iter()
        .filter_map(|r| Some(sub(r)?.coverage_time_s.attainable_share))
        .fold(f64::INFINITY, f64::min);
    if share.is_finite() {
        format!("{:.1} %", share * 100.0)
    } else {
        "n/a".into()
    }
}

fn numbers(sets: &[LawNodes]) -> Table {
    let mut t = Table::new(&[
        "law",
        "d, mm",
        "balls",
        "ff",
        "seeds",
        "uniformity_cv [range]",
        "uniformity_cv_rings [range]",
        "coverage_time_s [95 % bounds]",
    ]);
    for n in sets.iter().flat_map(|s| &s.2) {
        let r = n.runs[0];
        t.rows.push(vec![
            n.law.clone(),
            style::fmt_num(r.d_mm()),
            r.balls().to_string(),
            format!("{:.3}", r.ff()),
            n.runs.len().to_string(),
            n.cv.text(3),
            n.cv_rings.map_or("n/a".into(), |s| s.text(3)),
            n.coverage.map_or_else(
                || format!("not reached (attainable {})", attainable(n)),
                |s| s.text(1),
            ),
        ]);
    }
    t
}

/// One panel along the series' x axis (log d or linear ff); `log_y` for the coverage time.
fn panel_x(
    area: &Area,
    kind: SeriesKind,
    xs: &[f64],
    curves: &[Curve],
    yd: &str,
    log_y: bool,
) -> Result<Vec<(Mark, String)>> {
    let (x0, x1) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let xd = match kind {
        SeriesKind::D => "ball diameter d, mm (log scale)",
        SeriesKind::Ff => "filling fraction ff, %",
    };
    match kind {
        SeriesKind::D => {
            let (a, b) = (x0 / 1.12, x1 * 1.12);
            let spec = (a..b).log_scale().with_key_points(style::log_ticks_d(a, b));
            panel_y(area, spec, xd, yd, curves, log_y)
        }
        SeriesKind::Ff => {
            let pad = (x1 - x0).max(1.0) * 0.06;
            panel_y(area, (x0 - pad)..(x1 + pad), xd, yd, curves, log_y)
        }
    }
}

fn panel_y<X>(
    area: &Area,
    x_spec: X,
    xd: &str,
    yd: &str,
    curves: &[Curve],
    log_y: bool,
) -> Result<Vec<(Mark, String)>>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let ys = curves
        .iter()
        .flat_map(|c| c.points.iter())
        .flat_map(|(_, s)| [s.lo, s.hi]);
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if log_y {
        let (a, b) = if y0.is_finite() {
            (y0 / 1.6, y1 * 1.6)
        } else {
            (1.0, 10.0)
        };
        let spec = (a..b).log_scale().with_key_points(style::log_ticks_d(a, b));
        plot(area, x_spec, spec, xd, yd, curves, &|v| {
            style::fmt_log_tick(*v)
        })
    } else {
        let top = if y1.is_finite() { y1 * 1.15 } else { 1.0 };
        plot(area, x_spec, 0.0..top, xd, yd, curves, &|v| {
            format!("{v:.2}")
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn plot<X, Y>(
    area: &Area,
    x_spec: X,
    y_spec: Y,
    xd: &str,
    yd: &str,
    curves: &[Curve],
    y_fmt: &dyn Fn(&f64) -> String,
) -> Result<Vec<(Mark, String)>>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut ch = ChartBuilder::on(area)
        .margin(20)
        .margin_right(30)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(x_spec, y_spec)
        .plot()?;
    ch.configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(y_fmt)
        .house()
        .draw()
        .plot()?;
    let mut legend = vec![];
    for c in curves {
        let solid = c.law == "hertz";
        let pts: Vec<(f64, f64)> = c.points.iter().map(|(x, s)| (*x, s.mean)).collect();
        if solid {
            ch.draw_series(LineSeries::new(
                pts.iter().copied(),
                c.color.stroke_width(2),
            ))
            .plot()?;
            ch.draw_series(pts.iter().map(|&p| Circle::new(p, 6, c.color.filled())))
                .plot()?;
        } else {
            ch.draw_series(DashedLineSeries::new(
                pts.iter().copied(),
                10,
                6,
                c.color.stroke_width(2),
            ))
            .plot()?;
            ch.draw_series(
                pts.iter()
                    .map(|&p| TriangleMarker::new(p, 7, c.color.filled())),
            )
            .plot()?;
        }
        let bars = c.points.iter().filter(|(_, s)| s.hi > s.lo);
        ch.draw_series(bars.map(|&(x, s)| {
            ErrorBar::new_vertical(x, s.lo, s.mean, s.hi, c.color.stroke_width(2), 12)
        }))
        .plot()?;
        legend.push((
            Mark::Line {
                color: c.color,
                dashed: !solid,
                marker: if solid { 1 } else { 2 },
            },
            format!("{} law, {}", c.law, c.stat),
        ));
    }
    Ok(legend)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fixtures;

    /// A run at `rel` with a substrate block of the given uniformity and coverage time
    /// (value, lower, upper; value None: the share is not reached).
    fn run(root: &Path, rel: &str, law: &str, d: f64, n: usize, cv: f64, cov: [Option<f64>; 3]) {
        fixtures::condition_in(root, rel, law, d, n, 3000.0, 1);
        let p = root.join(rel).join("summary.json");
        let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        let mut sub = crate::process::summary_schema::fixture::substrate();
        (sub.map.uniformity_cv, sub.map.uniformity_cv_rings) = (cv, cv / 2.0);
        let c = &mut sub.map.coverage_time_s;
        (c.value, c.lower, c.upper) = (cov[0], cov[1], cov[2]);
        (c.k_impacts, c.stress_threshold_mpa, c.area_share) = (1, 1000.0, 0.95);
        c.attainable_share = if cov[0].is_some() { 1.0 } else { 0.925 };
        v["substrate"] = serde_json::to_value(sub).unwrap();
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    }

    /// Hertz: two seeds of 3 mm and one of 5 mm on the d series in the design, one 5 mm
    /// node on the ff series only in the fallback; linear only in the fallback, one
    /// node that never covers the share.
    fn tree(root: &Path) {
        let some = |v, lo, hi| [Some(v), Some(lo), Some(hi)];
        let design = "data/dem/design/hertz";
        run(
            root,
            &format!("{design}/d3_n590_s1"),
            "hertz",
            3.0,
            590,
            0.3,
            some(10.0, 8.0, 12.0),
        );
        run(
            root,
            &format!("{design}/d3_n590_s2"),
            "hertz",
            3.0,
            590,
            0.5,
            some(14.0, 11.0, 18.0),
        );
        run(
            root,
            &format!("{design}/d5_n125_s1"),
            "hertz",
            5.0,
            125,
            0.6,
            some(20.0, 15.0, 30.0),
        );
        run(
            root,
            "data/dem/reruns/hertz/d5_n64",
            "hertz",
            5.0,
            64,
            0.9,
            some(40.0, 30.0, 60.0),
        );
        run(
            root,
            "data/dem/reruns/hertz/d7_n46",
            "hertz",
            7.0,
            46,
            0.9,
            some(40.0, 30.0, 60.0),
        );
        run(
            root,
            "data/dem/reruns/linear/d5_n125",
            "linear",
            5.0,
            125,
            0.7,
            [None, Some(9.0), None],
        );
        run(
            root,
            "data/dem/reruns/linear/d5_n64",
            "linear",
            5.0,
            64,
            0.8,
            some(5.0, 4.0, 7.0),
        );
    }

    #[test]
    fn seeds_average_and_bars_span_the_seeds_bounds() {
        let dir = tempfile::tempdir().unwrap();
        tree(dir.path());
        let src = Sources::load(dir.path()).unwrap();
        let (from, n) = src.series("hertz", SeriesKind::D).unwrap();
        assert_eq!(from, DESIGN_DIR, "the design wins where it has the law");
        assert_eq!(n.iter().map(|n| n.x).collect::<Vec<_>>(), [3.0, 5.0]);
        assert_eq!(n[0].runs.len(), 2);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        let (cv, rings, cov) = (n[0].cv, n[0].cv_rings.unwrap(), n[0].coverage.unwrap());
        assert!(
            close(cv.mean, 0.4) && close(cv.lo, 0.3) && close(cv.hi, 0.5),
            "{cv:?}"
        );
        assert!(close(rings.mean, 0.2) && close(rings.lo, 0.15), "{rings:?}");
        assert!(
            close(cov.mean, 12.0) && close(cov.lo, 8.0) && close(cov.hi, 18.0),
            "{cov:?}"
        );
    }

    #[test]
    fn a_law_or_series_without_design_runs_falls_back() {
        let dir = tempfile::tempdir().unwrap();
        tree(dir.path());
        let src = Sources::load(dir.path()).unwrap();
        // The design has no hertz run on the ff series besides 5 mm / 125 balls, which
        // is on it: the design is used.
        let (from, n) = src.series("hertz", SeriesKind::Ff).unwrap();
        assert_eq!((from, n.len()), (DESIGN_DIR, 1));
        let (from, n) = src.series("linear", SeriesKind::Ff).unwrap();
        assert_eq!(from, "reruns and the substrate-map run");
        assert_eq!(n.len(), 2);
        assert!(
            n[1].coverage.is_none(),
            "a seed that never covers: no coverage point"
        );
        std::fs::remove_dir_all(dir.path().join("data/dem/design/hertz/d5_n125_s1")).unwrap();
        let src = Sources::load(dir.path()).unwrap();
        let (from, n) = src.series("hertz", SeriesKind::Ff).unwrap();
        assert_eq!(from, "reruns and the substrate-map run");
        assert_eq!(
            n.iter().map(|n| n.runs[0].balls()).collect::<Vec<_>>(),
            [64]
        );
    }

    #[test]
    fn draws_both_series_with_numbers_and_the_unreached_share_named() {
        let dir = tempfile::tempdir().unwrap();
        tree(dir.path());
        let ctx = Ctx::new(dir.path());
        let r = render_ff(&ctx, &dir.path().join("ff.png")).unwrap();
        fixtures::assert_png_drawn(&r.file);
        let rows: Vec<String> = r.numbers.rows.iter().map(|r| r.join(" | ")).collect();
        assert!(
            rows.iter().any(|r| r.starts_with("hertz | 5 | 125 | ")),
            "{rows:?}"
        );
        assert!(
            rows.iter().any(|r| r.starts_with("linear | 5 | 125 |")
                && r.ends_with("not reached (attainable 92.5 %)")),
            "{rows:?}"
        );
        let notes = r.texts.join("\n");
        assert!(notes.contains("share not reached, not drawn"), "{notes}");
        assert!(
            notes.contains("hertz (solid) from data/dem/design"),
            "{notes}"
        );
        assert!(!notes.contains("Missing:"), "{notes}");
        let r = render_d(&ctx, &dir.path().join("d.png")).unwrap();
        fixtures::assert_png_drawn(&r.file);
        assert_eq!(r.numbers.rows.len(), 2 + 1, "hertz 3 and 5 mm, linear 5 mm");
    }

    #[test]
    fn no_substrate_block_anywhere_names_the_design_command() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::condition_in(
            dir.path(),
            "data/dem/design/hertz/d5_n125_s1",
            "hertz",
            5.0,
            125,
            3000.0,
            1,
        );
        let e = format!(
            "{:#}",
            render_d(&Ctx::new(dir.path()), &dir.path().join("d.png")).unwrap_err()
        );
        assert!(e.contains(DESIGN_CMD) && e.contains("d series"), "{e}");
    }
}
