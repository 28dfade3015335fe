//! `substrate_map.png`: where the top inner surface (the substrate) is hit, seen from
//! above: two disc heat maps side by side, impact density and mean per-impact peak
//! stress, each bin of `substrate_map.csv` drawn as its annular sector, with the
//! reachable disc (r <= R - d/2), the chamber wall and the never-hit rim between them;
//! uniformity and coverage time from `summary.json` `substrate`.

use super::inputs::{self, Substrate, SubstrateBin};
use super::style::{self, font, frame, Footer, Frame, Heading, LinearChart, PlotResult};
use super::{Ctx, Rendered};
use crate::process::summary_schema::SubstrateOut;
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::f64::consts::PI;
use std::path::Path;

pub const FILE: &str = "substrate_map.png";
const SIZE: (u32, u32) = (1600, 1000);
/// Points per radian along a bin's arcs.
const ARC_STEPS_PER_RAD: f64 = 24.0;
/// Width of a colour bar panel, pixels.
const BAR_W: u32 = 150;
/// Height of the legend strip under the panels, pixels.
const LEGEND_H: u32 = 44;
/// Height of a panel's caption, pixels.
const CAPTION_H: u32 = 30;

/// Polygon of an annular sector (mm): along the outer arc, back along the inner one (a
/// single point at the centre when r_inner = 0).
pub fn sector_polygon(r0_mm: f64, r1_mm: f64, t0: f64, t1: f64) -> Vec<(f64, f64)> {
    let n = (((t1 - t0).abs() * ARC_STEPS_PER_RAD).ceil() as usize).max(2);
    let at = |r: f64, k: usize| {
        let t = t0 + (t1 - t0) * k as f64 / n as f64;
        (r * t.cos(), r * t.sin())
    };
    let mut pts: Vec<(f64, f64)> = (0..=n).map(|k| at(r1_mm, k)).collect();
    if r0_mm > 0.0 {
        pts.extend((0..=n).rev().map(|k| at(r0_mm, k)));
    } else {
        pts.push((0.0, 0.0));
    }
    pts
}

/// Points of a circle of radius r (mm), closed.
fn circle(r: f64) -> Vec<(f64, f64)> {
    let n = 360;
    (0..=n)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / n as f64;
            (r * t.cos(), r * t.sin())
        })
        .collect()
}

/// (min, max) of `v` over the bins that were hit, widened when flat; None when none was.
fn range(bins: &[SubstrateBin], v: impl Fn(&SubstrateBin) -> f64) -> Option<(f64, f64)> {
    let (lo, hi) = bins
        .iter()
        .filter(|b| b.impacts > 0)
        .map(&v)
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), x| {
            (a.min(x), c.max(x))
        });
    if !lo.is_finite() {
        return None;
    }
    let pad = if hi - lo < 1e-9 * hi.abs().max(1.0) {
        0.5 * hi.abs().max(1.0) * 0.01
    } else {
        0.0
    };
    Some((lo - pad, hi + pad))
}

/// Marker of a legend entry of the strip under the panels.
enum Key {
    /// Line of colour and width.
    Line(RGBColor, u32),
    /// Filled box.
    Swatch(RGBColor),
    /// White box with a thin outline.
    Outline(RGBColor),
}

impl Key {
    fn draw(&self, a: &style::Area, x: i32, cy: i32) -> Result<()> {
        let rect = [(x, cy - 8), (x + 36, cy + 8)];
        match *self {
            Key::Line(c, w) => a
                .draw(&PathElement::new(
                    vec![(x, cy), (x + 36, cy)],
                    c.stroke_width(w),
                ))
                .plot(),
            Key::Swatch(c) => a.draw(&Rectangle::new(rect, c.filled())).plot(),
            Key::Outline(c) => a.draw(&Rectangle::new(rect, c.stroke_width(1))).plot(),
        }
    }
}

struct Panel<'s> {
    caption: &'s str,
    bar_desc: &'s str,
    value: fn(&SubstrateBin) -> f64,
}

fn opt(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(x) => format!("{}{unit}", style::fmt_num(x)),
        None => "none".into(),
    }
}

/// The coverage-time line: value [lower, upper] and the thresholds.
fn coverage_text(s: &SubstrateOut) -> String {
    let c = &s.map.coverage_time_s;
    format!(
        "coverage time {} [{}, {}] ({:.0} % bounds from the window) for {:.0} % of the disc hit by k = {} impact{} of peak stress ≥ σ* = {} MPa",
        opt(c.value, " s"),
        opt(c.lower, " s"),
        opt(c.upper, " s"),
        c.confidence * 100.0,
        c.area_share * 100.0,
        c.k_impacts,
        if c.k_impacts == 1 { "" } else { "s" },
        style::fmt_num(c.stress_threshold_mpa)
    )
}

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    let sub = inputs::load_substrate(&ctx.root, inputs::SUBSTRATE_RUN, inputs::SUBSTRATE_CMD)?;
    draw(&sub, out)
}

fn draw(sub: &Substrate, out: &Path) -> Result<Rendered> {
    let s = &sub.summary;
    let c = &sub.condition;
    let label = format!(
        "d = {} mm, {} ball{}, ff = {:.1} %",
        style::fmt_num(c.d_mm),
        c.balls,
        if c.balls == 1 { "" } else { "s" },
        c.ff * 100.0
    );
    let title = format!(
        "Where the substrate is hit — top surface seen from above, {label}, {} law",
        c.law.name()
    );
    let subtitle = subtitle(s);
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, SIZE, &heading, &footer(sub))?;
    let (_, bh) = fr.body.dim_in_pixel();
    let (panels, legend) = fr.body.split_vertically(bh.saturating_sub(LEGEND_H));
    let halves = panels.split_evenly((1, 2));
    let specs = [
        DENSITY,
        Panel {
            caption: "Mean per-impact peak stress",
            bar_desc: "mean peak stress, MPa",
            value: |b| b.stress_peak_mean_mpa,
        },
    ];
    for (half, spec) in halves.iter().zip(&specs) {
        for t in draw_disc(half, spec, sub)? {
            fr.note(t);
        }
    }
    draw_legend_strip(&mut fr, &legend, sub)?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "Top surface seen from above ({label}, {} law): impact density and mean per-impact peak stress per bin of the substrate map, the reachable disc r ≤ R − d/2, the chamber wall and the never-hit rim; uniformity CV {} (bins) / {} (rings), {}.",
            c.law.name(),
            style::fmt_num(s.map.uniformity_cv),
            style::fmt_num(s.map.uniformity_cv_rings),
            coverage_text(s)
        ),
        texts,
        numbers: super::Table {
            header: vec!["quantity".into(), "value".into()],
            rows: vec![
                vec!["uniformity CV (bins)".into(), style::fmt_num(s.map.uniformity_cv)],
                vec!["uniformity CV (rings)".into(), style::fmt_num(s.map.uniformity_cv_rings)],
                vec!["centre-to-edge density ratio".into(), s.map.centre_to_edge_ratio.map_or("n/a".into(), style::fmt_num)],
                vec!["rim never hit, % of the top surface".into(), format!("{:.1}", s.rim_share_never_hit * 100.0)],
                vec!["coverage time".into(), coverage_text(s)],
            ],
        },
        empty_panels: vec![],
    })
}

/// The subtitle: impacts and density, the bins, uniformity and coverage time.
fn subtitle(s: &SubstrateOut) -> String {
    let centre_edge = match s.map.centre_to_edge_ratio {
        Some(r) => style::fmt_num(r),
        None => "n/a (outer ring never hit)".into(),
    };
    format!(
        "{} top impacts in the {} s statistics window (mean density {} per s and mm²), {} equal-area rings × {} sectors over the reachable disc r ≤ R − d/2 = {} mm. Uniformity of the impact density: CV over the bins {}, over the rings {}; centre-to-edge density ratio {centre_edge}; {}.",
        style::fmt_num(s.map.impacts as f64),
        style::fmt_num(s.map.window_s),
        style::fmt_num(s.map.impacts_per_s_per_m2 * 1e-6),
        s.map.rings,
        s.map.sectors,
        style::fmt_num(s.map.disc_radius_m * 1e3),
        style::fmt_num(s.map.uniformity_cv),
        style::fmt_num(s.map.uniformity_cv_rings),
        coverage_text(s)
    )
}

/// The provenance footer: the run's version and seed, the impacts counted in the outer
/// ring, the coverage note; a bin count unlike the summary's is missing.
fn footer(sub: &Substrate) -> Footer {
    let s = &sub.summary;
    let c = &sub.condition;
    let mut notes = vec![format!(
        "DEM bic {}{}; stress: per-impact peak, {} area; coverage model: {}",
        sub.run.version,
        format!(", seed {}", sub.run.seed),
        c.area_definition.name(),
        s.map
            .coverage_time_s
            .model
            .split(':')
            .next()
            .unwrap_or_default()
    )];
    let n = s.map.impacts_outside_disc;
    if n > 0 {
        notes.push(format!(
            "{} impacts at r > {} mm (farthest {} mm) are counted in the outer ring",
            style::fmt_num(n as f64),
            style::fmt_num(s.map.disc_radius_m * 1e3),
            style::fmt_num(s.map.impact_radius_max_m * 1e3)
        ));
    }
    if let Some(n) = &s.map.coverage_time_s.note {
        notes.push(format!("Coverage note: {n}"));
    }
    let mut missing = vec![];
    if sub.bins.len() != s.map.rings * s.map.sectors {
        missing.push(format!(
            "{} bins in {} (summary: {} × {})",
            sub.bins.len(),
            sub.file("substrate_map.csv"),
            s.map.rings,
            s.map.sectors
        ));
    }
    Footer {
        files: vec![sub.file("substrate_map.csv"), sub.file("summary.json")],
        law: c.law.name().into(),
        area: c.area_definition.name().into(),
        notes,
        missing,
    }
}

/// The legend strip under the panels, centred: reachable disc, wall, never-hit rim and
/// (when any) the bins with no impact.
fn draw_legend_strip(fr: &mut Frame, legend: &style::Area, sub: &Substrate) -> Result<()> {
    let s = &sub.summary;
    let (disc_mm, wall_mm) = (s.map.disc_radius_m * 1e3, s.chamber_radius_m * 1e3);
    let empty = sub.bins.iter().filter(|b| b.impacts == 0).count();
    let st = font(15.0).pos(Pos::new(HPos::Left, VPos::Center));
    let cy = (LEGEND_H / 2) as i32;
    let mut entries: Vec<(String, Key)> = vec![
        (
            format!(
                "reachable disc r ≤ R − d/2 = {} mm (farthest impact {} mm)",
                style::fmt_num(disc_mm),
                style::fmt_num(s.map.impact_radius_max_m * 1e3)
            ),
            Key::Line(BLACK, 2),
        ),
        (
            format!("chamber wall R = {} mm", style::fmt_num(wall_mm)),
            Key::Line(style::GREY, 4),
        ),
        (
            format!(
                "rim never hit: {:.1} % of the top surface",
                s.rim_share_never_hit * 100.0
            ),
            Key::Swatch(style::LIGHT),
        ),
    ];
    if empty > 0 {
        entries.push((
            format!("white: bin with no impact ({empty})"),
            Key::Outline(style::GREY),
        ));
    }
    let widths: Vec<u32> = entries
        .iter()
        .map(|(t, _)| legend.estimate_text_size(t, &st).map(|s| s.0).unwrap_or(0) + 36 + 10)
        .collect();
    let gap = 36;
    let total: u32 = widths.iter().sum::<u32>() + gap * (widths.len() as u32 - 1);
    let (bw, _) = fr.body.dim_in_pixel();
    let mut x = (bw as i32 - total as i32).max(0) / 2;
    for ((t, mark), w) in entries.iter().zip(&widths) {
        mark.draw(legend, x, cy)?;
        legend.draw_text(t, &st, (x + 46, cy)).plot()?;
        fr.note(t.clone());
        x += (*w + gap) as i32;
    }
    Ok(())
}

/// One disc heat map with its caption and colour bar into `half`; returns the strings
/// drawn.
fn draw_disc(half: &style::Area, spec: &Panel, sub: &Substrate) -> Result<Vec<String>> {
    let lim = sub.summary.chamber_radius_m * 1e3 * 1.06;
    let (hw, hh) = half.dim_in_pixel();
    let (cap, below) = half.split_vertically(CAPTION_H);
    let cs = font(20.0).pos(Pos::new(HPos::Center, VPos::Center));
    let sq = (hh - CAPTION_H).min(hw.saturating_sub(BAR_W));
    cap.draw_text(spec.caption, &cs, (sq as i32 / 2, CAPTION_H as i32 / 2))
        .plot()?;
    let (row, _) = below.split_vertically(sq);
    let (disc_area, rest) = row.split_horizontally(sq);
    let (bar, _) = rest.split_horizontally(BAR_W.min(rest.dim_in_pixel().0));
    let xd = "x, mm";
    let yd = "y, mm";
    // Equal label areas on a square area: equal mm per pixel along x and y.
    let mut ch = ChartBuilder::on(&disc_area)
        .margin(14)
        .x_label_area_size(64)
        .y_label_area_size(64)
        .build_cartesian_2d(-lim..lim, -lim..lim)
        .plot()?;
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_labels(9)
        .y_labels(9)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(15.0))
        .axis_desc_style(font(16.0))
        .draw()
        .plot()?;
    let vr = range(&sub.bins, spec.value);
    draw_bins(&mut ch, spec, sub, vr)?;
    draw_colour_bar(&bar, spec.bar_desc, vr)?;
    Ok(vec![
        String::from(spec.caption),
        String::from(xd),
        String::from(yd),
        String::from(spec.bar_desc),
    ])
}

/// The disc in mm: the never-hit rim, each bin coloured by `spec.value` over `vr` (white
/// when not hit) with its edges, the reachable disc and the wall.
fn draw_bins(
    ch: &mut LinearChart,
    spec: &Panel,
    sub: &Substrate,
    vr: Option<(f64, f64)>,
) -> Result<()> {
    let s = &sub.summary;
    let (disc_mm, wall_mm) = (s.map.disc_radius_m * 1e3, s.chamber_radius_m * 1e3);
    // Never-hit rim between the reachable disc and the wall.
    let rim = 72;
    ch.draw_series((0..rim).map(|k| {
        let (t0, t1) = (
            2.0 * PI * k as f64 / rim as f64,
            2.0 * PI * (k + 1) as f64 / rim as f64,
        );
        Polygon::new(
            sector_polygon(disc_mm, wall_mm, t0, t1),
            style::LIGHT.filled(),
        )
    }))
    .plot()?;
    let colour = |b: &SubstrateBin| match vr {
        Some((lo, hi)) if b.impacts > 0 => {
            style::viridis(((spec.value)(b) - lo) / (hi - lo)).filled()
        }
        _ => WHITE.filled(),
    };
    let polygon = |b: &SubstrateBin| {
        sector_polygon(
            b.r_inner_m * 1e3,
            b.r_outer_m * 1e3,
            b.theta_lo_rad,
            b.theta_hi_rad,
        )
    };
    ch.draw_series(sub.bins.iter().map(|b| Polygon::new(polygon(b), colour(b))))
        .plot()?;
    // Bin edges.
    ch.draw_series(sub.bins.iter().map(|b| {
        PathElement::new(
            polygon(b)
                .into_iter()
                .chain(std::iter::once((
                    b.r_outer_m * 1e3 * b.theta_lo_rad.cos(),
                    b.r_outer_m * 1e3 * b.theta_lo_rad.sin(),
                )))
                .collect::<Vec<_>>(),
            WHITE.mix(0.7).stroke_width(1),
        )
    }))
    .plot()?;
    ch.draw_series(std::iter::once(PathElement::new(
        circle(disc_mm),
        BLACK.stroke_width(2),
    )))
    .plot()?;
    ch.draw_series(std::iter::once(PathElement::new(
        circle(wall_mm),
        style::GREY.stroke_width(4),
    )))
    .plot()?;
    Ok(())
}

/// The colour bar of `vr` (viridis) with its axis words `desc` (an empty bar on 0–1
/// when no bin was hit).
fn draw_colour_bar(bar: &style::Area, desc: &str, vr: Option<(f64, f64)>) -> Result<()> {
    let mut cb = ChartBuilder::on(&bar.margin(14, 14 + 64, 10, 40))
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, {
            let (lo, hi) = vr.unwrap_or((0.0, 1.0));
            lo..hi
        })
        .plot()?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(desc)
        .y_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(15.0))
        .axis_desc_style(font(16.0))
        .draw()
        .plot()?;
    if let Some((lo, hi)) = vr {
        cb.draw_series(style::viridis_bar(lo, hi)).plot()?;
    }
    Ok(())
}

/// The impact-density disc of a run's map into `area` (the condition card's panel).
pub fn draw_density(area: &style::Area, sub: &Substrate) -> Result<Vec<String>> {
    draw_disc(area, &DENSITY, sub)
}

const DENSITY: Panel = Panel {
    caption: "Impact density",
    bar_desc: "impacts per second per mm²",
    value: |b| b.onsets_per_m2_per_s * 1e-6,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::fixtures;

    #[test]
    fn sector_polygon_follows_the_arcs() {
        let p = sector_polygon(1.0, 2.0, 0.0, PI / 2.0);
        assert!((p[0].0 - 2.0).abs() < 1e-12 && p[0].1.abs() < 1e-12);
        let last = p.last().unwrap();
        assert!((last.0 - 1.0).abs() < 1e-12 && last.1.abs() < 1e-12);
        for &(x, y) in &p {
            let r = x.hypot(y);
            assert!((r - 1.0).abs() < 1e-9 || (r - 2.0).abs() < 1e-9, "{r}");
        }
        let centre = sector_polygon(0.0, 1.0, 0.0, 1.0);
        assert_eq!(*centre.last().unwrap(), (0.0, 0.0));
    }

    #[test]
    fn renders_from_the_fixture_and_names_the_command_when_missing() {
        let dir = tempfile::tempdir().unwrap();
        fixtures::substrate_tree(dir.path());
        let ctx = Ctx::new(dir.path());
        let r = render(&ctx, &dir.path().join(FILE)).unwrap();
        fixtures::assert_png_drawn(&r.file);
        assert!(r
            .texts
            .iter()
            .any(|t| t.contains("uniformity") || t.contains("Uniformity")));
        assert!(r.texts.iter().any(|t| t.contains("rim never hit")));

        let csv = dir
            .path()
            .join(inputs::SUBSTRATE_RUN)
            .join("substrate_map.csv");
        std::fs::remove_file(csv).unwrap();
        let e = format!("{:#}", render(&ctx, &dir.path().join("x.png")).unwrap_err());
        assert!(
            e.contains("data/dem/substrate/hertz/d5_n125/substrate_map.csv")
                && e.contains(inputs::SUBSTRATE_CMD),
            "{e}"
        );
        std::fs::remove_dir_all(dir.path().join(inputs::SUBSTRATE_RUN)).unwrap();
        let e = format!("{:#}", render(&ctx, &dir.path().join("x.png")).unwrap_err());
        assert!(
            e.contains("data/dem/substrate/hertz/d5_n125/summary.json")
                && e.contains(inputs::SUBSTRATE_CMD),
            "{e}"
        );
    }
}
