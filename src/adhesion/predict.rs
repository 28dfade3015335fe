//! What the CLI calls: `predict` (DEM statistics from the response surface),
//! `predict_from_summary` (from a fresh simulation), `recommend`, and artifact loaders.
//! Each result is serde-serialisable (design.md keys) and has a human `Display`.
//!
//! Pass line: ISO 13779-2 asks >= 15 MPa tensile adhesion. `passes_iso_13779_15mpa` is
//! "predicted mean >= 15 MPa"; `lower_bound_passes_iso_13779_15mpa` says whether the
//! lower end of the prediction interval clears it too (the conservative reading). Both
//! are null for a model of a non-tensile method (scratch critical load, N).

use super::data::AdhesionUnit;
use super::features::{Feature, FeatureValues};
use super::model::{AdhesionModel, MODEL_SCHEMA};
use super::summary::{DemSummary, SummaryRef};
use super::surface::{DemSurface, SURFACE_SCHEMA};
use super::ILLUSTRATIVE_BANNER;
use crate::consts::ISO_13779_ADHESION_PA;
use crate::dem::material::Material;
use crate::process::condition::{Amount, Chamber, Condition, Vibration, FF_CONVENTION};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

/// The operating condition as reported (design.md `condition` keys).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionOut {
    pub d_mm: f64,
    pub balls: usize,
    pub mass_g: f64,
    pub ff: f64,
    pub ff_convention: String,
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub law: String,
    pub area_definition: String,
}

/// The DEM statistics a prediction used and where they came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemUsed {
    /// "surface" or "simulated".
    pub source: String,
    pub law: String,
    pub area_definition: String,
    /// Surface only: whether (d, ff) lies on the simulated cross.
    pub on_cross: Option<bool>,
    /// Simulated only: the summary file, when known.
    pub summary: Option<SummaryRef>,
    /// Values in the unit each key names (MPa for `_mpa`).
    pub stats: BTreeMap<String, f64>,
}

/// Tensile adhesion estimate, MPa.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdhesionMpa {
    pub mean: f64,
    pub lower_mpa: f64,
    pub upper_mpa: f64,
    /// Interval recipe: "ols_t" or "loo_residual_t".
    pub interval: String,
    pub level: f64,
}

/// Scratch critical load estimate, N.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdhesionN {
    pub mean: f64,
    pub lower_n: f64,
    pub upper_n: f64,
    pub interval: String,
    pub level: f64,
}

/// One prediction (`bic predict --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    pub condition: ConditionOut,
    pub dem: DemUsed,
    /// Null for a scratch-load model.
    pub adhesion_mpa: Option<AdhesionMpa>,
    /// Only for a scratch-load model.
    pub adhesion_n: Option<AdhesionN>,
    pub test_method: String,
    /// Predicted mean >= 15 MPa (null for non-tensile models).
    pub passes_iso_13779_15mpa: Option<bool>,
    /// Lower bound of the prediction interval >= 15 MPa.
    pub lower_bound_passes_iso_13779_15mpa: Option<bool>,
    pub data_is_illustrative: bool,
    /// Model id: SHA-256 of the model artifact's compact JSON.
    pub model: String,
    pub warnings: Vec<String>,
}

fn stats_out(values: &FeatureValues) -> BTreeMap<String, f64> {
    values
        .iter()
        .map(|(f, v)| (f.name(), f.si_to_key(*v)))
        .collect()
}

fn condition_out(c: &Condition, law: &str, area: &str) -> ConditionOut {
    ConditionOut {
        d_mm: c.diameter_m * 1e3,
        balls: c.balls,
        mass_g: c.mass_kg * 1e3,
        ff: c.ff,
        ff_convention: FF_CONVENTION.into(),
        amplitude_m: c.vibration.amplitude_m,
        frequency_hz: c.vibration.frequency_hz,
        law: law.into(),
        area_definition: area.into(),
    }
}

fn check_law(model: &AdhesionModel, law: &str, area: &str, what: &str) -> Result<()> {
    if model.dem.law != law || model.dem.area_definition != area {
        bail!(
            "the adhesion model was fitted on DEM law {} / area {}, but the {what} uses law {law} / area {area}: \
             stress scales differ between laws; rerun `bic fit` on one law or simulate with the model's law",
            model.dem.law,
            model.dem.area_definition
        );
    }
    Ok(())
}

fn finish(
    model: &AdhesionModel,
    condition: ConditionOut,
    dem: DemUsed,
    values: &FeatureValues,
    mut warnings: Vec<String>,
) -> Result<Prediction> {
    let (p, w) = model.predict_values(values)?;
    warnings.extend(w);
    let interval = model.interval.method.clone();
    let level = model.interval.level;
    let (adhesion_mpa, adhesion_n, pass, lower_pass) = match model.data_unit {
        AdhesionUnit::MPa => (
            Some(AdhesionMpa {
                mean: p.mean_si / 1e6,
                lower_mpa: p.lower_si / 1e6,
                upper_mpa: p.upper_si / 1e6,
                interval,
                level,
            }),
            None,
            Some(p.mean_si >= ISO_13779_ADHESION_PA),
            Some(p.lower_si >= ISO_13779_ADHESION_PA),
        ),
        AdhesionUnit::N => (
            None,
            Some(AdhesionN {
                mean: p.mean_si,
                lower_n: p.lower_si,
                upper_n: p.upper_si,
                interval,
                level,
            }),
            None,
            None,
        ),
    };
    if p.lower_si < 0.0 {
        warnings.push(
            "the interval's lower bound is below zero: the model is very uncertain here".into(),
        );
    }
    Ok(Prediction {
        condition,
        dem,
        adhesion_mpa,
        adhesion_n,
        test_method: model.test_method.to_string(),
        passes_iso_13779_15mpa: pass,
        lower_bound_passes_iso_13779_15mpa: lower_pass,
        data_is_illustrative: model.data_is_illustrative,
        model: model.id(),
        warnings,
    })
}

/// Predict adhesion at (d, ff) with DEM statistics from the response surface.
pub fn predict(
    d_m: f64,
    ff: f64,
    model: &AdhesionModel,
    surface: &DemSurface,
) -> Result<Prediction> {
    check_law(model, &surface.law, &surface.area_definition, "DEM surface")?;
    let c = Condition::paper(d_m, Amount::FillFraction(ff)).map_err(anyhow::Error::new)?;
    let sv = surface.query(d_m, ff).map_err(anyhow::Error::new)?;
    let mut warnings = Vec::new();
    if !sv.on_cross {
        warnings.push(format!(
            "(d, ff) is off the simulated cross (d series at ff = {:.4}, ff series at d = {} mm): DEM statistics come from the separable rule, not a simulation; `bic predict --simulate` checks them",
            surface.center.ff,
            surface.center.d_m * 1e3
        ));
    }
    let dem = DemUsed {
        source: "surface".into(),
        law: surface.law.clone(),
        area_definition: surface.area_definition.clone(),
        on_cross: Some(sv.on_cross),
        summary: None,
        stats: stats_out(&sv.values_si),
    };
    finish(
        model,
        condition_out(&c, &surface.law, &surface.area_definition),
        dem,
        &sv.values_si,
        warnings,
    )
}

/// Predict adhesion with DEM statistics from a fresh simulation's summary
/// (`bic predict --simulate`); `summary_ref` records its file and hash when written.
pub fn predict_from_summary(
    summary: &DemSummary,
    summary_ref: Option<SummaryRef>,
    model: &AdhesionModel,
) -> Result<Prediction> {
    let sc = &summary.condition;
    check_law(model, &sc.law, &sc.area_definition, "simulation")?;
    let vib = Vibration {
        amplitude_m: sc.amplitude_m,
        frequency_hz: sc.frequency_hz,
    };
    let c = Condition::new(
        sc.d_mm * 1e-3,
        Amount::Balls(sc.balls),
        Chamber::default(),
        vib,
        Material::zro2(),
    )
    .map_err(anyhow::Error::new)?;
    let loaded = super::summary::LoadedSummary {
        path: summary_ref
            .as_ref()
            .map_or("(simulated)".into(), |r| r.path.clone().into()),
        sha256: summary_ref
            .as_ref()
            .map_or(String::new(), |r| r.sha256.clone()),
        summary: summary.clone(),
    };
    let mut values = FeatureValues::new();
    let mut all = super::features::available_features(std::slice::from_ref(&loaded));
    all.extend(model.feature_list());
    for f in all {
        values.insert(f, f.value_si(&loaded)?);
    }
    let dem = DemUsed {
        source: "simulated".into(),
        law: sc.law.clone(),
        area_definition: sc.area_definition.clone(),
        on_cross: None,
        summary: summary_ref,
        stats: stats_out(&values),
    };
    finish(
        model,
        condition_out(&c, &sc.law, &sc.area_definition),
        dem,
        &values,
        vec![],
    )
}

fn fmt_bool(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => "passes",
        Some(false) => "fails",
        None => "n/a",
    }
}

impl fmt::Display for Prediction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.data_is_illustrative {
            writeln!(f, "*** {ILLUSTRATIVE_BANNER}: the adhesion model was fitted to generated values; do not use the numbers below as measurements ***")?;
        }
        let c = &self.condition;
        writeln!(
            f,
            "condition: d = {} mm, {} balls ({:.1} g), ff = {:.4}",
            c.d_mm, c.balls, c.mass_g, c.ff
        )?;
        let on = match self.dem.on_cross {
            Some(false) => ", off the simulated cross",
            _ => "",
        };
        writeln!(
            f,
            "DEM ({}, law {}, area {}{on}):",
            self.dem.source, self.dem.law, self.dem.area_definition
        )?;
        for key in [
            "stress_peak_mean_mpa",
            "stress_peak_p90_mpa",
            "stress_peak_max_mpa",
            "top_impacts_per_s",
            "ke_rel_j_per_s",
            "ke_lab_j_per_s",
        ] {
            if let Some(v) = self.dem.stats.get(key) {
                writeln!(f, "  {key} = {v:.4}")?;
            }
        }
        if let Some(a) = &self.adhesion_mpa {
            writeln!(
                f,
                "adhesion ({}): {:.1} MPa, {:.0} % prediction interval {:.1} .. {:.1} MPa ({})",
                self.test_method,
                a.mean,
                a.level * 100.0,
                a.lower_mpa,
                a.upper_mpa,
                a.interval
            )?;
            writeln!(
                f,
                "ISO 13779-2 (>= 15 MPa): mean {}; lower bound {}",
                fmt_bool(self.passes_iso_13779_15mpa),
                fmt_bool(self.lower_bound_passes_iso_13779_15mpa)
            )?;
        }
        if let Some(a) = &self.adhesion_n {
            writeln!(
                f,
                "{}: {:.2} N, {:.0} % prediction interval {:.2} .. {:.2} N ({}); the ISO 13779-2 pass line applies to tensile adhesion only",
                self.test_method, a.mean, a.level * 100.0, a.lower_n, a.upper_n, a.interval
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        write!(f, "model {}", &self.model[..12.min(self.model.len())])?;
        if self.data_is_illustrative {
            write!(f, "\n*** {ILLUSTRATIVE_BANNER} ***")?;
        }
        Ok(())
    }
}

/// One ranked condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ranked {
    pub rank: usize,
    pub prediction: Prediction,
}

/// Result of `recommend` (`bic recommend --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recommendation {
    pub criterion: String,
    pub d_range_mm: (f64, f64),
    pub balls_range: (usize, usize),
    pub evaluated: usize,
    /// Grid points left out: ball count outside the range, condition invalid, or the
    /// resolved ff outside the surface.
    pub skipped: usize,
    pub data_is_illustrative: bool,
    pub model: String,
    pub ranked: Vec<Ranked>,
}

/// Grid size per axis used by [`recommend`].
pub const RECOMMEND_GRID: usize = 41;

/// Rank conditions on a grid (41 log-spaced d in `d_range_m` within the surface bounds,
/// x 41 ff over the surface's ff range; one entry per distinct (d, balls)) by the lower
/// bound of the prediction interval, then the mean.
pub fn recommend(
    model: &AdhesionModel,
    surface: &DemSurface,
    min_balls: usize,
    max_balls: usize,
    d_range_m: (f64, f64),
) -> Result<Recommendation> {
    check_law(model, &surface.law, &surface.area_definition, "DEM surface")?;
    if min_balls > max_balls || max_balls == 0 {
        bail!("balls range {min_balls}..{max_balls} is empty");
    }
    let b = &surface.bounds;
    let lo = d_range_m.0.max(b.d_min_m);
    let hi = d_range_m.1.min(b.d_max_m);
    if lo.is_nan() || hi.is_nan() || lo > hi {
        bail!(
            "d range {}..{} mm does not overlap the DEM surface (d {}..{} mm); use `bic predict --simulate` for conditions outside it",
            d_range_m.0 * 1e3,
            d_range_m.1 * 1e3,
            b.d_min_m * 1e3,
            b.d_max_m * 1e3
        );
    }
    let g = RECOMMEND_GRID;
    let frac = |i: usize| {
        if g > 1 {
            i as f64 / (g - 1) as f64
        } else {
            0.0
        }
    };
    let mut seen = std::collections::BTreeSet::new();
    let (mut out, mut skipped) = (Vec::new(), 0);
    for i in 0..g {
        let d = if hi > lo {
            (lo.ln() + (hi.ln() - lo.ln()) * frac(i)).exp()
        } else {
            lo
        };
        for j in 0..g {
            let ff = b.ff_min + (b.ff_max - b.ff_min) * frac(j);
            let Ok(c) = Condition::paper(d, Amount::FillFraction(ff)) else {
                skipped += 1;
                continue;
            };
            if c.balls < min_balls || c.balls > max_balls || surface.check_bounds(d, c.ff).is_err()
            {
                skipped += 1;
                continue;
            }
            if !seen.insert((i, c.balls)) {
                continue;
            }
            out.push(predict(d, c.ff, model, surface)?);
        }
        if hi <= lo {
            break;
        }
    }
    let key = |p: &Prediction| match (&p.adhesion_mpa, &p.adhesion_n) {
        (Some(a), _) => (a.lower_mpa, a.mean),
        (None, Some(a)) => (a.lower_n, a.mean),
        _ => (f64::NAN, f64::NAN),
    };
    out.sort_by(|a, b| {
        let (ka, kb) = (key(a), key(b));
        kb.0.total_cmp(&ka.0)
            .then(kb.1.total_cmp(&ka.1))
            .then(a.condition.d_mm.total_cmp(&b.condition.d_mm))
            .then(a.condition.balls.cmp(&b.condition.balls))
    });
    let evaluated = out.len();
    Ok(Recommendation {
        criterion: format!(
            "lower bound of the {:.0} % prediction interval, then mean; DEM statistics from the surface (off-cross points use its separable rule)",
            model.interval.level * 100.0
        ),
        d_range_mm: (lo * 1e3, hi * 1e3),
        balls_range: (min_balls, max_balls),
        evaluated,
        skipped,
        data_is_illustrative: model.data_is_illustrative,
        model: model.id(),
        ranked: out.into_iter().enumerate().map(|(k, p)| Ranked { rank: k + 1, prediction: p }).collect(),
    })
}

impl fmt::Display for Recommendation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.data_is_illustrative {
            writeln!(f, "*** {ILLUSTRATIVE_BANNER}: the ranking comes from a model fitted to generated values ***")?;
        }
        writeln!(
            f,
            "{} conditions (d {:.2}..{:.2} mm, {}..{} balls), ranked by {}",
            self.evaluated,
            self.d_range_mm.0,
            self.d_range_mm.1,
            self.balls_range.0,
            self.balls_range.1,
            self.criterion
        )?;
        writeln!(
            f,
            "rank    d_mm  balls      ff  mean   lower  upper  on_cross"
        )?;
        for r in self.ranked.iter().take(10) {
            let p = &r.prediction;
            let (m, lo, up, u) = match (&p.adhesion_mpa, &p.adhesion_n) {
                (Some(a), _) => (a.mean, a.lower_mpa, a.upper_mpa, "MPa"),
                (None, Some(a)) => (a.mean, a.lower_n, a.upper_n, "N"),
                _ => (f64::NAN, f64::NAN, f64::NAN, ""),
            };
            writeln!(
                f,
                "{:>4} {:>7.3} {:>6} {:>7.4} {:>5.1} {:>7.1} {:>6.1} {u} {}",
                r.rank,
                p.condition.d_mm,
                p.condition.balls,
                p.condition.ff,
                m,
                lo,
                up,
                p.dem.on_cross.unwrap_or(true)
            )?;
        }
        write!(f, "model {}", &self.model[..12.min(self.model.len())])?;
        if self.data_is_illustrative {
            write!(f, "\n*** {ILLUSTRATIVE_BANNER} ***")?;
        }
        Ok(())
    }
}

fn load_artifact<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
    schema_of: impl Fn(&T) -> &str,
    schema: &str,
) -> Result<T> {
    let bytes = std::fs::read(path).with_context(|| {
        format!(
            "cannot read the {what} {}: run `bic fit` to produce it",
            path.display()
        )
    })?;
    let v: T = serde_json::from_slice(&bytes).with_context(|| {
        format!(
            "{} is not a valid {what} (written by another version?): rerun `bic fit` to produce it",
            path.display()
        )
    })?;
    if schema_of(&v) != schema {
        bail!(
            "{} has schema {}, this bic reads {schema}: rerun `bic fit`",
            path.display(),
            schema_of(&v)
        );
    }
    Ok(v)
}

/// Load `models/adhesion.json` (written by `bic fit`).
pub fn load_model(path: &Path) -> Result<AdhesionModel> {
    load_artifact(
        path,
        "adhesion model",
        |m: &AdhesionModel| &m.schema,
        MODEL_SCHEMA,
    )
}

/// Load `models/dem_surface.json` (written by `bic fit`).
pub fn load_surface(path: &Path) -> Result<DemSurface> {
    load_artifact(
        path,
        "DEM surface",
        |s: &DemSurface| &s.schema,
        SURFACE_SCHEMA,
    )
}

/// The features a model needs, for a message before a simulation.
pub fn required_features(model: &AdhesionModel) -> Vec<Feature> {
    model.feature_list()
}

#[cfg(test)]
#[path = "predict_tests.rs"]
mod tests;
