//! What the CLI calls: `predict` (DEM statistics from the response surface),
//! `predict_from_summary` (from a fresh simulation), `recommend`, and artifact loaders.
//! Each result is serde-serialisable (design.md keys) and has a human `Display`.
//!
//! Every condition passes `process::feasibility` first, and the surface answers only
//! inside the simulated design. The interval combines three independent parts in
//! quadrature (docs/adhesion.md §6): the regression's prediction interval, the DEM seed
//! spread at the condition and the surface's interpolation error, the latter two
//! propagated through the model's coefficients and scaled by the normal quantile of the
//! level.
//!
//! Pass line: ISO 13779-2 asks >= 15 MPa tensile adhesion. `passes_iso_13779_15mpa` is
//! "predicted mean >= 15 MPa"; `lower_bound_passes_iso_13779_15mpa` says whether the
//! lower end of the combined interval clears it too (the conservative reading). Both are
//! null for a model of a non-tensile method (scratch critical load, N).

use super::data::AdhesionUnit;
use super::features::{Feature, FeatureValues};
use super::model::{AdhesionModel, MODEL_SCHEMA};
use super::summary::{CoverageDef, SummaryRef};
use super::surface::{DemSurface, SurfaceIndex, SURFACE_SCHEMA};
use super::ILLUSTRATIVE_BANNER;
use super::{Error, Result};
use crate::consts::{FF_REFERENCE_VOLUME_M3, ISO_13779_ADHESION_PA};
use crate::dem::material::Material;
use crate::dem::LawConfig;
use crate::process::condition::{Amount, Chamber, Condition, Vibration, FF_CONVENTION};
use crate::process::feasibility::{self, Feasibility};
use crate::process::protocol::{ProcessRun, Protocol};
use crate::process::summary_schema::Summary;
use crate::process::sweep::{self, Outcome};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// The operating condition as reported (design.md `condition` keys). Not the summary's
/// `ConditionOut`: `bic predict --json` gives these keys only, for a condition that may
/// never have run (no chamber, law coefficients or substrate to report).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictedCondition {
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
    /// Surface only: whether (d, balls) is a simulated node of the design.
    pub at_node: Option<bool>,
    /// Surface only: the nodes interpolated between, with their natural-neighbour weights.
    pub nodes: Vec<NodeWeight>,
    /// Simulated only: the summary file, when known.
    pub summary: Option<SummaryRef>,
    /// Values in the unit each key names (MPa for `_mpa`), all from one distribution
    /// per condition on the surrogate path (docs/surrogate.md §1).
    pub stats: BTreeMap<String, f64>,
    /// The surrogate's 95 % interval of each statistic, same units (empty when simulated
    /// or on the natural-neighbour path).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub stats_interval_95: BTreeMap<String, Interval95>,
    /// Uniformity and coverage time of the substrate, when the DEM carries them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substrate: Option<SubstrateUsed>,
}

/// A 95 % interval in the unit of its key.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval95 {
    pub lower: f64,
    pub upper: f64,
}

/// How long the substrate takes to be covered (design.md `coverage_time_s`): `value` is
/// null when the share is never reached (`attainable_share` below it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageTimeOut {
    pub value: Option<f64>,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    /// Share of the disc ever hit at the definition's stress (its 95 % interval).
    pub attainable_share: Option<f64>,
    pub attainable_share_lower: Option<f64>,
    pub attainable_share_upper: Option<f64>,
    pub k_impacts: u32,
    pub stress_threshold_mpa: f64,
    pub area_share: f64,
}

/// Where and how long the substrate is hammered at this condition (issue 21's statistics).
/// Not the summary's `SubstrateOut`: a surface prediction has only these statistics,
/// each with its uncertainty, and `bic predict --json` keeps these keys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubstrateUsed {
    pub uniformity_cv: Option<ValueSd>,
    pub coverage_time_s: Option<ValueSd>,
    /// The thresholds of `coverage_time_s`.
    pub coverage: Option<CoverageDef>,
}

/// A value with its one-sigma uncertainty from the DEM (seed standard error and
/// interpolation error in quadrature; None from a single fresh run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValueSd {
    pub value: f64,
    pub sd: Option<f64>,
}

/// The substrate block from surface values (SI), or None when they are absent.
fn substrate_out(
    values: &FeatureValues,
    sd: impl Fn(Feature) -> Option<f64>,
    coverage: Option<CoverageDef>,
) -> Option<SubstrateUsed> {
    let get = |f: Feature| {
        values.get(&f).map(|&v| ValueSd {
            value: v,
            sd: sd(f),
        })
    };
    let out = SubstrateUsed {
        uniformity_cv: get(Feature::UniformityCv),
        coverage_time_s: get(Feature::CoverageTimeS),
        coverage: coverage.filter(|_| values.contains_key(&Feature::CoverageTimeS)),
    };
    (out.uniformity_cv.is_some() || out.coverage_time_s.is_some()).then_some(out)
}

/// One node behind a surface value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeWeight {
    pub d_mm: f64,
    pub balls: usize,
    pub ff: f64,
    pub seeds: usize,
    pub weight: f64,
}

/// A feature the model uses, at this condition (key units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureUse {
    pub value: f64,
    /// Standard error of the seed mean (0 when unknown).
    pub seed_se: f64,
    /// One-sigma interpolation error of the surface (0 at a node or when simulated).
    pub interpolation_sd: f64,
    /// Model coefficient, target unit per key unit.
    pub coefficient: f64,
}

/// The three parts of the interval and how they are combined (half-widths, in the
/// adhesion unit).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntervalParts {
    pub unit: String,
    pub level: f64,
    /// The regression's prediction interval for a new measurement (t, leverage).
    pub regression_half_width: f64,
    /// z * the seed standard error of the features, through the coefficients.
    pub seed_half_width: f64,
    /// z * the surface's leave-one-out error of the features, through the coefficients.
    pub interpolation_half_width: f64,
    pub combined_half_width: f64,
    pub combination: String,
}

/// Tensile adhesion estimate, MPa.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdhesionMpa {
    pub mean: f64,
    pub lower_mpa: f64,
    pub upper_mpa: f64,
    /// Interval recipe of the regression part: "ols_t" or "loo_residual_t".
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
    pub condition: PredictedCondition,
    pub feasibility: Feasibility,
    pub dem: DemUsed,
    /// The model's features at this condition, by name.
    pub features: BTreeMap<String, FeatureUse>,
    /// Null for a scratch-load model.
    pub adhesion_mpa: Option<AdhesionMpa>,
    /// Only for a scratch-load model.
    pub adhesion_n: Option<AdhesionN>,
    pub interval_parts: IntervalParts,
    pub test_method: String,
    /// Predicted mean >= 15 MPa (null for non-tensile models).
    pub passes_iso_13779_15mpa: Option<bool>,
    /// Lower bound of the combined interval >= 15 MPa.
    pub lower_bound_passes_iso_13779_15mpa: Option<bool>,
    pub data_is_illustrative: bool,
    /// Model id: SHA-256 of the model artifact's compact JSON.
    pub model: String,
    /// Coverage of the substrate (surface path, where the design carries it).
    #[serde(default)]
    pub coverage_time_s: Option<CoverageTimeOut>,
    /// Uniformity CV of the impact density (value), where the design carries it.
    #[serde(default)]
    pub uniformity_cv: Option<f64>,
    /// True when a model feature lies outside its training range.
    #[serde(default)]
    pub extrapolation: bool,
    pub warnings: Vec<String>,
}

impl Prediction {
    /// (lower, mean, upper) in the model's unit.
    pub fn bounds(&self) -> (f64, f64, f64) {
        match (&self.adhesion_mpa, &self.adhesion_n) {
            (Some(a), _) => (a.lower_mpa, a.mean, a.upper_mpa),
            (None, Some(a)) => (a.lower_n, a.mean, a.upper_n),
            _ => (0.0, 0.0, 0.0),
        }
    }
}

fn stats_out(values: &FeatureValues) -> BTreeMap<String, f64> {
    values
        .iter()
        .map(|(f, v)| (f.name(), f.si_to_key(*v)))
        .collect()
}

fn condition_out(c: &Condition, law: &str, area: &str) -> PredictedCondition {
    PredictedCondition {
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
        return Err(Error::Incompatible(format!(
            "the adhesion model was fitted on DEM law {} / area {}, but the {what} uses law {law} / area {area}: \
             stress scales differ between laws; rerun `bic fit` on one law or simulate with the model's law",
            model.dem.law,
            model.dem.area_definition
        )));
    }
    Ok(())
}

/// The normal quantile at the two-sided `level`.
fn z_of(level: f64) -> f64 {
    Normal::new(0.0, 1.0)
        .map(|n| n.inverse_cdf(0.5 + level / 2.0))
        .unwrap_or(1.96)
}

/// What a prediction is made from: the condition, its feasibility, the DEM statistics
/// and their one-sigma uncertainties (SI).
struct Inputs {
    condition: PredictedCondition,
    feasibility: Feasibility,
    dem: DemUsed,
    values: FeatureValues,
    seed_se: FeatureValues,
    interpolation_sd: FeatureValues,
    coverage_time_s: Option<CoverageTimeOut>,
    warnings: Vec<String>,
}

fn finish(model: &AdhesionModel, model_id: &str, inp: Inputs) -> Result<Prediction> {
    let (p, w) = model.predict_values(&inp.values)?;
    let mut warnings = inp.warnings;
    warnings.extend(w);
    let unit = model.data_unit;
    let to_unit = |v: f64| v / unit.to_si();
    let level = model.interval.level;
    let z = z_of(level);
    let (mut var_seed, mut var_interp) = (0.0, 0.0);
    let mut features = BTreeMap::new();
    for c in &model.coefficients {
        let f = c.feature;
        let g = |m: &FeatureValues| m.get(&f).copied().unwrap_or(0.0);
        let (se, isd) = (g(&inp.seed_se), g(&inp.interpolation_sd));
        var_seed += (c.per_si_unit * se).powi(2);
        var_interp += (c.per_si_unit * isd).powi(2);
        let k = f.key_unit().1;
        features.insert(
            f.name(),
            FeatureUse {
                value: f.si_to_key(g(&inp.values)),
                seed_se: f.si_to_key(se),
                interpolation_sd: f.si_to_key(isd),
                coefficient: to_unit(c.per_si_unit * k),
            },
        );
    }
    let h_reg = p.upper_si - p.mean_si;
    let (h_seed, h_interp) = (z * var_seed.sqrt(), z * var_interp.sqrt());
    let half = (h_reg * h_reg + h_seed * h_seed + h_interp * h_interp).sqrt();
    let (mean_si, lower_si, upper_si) = (p.mean_si, p.mean_si - half, p.mean_si + half);
    if ![mean_si, lower_si, upper_si].iter().all(|v| v.is_finite()) {
        return Err(Error::Fit(format!("the prediction is not finite (mean {mean_si}, half-width {half}): the model or the DEM statistics are broken")));
    }
    let interval_parts = IntervalParts {
        unit: unit.as_str().into(),
        level,
        regression_half_width: to_unit(h_reg),
        seed_half_width: to_unit(h_seed),
        interpolation_half_width: to_unit(h_interp),
        combined_half_width: to_unit(half),
        combination: format!(
            "independent parts in quadrature: sqrt(regression^2 + seed^2 + interpolation^2); regression = the model's {} prediction interval, seed and interpolation = z({:.3}) = {z:.3} x the one-sigma feature errors times the model coefficients",
            model.interval.method, level
        ),
    };
    let interval = model.interval.method.clone();
    let (adhesion_mpa, adhesion_n, pass, lower_pass) = match unit {
        AdhesionUnit::MPa => (
            Some(AdhesionMpa {
                mean: mean_si / 1e6,
                lower_mpa: lower_si / 1e6,
                upper_mpa: upper_si / 1e6,
                interval,
                level,
            }),
            None,
            Some(mean_si >= ISO_13779_ADHESION_PA),
            Some(lower_si >= ISO_13779_ADHESION_PA),
        ),
        AdhesionUnit::N => (
            None,
            Some(AdhesionN {
                mean: mean_si,
                lower_n: lower_si,
                upper_n: upper_si,
                interval,
                level,
            }),
            None,
            None,
        ),
    };
    if lower_si < 0.0 {
        warnings.push(
            "the interval's lower bound is below zero: the model is very uncertain here".into(),
        );
    }
    let extrapolation = model.features.iter().any(|d| {
        inp.values
            .get(&d.name)
            .is_some_and(|v| *v < d.min_si || *v > d.max_si)
    });
    let uniformity_cv = inp.values.get(&Feature::UniformityCv).copied();
    Ok(Prediction {
        condition: inp.condition,
        feasibility: inp.feasibility,
        dem: inp.dem,
        features,
        adhesion_mpa,
        adhesion_n,
        interval_parts,
        test_method: model.test_method.to_string(),
        passes_iso_13779_15mpa: pass,
        lower_bound_passes_iso_13779_15mpa: lower_pass,
        data_is_illustrative: model.data_is_illustrative,
        model: model_id.to_string(),
        coverage_time_s: inp.coverage_time_s,
        uniformity_cv,
        extrapolation,
        warnings,
    })
}

/// The condition `bic predict` means: the paper's chamber and vibration, ZrO2 balls.
pub fn paper_condition(d_m: f64, amount: Amount) -> Result<Condition> {
    Ok(Condition::paper(d_m, amount)?)
}

/// Lock `dir` (`NAME.lock` beside it) and check it is new or empty; refuse otherwise,
/// naming what is there.
fn claim_empty_folder(dir: &Path) -> Result<crate::io::FileLock> {
    let refuse = |m: String| Error::Invalid(format!("--out {}: {m}", dir.display()));
    let lock_path = crate::process::run_dir::lock_path(dir).map_err(|e| refuse(e.to_string()))?;
    let lock = crate::io::FileLock::try_acquire(&lock_path, 3)
        .map_err(|e| refuse(format!("cannot take its lock {}: {e}", lock_path.display())))?
        .ok_or_else(|| {
            refuse(format!(
                "another bic run is writing it (lock {})",
                lock_path.display()
            ))
        })?;
    if dir.is_file() {
        return Err(refuse("is a file, not a run folder".into()));
    }
    if let Ok(rd) = std::fs::read_dir(dir) {
        let mut names: Vec<String> = rd
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        if !names.is_empty() {
            names.sort();
            names.truncate(5);
            return Err(refuse(format!(
                "not empty ({} ...): `predict --simulate` writes only into a new or empty folder and never replaces a result; give another --out, or `bic simulate --out DIR [--force]` to manage a run folder",
                names.join(", ")
            )));
        }
    }
    Ok(lock)
}

/// Predict adhesion for a condition with DEM statistics from the response surface.
pub fn predict(c: &Condition, model: &AdhesionModel, surface: &SurfaceIndex) -> Result<Prediction> {
    predict_with_id(c, model, &model.id(), surface)
}

/// [`predict`] with the model's id computed once by the caller (it hashes the artifact).
fn predict_with_id(
    c: &Condition,
    model: &AdhesionModel,
    model_id: &str,
    surface: &SurfaceIndex,
) -> Result<Prediction> {
    let s = surface.surface;
    check_law(model, &s.law, &s.area_definition, "DEM surface")?;
    let feasibility = feasibility::require(c)?;
    let vib = &c.vibration;
    if (vib.amplitude_m - s.amplitude_m).abs() > 1e-9
        || (vib.frequency_hz - s.frequency_hz).abs() > 1e-9
    {
        return Err(Error::Incompatible(format!(
            "the DEM surface was simulated at {} mm / {} Hz, the condition vibrates at {} mm / {} Hz: use `bic predict --simulate`",
            s.amplitude_m * 1e3, s.frequency_hz, vib.amplitude_m * 1e3, vib.frequency_hz
        )));
    }
    let sv = surface.query(c.diameter_m, c.balls, c.ff)?;
    let nodes = sv
        .weights
        .iter()
        .map(|&(i, w)| {
            let n = &s.nodes[i];
            NodeWeight {
                d_mm: n.d_m * 1e3,
                balls: n.balls,
                ff: n.ff,
                seeds: n.seeds(),
                weight: w,
            }
        })
        .collect();
    let mut warnings = sv.warnings.clone();
    if sv.at_node.is_none() {
        warnings.push("between simulated nodes: DEM statistics are interpolated (their error is part of the interval); `bic predict --simulate` runs this condition".into());
    }
    let stats_interval_95 = sv
        .estimates_si
        .iter()
        .map(|(f, e)| {
            (
                f.name(),
                Interval95 {
                    lower: f.si_to_key(e.lower),
                    upper: f.si_to_key(e.upper),
                },
            )
        })
        .collect();
    let coverage_time_s = s.coverage.and_then(|c| {
        let a = sv.attainable_share;
        let t = sv.estimates_si.get(&Feature::CoverageTimeS);
        (a.is_some() || t.is_some()).then(|| CoverageTimeOut {
            value: t.map(|e| e.value),
            lower: t.map(|e| e.lower),
            upper: t.map(|e| e.upper),
            attainable_share: a.map(|e| e.value),
            attainable_share_lower: a.map(|e| e.lower),
            attainable_share_upper: a.map(|e| e.upper),
            k_impacts: c.k_impacts,
            stress_threshold_mpa: c.stress_threshold_mpa,
            area_share: c.area_share,
        })
    });
    let dem = DemUsed {
        source: "surface".into(),
        law: s.law.clone(),
        area_definition: s.area_definition.clone(),
        at_node: Some(sv.at_node.is_some()),
        nodes,
        summary: None,
        stats: stats_out(&sv.values_si),
        stats_interval_95,
        substrate: substrate_out(
            &sv.values_si,
            |f| {
                let se = sv.seed_se_si.get(&f)?;
                let ip = sv.interpolation_sd_si.get(&f)?;
                Some(se.hypot(*ip))
            },
            s.coverage,
        ),
    };
    finish(
        model,
        model_id,
        Inputs {
            condition: condition_out(c, &s.law, &s.area_definition),
            feasibility,
            dem,
            values: sv.values_si,
            seed_se: sv.seed_se_si,
            interpolation_sd: sv.interpolation_sd_si,
            coverage_time_s,
            warnings,
        },
    )
}

/// The default protocol under the model's law and area definition: what
/// `bic predict --simulate` runs.
pub fn simulation_protocol(model: &AdhesionModel) -> Result<Protocol> {
    let invalid = |e: crate::dem::ParseError| Error::Invalid(e.to_string());
    let law = LawConfig::new(model.dem.law.parse().map_err(invalid)?);
    let mut protocol = Protocol::new(law);
    protocol.area = model.dem.area_definition.parse().map_err(invalid)?;
    Ok(protocol)
}

/// Simulate condition `c` under `protocol` (e.g. [`simulation_protocol`]) and predict
/// from that run (`bic predict --simulate`). The run's summary reaches the prediction in
/// memory; with `out` the run also writes its files there (summary.json, CSVs, a
/// checkpoint when stopped). `stop` ends the run early (an error).
pub fn predict_simulated(
    c: Condition,
    protocol: Protocol,
    model: &AdhesionModel,
    out: Option<&Path>,
    stop: &AtomicBool,
) -> Result<Prediction> {
    feasibility::require(&c)?;
    // The run's folder: new or empty (this command has no --resume or --force, so it never
    // replaces anything), and one writer at a time (the sweep's lock).
    let _lock = match out {
        Some(dir) => Some(claim_empty_folder(dir)?),
        None => None,
    };
    let mut run = ProcessRun::new(c, protocol)?;
    let (summary, summary_ref) = match out {
        Some(dir) => match sweep::run_to_dir(
            &mut run,
            dir,
            stop,
            sweep::CHECKPOINT_INTERVAL_S,
            &mut |_, _| {},
        )? {
            Outcome::Completed(s) => {
                let path = dir.join("summary.json");
                let (_, sha256) = super::io::read_with_hash(&path)?;
                let r = SummaryRef {
                    path: path.display().to_string(),
                    sha256,
                };
                (s, Some(r))
            }
            Outcome::Interrupted { .. } => {
                return Err(Error::Interrupted {
                    checkpoint_dir: Some(dir.to_path_buf()),
                })
            }
        },
        None => {
            while !run.is_done() {
                run.advance(2000, stop)?;
                if stop.load(Ordering::Relaxed) {
                    return Err(Error::Interrupted {
                        checkpoint_dir: None,
                    });
                }
            }
            (Box::new(run.summary()), None)
        }
    };
    predict_from_summary(&super::summary::from_run(&summary)?, summary_ref, model)
}

/// Predict adhesion with DEM statistics from a fresh simulation's summary
/// (`bic predict --simulate`); `summary_ref` records its file and hash when written.
pub fn predict_from_summary(
    summary: &Summary,
    summary_ref: Option<SummaryRef>,
    model: &AdhesionModel,
) -> Result<Prediction> {
    let sc = &summary.condition;
    check_law(
        model,
        sc.law.name(),
        sc.area_definition.name(),
        "simulation",
    )?;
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
    )?;
    let feasibility = feasibility::require(&c)?;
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
        law: sc.law.name().into(),
        area_definition: sc.area_definition.name().into(),
        at_node: None,
        nodes: vec![],
        summary: summary_ref,
        stats: stats_out(&values),
        stats_interval_95: BTreeMap::new(),
        substrate: substrate_out(
            &values,
            |_| None,
            super::features::common_coverage(std::slice::from_ref(&loaded)),
        ),
    };
    finish(
        model,
        &model.id(),
        Inputs {
            condition: condition_out(&c, sc.law.name(), sc.area_definition.name()),
            feasibility,
            dem,
            values,
            seed_se: FeatureValues::new(),
            interpolation_sd: FeatureValues::new(),
            coverage_time_s: summary.substrate.as_ref().map(|sub| {
                let c = &sub.map.coverage_time_s;
                CoverageTimeOut {
                    value: c.value,
                    lower: None,
                    upper: None,
                    attainable_share: Some(c.attainable_share),
                    attainable_share_lower: None,
                    attainable_share_upper: None,
                    k_impacts: c.k_impacts,
                    stress_threshold_mpa: c.stress_threshold_mpa,
                    area_share: c.area_share,
                }
            }),
            warnings: vec!["one fresh simulation (one seed): the seed spread is not in the interval; run more seeds (--seed) for it".into()],
        },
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
            "condition: d = {} mm, {} balls ({:.1} g), ff = {:.4}; {}",
            c.d_mm, c.balls, c.mass_g, c.ff, self.feasibility
        )?;
        let how = match self.dem.at_node {
            Some(true) => ", a simulated node".to_string(),
            Some(false) => format!(
                ", interpolated between {}",
                self.dem
                    .nodes
                    .iter()
                    .map(|n| format!("{} mm x {} ({:.3})", n.d_mm, n.balls, n.weight))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            None => String::new(),
        };
        writeln!(
            f,
            "DEM ({}, law {}, area {}{how}):",
            self.dem.source, self.dem.law, self.dem.area_definition
        )?;
        for (key, v) in &self.dem.stats {
            match self.dem.stats_interval_95.get(key) {
                Some(i) => writeln!(f, "  {key} = {v:.4} [{:.4}, {:.4}]", i.lower, i.upper)?,
                None => writeln!(f, "  {key} = {v:.4}")?,
            }
        }
        if !self.dem.stats_interval_95.is_empty() {
            writeln!(f, "  ([..]: 95 % interval of the condition's mean from the surrogate; quantiles and fractions from one distribution)")?;
        }
        if let Some(c) = &self.coverage_time_s {
            let share =
                |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{:.0} %", v * 100.0));
            match (c.value, c.lower, c.upper) {
                (Some(v), Some(lo), Some(hi)) => writeln!(
                    f,
                    "coverage: {:.0} % of the disc with >= {} impacts above {} MPa in {v:.1} s [{lo:.1}, {hi:.1}] ({:.1} min); ever covered {} [{}, {}]",
                    c.area_share * 100.0, c.k_impacts, c.stress_threshold_mpa, v / 60.0,
                    share(c.attainable_share), share(c.attainable_share_lower), share(c.attainable_share_upper)
                )?,
                _ => writeln!(
                    f,
                    "coverage: {:.0} % of the disc with >= {} impacts above {} MPa is never reached: only {} [{}, {}] of it is ever hit that hard",
                    c.area_share * 100.0, c.k_impacts, c.stress_threshold_mpa,
                    share(c.attainable_share), share(c.attainable_share_lower), share(c.attainable_share_upper)
                )?,
            }
        }
        if let Some(sub) = &self.dem.substrate {
            writeln!(f, "substrate (top inner surface):")?;
            let sd = |v: &ValueSd| v.sd.map_or(String::new(), |s| format!(" +- {s:.3} (1 sd)"));
            if let Some(v) = &sub.uniformity_cv {
                writeln!(
                    f,
                    "  uniformity_cv = {:.3}{} (impact density over the map's bins)",
                    v.value,
                    sd(v)
                )?;
            }
            if let (Some(v), Some(c)) = (&sub.coverage_time_s, &sub.coverage) {
                writeln!(
                    f,
                    "  coverage_time_s = {:.1}{} ({:.0} % of the reachable disc with >= {} impacts above {} MPa)",
                    v.value,
                    sd(v),
                    100.0 * c.area_share,
                    c.k_impacts,
                    c.stress_threshold_mpa
                )?;
            }
        }
        let u = &self.interval_parts.unit;
        writeln!(f, "model features at this condition:")?;
        for (k, x) in &self.features {
            writeln!(
                f,
                "  {k} = {:.4} (seed se {:.4}, interpolation sd {:.4}; coefficient {:.6} {u} per unit)",
                x.value, x.seed_se, x.interpolation_sd, x.coefficient
            )?;
        }
        let (lo, mean, up) = self.bounds();
        let ip = &self.interval_parts;
        let name = if self.adhesion_mpa.is_some() {
            format!("adhesion ({})", self.test_method)
        } else {
            self.test_method.clone()
        };
        writeln!(
            f,
            "{name}: {mean:.2} {u}, {:.0} % interval {lo:.2} .. {up:.2} {u}",
            ip.level * 100.0
        )?;
        writeln!(
            f,
            "  half-widths: regression {:.2}, DEM seed spread {:.2}, interpolation {:.2} -> combined {:.2} {u} (in quadrature)",
            ip.regression_half_width, ip.seed_half_width, ip.interpolation_half_width, ip.combined_half_width
        )?;
        if self.adhesion_mpa.is_some() {
            writeln!(
                f,
                "ISO 13779-2 (>= 15 MPa): mean {}; lower bound {}",
                fmt_bool(self.passes_iso_13779_15mpa),
                fmt_bool(self.lower_bound_passes_iso_13779_15mpa)
            )?;
        } else {
            writeln!(
                f,
                "the ISO 13779-2 pass line applies to tensile adhesion only"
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
    /// Always true: infeasible conditions are never ranked.
    pub feasible: bool,
}

/// What `recommend` considers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecommendOptions {
    /// Ball diameters one can buy, m.
    pub sizes_m: Vec<f64>,
    pub min_balls: usize,
    pub max_balls: usize,
    /// Largest number of ball counts tried per size (spread evenly in ff).
    pub counts_per_size: usize,
    /// Treatment time the part gets (s): conditions that do not cover the required share
    /// in it are excluded.
    pub treatment_s: f64,
    /// Largest uniformity CV accepted (None: any).
    pub max_cv: Option<f64>,
    /// Ranking key.
    pub rank_by: RankBy,
    /// Let conditions whose model features lie outside the training range rank above
    /// those inside it.
    pub allow_extrapolation: bool,
}

/// What `recommend` ranks by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RankBy {
    /// The lower bound of the adhesion interval, then the mean.
    Adhesion,
    /// The coverage time (physics only, no adhesion model), then its upper bound.
    CoverageTime,
}

/// Default treatment time (s): 10 minutes, a stated assumption the engineer overrides
/// with `--treatment-min` (the paper's text does not give its treatment time).
pub const DEFAULT_TREATMENT_S: f64 = 600.0;

/// A condition left out of the ranking, with why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Excluded {
    pub condition: PredictedCondition,
    /// `never_covers`, `too_slow`, `coverage_unknown` or `too_uneven`.
    pub code: String,
    pub reason: String,
}

/// Ball sizes commonly sold for ball-impact and milling media, mm (the CLI's default).
pub const DEFAULT_SIZES_MM: [f64; 8] = [1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0];

impl Default for RecommendOptions {
    fn default() -> Self {
        RecommendOptions {
            sizes_m: DEFAULT_SIZES_MM.iter().map(|d| d * 1e-3).collect(),
            min_balls: 1,
            max_balls: 1_000_000,
            counts_per_size: 120,
            treatment_s: DEFAULT_TREATMENT_S,
            max_cv: None,
            rank_by: RankBy::Adhesion,
            allow_extrapolation: false,
        }
    }
}

/// Result of `recommend` (`bic recommend --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recommendation {
    pub criterion: String,
    pub sizes_mm: Vec<f64>,
    pub balls_range: (usize, usize),
    pub evaluated: usize,
    /// Conditions left out, by reason: `balls_range`, `infeasible`, `outside_design`.
    pub rejected: BTreeMap<String, usize>,
    /// The largest feasible ball count per size (with the paper's chamber), by "d_mm".
    pub max_feasible_balls: BTreeMap<String, usize>,
    pub data_is_illustrative: bool,
    pub model: String,
    /// Warnings of the ranked predictions, each once.
    pub warnings: Vec<String>,
    pub ranked: Vec<Ranked>,
    /// Evaluated conditions that cannot do the job, each with its reason.
    pub excluded: Vec<Excluded>,
    pub treatment_s: f64,
    pub max_cv: Option<f64>,
    pub rank_by: RankBy,
    pub allow_extrapolation: bool,
    /// False when the design carries no substrate coverage (summaries from before the
    /// substrate map): nothing is excluded for coverage then.
    pub coverage_checked: bool,
    /// The coverage definition checked (the design's, or the one `--coverage-k/-share`
    /// recomputed it at).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<CoverageDef>,
    /// The coverage-time GP's leave-one-out at that definition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage_time_loo: Option<super::surface::Calibration>,
}

/// Rank buyable conditions (sizes from `opts`, integer ball counts, feasible, inside the
/// simulated design) by the lower bound of the combined interval, then the mean.
pub fn recommend(
    model: &AdhesionModel,
    surface: &SurfaceIndex,
    opts: &RecommendOptions,
) -> Result<Recommendation> {
    let s = surface.surface;
    check_law(model, &s.law, &s.area_definition, "DEM surface")?;
    if opts.min_balls > opts.max_balls || opts.max_balls == 0 {
        return Err(Error::Invalid(format!(
            "balls range {}..{} is empty: need 1 <= min-balls <= max-balls",
            opts.min_balls, opts.max_balls
        )));
    }
    if opts.sizes_m.is_empty() {
        return Err(Error::Invalid(
            "sizes: give at least one ball diameter (mm)".into(),
        ));
    }
    for &d in &opts.sizes_m {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::Invalid(format!(
                "sizes: {} mm is not a diameter > 0",
                d * 1e3
            )));
        }
    }
    if !(opts.treatment_s.is_finite() && opts.treatment_s > 0.0) {
        return Err(Error::Invalid(format!(
            "--treatment-min: {} min; allowed: a time > 0 min",
            opts.treatment_s / 60.0
        )));
    }
    if let Some(cv) = opts.max_cv {
        if !(cv.is_finite() && cv > 0.0) {
            return Err(Error::Invalid(format!(
                "--max-cv: {cv}; allowed: a coefficient of variation > 0"
            )));
        }
    }
    // One line per size: 5,5 or 5,5.0000001 is one size.
    let mut sizes: Vec<f64> = Vec::new();
    for &d in &opts.sizes_m {
        if !sizes.iter().any(|x| (x - d).abs() <= 1e-6 * d) {
            sizes.push(d);
        }
    }
    let model_id = model.id();
    let mut rejected: BTreeMap<String, usize> = BTreeMap::new();
    let mut reject = |why: &str| *rejected.entry(why.into()).or_insert(0) += 1;
    let mut max_feasible = BTreeMap::new();
    let mut out = Vec::new();
    let (f0, f1) = (s.bounds.ff_min, s.bounds.ff_max);
    for &d in &sizes {
        let v_ball = std::f64::consts::PI / 6.0 * d.powi(3);
        let n_of = |ff: f64| (ff * FF_REFERENCE_VOLUME_M3 / v_ball).round().max(1.0) as usize;
        let n_max = feasibility::max_feasible_balls(d, &Chamber::default());
        max_feasible.insert(format!("{}", d * 1e3), n_max);
        let (lo, hi) = (n_of(f0), n_of(f1));
        let span = hi - lo + 1;
        let k = opts.counts_per_size.max(2);
        let mut counts: Vec<usize> = if span <= k {
            (lo..=hi).collect()
        } else {
            (0..k).map(|i| lo + (span - 1) * i / (k - 1)).collect()
        };
        counts.extend(
            s.nodes
                .iter()
                .filter(|n| (n.d_m - d).abs() <= 1e-6 * d)
                .map(|n| n.balls),
        );
        counts.sort_unstable();
        counts.dedup();
        for n in counts {
            if n < opts.min_balls || n > opts.max_balls {
                reject("balls_range");
                continue;
            }
            if n > n_max {
                reject("infeasible");
                continue;
            }
            let Ok(c) = Condition::paper(d, Amount::Balls(n)) else {
                reject("infeasible");
                continue;
            };
            if surface.query(d, n, c.ff).is_err() {
                reject("outside_design");
                continue;
            }
            out.push(predict_with_id(&c, model, &model_id, surface)?);
        }
    }
    let evaluated = out.len();
    let mut excluded = Vec::new();
    let coverage_known = s.coverage.is_some();
    out.retain(|p| match exclusion(p, opts, coverage_known) {
        None => true,
        Some((code, reason)) => {
            *rejected.entry(code.into()).or_insert(0) += 1;
            excluded.push(Excluded {
                condition: p.condition.clone(),
                code: code.into(),
                reason,
            });
            false
        }
    });
    let extrapolating = |p: &Prediction| {
        !opts.allow_extrapolation && opts.rank_by == RankBy::Adhesion && p.extrapolation
    };
    let cov = |p: &Prediction, up: bool| {
        p.coverage_time_s
            .and_then(|c| if up { c.upper } else { c.value })
            .unwrap_or(f64::INFINITY)
    };
    out.sort_by(|a, b| {
        let (ka, kb) = (a.bounds(), b.bounds());
        let by_key = match opts.rank_by {
            RankBy::Adhesion => kb.0.total_cmp(&ka.0).then(kb.1.total_cmp(&ka.1)),
            RankBy::CoverageTime => cov(a, false)
                .total_cmp(&cov(b, false))
                .then(cov(a, true).total_cmp(&cov(b, true))),
        };
        extrapolating(a)
            .cmp(&extrapolating(b))
            .then(by_key)
            .then(a.condition.d_mm.total_cmp(&b.condition.d_mm))
            .then(a.condition.balls.cmp(&b.condition.balls))
    });
    let warnings = unique_warnings(&out);
    let criterion = match opts.rank_by {
        RankBy::Adhesion => format!(
            "lower bound of the {:.0} % combined adhesion interval, then the mean{}",
            model.interval.level * 100.0,
            if opts.allow_extrapolation {
                ""
            } else {
                "; conditions whose model features lie outside the training range rank after every condition inside it"
            }
        ),
        RankBy::CoverageTime => {
            "coverage time (physics only: no adhesion model), then its upper bound".into()
        }
    };
    Ok(Recommendation {
        criterion,
        excluded,
        treatment_s: opts.treatment_s,
        max_cv: opts.max_cv,
        rank_by: opts.rank_by,
        allow_extrapolation: opts.allow_extrapolation,
        coverage_checked: coverage_known,
        coverage: s.coverage,
        coverage_time_loo: s.surrogate_loo.get(&Feature::CoverageTimeS).cloned(),
        sizes_mm: sizes.iter().map(|d| d * 1e3).collect(),
        balls_range: (opts.min_balls, opts.max_balls),
        evaluated,
        rejected,
        max_feasible_balls: max_feasible,
        data_is_illustrative: model.data_is_illustrative,
        model: model_id,
        warnings,
        ranked: out
            .into_iter()
            .enumerate()
            .map(|(k, p)| Ranked {
                rank: k + 1,
                prediction: p,
                feasible: true,
            })
            .collect(),
    })
}

/// `recommend`'s coverage flags against the design's coverage definition: the stress
/// threshold must be the design's (its maps count hits above it only); another k or
/// share is returned as Some((k, share)), to be recomputed from the maps' rates
/// ([`DemSurface::with_coverage`]). A flag left out takes the design's value.
pub fn check_coverage_definition(
    s: &DemSurface,
    share: Option<f64>,
    k: Option<u32>,
    stress_mpa: Option<f64>,
) -> Result<Option<(u32, f64)>> {
    let Some(c) = s.coverage else {
        if share.is_some() || k.is_some() || stress_mpa.is_some() {
            return Err(Error::Invalid(
                "--coverage-*: the design carries no substrate coverage (summaries from before the substrate map)".into(),
            ));
        }
        return Ok(None);
    };
    if let Some(x) = stress_mpa {
        if x.is_nan() || (x - c.stress_threshold_mpa).abs() > 1e-9 {
            return Err(Error::Invalid(format!(
                "--coverage-stress-mpa: {x} MPa; allowed: {} MPa, the threshold the design's substrate maps counted hits above (another one needs the runs re-reduced: `bic simulate --coverage-stress-mpa` per condition)",
                c.stress_threshold_mpa
            )));
        }
    }
    let (k, q) = (k.unwrap_or(c.k_impacts), share.unwrap_or(c.area_share));
    // A NaN share is "another share", which `with_coverage` refuses with the range.
    let same_share = (q - c.area_share).abs() <= 1e-12;
    Ok((k != c.k_impacts || !same_share).then_some((k, q)))
}

/// Why a condition cannot do the job in the stated time, or None.
fn exclusion(
    p: &Prediction,
    opts: &RecommendOptions,
    coverage_known: bool,
) -> Option<(&'static str, String)> {
    let t = opts.treatment_s;
    if !coverage_known {
        // A design from before the substrate maps: nothing to check coverage against
        // (said in the recommendation's warnings).
        return None;
    }
    let Some(c) = p.coverage_time_s else {
        return Some((
            "coverage_unknown",
            "the design carries no coverage time here: simulate it (`bic simulate`)".into(),
        ));
    };
    let what = format!(
        "{:.0} % of the disc with >= {} impacts above {} MPa",
        c.area_share * 100.0,
        c.k_impacts,
        c.stress_threshold_mpa
    );
    match (c.value, c.attainable_share) {
        (None, a) => {
            return Some((
                "never_covers",
                format!(
                    "never covers {what}: only {} of the disc is ever hit that hard",
                    a.map_or("an unknown share".into(), |a| format!("{:.0} %", a * 100.0))
                ),
            ))
        }
        (Some(v), _) if v > t => {
            return Some((
                "too_slow",
                format!(
                "covers {what} in {:.1} min [{:.1}, {:.1}], more than the treatment time {:.1} min",
                v / 60.0,
                c.lower.unwrap_or(v) / 60.0,
                c.upper.unwrap_or(v) / 60.0,
                t / 60.0
            ),
            ))
        }
        _ => {}
    }
    if let (Some(max), Some(cv)) = (opts.max_cv, p.uniformity_cv) {
        if cv > max {
            return Some((
                "too_uneven",
                format!("uniformity CV {cv:.2} is above --max-cv {max}"),
            ));
        }
    }
    None
}

/// The warnings of `predictions`, each once, in order of first appearance.
fn unique_warnings<'a>(predictions: impl IntoIterator<Item = &'a Prediction>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for p in predictions {
        for w in &p.warnings {
            if !out.contains(w) {
                out.push(w.clone());
            }
        }
    }
    out
}

impl Recommendation {
    /// The excluded conditions, a line each.
    pub fn excluded_text(&self) -> String {
        let mut out = format!("excluded ({}):", self.excluded.len());
        for e in &self.excluded {
            let c = &e.condition;
            out.push_str(&format!(
                "\n  d = {} mm x {} balls (ff {:.4}): {} ({})",
                c.d_mm, c.balls, c.ff, e.reason, e.code
            ));
        }
        out
    }

    /// Keep the best `top` conditions, and only their warnings.
    pub fn truncate(&mut self, top: usize) {
        self.ranked.truncate(top);
        self.warnings = unique_warnings(self.ranked.iter().map(|r| &r.prediction));
    }
}

impl fmt::Display for Recommendation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.data_is_illustrative {
            writeln!(f, "*** {ILLUSTRATIVE_BANNER}: the ranking comes from a model fitted to generated values ***")?;
        }
        let rej: Vec<String> = self
            .rejected
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect();
        writeln!(
            f,
            "{} feasible conditions inside the simulated design (sizes {:?} mm, {}..{} balls; left out: {}); treatment time {:.1} min{}; ranked by {}",
            self.evaluated,
            self.sizes_mm,
            self.balls_range.0,
            self.balls_range.1,
            if rej.is_empty() { "none".into() } else { rej.join(", ") },
            self.treatment_s / 60.0,
            self.max_cv.map_or(String::new(), |c| format!(", CV <= {c}")),
            self.criterion
        )?;
        if let Some(c) = self
            .ranked
            .first()
            .and_then(|r| r.prediction.coverage_time_s)
        {
            writeln!(
                f,
                "coverage required: {:.0} % of the disc with >= {} impacts above {} MPa within the treatment time ({} excluded; --show-excluded lists them)",
                c.area_share * 100.0,
                c.k_impacts,
                c.stress_threshold_mpa,
                self.excluded.len()
            )?;
        }
        let unit = self
            .ranked
            .first()
            .map_or(String::new(), |r| r.prediction.interval_parts.unit.clone());
        let feats: Vec<String> = self
            .ranked
            .first()
            .map(|r| r.prediction.features.keys().cloned().collect())
            .unwrap_or_default();
        writeln!(
            f,
            "rank   d_mm  balls  mass_g      ff  adhesion [95 %] ({unit})     coverage s [95 %]       CV  impacts/s  KE_rel J/s  {}",
            feats.join("  ")
        )?;
        for r in &self.ranked {
            let p = &r.prediction;
            let (lo, m, up) = p.bounds();
            let c = &p.condition;
            let fv: Vec<String> = feats
                .iter()
                .map(|k| {
                    p.features
                        .get(k)
                        .map_or("-".into(), |x| format!("{:.4}", x.value))
                })
                .collect();
            let cov =
                p.coverage_time_s
                    .map_or("-".to_string(), |t| match (t.value, t.lower, t.upper) {
                        (Some(v), Some(a), Some(b)) => format!("{v:6.1} [{a:6.1}, {b:6.1}]"),
                        (Some(v), _, _) => format!("{v:6.1}"),
                        _ => "never".into(),
                    });
            let stat = |k: &str| p.dem.stats.get(k).copied();
            writeln!(
                f,
                "{:>4} {:>6} {:>6} {:>7.1} {:>7.4}  {:>5.1} [{:>5.1}, {:>5.1}]{}  {:>22}  {:>6}  {:>9}  {:>10}  {}",
                r.rank,
                c.d_mm,
                c.balls,
                c.mass_g,
                c.ff,
                m,
                lo,
                up,
                if p.extrapolation { "x" } else { " " },
                cov,
                p.uniformity_cv.map_or("-".into(), |v| format!("{v:.2}")),
                stat("top_impacts_per_s").map_or("-".into(), |v| format!("{v:.0}")),
                stat("ke_rel_j_per_s").map_or("-".into(), |v| format!("{v:.3}")),
                fv.join("  ")
            )?;
        }
        if self.ranked.iter().any(|r| r.prediction.extrapolation) {
            writeln!(
                f,
                "x: a model feature lies outside the training range (extrapolation){}",
                if self.allow_extrapolation {
                    ""
                } else {
                    "; ranked after every condition inside it"
                }
            )?;
        }
        // Each warning once, with the ranks it concerns.
        for w in &self.warnings {
            let ranks: Vec<String> = self
                .ranked
                .iter()
                .filter(|r| r.prediction.warnings.contains(w))
                .map(|r| r.rank.to_string())
                .collect();
            let rank_word = if ranks.len() == 1 { "rank" } else { "ranks" };
            writeln!(f, "warning ({rank_word} {}): {w}", ranks.join(", "))?;
        }
        write!(f, "model {}", &self.model[..12.min(self.model.len())])?;
        if self.data_is_illustrative {
            write!(f, "\n*** {ILLUSTRATIVE_BANNER} ***")?;
        }
        Ok(())
    }
}

fn parse_artifact<T: serde::de::DeserializeOwned>(
    bytes: &[u8],
    origin: &str,
    what: &str,
    schema_of: impl Fn(&T) -> &str,
    schema: &str,
) -> Result<T> {
    let v: T = serde_json::from_slice(bytes).map_err(|source| Error::Json {
        message: format!("{origin} is not a valid {what} (written by another version?): rerun `bic fit` to produce it"),
        source,
    })?;
    if schema_of(&v) != schema {
        return Err(Error::Schema {
            origin: origin.into(),
            found: schema_of(&v).into(),
            expected: schema.into(),
        });
    }
    Ok(v)
}

fn load_artifact<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
    schema_of: impl Fn(&T) -> &str,
    schema: &str,
) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        action: format!("cannot read the {what}"),
        path: path.to_path_buf(),
        hint: ": run `bic fit` to produce it",
        source,
    })?;
    parse_artifact(&bytes, &path.display().to_string(), what, schema_of, schema)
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

/// The shipped models, compiled into the binary so that an installed `bic` predicts
/// from any directory.
pub const SHIPPED_MODEL_JSON: &str = include_str!("../../models/adhesion.json");
pub const SHIPPED_SURFACE_JSON: &str = include_str!("../../models/dem_surface.json");

/// Where the models come from: `--models DIR`, else the copies built into the binary.
pub fn load_models(dir: Option<&Path>) -> Result<(AdhesionModel, DemSurface, String)> {
    match dir {
        Some(d) => Ok((
            load_model(&d.join("adhesion.json"))?,
            load_surface(&d.join("dem_surface.json"))?,
            d.display().to_string(),
        )),
        None => Ok((
            parse_artifact(
                SHIPPED_MODEL_JSON.as_bytes(),
                "the built-in adhesion model",
                "adhesion model",
                |m: &AdhesionModel| &m.schema,
                MODEL_SCHEMA,
            )?,
            parse_artifact(
                SHIPPED_SURFACE_JSON.as_bytes(),
                "the built-in DEM surface",
                "DEM surface",
                |s: &DemSurface| &s.schema,
                SURFACE_SCHEMA,
            )?,
            "built-in (models/ at build time)".into(),
        )),
    }
}

/// The features a model needs, for a message before a simulation.
pub fn required_features(model: &AdhesionModel) -> Vec<Feature> {
    model.feature_list()
}

#[cfg(test)]
mod tests;
