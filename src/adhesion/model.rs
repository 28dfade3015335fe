//! Adhesion regression: match adhesion rows to DEM points, fit candidate models with
//! linfa (OLS; ridge and elastic net over a small penalty grid), select by leave-one-out
//! cross-validation, and keep everything needed to predict with an interval in the
//! [`AdhesionModel`] artifact (`models/adhesion.json`).

use super::data::{single_method, AdhesionData, AdhesionUnit, TestMethod};
use super::features::{available_features, dem_points, DemPoint, Feature, FeatureValues};
use super::stats::{mean, sample_sd, spd_inverse, t_quantile};
use super::summary::{common_law, LoadedSummary, SummaryRef};
use super::{Error, Result};
use linfa::prelude::*;
use ndarray::{Array1, Array2, Axis};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Pairs of features more correlated than this (over the training rows) are not fitted
/// together: the pair carries no more information than one of them.
pub const MAX_ABS_CORRELATION: f64 = 0.999;

/// Coordinate-descent iteration cap for elastic net.
const EN_MAX_ITERATIONS: u32 = 20_000;

/// Artifact schema identifier.
pub const MODEL_SCHEMA: &str = "bic.adhesion_model/1";

/// Printed under the illustrative banner by the model summary (`bic fit`): a fit to the
/// illustrative data is circular (docs/adhesion.md §10).
pub const CIRCULAR_FIT_NOTE: &str =
    "CIRCULAR FIT: the illustrative adhesion values were generated \
     (bic illustrative-data) from DEM statistics of the same conditions this model takes its \
     features from (the same runs, or reruns differing by DEM noise), so the selected feature \
     and R^2 only reflect the generating law; they prove nothing about real coatings";

/// Fit settings. `Default` gives the documented defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Candidate features; empty = [`Feature::DEFAULT_CANDIDATES`], the plastic features
    /// when every summary has them (a yielding substrate), plus `fraction_above_X`
    /// for every threshold that all matched summaries list.
    pub features: Vec<Feature>,
    /// Largest feature set tried (1 = singles, 2 = singles and pairs).
    pub max_features: usize,
    /// Penalty grid for ridge and elastic net (linfa `penalty`, on standardised features).
    pub alphas: Vec<f64>,
    /// l1 ratios for the penalised fits: 0 = ridge (closed form), > 0 = elastic net (linfa).
    pub l1_ratios: Vec<f64>,
    /// Relative tolerance on d when matching a row to a DEM point.
    pub d_rel_tol: f64,
    /// Relative tolerance on ff (or on the ball count when the row gives only balls).
    pub ff_rel_tol: f64,
    /// Prediction-interval level.
    pub level: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            features: vec![],
            max_features: 2,
            alphas: vec![0.01, 0.1, 1.0],
            l1_ratios: vec![0.0, 0.5],
            d_rel_tol: 0.01,
            ff_rel_tol: 0.05,
            level: 0.95,
        }
    }
}

/// How coefficients were estimated (always on standardised features).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Method {
    /// Ordinary least squares (linfa-linear).
    Ols,
    /// Ridge: the linfa-elasticnet objective with l1_ratio = 0,
    /// 1/(2n)|y - Zw|^2 + alpha/2 |w|^2, solved in closed form
    /// w = (Z'Z + n alpha I)^-1 Z'(y - mean y). (linfa-elasticnet's coordinate descent
    /// cannot detect convergence at l1_ratio = 0 and always runs to max_iterations.)
    Ridge { alpha: f64 },
    /// linfa-elasticnet, 1/(2n)|y - Zw|^2 + alpha (l1_ratio |w|_1 + (1 - l1_ratio)/2 |w|^2).
    ElasticNet { alpha: f64, l1_ratio: f64 },
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Method::Ols => write!(f, "OLS"),
            Method::Ridge { alpha } => write!(f, "ridge (alpha {alpha})"),
            Method::ElasticNet { alpha, l1_ratio } => {
                write!(f, "elastic net (alpha {alpha}, l1 ratio {l1_ratio})")
            }
        }
    }
}

/// One feature of the fitted model with its standardisation (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureDef {
    pub name: Feature,
    pub description: String,
    pub si_unit: String,
    /// z = (x - mean_si) / sd_si.
    pub mean_si: f64,
    pub sd_si: f64,
    /// Range over the training data (predictions outside it are flagged).
    pub min_si: f64,
    pub max_si: f64,
}

/// A coefficient in three forms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coefficient {
    pub feature: Feature,
    /// Target SI unit per one standard deviation of the feature.
    pub per_sd_si: f64,
    /// Target SI unit per SI unit of the feature.
    pub per_si_unit: f64,
    /// Human form, e.g. "0.002 MPa per MPa".
    pub display: String,
}

/// Prediction-interval recipe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntervalSpec {
    /// "ols_t": t interval for a new observation; "loo_residual_t": mean +- t(n-1) * LOO RMSE.
    pub method: String,
    pub level: f64,
    pub dof: usize,
    pub t_quantile: f64,
    /// OLS: residual standard deviation s; penalised: LOO RMSE. Target SI unit.
    pub scale_si: f64,
    /// OLS only: (Z1' Z1)^-1 with Z1 = [1, z], for the leverage of a new point.
    pub xtx_inv: Option<Vec<Vec<f64>>>,
    /// Widening for model selection, >= 1: the half-width above is multiplied by
    /// max(1, selection LOO RMSE / LOO RMSE) ([`Metrics::selection_loo_rmse_si`]).
    /// 1 in artifacts written before it.
    #[serde(default = "one")]
    pub selection_factor: f64,
}

fn one() -> f64 {
    1.0
}

/// Fit quality.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub n: usize,
    pub r2: f64,
    pub rmse_si: f64,
    pub loo_rmse_si: f64,
    /// 1 - PRESS / SS_tot (may be negative).
    pub loo_r2: f64,
    /// LOO RMSE of the whole procedure, selection included: each row is predicted by the
    /// model that the selection, rerun without that row, picks. `loo_rmse_si` is the
    /// minimum the selection searched for, so it is optimistic; this is not. None when a
    /// fold has too few rows to select (or in artifacts written before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection_loo_rmse_si: Option<f64>,
}

/// One candidate of the model selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    pub features: Vec<Feature>,
    pub method: Method,
    /// None when the candidate could not be evaluated (see `note`).
    pub loo_rmse_si: Option<f64>,
    /// Standard error of `loo_rmse_si` over the rows (delta method: sd of the squared LOO
    /// residuals / (2 sqrt(n) LOO RMSE)), for the one-standard-error selection rule.
    /// Absent in artifacts written before the rule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loo_rmse_se_si: Option<f64>,
    pub note: Option<String>,
}

/// One training row after matching.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingPoint {
    pub file: String,
    pub line: usize,
    pub d_m: f64,
    pub ff: f64,
    pub balls: usize,
    pub y_si: f64,
    pub fitted_si: f64,
    pub loo_si: f64,
    pub dem_summaries: Vec<String>,
}

/// An input file and its hash.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileRef {
    pub path: String,
    pub sha256: String,
    pub rows: usize,
}

/// DEM provenance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemProvenance {
    pub law: String,
    pub area_definition: String,
    pub summaries: Vec<SummaryRef>,
}

/// The fitted model artifact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdhesionModel {
    pub schema: String,
    pub crate_version: String,
    pub test_method: TestMethod,
    /// Unit of the data; the model works in its SI unit (`target_si_unit`).
    pub data_unit: AdhesionUnit,
    pub target_si_unit: String,
    pub method: Method,
    pub features: Vec<FeatureDef>,
    pub coefficients: Vec<Coefficient>,
    /// Prediction at z = 0 (every feature at its training mean), target SI.
    pub intercept_si: f64,
    /// Prediction with every raw feature at 0, target SI.
    pub intercept_raw_si: f64,
    pub metrics: Metrics,
    pub interval: IntervalSpec,
    pub selection: String,
    pub candidates: Vec<Candidate>,
    pub training: Vec<TrainingPoint>,
    pub data_files: Vec<FileRef>,
    pub dem: DemProvenance,
    pub data_is_illustrative: bool,
    pub options: FitOptions,
}

/// Linear model on standardised features.
#[derive(Clone, Debug)]
struct Fitted {
    mean: Vec<f64>,
    sd: Vec<f64>,
    coef: Vec<f64>,
    intercept: f64,
}

impl Fitted {
    fn predict(&self, x: &[f64]) -> f64 {
        self.intercept
            + (0..x.len())
                .map(|j| self.coef[j] * (x[j] - self.mean[j]) / self.sd[j])
                .sum::<f64>()
    }
}

/// Standardise columns (sample sd); error when a column is constant.
fn standardise(x: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>, Array2<f64>)> {
    let (n, p) = (x.len(), x[0].len());
    let mut mu = vec![0.0; p];
    let mut sd = vec![0.0; p];
    for j in 0..p {
        let col: Vec<f64> = x.iter().map(|r| r[j]).collect();
        mu[j] = mean(&col);
        sd[j] = sample_sd(&col);
        if sd[j].is_nan() || sd[j] <= 1e-12 * mu[j].abs() {
            return Err(Error::Fit(format!(
                "feature {} is constant over the (training) rows",
                j + 1
            )));
        }
    }
    let z = Array2::from_shape_fn((n, p), |(i, j)| (x[i][j] - mu[j]) / sd[j]);
    Ok((mu, sd, z))
}

/// (Z1'Z1)^-1 for Z1 = [1, z].
fn xtx_inverse(z: &Array2<f64>) -> Option<Array2<f64>> {
    let z1 = ndarray::concatenate![Axis(1), Array2::<f64>::ones((z.nrows(), 1)), z.view()];
    spd_inverse(&z1.t().dot(&z1))
}

fn fit_once(x: &[Vec<f64>], y: &[f64], method: Method) -> Result<Fitted> {
    let (mu, sd, z) = standardise(x)?;
    let n = z.nrows() as f64;
    for a in 0..z.ncols() {
        for b in a + 1..z.ncols() {
            let r = z.column(a).dot(&z.column(b)) / (n - 1.0);
            if r.abs() > MAX_ABS_CORRELATION {
                return Err(Error::Fit(format!(
                    "features {} and {} are collinear (|r| = {:.6} > {MAX_ABS_CORRELATION})",
                    a + 1,
                    b + 1,
                    r.abs()
                )));
            }
        }
    }
    if xtx_inverse(&z).is_none() {
        return Err(Error::Fit(
            "design matrix is singular (collinear features or too few distinct conditions)".into(),
        ));
    }
    let ds = Dataset::new(z.clone(), Array1::from(y.to_vec()));
    let (coef, intercept) = match method {
        Method::Ols => {
            let m = linfa_linear::LinearRegression::new()
                .fit(&ds)
                .map_err(|e| Error::Fit(format!("OLS fit failed: {e}")))?;
            (m.params().to_vec(), m.intercept())
        }
        Method::Ridge { alpha } => {
            let (n, p) = z.dim();
            let y_mean = mean(y);
            let a = z.t().dot(&z) + Array2::<f64>::eye(p) * (n as f64 * alpha);
            let inv =
                spd_inverse(&a).ok_or_else(|| Error::Fit("ridge system is singular".into()))?;
            let yc = Array1::from_iter(y.iter().map(|v| v - y_mean));
            (inv.dot(&z.t().dot(&yc)).to_vec(), y_mean)
        }
        Method::ElasticNet { alpha, l1_ratio } => {
            let m = linfa_elasticnet::ElasticNet::params()
                .penalty(alpha)
                .l1_ratio(l1_ratio)
                .tolerance(1e-9)
                .max_iterations(EN_MAX_ITERATIONS)
                .fit(&ds)
                .map_err(|e| Error::Fit(format!("elastic net fit failed: {e}")))?;
            if m.n_steps() >= EN_MAX_ITERATIONS {
                return Err(Error::Fit(format!(
                    "elastic net did not converge in {EN_MAX_ITERATIONS} iterations"
                )));
            }
            (m.hyperplane().to_vec(), m.intercept())
        }
    };
    if coef.iter().chain([&intercept]).any(|v| !v.is_finite()) {
        return Err(Error::Fit("fit gave non-finite coefficients".into()));
    }
    Ok(Fitted {
        mean: mu,
        sd,
        coef,
        intercept,
    })
}

/// Leave-one-out predictions (standardisation redone inside each fold).
fn loo_predictions(x: &[Vec<f64>], y: &[f64], method: Method) -> Result<Vec<f64>> {
    (0..y.len())
        .map(|i| {
            let xs: Vec<Vec<f64>> = x
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != i)
                .map(|(_, r)| r.clone())
                .collect();
            let ys: Vec<f64> = y
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != i)
                .map(|(_, v)| *v)
                .collect();
            Ok(fit_once(&xs, &ys, method)?.predict(&x[i]))
        })
        .collect()
}

fn rmse(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>() / a.len() as f64).sqrt()
}

/// Standard error of the RMSE between `a` and `b` over the rows: the squared errors'
/// sample sd / sqrt(n) is the standard error of their mean (the MSE), and
/// d RMSE = d MSE / (2 RMSE).
fn rmse_se(a: &[f64], b: &[f64]) -> f64 {
    let sq: Vec<f64> = a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).collect();
    let r = mean(&sq).sqrt();
    if r > 0.0 {
        sample_sd(&sq) / (sq.len() as f64).sqrt() / (2.0 * r)
    } else {
        0.0
    }
}

/// A matched training row.
#[derive(Clone, Debug)]
pub struct Matched<'a> {
    pub file: String,
    pub record: &'a super::data::AdhesionRecord,
    pub point: &'a DemPoint,
}

/// Match every row to the nearest DEM point within tolerance (same amplitude and
/// frequency within 1 %). Unmatched rows are an error listing each of them.
pub fn match_rows<'a>(
    data: &'a [AdhesionData],
    points: &'a [DemPoint],
    opts: &FitOptions,
) -> Result<Vec<Matched<'a>>> {
    let mut out = Vec::new();
    let mut missing = Vec::new();
    for d in data {
        for r in &d.records {
            let dist = |p: &DemPoint| -> Option<f64> {
                let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
                if rel(p.d_m, r.d_m) > opts.d_rel_tol
                    || rel(p.amplitude_m, r.amplitude_m) > 0.01
                    || rel(p.frequency_hz, r.frequency_hz) > 0.01
                {
                    return None;
                }
                let e = match (r.ff, r.balls) {
                    (Some(ff), _) => rel(p.ff, ff),
                    (None, Some(n)) => rel(p.balls as f64, n as f64),
                    (None, None) => return None,
                };
                (e <= opts.ff_rel_tol).then_some(e)
            };
            let best = points
                .iter()
                .filter_map(|p| dist(p).map(|e| (e, p)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match best {
                Some((_, p)) => out.push(Matched {
                    file: d.path.display().to_string(),
                    record: r,
                    point: p,
                }),
                None => {
                    let nearest = points
                        .iter()
                        .min_by(|a, b| {
                            let k = |p: &DemPoint| {
                                (
                                    (p.d_m / r.d_m).ln().abs(),
                                    (p.ff / r.ff.unwrap_or(p.ff)).ln().abs(),
                                )
                            };
                            k(a).partial_cmp(&k(b)).unwrap_or(std::cmp::Ordering::Equal)
                        })
                        .map(|p| {
                            format!(
                                "nearest DEM point d = {} mm, ff = {:.4}, {} balls ({})",
                                p.d_m * 1e3,
                                p.ff,
                                p.balls,
                                p.summaries[0].path
                            )
                        })
                        .unwrap_or_default();
                    missing.push(format!(
                        "{}:{}: d = {} mm, ff = {}, balls = {}: {nearest}",
                        d.path.display(),
                        r.line,
                        r.d_m * 1e3,
                        r.ff.map_or("-".into(), |v| v.to_string()),
                        r.balls.map_or("-".into(), |v| v.to_string()),
                    ));
                }
            }
        }
    }
    if !missing.is_empty() {
        return Err(Error::Unmatched(format!(
            "{} adhesion row(s) match no DEM summary (tolerance: d +-{} %, ff (or balls) +-{} %, same amplitude and frequency):\n  {}\n\
             simulate these conditions (bic simulate) and put their summary.json under the DEM directory, or remove the rows",
            missing.len(),
            opts.d_rel_tol * 100.0,
            opts.ff_rel_tol * 100.0,
            missing.join("\n  ")
        )));
    }
    Ok(out)
}

fn subsets(features: &[Feature], max: usize) -> Vec<Vec<Feature>> {
    let mut out: Vec<Vec<Feature>> = features.iter().map(|f| vec![*f]).collect();
    if max >= 2 {
        for i in 0..features.len() {
            for j in i + 1..features.len() {
                out.push(vec![features[i], features[j]]);
            }
        }
    }
    out
}

fn complexity(m: &Method) -> u8 {
    match m {
        Method::Ols => 0,
        Method::Ridge { .. } => 1,
        Method::ElasticNet { .. } => 2,
    }
}

/// The columns `fs` (each one of `all`) of rows whose columns are `all`.
fn columns(x: &[Vec<f64>], all: &[Feature], fs: &[Feature]) -> Vec<Vec<f64>> {
    let idx: Vec<usize> = fs
        .iter()
        .map(|f| {
            all.iter()
                .position(|g| g == f)
                .expect("fs is a subset of all")
        })
        .collect();
    x.iter()
        .map(|r| idx.iter().map(|&j| r[j]).collect())
        .collect()
}

/// Score every candidate (feature subset of `all` x method) by leave-one-out CV on the
/// rows `x` (columns `all`) and pick the winner by the one-standard-error rule: the
/// lowest LOO RMSE plus its standard error is the bar; of the candidates within it, the
/// one with the fewest features wins, then OLS, ridge, elastic net, then the lower LOO
/// RMSE. (Plain "lowest LOO RMSE" over this many candidates and so few rows mostly picks
/// a pair whose second feature fits the noise: docs/adhesion.md §5.) Returns every
/// candidate and the winner, None when no candidate could be evaluated.
fn select(
    x: &[Vec<f64>],
    y: &[f64],
    all: &[Feature],
    methods: &[Method],
    max_features: usize,
) -> (Vec<Candidate>, Option<Candidate>) {
    let n = y.len();
    let mut candidates = Vec::new();
    for fs in subsets(all, max_features) {
        let xs = columns(x, all, &fs);
        for &meth in methods {
            let (loo, se, note) = if n < fs.len() + 3 {
                (
                    None,
                    None,
                    Some(format!("needs at least {} rows, has {n}", fs.len() + 3)),
                )
            } else {
                match loo_predictions(&xs, y, meth) {
                    Ok(p) => (Some(rmse(&p, y)), Some(rmse_se(&p, y)), None),
                    Err(e) => (None, None, Some(e.to_string())),
                }
            };
            candidates.push(Candidate {
                features: fs.clone(),
                method: meth,
                loo_rmse_si: loo,
                loo_rmse_se_si: se,
                note,
            });
        }
    }
    let lowest = candidates
        .iter()
        .filter_map(|c| Some((c.loo_rmse_si?, c.loo_rmse_se_si.unwrap_or(0.0))))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let best = lowest.and_then(|(r, se)| {
        let bar = r + se + 1e-9 * r;
        candidates
            .iter()
            .filter_map(|c| c.loo_rmse_si.filter(|v| *v <= bar).map(|v| (v, c)))
            .min_by(|(ra, a), (rb, b)| {
                (a.features.len(), complexity(&a.method))
                    .cmp(&(b.features.len(), complexity(&b.method)))
                    .then(ra.total_cmp(rb))
            })
            .map(|(_, c)| c.clone())
    });
    (candidates, best)
}

/// Leave-one-out RMSE of the whole procedure, selection included: for each row,
/// [`select`] is rerun on the other rows and its winner, fitted on them, predicts the row
/// left out. None when some fold cannot select or fit (too few rows).
fn selection_loo_rmse(
    x: &[Vec<f64>],
    y: &[f64],
    all: &[Feature],
    methods: &[Method],
    max_features: usize,
) -> Option<f64> {
    let mut sq = 0.0;
    for i in 0..y.len() {
        let xs: Vec<Vec<f64>> = (0..y.len())
            .filter(|&k| k != i)
            .map(|k| x[k].clone())
            .collect();
        let ys: Vec<f64> = (0..y.len()).filter(|&k| k != i).map(|k| y[k]).collect();
        let best = select(&xs, &ys, all, methods, max_features).1?;
        let f = fit_once(&columns(&xs, all, &best.features), &ys, best.method).ok()?;
        let e = f.predict(&columns(&x[i..=i], all, &best.features)[0]) - y[i];
        sq += e * e;
    }
    Some((sq / y.len() as f64).sqrt())
}

/// Fit the adhesion model from loaded data and DEM summaries.
pub fn fit(
    data: &[AdhesionData],
    summaries: &[LoadedSummary],
    opts: &FitOptions,
) -> Result<AdhesionModel> {
    let method = single_method(data)?;
    let (law, area_definition) = common_law(summaries)?;
    let features_all = available_features(summaries);
    let points = dem_points(summaries, &features_all, &[])?;
    let matched = match_rows(data, &points, opts)?;
    let candidates_f = candidate_features(&features_all, opts)?;
    let y: Vec<f64> = matched.iter().map(|m| m.record.value_si).collect();
    let n = y.len();
    let y_mean = mean(&y);
    let ss_tot: f64 = y.iter().map(|v| (v - y_mean) * (v - y_mean)).sum();
    if ss_tot.is_nan() || ss_tot <= 0.0 {
        return Err(Error::Fit(format!(
            "all {n} adhesion values are equal: nothing to regress"
        )));
    }
    let methods = methods_of(opts);
    // Every candidate feature of every matched row (columns: candidates_f).
    let xall: Vec<Vec<f64>> = matched
        .iter()
        .map(|m| candidates_f.iter().map(|f| m.point.values_si[f]).collect())
        .collect();
    let (candidates, best) = select(&xall, &y, &candidates_f, &methods, opts.max_features);
    let best = best.ok_or_else(|| {
        Error::Fit(format!(
            "no candidate model could be evaluated with {n} matched rows (a single-feature model needs >= 4 rows with distinct feature values); first reason: {}",
            candidates.iter().find_map(|c| c.note.clone()).unwrap_or_default()
        ))
    })?;
    let fs = best.features.clone();
    let x = columns(&xall, &candidates_f, &fs);
    let fitted = fit_once(&x, &y, best.method)?;
    let loo = loo_predictions(&x, &y, best.method)?;
    let fit_vals: Vec<f64> = x.iter().map(|r| fitted.predict(r)).collect();
    let rss: f64 = fit_vals
        .iter()
        .zip(&y)
        .map(|(a, b)| (a - b) * (a - b))
        .sum();
    let press: f64 = loo.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum();
    let n_eval = candidates
        .iter()
        .filter(|c| c.loo_rmse_si.is_some())
        .count();
    let loo_rmse_si = (press / n as f64).sqrt();
    // With one evaluable candidate there is no selection: the procedure's LOO error is
    // the candidate's own.
    let selection_loo_rmse_si = if n_eval > 1 {
        selection_loo_rmse(&xall, &y, &candidates_f, &methods, opts.max_features)
    } else {
        Some(loo_rmse_si)
    };
    let metrics = Metrics {
        n,
        r2: 1.0 - rss / ss_tot,
        rmse_si: (rss / n as f64).sqrt(),
        loo_rmse_si,
        loo_r2: 1.0 - press / ss_tot,
        selection_loo_rmse_si,
    };
    let interval = interval_spec(best.method, &x, &metrics, rss, fs.len(), opts)?;
    let unit = method.unit();
    let p = fs.len();
    let intercept_raw_si = fitted.intercept
        - (0..p)
            .map(|j| fitted.coef[j] * fitted.mean[j] / fitted.sd[j])
            .sum::<f64>();
    let training = matched
        .iter()
        .enumerate()
        .map(|(i, m)| TrainingPoint {
            file: m.file.clone(),
            line: m.record.line,
            d_m: m.point.d_m,
            ff: m.point.ff,
            balls: m.point.balls,
            y_si: y[i],
            fitted_si: fit_vals[i],
            loo_si: loo[i],
            dem_summaries: m.point.summaries.iter().map(|s| s.path.clone()).collect(),
        })
        .collect();
    Ok(AdhesionModel {
        schema: MODEL_SCHEMA.into(),
        crate_version: env!("CARGO_PKG_VERSION").into(),
        test_method: method,
        data_unit: unit,
        target_si_unit: unit.si_unit().into(),
        method: best.method,
        features: feature_defs(&fs, &fitted, &x),
        coefficients: coefficients_of(&fs, &fitted, unit),
        intercept_si: fitted.intercept,
        intercept_raw_si,
        metrics,
        interval,
        selection: format!(
            "one-standard-error rule on the leave-one-out RMSE over {n_eval} evaluated candidates (feature sets of size <= {} x OLS / ridge / elastic net): fewest features within the lowest LOO RMSE + 1 se, then OLS, ridge, elastic net, then lower LOO RMSE",
            opts.max_features
        ),
        candidates,
        training,
        data_files: data
            .iter()
            .map(|d| FileRef { path: d.path.display().to_string(), sha256: d.sha256.clone(), rows: d.records.len() })
            .collect(),
        dem: DemProvenance { law, area_definition, summaries: summaries.iter().map(|s| s.reference()).collect() },
        data_is_illustrative: data.iter().flat_map(|d| &d.records).any(|r| r.is_illustrative),
        options: opts.clone(),
    })
}

/// The regression candidates: the defaults plus every shared `fraction_above_X` and
/// plastic statistic, or the user's list (each must be in every summary).
fn candidate_features(features_all: &[Feature], opts: &FitOptions) -> Result<Vec<Feature>> {
    if opts.features.is_empty() {
        let mut v = Feature::DEFAULT_CANDIDATES.to_vec();
        v.extend(
            features_all
                .iter()
                .filter(|f| matches!(f, Feature::FractionAbove(_)) || Feature::PLASTIC.contains(f)),
        );
        return Ok(v);
    }
    for f in &opts.features {
        if !features_all.contains(f) {
            return Err(Error::Invalid(format!(
                "feature {f} is not available in every DEM summary"
            )));
        }
    }
    Ok(opts.features.clone())
}

/// OLS, then ridge and elastic net over the option grid.
fn methods_of(opts: &FitOptions) -> Vec<Method> {
    let mut methods = vec![Method::Ols];
    for &l1_ratio in &opts.l1_ratios {
        for &alpha in &opts.alphas {
            methods.push(if l1_ratio == 0.0 {
                Method::Ridge { alpha }
            } else {
                Method::ElasticNet { alpha, l1_ratio }
            });
        }
    }
    methods
}

/// The prediction interval of the selected model (docs/adhesion.md section 6), widened by
/// the selection factor max(1, selection LOO RMSE / LOO RMSE).
fn interval_spec(
    method: Method,
    x: &[Vec<f64>],
    metrics: &Metrics,
    rss: f64,
    p: usize,
    opts: &FitOptions,
) -> Result<IntervalSpec> {
    let n = metrics.n;
    let selection_factor = match metrics.selection_loo_rmse_si {
        Some(r) if metrics.loo_rmse_si > 0.0 => (r / metrics.loo_rmse_si).max(1.0),
        _ => 1.0,
    };
    Ok(match method {
        Method::Ols => {
            let (_, _, z) = standardise(x)?;
            let dof = n - p - 1;
            IntervalSpec {
                method: "ols_t".into(),
                level: opts.level,
                dof,
                t_quantile: t_quantile(0.5 + opts.level / 2.0, dof as f64)?,
                scale_si: (rss / dof as f64).sqrt(),
                xtx_inv: xtx_inverse(&z).map(|m| m.outer_iter().map(|r| r.to_vec()).collect()),
                selection_factor,
            }
        }
        Method::Ridge { .. } | Method::ElasticNet { .. } => IntervalSpec {
            method: "loo_residual_t".into(),
            level: opts.level,
            dof: n - 1,
            t_quantile: t_quantile(0.5 + opts.level / 2.0, (n - 1) as f64)?,
            scale_si: metrics.loo_rmse_si,
            xtx_inv: None,
            selection_factor,
        },
    })
}

/// Each selected feature with its training mean, sd and range.
fn feature_defs(fs: &[Feature], fitted: &Fitted, x: &[Vec<f64>]) -> Vec<FeatureDef> {
    fs.iter()
        .enumerate()
        .map(|(j, f)| FeatureDef {
            name: *f,
            description: f.description(),
            si_unit: f.si_unit().into(),
            mean_si: fitted.mean[j],
            sd_si: fitted.sd[j],
            min_si: x.iter().map(|r| r[j]).fold(f64::INFINITY, f64::min),
            max_si: x.iter().map(|r| r[j]).fold(f64::NEG_INFINITY, f64::max),
        })
        .collect()
}

/// The coefficients per sd, per SI unit and in human form.
fn coefficients_of(fs: &[Feature], fitted: &Fitted, unit: AdhesionUnit) -> Vec<Coefficient> {
    fs.iter()
        .enumerate()
        .map(|(j, f)| {
            let per_si = fitted.coef[j] / fitted.sd[j];
            let (ku, kf) = f.key_unit();
            Coefficient {
                feature: *f,
                per_sd_si: fitted.coef[j],
                per_si_unit: per_si,
                display: format!("{:.6} {unit} per {ku}", per_si * kf / unit.to_si()),
            }
        })
        .collect()
}

/// Load data files and the DEM summaries under `dem_dir`, fit, and write the model to
/// `out` atomically (`bic fit`).
pub fn fit_to_file(
    data_paths: &[PathBuf],
    dem_dirs: &[PathBuf],
    out: &Path,
    opts: &FitOptions,
) -> Result<AdhesionModel> {
    if data_paths.is_empty() {
        return Err(Error::Missing("no adhesion data file given".into()));
    }
    let data: Vec<AdhesionData> = data_paths
        .iter()
        .map(|p| super::data::load_adhesion_csv(p))
        .collect::<Result<_>>()?;
    let summaries = super::load_summaries_in(Path::new(""), dem_dirs)?;
    let model = fit(&data, &summaries, opts)?;
    super::io::write_json_atomic(out, &model)?;
    Ok(model)
}

/// A point prediction with its interval, target SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointPrediction {
    pub mean_si: f64,
    pub lower_si: f64,
    pub upper_si: f64,
}

impl AdhesionModel {
    /// Identifier: SHA-256 of the compact JSON of the artifact (stable across a
    /// write / load round trip).
    pub fn id(&self) -> String {
        crate::io::sha256_hex(&serde_json::to_vec(self).unwrap_or_default())
    }

    pub fn feature_list(&self) -> Vec<Feature> {
        self.features.iter().map(|f| f.name).collect()
    }

    /// Predict from feature values (SI); also returns warnings for features outside the
    /// training range.
    pub fn predict_values(&self, values: &FeatureValues) -> Result<(PointPrediction, Vec<String>)> {
        let mut z = Vec::with_capacity(self.features.len());
        let mut warnings = Vec::new();
        for f in &self.features {
            let v = *values.get(&f.name).ok_or_else(|| {
                Error::Summary(format!(
                    "DEM statistics lack feature {} that the model uses",
                    f.name
                ))
            })?;
            if v < f.min_si || v > f.max_si {
                warnings.push(format!(
                    "{} = {:.4} is outside the training range [{:.4}, {:.4}]: extrapolation",
                    f.name,
                    f.name.si_to_key(v),
                    f.name.si_to_key(f.min_si),
                    f.name.si_to_key(f.max_si)
                ));
            }
            z.push((v - f.mean_si) / f.sd_si);
        }
        let mean_si = self.intercept_si
            + self
                .coefficients
                .iter()
                .zip(&z)
                .map(|(c, zj)| c.per_sd_si * zj)
                .sum::<f64>();
        let half = match &self.interval.xtx_inv {
            Some(inv) => {
                let z1: Vec<f64> = std::iter::once(1.0).chain(z.iter().copied()).collect();
                let lev: f64 = (0..z1.len())
                    .map(|r| {
                        (0..z1.len())
                            .map(|c| z1[r] * inv[r][c] * z1[c])
                            .sum::<f64>()
                    })
                    .sum();
                self.interval.t_quantile * self.interval.scale_si * (1.0 + lev).sqrt()
            }
            None => self.interval.t_quantile * self.interval.scale_si,
        } * self.interval.selection_factor;
        Ok((
            PointPrediction {
                mean_si,
                lower_si: mean_si - half,
                upper_si: mean_si + half,
            },
            warnings,
        ))
    }
}

impl fmt::Display for AdhesionModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let u = self.data_unit;
        let s = u.to_si();
        if self.data_is_illustrative {
            writeln!(f, "*** {} ***", super::ILLUSTRATIVE_BANNER)?;
            writeln!(f, "*** {CIRCULAR_FIT_NOTE} ***")?;
        }
        writeln!(
            f,
            "adhesion model ({}, {} rows, DEM law {} / area {})",
            self.test_method, self.metrics.n, self.dem.law, self.dem.area_definition
        )?;
        writeln!(
            f,
            "  method: {}; selection: {}",
            self.method, self.selection
        )?;
        writeln!(
            f,
            "  intercept (features at training mean): {:.3} {u}",
            self.intercept_si / s
        )?;
        for c in &self.coefficients {
            writeln!(
                f,
                "  {}: {} ({:.3} {u} per sd)",
                c.feature,
                c.display,
                c.per_sd_si / s
            )?;
        }
        writeln!(
            f,
            "  R^2 {:.3}, RMSE {:.3} {u}, LOO RMSE {:.3} {u}, LOO R^2 {:.3}",
            self.metrics.r2,
            self.metrics.rmse_si / s,
            self.metrics.loo_rmse_si / s,
            self.metrics.loo_r2
        )?;
        write!(
            f,
            "  interval: {:.0} % {} (dof {})",
            self.interval.level * 100.0,
            self.interval.method,
            self.interval.dof
        )?;
        match self.metrics.selection_loo_rmse_si {
            Some(r) => write!(
                f,
                ", x {:.3} for model selection (LOO RMSE with the selection redone in each fold {:.3} {u})",
                self.interval.selection_factor,
                r / s
            )?,
            None => write!(f, "; the effect of model selection is not estimated")?,
        }
        if self.data_is_illustrative {
            write!(f, "\n*** {} ***", super::ILLUSTRATIVE_BANNER)?;
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests;

#[cfg(test)]
mod recovery_tests;
