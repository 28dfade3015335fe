//! `recommend_pareto.png`: what `bic recommend` weighs, condition by condition: the lower
//! bound of the adhesion interval against the coverage time (log), colour = uniformity
//! CV, the conditions it excludes greyed with their reason (those that never cover the
//! share in a column of their own at the right), the treatment time as a dashed line and
//! the Pareto front of the ranked conditions (no other ranked condition both covers
//! faster and has a higher lower bound). ILLUSTRATIVE label when the model was fitted to
//! generated data.

use super::style::{self, font, frame, legend_panel, Heading, Mark, PlotResult};
use super::{Ctx, Rendered};
use crate::adhesion::predict::{paper_condition, DEFAULT_TREATMENT_S};
use crate::adhesion::{predict, recommend, Prediction, RecommendOptions};
use crate::process::condition::Amount;
use anyhow::Result;
use plotters::prelude::*;
use std::path::Path;

pub const FILE: &str = "recommend_pareto.png";
const SIZE: (u32, u32) = (1500, 950);
const GREY: RGBColor = RGBColor(170, 170, 170);
const DARK_GREY: RGBColor = RGBColor(110, 110, 110);

type LogXY<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<
        plotters::coord::combinators::LogCoord<f64>,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// The indices of the Pareto front of (time: lower is better, bound: higher is better),
/// by increasing time.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[b].1.total_cmp(&points[a].1))
    });
    let mut out = Vec::new();
    let mut best = f64::NEG_INFINITY;
    for i in order {
        if points[i].1 > best {
            best = points[i].1;
            out.push(i);
        }
    }
    out
}

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    let model = ctx.model()?;
    let surface = ctx.surface()?;
    let ix = surface.index()?;
    let rec = recommend(model, &ix, &RecommendOptions::default())?;
    let ranked: Vec<&Prediction> = rec.ranked.iter().map(|r| &r.prediction).collect();
    let mut excluded: Vec<(String, Prediction)> = Vec::new();
    for e in &rec.excluded {
        let c = paper_condition(e.condition.d_mm * 1e-3, Amount::Balls(e.condition.balls))?;
        excluded.push((e.code.clone(), predict(&c, model, &ix)?));
    }
    let t_of = |p: &Prediction| p.coverage_time_s.and_then(|c| c.value);
    let low = |p: &Prediction| p.bounds().0;
    let Ranges {
        t0,
        x1,
        never_x,
        y0,
        y1,
        c0,
        c1,
    } = ranges(&ranked, &excluded);
    let norm = |v: f64| if c1 > c0 { (v - c0) / (c1 - c0) } else { 0.5 };

    let illustrative = model.data_is_illustrative;
    let title = "Recommendation: adhesion lower bound against coverage time".to_string();
    let subtitle = subtitle(model, surface);
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative,
    };
    let footer = footer(model, surface, ranked.len(), excluded.len());
    let mut fr = frame(out, SIZE, &heading, &footer)?;
    let (main, side) = fr.body.split_horizontally(fr.body.dim_in_pixel().0 - 430);
    let xd = "coverage time, s (log scale; right column: never covers)";
    let yd = format!(
        "adhesion, lower end of the 95 % interval, {}",
        model.data_unit
    );
    let mut ch = ChartBuilder::on(&main)
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d((t0..x1).log_scale(), y0..y1)
        .plot()?;
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(xd)
        .y_desc(&yd)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .draw()
        .plot()?;
    fr.note(xd);
    fr.note(&yd);
    draw_guides(&mut ch, (y0, y1), never_x)?;
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    ch.draw_series(excluded.iter().map(|(code, p)| {
        *counts.entry(code.clone()).or_insert(0) += 1;
        let x = t_of(p).unwrap_or(never_x);
        let style = if code == "never_covers" {
            DARK_GREY
        } else {
            GREY
        };
        Circle::new((x, low(p)), 4, style.filled())
    }))
    .plot()?;
    ch.draw_series(ranked.iter().filter_map(|p| {
        let t = t_of(p)?;
        let c = style::viridis(norm(p.uniformity_cv.unwrap_or(c0)));
        Some(Circle::new((t, low(p)), 5, c.filled()))
    }))
    .plot()?;
    let pts: Vec<(f64, f64)> = ranked
        .iter()
        .map(|p| (t_of(p).unwrap_or(f64::INFINITY), low(p)))
        .collect();
    let front: Vec<(f64, f64)> = pareto_front(&pts)
        .into_iter()
        .map(|i| pts[i])
        .filter(|p| p.0.is_finite())
        .collect();
    ch.draw_series(LineSeries::new(front.clone(), BLACK.stroke_width(2)))
        .plot()?;
    let legend = legend_entries(ranked.len(), (c0, c1), front.len(), &counts);
    let (texts, _) = legend_panel(&side, &legend, 20)?;
    for t in texts {
        fr.note(&t);
    }
    let texts = fr.finish()?;
    let numbers = front_table(&ranked, &pts, &model.data_unit.to_string(), illustrative);
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "{}what `bic recommend` weighs: adhesion lower bound against coverage time for every buyable condition, CV as colour, excluded conditions greyed with their reason, the treatment time and the Pareto front.",
            if illustrative { "ILLUSTRATIVE (model fitted to generated data): " } else { "" }
        ),
        texts,
        numbers,
        empty_panels: vec![],
    })
}

/// The axes' ranges: coverage time (with the "never covers" column right of the data),
/// adhesion lower bound, and the ranked conditions' CV for the colour scale.
struct Ranges {
    t0: f64,
    x1: f64,
    never_x: f64,
    y0: f64,
    y1: f64,
    c0: f64,
    c1: f64,
}

fn ranges(ranked: &[&Prediction], excluded: &[(String, Prediction)]) -> Ranges {
    let all = || ranked.iter().copied().chain(excluded.iter().map(|e| &e.1));
    let span = |v: &mut dyn Iterator<Item = f64>| {
        v.fold((f64::INFINITY, f64::NEG_INFINITY), |a, t| {
            (a.0.min(t), a.1.max(t))
        })
    };
    let (t0, t1) = span(&mut all().filter_map(|p| p.coverage_time_s.and_then(|c| c.value)));
    let (t0, t1) = if t0.is_finite() {
        (t0 / 1.5, t1.max(DEFAULT_TREATMENT_S) * 1.5)
    } else {
        (1.0, 10.0 * DEFAULT_TREATMENT_S)
    };
    // Conditions that never cover: a column right of the axis' data.
    let never_x = t1 * 2.0;
    let (y0, y1) = span(&mut all().map(|p| p.bounds().0));
    let (c0, c1) = span(&mut ranked.iter().filter_map(|p| p.uniformity_cv));
    Ranges {
        t0,
        x1: never_x * 1.6,
        never_x,
        y0: y0 - 0.5,
        y1: y1 + 0.5,
        c0,
        c1,
    }
}

fn subtitle(
    model: &crate::adhesion::AdhesionModel,
    surface: &crate::adhesion::DemSurface,
) -> String {
    format!(
        "Each buyable condition inside the design: lower end of the {:.0} % adhesion interval against the time to cover {} (log); colour: uniformity CV; grey: excluded, with the reason; line: Pareto front of the ranked conditions",
        model.interval.level * 100.0,
        surface.coverage.map_or("the disc".into(), |c| format!(
            "{:.0} % of the disc with >= {} impacts above {} MPa",
            c.area_share * 100.0,
            c.k_impacts,
            c.stress_threshold_mpa
        ))
    )
}

/// The provenance footer: the artifacts and what `recommend` was run with.
fn footer(
    model: &crate::adhesion::AdhesionModel,
    surface: &crate::adhesion::DemSurface,
    ranked: usize,
    excluded: usize,
) -> style::Footer {
    style::Footer {
        files: vec![
            crate::adhesion::DEFAULT_MODEL_PATH.into(),
            crate::adhesion::DEFAULT_SURFACE_PATH.into(),
        ],
        law: surface.law.clone(),
        area: surface.area_definition.clone(),
        notes: vec![format!(
            "bic recommend with its defaults: treatment time {:.0} min, {} ranked, {} excluded; model {}",
            DEFAULT_TREATMENT_S / 60.0,
            ranked,
            excluded,
            &model.id()[..12]
        )],
        missing: vec![],
    }
}

/// The treatment time (dashed) and the edge of the "never covers" column.
fn draw_guides(ch: &mut LogXY, (y0, y1): (f64, f64), never_x: f64) -> Result<()> {
    ch.draw_series(DashedLineSeries::new(
        vec![(DEFAULT_TREATMENT_S, y0), (DEFAULT_TREATMENT_S, y1)],
        8,
        6,
        style::BANNER_RED.stroke_width(2),
    ))
    .plot()?;
    ch.draw_series(std::iter::once(PathElement::new(
        vec![(never_x / 1.3, y0), (never_x / 1.3, y1)],
        DARK_GREY.stroke_width(1),
    )))
    .plot()?;
    Ok(())
}

/// The legend: ranked (CV colours), the front, the treatment time, each exclusion reason.
fn legend_entries(
    ranked: usize,
    (c0, c1): (f64, f64),
    front: usize,
    counts: &std::collections::BTreeMap<String, usize>,
) -> Vec<(Mark, String)> {
    let mut legend = vec![
        (
            Mark::Line {
                color: style::viridis(0.5),
                dashed: false,
                marker: 1,
            },
            format!(
                "ranked ({}), colour = uniformity CV {}..{} (dark: even)",
                ranked,
                style::fmt_num(c0),
                style::fmt_num(c1)
            ),
        ),
        (
            Mark::Thick(BLACK),
            format!("Pareto front of the ranked conditions ({} points)", front),
        ),
        (
            Mark::Line {
                color: style::BANNER_RED,
                dashed: true,
                marker: 0,
            },
            format!("treatment time {:.0} min", DEFAULT_TREATMENT_S / 60.0),
        ),
    ];
    for (code, n) in counts {
        let why = match code.as_str() {
            "never_covers" => "never covers the share (right column)",
            "too_slow" => "covers it later than the treatment time",
            "too_uneven" => "CV above the limit",
            _ => "no coverage time in the design",
        };
        let color = if code == "never_covers" {
            DARK_GREY
        } else {
            GREY
        };
        legend.push((
            Mark::Line {
                color,
                dashed: false,
                marker: 1,
            },
            format!("excluded ({n}): {why}"),
        ));
    }
    legend
}

/// The Pareto front as the README's table.
fn front_table(
    ranked: &[&Prediction],
    pts: &[(f64, f64)],
    unit: &str,
    illustrative: bool,
) -> super::Table {
    let mut numbers = super::Table::new(&[
        "front point",
        "d_mm x balls",
        "coverage time s",
        &format!("adhesion lower {unit}"),
    ]);
    for (k, i) in pareto_front(pts).into_iter().enumerate() {
        let p = ranked[i];
        numbers.rows.push(vec![
            (k + 1).to_string(),
            format!("{} x {}", p.condition.d_mm, p.condition.balls),
            style::fmt_num(pts[i].0),
            format!(
                "{}{}",
                style::fmt_num(pts[i].1),
                if illustrative { " (ILLUSTRATIVE)" } else { "" }
            ),
        ]);
    }
    numbers
}

#[cfg(test)]
mod tests {
    use super::pareto_front;

    #[test]
    fn front_keeps_the_non_dominated_points() {
        let p = [(1.0, 5.0), (2.0, 6.0), (1.5, 4.0), (3.0, 6.0), (4.0, 9.0)];
        assert_eq!(pareto_front(&p), vec![0, 1, 4]);
    }
}
