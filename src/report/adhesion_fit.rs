//! `adhesion_fit.png`: adhesion against the model's chosen stress feature, with the
//! fitted line, its prediction band, R² and LOO RMSE, and the ILLUSTRATIVE label when the
//! model was fitted to generated data. With a two-feature model the line varies the
//! stress feature with the other one held at its training mean.

use super::inputs::{rel_path, FIT_CMD, SWEEP_CMD};
use super::style::HouseMesh;
use super::style::{self, font, frame, text_box, Footer, Frame, Heading, LinearChart, PlotResult};
use super::{Ctx, Rendered};
use crate::adhesion::features::FeatureValues;
use crate::adhesion::model::{FeatureDef, TrainingPoint};
use crate::adhesion::summary::load_summary;
use crate::adhesion::{AdhesionModel, AdhesionUnit, Feature};
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

pub const FILE: &str = "adhesion_fit.png";
/// Points along the fitted line.
const LINE_POINTS: usize = 121;

/// The feature on the x axis: the first stress feature of the model, else its first.
pub fn x_feature(model: &AdhesionModel) -> Option<&FeatureDef> {
    model
        .features
        .iter()
        .find(|f| f.name.si_unit() == "Pa")
        .or(model.features.first())
}

/// Axis words for a feature, with the unit of its key.
pub fn feature_axis(f: Feature) -> String {
    let (unit, _) = f.key_unit();
    let what = match f {
        Feature::StressPeakMeanMpa => "mean per-impact peak contact stress, top surface".into(),
        Feature::StressPeakP50Mpa => "median per-impact peak contact stress, top surface".into(),
        Feature::StressPeakP90Mpa => "p90 of per-impact peak contact stress, top surface".into(),
        Feature::StressPeakP99Mpa => "p99 of per-impact peak contact stress, top surface".into(),
        Feature::StressPeakMaxMpa => "maximum per-impact peak contact stress, top surface".into(),
        Feature::TopImpactsPerS => "top-surface impacts per second".into(),
        Feature::KeRelJPerS => "KE at collision with the top surface (relative), per second".into(),
        Feature::KeLabJPerS => {
            "KE at collision with the top surface (lab frame), per second".into()
        }
        Feature::FractionAbove(t) => {
            format!("fraction of top impacts with peak stress above {t} MPa")
        }
        Feature::UniformityCv => "coefficient of variation of the impact density".into(),
        Feature::CoverageTimeS => "coverage time of the substrate".into(),
        Feature::PlasticWorkDensityJPerM2S => "plastic work density on the substrate".into(),
        Feature::FractionAboveYield => "fraction of top impacts that yield the substrate".into(),
    };
    if unit == "1" {
        format!("{what} ({})", f.name())
    } else {
        format!("{what}, {unit} ({})", f.name())
    }
}

fn resolve(root: &Path, p: &str) -> PathBuf {
    let pb = PathBuf::from(p);
    if pb.is_absolute() {
        pb
    } else {
        root.join(pb)
    }
}

/// One training row: x in key units, measured, fitted, spread (data unit), condition.
struct Row {
    x: f64,
    y: f64,
    sd: Option<f64>,
    d_mm: f64,
    balls: usize,
}

/// The training rows as drawn (labelled illustrative when the data are).
fn fit_table(rows: &[Row], feature: &str, unit: &str, illustrative: bool) -> super::Table {
    let y = if illustrative {
        format!("adhesion, {unit} (ILLUSTRATIVE, NOT MEASURED)")
    } else {
        format!("adhesion, {unit} (measured)")
    };
    let sd = format!("sd, {unit}");
    let mut t = super::Table::new(&["d, mm", "balls", feature, &y, &sd]);
    for r in rows {
        t.rows.push(vec![
            style::fmt_num(r.d_mm),
            r.balls.to_string(),
            format!("{:.4}", r.x),
            format!("{:.2}", r.y),
            r.sd.map_or("n/a".into(), |s| format!("{s:.2}")),
        ]);
    }
    t
}

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    let model = ctx.model()?;
    let fx = x_feature(model).context("models/adhesion.json has no features: rerun `bic fit`")?;
    let f = fx.name;
    let unit = model.data_unit;
    let u = unit.to_si();
    let t = training(&ctx.root, model, f, u)?;
    let fit = fitted_line(model, f, &t.rows, u)?;
    let iso = unit == AdhesionUnit::MPa;
    let y = y_range(&t.rows, &fit, iso);
    let level = model.interval.level * 100.0;
    let illustrative = model.data_is_illustrative;
    let title = format!(
        "Coating adhesion (HAp on Ti) vs {} — {} law",
        f.name(),
        model.dem.law
    );
    let subtitle = subtitle(model, f);
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative,
    };
    let footer = footer(model, t.files, t.missing);
    let mut fr = frame(out, style::SIZE, &heading, &footer)?;
    draw_chart(&mut fr, model, f, &t.rows, &fit, y)?;
    let (bw, bh) = fr.body.dim_in_pixel();
    text_box(
        &mut fr,
        &metrics_lines(model),
        (bw as i32 - 420, bh as i32 - 200),
        16.0,
    )?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "{} adhesion against the DEM statistic `{}` the fit selected, with the fitted line, {level:.0} % prediction band, R² and LOO RMSE{}.",
            if illustrative { "Illustrative (generated, not measured)" } else { "Measured" },
            f.name(),
            if iso { " and the ISO 13779-2 15 MPa line" } else { "" }
        ),
        texts,
        numbers: fit_table(&t.rows, &f.name(), &unit.to_string(), illustrative),
        empty_panels: vec![],
    })
}

/// The model's training rows as drawn, with the files they come from and the adhesion
/// files that could not be read (their rows lose the error bars).
struct Training {
    rows: Vec<Row>,
    files: Vec<String>,
    missing: Vec<String>,
}

/// The training rows: x = the mean of `f` over each row's DEM summaries (key units), y
/// and its spread from the adhesion CSVs (data unit, `u` SI units each).
fn training(root: &Path, model: &AdhesionModel, f: Feature, u: f64) -> Result<Training> {
    let mut missing = vec![];
    let mut files = vec![crate::adhesion::DEFAULT_MODEL_PATH.to_string()];
    let mut records = vec![];
    for df in &model.data_files {
        let p = resolve(root, &df.path);
        files.push(rel_path(root, &p));
        match crate::adhesion::load_adhesion_csv(&p) {
            Ok(d) => records.push((df.path.clone(), d)),
            Err(_) => missing.push(format!("{} (error bars)", df.path)),
        }
    }
    let spread = |file: &str, line: usize| {
        records
            .iter()
            .find(|(p, _)| p == file)
            .and_then(|(_, d)| d.records.iter().find(|r| r.line == line))
            .and_then(|r| r.spread_sd_si)
            .map(|s| s / u)
    };
    let mut rows = vec![];
    let mut dem_files = vec![];
    for t in &model.training {
        let x_si = mean_feature(root, t, f, &mut dem_files)?;
        rows.push(Row {
            x: f.si_to_key(x_si),
            y: t.y_si / u,
            sd: spread(&t.file, t.line),
            d_mm: t.d_m * 1e3,
            balls: t.balls,
        });
    }
    dem_files.sort();
    dem_files.dedup();
    files.extend(dem_files);
    if rows.is_empty() {
        bail!("models/adhesion.json has no training rows: rerun `{FIT_CMD}`");
    }
    Ok(Training {
        rows,
        files,
        missing,
    })
}

/// The mean of `f` (SI) over the DEM summaries of training row `t`, whose files are
/// added to `dem_files`; an error naming the commands when one cannot be read.
fn mean_feature(
    root: &Path,
    t: &TrainingPoint,
    f: Feature,
    dem_files: &mut Vec<String>,
) -> Result<f64> {
    let mut vals = vec![];
    for s in &t.dem_summaries {
        let p = resolve(root, s);
        let l = load_summary(&p).with_context(|| {
            format!(
                "{s} (DEM summary behind training row {}:{}) cannot be read: run `{SWEEP_CMD}`, then `{FIT_CMD}`",
                t.file, t.line
            )
        })?;
        vals.push(f.value_si(&l)?);
        dem_files.push(rel_path(root, &p));
    }
    if vals.is_empty() {
        bail!(
            "training row {}:{} of models/adhesion.json lists no DEM summary: rerun `{FIT_CMD}`",
            t.file,
            t.line
        );
    }
    Ok(vals.iter().sum::<f64>() / vals.len() as f64)
}

/// The fitted line over the padded x range of the rows (other features at their
/// training mean) and its prediction band, in key units and the data unit.
struct Fit {
    x0: f64,
    x1: f64,
    line: Vec<(f64, f64)>,
    band_lo: Vec<(f64, f64)>,
    band_hi: Vec<(f64, f64)>,
}

/// The fitted line and its band over the rows' x range, padded 8 % each way.
fn fitted_line(model: &AdhesionModel, f: Feature, rows: &[Row], u: f64) -> Result<Fit> {
    let (xmin, xmax) = rows
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.x), b.max(r.x))
        });
    let pad = ((xmax - xmin) * 0.08).max(xmax.abs() * 0.02).max(1e-9);
    let (x0, x1) = (xmin - pad, xmax + pad);
    let mut fit = Fit {
        x0,
        x1,
        line: vec![],
        band_lo: vec![],
        band_hi: vec![],
    };
    for k in 0..LINE_POINTS {
        let x = x0 + (x1 - x0) * k as f64 / (LINE_POINTS - 1) as f64;
        let mut v = FeatureValues::new();
        for d in &model.features {
            v.insert(
                d.name,
                if d.name == f {
                    x * f.key_unit().1
                } else {
                    d.mean_si
                },
            );
        }
        let (p, _) = model.predict_values(&v)?;
        fit.line.push((x, p.mean_si / u));
        fit.band_lo.push((x, p.lower_si / u));
        fit.band_hi.push((x, p.upper_si / u));
    }
    Ok(fit)
}

/// The ISO 13779-2 minimum, MPa.
const ISO_MPA: f64 = crate::consts::ISO_13779_ADHESION_PA / 1e6;

/// The y range: the rows with their spread, the band, and the 15 MPa line when `iso`;
/// padded, more at the top (room for the legend).
fn y_range(rows: &[Row], fit: &Fit, iso: bool) -> (f64, f64) {
    let mut ys: Vec<f64> = rows
        .iter()
        .flat_map(|r| [r.y - r.sd.unwrap_or(0.0), r.y + r.sd.unwrap_or(0.0)])
        .collect();
    ys.extend(fit.band_lo.iter().chain(&fit.band_hi).map(|p| p.1));
    if iso {
        ys.push(ISO_MPA);
    }
    let (ymin, ymax) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    let ypad = (ymax - ymin).max(1e-9) * 0.08;
    (ymin - ypad, ymax + ypad * 2.5)
}

/// The subtitle: what the points, line and band are, and the features held fixed.
fn subtitle(model: &AdhesionModel, f: Feature) -> String {
    format!(
        "{} adhesion ({}) of each training condition against the DEM statistic the model selected; line: fitted model ({}){}; band: {:.0} % prediction interval",
        if model.data_is_illustrative { "Illustrative" } else { "Measured" },
        model.test_method,
        model.method,
        if model.features.len() > 1 {
            format!(
                ", other feature(s) {} held at their training mean",
                model.features.iter().filter(|d| d.name != f).map(|d| d.name.name()).collect::<Vec<_>>().join(", ")
            )
        } else {
            String::new()
        },
        model.interval.level * 100.0
    )
}

/// The provenance footer: the files, the model's id, version and selection, its law.
fn footer(model: &AdhesionModel, files: Vec<String>, missing: Vec<String>) -> Footer {
    let notes = vec![format!(
        "Model {} (bic {}), {}; DEM law {} / area {}",
        &model.id()[..12],
        model.crate_version,
        model.selection,
        model.dem.law,
        model.dem.area_definition
    )];
    Footer {
        files,
        law: model.dem.law.clone(),
        area: model.dem.area_definition.clone(),
        notes,
        missing,
    }
}

/// The chart in the body: axes, the band and fitted line (and the 15 MPa line when the
/// model is in MPa), the rows with their error bars and labels, the legend.
fn draw_chart(
    fr: &mut Frame,
    model: &AdhesionModel,
    f: Feature,
    rows: &[Row],
    fit: &Fit,
    (y0, y1): (f64, f64),
) -> Result<()> {
    let unit = model.data_unit;
    let xd = feature_axis(f);
    let yd = format!("adhesion, {unit} ({})", model.test_method);
    let mut ch = ChartBuilder::on(&fr.body)
        .margin(20)
        .margin_right(40)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(fit.x0..fit.x1, y0..y1)
        .plot()?;
    ch.configure_mesh()
        .x_desc(xd.as_str())
        .y_desc(yd.as_str())
        .x_label_formatter(&|v| style::fmt_num(*v))
        .y_label_formatter(&|v| style::fmt_num(*v))
        .house()
        .draw()
        .plot()?;
    fr.note(xd.clone());
    fr.note(yd.clone());
    let mut legend = draw_fit(&mut ch, model, fit)?;
    draw_error_bars(&mut ch, rows)?;
    legend.push(draw_points(&mut ch, rows, model.data_is_illustrative)?);
    for s in draw_row_labels(&mut ch, rows)? {
        fr.note(s);
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(style::GREY)
        .label_font(font(15.0))
        .draw()
        .plot()?;
    for l in legend {
        fr.note(l);
    }
    Ok(())
}

/// The prediction band, the fitted line with its equation, and the ISO 13779-2 line for
/// a model in MPa; returns their legend labels.
fn draw_fit(ch: &mut LinearChart, model: &AdhesionModel, fit: &Fit) -> Result<Vec<String>> {
    let unit = model.data_unit;
    let u = unit.to_si();
    let blue = style::color(0);
    let band: Vec<(f64, f64)> = fit
        .band_hi
        .iter()
        .chain(fit.band_lo.iter().rev())
        .copied()
        .collect();
    let l_band = format!("{:.0} % prediction interval", model.interval.level * 100.0);
    ch.draw_series(std::iter::once(Polygon::new(band, blue.mix(0.18).filled())))
        .plot()?
        .label(l_band.clone())
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 7), (x + 28, y + 7)], blue.mix(0.25).filled())
        });
    let l_fit = format!(
        "fitted: {} {unit} + {}",
        style::fmt_num(model.intercept_raw_si / u),
        model
            .coefficients
            .iter()
            .map(|c| format!(
                "{} {unit}/{} × {}",
                style::fmt_num(c.per_si_unit * c.feature.key_unit().1 / u),
                c.feature.key_unit().0,
                c.feature.name()
            ))
            .collect::<Vec<_>>()
            .join(" + ")
    );
    ch.draw_series(LineSeries::new(
        fit.line.iter().copied(),
        blue.stroke_width(3),
    ))
    .plot()?
    .label(l_fit.clone())
    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 28, y)], blue.stroke_width(3)));
    let mut legend = vec![l_band, l_fit];
    if unit == AdhesionUnit::MPa {
        let red = style::BANNER_RED;
        let l_iso = "ISO 13779-2 minimum, 15 MPa".to_string();
        ch.draw_series(DashedLineSeries::new(
            vec![(fit.x0, ISO_MPA), (fit.x1, ISO_MPA)],
            10,
            6,
            red.stroke_width(2),
        ))
        .plot()?
        .label(l_iso.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 28, y)], red.stroke_width(2)));
        legend.push(l_iso);
    }
    Ok(legend)
}

/// Near-black of the error bars and the points' rims.
const DARK: RGBColor = RGBColor(20, 20, 20);

/// ± sd bars with end ticks on the rows that have a spread.
fn draw_error_bars(ch: &mut LinearChart, rows: &[Row]) -> Result<()> {
    for r in rows.iter().filter(|r| r.sd.is_some()) {
        let s = r.sd.unwrap_or(0.0);
        ch.draw_series(std::iter::once(PathElement::new(
            vec![(r.x, r.y - s), (r.x, r.y + s)],
            DARK.stroke_width(2),
        )))
        .plot()?;
        for yy in [r.y - s, r.y + s] {
            ch.draw_series(std::iter::once(
                EmptyElement::at((r.x, yy))
                    + PathElement::new(vec![(-6, 0), (6, 0)], DARK.stroke_width(2)),
            ))
            .plot()?;
        }
    }
    Ok(())
}

/// The rows as orange dots; returns their legend label.
fn draw_points(ch: &mut LinearChart, rows: &[Row], illustrative: bool) -> Result<String> {
    let l_pts = format!(
        "{} adhesion{} (n = {})",
        if illustrative {
            "illustrative"
        } else {
            "measured"
        },
        if rows.iter().any(|r| r.sd.is_some()) {
            " ± spread sd"
        } else {
            ""
        },
        rows.len()
    );
    let orange = style::color(1);
    ch.draw_series(rows.iter().map(|r| {
        EmptyElement::at((r.x, r.y))
            + Circle::new((0, 0), 7, orange.filled())
            + Circle::new((0, 0), 7, DARK.stroke_width(1))
    }))
    .plot()?
    .label(l_pts.clone())
    .legend(move |(x, y)| Circle::new((x + 14, y), 6, orange.filled()));
    Ok(l_pts)
}

/// Each row's condition (`5 mm, 125`) beside its dot; returns the labels.
fn draw_row_labels(ch: &mut LinearChart, rows: &[Row]) -> Result<Vec<String>> {
    let ls = font(13.0).color(&style::GREY);
    let mut out = vec![];
    for r in rows {
        let s = format!("{} mm, {}", style::fmt_num(r.d_mm), r.balls);
        ch.draw_series(std::iter::once(
            EmptyElement::at((r.x, r.y))
                + Text::new(
                    s.clone(),
                    (10, -20),
                    ls.clone().pos(Pos::new(HPos::Left, VPos::Top)),
                ),
        ))
        .plot()?;
        out.push(s);
    }
    Ok(out)
}

/// The fit's metrics box: R², RMSE (in-sample and leave-one-out), n and method.
fn metrics_lines(model: &AdhesionModel) -> Vec<String> {
    let m = &model.metrics;
    let unit = model.data_unit;
    let u = unit.to_si();
    vec![
        format!("R² = {:.3}   LOO R² = {:.3}", m.r2, m.loo_r2),
        format!(
            "RMSE = {} {unit}   LOO RMSE = {} {unit}",
            style::fmt_num(m.rmse_si / u),
            style::fmt_num(m.loo_rmse_si / u)
        ),
        format!("n = {}, {}", m.n, model.method),
    ]
}
