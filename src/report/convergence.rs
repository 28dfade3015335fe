//! `convergence.png`: process statistics against the step size (steps per contact), each
//! relative to the finest setting of its law and condition, from the convergence study
//! (`bench/convergence/run.sh`, docs/accuracy.md). Whiskers and the ±1 % band are the
//! agreement test of `bench/convergence/table.py`, so the chart shows why the default
//! step size was chosen.

use super::inputs::{self, rel_path};
use super::style::{self, font, frame, Footer, Frame, Heading, HouseMesh, LogXChart, PlotResult};
use super::{Ctx, Rendered};
use crate::dem::law::LawKind;
use crate::process::stats::{mean, sample_sd};
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub const FILE: &str = "convergence.png";
const SIZE: (u32, u32) = (1600, 1150);
/// Whisker half-width in standard errors of the difference: the two-sided 5 % normal
/// quantile Bonferroni-corrected for table.py's 8 statistics.
pub const Z: f64 = 2.74;
/// Tolerance granted to every setting whatever the seed spread, % of the finest mean.
pub const BAND_PCT: f64 = 1.0;
/// Height of a panel's caption (two lines), pixels.
const CAPTION_H: u32 = 50;
/// Height of one row of the legend strip, pixels.
const LEGEND_ROW: i32 = 28;
/// Spread of one setting's five points along x, decades per statistic (legibility).
const DODGE_DEC: f64 = 0.014;

/// The statistics drawn: legend label and JSON pointer into `summary.json`.
pub const STATS: [(&str, &str); 5] = [
    ("peak stress, mean", "/top/stress_peak_mpa/mean"),
    ("peak stress, p99", "/top/stress_peak_mpa/p99"),
    (
        "peak stress of fast impacts, mean",
        "/top/fast_impacts/stress_peak_mpa/mean",
    ),
    ("top impacts per s", "/top/top_impacts_per_s"),
    (
        "KE at collision per s, chamber frame (rel)",
        "/top/ke_at_collision_rel_j_per_s",
    ),
];
const NS: usize = STATS.len();
type Values = [f64; NS];

/// One run of the study: `<law>/<cond>_spc<N>_seed<S>/summary.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub law: String,
    pub cond: String,
    pub spc: u32,
    pub seed: u32,
    pub d_mm: Option<f64>,
    pub balls: Option<u64>,
    pub area: Option<String>,
    pub version: Option<String>,
    pub values: Values,
}

/// `<cond>_spc<N>_seed<S>` as (cond, N, S).
fn parse_name(name: &str) -> Option<(String, u32, u32)> {
    let (rest, seed) = name.rsplit_once("_seed")?;
    let (cond, spc) = rest.rsplit_once("_spc")?;
    Some((cond.to_string(), spc.parse().ok()?, seed.parse().ok()?))
}

/// Sub-directories of `p`, sorted.
fn sorted_dirs(p: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(p).with_context(|| format!("cannot list {}", p.display()))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    Ok(v)
}

/// The run in `dir`; None when its name is not a study run or it has no summary yet.
fn read_sample(root: &Path, law: &str, dir: &Path) -> Result<Option<Sample>> {
    let name = dir.file_name().unwrap_or_default().to_string_lossy();
    let p = dir.join("summary.json");
    let Some((cond, spc, seed)) = parse_name(&name) else {
        return Ok(None);
    };
    if !p.is_file() {
        return Ok(None);
    }
    let shown = rel_path(root, &p);
    let bytes = std::fs::read(&p).with_context(|| format!("cannot read {shown}"))?;
    let v: serde_json::Value =
        serde_json::from_slice(&bytes).with_context(|| format!("{shown} is not JSON"))?;
    let mut values = [0.0; NS];
    for (k, (_, ptr)) in STATS.iter().enumerate() {
        values[k] = v.pointer(ptr).and_then(|x| x.as_f64()).with_context(|| {
            format!(
                "{shown}: no number at {ptr}; rerun `{}` with this bic",
                inputs::CONVERGENCE_CMD
            )
        })?;
    }
    let text = |ptr: &str| v.pointer(ptr).and_then(|x| x.as_str()).map(String::from);
    Ok(Some(Sample {
        law: law.to_string(),
        cond,
        spc,
        seed,
        d_mm: v.pointer("/condition/d_mm").and_then(|x| x.as_f64()),
        balls: v.pointer("/condition/balls").and_then(|x| x.as_u64()),
        area: text("/condition/area_definition"),
        version: text("/run/version"),
        values,
    }))
}

/// Every finished run under `root/data/dem/convergence`, sorted by law, condition, step
/// size and seed.
pub fn load(root: &Path) -> Result<Vec<Sample>> {
    let top = root.join(inputs::CONVERGENCE_DIR);
    if !top.is_dir() {
        bail!(
            "{} not found (convergence study: {}/<law>/<condition>_spc<N>_seed<S>/summary.json): run `{}` to produce it",
            inputs::CONVERGENCE_DIR,
            inputs::CONVERGENCE_DIR,
            inputs::CONVERGENCE_CMD
        );
    }
    let mut out = vec![];
    for law_dir in sorted_dirs(&top)? {
        let law = law_dir.file_name().unwrap_or_default().to_string_lossy();
        for run_dir in sorted_dirs(&law_dir)? {
            out.extend(read_sample(root, &law, &run_dir)?);
        }
    }
    out.sort_by(|a, b| (&a.law, &a.cond, a.spc, a.seed).cmp(&(&b.law, &b.cond, b.spc, b.seed)));
    Ok(out)
}

/// One step size of a panel: the statistics of each seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    pub spc: u32,
    pub seeds: Vec<Values>,
}

/// One law and condition of the study, its settings coarsest first.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    pub law: String,
    pub cond: String,
    pub d_mm: Option<f64>,
    pub balls: Option<u64>,
    pub settings: Vec<Setting>,
}

impl Panel {
    /// The finest step size (the reference).
    pub fn finest(&self) -> u32 {
        self.settings.last().map_or(0, |s| s.spc)
    }
    /// "hertz, 5 mm / 125 balls (3 seeds)".
    pub fn caption(&self) -> String {
        let what = match (self.d_mm, self.balls) {
            (Some(d), Some(n)) => format!("{} mm / {n} balls", style::fmt_num(d)),
            _ => self.cond.clone(),
        };
        let n: Vec<usize> = self.settings.iter().map(|s| s.seeds.len()).collect();
        let (lo, hi) = (n.iter().min().unwrap_or(&0), n.iter().max().unwrap_or(&0));
        let seeds = match (lo, hi) {
            (1, 1) => "1 seed".to_string(),
            (a, b) if a == b => format!("{a} seeds"),
            (a, b) => format!("{a}–{b} seeds per setting"),
        };
        format!("{}, {what} ({seeds})", self.law)
    }
}

/// Group the runs by law and condition (law, then d descending, then balls).
pub fn panels(samples: &[Sample]) -> Vec<Panel> {
    let mut by: BTreeMap<(String, String), BTreeMap<u32, Vec<Values>>> = BTreeMap::new();
    for s in samples {
        by.entry((s.law.clone(), s.cond.clone()))
            .or_default()
            .entry(s.spc)
            .or_default()
            .push(s.values);
    }
    let mut out: Vec<Panel> = by
        .into_iter()
        .map(|((law, cond), settings)| {
            let first = samples.iter().find(|s| s.law == law && s.cond == cond);
            Panel {
                d_mm: first.and_then(|s| s.d_mm),
                balls: first.and_then(|s| s.balls),
                law,
                cond,
                settings: settings
                    .into_iter()
                    .map(|(spc, seeds)| Setting { spc, seeds })
                    .collect(),
            }
        })
        .collect();
    out.sort_by(|a, b| {
        a.law
            .cmp(&b.law)
            .then(b.d_mm.unwrap_or(0.0).total_cmp(&a.d_mm.unwrap_or(0.0)))
            .then(a.balls.cmp(&b.balls))
            .then(a.cond.cmp(&b.cond))
    });
    out
}

/// Mean and sample standard deviation (None for a single value).
pub fn mean_sd(v: &[f64]) -> (f64, Option<f64>) {
    (mean(v), (v.len() > 1).then(|| sample_sd(v)))
}

/// One setting against the finest of its panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub spc: u32,
    pub seeds: usize,
    /// Seed mean / finest seed mean − 1, %.
    pub pct: Values,
    /// Z × standard error of the difference, % of the finest mean, with the pooled seed sd
    /// (so also for a setting or a finest run with one seed); None for the finest itself
    /// and where no setting has two seeds (as table.py).
    pub err: [Option<f64>; NS],
}

impl Point {
    /// Every statistic within max(1 %, its whisker) of the finest (table.py's test).
    pub fn agrees(&self) -> bool {
        (0..NS).all(|k| self.err[k].is_some_and(|e| self.pct[k].abs() <= e.max(BAND_PCT)))
    }
}

/// The panel's points, coarsest first; the seed sd of each statistic is pooled over all
/// settings with more than one seed (root mean square, as table.py).
pub fn points(p: &Panel) -> Vec<Point> {
    let Some(fine) = p.settings.last() else {
        return vec![];
    };
    let stat = |s: &Setting, k: usize| mean_sd(&s.seeds.iter().map(|v| v[k]).collect::<Vec<_>>());
    let pooled: Vec<Option<f64>> = (0..NS)
        .map(|k| {
            let sds: Vec<f64> = p.settings.iter().filter_map(|s| stat(s, k).1).collect();
            (!sds.is_empty())
                .then(|| (sds.iter().map(|x| x * x).sum::<f64>() / sds.len() as f64).sqrt())
        })
        .collect();
    let nf = fine.seeds.len();
    p.settings
        .iter()
        .map(|s| {
            let n = s.seeds.len();
            let (mut pct, mut err) = ([0.0; NS], [None; NS]);
            for k in 0..NS {
                let mf = stat(fine, k).0;
                pct[k] = 100.0 * (stat(s, k).0 / mf - 1.0);
                if s.spc != fine.spc {
                    let se = |sd: f64| sd * (1.0 / n as f64 + 1.0 / nf as f64).sqrt();
                    err[k] = pooled[k].map(|sd| 100.0 * Z * se(sd) / mf.abs());
                }
            }
            Point {
                spc: s.spc,
                seeds: n,
                pct,
                err,
            }
        })
        .collect()
}

/// The default steps per contact of a process run with this law (None for an unknown law).
pub fn default_spc(law: &str) -> Option<f64> {
    let kind: LawKind = law.parse().ok()?;
    Some(crate::dem::timestep::default_steps_per_contact(kind))
}

/// Which settings agree with the finest, in words.
fn verdict(p: &Panel, pts: &[Point]) -> String {
    if pts.iter().all(|q| q.seeds < 2) {
        return "one seed per setting: no seed spread, no whiskers, no verdict yet".into();
    }
    let ok: Vec<String> = pts
        .iter()
        .filter(|q| q.spc != p.finest() && q.agrees())
        .map(|q| q.spc.to_string())
        .collect();
    format!(
        "within tolerance of {} in all five: {}",
        p.finest(),
        if ok.is_empty() {
            "none".into()
        } else {
            ok.join(", ")
        }
    )
}

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(&load(&ctx.root)?, out)
}

fn footer(samples: &[Sample], lonely: &[&Panel]) -> Footer {
    let uniq = |f: &dyn Fn(&Sample) -> Option<String>| {
        let mut v: Vec<String> = samples.iter().filter_map(f).collect();
        v.sort();
        v.dedup();
        v.join(", ")
    };
    let laws = uniq(&|s| Some(s.law.clone()));
    Footer {
        files: vec![format!(
            "{}/{{{laws}}}/<condition>_spc<N>_seed<S>/summary.json ({} runs)",
            inputs::CONVERGENCE_DIR,
            samples.len()
        )],
        law: laws,
        area: uniq(&|s| s.area.clone()),
        notes: vec![format!(
            "Simulated by `{}` (bic simulate, one run per law, condition, steps per contact and seed; DEM bic {}); statistics from summary.json top: {}",
            inputs::CONVERGENCE_CMD,
            uniq(&|s| s.version.clone()),
            STATS.map(|s| &s.1[5..]).join(", ")
        )],
        missing: lonely
            .iter()
            .map(|p| {
                format!(
                    "{} {}: only {} steps per contact so far (not drawn)",
                    p.law,
                    p.cond,
                    p.finest()
                )
            })
            .collect(),
    }
}

fn draw(samples: &[Sample], out: &Path) -> Result<Rendered> {
    let all = panels(samples);
    let (shown, lonely): (Vec<&Panel>, Vec<&Panel>) =
        all.iter().partition(|p| p.settings.len() >= 2);
    if shown.is_empty() {
        bail!(
            "{}: no law and condition has finished runs at two step sizes yet: run `{}`",
            inputs::CONVERGENCE_DIR,
            inputs::CONVERGENCE_CMD
        );
    }
    let title = "Process statistics against the step size";
    let subtitle = format!(
        "Seed mean of each statistic relative to the finest step size of its panel. Whiskers: ±\u{a0}{Z}\u{a0}× standard error of the difference (seed sd pooled over the panel's settings, per statistic); grey band: ±\u{a0}{BAND_PCT}\u{a0}%. A setting agrees with the finest when every statistic lies in the band or its whisker reaches 0. One setting's points are spread slightly along x."
    );
    let heading = Heading {
        title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, SIZE, &heading, &footer(samples, &lonely))?;
    let entries = legend_entries();
    let (bw, bh) = fr.body.dim_in_pixel();
    let rows = legend_layout(&fr.body, &entries, bw)?.1;
    let (grid, strip) = fr
        .body
        .split_vertically(bh.saturating_sub((rows * LEGEND_ROW + 12) as u32));
    let cols = if shown.len() > 1 { 2 } else { 1 };
    let cells = grid.split_evenly((shown.len().div_ceil(cols), cols));
    let mut verdicts = vec![];
    let mut header = vec!["law", "condition", "steps per contact", "seeds"];
    header.extend(STATS.iter().map(|s| s.0));
    header.push("agrees");
    let mut numbers = super::Table::new(&header);
    for (cell, p) in cells.iter().zip(&shown) {
        let pts = points(p);
        verdicts.push(format!("{} {}: {}", p.law, p.cond, verdict(p, &pts)));
        for q in &pts {
            let mut row = vec![
                p.law.clone(),
                p.cond.clone(),
                q.spc.to_string(),
                q.seeds.to_string(),
            ];
            row.extend((0..NS).map(|k| match q.err[k] {
                Some(e) => format!("{:+.1} % ± {:.1}", q.pct[k], e),
                None => format!("{:+.1} %", q.pct[k]),
            }));
            row.push(if q.agrees() {
                "yes".into()
            } else {
                "no".into()
            });
            numbers.rows.push(row);
        }
        draw_panel(&mut fr, cell, p, &pts)?;
    }
    draw_legend(&mut fr, &strip, &entries)?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title: title.into(),
        explanation: format!(
            "Convergence of five process statistics (peak stress mean and p99, fast-impact mean, top impacts per s, KE at collision, chamber frame) in the step size, relative to the finest setting, with ± {Z} SE whiskers, the ± {BAND_PCT} % band and the default step size marked; {}.",
            verdicts.join("; ")
        ),
        texts,
        numbers,
        empty_panels: vec![],
    })
}

/// x range (log) covering the settings and the default, and the tick values.
fn x_axis(pts: &[Point], default: Option<f64>) -> (f64, f64, Vec<f64>) {
    let mut ticks: Vec<f64> = pts.iter().map(|q| q.spc as f64).chain(default).collect();
    ticks.sort_by(f64::total_cmp);
    ticks.dedup();
    let (lo, hi) = (ticks[0], ticks[ticks.len() - 1]);
    let pad = 10f64.powf(0.09 * (hi / lo).log10().max(0.5));
    (lo / pad, hi * pad, ticks)
}

/// y range covering the points, their whiskers and the band.
fn y_axis(pts: &[Point]) -> (f64, f64) {
    let (mut lo, mut hi) = (-2.0 * BAND_PCT, 2.0 * BAND_PCT);
    for q in pts {
        for k in 0..NS {
            let e = q.err[k].unwrap_or(0.0);
            lo = lo.min(q.pct[k] - e);
            hi = hi.max(q.pct[k] + e);
        }
    }
    let pad = 0.08 * (hi - lo);
    (lo - pad, hi + pad)
}

fn draw_panel(fr: &mut Frame, cell: &style::Area, p: &Panel, pts: &[Point]) -> Result<()> {
    let (cap, plot) = cell.split_vertically(CAPTION_H);
    let cx = cap.dim_in_pixel().0 as i32 / 2;
    let (caption, verdict) = (p.caption(), verdict(p, pts));
    let top = |s: TextStyle<'static>| s.pos(Pos::new(HPos::Center, VPos::Top));
    cap.draw_text(&caption, &top(font(19.0)), (cx, 4)).plot()?;
    cap.draw_text(&verdict, &top(font(15.0).color(&style::GREY)), (cx, 28))
        .plot()?;
    fr.note(caption);
    fr.note(verdict);
    let default = default_spc(&p.law);
    let (x0, x1, ticks) = x_axis(pts, default);
    let (y0, y1) = y_axis(pts);
    let mut ch = ChartBuilder::on(&plot)
        .margin(8)
        .margin_right(24)
        .x_label_area_size(52)
        .y_label_area_size(84)
        .build_cartesian_2d((x0..x1).log_scale().with_key_points(ticks), y0..y1)
        .plot()?;
    let xd = "steps per contact (log scale)";
    let yd = format!("difference from {} steps per contact, %", p.finest());
    ch.configure_mesh()
        .x_desc(xd)
        .y_desc(&yd)
        .y_labels(8)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(&|v| match style::fmt_num(*v) {
            s if *v > 0.0 => format!("+{s}"),
            s => s.replace('-', "−"),
        })
        .house()
        .draw()
        .plot()?;
    fr.note(xd);
    fr.note(yd);
    draw_guides(fr, &mut ch, (x0, x1), (y0, y1), default, pts)?;
    draw_stats(&mut ch, pts)
}

/// The ±1 % band, the zero line and the default step size.
fn draw_guides(
    fr: &mut Frame,
    ch: &mut LogXChart,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    default: Option<f64>,
    pts: &[Point],
) -> Result<()> {
    ch.draw_series(std::iter::once(Rectangle::new(
        [(x0, -BAND_PCT), (x1, BAND_PCT)],
        style::LIGHT.mix(0.55).filled(),
    )))
    .plot()?;
    ch.draw_series(std::iter::once(PathElement::new(
        vec![(x0, 0.0), (x1, 0.0)],
        style::GREY.stroke_width(1),
    )))
    .plot()?;
    let Some(d) = default else {
        return Ok(());
    };
    ch.draw_series(DashedLineSeries::new(
        vec![(d, y0), (d, y1)],
        9,
        6,
        BLACK.stroke_width(2),
    ))
    .plot()?;
    let run = pts.iter().any(|q| q.spc as f64 == d);
    let label = if run { "default" } else { "default (not run)" };
    let st = font(15.0).pos(Pos::new(HPos::Right, VPos::Top));
    ch.draw_series(std::iter::once(
        EmptyElement::at((d, y1)) + Text::new(label, (-6, 6), st),
    ))
    .plot()?;
    fr.note(label);
    Ok(())
}

/// Marker of statistic `k` centred on pixel `(x, y)` of `area`.
fn marker(area: &style::Area, k: usize, (x, y): (i32, i32)) -> Result<()> {
    let c = style::color(k);
    match k % 5 {
        0 => area.draw(&Circle::new((x, y), 6, c.filled())),
        1 => area.draw(&TriangleMarker::new((x, y), 7, c.filled())),
        2 => area.draw(&Rectangle::new(
            [(x - 5, y - 5), (x + 5, y + 5)],
            c.filled(),
        )),
        3 => area.draw(&Polygon::new(
            vec![(x, y - 7), (x + 7, y), (x, y + 7), (x - 7, y)],
            c.filled(),
        )),
        _ => area.draw(&Cross::new((x, y), 6, c.stroke_width(3))),
    }
    .plot()
}

/// One line with markers and whiskers per statistic.
fn draw_stats(ch: &mut LogXChart, pts: &[Point]) -> Result<()> {
    for k in 0..NS {
        let c = style::color(k);
        let x = |q: &Point| q.spc as f64 * 10f64.powf(DODGE_DEC * (k as f64 - 2.0));
        let line: Vec<(f64, f64)> = pts.iter().map(|q| (x(q), q.pct[k])).collect();
        ch.draw_series(LineSeries::new(line.iter().copied(), c.stroke_width(2)))
            .plot()?;
        for q in pts {
            let Some(e) = q.err[k] else { continue };
            let (xq, y) = (x(q), q.pct[k]);
            ch.draw_series(std::iter::once(PathElement::new(
                vec![(xq, y - e), (xq, y + e)],
                c.stroke_width(2),
            )))
            .plot()?;
            ch.draw_series([y - e, y + e].map(|yc| {
                EmptyElement::at((xq, yc))
                    + PathElement::new(vec![(-4, 0), (4, 0)], c.stroke_width(2))
            }))
            .plot()?;
        }
        let px = ch.plotting_area().strip_coord_spec();
        let (bx, by) = px.get_base_pixel();
        for p in &line {
            let (ax, ay) = ch.backend_coord(p);
            marker(&px, k, (ax - bx, ay - by))?;
        }
    }
    Ok(())
}

/// An entry of the legend strip.
enum Key {
    Stat(usize),
    Band,
    Default,
    Whisker,
}

fn legend_entries() -> Vec<(Key, String)> {
    let mut v: Vec<(Key, String)> = STATS
        .iter()
        .enumerate()
        .map(|(k, s)| (Key::Stat(k), s.0.to_string()))
        .collect();
    v.push((Key::Band, format!("± {BAND_PCT} % of the finest")));
    v.push((
        Key::Whisker,
        format!("± {Z} × standard error of the difference"),
    ));
    v.push((Key::Default, "default steps per contact of the law".into()));
    v
}

const KEY_W: i32 = 40;
const KEY_GAP: i32 = 34;

/// Top-left pixel of each entry, flowed into rows of width `w`, and the number of rows.
fn legend_layout(
    area: &style::Area,
    entries: &[(Key, String)],
    w: u32,
) -> Result<(Vec<(i32, i32)>, i32)> {
    let st = font(15.0);
    let (mut x, mut row, mut out) = (20, 0, vec![]);
    for (_, t) in entries {
        let tw = area.estimate_text_size(t, &st).plot()?.0 as i32 + KEY_W + 8;
        if x > 20 && x + tw > w as i32 - 20 {
            (x, row) = (20, row + 1);
        }
        out.push((x, 6 + row * LEGEND_ROW));
        x += tw + KEY_GAP;
    }
    Ok((out, row + 1))
}

fn draw_legend(fr: &mut Frame, strip: &style::Area, entries: &[(Key, String)]) -> Result<()> {
    let (w, _) = strip.dim_in_pixel();
    let (pos, _) = legend_layout(strip, entries, w)?;
    let st = font(15.0).pos(Pos::new(HPos::Left, VPos::Center));
    for ((key, t), (x, y)) in entries.iter().zip(pos) {
        let cy = y + LEGEND_ROW / 2 - 2;
        let seg =
            |c: RGBColor| PathElement::new(vec![(x, cy), (x + KEY_W - 4, cy)], c.stroke_width(2));
        match *key {
            Key::Stat(k) => {
                strip.draw(&seg(style::color(k))).plot()?;
                marker(strip, k, (x + KEY_W / 2 - 2, cy))?;
            }
            Key::Band => {
                let r = [(x, cy - 8), (x + KEY_W - 4, cy + 8)];
                strip
                    .draw(&Rectangle::new(r, style::LIGHT.mix(0.55).filled()))
                    .plot()?;
                strip.draw(&seg(style::GREY)).plot()?;
            }
            Key::Whisker => {
                let xm = x + KEY_W / 2 - 2;
                for (a, b) in [
                    ((xm, cy - 9), (xm, cy + 9)),
                    ((xm - 4, cy - 9), (xm + 4, cy - 9)),
                    ((xm - 4, cy + 9), (xm + 4, cy + 9)),
                ] {
                    strip
                        .draw(&PathElement::new(vec![a, b], style::GREY.stroke_width(2)))
                        .plot()?;
                }
            }
            Key::Default => {
                let xm = x + KEY_W / 2 - 2;
                for (a, b) in [(cy - 10, cy - 4), (cy + 1, cy + 7)] {
                    strip
                        .draw(&PathElement::new(
                            vec![(xm, a), (xm, b)],
                            BLACK.stroke_width(2),
                        ))
                        .plot()?;
                }
            }
        }
        strip.draw_text(t, &st, (x + KEY_W + 8, cy)).plot()?;
        fr.note(t.clone());
    }
    Ok(())
}

/// Test fixtures: a small synthetic study written by the tests themselves.
#[cfg(test)]
pub(crate) mod fixture {
    use super::*;
    use serde_json::json;

    /// Write one fixture run with the five statistics `v`.
    pub fn run(root: &Path, law: &str, cond: &str, spc: u32, seed: u32, v: Values) {
        let dir = root
            .join(inputs::CONVERGENCE_DIR)
            .join(law)
            .join(format!("{cond}_spc{spc}_seed{seed}"));
        std::fs::create_dir_all(&dir).unwrap();
        let s = json!({
            "condition": {"d_mm": 5.0, "balls": 125, "law": law, "area_definition": "force_hertz"},
            "run": {"version": "0.1.0", "seed": seed, "steps_per_contact": spc},
            "top": {"stress_peak_mpa": {"mean": v[0], "p90": v[0], "p99": v[1], "max": v[1]},
                "fast_impacts": {"stress_peak_mpa": {"mean": v[2]}},
                "top_impacts_per_s": v[3], "ke_at_collision_rel_j_per_s": v[4],
                "ke_at_collision_lab_j_per_s": v[4]}
        });
        std::fs::write(dir.join("summary.json"), s.to_string()).unwrap();
    }

    /// A fixture study: hertz d5_n125 at 10, 20, 40 steps per contact (2 seeds each; the
    /// finest means are 100, 10 at 10 steps 5 % above), and linear d5_n125 at one step size.
    pub fn tree(root: &Path) {
        for (spc, f) in [(10, 1.05), (20, 1.002), (40, 1.0)] {
            for (seed, jitter) in [(1, 0.99), (2, 1.01)] {
                let m = 100.0 * f * jitter;
                run(
                    root,
                    "hertz",
                    "d5_n125",
                    spc,
                    seed,
                    [m, 2.0 * m, m, 10.0 * m, m / 10.0],
                );
            }
        }
        run(root, "linear", "d5_n125", 200, 1, [1.0; NS]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fixtures;

    #[test]
    fn ratio_and_error_bars_follow_table_py() {
        // Fixtures: finest mean 100 (seeds 99, 101), coarse mean 105 (seeds 104, 106).
        let dir = tempfile::tempdir().unwrap();
        for (spc, m) in [(10, 105.0), (200, 100.0)] {
            for (seed, d) in [(1, -1.0), (2, 1.0)] {
                fixture::run(dir.path(), "hertz", "d5_n125", spc, seed, [m + d; NS]);
            }
        }
        // A directory without summary.json is ignored.
        std::fs::create_dir_all(
            dir.path()
                .join("data/dem/convergence/hertz/d5_n125_spc20_seed1"),
        )
        .unwrap();
        let s = load(dir.path()).unwrap();
        assert_eq!(s.len(), 4);
        let p = panels(&s);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].caption(), "hertz, 5 mm / 125 balls (2 seeds)");
        let pts = points(&p[0]);
        assert_eq!(pts.iter().map(|q| q.spc).collect::<Vec<_>>(), [10, 200]);
        assert!((pts[0].pct[0] - 5.0).abs() < 1e-9, "{:?}", pts[0].pct);
        assert_eq!(pts[1].pct[0], 0.0);
        // sd = sqrt(2) in both settings: 2.74 * sqrt(2) * sqrt(1/2 + 1/2) / 100, in %.
        let e = pts[0].err[0].unwrap();
        assert!((e - 2.74 * 2f64.sqrt()).abs() < 1e-9, "{e}");
        assert_eq!(pts[1].err[0], None);
        assert!(!pts[0].agrees(), "5 % > max(1 %, 3.9 %)");
        // The finest with one seed (seed 2 removed): compared with the spread the coarse
        // setting measured, sd sqrt(2): 2.74 * sqrt(2) * sqrt(1/2 + 1) / 100, in %.
        std::fs::remove_dir_all(
            dir.path()
                .join("data/dem/convergence/hertz/d5_n125_spc200_seed2"),
        )
        .unwrap();
        let p = panels(&load(dir.path()).unwrap());
        let pts = points(&p[0]);
        let e = pts[0].err[0].unwrap();
        assert!(
            (e - 2.74 * 2f64.sqrt() * 1.5f64.sqrt() / 0.99).abs() < 1e-9,
            "{e}"
        );
        assert!((pts[0].pct[0] - 100.0 * (105.0 / 99.0 - 1.0)).abs() < 1e-9);
        assert_eq!(
            parse_name("d3_n590_spc15_seed2"),
            Some(("d3_n590".into(), 15, 2))
        );
        assert_eq!(parse_name("d3_n590"), None);
    }

    #[test]
    fn renders_and_skips_single_setting_panels() {
        let dir = tempfile::tempdir().unwrap();
        fixture::tree(dir.path());
        let ctx = Ctx::new(dir.path());
        let r = render(&ctx, &dir.path().join(FILE)).unwrap();
        fixtures::assert_png_drawn(&r.file);
        assert!(std::fs::metadata(&r.file).unwrap().len() > 0);
        let captions: Vec<&String> = r.texts.iter().filter(|t| t.contains("balls (")).collect();
        assert_eq!(captions, ["hertz, 5 mm / 125 balls (2 seeds)"]);
        assert!(r
            .texts
            .iter()
            .any(|t| t.contains("within tolerance of 40 in all five: 20")));
        let missing = r.texts.iter().find(|t| t.starts_with("Missing:")).unwrap();
        assert!(missing.contains("linear d5_n125: only 200"), "{missing}");
        assert!(r.texts.iter().any(|t| t.contains(inputs::CONVERGENCE_CMD)));
        assert!(r.texts.iter().any(|t| t.starts_with("default")));

        // Only single-setting panels: not drawn, with the reason.
        std::fs::remove_dir_all(dir.path().join("data/dem/convergence/hertz")).unwrap();
        let e = format!("{:#}", render(&ctx, &dir.path().join("x.png")).unwrap_err());
        assert!(
            e.contains("two step sizes") && e.contains(inputs::CONVERGENCE_CMD),
            "{e}"
        );
        std::fs::remove_dir_all(dir.path().join(inputs::CONVERGENCE_DIR)).unwrap();
        let e = format!("{:#}", render(&ctx, &dir.path().join("x.png")).unwrap_err());
        assert!(
            e.contains(inputs::CONVERGENCE_DIR) && e.contains(inputs::CONVERGENCE_CMD),
            "{e}"
        );
    }
}
