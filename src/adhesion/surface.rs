//! DEM response surface over (d, ff), built from the sweep summaries.
//!
//! The sweep is the paper's cross, not a tensor grid: a d series at ff = ff_c (0.19) and
//! an ff series at d = d_c (5 mm), meeting at the centre (d_c, ff_c). Along each series a
//! monotone piecewise-cubic Hermite interpolant (PCHIP, Fritsch–Carlson) is used, in ln d
//! along the d series and in ff along the ff series: it passes through every node, and
//! between two nodes it stays within their values (no overshoot), so monotone data stay
//! monotone. Off the cross, a separable rule combines the two series (see
//! [`Combine`]). Points outside the bounds are refused.

use super::features::{available_features, dem_points, DemPoint, Feature, FeatureValues};
use super::stats::{pchip_eval, pchip_slopes};
use super::summary::{common_law, load_summaries, LoadedSummary, SummaryRef};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// Artifact schema identifier.
pub const SURFACE_SCHEMA: &str = "bic.dem_surface/1";

/// Where the cross is and how close a summary must be to belong to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceOptions {
    /// Diameter of the ff series, m.
    pub d_center_m: f64,
    /// Filling fraction of the d series.
    pub ff_center: f64,
    /// Relative tolerance on d for series membership.
    pub d_rel_tol: f64,
    /// Relative tolerance on ff for series membership (ball-count rounding moves ff by
    /// a few % at large d: 1 ball of 25 mm is ff = 0.187).
    pub ff_rel_tol: f64,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            d_center_m: 0.005,
            ff_center: 0.19,
            d_rel_tol: 0.01,
            // 8 %: whole-ball rounding of "50 g" moves ff to 0.201 for 5 balls of 15 mm
            // and 0.187 for 1 ball of 25 mm; the ff series' nearest points are 0.096 and 0.281.
            ff_rel_tol: 0.08,
        }
    }
}

/// How the two series are combined off the cross, per quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Combine {
    /// q(d, ff) = q_d(d) * q_ff(ff) / q_c; used when every node value is > 0.
    Multiplicative,
    /// q(d, ff) = q_d(d) + q_ff(ff) - q_c, clamped to [0, 1] for fractions and to >= 0
    /// otherwise; used when some node value is <= 0.
    Additive,
}

/// One node of a series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub d_m: f64,
    pub ff: f64,
    pub balls: usize,
    pub summaries: Vec<SummaryRef>,
}

/// One series: nodes sorted by their coordinate, and each quantity's node values (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// "ln_d_m" (d series) or "ff" (ff series).
    pub coordinate: String,
    pub x: Vec<f64>,
    pub nodes: Vec<Node>,
    pub values_si: BTreeMap<Feature, Vec<f64>>,
}

impl Series {
    fn eval(&self, f: Feature, x: f64) -> f64 {
        let y = &self.values_si[&f];
        let m = pchip_slopes(&self.x, y);
        pchip_eval(&self.x, y, &m, x)
    }
}

/// Rectangle the surface answers in (inclusive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    pub d_min_m: f64,
    pub d_max_m: f64,
    pub ff_min: f64,
    pub ff_max: f64,
}

/// The DEM response-surface artifact (`models/dem_surface.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemSurface {
    pub schema: String,
    pub crate_version: String,
    pub law: String,
    pub area_definition: String,
    pub center: Node,
    pub d_series: Series,
    pub ff_series: Series,
    pub rules: BTreeMap<Feature, Combine>,
    pub bounds: Bounds,
    pub interpolation: String,
    pub combination: String,
    /// Summaries not used, with the reason (off the cross, or a duplicate node).
    pub ignored: Vec<String>,
    pub summaries: Vec<SummaryRef>,
    pub options: SurfaceOptions,
}

/// A query outside the surface.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct OutOfBounds {
    /// "d_min", "d_max", "ff_min" or "ff_max".
    pub bound: &'static str,
    pub message: String,
}

/// The surface's answer at one (d, ff).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceValue {
    pub values_si: FeatureValues,
    /// True when (d, ff) lies on one of the two series (within the tolerances).
    pub on_cross: bool,
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn node(p: &DemPoint) -> Node {
    Node {
        d_m: p.d_m,
        ff: p.ff,
        balls: p.balls,
        summaries: p.summaries.clone(),
    }
}

fn series(
    points: &[&DemPoint],
    coordinate: &str,
    x: impl Fn(&DemPoint) -> f64,
    features: &[Feature],
) -> Series {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| x(a).total_cmp(&x(b)));
    Series {
        coordinate: coordinate.into(),
        x: pts.iter().map(|p| x(p)).collect(),
        nodes: pts.iter().map(|p| node(p)).collect(),
        values_si: features
            .iter()
            .map(|f| (*f, pts.iter().map(|p| p.values_si[f]).collect()))
            .collect(),
    }
}

/// Build the surface from summaries (all of one law and area definition).
pub fn build_surface(summaries: &[LoadedSummary], opts: &SurfaceOptions) -> Result<DemSurface> {
    let (law, area_definition) = common_law(summaries)?;
    let features = available_features(summaries);
    let points = dem_points(summaries, &features)?;
    let on_d = |p: &DemPoint| rel(p.ff, opts.ff_center) <= opts.ff_rel_tol;
    let on_ff = |p: &DemPoint| rel(p.d_m, opts.d_center_m) <= opts.d_rel_tol;
    let first = |p: &DemPoint| p.summaries[0].path.clone();
    let center = points
        .iter()
        .filter(|p| on_d(p) && on_ff(p))
        .min_by(|a, b| rel(a.ff, opts.ff_center).total_cmp(&rel(b.ff, opts.ff_center)));
    let Some(center) = center else {
        bail!(
            "no DEM summary at the centre of the cross (d = {} mm, ff = {}): the surface needs it to join the d and ff series",
            opts.d_center_m * 1e3,
            opts.ff_center
        );
    };
    let mut ignored = Vec::new();
    // d series: one node per distinct d (the one nearest ff_c).
    let mut d_pts: Vec<&DemPoint> = Vec::new();
    for p in points.iter().filter(|p| on_d(p)) {
        let dup = d_pts
            .iter()
            .position(|q| rel(q.d_m, p.d_m) <= opts.d_rel_tol);
        match dup {
            None => d_pts.push(p),
            Some(i) => {
                let keep_new = std::ptr::eq(p, center)
                    || (!std::ptr::eq(d_pts[i], center)
                        && rel(p.ff, opts.ff_center) < rel(d_pts[i].ff, opts.ff_center));
                let (kept, dropped) = if keep_new {
                    (p, d_pts[i])
                } else {
                    (d_pts[i], p)
                };
                ignored.push(format!(
                    "{}: same d as {} on the d series, farther from ff = {}",
                    first(dropped),
                    first(kept),
                    opts.ff_center
                ));
                d_pts[i] = kept;
            }
        }
    }
    let ff_pts: Vec<&DemPoint> = points.iter().filter(|p| on_ff(p)).collect();
    for p in points.iter().filter(|p| !on_d(p) && !on_ff(p)) {
        ignored.push(format!(
            "{}: d = {} mm, ff = {:.4} is off the cross (neither ff ~ {} nor d ~ {} mm)",
            first(p),
            p.d_m * 1e3,
            p.ff,
            opts.ff_center,
            opts.d_center_m * 1e3
        ));
    }
    let d_series = series(&d_pts, "ln_d_m", |p| p.d_m.ln(), &features);
    let ff_series = series(&ff_pts, "ff", |p| p.ff, &features);
    let rules = features
        .iter()
        .map(|f| {
            let all_pos = d_series.values_si[f]
                .iter()
                .chain(&ff_series.values_si[f])
                .all(|v| *v > 0.0);
            (
                *f,
                if all_pos {
                    Combine::Multiplicative
                } else {
                    Combine::Additive
                },
            )
        })
        .collect();
    let bounds = Bounds {
        d_min_m: d_pts.iter().map(|p| p.d_m).fold(f64::INFINITY, f64::min),
        d_max_m: d_pts
            .iter()
            .map(|p| p.d_m)
            .fold(f64::NEG_INFINITY, f64::max),
        ff_min: ff_series.x[0],
        ff_max: *ff_series.x.last().unwrap(),
    };
    Ok(DemSurface {
        schema: SURFACE_SCHEMA.into(),
        crate_version: env!("CARGO_PKG_VERSION").into(),
        law,
        area_definition,
        center: node(center),
        d_series,
        ff_series,
        rules,
        bounds,
        interpolation: "monotone piecewise-cubic Hermite (PCHIP, Fritsch-Carlson 1980 with Fritsch-Butland slopes) in ln d along the d series and in ff along the ff series; exact at nodes, no overshoot between nodes; 2 nodes = linear, 1 node = constant".into(),
        combination: "q(d, ff) = q_d(d) * q_ff(ff) / q_c when every node value of q is > 0 (multiplicative), else q_d(d) + q_ff(ff) - q_c clamped to [0, 1] for fractions and >= 0 otherwise (additive); q_c is the centre node; the d series is taken to lie at ff = ff of the centre node".into(),
        ignored,
        summaries: summaries.iter().map(|s| s.reference()).collect(),
        options: opts.clone(),
    })
}

/// Load summaries under `dem_dir`, build the surface and write it atomically to `out`.
pub fn surface_to_file(dem_dir: &Path, out: &Path, opts: &SurfaceOptions) -> Result<DemSurface> {
    let s = build_surface(&load_summaries(dem_dir)?, opts)?;
    super::io::write_json_atomic(out, &s)?;
    Ok(s)
}

impl DemSurface {
    /// Check (d, ff) against the bounds; the error names the bound and the way out.
    pub fn check_bounds(&self, d_m: f64, ff: f64) -> Result<(), OutOfBounds> {
        let b = &self.bounds;
        let slack = 1e-9;
        let what = if !d_m.is_finite() || !ff.is_finite() {
            Some(("d_min", "d and ff must be finite numbers".to_string()))
        } else if d_m < b.d_min_m * (1.0 - slack) {
            Some((
                "d_min",
                format!(
                    "d = {} mm is below the smallest d of the DEM surface, {} mm",
                    d_m * 1e3,
                    b.d_min_m * 1e3
                ),
            ))
        } else if d_m > b.d_max_m * (1.0 + slack) {
            Some((
                "d_max",
                format!(
                    "d = {} mm is above the largest d of the DEM surface, {} mm",
                    d_m * 1e3,
                    b.d_max_m * 1e3
                ),
            ))
        } else if ff < b.ff_min * (1.0 - slack) {
            Some((
                "ff_min",
                format!(
                    "ff = {ff} is below the smallest ff of the DEM surface, {:.4}",
                    b.ff_min
                ),
            ))
        } else if ff > b.ff_max * (1.0 + slack) {
            Some((
                "ff_max",
                format!(
                    "ff = {ff} is above the largest ff of the DEM surface, {:.4}",
                    b.ff_max
                ),
            ))
        } else {
            None
        };
        match what {
            None => Ok(()),
            Some((bound, m)) => Err(OutOfBounds {
                bound,
                message: format!(
                    "{m} (surface bounds: d {}..{} mm, ff {:.4}..{:.4}, law {}); use `bic predict --simulate` to run the DEM for this condition",
                    b.d_min_m * 1e3,
                    b.d_max_m * 1e3,
                    b.ff_min,
                    b.ff_max,
                    self.law
                ),
            }),
        }
    }

    /// Interpolated DEM statistics at (d, ff).
    pub fn query(&self, d_m: f64, ff: f64) -> Result<SurfaceValue, OutOfBounds> {
        self.check_bounds(d_m, ff)?;
        let b = &self.bounds;
        let (d_m, ff) = (
            d_m.clamp(b.d_min_m, b.d_max_m),
            ff.clamp(b.ff_min, b.ff_max),
        );
        let (dc, ffc) = (self.center.d_m, self.center.ff);
        let mut values_si = FeatureValues::new();
        for (f, rule) in &self.rules {
            let qd = self.d_series.eval(*f, d_m.ln());
            let qf = self.ff_series.eval(*f, ff);
            let qc = self.d_series.eval(*f, dc.ln());
            let v = if ff == ffc {
                qd
            } else if d_m == dc {
                qf
            } else {
                match rule {
                    Combine::Multiplicative => qd * qf / qc,
                    Combine::Additive => {
                        let v = qd + qf - qc;
                        match f {
                            Feature::FractionAbove(_) => v.clamp(0.0, 1.0),
                            _ => v.max(0.0),
                        }
                    }
                }
            };
            values_si.insert(*f, v);
        }
        let o = &self.options;
        let on_cross = rel(ff, ffc) <= o.ff_rel_tol || rel(d_m, dc) <= o.d_rel_tol;
        Ok(SurfaceValue {
            values_si,
            on_cross,
        })
    }
}

impl fmt::Display for DemSurface {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = &self.bounds;
        writeln!(
            f,
            "DEM surface (law {}, area {}), centre d = {} mm, ff = {:.4}",
            self.law,
            self.area_definition,
            self.center.d_m * 1e3,
            self.center.ff
        )?;
        writeln!(
            f,
            "  d series: {} nodes, d {}..{} mm; ff series: {} nodes, ff {:.4}..{:.4}",
            self.d_series.x.len(),
            b.d_min_m * 1e3,
            b.d_max_m * 1e3,
            self.ff_series.x.len(),
            b.ff_min,
            b.ff_max
        )?;
        write!(
            f,
            "  {} summaries used, {} ignored",
            self.summaries.len() - self.ignored.len(),
            self.ignored.len()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adhesion::features::tests::loaded;
    use crate::adhesion::model::tests::{grid_summaries, GRID};

    #[test]
    fn reproduces_grid_points_exactly() {
        let s = build_surface(&grid_summaries(), &SurfaceOptions::default()).unwrap();
        assert_eq!(s.d_series.x.len(), 7);
        assert_eq!(s.ff_series.x.len(), 6);
        assert!(s.ignored.is_empty(), "{:?}", s.ignored);
        for &(d, _, ff, st) in &GRID {
            // d-series nodes sit at the centre's ff; ff-series nodes at the centre's d.
            let (qd, qff) = if (d - 5.0).abs() < 1e-12 {
                (d * 1e-3, ff)
            } else {
                (d * 1e-3, s.center.ff)
            };
            let v = s.query(qd, qff).unwrap();
            assert_eq!(
                v.values_si[&Feature::StressPeakMeanMpa],
                st * 1e6,
                "d {d} ff {ff}"
            );
            assert!(v.on_cross);
        }
        assert_eq!(
            s.rules[&Feature::StressPeakMeanMpa],
            Combine::Multiplicative
        );
    }

    #[test]
    fn monotone_data_stay_monotone_and_off_cross_rule_holds() {
        let s = build_surface(&grid_summaries(), &SurfaceOptions::default()).unwrap();
        let f = Feature::StressPeakMeanMpa;
        let mut prev = 0.0;
        for i in 0..=400 {
            let d = (1e-3f64.ln() + (25e-3f64.ln() - 1e-3f64.ln()) * i as f64 / 400.0).exp();
            let v = s.query(d, s.center.ff).unwrap().values_si[&f];
            assert!(v >= prev, "stress falls at d = {d}");
            assert!((2.5e9..=6.1e9).contains(&v));
            prev = v;
        }
        let mut prev = f64::INFINITY;
        for i in 0..=400 {
            let ff = 0.093 + (0.44 - 0.093) * i as f64 / 400.0;
            let v = s.query(5e-3, ff).unwrap().values_si[&f];
            assert!(v <= prev, "stress rises at ff = {ff}");
            prev = v;
        }
        // Off the cross: q_d(10 mm) * q_ff(0.44) / q_c = 6000 * 3300 / 4300 MPa.
        let v = s.query(10e-3, 0.44).unwrap();
        assert!(!v.on_cross);
        assert!((v.values_si[&f] - 6000e6 * 3300.0 / 4300.0).abs() < 1.0);
    }

    #[test]
    fn additive_rule_for_quantities_with_zeros_and_ignored_points() {
        let mut sums = grid_summaries();
        // A zero fraction on one node forces the additive rule for that quantity.
        sums[0]
            .summary
            .top
            .fraction_peak_above_mpa
            .insert("6000".into(), 0.0);
        sums.push(loaded(10.0, 40, 0.44, 7000.0, "dem/off/summary.json"));
        sums.push(loaded(5.0, 125, 0.1866, 4200.0, "dem/d5_n125/summary.json"));
        let s = build_surface(&sums, &SurfaceOptions::default()).unwrap();
        assert_eq!(s.rules[&Feature::FractionAbove(6000)], Combine::Additive);
        assert_eq!(s.ignored.len(), 2, "{:?}", s.ignored);
        assert!(s
            .ignored
            .iter()
            .any(|m| m.contains("dem/off/summary.json") && m.contains("off the cross")));
        assert!(s
            .ignored
            .iter()
            .any(|m| m.contains("d5_n125") && m.contains("same d")));
        assert_eq!(s.center.balls, 127);
        // ... but the 125-ball point is an extra ff-series node.
        assert_eq!(s.ff_series.x.len(), 7);
        let v = s.query(1.5e-3, 0.44).unwrap().values_si[&Feature::FractionAbove(6000)];
        assert!((0.0..=1.0).contains(&v));
    }

    #[test]
    fn out_of_bounds_names_the_bound_and_suggests_simulate() {
        let s = build_surface(&grid_summaries(), &SurfaceOptions::default()).unwrap();
        for (d, ff, bound) in [
            (0.5e-3, 0.19, "d_min"),
            (30e-3, 0.19, "d_max"),
            (5e-3, 0.05, "ff_min"),
            (5e-3, 0.5, "ff_max"),
        ] {
            let e = s.query(d, ff).unwrap_err();
            assert_eq!(e.bound, bound);
            assert!(
                e.message.contains("bic predict --simulate"),
                "{}",
                e.message
            );
        }
        assert!(s.query(25e-3, 0.44).is_ok());
        let no_centre: Vec<_> = grid_summaries()
            .into_iter()
            .filter(|x| x.summary.condition.balls != 127)
            .collect();
        assert!(build_surface(&no_centre, &SurfaceOptions::default())
            .unwrap_err()
            .to_string()
            .contains("centre"));
    }

    #[test]
    fn artifact_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let dem = dir.path().join("dem");
        for &(d, n, ff, st) in &GRID {
            let p = dem.join(format!("d{d}_ff{ff}"));
            std::fs::create_dir_all(&p).unwrap();
            std::fs::write(
                p.join("summary.json"),
                crate::adhesion::summary::tests::fixture_json(d, n, ff, st),
            )
            .unwrap();
        }
        let out = dir.path().join("models/dem_surface.json");
        let s = surface_to_file(&dem, &out, &SurfaceOptions::default()).unwrap();
        let back: DemSurface = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.query(3e-3, 0.3).unwrap(), s.query(3e-3, 0.3).unwrap());
    }
}
