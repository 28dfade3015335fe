//! What to run next: DEM conditions that would most change the recommendation
//! (`bic suggest --for dem`) and coating trials that would most sharpen the adhesion
//! model where conditions are feasible (`bic suggest --for trials`).
//!
//! **DEM.** Constrained expected improvement (Schonlau, Welch & Jones 1998; Gardner et
//! al. 2014): over the buyable conditions `recommend` evaluates, EI of the predicted
//! adhesion mean over the best mean among the conditions likely to cover the part
//! (P >= 1/2), with the sd the DEM part of the adhesion uncertainty (what simulating the
//! condition removes; the regression part it does not touch), times the probability that
//! the condition covers the required share within the treatment time (its coverage
//! time and ever-covered share read as normals on their GP scales). A batch of k is
//! chosen greedily, each pick ruling out the candidates within [`MIN_SEPARATION`] of it
//! in the scaled design plane (and of every simulated node), so one batch spreads.
//!
//! **Trials.** Greedy I-optimal design for the linear adhesion model: the candidate
//! whose measurement most reduces the average prediction variance x'(Z'Z)^-1 x over the
//! conditions that cover the part (Sherman–Morrison for the rank-one update), k times.

use super::model::AdhesionModel;
use super::predict::{predict, Prediction, RecommendOptions};
use super::surface::SurfaceIndex;
use super::{Error, Result};
use crate::process::condition::Amount;
use serde::{Deserialize, Serialize};
use statrs::distribution::{Continuous, ContinuousCDF, Normal};

/// Smallest distance between two suggestions (and from a simulated node) in the design
/// plane scaled to [0, 1] on both axes: a tenth of the design's extent.
pub const MIN_SEPARATION: f64 = 0.1;

/// Expected improvements below this (MPa) count as ties (see `suggest_dem`).
pub const TIE_MPA: f64 = 1e-6;

/// One suggested condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Suggestion {
    pub d_mm: f64,
    pub balls: usize,
    pub ff: f64,
    /// The acquisition's value (MPa of expected improvement; trials: the drop in mean
    /// prediction variance, MPa^2).
    pub score: f64,
    pub reason: String,
}

fn std_normal() -> Normal {
    Normal::new(0.0, 1.0).expect("unit normal")
}

/// Expected improvement of a normal(mu, sd) over `best` (maximisation).
pub fn expected_improvement(mu: f64, sd: f64, best: f64) -> f64 {
    if sd <= 0.0 {
        return (mu - best).max(0.0);
    }
    let n = std_normal();
    let z = (mu - best) / sd;
    (mu - best) * n.cdf(z) + sd * n.pdf(z)
}

/// Greedy batch: repeatedly take the highest score whose point is at least
/// `min_sep` from every point taken and every point in `avoid`.
pub fn greedy_batch(
    points: &[[f64; 2]],
    scores: &[f64],
    avoid: &[[f64; 2]],
    k: usize,
    min_sep: f64,
) -> Vec<usize> {
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    let mut out: Vec<usize> = Vec::new();
    for i in order {
        if out.len() == k {
            break;
        }
        let far = |q: [f64; 2]| dist(points[i], q) >= min_sep;
        if avoid.iter().all(|a| far(*a)) && out.iter().all(|&j| far(points[j])) {
            out.push(i);
        }
    }
    out
}

/// Probability that the condition covers its share within `treatment_s`.
fn p_covers(p: &Prediction, treatment_s: f64) -> f64 {
    let n = std_normal();
    let Some(c) = p.coverage_time_s else {
        return 0.0;
    };
    let logit = |x: f64| {
        let x = x.clamp(1e-6, 1.0 - 1e-6);
        (x / (1.0 - x)).ln()
    };
    let p_reach = match (
        c.attainable_share,
        c.attainable_share_lower,
        c.attainable_share_upper,
    ) {
        (Some(a), Some(lo), Some(hi)) if hi > lo => {
            let sd = (logit(hi) - logit(lo)) / (2.0 * super::surrogate::Z95);
            n.cdf((logit(a) - logit(c.area_share)) / sd.max(1e-9))
        }
        (Some(a), _, _) => f64::from(u8::from(a >= c.area_share)),
        _ => 0.0,
    };
    let p_fast = match (c.value, c.lower, c.upper) {
        (Some(v), Some(lo), Some(hi)) if hi > lo => {
            let sd = (hi.ln() - lo.ln()) / (2.0 * super::surrogate::Z95);
            n.cdf((treatment_s.ln() - v.ln()) / sd.max(1e-9))
        }
        (Some(v), _, _) => f64::from(u8::from(v <= treatment_s)),
        // Never reached at the prediction: the reach probability above carries it, and
        // where it would be reached the time is unknown: count it as fast.
        (None, _, _) => 1.0,
    };
    p_reach * p_fast
}

/// Every condition `recommend` evaluates, with its prediction.
fn evaluated(
    model: &AdhesionModel,
    surface: &SurfaceIndex,
    opts: &RecommendOptions,
) -> Result<Vec<Prediction>> {
    let r = super::predict::recommend(model, surface, opts)?;
    let mut out: Vec<Prediction> = r.ranked.into_iter().map(|x| x.prediction).collect();
    for e in &r.excluded {
        let c = super::predict::paper_condition(
            e.condition.d_mm * 1e-3,
            Amount::Balls(e.condition.balls),
        )?;
        out.push(predict(&c, model, surface)?);
    }
    Ok(out)
}

fn plane(surface: &SurfaceIndex, d_mm: f64, ff: f64) -> [f64; 2] {
    let b = &surface.surface.bounds;
    let (l0, l1) = (b.d_min_m.ln(), b.d_max_m.ln());
    [
        ((d_mm * 1e-3).ln() - l0) / (l1 - l0),
        (ff - b.ff_min) / (b.ff_max - b.ff_min),
    ]
}

/// The next `k` DEM conditions to simulate.
pub fn suggest_dem(
    model: &AdhesionModel,
    surface: &SurfaceIndex,
    opts: &RecommendOptions,
    k: usize,
) -> Result<Vec<Suggestion>> {
    let preds = evaluated(model, surface, opts)?;
    if preds.is_empty() {
        return Err(Error::Invalid(
            "no buyable condition lies inside the simulated design: nothing to suggest".into(),
        ));
    }
    let z = super::surrogate::Z95;
    let dem_sd = |p: &Prediction| {
        let ip = &p.interval_parts;
        ip.seed_half_width.hypot(ip.interpolation_half_width) / z
    };
    let pc: Vec<f64> = preds
        .iter()
        .map(|p| p_covers(p, opts.treatment_s))
        .collect();
    let best = preds
        .iter()
        .zip(&pc)
        .filter(|(_, c)| **c >= 0.5)
        .map(|(p, _)| p.bounds().1)
        .fold(f64::NEG_INFINITY, f64::max);
    let best = if best.is_finite() {
        best
    } else {
        preds
            .iter()
            .map(|p| p.bounds().1)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // EI, ties (EI below TIE_MPA, where the DEM uncertainty cannot move a condition past
    // the best) broken by the DEM sd times P(covers): the most uncertain covering ones.
    let scores: Vec<f64> = preds
        .iter()
        .zip(&pc)
        .map(|(p, c)| {
            c * expected_improvement(p.bounds().1, dem_sd(p), best) + TIE_MPA * c * dem_sd(p)
        })
        .collect();
    let points: Vec<[f64; 2]> = preds
        .iter()
        .map(|p| plane(surface, p.condition.d_mm, p.condition.ff))
        .collect();
    let nodes: Vec<[f64; 2]> = surface
        .surface
        .nodes
        .iter()
        .map(|n| plane(surface, n.d_m * 1e3, n.ff))
        .collect();
    let picks = greedy_batch(&points, &scores, &nodes, k, MIN_SEPARATION);
    Ok(picks
        .into_iter()
        .map(|i| {
            let p = &preds[i];
            let (_, m, _) = p.bounds();
            Suggestion {
                d_mm: p.condition.d_mm,
                balls: p.condition.balls,
                ff: p.condition.ff,
                score: scores[i],
                reason: format!(
                    "expected improvement {:.3} MPa over the best likely-covering mean {best:.2} MPa: adhesion {m:.2} MPa with DEM sd {:.2} MPa, P(covers in {:.0} min) = {:.2}",
                    scores[i],
                    dem_sd(p),
                    opts.treatment_s / 60.0,
                    pc[i]
                ),
            }
        })
        .collect())
}

/// Greedy I-optimal picks for a linear model with information matrix `m_inv` =
/// (Z1'Z1)^-1 over candidate rows `cand` (each [1, z...]), averaging the prediction
/// variance over `region` rows. Returns (index, drop in mean variance in units of s^2).
pub fn i_optimal(
    m_inv: &[Vec<f64>],
    cand: &[Vec<f64>],
    region: &[Vec<f64>],
    k: usize,
) -> Vec<(usize, f64)> {
    let p = m_inv.len();
    let mut a: Vec<Vec<f64>> = m_inv.to_vec();
    let mv = |a: &Vec<Vec<f64>>, x: &[f64]| -> Vec<f64> {
        (0..p)
            .map(|i| (0..p).map(|j| a[i][j] * x[j]).sum())
            .collect()
    };
    let mut out = Vec::new();
    for _ in 0..k {
        let mut best: Option<(usize, f64)> = None;
        for (ci, c) in cand.iter().enumerate() {
            if out.iter().any(|(i, _)| *i == ci) {
                continue;
            }
            let ac = mv(&a, c);
            let denom = 1.0 + c.iter().zip(&ac).map(|(x, y)| x * y).sum::<f64>();
            let drop = region
                .iter()
                .map(|r| r.iter().zip(&ac).map(|(x, y)| x * y).sum::<f64>().powi(2))
                .sum::<f64>()
                / (denom * region.len().max(1) as f64);
            if best.is_none_or(|b| drop > b.1) {
                best = Some((ci, drop));
            }
        }
        let Some((ci, drop)) = best else { break };
        let ac = mv(&a, &cand[ci]);
        let denom = 1.0 + cand[ci].iter().zip(&ac).map(|(x, y)| x * y).sum::<f64>();
        for i in 0..p {
            for j in 0..p {
                a[i][j] -= ac[i] * ac[j] / denom;
            }
        }
        out.push((ci, drop));
    }
    out
}

/// The next `k` coating trials for `model` (an OLS model: its (Z1'Z1)^-1 is stored).
pub fn suggest_trials(
    model: &AdhesionModel,
    surface: &SurfaceIndex,
    opts: &RecommendOptions,
    k: usize,
) -> Result<Vec<Suggestion>> {
    let Some(m_inv) = model.interval.xtx_inv.clone() else {
        return Err(Error::Invalid(format!(
            "the adhesion model is {} and stores no (Z'Z)^-1: trial design needs an OLS model (`bic fit` selects one on most data)",
            model.method
        )));
    };
    let preds = evaluated(model, surface, opts)?;
    let row = |p: &Prediction| -> Vec<f64> {
        let mut r = vec![1.0];
        for d in &model.features {
            let v = p.features.get(&d.name.name()).map_or(0.0, |u| u.value);
            let si = v * d.name.key_unit().1;
            r.push((si - d.mean_si) / d.sd_si);
        }
        r
    };
    let cand: Vec<Vec<f64>> = preds.iter().map(row).collect();
    let region: Vec<Vec<f64>> = preds
        .iter()
        .filter(|p| p_covers(p, opts.treatment_s) >= 0.5)
        .map(row)
        .collect();
    let region = if region.is_empty() {
        cand.clone()
    } else {
        region
    };
    let s2 = (model.interval.scale_si / model.data_unit.to_si()).powi(2);
    Ok(i_optimal(&m_inv, &cand, &region, k)
        .into_iter()
        .map(|(i, drop)| {
            let p = &preds[i];
            Suggestion {
                d_mm: p.condition.d_mm,
                balls: p.condition.balls,
                ff: p.condition.ff,
                score: drop * s2,
                reason: format!(
                    "I-optimal: measuring here lowers the mean prediction variance over the {} covering conditions by {:.3} {u}^2 (model features {})",
                    region.len(),
                    drop * s2,
                    p.features
                        .iter()
                        .map(|(k, v)| format!("{k} = {:.4}", v.value))
                        .collect::<Vec<_>>()
                        .join(", "),
                    u = model.data_unit.as_str()
                ),
            }
        })
        .collect())
}

/// The suggestions as a conditions CSV that `bic sweep` reads: one row per seed.
pub fn conditions_csv(s: &[Suggestion], seeds: u32, series: &str, header_comment: &str) -> String {
    let mut out = String::new();
    for l in header_comment.lines() {
        out.push_str(&format!("# {l}\n"));
    }
    out.push_str("name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact,settle_steps_per_contact,seed,reason\n");
    for x in s {
        for seed in 1..=seeds {
            out.push_str(&format!(
                "d{}_n{}_s{seed},{series},{},{},,,,,,{seed},\"{}\"\n",
                x.d_mm,
                x.balls,
                x.d_mm,
                x.balls,
                x.reason.replace('"', "'")
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests;
