//! `ke_at_collision.png`: kinetic energy of each ball at its collision with the top
//! surface against time over the last few vibration cycles (the paper's Fig. 3), in the
//! lab frame and relative to the wall, for d = 5 mm, 125 balls.

use super::inputs::{load_impacts, Run};
use super::motion_cycle::headline_run;
use super::style::HouseMesh;
use super::style::{self, font, frame, text_box, Footer, Heading, PlotResult};
use super::{Ctx, Rendered};
use anyhow::{bail, Result};
use plotters::prelude::*;
use std::path::Path;

pub const FILE: &str = "ke_at_collision.png";
/// Cycles shown (the last ones of the vibration).
pub const CYCLES: f64 = 4.0;

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(headline_run(ctx)?, out)
}

/// Draw the chart for one run.
pub fn draw(run: &Run, out: &Path) -> Result<Rendered> {
    let impacts = load_impacts(run, run.area())?;
    let c = &run.loaded.summary.condition;
    let period = 1.0 / c.frequency_hz;
    let t_last = impacts
        .iter()
        .map(|i| i.onset_s)
        .fold(f64::NEG_INFINITY, f64::max);
    if !t_last.is_finite() {
        bail!(
            "{} has no impacts: nothing to draw (rerun `{}`)",
            run.file("impacts_top.csv"),
            super::inputs::SWEEP_CMD
        );
    }
    let t_end = match (run.extra.settle_s, run.extra.vibration_s) {
        (Some(s), Some(v)) => (s + v).max(t_last),
        _ => run.extra.simulated_s.unwrap_or(t_last).max(t_last),
    };
    let t0 = (t_end - CYCLES * period).max(run.extra.settle_s.unwrap_or(f64::NEG_INFINITY));
    let shown: Vec<_> = impacts
        .iter()
        .filter(|i| i.onset_s >= t0 && i.onset_s <= t_end)
        .copied()
        .collect();
    let cycles = (t_end - t0) / period;
    let y_max = shown
        .iter()
        .map(|i| i.ke_lab_j.max(i.ke_rel_j))
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1e3
        * 1.35;
    let title = format!(
        "Kinetic energy of balls at collision with the top surface — {} ({} law)",
        run.label(),
        run.law()
    );
    let subtitle = format!(
        "One point per top-surface impact at its onset, last {:.0} vibration cycles ({} Hz); lab frame: ½ m v² of the ball; relative: ½ m (v − v_wall)²",
        cycles,
        style::fmt_num(c.frequency_hz)
    );
    let top = &run.loaded.summary.top;
    let mut notes = vec![];
    if let Some(v) = &run.extra.version {
        notes.push(format!(
            "DEM run by bic {v}, seed {}; sums per second over the statistics window ({} s) from summary.json",
            run.extra.seed.map(|s| s.to_string()).unwrap_or("n/a".into()),
            run.extra.window_s.map(style::fmt_num).unwrap_or("n/a".into())
        ));
    }
    let footer = Footer {
        files: vec![run.summary_file(), run.file("impacts_top.csv")],
        law: run.law().into(),
        area: run.area().into(),
        notes,
        missing: vec![],
    };
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, style::SIZE, &heading, &footer)?;
    let xd = "simulated time t, s";
    let yd = "kinetic energy at collision, mJ";
    let mut ch = ChartBuilder::on(&fr.body)
        .margin(20)
        .margin_right(40)
        .x_label_area_size(60)
        .y_label_area_size(90)
        .build_cartesian_2d(t0..t_end, 0.0..y_max)
        .plot()?;
    ch.configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_labels(9)
        .x_label_formatter(&|v| {
            let s = format!("{v:.3}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        })
        .y_label_formatter(&|v| style::fmt_num(*v))
        .house()
        .draw()
        .plot()?;
    fr.note(xd);
    fr.note(yd);
    // Cycle boundaries.
    let mut k = (t0 / period).ceil();
    while k * period <= t_end {
        let t = k * period;
        ch.draw_series(std::iter::once(PathElement::new(
            vec![(t, 0.0), (t, y_max)],
            style::GREY.mix(0.4).stroke_width(1),
        )))
        .plot()?;
        k += 1.0;
    }
    let (lab_c, rel_c) = (style::color(0), style::color(1));
    let lab = format!("lab frame ({} impacts)", style::fmt_num(shown.len() as f64));
    let rel = "relative to the wall".to_string();
    ch.draw_series(
        shown
            .iter()
            .map(|i| Circle::new((i.onset_s, i.ke_lab_j * 1e3), 3, lab_c.mix(0.7).filled())),
    )
    .plot()?
    .label(lab.clone())
    .legend(move |(x, y)| Circle::new((x + 10, y), 5, lab_c.filled()));
    ch.draw_series(
        shown.iter().map(|i| {
            TriangleMarker::new((i.onset_s, i.ke_rel_j * 1e3), 4, rel_c.mix(0.8).filled())
        }),
    )
    .plot()?
    .label(rel.clone())
    .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, rel_c.filled()));
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(style::GREY)
        .label_font(font(16.0))
        .draw()
        .plot()?;
    fr.note(lab);
    fr.note(rel);
    let lines = vec![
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
            style::fmt_num(top.impacts_per_s)
        ),
    ];
    let (bw, _) = fr.body.dim_in_pixel();
    text_box(&mut fr, &lines, (bw as i32 - 470, 30), 16.0)?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "Energy each ball brings into its impact on the top surface over the last {cycles:.0} cycles ({}), lab frame and relative to the wall, with the per-second sums the paper compares (94 J in 1 s).",
            run.label()
        ),
        texts,
        numbers: super::Table {
            header: vec!["quantity".into(), "value".into()],
            rows: vec![
                vec!["Σ KE at collision, lab frame, J/s".into(), style::fmt_num(top.ke_at_collision_lab_j_per_s)],
                vec!["Σ KE at collision, relative, J/s".into(), style::fmt_num(top.ke_at_collision_rel_j_per_s)],
                vec!["top impacts per s".into(), style::fmt_num(top.impacts_per_s)],
                vec!["impacts drawn (last cycles)".into(), shown.len().to_string()],
            ],
        },
    })
}
