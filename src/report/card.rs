//! `reports/cards/d<d>_n<balls>.png` (`bic report --card --d 5 --balls 125`): one page for
//! one condition, to hand on: the ball motion over one cycle, the kinetic energy at
//! collision and the per-impact peak stress on the substrate (seeds pooled, band = their
//! range), where the substrate is hit (impact density map), and the predicted adhesion
//! with its interval and the ISO 13779-2 verdict exactly as `bic predict` gives it
//! (ILLUSTRATIVE banner whenever the model is).
//!
//! Drawn from the design's runs of the condition (`data/dem/design/<law>/<row>/`, every
//! seed with a complete run), else from the first folder of [`RUN_DIRS`] holding a
//! complete run of it; otherwise refused with the `bic simulate` command that makes one.

use super::hist_panel::{self, Axes, Line};
use super::inputs::{self, load_histogram, load_snapshots, Run};
use super::style::{self, font, frame, Area, Footer, Heading, PlotResult};
use super::{ke_at_collision, motion_cycle, stress_distribution, substrate_map, Ctx, Rendered};
use crate::adhesion::Prediction;
use crate::process::condition::{Amount, Condition};
use crate::process::impact_histogram::{self, ImpactHistogram};
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Folder of the cards under the report folder.
pub const DIR: &str = "cards";
/// Where a card's runs are looked for, in order: the decision design, runs made for a
/// card, the substrate-map run, the paper's cross.
pub const RUN_DIRS: [&str; 4] = [
    inputs::DESIGN_DIR,
    "data/dem/card",
    inputs::SUBSTRATE_DIR,
    inputs::DEM_DIR,
];
/// The files a run needs for a card, beside `summary.json`.
pub const RUN_FILES: [&str; 3] = ["snapshots.csv", impact_histogram::FILE, "substrate_map.csv"];
const SIZE: (u32, u32) = (2400, 1650);

/// The card's file name: `d5_n125.png`.
pub fn file_name(d_mm: f64, balls: usize) -> String {
    format!("d{d_mm}_n{balls}.png")
}

/// (d in mm, balls) of a card's file name, if it is one.
pub fn parse_name(name: &str) -> Option<(f64, usize)> {
    let stem = name.strip_suffix(".png")?.strip_prefix('d')?;
    let (d, n) = stem.split_once("_n")?;
    Some((d.parse().ok()?, n.parse().ok()?))
}

/// The `bic simulate` command that makes a run the card can be drawn from.
pub fn simulate_cmd(d_mm: f64, balls: usize, law: &str) -> String {
    let law_flag = if law == "hertz" {
        String::new()
    } else {
        format!(" --law {law}")
    };
    format!("bic simulate --d {d_mm} --balls {balls}{law_flag} --out data/dem/card/{law}/d{d_mm}_n{balls}")
}

/// What a run lacks for a card (empty: complete).
fn lacking(root: &Path, r: &Run) -> Vec<String> {
    let mut v: Vec<String> = RUN_FILES
        .iter()
        .filter(|f| !r.dir.join(f).is_file())
        .map(|f| f.to_string())
        .collect();
    if v.is_empty() {
        if let Err(e) = inputs::load_substrate(root, &r.rel, "bic simulate") {
            v.push(format!("a readable substrate map ({e:#})"));
        }
    }
    v
}

/// The runs of the condition a card is drawn from: the complete runs of the first
/// folder of [`RUN_DIRS`] that has any (sorted by seed); else an error naming what the
/// candidates lack and the command that makes one.
pub fn card_runs(root: &Path, c: &Condition, law: &str, area: &str) -> Result<Vec<Run>> {
    let (d_mm, balls) = (c.diameter_m * 1e3, c.balls);
    let mut reasons = vec![];
    for dir in RUN_DIRS {
        if !root.join(dir).is_dir() {
            continue;
        }
        let runs = match inputs::load_runs(root, dir) {
            Ok(r) => r,
            Err(e) => {
                reasons.push(format!("{dir}: {e:#}"));
                continue;
            }
        };
        let mut complete: Vec<Run> = vec![];
        for r in runs.into_iter().filter(|r| {
            r.law() == law
                && r.area() == area
                && r.balls() == balls
                && (r.d_mm() - d_mm).abs() < 1e-9
        }) {
            let l = lacking(root, &r);
            if l.is_empty() {
                complete.push(r);
            } else {
                reasons.push(format!("{} lacks {}", r.rel, l.join(", ")));
            }
        }
        if !complete.is_empty() {
            complete.sort_by_key(|r| (r.run().seed, r.rel.clone()));
            complete.dedup_by_key(|r| r.run().seed);
            return Ok(complete);
        }
    }
    let why = if reasons.is_empty() {
        format!("no run of it under {}", RUN_DIRS.join(", "))
    } else {
        reasons.join("; ")
    };
    bail!(
        "no complete run for d = {d_mm} mm, {balls} balls ({law} law, {area} area) to draw the card from ({why}); run `{}` (then commit its summary.json, {}) and draw the card again",
        simulate_cmd(d_mm, balls, law),
        RUN_FILES.join(", ")
    )
}

/// The card for a condition (d in mm and an amount, as `bic simulate` takes them) into
/// `out_dir/d<d>_n<balls>.png`.
pub fn render(root: &Path, out_dir: &Path, d_mm: f64, amount: Amount) -> Result<Rendered> {
    style::ensure_font()?;
    let c = crate::adhesion::predict::paper_condition(d_mm * 1e-3, amount)?;
    crate::process::feasibility::require(&c)?;
    let ctx = Ctx::new(root);
    let model = ctx.model()?;
    let surface = ctx.surface()?;
    let (law, area) = (model.dem.law.as_str(), model.dem.area_definition.as_str());
    let runs = card_runs(root, &c, law, area)?;
    let p = crate::adhesion::predict(&c, model, &surface.index()?).with_context(|| {
        format!(
            "no adhesion prediction for the card (bic predict --d {d_mm} --balls {})",
            c.balls
        )
    })?;
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let out = out_dir.join(file_name(d_mm, c.balls));
    draw(root, &runs, &p, d_mm, &out)
}

/// The card of one run folder (`bic report --card --run DIR`, e.g. a `bic simulate
/// --out` folder anywhere) into `out_dir/d<d>_n<balls>.png`: its motion, stresses and
/// map, and the adhesion predicted from its own summary with the models of `models`
/// (default: the shipped ones built into bic).
pub fn render_run(run_dir: &Path, out_dir: &Path, models: Option<&Path>) -> Result<Rendered> {
    style::ensure_font()?;
    if !run_dir.join("summary.json").is_file() {
        bail!(
            "{}: no summary.json: not a finished bic run folder (bic simulate --out DIR writes one; an interrupted run resumes with bic simulate --resume DIR)",
            run_dir.display()
        );
    }
    let root = run_dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = run_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .context("--run: give a run folder, not a root")?;
    let runs: Vec<Run> = inputs::load_runs(root, &name)?
        .into_iter()
        .filter(|r| r.dir == root.join(&name))
        .collect();
    let Some(run) = runs.first() else {
        bail!(
            "{}: its summary.json is not a bic run summary",
            run_dir.display()
        );
    };
    let l = lacking(root, run);
    if !l.is_empty() {
        bail!(
            "{} lacks {} for a card: run it again with this bic (bic simulate writes them)",
            run_dir.display(),
            l.join(", ")
        );
    }
    let (model, _, _) = crate::adhesion::load_models(models)?;
    let p = crate::adhesion::predict_from_summary(&run.loaded.summary, None, &model)
        .with_context(|| format!("no adhesion prediction from {}", run_dir.display()))?;
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let (d_mm, balls) = (run.d_mm(), run.balls());
    draw(
        root,
        &runs[..1],
        &p,
        d_mm,
        &out_dir.join(file_name(d_mm, balls)),
    )
}

/// Redraw every card already in `out/cards/` (named `d<d>_n<balls>.png`), sorted.
pub fn redraw_existing(root: &Path, out: &Path) -> Vec<(PathBuf, Result<Rendered>)> {
    let dir = out.join(DIR);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| parse_name(n).is_some())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
        .into_iter()
        .map(|n| {
            let (d, balls) = parse_name(&n).expect("filtered");
            (dir.join(&n), render(root, &dir, d, Amount::Balls(balls)))
        })
        .collect()
}

/// The card of `runs` (the first for motion and map) with the prediction `p`.
fn draw(root: &Path, runs: &[Run], p: &Prediction, d_mm: f64, out: &Path) -> Result<Rendered> {
    let first = &runs[0];
    let hists: Vec<ImpactHistogram> = runs.iter().map(load_histogram).collect::<Result<_>>()?;
    let snaps = load_snapshots(first)?;
    let sub = inputs::load_substrate(
        root,
        &first.rel,
        &simulate_cmd(d_mm, first.balls(), first.law()),
    )?;
    let law = first.law();
    let seeds: Vec<String> = runs.iter().map(|r| r.run().seed.to_string()).collect();
    let illustrative = p.data_is_illustrative;
    let title = format!("Condition card — {} ({law} law)", first.label());
    let subtitle = format!(
        "What the balls do, how hard and where they hit the substrate (top inner surface), and the adhesion to expect: DEM run{} of this condition (seed{} {}) and `bic predict --d {} --balls {}`",
        if runs.len() > 1 { "s" } else { "" },
        if runs.len() > 1 { "s" } else { "" },
        seeds.join(", "),
        style::fmt_num(d_mm),
        first.balls()
    );
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative,
    };
    let mut fr = frame(out, SIZE, &heading, &footer(runs, p, &seeds))?;
    let (bw, bh) = fr.body.dim_in_pixel();
    let (top, bottom) = fr.body.split_vertically(bh * 47 / 100);
    let (motion, map) = top.split_horizontally(bw * 64 / 100);
    let cells = bottom.split_evenly((1, 4));
    let mut texts = vec![];
    // Ball motion.
    let m_cap = "Ball motion over one vibration cycle (side view, chamber at its lab position)";
    texts.push(m_cap.to_string());
    texts.extend(motion_cycle::draw_phases(
        &cap(&motion, m_cap)?,
        first,
        &snaps,
    )?);
    // Substrate map.
    let s_cap = format!(
        "Where the substrate is hit (CV {} over the bins)",
        style::fmt_num(sub.summary.map.uniformity_cv)
    );
    texts.push(s_cap.clone());
    texts.extend(substrate_map::draw_density(&cap(&map, &s_cap)?, &sub)?);
    texts.extend(draw_ke_panel(&cells[0], first, &hists)?);
    let (stress_texts, share_1000) = draw_stress_panel(&cells[1], runs, &hists)?;
    texts.extend(stress_texts);
    texts.extend(coverage_panel(&cells[2], &sub, p)?);
    texts.extend(adhesion_panel(&cells[3], p)?);
    for t in texts {
        fr.note(t);
    }
    let fr_texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "One page for {} ({law} law): ball motion, KE at collision, per-impact peak stress, substrate impact map and the predicted adhesion with its interval and the ISO 13779-2 verdict{}.",
            first.label(),
            if illustrative { " (ILLUSTRATIVE model)" } else { "" }
        ),
        texts: fr_texts,
        numbers: numbers(&seeds, &hists, first, share_1000, &sub, p),
        empty_panels: vec![],
    })
}

/// The provenance footer: every seed's summary and histogram, the first run's snapshots
/// and map, the model and surface; the condition, the DEM runs and the prediction.
fn footer(runs: &[Run], p: &Prediction, seeds: &[String]) -> Footer {
    let first = &runs[0];
    let law = first.law();
    let mut files = vec![];
    for r in runs {
        files.push(r.summary_file());
        files.push(r.file(impact_histogram::FILE));
    }
    files.push(first.file("snapshots.csv"));
    files.push(first.file("substrate_map.csv"));
    files.push(crate::adhesion::DEFAULT_MODEL_PATH.into());
    files.push(crate::adhesion::DEFAULT_SURFACE_PATH.into());
    let cond = &p.condition;
    let x = first.run();
    let notes = vec![
        format!(
            "Condition: d = {} mm, {} balls ({} g), ff = {:.1} % ({}), chamber {} × {} mm, vibration {} mm at {} Hz",
            style::fmt_num(cond.d_mm),
            cond.balls,
            style::fmt_num(cond.mass_g),
            cond.ff * 100.0,
            "bic convention",
            style::fmt_num(first.radius_m() * 2e3),
            style::fmt_num(first.height_m() * 1e3),
            style::fmt_num(cond.amplitude_m * 1e3),
            style::fmt_num(cond.frequency_hz)
        ),
        format!(
            "DEM: {law} law, area definition {}, seed{} {}, bic {}, {} steps per contact, statistics over the last {} s of {} s of vibration; motion and map from seed {}",
            first.area(),
            if runs.len() > 1 { "s" } else { "" },
            seeds.join(", "),
            x.version,
            style::fmt_num(x.steps_per_contact),
            style::fmt_num(x.window_s),
            style::fmt_num(x.vibration_s),
            seeds[0]
        ),
        format!(
            "Adhesion: model {} ({}), DEM surface {} ({}){}",
            &p.model[..12.min(p.model.len())],
            p.test_method,
            if p.dem.at_node == Some(true) { "at a simulated node" } else { "interpolated between nodes" },
            p.dem.law,
            if p.data_is_illustrative {
                "; ILLUSTRATIVE: fitted to generated, not measured, adhesion data"
            } else {
                ""
            }
        ),
    ];
    Footer {
        files,
        law: law.into(),
        area: first.area().into(),
        notes,
        missing: vec![],
    }
}

/// The KE-at-collision panel (lab and relative, seeds pooled) with the per-second sums
/// in its caption; returns the strings drawn.
fn draw_ke_panel(cell: &Area, first: &Run, hists: &[ImpactHistogram]) -> Result<Vec<String>> {
    let hrefs: Vec<&ImpactHistogram> = hists.iter().collect();
    let (ke_range, ke_lines) = ke_at_collision::lines(&hrefs);
    let top_s = &first.loaded.summary.top;
    let ke_cap = format!(
        "KE at collision (Σ {} J/s lab, {} J/s relative)",
        style::fmt_num(top_s.ke_at_collision_lab_j_per_s),
        style::fmt_num(top_s.ke_at_collision_rel_j_per_s)
    );
    hist_panel::draw(
        cell,
        &Axes {
            caption: &ke_cap,
            range: ke_range,
            y_max: hist_panel::y_max(&ke_lines),
            x_desc: ke_at_collision::X_DESC,
            y_desc: ke_at_collision::Y_DESC,
            refs: &[],
            x_tick: hist_panel::sci_tick,
            caption_size: 20.0,
            legend_size: 14.0,
        },
        &ke_lines,
    )
}

/// The per-impact peak stress panel (seeds pooled, band = their range, the paper's
/// values dashed); returns the strings drawn and the share of impacts ≥ 1,000 MPa (%).
fn draw_stress_panel(
    cell: &Area,
    runs: &[Run],
    hists: &[ImpactHistogram],
) -> Result<(Vec<String>, f64)> {
    let first = &runs[0];
    let q = impact_histogram::stress_quantity(first.area()).context("unknown area definition")?;
    let rows: Vec<_> = hists.iter().map(|h| h.of(q.name)).collect();
    let floor_k = (stress_distribution::FLOOR_MPA.log10() * 10.0).round() as i32;
    let range =
        hist_panel::Range::covering(&rows, floor_k, stress_distribution::PAPER_MPA[1] * 1.05);
    let (shares, band) = hist_panel::pooled(&range, &rows);
    let n: u64 = hists.iter().map(|h| h.impacts).sum();
    let line = Line {
        label: format!(
            "{} (n = {}{})",
            first.label(),
            style::fmt_num(n as f64),
            if runs.len() > 1 {
                format!(", {} seeds, band: their range", runs.len())
            } else {
                String::new()
            }
        ),
        colour: style::law_color(first.law()),
        dashed: false,
        shares,
        band,
    };
    let share_1000 = hist_panel::share_at_least(&stress_distribution::pool(&rows), 30);
    let st_cap = format!("Per-impact peak stress ({share_1000:.1} % ≥ 1,000 MPa)");
    let texts = hist_panel::draw(
        cell,
        &Axes {
            caption: &st_cap,
            range,
            y_max: hist_panel::y_max([&line]),
            x_desc: "per-impact peak contact stress, MPa (log scale)",
            y_desc: "share of impacts per bin, %",
            refs: &stress_distribution::PAPER_MPA,
            x_tick: style::fmt_log_tick,
            caption_size: 20.0,
            legend_size: 14.0,
        },
        std::slice::from_ref(&line),
    )?;
    Ok((texts, share_1000))
}

/// The README table: seeds, impacts, KE sums, high-stress share, uniformity, the
/// predicted adhesion and its ISO 13779-2 verdict.
fn numbers(
    seeds: &[String],
    hists: &[ImpactHistogram],
    first: &Run,
    share_1000: f64,
    sub: &inputs::Substrate,
    p: &Prediction,
) -> super::Table {
    let n: u64 = hists.iter().map(|h| h.impacts).sum();
    let top_s = &first.loaded.summary.top;
    let (lo, mean, hi) = p.bounds();
    let unit = p.interval_parts.unit.clone();
    let tag = if p.data_is_illustrative {
        " (ILLUSTRATIVE, NOT MEASURED)"
    } else {
        ""
    };
    let row = |k: &str, v: String| vec![k.to_string(), v];
    super::Table {
        header: vec!["quantity".into(), "value".into()],
        rows: vec![
            row("seeds", seeds.join(", ")),
            row(
                "impacts in the window (all seeds)",
                style::fmt_num(n as f64),
            ),
            row(
                "Σ KE at collision, lab / relative, J/s",
                format!(
                    "{} / {}",
                    style::fmt_num(top_s.ke_at_collision_lab_j_per_s),
                    style::fmt_num(top_s.ke_at_collision_rel_j_per_s)
                ),
            ),
            row("impacts ≥ 1,000 MPa, %", format!("{share_1000:.1}")),
            row(
                "uniformity CV (bins)",
                style::fmt_num(sub.summary.map.uniformity_cv),
            ),
            row(
                &format!("predicted adhesion, {unit}{tag}"),
                format!(
                    "{} [{}, {}]",
                    style::fmt_num(mean),
                    style::fmt_num(lo),
                    style::fmt_num(hi)
                ),
            ),
            row("ISO 13779-2 (≥ 15 MPa)", verdict(p)),
        ],
    }
}

/// Draw a caption at the top of `a`; the area below it.
fn cap<'a>(a: &Area<'a>, s: &str) -> Result<Area<'a>> {
    let st = font(22.0).pos(Pos::new(HPos::Center, VPos::Top));
    a.draw_text(s, &st, (a.dim_in_pixel().0 as i32 / 2, 2))
        .plot()?;
    Ok(a.split_vertically(30).1)
}

/// The ISO 13779-2 verdict as `bic predict` words it.
pub fn verdict(p: &Prediction) -> String {
    let w = |b: Option<bool>| match b {
        Some(true) => "passes",
        Some(false) => "fails",
        None => "n/a",
    };
    format!(
        "mean {}; lower bound {}",
        w(p.passes_iso_13779_15mpa),
        w(p.lower_bound_passes_iso_13779_15mpa)
    )
}

/// The predicted adhesion: the interval as a bar with the mean, the 15 MPa line, and the
/// numbers and verdict in words.
/// Coverage of the substrate against treatment time: the run's map (Avrami / Kirk
/// model over its bins' rates, process::substrate), the required share, the treatment
/// time `recommend` assumes, and the surrogate's coverage time with its 95 % interval.
fn coverage_panel(area: &Area, sub: &inputs::Substrate, p: &Prediction) -> Result<Vec<String>> {
    let ct = &sub.summary.map.coverage_time_s;
    let cap_text = format!(
        "Coverage vs treatment time (>= {} impacts above {} MPa)",
        ct.k_impacts,
        style::fmt_num(ct.stress_threshold_mpa)
    );
    let plot = cap(area, &cap_text)?;
    let mut texts = vec![cap_text];
    let mu: Option<Vec<f64>> = sub.bins.iter().map(|b| b.coverage_rate_per_s).collect();
    let Some(mu) = mu else {
        let t = "this run's map has no coverage rates (made before the coverage time): rerun `bic simulate`".to_string();
        plot.draw_text(&t, &font(15.0), (10, 40)).plot()?;
        texts.push(t);
        return Ok(texts);
    };
    let treat = crate::adhesion::predict::DEFAULT_TREATMENT_S;
    let (t0, t1) = (0.5f64, treat * 6.0);
    let n = 120;
    let curve: Vec<(f64, f64)> = (0..=n)
        .map(|i| {
            let t = (t0.ln() + (t1.ln() - t0.ln()) * i as f64 / n as f64).exp();
            (
                t,
                100.0 * crate::process::substrate::covered_share(&mu, ct.k_impacts, t),
            )
        })
        .collect();
    let xd = "treatment time, s (log)";
    let yd = "disc covered, %";
    let mut ch = ChartBuilder::on(&plot)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((t0..t1).log_scale(), 0.0..100.0)
        .plot()?;
    ch.configure_mesh()
        .disable_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(14.0))
        .axis_desc_style(font(15.0))
        .draw()
        .plot()?;
    texts.push(xd.into());
    texts.push(yd.into());
    ch.draw_series(LineSeries::new(curve, style::color(0).stroke_width(3)))
        .plot()?;
    let share = 100.0 * ct.area_share;
    ch.draw_series(DashedLineSeries::new(
        vec![(t0, share), (t1, share)],
        6,
        5,
        BLACK.stroke_width(1),
    ))
    .plot()?;
    ch.draw_series(DashedLineSeries::new(
        vec![(treat, 0.0), (treat, 100.0)],
        6,
        5,
        style::BANNER_RED.stroke_width(2),
    ))
    .plot()?;
    let mut lines = vec![
        format!("blue: this run's map; dashed: {share:.0} % required"),
        format!(
            "red: treatment time {:.0} min (recommend's default)",
            treat / 60.0
        ),
    ];
    if let Some(c) = p.coverage_time_s {
        if let (Some(v), Some(lo), Some(hi)) = (c.value, c.lower, c.upper) {
            ch.draw_series(std::iter::once(PathElement::new(
                vec![(lo.max(t0), share), (hi.min(t1), share)],
                BLACK.stroke_width(4),
            )))
            .plot()?;
            lines.push(format!(
                "bar: surrogate {} s [{}, {}] (95 %)",
                style::fmt_num(v),
                style::fmt_num(lo),
                style::fmt_num(hi)
            ));
        } else {
            lines.push(format!(
                "surrogate: never covers {share:.0} % (ever covered {})",
                c.attainable_share
                    .map_or("?".into(), |a| format!("{:.0} %", a * 100.0))
            ));
        }
    }
    // Below the curve's knee, right of it: the curve rises at the left.
    let (w, h) = plot.dim_in_pixel();
    let st = font(14.0);
    for (k, l) in lines.iter().enumerate() {
        plot.draw_text(
            l,
            &st,
            (w as i32 * 40 / 100, h as i32 * 58 / 100 + 19 * k as i32),
        )
        .plot()?;
    }
    texts.extend(lines);
    Ok(texts)
}

fn adhesion_panel(area: &Area, p: &Prediction) -> Result<Vec<String>> {
    let (_, h) = area.dim_in_pixel();
    let (plot, words) = area.split_vertically(h * 45 / 100);
    let mut texts = draw_interval(&plot, p)?;
    let lines = interval_words(p);
    let red = style::BANNER_RED;
    let st = font(17.0);
    for (k, l) in lines.iter().enumerate() {
        let s = if k == 2 || (p.data_is_illustrative && k == lines.len() - 1) {
            st.clone().color(&red)
        } else {
            st.clone()
        };
        words.draw_text(l, &s, (24, 10 + 30 * k as i32)).plot()?;
    }
    texts.extend(lines);
    Ok(texts)
}

/// The interval bar with the mean and, in MPa, the 15 MPa line on an adhesion axis;
/// returns the strings drawn (caption, axis).
fn draw_interval(plot: &Area, p: &Prediction) -> Result<Vec<String>> {
    let (lo, mean, hi) = p.bounds();
    let unit = p.interval_parts.unit.clone();
    let iso = crate::consts::ISO_13779_ADHESION_PA / 1e6;
    let caption = "Predicted coating adhesion (bic predict)";
    let x1 = hi.max(iso) * 1.25;
    let x0 = lo.min(0.0);
    let mut ch = ChartBuilder::on(plot)
        .margin(16)
        .margin_right(40)
        .caption(caption, font(20.0))
        .x_label_area_size(56)
        .y_label_area_size(20)
        .build_cartesian_2d(x0..x1, 0.0..1.0)
        .plot()?;
    let xd = format!("adhesion, {unit}");
    ch.configure_mesh()
        .disable_y_axis()
        .disable_mesh()
        .x_desc(xd.as_str())
        .x_label_formatter(&|v| style::fmt_num(*v))
        .label_style(font(15.0))
        .axis_desc_style(font(16.0))
        .draw()
        .plot()?;
    let c = style::law_color(&p.dem.law);
    ch.draw_series(std::iter::once(Rectangle::new(
        [(lo, 0.38), (hi, 0.62)],
        c.mix(0.3).filled(),
    )))
    .plot()?;
    ch.draw_series(std::iter::once(Rectangle::new(
        [(lo, 0.38), (hi, 0.62)],
        c.stroke_width(2),
    )))
    .plot()?;
    ch.draw_series(std::iter::once(PathElement::new(
        vec![(mean, 0.3), (mean, 0.7)],
        BLACK.stroke_width(4),
    )))
    .plot()?;
    if unit == "MPa" {
        ch.draw_series(DashedLineSeries::new(
            vec![(iso, 0.05), (iso, 0.95)],
            8,
            6,
            style::BANNER_RED.stroke_width(3),
        ))
        .plot()?;
    }
    Ok(vec![caption.to_string(), xd])
}

/// The prediction in words: value and interval, the half-widths, the verdict, the test
/// method, and the illustrative warning when the model is.
fn interval_words(p: &Prediction) -> Vec<String> {
    let (lo, mean, hi) = p.bounds();
    let unit = p.interval_parts.unit.clone();
    let ip = &p.interval_parts;
    let mut lines = vec![
        format!(
            "{} {unit}, {:.0} % interval {} – {} {unit}",
            style::fmt_num(mean),
            ip.level * 100.0,
            style::fmt_num(lo),
            style::fmt_num(hi)
        ),
        format!(
            "half-widths: regression {}, seed spread {}, interpolation {}",
            style::fmt_num(ip.regression_half_width),
            style::fmt_num(ip.seed_half_width),
            style::fmt_num(ip.interpolation_half_width)
        ),
        format!("ISO 13779-2 (≥ 15 MPa, red dashed): {}", verdict(p)),
        format!("test: {}", p.test_method),
    ];
    if p.data_is_illustrative {
        lines.push(format!(
            "{}: model fitted to generated adhesion data",
            crate::adhesion::ILLUSTRATIVE_BANNER
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        assert_eq!(file_name(5.0, 125), "d5_n125.png");
        assert_eq!(file_name(2.5, 40), "d2.5_n40.png");
        assert_eq!(parse_name("d2.5_n40.png"), Some((2.5, 40)));
        assert_eq!(parse_name("README.md"), None);
        assert_eq!(parse_name("d5_nx.png"), None);
    }
}
