//! `adhesion_map.png`: predicted adhesion over the (d, ff) plane where the condition is
//! feasible and inside the simulated design (heat map with colour bar; blank elsewhere),
//! the ISO 13779-2 15 MPa contour, the DEM nodes, and the top recommended conditions;
//! ILLUSTRATIVE label when the model was fitted to generated data.

use super::style::{
    self, font, frame, legend_panel, text_box, Area, Footer, Frame, Heading, LogXChart, Mark,
    PlotResult,
};
use super::{Ctx, Rendered};
use crate::adhesion::surface::{Bounds, SurfaceIndex};
use crate::adhesion::{
    predict, recommend, AdhesionModel, AdhesionUnit, DemSurface, Prediction, RecommendOptions,
};
use crate::process::condition::{Amount, Condition};
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

pub const FILE: &str = "adhesion_map.png";
/// Heat-map cells along d (log) and ff.
pub const NX: usize = 90;
pub const NY: usize = 70;
/// Recommended conditions marked.
pub const TOP: usize = 5;
const SIZE: (u32, u32) = (1500, 950);

fn value(p: &Prediction) -> Option<f64> {
    match (&p.adhesion_mpa, &p.adhesion_n) {
        (Some(a), _) => Some(a.mean),
        (None, Some(a)) => Some(a.mean),
        _ => None,
    }
    .filter(|v| v.is_finite())
}

/// Segments of the `level` contour of a grid of cell-centre values (marching squares);
/// points in fractional cell-centre index coordinates.
pub fn contour(grid: &[Vec<Option<f64>>], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = vec![];
    let nx = grid.len();
    let ny = grid.first().map_or(0, |c| c.len());
    for i in 0..nx.saturating_sub(1) {
        for j in 0..ny.saturating_sub(1) {
            let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let v: Vec<Option<f64>> = corners.iter().map(|&(a, b)| grid[a][b]).collect();
            if v.iter().any(|x| x.is_none()) {
                continue;
            }
            let v: Vec<f64> = v.into_iter().flatten().collect();
            let mut pts = vec![];
            for e in 0..4 {
                let (a, b) = (e, (e + 1) % 4);
                let (va, vb) = (v[a] - level, v[b] - level);
                if (va < 0.0) != (vb < 0.0) {
                    let t = va / (va - vb);
                    let (pa, pb) = (corners[a], corners[b]);
                    pts.push((
                        pa.0 as f64 + t * (pb.0 as f64 - pa.0 as f64),
                        pa.1 as f64 + t * (pb.1 as f64 - pa.1 as f64),
                    ));
                }
            }
            if pts.len() >= 2 {
                out.push([pts[0], pts[1]]);
            }
            if pts.len() == 4 {
                out.push([pts[2], pts[3]]);
            }
        }
    }
    out
}

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    let model = ctx.model()?;
    let surface = ctx.surface()?;
    let b = &surface.bounds;
    let d = widen(b.d_min_m * 1e3, b.d_max_m * 1e3, 0.1);
    let ff = widen(b.ff_min * 100.0, b.ff_max * 100.0, 0.1);
    let index = surface.index()?;
    let (grid, vmin, vmax) = predicted_grid(model, &index, b, d, ff)?;
    let unit = model.data_unit;
    let map = Map {
        grid: &grid,
        d,
        ff,
        v: (vmin, vmax),
        iso: unit == AdhesionUnit::MPa,
    };
    let rec = recommend(model, &index, &RecommendOptions::default())?;
    let top: Vec<&Prediction> = rec.ranked.iter().take(TOP).map(|r| &r.prediction).collect();

    let illustrative = model.data_is_illustrative;
    let title = format!(
        "Predicted coating adhesion over ball diameter and filling fraction — {} law",
        surface.law
    );
    let subtitle = subtitle(model, surface, top.len());
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative,
    };
    let mut fr = frame(out, SIZE, &heading, &footer(model, surface))?;
    let (main, side) = fr.body.split_horizontally(fr.body.dim_in_pixel().0 - 420);
    let legend = draw_map(&mut fr, &main, &map, surface, &top)?;
    let (bar, list) = side.split_vertically(side.dim_in_pixel().1 * 2 / 5);
    draw_colour_bar(&mut fr, &bar, &map, unit)?;
    let (mw, _) = main.dim_in_pixel();
    let (_, bar_h) = bar.dim_in_pixel();
    draw_side_list(
        &mut fr,
        &list,
        &legend,
        &top_lines(&top, unit),
        (mw as i32 + 10, bar_h as i32),
    )?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "{}predicted adhesion over (d, ff) where feasible and inside the simulated design, with the DEM nodes, the ISO 13779-2 15 MPa contour and the top {} recommended conditions.",
            if illustrative { "ILLUSTRATIVE (model fitted to generated data): " } else { "" },
            top.len()
        ),
        texts,
        numbers: top_table(&top, &unit.to_string(), illustrative, (vmin, vmax)),
        empty_panels: vec![],
    })
}

/// `lo..hi`, or widened by the fraction `f` each way when it is empty (one node).
fn widen(lo: f64, hi: f64, f: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        (lo * (1.0 - f), hi * (1.0 + f))
    }
}

/// The heat map's cells and axes: `grid` over `d` (mm, log) x `ff` (%), its colour
/// range `v`, and whether the ISO 13779-2 line applies (a model in MPa).
struct Map<'g> {
    grid: &'g Grid,
    d: (f64, f64),
    ff: (f64, f64),
    v: (f64, f64),
    iso: bool,
}

/// The ISO 13779-2 minimum, MPa.
const ISO_MPA: f64 = crate::consts::ISO_13779_ADHESION_PA / 1e6;

impl Map<'_> {
    /// Whether the 15 MPa line crosses the predicted range (contour and bar mark).
    fn iso_inside(&self) -> bool {
        self.iso && self.v.0 < ISO_MPA && self.v.1 > ISO_MPA
    }
}

/// How the surface answers: its surrogate, or natural-neighbour interpolation.
fn surface_words(surface: &DemSurface) -> &'static str {
    if surface.surrogate.is_some() {
        "Gaussian-process surrogate over the DEM nodes"
    } else {
        "natural-neighbour interpolation between the DEM nodes"
    }
}

fn subtitle(model: &AdhesionModel, surface: &DemSurface, n_top: usize) -> String {
    format!(
        "Mean predicted adhesion ({}, {}) from the DEM response surface ({}, dots); blank: infeasible or outside the simulated design; numbered: top {} recommended conditions (covering the part in the treatment time, by the lower {:.0} % bound)",
        model.data_unit,
        model.test_method,
        surface_words(surface),
        n_top,
        model.interval.level * 100.0
    )
}

fn footer(model: &AdhesionModel, surface: &DemSurface) -> Footer {
    let notes = vec![format!(
        "Model {} (bic {}, {}), surface bic {} ({} DEM nodes), {} in (ln d, ff); {} grid cells",
        &model.id()[..12],
        model.crate_version,
        model.method,
        surface.crate_version,
        surface.nodes.len(),
        surface_words(surface),
        NX * NY
    )];
    Footer {
        files: vec![
            crate::adhesion::DEFAULT_MODEL_PATH.into(),
            crate::adhesion::DEFAULT_SURFACE_PATH.into(),
        ],
        law: surface.law.clone(),
        area: surface.area_definition.clone(),
        notes,
        missing: vec![],
    }
}

/// The map in `main`: the heat map, the DEM nodes, the 15 MPa contour and the numbered
/// top conditions. Returns the legend entries.
fn draw_map(
    fr: &mut Frame,
    main: &Area,
    map: &Map,
    surface: &DemSurface,
    top: &[&Prediction],
) -> Result<Vec<(Mark, String)>> {
    let mut ch = map_chart(fr, main, map)?;
    draw_cells(&mut ch, map)?;
    // The DEM nodes of the design.
    let nodes = surface.nodes.iter().map(|n| (n.d_m * 1e3, n.ff * 100.0));
    ch.draw_series(nodes.map(|p| {
        EmptyElement::at(p)
            + Circle::new((0, 0), 5, WHITE.filled())
            + Circle::new((0, 0), 5, BLACK.stroke_width(1))
    }))
    .plot()?;
    let mut legend = vec![(
        Mark::Ring,
        "DEM node of the surface (simulated condition)".to_string(),
    )];
    legend.extend(draw_iso(&mut ch, map)?);
    let l_top = format!("top {} recommended (rank)", top.len());
    // Lowest rank drawn last (on top).
    let centre = font(14.0).pos(Pos::new(HPos::Center, VPos::Center));
    ch.draw_series(top.iter().enumerate().rev().map(|(k, p)| {
        EmptyElement::at((p.condition.d_mm, p.condition.ff * 100.0))
            + Circle::new((0, 0), 10, WHITE.filled())
            + Circle::new((0, 0), 10, BLACK.stroke_width(2))
            + Text::new(format!("{}", k + 1), (0, 1), centre.clone())
    }))
    .plot()?;
    legend.push((Mark::Ring, l_top));
    Ok(legend)
}

/// The map's axes (log d, ff) with their descriptions.
fn map_chart<'a, 'b>(fr: &mut Frame, main: &'a Area<'b>, map: &Map) -> Result<LogXChart<'a, 'b>> {
    let ((d0, d1), (f0, f1)) = (map.d, map.ff);
    let xd = "ball diameter d, mm (log scale)";
    let yd = "filling fraction ff, % (bic convention)";
    let mut ch = ChartBuilder::on(main)
        .margin(20)
        .margin_right(30)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d(
            (d0..d1)
                .log_scale()
                .with_key_points(style::log_ticks_d(d0, d1)),
            f0..f1,
        )
        .plot()?;
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .draw()
        .plot()?;
    fr.note(xd);
    fr.note(yd);
    Ok(ch)
}

/// The heat map: one rectangle per cell, blank (light) where there is no prediction.
fn draw_cells(ch: &mut LogXChart, map: &Map) -> Result<()> {
    let ((d0, d1), (f0, f1), (vmin, vmax)) = (map.d, map.ff, map.v);
    let grid = map.grid;
    let norm = |v: f64| (v - vmin) / (vmax - vmin);
    let edge_x = |i: usize| (d0.ln() + (d1.ln() - d0.ln()) * i as f64 / NX as f64).exp();
    let edge_y = |j: usize| f0 + (f1 - f0) * j as f64 / NY as f64;
    ch.draw_series(
        (0..NX)
            .flat_map(|i| (0..NY).map(move |j| (i, j)))
            .map(|(i, j)| {
                let c = match grid[i][j] {
                    Some(v) => style::viridis(norm(v)).filled(),
                    None => style::LIGHT.filled(),
                };
                Rectangle::new([(edge_x(i), edge_y(j)), (edge_x(i + 1), edge_y(j + 1))], c)
            }),
    )
    .plot()?;
    Ok(())
}

/// The ISO 13779-2 15 MPa contour where it crosses the predicted range; its legend
/// entry (or why it is not drawn; none for a model not in MPa).
fn draw_iso(ch: &mut LogXChart, map: &Map) -> Result<Option<(Mark, String)>> {
    let ((d0, d1), (f0, f1), (vmin, vmax)) = (map.d, map.ff, map.v);
    if map.iso_inside() {
        let segs = contour(map.grid, ISO_MPA);
        let red = style::BANNER_RED;
        let ix = |x: f64| (d0.ln() + (d1.ln() - d0.ln()) * (x + 0.5) / NX as f64).exp();
        let iy = |y: f64| f0 + (f1 - f0) * (y + 0.5) / NY as f64;
        let l = "ISO 13779-2 minimum, 15 MPa (predicted mean)".to_string();
        ch.draw_series(segs.iter().map(|s| {
            PathElement::new(
                vec![(ix(s[0].0), iy(s[0].1)), (ix(s[1].0), iy(s[1].1))],
                red.stroke_width(3),
            )
        }))
        .plot()?;
        Ok(Some((Mark::Thick(red), l)))
    } else if map.iso {
        Ok(Some((
            Mark::Thick(style::BANNER_RED),
            format!(
                "15 MPa line outside the predicted range ({}..{} MPa)",
                style::fmt_num(vmin),
                style::fmt_num(vmax)
            ),
        )))
    } else {
        Ok(None)
    }
}

/// The colour bar of the predicted range, with the 15 MPa mark where it falls inside.
fn draw_colour_bar(fr: &mut Frame, bar: &Area, map: &Map, unit: AdhesionUnit) -> Result<()> {
    let (vmin, vmax) = map.v;
    let bar_desc = format!("predicted adhesion, {unit}");
    let mut cb = ChartBuilder::on(&bar.margin(20, 10, 10, 250))
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..1.0, vmin..vmax)
        .plot()?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(bar_desc.as_str())
        .y_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(15.0))
        .axis_desc_style(font(16.0))
        .draw()
        .plot()?;
    cb.draw_series(style::viridis_bar(vmin, vmax)).plot()?;
    if map.iso_inside() {
        cb.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, ISO_MPA), (1.0, ISO_MPA)],
            style::BANNER_RED.stroke_width(3),
        )))
        .plot()?;
    }
    fr.note(bar_desc);
    Ok(())
}

/// The top list's lines: rank, condition, mean and interval.
fn top_lines(top: &[&Prediction], unit: AdhesionUnit) -> Vec<String> {
    let mut lines = vec![format!("Top {} (by lower bound):", top.len())];
    for (k, p) in top.iter().enumerate() {
        let (m, lo, hi) = match (&p.adhesion_mpa, &p.adhesion_n) {
            (Some(a), _) => (a.mean, a.lower_mpa, a.upper_mpa),
            (None, Some(a)) => (a.mean, a.lower_n, a.upper_n),
            _ => (f64::NAN, f64::NAN, f64::NAN),
        };
        lines.push(format!(
            "{}. d {} mm, {} balls, ff {:.1} %",
            k + 1,
            style::fmt_num(p.condition.d_mm),
            p.condition.balls,
            p.condition.ff * 100.0
        ));
        lines.push(format!(
            "    {} {unit} [{}, {}]",
            style::fmt_num(m),
            style::fmt_num(lo),
            style::fmt_num(hi)
        ));
    }
    lines
}

/// The legend in `list` and, under it, the top list (at body pixel `x`, below the
/// colour bar of height `bar_h`).
fn draw_side_list(
    fr: &mut Frame,
    list: &Area,
    legend: &[(Mark, String)],
    lines: &[String],
    (x, bar_h): (i32, i32),
) -> Result<()> {
    let (drawn, legend_h) = legend_panel(list, legend, 10)?;
    for l in drawn {
        fr.note(l);
    }
    // text_box draws in body coordinates.
    text_box(fr, lines, (x, bar_h + legend_h + 6), 15.0)
}

/// Predicted adhesion per cell, `grid[i][j]` (None where no prediction).
type Grid = Vec<Vec<Option<f64>>>;

/// The predicted adhesion on the chart's NX x NY cells (log d over d0..d1 mm, ff over
/// f0..f1 %; None where no prediction), with its colour range (vmin, vmax).
fn predicted_grid(
    model: &AdhesionModel,
    index: &SurfaceIndex<'_>,
    b: &Bounds,
    (d0, d1): (f64, f64),
    (f0, f1): (f64, f64),
) -> Result<(Grid, f64, f64)> {
    let cx = |i: f64| (d0.ln() + (d1.ln() - d0.ln()) * (i + 0.5) / NX as f64).exp();
    let cy = |j: f64| f0 + (f1 - f0) * (j + 0.5) / NY as f64;
    let mut grid = vec![vec![None; NY]; NX];
    for (i, col) in grid.iter_mut().enumerate() {
        for (j, cell) in col.iter_mut().enumerate() {
            let (d, ff) = (cx(i as f64) * 1e-3, cy(j as f64) / 100.0);
            let Ok(c) = Condition::paper(d, Amount::FillFraction(ff)) else {
                continue;
            };
            if let Ok(p) = predict(&c, model, index) {
                *cell = value(&p);
            }
        }
    }
    let vals: Vec<f64> = grid.iter().flatten().flatten().copied().collect();
    let (mut vmin, mut vmax) = vals
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), &v| {
            (a.min(v), c.max(v))
        });
    if !vmin.is_finite() {
        anyhow::bail!(
            "the adhesion model gives no prediction inside the simulated design (d {}..{} mm, ff {:.3}..{:.3}): rerun `{}`",
            d0,
            d1,
            b.ff_min,
            b.ff_max,
            super::inputs::FIT_CMD
        );
    }
    if vmax - vmin < 1e-9 {
        vmin -= 0.5;
        vmax += 0.5;
    }
    Ok((grid, vmin, vmax))
}

/// The numbers of the map: the predicted range over the grid and the recommended
/// conditions with their intervals (labelled ILLUSTRATIVE when the model is).
fn top_table(
    top: &[&Prediction],
    unit: &str,
    illustrative: bool,
    range: (f64, f64),
) -> super::Table {
    let tag = if illustrative {
        " (ILLUSTRATIVE, NOT MEASURED)"
    } else {
        ""
    };
    let mean = format!("predicted adhesion, {unit}{tag}");
    let mut t = super::Table::new(&[
        "rank",
        "d, mm",
        "balls",
        "ff",
        &mean,
        "interval",
        "ISO 13779-2, lower bound ≥ 15 MPa",
    ]);
    t.rows.push(vec![
        "grid range".into(),
        String::new(),
        String::new(),
        String::new(),
        format!("{} – {}", style::fmt_num(range.0), style::fmt_num(range.1)),
        String::new(),
        String::new(),
    ]);
    for (k, p) in top.iter().enumerate() {
        let (lo, m, hi) = p.bounds();
        t.rows.push(vec![
            (k + 1).to_string(),
            style::fmt_num(p.condition.d_mm),
            p.condition.balls.to_string(),
            format!("{:.3}", p.condition.ff),
            style::fmt_num(m),
            format!("{} – {}", style::fmt_num(lo), style::fmt_num(hi)),
            match p.lower_bound_passes_iso_13779_15mpa {
                Some(true) => "passes".into(),
                Some(false) => "fails".into(),
                None => "n/a".into(),
            },
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contour_crosses_where_the_level_is() {
        // v = i (0..3) over a 4 x 3 grid: the level 1.5 runs at i = 1.5.
        let grid: Vec<Vec<Option<f64>>> = (0..4).map(|i| vec![Some(i as f64); 3]).collect();
        let segs = contour(&grid, 1.5);
        assert_eq!(segs.len(), 2);
        for s in &segs {
            assert!((s[0].0 - 1.5).abs() < 1e-12 && (s[1].0 - 1.5).abs() < 1e-12);
        }
        let mut holed = grid.clone();
        holed[1][0] = None;
        assert_eq!(contour(&holed, 1.5).len(), 1);
    }
}
