//! Histograms on a log axis from the compact per-impact histograms
//! (`impact_histogram_top.csv`, `process::impact_histogram`): rebinning onto a chart's
//! range, pooling seeds with their spread, and the panel that draws them (used by the
//! distribution charts, the KE chart and the condition card).

use super::style::{self, font, Area, HouseMesh, PlotResult};
use crate::process::impact_histogram::{edge, Slot, BINS_PER_DECADE};
use plotters::coord::combinators::LogCoord;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// A chart's bins: `bins` bins of 1/BINS_PER_DECADE decade from edge(`lo_k`); values below
/// go to the first bin, values at or above the last edge to the last.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo_k: i32,
    pub bins: usize,
}

impl Range {
    pub fn lo(&self) -> f64 {
        edge(self.lo_k)
    }
    pub fn hi(&self) -> f64 {
        edge(self.lo_k + self.bins as i32)
    }
    /// Centre of chart bin j.
    pub fn centre(&self, j: usize) -> f64 {
        10f64.powf((self.lo_k as f64 + j as f64 + 0.5) / BINS_PER_DECADE as f64)
    }

    /// Share (%) of the impacts in each chart bin.
    pub fn shares(&self, rows: &[(Slot, u64)]) -> Vec<f64> {
        let mut c = vec![0u64; self.bins];
        for &(s, n) in rows {
            let j = match s {
                Slot::Under => 0,
                Slot::Over => self.bins - 1,
                Slot::Bin(k) => (k - self.lo_k).clamp(0, self.bins as i32 - 1) as usize,
            };
            c[j] += n;
        }
        let total = rows.iter().map(|r| r.1).sum::<u64>().max(1) as f64;
        c.iter().map(|&x| 100.0 * x as f64 / total).collect()
    }

    /// The whole decades from the one holding the smallest 1st percentile of `hists`
    /// (at least `floor_k`) to the one above the largest value or `at_least`.
    pub fn covering(hists: &[&[(Slot, u64)]], floor_k: i32, at_least: f64) -> Range {
        let per = BINS_PER_DECADE;
        let mut lo_k = i32::MAX;
        let mut top = at_least;
        for rows in hists {
            let n: u64 = rows.iter().map(|r| r.1).sum();
            if n == 0 {
                continue;
            }
            let rank = (n - 1) / 100;
            let mut acc = 0;
            for &(s, c) in rows.iter() {
                acc += c;
                if acc > rank {
                    let k = match s {
                        Slot::Bin(k) => k,
                        _ => floor_k,
                    };
                    lo_k = lo_k.min(k.div_euclid(per) * per);
                    break;
                }
            }
            match rows.last() {
                Some((Slot::Bin(k), _)) => {
                    top = top.max(10f64.powf((*k as f64 + 0.5) / per as f64))
                }
                Some((Slot::Over, _)) => top = f64::INFINITY,
                _ => {}
            }
        }
        let lo_k = if lo_k == i32::MAX {
            floor_k
        } else {
            lo_k.max(floor_k)
        };
        let lo = edge(lo_k);
        let decades = if top.is_finite() {
            ((top / lo).log10().ceil() as i32).max(1)
        } else {
            8
        };
        Range {
            lo_k,
            bins: (decades * per) as usize,
        }
    }
}

/// The chart bin (lower edge, upper edge) holding the median of `rows`.
pub fn median_bin(
    rows: &[(Slot, u64)],
    q: &crate::process::impact_histogram::Quantity,
) -> Option<(f64, f64)> {
    let n: u64 = rows.iter().map(|r| r.1).sum();
    if n == 0 {
        return None;
    }
    let mut acc = 0;
    for &(s, c) in rows {
        acc += c;
        if 2 * acc >= n {
            return Some(q.edges(s));
        }
    }
    None
}

/// Share (%) of `rows` at or above edge(k).
pub fn share_at_least(rows: &[(Slot, u64)], k: i32) -> f64 {
    let n: u64 = rows.iter().map(|r| r.1).sum();
    let above: u64 = rows
        .iter()
        .filter(|(s, _)| match s {
            Slot::Bin(b) => *b >= k,
            Slot::Over => true,
            Slot::Under => false,
        })
        .map(|r| r.1)
        .sum();
    100.0 * above as f64 / n.max(1) as f64
}

/// Tick label of a log axis over many decades: `1e-6` below 0.01, else
/// [`style::fmt_log_tick`].
pub fn sci_tick(v: f64) -> String {
    if v > 0.0 && v < 0.01 {
        let e = v.log10();
        if (e - e.round()).abs() < 1e-9 {
            return format!("1e{}", e.round() as i32);
        }
        return format!("{v:.0e}");
    }
    style::fmt_log_tick(v)
}

/// One line of a panel: the pooled shares, and the seed range when several seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub label: String,
    pub colour: RGBColor,
    pub dashed: bool,
    /// Share (%) per chart bin.
    pub shares: Vec<f64>,
    /// (min, max) share per chart bin over the seeds, when there are several.
    pub band: Option<Vec<(f64, f64)>>,
}

impl Line {
    /// The shares and the band's upper ends: what the y axis has to reach.
    pub fn heights(&self) -> impl Iterator<Item = f64> + '_ {
        self.shares
            .iter()
            .copied()
            .chain(self.band.iter().flatten().map(|b| b.1))
    }
}

/// The highest share or band top of `lines`, % (at least 1).
pub fn y_max<'a>(lines: impl IntoIterator<Item = &'a Line>) -> f64 {
    lines
        .into_iter()
        .flat_map(Line::heights)
        .fold(1.0, f64::max)
}

/// Pooled shares of several seeds' rows (impacts summed) and their per-bin range.
pub fn pooled(range: &Range, seeds: &[&[(Slot, u64)]]) -> (Vec<f64>, Option<Vec<(f64, f64)>>) {
    let all: Vec<(Slot, u64)> = seeds.iter().flat_map(|r| r.iter().copied()).collect();
    let shares = range.shares(&all);
    if seeds.len() < 2 {
        return (shares, None);
    }
    let per: Vec<Vec<f64>> = seeds.iter().map(|r| range.shares(r)).collect();
    let band = (0..range.bins)
        .map(|j| {
            per.iter()
                .map(|s| s[j])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        })
        .collect();
    (shares, Some(band))
}

/// Axes and decorations of a panel.
pub struct Axes<'a> {
    pub caption: &'a str,
    pub range: Range,
    pub y_max: f64,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    /// Dashed black verticals (reference values).
    pub refs: &'a [f64],
    /// Tick label of the log x axis.
    pub x_tick: fn(f64) -> String,
    pub caption_size: f64,
    pub legend_size: f64,
}

/// Draw one panel of lines (with bands) on a log x axis; returns the strings drawn.
pub fn draw(area: &Area, ax: &Axes, lines: &[Line]) -> anyhow::Result<Vec<String>> {
    let (lo, hi) = (ax.range.lo(), ax.range.hi());
    let y_top = ax.y_max * 1.4;
    let mut ch = ChartBuilder::on(area)
        .margin(16)
        .margin_right(40)
        .caption(ax.caption, font(ax.caption_size))
        .x_label_area_size(60)
        .y_label_area_size(80)
        .build_cartesian_2d((lo..hi).log_scale(), 0.0..y_top)
        .plot()?;
    ch.configure_mesh()
        .x_desc(ax.x_desc)
        .y_desc(ax.y_desc)
        .x_label_formatter(&|v| (ax.x_tick)(*v))
        .y_label_formatter(&|v| style::fmt_num(*v))
        .house()
        .draw()
        .plot()?;
    let mut texts = vec![
        ax.caption.to_string(),
        ax.x_desc.to_string(),
        ax.y_desc.to_string(),
    ];
    for &x in ax.refs {
        ch.draw_series(DashedLineSeries::new(
            vec![(x, 0.0), (x, y_top)],
            8,
            6,
            style::REFERENCE.mix(0.6).stroke_width(2),
        ))
        .plot()?;
    }
    draw_lines(&mut ch, ax.range, lines)?;
    texts.extend(lines.iter().map(|l| l.label.clone()));
    if !lines.is_empty() {
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(style::GREY)
            .label_font(font(ax.legend_size))
            .draw()
            .plot()?;
    }
    Ok(texts)
}

/// The seed bands (underneath), then the lines with their legend entries.
fn draw_lines<'a>(
    ch: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<LogCoord<f64>, RangedCoordf64>>,
    r: Range,
    lines: &[Line],
) -> anyhow::Result<()> {
    for l in lines {
        if let Some(band) = &l.band {
            let mut poly: Vec<(f64, f64)> = (0..r.bins).map(|j| (r.centre(j), band[j].1)).collect();
            poly.extend((0..r.bins).rev().map(|j| (r.centre(j), band[j].0)));
            ch.draw_series(std::iter::once(Polygon::new(
                poly,
                l.colour.mix(0.25).filled(),
            )))
            .plot()?;
        }
    }
    for l in lines {
        let c = l.colour;
        let pts: Vec<(f64, f64)> = (0..r.bins).map(|j| (r.centre(j), l.shares[j])).collect();
        let anno = if l.dashed {
            ch.draw_series(DashedLineSeries::new(pts, 10, 6, c.stroke_width(3)))
                .plot()?
        } else {
            ch.draw_series(LineSeries::new(pts, c.stroke_width(3)))
                .plot()?
        };
        let anno = anno.label(l.label.clone());
        if l.band.is_some() {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + Rectangle::new([(0, -7), (24, 7)], c.mix(0.25).filled())
                    + PathElement::new(vec![(0, 0), (24, 0)], c.stroke_width(3))
            });
        } else {
            anno.legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_rebin_onto_the_range_and_sum_to_100() {
        let rows = [
            (Slot::Under, 1),
            (Slot::Bin(-5), 1),
            (Slot::Bin(3), 2),
            (Slot::Bin(29), 1),
            (Slot::Over, 1),
        ];
        let r = Range { lo_k: 0, bins: 30 };
        let s = r.shares(&rows);
        assert!((s.iter().sum::<f64>() - 100.0).abs() < 1e-9);
        assert!((s[0] - 200.0 / 6.0).abs() < 1e-9, "{:?}", &s[..4]);
        assert!((s[3] - 200.0 / 6.0).abs() < 1e-9);
        assert!((s[29] - 200.0 / 6.0).abs() < 1e-9);
        assert!((r.centre(0) - 10f64.powf(0.05)).abs() < 1e-12);
    }

    #[test]
    fn range_starts_at_the_decade_of_the_first_percentile() {
        // 1 impact at bin 5 (1.8), 199 at bin 25 (178-224): the 1st percentile (rank 1)
        // lies in bin 25, decade 2 (edge 20 = 100); the top bin 25 ends the range at the
        // decade above 4300 (at_least) = 1e4.
        let rows = [(Slot::Bin(5), 1), (Slot::Bin(25), 199)];
        let r = Range::covering(&[&rows], 0, 4300.0);
        assert_eq!(r, Range { lo_k: 20, bins: 20 });
        // A floor above the data wins.
        assert_eq!(Range::covering(&[&rows], 30, 1.0).lo_k, 30);
    }

    #[test]
    fn pooled_seeds_give_the_range_of_their_shares() {
        let r = Range { lo_k: 0, bins: 2 };
        let (a, b) = (
            [(Slot::Bin(0), 3), (Slot::Bin(1), 1)],
            [(Slot::Bin(0), 1), (Slot::Bin(1), 3)],
        );
        let (s, band) = pooled(&r, &[&a, &b]);
        assert_eq!(s, vec![50.0, 50.0]);
        assert_eq!(band.unwrap(), vec![(25.0, 75.0), (25.0, 75.0)]);
        let (_, none) = pooled(&r, &[&a]);
        assert!(none.is_none());
    }
}
