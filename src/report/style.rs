//! Shared chart style: the bundled font, colours, number formats, and the frame every
//! chart is drawn in (title, optional illustrative banner, body, provenance footer).
//!
//! Text is drawn with DejaVu Sans, bundled in `assets/fonts/` (Bitstream Vera licence,
//! `assets/fonts/DejaVuSans-LICENSE.txt`) and registered with plotters' ab_glyph font
//! table, so charts render the same on a machine with no system fonts.

use anyhow::{anyhow, Result};
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::OnceLock;

/// The bundled font (DejaVu Sans 2.37).
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Family name the bundled font is registered under (plotters' default family name).
pub const FONT: &str = "sans-serif";

/// Drawing area of a bitmap chart.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A chart with linear f64 axes, for the functions that draw into one.
pub type LinearChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart with a log x axis on chosen key points and a linear y axis.
pub type LogXChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<WithKeyPoints<LogCoord<f64>>, RangedCoordf64>>;

/// Default chart size, pixels.
pub const SIZE: (u32, u32) = (1400, 900);

/// Register the bundled font once (idempotent, thread-safe).
pub fn ensure_font() -> Result<(), super::Error> {
    static DONE: OnceLock<Result<(), super::Error>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES)
            .map_err(|_| super::Error::Font)
    })
    .clone()
}

/// Convert a plotters error (which is not always `Send + Sync`) into anyhow.
pub trait PlotResult<T> {
    fn plot(self) -> Result<T>;
}

impl<T, E: std::fmt::Debug> PlotResult<T> for std::result::Result<T, E> {
    fn plot(self) -> Result<T> {
        self.map_err(|e| anyhow!("drawing failed: {e:?}"))
    }
}

/// Text style of the bundled font.
pub fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&BLACK)
}

/// Tableau-10 palette: distinct, colour-blind-tolerant series colours.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Series colour `i` (cycles).
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Colour of a contact law (hertz blue, linear orange, others further on).
pub fn law_color(law: &str) -> RGBColor {
    match law {
        "hertz" => PALETTE[0],
        "linear" => PALETTE[1],
        _ => PALETTE[4],
    }
}

/// Reference (paper) colour.
pub const REFERENCE: RGBColor = RGBColor(0, 0, 0);
/// Light grey for grids and rules.
pub const LIGHT: RGBColor = RGBColor(215, 215, 215);
/// Dark grey for secondary text.
pub const GREY: RGBColor = RGBColor(90, 90, 90);
/// Banner red.
pub const BANNER_RED: RGBColor = RGBColor(190, 20, 20);

/// A colour bar's fill: 100 viridis bands from `lo` to `hi` on the unit-wide bar.
pub fn viridis_bar(lo: f64, hi: f64) -> impl Iterator<Item = Rectangle<(f64, f64)>> {
    let steps = 100;
    (0..steps).map(move |k| {
        let (a, b) = (
            lo + (hi - lo) * k as f64 / steps as f64,
            lo + (hi - lo) * (k + 1) as f64 / steps as f64,
        );
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((k as f64 + 0.5) / steps as f64).filled(),
        )
    })
}

/// Viridis colour map at t in [0, 1] (piecewise linear between 9 anchors of matplotlib's
/// viridis).
pub fn viridis(t: f64) -> RGBColor {
    const A: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 45, 123),
        (59, 82, 139),
        (44, 114, 142),
        (33, 145, 140),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (A.len() - 1) as f64;
    let i = (x.floor() as usize).min(A.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    RGBColor(
        lerp(A[i].0, A[i + 1].0),
        lerp(A[i].1, A[i + 1].1),
        lerp(A[i].2, A[i + 1].2),
    )
}

/// Human number: thousands separated at or above 1000, else 3 significant digits
/// (trailing zeros trimmed).
pub fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if a >= 1000.0 {
        let digits = format!("{:.0}", a);
        let mut out = String::new();
        for (k, c) in digits.chars().enumerate() {
            if k > 0 && (digits.len() - k) % 3 == 0 {
                out.push(',');
            }
            out.push(c);
        }
        return if v < 0.0 { format!("-{out}") } else { out };
    }
    let decimals = (2 - a.log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{:.*}", decimals, v);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Tick label for a log axis: only 1-2-5 multiples of powers of ten are labelled.
pub fn fmt_log_tick(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let m = v / 10f64.powf(v.log10().floor());
    if [1.0, 2.0, 5.0].iter().any(|k| (m - k).abs() < 1e-6 * k) {
        fmt_num(v)
    } else {
        String::new()
    }
}

/// Compress `a/b/X/f` paths sharing `a/b` and `f` into `a/b/{X1, X2}/f`.
pub fn compress_paths(paths: &[String]) -> Vec<String> {
    let mut groups: Vec<(String, String, Vec<String>)> = Vec::new();
    let mut singles = Vec::new();
    for p in paths {
        let parts: Vec<&str> = p.split('/').collect();
        if parts.len() < 3 {
            singles.push(p.clone());
            continue;
        }
        let n = parts.len();
        let (prefix, mid, file) = (parts[..n - 2].join("/"), parts[n - 2], parts[n - 1]);
        match groups
            .iter_mut()
            .find(|(a, f, _)| *a == prefix && f == file)
        {
            Some(g) => {
                if !g.2.iter().any(|m| m == mid) {
                    g.2.push(mid.to_string())
                }
            }
            None => groups.push((prefix, file.to_string(), vec![mid.to_string()])),
        }
    }
    let mut out: Vec<String> = groups
        .into_iter()
        .map(|(prefix, file, mids)| {
            if mids.len() == 1 {
                format!("{prefix}/{}/{file}", mids[0])
            } else {
                format!("{prefix}/{{{}}}/{file}", mids.join(", "))
            }
        })
        .collect();
    out.extend(singles);
    out
}

/// Provenance footer of a chart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Footer {
    /// Input files, relative to the repository root.
    pub files: Vec<String>,
    /// Contact law(s) of the DEM data.
    pub law: String,
    /// Stress area definition(s).
    pub area: String,
    /// Further provenance (DEM versions, model id, ...).
    pub notes: Vec<String>,
    /// What the chart would show but the inputs lack.
    pub missing: Vec<String>,
}

impl Footer {
    /// The footer's text lines (before wrapping).
    pub fn lines(&self) -> Vec<String> {
        let mut out = vec![format!("Data: {}", compress_paths(&self.files).join("; "))];
        out.push(format!(
            "Contact law: {} · stress area definition: {} · drawn by bic {}",
            if self.law.is_empty() {
                "n/a"
            } else {
                &self.law
            },
            if self.area.is_empty() {
                "n/a"
            } else {
                &self.area
            },
            env!("CARGO_PKG_VERSION")
        ));
        out.extend(self.notes.iter().cloned());
        if !self.missing.is_empty() {
            out.push(format!("Missing: {}", self.missing.join("; ")));
        }
        out
    }
}

/// Greedy word wrap of `text` to `width` pixels.
pub fn wrap(area: &Area, text: &str, style: &TextStyle, width: u32) -> Vec<String> {
    let fits = |s: &str| {
        area.estimate_text_size(s, style)
            .map(|(w, _)| w <= width)
            .unwrap_or(true)
    };
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ') {
        let cand = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if fits(&cand) || cur.is_empty() {
            cur = cand;
        } else {
            lines.push(std::mem::take(&mut cur));
            cur = word.to_string();
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// A chart under construction: the whole canvas, the body to plot in, and every string
/// drawn so far (title, banner, footer, axis labels, legends), for tests and README.
pub struct Frame<'a> {
    pub root: Area<'a>,
    pub body: Area<'a>,
    pub texts: Vec<String>,
}

impl Frame<'_> {
    /// Record a string drawn by plotters (axis descriptions, legend entries).
    pub fn note(&mut self, s: impl Into<String>) {
        self.texts.push(s.into());
    }

    /// Draw `s` at pixel `pos` of the body.
    pub fn text(&mut self, s: &str, pos: (i32, i32), style: &TextStyle) -> Result<()> {
        self.body.draw_text(s, style, pos).plot()?;
        self.texts.push(s.to_string());
        Ok(())
    }

    /// Write the PNG; returns the strings drawn.
    pub fn finish(self) -> Result<Vec<String>> {
        self.root.present().plot()?;
        Ok(self.texts)
    }
}

/// Heading text of a chart.
pub struct Heading<'s> {
    pub title: &'s str,
    pub subtitle: &'s str,
    /// Draw the [`crate::adhesion::ILLUSTRATIVE_BANNER`] band.
    pub illustrative: bool,
}

/// Start a chart at `path`: white canvas, centred title and subtitle, the red
/// illustrative-data band when asked, the footer at the bottom; `body` is what is left.
pub fn frame<'a>(
    path: &'a Path,
    size: (u32, u32),
    heading: &Heading,
    footer: &Footer,
) -> Result<Frame<'a>> {
    ensure_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).plot()?;
    let (w, h) = size;
    let mut texts = Vec::new();
    let centred = |s: &TextStyle<'static>| s.pos(Pos::new(HPos::Center, VPos::Top));
    let t = centred(&font(30.0));
    root.draw_text(heading.title, &t, (w as i32 / 2, 12))
        .plot()?;
    texts.push(heading.title.to_string());
    let mut y = 52;
    if !heading.subtitle.is_empty() {
        let s = centred(&font(18.0).color(&GREY));
        for line in wrap(&root, heading.subtitle, &s, w - 80) {
            root.draw_text(&line, &s, (w as i32 / 2, y)).plot()?;
            y += 24;
        }
        texts.push(heading.subtitle.to_string());
    }
    if heading.illustrative {
        let banner = format!(
            "{} (adhesion values generated by bic, not measurements)",
            crate::adhesion::ILLUSTRATIVE_BANNER
        );
        let bs = font(22.0)
            .color(&BANNER_RED)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let (tw, _) = root.estimate_text_size(&banner, &bs).plot()?;
        let (x0, x1) = (
            w as i32 / 2 - tw as i32 / 2 - 16,
            w as i32 / 2 + tw as i32 / 2 + 16,
        );
        let rect = [(x0, y + 2), (x1, y + 38)];
        root.draw(&Rectangle::new(rect, RGBColor(255, 228, 228).filled()))
            .plot()?;
        root.draw(&Rectangle::new(rect, BANNER_RED.stroke_width(2)))
            .plot()?;
        root.draw_text(&banner, &bs, (w as i32 / 2, y + 20))
            .plot()?;
        texts.push(banner);
        y += 42;
    }
    let fs = font(14.0).color(&GREY);
    let mut lines = Vec::new();
    for l in footer.lines() {
        lines.extend(wrap(&root, &l, &fs, w - 40));
    }
    let line_h = 18;
    let foot_h = 14 + line_h * lines.len() as i32;
    let top_foot = h as i32 - foot_h;
    root.draw(&PathElement::new(
        vec![(20, top_foot), (w as i32 - 20, top_foot)],
        LIGHT.stroke_width(1),
    ))
    .plot()?;
    for (k, l) in lines.iter().enumerate() {
        root.draw_text(l, &fs, (20, top_foot + 7 + k as i32 * line_h))
            .plot()?;
    }
    texts.extend(footer.lines());
    let body = root
        .clone()
        .shrink((0, y + 4), (w, (top_foot - y - 8).max(10) as u32));
    Ok(Frame { root, body, texts })
}

/// Draw a boxed multi-line note in the body at `pos` (top-left), with a white fill.
pub fn text_box(frame: &mut Frame, lines: &[String], pos: (i32, i32), size: f64) -> Result<()> {
    let st = font(size);
    let lh = (size * 1.35) as i32;
    let mut wmax = 0;
    for l in lines {
        wmax = wmax.max(frame.body.estimate_text_size(l, &st).plot()?.0 as i32);
    }
    let (x, y) = pos;
    let rect = [(x, y), (x + wmax + 20, y + lh * lines.len() as i32 + 12)];
    frame
        .body
        .draw(&Rectangle::new(rect, WHITE.mix(0.9).filled()))
        .plot()?;
    frame
        .body
        .draw(&Rectangle::new(rect, GREY.stroke_width(1)))
        .plot()?;
    for (k, l) in lines.iter().enumerate() {
        frame.text(l, (x + 10, y + 8 + k as i32 * lh), &st)?;
    }
    Ok(())
}

/// Marker of a legend entry drawn by [`legend_panel`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// Line with an optional marker: `dashed`, marker 0 none / 1 circle / 2 triangle.
    Line {
        color: RGBColor,
        dashed: bool,
        marker: u8,
    },
    /// Thick solid line.
    Thick(RGBColor),
    /// Black five-pointed star.
    Star,
    /// Black cross.
    Cross,
    /// White disc with a black ring.
    Ring,
}

/// Vertices of a five-pointed star centred on (cx, cy), pixels.
pub fn star(cx: i32, cy: i32) -> Vec<(i32, i32)> {
    (0..10)
        .map(|k| {
            let r = if k % 2 == 0 { 11.0 } else { 4.5 };
            let a = std::f64::consts::PI * (k as f64 / 5.0 - 0.5);
            (
                cx + (r * a.cos()).round() as i32,
                cy + (r * a.sin()).round() as i32,
            )
        })
        .collect()
}

/// Draw a legend as a column of entries (marker, wrapped text) starting at `top` pixels
/// in `area`; returns the strings drawn and the pixel row below the last entry.
pub fn legend_panel(
    area: &Area,
    entries: &[(Mark, String)],
    top: i32,
) -> Result<(Vec<String>, i32)> {
    let st = font(15.0);
    let (w, _) = area.dim_in_pixel();
    let mut y = top;
    let mut out = vec![];
    for (mark, text) in entries {
        let cy = y + 9;
        match *mark {
            Mark::Line {
                color,
                dashed,
                marker,
            } => {
                let segs: Vec<(i32, i32)> = if dashed {
                    vec![(4, 14), (20, 30), (36, 44)]
                } else {
                    vec![(4, 44)]
                };
                for (a, b) in segs {
                    area.draw(&PathElement::new(
                        vec![(a, cy), (b, cy)],
                        color.stroke_width(2),
                    ))
                    .plot()?;
                }
                match marker {
                    1 => area
                        .draw(&Circle::new((24, cy), 6, color.filled()))
                        .plot()?,
                    2 => area
                        .draw(&TriangleMarker::new((24, cy), 7, color.filled()))
                        .plot()?,
                    _ => {}
                }
            }
            Mark::Thick(color) => area
                .draw(&PathElement::new(
                    vec![(4, cy), (44, cy)],
                    color.stroke_width(4),
                ))
                .plot()?,
            Mark::Star => area
                .draw(&Polygon::new(star(24, cy), REFERENCE.filled()))
                .plot()?,
            Mark::Cross => area
                .draw(&Cross::new((24, cy), 8, REFERENCE.stroke_width(3)))
                .plot()?,
            Mark::Ring => {
                area.draw(&Circle::new((24, cy), 8, WHITE.filled()))
                    .plot()?;
                area.draw(&Circle::new((24, cy), 8, BLACK.stroke_width(2)))
                    .plot()?;
            }
        }
        let lines = wrap(area, text, &st, w.saturating_sub(60));
        for (k, line) in lines.iter().enumerate() {
            area.draw_text(line, &st, (54, y + k as i32 * 20)).plot()?;
        }
        y += 20 * lines.len().max(1) as i32 + 8;
        out.push(text.clone());
    }
    Ok((out, y))
}

/// Tick values 1, 1.5, 2, 3, 5, 7 per decade inside [lo, hi] (log axes of d).
pub fn log_ticks_d(lo: f64, hi: f64) -> Vec<f64> {
    let mut out = vec![];
    let mut e = lo.log10().floor() as i32 - 1;
    while 10f64.powi(e) <= hi * 1.0001 {
        for m in [1.0, 1.5, 2.0, 3.0, 5.0, 7.0] {
            let v = m * 10f64.powi(e);
            if v >= lo * 0.9999 && v <= hi * 1.0001 {
                out.push(v);
            }
        }
        e += 1;
    }
    out
}

/// The house style of every chart's mesh (tick and axis-label fonts, grid lines), so the
/// charts look alike: `ch.configure_mesh().x_desc(..).house().draw()`.
pub trait HouseMesh {
    fn house(&mut self) -> &mut Self;
}

impl<X, Y, DB> HouseMesh for plotters::chart::MeshStyle<'_, '_, X, Y, DB>
where
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
    DB: plotters::prelude::DrawingBackend,
{
    fn house(&mut self) -> &mut Self {
        self.label_style(font(16.0))
            .axis_desc_style(font(18.0))
            .light_line_style(WHITE)
            .bold_line_style(LIGHT.mix(0.6))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_format_for_humans() {
        assert_eq!(fmt_num(14000.0), "14,000");
        assert_eq!(fmt_num(1234567.0), "1,234,567");
        assert_eq!(fmt_num(-4300.0), "-4,300");
        assert_eq!(fmt_num(0.19), "0.19");
        assert_eq!(fmt_num(12.345), "12.3");
        assert_eq!(fmt_num(5.0), "5");
        assert_eq!(fmt_log_tick(200.0), "200");
        assert_eq!(fmt_log_tick(300.0), "");
        assert_eq!(fmt_log_tick(10000.0), "10,000");
        assert_eq!(
            log_ticks_d(1.8, 28.0),
            [2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0]
        );
    }

    #[test]
    fn paths_compress_by_directory() {
        let p = [
            "data/dem/paper-cross/hertz/d5_n64/impacts_top.csv".to_string(),
            "data/dem/paper-cross/hertz/d5_n125/impacts_top.csv".to_string(),
            "data/dem/paper-cross/linear/d5_n64/impacts_top.csv".to_string(),
            "models/adhesion.json".to_string(),
        ];
        assert_eq!(
            compress_paths(&p),
            [
                "data/dem/paper-cross/hertz/{d5_n64, d5_n125}/impacts_top.csv",
                "data/dem/paper-cross/linear/d5_n64/impacts_top.csv",
                "models/adhesion.json"
            ]
        );
    }

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }

    #[test]
    fn footer_lists_missing_inputs() {
        let f = Footer {
            files: vec!["a/b/c/summary.json".into()],
            law: "hertz".into(),
            area: "force_hertz".into(),
            notes: vec![],
            missing: vec!["linear law: no data".into()],
        };
        let l = f.lines();
        assert!(l[0].contains("a/b/c/summary.json"));
        assert!(l[1].contains("hertz") && l[1].contains("force_hertz") && l[1].contains("bic "));
        assert_eq!(l.last().unwrap(), "Missing: linear law: no data");
    }
}
