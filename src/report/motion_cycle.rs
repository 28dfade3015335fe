//! `motion_cycle.png`: ball motion over the last vibration cycle (the paper's Fig. 2):
//! side views (x–z) at the 8 recorded phases, the chamber drawn where it is in the lab
//! frame so the 2 x 40 mm stroke is visible, balls to scale.

use super::inputs::{load_snapshots, Run, Snapshot};
use super::style::{
    self, font, frame, Area, Footer, Heading, LinearChart, PlotResult, GREY, LIGHT,
};
use super::{Ctx, Rendered};
use anyhow::{Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

pub const FILE: &str = "motion_cycle.png";
/// The condition drawn: the paper's headline case.
pub const D_MM: f64 = 5.0;
pub const BALLS: usize = 125;
const SIZE: (u32, u32) = (1800, 1050);

/// The run drawn: d = 5 mm, 125 balls, hertz preferred.
pub fn headline_run(ctx: &Ctx) -> Result<&Run> {
    let dem = ctx.dem()?;
    dem.find(D_MM, BALLS, &["hertz", "linear"]).with_context(|| {
        format!(
            "no DEM result for d = {D_MM} mm, {BALLS} balls (data/dem/paper-cross/hertz/d5_n125/summary.json): run `{}` to produce it",
            super::inputs::SWEEP_CMD
        )
    })
}

pub fn render(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    let run = headline_run(ctx)?;
    draw(run, out)
}

/// Draw the chart for one run.
pub fn draw(run: &Run, out: &Path) -> Result<Rendered> {
    let snaps = load_snapshots(run)?;
    let c = &run.loaded.summary.condition;
    let title = format!(
        "Ball motion over one vibration cycle — {} ({} law)",
        run.label(),
        run.law()
    );
    let subtitle = format!(
        "Side view (x–z) at {} phases of the last cycle ({} Hz, amplitude {} mm); chamber drawn at its lab position, top inner surface (substrate) in red; balls to scale, darker = nearer (smaller y)",
        snaps.len(),
        style::fmt_num(c.frequency_hz),
        style::fmt_num(c.amplitude_m * 1e3)
    );
    let notes = vec![format!(
        "DEM run by bic {}, seed {}",
        run.run().version,
        run.run().seed
    )];
    let footer = Footer {
        files: vec![run.summary_file(), run.file("snapshots.csv")],
        law: run.law().to_string(),
        area: run.area().to_string(),
        notes,
        missing: vec![],
    };
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let mut fr = frame(out, SIZE, &heading, &footer)?;
    for t in draw_phases(&fr.body, run, &snaps)? {
        fr.note(t);
    }
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "Side views of the {} balls at {} phases of the last vibration cycle, chamber at its lab position: shows whether the balls move as one group and when they hit the top surface (substrate, red).",
            run.balls(),
            snaps.len()
        ),
        texts,
        numbers: phase_table(&snaps, c.d_mm * 1e-3, run.height_m()),
        empty_panels: vec![],
    })
}

/// Draw the side views of `snaps` (with the shared lab-z axis) into `area`; returns the
/// strings drawn.
pub fn draw_phases(area: &Area, run: &Run, snaps: &[Snapshot]) -> Result<Vec<String>> {
    let (r_mm, h_mm) = (run.radius_m() * 1e3, run.height_m() * 1e3);
    let stroke_mm = stroke_mm(run, snaps);
    let scene = Scene {
        d_mm: run.loaded.summary.condition.d_mm,
        r_mm,
        h_mm,
        x_range: -(r_mm + 4.0)..(r_mm + 4.0),
        z_range: -(stroke_mm + 6.0)..(stroke_mm + h_mm + 6.0),
    };
    let (left, panels) = area.split_horizontally(115);
    let cols = snaps.len().max(1);
    let areas = panels.split_evenly((1, cols));
    draw_z_axis(&left, &scene)?;
    let mut texts = vec![String::from("lab height z, mm"), String::from("x, mm")];
    for (k, (snap, area)) in snaps.iter().zip(&areas).enumerate() {
        let (head, plot) = area.split_vertically(HEAD_H);
        texts.extend(phase_heading(&head, k, snaps.len(), snap)?);
        draw_phase(&plot, &scene, snap)?;
    }
    Ok(texts)
}

/// Height of a phase's heading above its panel, pixels.
const HEAD_H: u32 = 74;
/// Height of the x label area under the panels, pixels.
const X_AREA: u32 = 50;

/// What every phase panel shares: ball diameter, chamber radius and height, and the
/// axis ranges (x, lab z), mm.
struct Scene {
    d_mm: f64,
    r_mm: f64,
    h_mm: f64,
    x_range: std::ops::Range<f64>,
    z_range: std::ops::Range<f64>,
}

/// The shared lab-z axis on the left, level with the panels.
fn draw_z_axis(left: &Area, scene: &Scene) -> Result<()> {
    let (_, axis) = left.split_vertically(HEAD_H);
    let mut ch = ChartBuilder::on(&axis)
        .margin_left(16)
        .x_label_area_size(X_AREA)
        .y_label_area_size(96)
        .build_cartesian_2d(0.0..1.0, scene.z_range.clone())
        .plot()?;
    ch.configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_desc("lab height z, mm")
        .y_label_formatter(&|v| style::fmt_num(*v))
        .y_label_style(font(16.0))
        .axis_desc_style(font(18.0))
        .draw()
        .plot()?;
    Ok(())
}

/// A phase's heading (phase k of n, time, chamber position); returns its lines.
fn phase_heading(head: &Area, k: usize, n: usize, snap: &Snapshot) -> Result<Vec<String>> {
    let hs = font(17.0).pos(Pos::new(HPos::Center, VPos::Top));
    let w = head.dim_in_pixel().0 as i32;
    let l1 = format!("phase {}/{}", k, n);
    let l2 = format!("t = {:.4} s", snap.time_s);
    // Round first so that -0.0 prints as +0.0.
    let zr = (snap.chamber_z_m * 1e4).round() / 10.0 + 0.0;
    let l3 = format!("chamber z = {zr:+.1} mm");
    head.draw_text(&l1, &hs, (w / 2, 4)).plot()?;
    let gs = font(15.0)
        .color(&GREY)
        .pos(Pos::new(HPos::Center, VPos::Top));
    head.draw_text(&l2, &gs, (w / 2, 28)).plot()?;
    head.draw_text(&l3, &gs, (w / 2, 48)).plot()?;
    Ok(vec![l1, l2, l3])
}

/// One phase's side view: the chamber at its lab position (rest lines grey, walls
/// black, substrate red) and the balls.
fn draw_phase(plot: &Area, scene: &Scene, snap: &Snapshot) -> Result<()> {
    let (r_mm, h_mm, x_range) = (scene.r_mm, scene.h_mm, &scene.x_range);
    let mut ch = ChartBuilder::on(plot)
        .margin_right(6)
        .margin_left(6)
        .x_label_area_size(X_AREA)
        .build_cartesian_2d(x_range.clone(), scene.z_range.clone())
        .plot()?;
    ch.configure_mesh()
        .disable_x_mesh()
        .y_labels(8)
        .light_line_style(WHITE)
        .bold_line_style(LIGHT.mix(0.5))
        .x_labels(3)
        .x_desc("x, mm")
        .x_label_style(font(14.0))
        .axis_desc_style(font(16.0))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .plot()?;
    let cz = snap.chamber_z_m * 1e3;
    // Rest position of the chamber bottom and top (mid-stroke), for reference.
    for z in [0.0, h_mm] {
        ch.draw_series(std::iter::once(PathElement::new(
            vec![(x_range.start, z), (x_range.end, z)],
            GREY.mix(0.5).stroke_width(1),
        )))
        .plot()?;
    }
    // Chamber walls and bottom (black), top inner surface = substrate (red).
    ch.draw_series(std::iter::once(PathElement::new(
        vec![
            (-r_mm, cz + h_mm),
            (-r_mm, cz),
            (r_mm, cz),
            (r_mm, cz + h_mm),
        ],
        BLACK.stroke_width(3),
    )))
    .plot()?;
    ch.draw_series(std::iter::once(PathElement::new(
        vec![(-r_mm, cz + h_mm), (r_mm, cz + h_mm)],
        RED.stroke_width(4),
    )))
    .plot()?;
    draw_balls(&mut ch, scene, snap)
}

/// The balls to scale, far ones first, shaded by depth (darker = nearer), rimmed.
fn draw_balls(ch: &mut LinearChart, scene: &Scene, snap: &Snapshot) -> Result<()> {
    let (r_mm, x_range) = (scene.r_mm, &scene.x_range);
    let cz = snap.chamber_z_m * 1e3;
    // Pixel radius from the axis scale.
    let (px, _) = ch.plotting_area().get_pixel_range();
    let px_per_mm = (px.end - px.start) as f64 / (x_range.end - x_range.start);
    let rad = ((scene.d_mm / 2.0) * px_per_mm).round().max(1.0) as i32;
    let mut balls = snap.balls.clone();
    balls.sort_by(|a, b| b.1.total_cmp(&a.1));
    ch.draw_series(balls.iter().map(|&(x, y, z)| {
        let t = ((y * 1e3 / r_mm) + 1.0) / 2.0; // 0 = near, 1 = far
        let shade = RGBColor(
            (30.0 + 150.0 * t) as u8,
            (80.0 + 120.0 * t) as u8,
            (170.0 + 70.0 * t) as u8,
        );
        Circle::new((x * 1e3, z * 1e3 + cz), rad, shade.filled())
    }))
    .plot()?;
    ch.draw_series(balls.iter().map(|&(x, _, z)| {
        Circle::new((x * 1e3, z * 1e3 + cz), rad, BLACK.mix(0.6).stroke_width(1))
    }))
    .plot()?;
    Ok(())
}

/// The chamber's largest lab displacement over the snapshots (at least the amplitude), mm.
fn stroke_mm(run: &Run, snaps: &[Snapshot]) -> f64 {
    snaps
        .iter()
        .map(|s| s.chamber_z_m.abs())
        .fold(run.loaded.summary.condition.amplitude_m, f64::max)
        * 1e3
}

/// The numbers of the phases: time, chamber position, the bed's mean and highest ball
/// height above the chamber bottom, and how many balls touch the top surface (ball top
/// within 1 % of d of it).
pub fn phase_table(snaps: &[super::inputs::Snapshot], d_m: f64, height_m: f64) -> super::Table {
    let mut t = super::Table::new(&[
        "phase",
        "t, s",
        "chamber z, mm",
        "mean ball height, mm",
        "highest ball top, mm",
        "balls at the top surface",
    ]);
    let n = snaps.len();
    for (k, s) in snaps.iter().enumerate() {
        let m = s.balls.len().max(1) as f64;
        let mean = s.balls.iter().map(|b| b.2).sum::<f64>() / m;
        let top = s
            .balls
            .iter()
            .map(|b| b.2 + 0.5 * d_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let at_top = s
            .balls
            .iter()
            .filter(|b| b.2 + 0.5 * d_m >= height_m - 0.01 * d_m)
            .count();
        let zr = (s.chamber_z_m * 1e4).round() / 10.0 + 0.0;
        t.rows.push(vec![
            format!("{k}/{n}"),
            format!("{:.4}", s.time_s),
            format!("{zr:+.1}"),
            format!("{:.1}", mean * 1e3),
            format!("{:.1}", top * 1e3),
            at_top.to_string(),
        ]);
    }
    t
}
