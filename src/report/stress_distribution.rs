//! `stress_distribution_ff.png` and `stress_distribution_d.png`: distribution of the
//! per-impact peak contact stress on the top surface, one line per condition (share of
//! impacts per 1/10-decade bin on a log stress axis), one panel per contact law, from
//! each run's compact `impact_histogram_top.csv` with its headline area definition;
//! several seeds of a condition are pooled and their range drawn as a band.

use super::hist_panel::{self, Axes, Line, Range};
use super::inputs::{self, load_histogram, series_gaps, Dem, Run, SeriesKind};
use super::style::{self, frame, Footer, Frame, Heading};
use super::{Ctx, Rendered, Table};
use crate::process::impact_histogram::{self, ImpactHistogram, Slot, BINS_PER_DECADE};
use anyhow::{bail, Result};
use std::path::Path;

pub const FILE_FF: &str = "stress_distribution_ff.png";
pub const FILE_D: &str = "stress_distribution_d.png";
/// Lowest lower end of the stress axis, MPa; the axis starts at the decade of the
/// smallest 1st percentile of the conditions, and impacts below it go to the first bin.
pub const FLOOR_MPA: f64 = 1.0;
/// The paper's 5 mm / 19 % mean and maximum, MPa (dashed verticals; the axis reaches the
/// decade above the maximum).
pub const PAPER_MPA: [f64; 2] = [4300.0, 14000.0];

pub fn render_ff(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::Ff, out)
}

pub fn render_d(ctx: &Ctx, out: &Path) -> Result<Rendered> {
    draw(ctx, SeriesKind::D, out)
}

/// One condition of a series: its seeds' runs with their histograms (headline area).
pub struct Group<'a> {
    pub law: String,
    pub runs: Vec<(&'a Run, ImpactHistogram)>,
}

impl Group<'_> {
    pub fn first(&self) -> &Run {
        self.runs[0].0
    }
    /// The per-impact peak stress rows of each seed.
    pub fn stress_rows(&self) -> Vec<&[(Slot, u64)]> {
        self.runs
            .iter()
            .map(|(r, h)| {
                let q = impact_histogram::stress_quantity(r.area()).map_or("", |q| q.name);
                h.of(q)
            })
            .collect()
    }
    pub fn impacts(&self) -> u64 {
        self.runs.iter().map(|r| r.1.impacts).sum()
    }
    pub fn seeds(&self) -> Vec<u64> {
        self.runs.iter().map(|r| r.0.run().seed).collect()
    }
}

/// The runs with histograms of one series and law: for each condition of the paper's
/// cross, its run when it has a histogram, else a run of the same law, condition and
/// seed under [`inputs::EXTRA_HIST_DIRS`] that has one, plus further seeds from those
/// folders; conditions with none are returned as missing files. A histogram that cannot
/// be read (bins not the charts', malformed) is an error.
pub fn groups<'a>(cross: &[&'a Run], extra: &'a [Run]) -> Result<(Vec<Group<'a>>, Vec<String>)> {
    let (mut out, mut missing) = (vec![], vec![]);
    let has = |r: &Run| r.dir.join(impact_histogram::FILE).is_file();
    for run in cross {
        let same = |r: &&Run| {
            r.law() == run.law() && r.balls() == run.balls() && (r.d_mm() - run.d_mm()).abs() < 1e-9
        };
        let mut runs: Vec<(&Run, ImpactHistogram)> = vec![];
        if has(run) {
            runs.push((run, load_histogram(run)?));
        }
        for r in extra.iter().filter(same).filter(|r| has(r)) {
            if !runs.iter().any(|(x, _)| x.run().seed == r.run().seed) {
                runs.push((r, load_histogram(r)?));
            }
        }
        if runs.is_empty() {
            missing.push(run.file(impact_histogram::FILE));
            continue;
        }
        runs.sort_by_key(|(r, _)| (r.run().seed, r.rel.clone()));
        out.push(Group {
            law: run.law().to_string(),
            runs,
        });
    }
    Ok((out, missing))
}

/// Label of a group: condition, impacts and seeds.
pub fn group_label(g: &Group) -> String {
    let seeds = g.seeds();
    let s = if seeds.len() > 1 {
        format!(
            "{} seeds (band: their range), n = {}",
            seeds.len(),
            style::fmt_num(g.impacts() as f64)
        )
    } else {
        format!("n = {}", style::fmt_num(g.impacts() as f64))
    };
    format!("{} ({s})", g.first().label())
}

/// The chart of one series: one panel per law, one line per condition.
fn draw(ctx: &Ctx, kind: SeriesKind, out: &Path) -> Result<Rendered> {
    let dem = ctx.dem()?;
    let laws = laws_on(dem, kind)?;
    let extra = extra_runs(&ctx.root)?;
    let gaps = series_gaps(&ctx.root, dem, kind);
    let mut missing = gaps.missing.clone();
    let mut per_law: Vec<(String, Vec<Group>)> = vec![];
    for law in &laws {
        let (g, m) = groups(&dem.series(kind, law), &extra)?;
        missing.extend(m);
        per_law.push((law.clone(), g));
    }
    let range = stress_range(&per_law, kind, &missing)?;
    let keys = condition_keys(&per_law, kind);
    let panels = panel_lines(&per_law, &range, &keys);
    let empty_panels = panels
        .iter()
        .filter(|(_, lines)| lines.is_empty())
        .map(|(law, _)| format!("{law} law"))
        .collect();
    let title = format!(
        "Per-impact peak contact stress on the top surface — {}",
        series_title(kind)
    );
    let subtitle = format!(
        "Share of the top-surface impacts of the statistics window per 1/{BINS_PER_DECADE}-decade stress bin (impacts below {} MPa in the first bin); stress = peak over each impact of normal force / instant contact area; one panel per contact law; several seeds pooled, band = their range",
        style::fmt_num(range.lo())
    );
    let heading = Heading {
        title: &title,
        subtitle: &subtitle,
        illustrative: false,
    };
    let footer = footer(&per_law, &laws, gaps.note(), missing);
    let mut fr = frame(out, style::SIZE, &heading, &footer)?;
    draw_panels(&mut fr, &panels, range)?;
    let texts = fr.finish()?;
    Ok(Rendered {
        file: out.to_path_buf(),
        title,
        explanation: format!(
            "How the per-impact peak stress on the substrate is distributed for each condition of the {}, on a log stress axis, one panel per contact law (from each run's compact impact_histogram_top.csv; several seeds pooled, band = their range).",
            series_words(kind)
        ),
        texts,
        numbers: numbers(&per_law),
        empty_panels,
    })
}

/// The laws with runs on the series (an error naming the sweep when none has).
fn laws_on(dem: &Dem, kind: SeriesKind) -> Result<Vec<String>> {
    let laws: Vec<String> = dem
        .laws()
        .into_iter()
        .filter(|l| !dem.series(kind, l).is_empty())
        .collect();
    if laws.is_empty() {
        bail!(
            "no DEM result on the {} under data/dem: run `{}`",
            series_words(kind),
            inputs::SWEEP_CMD
        );
    }
    Ok(laws)
}

/// The runs under [`inputs::EXTRA_HIST_DIRS`] (folders that exist).
fn extra_runs(root: &Path) -> Result<Vec<Run>> {
    let mut extra = vec![];
    for d in inputs::EXTRA_HIST_DIRS {
        if root.join(d).is_dir() {
            extra.extend(inputs::load_runs(root, d)?);
        }
    }
    Ok(extra)
}

/// The chart's stress bins: from the decade of the smallest 1st percentile (at least
/// [`FLOOR_MPA`]) past the paper's maximum; an error when no condition has a histogram.
fn stress_range(
    per_law: &[(String, Vec<Group>)],
    kind: SeriesKind,
    missing: &[String],
) -> Result<Range> {
    let all_rows: Vec<&[(Slot, u64)]> = per_law
        .iter()
        .flat_map(|(_, gs)| gs.iter().flat_map(|g| g.stress_rows()))
        .collect();
    if all_rows.is_empty() {
        bail!(
            "no impact histogram on the {} (e.g. {}): run `{}`",
            series_words(kind),
            missing.last().cloned().unwrap_or_default(),
            inputs::SWEEP_CMD
        );
    }
    let floor_k = (FLOOR_MPA.log10() * BINS_PER_DECADE as f64).round() as i32;
    Ok(Range::covering(&all_rows, floor_k, PAPER_MPA[1] * 1.05))
}

/// The conditions (d, balls) of every panel in the series' order: one colour each,
/// the same across the panels.
fn condition_keys(per_law: &[(String, Vec<Group>)], kind: SeriesKind) -> Vec<(f64, usize)> {
    let mut keys: Vec<(f64, usize)> = per_law
        .iter()
        .flat_map(|(_, gs)| gs.iter().map(|g| (g.first().d_mm(), g.first().balls())))
        .collect();
    keys.sort_by(|a, b| match kind {
        SeriesKind::Ff => a.1.cmp(&b.1).then(a.0.total_cmp(&b.0)),
        SeriesKind::D => a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)),
    });
    keys.dedup();
    keys
}

/// Each law's lines, one per condition (pooled shares, seed band), coloured by `keys`.
fn panel_lines(
    per_law: &[(String, Vec<Group>)],
    range: &Range,
    keys: &[(f64, usize)],
) -> Vec<(String, Vec<Line>)> {
    let colour_of = |r: &Run| {
        keys.iter()
            .position(|k| k.0 == r.d_mm() && k.1 == r.balls())
            .unwrap_or(0)
    };
    per_law
        .iter()
        .map(|(law, gs)| {
            let lines = gs
                .iter()
                .map(|g| {
                    let (shares, band) = hist_panel::pooled(range, &g.stress_rows());
                    Line {
                        label: group_label(g),
                        colour: style::color(colour_of(g.first())),
                        dashed: false,
                        shares,
                        band,
                    }
                })
                .collect();
            (law.clone(), lines)
        })
        .collect()
}

/// The provenance footer: every run's summary and histogram, the runs from outside the
/// paper's cross, the series' gaps and what is missing.
fn footer(
    per_law: &[(String, Vec<Group>)],
    laws: &[String],
    gaps_note: Option<String>,
    missing: Vec<String>,
) -> Footer {
    let (mut files, mut areas, mut others) = (vec![], vec![], vec![]);
    for (r, _) in per_law
        .iter()
        .flat_map(|(_, gs)| gs.iter().flat_map(|g| &g.runs))
    {
        files.push(r.summary_file());
        files.push(r.file(impact_histogram::FILE));
        if !areas.iter().any(|a| a == r.area()) {
            areas.push(r.area().to_string());
        }
        if !r.rel.starts_with(inputs::DEM_DIR) {
            others.push(format!("{}/seed {}", r.rel, r.run().seed));
        }
    }
    let mut notes = vec![
        "Dashed verticals: the paper's 5 mm / 19 % values, mean 4,300 MPa and maximum 14,000 MPa"
            .to_string(),
    ];
    notes.extend(gaps_note);
    if !others.is_empty() {
        notes.push(format!(
            "Runs from outside {} (extra seeds; reruns with a later engine of runs whose per-impact tables were not kept; data/dem/PROVENANCE.md): {}",
            inputs::DEM_DIR,
            style::compress_paths(&others).join("; ")
        ));
    }
    Footer {
        files,
        law: laws.join(", "),
        area: areas.join(", "),
        notes,
        missing,
    }
}

/// One panel per law side by side, on a shared stress axis and share scale.
fn draw_panels(fr: &mut Frame, panels: &[(String, Vec<Line>)], range: Range) -> Result<()> {
    let y_max = hist_panel::y_max(panels.iter().flat_map(|(_, lines)| lines));
    let cells = fr.body.split_evenly((1, panels.len()));
    for ((law, lines), cell) in panels.iter().zip(&cells) {
        let caption = format!("{law} law");
        let ax = Axes {
            caption: &caption,
            range,
            y_max,
            x_desc: "per-impact peak contact stress, MPa (log scale)",
            y_desc: "share of impacts per bin, %",
            refs: &PAPER_MPA,
            x_tick: style::fmt_log_tick,
            caption_size: 22.0,
            legend_size: 15.0,
        };
        for t in hist_panel::draw(cell, &ax, lines)? {
            fr.note(t);
        }
    }
    Ok(())
}

/// The README table: each condition's seeds, impacts, median bin and high-stress shares.
fn numbers(per_law: &[(String, Vec<Group>)]) -> Table {
    let mut numbers = Table::new(&[
        "law",
        "d, mm",
        "balls",
        "ff",
        "seeds",
        "impacts",
        "median bin, MPa",
        "≥ 1,000 MPa, %",
        "≥ 10,000 MPa, %",
    ]);
    for (law, gs) in per_law {
        for g in gs {
            let pooled_rows: Vec<(Slot, u64)> = pool(&g.stress_rows());
            let q = impact_histogram::stress_quantity(g.first().area())
                .unwrap_or(&impact_histogram::QUANTITIES[2]);
            let r0 = g.first();
            numbers.rows.push(vec![
                law.clone(),
                style::fmt_num(r0.d_mm()),
                r0.balls().to_string(),
                format!("{:.3}", r0.ff()),
                g.seeds()
                    .iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                style::fmt_num(g.impacts() as f64),
                hist_panel::median_bin(&pooled_rows, q).map_or("n/a".into(), |(a, b)| {
                    format!("{} – {}", style::fmt_num(a), style::fmt_num(b))
                }),
                format!("{:.1}", hist_panel::share_at_least(&pooled_rows, 30)),
                format!("{:.2}", hist_panel::share_at_least(&pooled_rows, 40)),
            ]);
        }
    }
    numbers
}

/// The rows of several seeds summed slot by slot (ascending).
pub fn pool(rows: &[&[(Slot, u64)]]) -> Vec<(Slot, u64)> {
    let mut m = std::collections::BTreeMap::new();
    for r in rows {
        for &(s, c) in r.iter() {
            *m.entry(s).or_insert(0) += c;
        }
    }
    m.into_iter().collect()
}

fn series_title(kind: SeriesKind) -> &'static str {
    match kind {
        SeriesKind::Ff => "ff series (d = 5 mm, filling fraction varied)",
        SeriesKind::D => "d series (ff ≈ 19 %, 50 g, ball diameter varied)",
    }
}

fn series_words(kind: SeriesKind) -> &'static str {
    match kind {
        SeriesKind::Ff => "ff series (d = 5 mm)",
        SeriesKind::D => "d series (ff ≈ 19 %)",
    }
}
