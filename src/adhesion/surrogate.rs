//! The DEM surrogate: Gaussian processes ([`super::gp`]) over the design plane, one per
//! statistic, and one monotone distribution of the per-impact peak stress per condition.
//!
//! **Distribution.** Each node's impact histogram (`impact_histogram_top.csv`, 10 bins a
//! decade, pooled over its seeds) gives the survival S(L_k) = P(peak >= L_k) at the grid
//! edges L_k = 10^(k/10) MPa. The surrogate models the conditional survivals
//! r_k = S(L_k) / S(L_k-1) on the logit scale, one GP per edge, each node's noise the
//! binomial variance of its count (Jeffreys estimate (n_k + 1/2) / (n_k-1 + 1)); for a
//! multinomial sample these conditional fractions are independent, so the edges are
//! modelled separately. A condition's S is the product of its r_k: non-increasing in
//! the stress by construction, whatever the GPs say. Between edges log S is linear in
//! log stress. Every quantile, exceedance fraction and the mean printed for a condition
//! come from that one S, so they cannot contradict each other; the maximum (an extreme
//! of the sample, not a property of S) has its own GP and is raised to p99 where it
//! falls below it.
//!
//! **Other statistics** (impact rate, KE rates, uniformity CV, coverage time, the share
//! of the disc that is ever covered): one GP each, positive statistics on the log scale,
//! shares on the logit scale; a node's noise is its seed standard error on that scale
//! (the node's relative seed variance averaged with the pooled one, a shrinkage that
//! steadies the 2-degree-of-freedom estimate of three seeds; one-seed nodes take the
//! pooled one).
//!
//! **Uncertainty.** The edges' errors are taken as one common shift, each edge by its own
//! sd ([`EDGE_CORRELATION`]); every derived statistic is monotone in the shift, so its
//! 95 % interval is its value at the shift -z and +z (no sampling). The other statistics'
//! intervals are their GP's normal on its scale. The sd at a node is about the node's
//! noise and grows away from the nodes.

use super::features::{Feature, FeatureValues};
use super::gp::{Gp, Posterior};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Two-sided level of the intervals.
pub const LEVEL: f64 = 0.95;
/// z(0.975).
pub const Z95: f64 = 1.959_963_984_540_054;
/// Correlation of the edges' errors: 1, one common shift of every edge by its own sd
/// (comonotone; the interval code relies on it). The seeds show why: their conditional survivals scatter about
/// binomially edge by edge (variance ratio ~1.0 median on the logit scale), but the
/// survival S scatters 2.2x (median; mean 4.9x) more than a binomial, because a seed's
/// deviation has one sign over many edges. Independent edges (0) cover 53-79 % of the
/// held-out nodes' quantiles; 1 needs no tuning and gives 91-100 % (docs/surrogate.md).
pub const EDGE_CORRELATION: f64 = 1.0;

/// An edge GP needs this many nodes with impacts beyond the edge below it.
const MIN_EDGE_NODES: usize = 3;

/// Grid edge k in MPa (the impact histogram's grid).
pub fn edge_mpa(k: i32) -> f64 {
    crate::process::impact_histogram::edge(k)
}

/// How a statistic is transformed before its GP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    Log,
    Logit,
    Linear,
}

/// Shares are clamped to [SHARE_EPS, 1 - SHARE_EPS] before the logit.
const SHARE_EPS: f64 = 1e-3;

impl Scale {
    pub fn forward(self, v: f64) -> f64 {
        match self {
            Scale::Log => v.ln(),
            Scale::Logit => {
                let p = v.clamp(SHARE_EPS, 1.0 - SHARE_EPS);
                (p / (1.0 - p)).ln()
            }
            Scale::Linear => v,
        }
    }
    pub fn inverse(self, z: f64) -> f64 {
        match self {
            Scale::Log => z.exp(),
            Scale::Logit => 1.0 / (1.0 + (-z).exp()),
            Scale::Linear => z,
        }
    }
    /// d(forward)/dv at v: the delta method's factor for a noise variance.
    fn slope(self, v: f64) -> f64 {
        match self {
            Scale::Log => 1.0 / v,
            Scale::Logit => {
                let p = v.clamp(SHARE_EPS, 1.0 - SHARE_EPS);
                1.0 / (p * (1.0 - p))
            }
            Scale::Linear => 1.0,
        }
    }
}

/// What the surrogate is fitted from, per node.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeData {
    /// Position in the scaled design plane.
    pub x: [f64; 2],
    pub seeds: usize,
    /// Ball count: the roughness weight is 1 / balls (`gp` module doc).
    pub balls: usize,
    /// Peak-stress histogram of the top surface, pooled over seeds: (bin k, count).
    pub stress_counts: Vec<(i32, u64)>,
    /// Seed means and sds of the statistics (SI), as the surface nodes hold them.
    pub values_si: FeatureValues,
    pub seed_sd_si: FeatureValues,
    /// Share of the disc ever covered at the coverage definition (seed mean, sd).
    pub attainable_share: Option<(f64, f64)>,
}

/// One statistic's GP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatModel {
    pub feature: Feature,
    pub scale: Scale,
    pub gp: Gp,
}

/// The peak-stress distribution: edges `first_edge..=last_edge` of the grid; S = 1 at
/// the first, 0 at the last; `edges[i]` models r at edge first_edge + 1 + i.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressDistribution {
    pub first_edge: i32,
    pub last_edge: i32,
    /// Per inner edge: its GP over logit r, or the pooled r of all nodes where fewer
    /// than three nodes reach the edge below.
    pub edges: Vec<EdgeModel>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeModel {
    Gp(Gp),
    Pooled(f64),
}

/// The fitted surrogate (part of `models/dem_surface.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Surrogate {
    pub method: String,
    pub distribution: StressDistribution,
    pub stats: Vec<StatModel>,
    /// GP of the share of the disc that is ever covered (logit), where the nodes carry it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attainable_share: Option<Gp>,
    /// Exceedance thresholds reported (MPa), those the summaries list.
    pub thresholds_mpa: Vec<u32>,
    /// Per stress statistic read off the distribution (mean, p50, p90, p99): the RMS
    /// over the nodes of ln(value read off the node's own histogram / its exact value).
    /// The 10-a-decade grid resolves a quantile to a few per cent; the intervals add
    /// this in quadrature on the log scale, since the node means they are checked
    /// against are the exact values.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub resolution_log_sd: BTreeMap<Feature, f64>,
}

/// The statistics taken from the distribution.
pub fn from_distribution(f: Feature) -> bool {
    matches!(
        f,
        Feature::StressPeakMeanMpa
            | Feature::StressPeakP50Mpa
            | Feature::StressPeakP90Mpa
            | Feature::StressPeakP99Mpa
            | Feature::FractionAbove(_)
    )
}

fn is_share(f: Feature) -> bool {
    matches!(f, Feature::FractionAbove(_) | Feature::FractionAboveYield)
}

/// Pooled relative (absolute for shares) seed variance per feature over nodes with
/// several seeds.
fn pooled_rel_var(nodes: &[NodeData], f: Feature) -> f64 {
    let v: Vec<f64> = nodes
        .iter()
        .filter(|n| n.seeds >= 2)
        .filter_map(|n| {
            let (m, sd) = (*n.values_si.get(&f)?, *n.seed_sd_si.get(&f)?);
            Some(if is_share(f) {
                sd * sd
            } else if m > 0.0 {
                (sd / m).powi(2)
            } else {
                return None;
            })
        })
        .collect();
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// A condition's roughness weight (`gp` module doc): 1 / balls.
pub fn rough_weight_of(balls: usize) -> f64 {
    1.0 / balls.max(1) as f64
}

fn rough_weight(n: &NodeData) -> f64 {
    rough_weight_of(n.balls)
}

/// Survival counts of a node at edge k: impacts in bins >= k.
fn beyond(counts: &[(i32, u64)], k: i32) -> u64 {
    counts.iter().filter(|(b, _)| *b >= k).map(|(_, c)| c).sum()
}

fn fit_distribution(nodes: &[NodeData]) -> Option<StressDistribution> {
    let first = nodes
        .iter()
        .filter_map(|n| n.stress_counts.iter().map(|c| c.0).min())
        .min()?;
    let last = nodes
        .iter()
        .filter_map(|n| n.stress_counts.iter().map(|c| c.0).max())
        .max()?
        + 1;
    let mut edges = Vec::new();
    for k in first + 1..last {
        let (mut x, mut y, mut noise, mut w) = (vec![], vec![], vec![], vec![]);
        let (mut num, mut den) = (0u64, 0u64);
        for n in nodes {
            let below = beyond(&n.stress_counts, k - 1);
            if below == 0 {
                continue;
            }
            let above = beyond(&n.stress_counts, k);
            num += above;
            den += below;
            let r = (above as f64 + 0.5) / (below as f64 + 1.0);
            x.push(n.x);
            y.push((r / (1.0 - r)).ln());
            noise.push(1.0 / ((below as f64 + 1.0) * r * (1.0 - r)));
            w.push(rough_weight(n));
        }
        let model = if x.len() >= MIN_EDGE_NODES {
            Gp::fit_rough(x, y, noise, w).map(EdgeModel::Gp)
        } else {
            None
        };
        edges.push(model.unwrap_or(EdgeModel::Pooled(if den > 0 {
            num as f64 / den as f64
        } else {
            0.0
        })));
    }
    Some(StressDistribution {
        first_edge: first,
        last_edge: last,
        edges,
    })
}

/// A node's noise variance of statistic `f` on the GP's scale: its relative (absolute on
/// the logit and linear scales) seed variance averaged with the pooled one (`pooled`),
/// the pooled one alone for a one-seed node, over the seeds, through the scale.
fn stat_noise_var(n: &NodeData, f: Feature, scale: Scale, pooled: f64) -> f64 {
    let m = n.values_si[&f];
    let sd = n.seed_sd_si.get(&f).copied().unwrap_or(0.0);
    let own = match scale {
        Scale::Log => (sd / m).powi(2),
        _ => sd * sd,
    };
    let rel_var = if n.seeds >= 2 {
        0.5 * (own + pooled)
    } else {
        pooled
    };
    let on_scale = match scale {
        Scale::Log => rel_var,
        _ => rel_var * scale.slope(m).powi(2),
    };
    on_scale / n.seeds.max(1) as f64
}

/// The GP of one statistic over the nodes that carry it (None below 3 nodes or where
/// the fit fails).
fn fit_stat(nodes: &[NodeData], f: Feature) -> Option<StatModel> {
    let with: Vec<&NodeData> = nodes
        .iter()
        .filter(|n| n.values_si.contains_key(&f))
        .collect();
    if with.len() < 3 {
        return None;
    }
    let scale = if is_share(f) {
        Scale::Logit
    } else if with.iter().all(|n| n.values_si[&f] > 0.0) {
        Scale::Log
    } else {
        Scale::Linear
    };
    let pooled = pooled_rel_var(nodes, f);
    let (mut x, mut y, mut noise, mut w) = (vec![], vec![], vec![], vec![]);
    for n in with {
        let m = n.values_si[&f];
        let var = stat_noise_var(n, f, scale, pooled);
        x.push(n.x);
        y.push(scale.forward(m));
        noise.push(var);
        w.push(rough_weight(n));
    }
    Gp::fit_rough(x, y, noise, w).map(|gp| StatModel {
        feature: f,
        scale,
        gp,
    })
}

fn fit_attainable(nodes: &[NodeData]) -> Option<Gp> {
    let (mut x, mut y, mut noise, mut w) = (vec![], vec![], vec![], vec![]);
    for n in nodes {
        let Some((m, sd)) = n.attainable_share else {
            continue;
        };
        // A share of 40 equal bins: at least a quarter bin of binomial-like noise.
        let var = (sd * sd / n.seeds.max(1) as f64).max((0.25f64 / 40.0).powi(2));
        x.push(n.x);
        y.push(Scale::Logit.forward(m));
        noise.push(var * Scale::Logit.slope(m).powi(2));
        w.push(rough_weight(n));
    }
    if x.len() < 3 {
        return None;
    }
    Gp::fit_rough(x, y, noise, w)
}

/// A node's own survival at edges first..=last, from its pooled counts.
fn node_survival(counts: &[(i32, u64)], first: i32, last: i32) -> Vec<f64> {
    let total = beyond(counts, first).max(1) as f64;
    let mut s: Vec<f64> = (first..last)
        .map(|k| beyond(counts, k) as f64 / total)
        .collect();
    s.push(0.0);
    s
}

/// The histogram's resolution of the stress statistics ([`Surrogate::resolution_log_sd`]).
fn resolution(nodes: &[NodeData], (first, last): (i32, i32)) -> BTreeMap<Feature, f64> {
    let keys = [
        (Feature::StressPeakMeanMpa, None),
        (Feature::StressPeakP50Mpa, Some(0.5)),
        (Feature::StressPeakP90Mpa, Some(0.9)),
        (Feature::StressPeakP99Mpa, Some(0.99)),
    ];
    let mut out = BTreeMap::new();
    for (f, q) in keys {
        let errs: Vec<f64> = nodes
            .iter()
            .filter(|n| !n.stress_counts.is_empty())
            .filter_map(|n| {
                let exact = *n.values_si.get(&f)? / 1e6;
                let s = node_survival(&n.stress_counts, first, last);
                let ds = DistStats { first, s: &s };
                let v = q.map_or_else(|| ds.mean(), |p| ds.quantile(p));
                (exact > 0.0 && v > 0.0).then(|| (v / exact).ln())
            })
            .collect();
        if !errs.is_empty() {
            let ms = errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64;
            out.insert(f, ms.sqrt());
        }
    }
    out
}

impl Surrogate {
    /// Fit every GP. `features`: the statistics the nodes carry.
    pub fn fit(
        nodes: &[NodeData],
        features: &[Feature],
        thresholds_mpa: Vec<u32>,
    ) -> Option<Surrogate> {
        let distribution = fit_distribution(nodes)?;
        let distribution_first_last = (distribution.first_edge, distribution.last_edge);
        let stats = features
            .iter()
            .filter(|f| !from_distribution(**f))
            .filter_map(|f| fit_stat(nodes, *f))
            .collect();
        Some(Surrogate {
            method: "Gaussian-process surrogate (universal kriging, Matern 5/2, REML; adhesion::gp) in (ln d, ff) scaled to [0, 1]: one monotone peak-stress distribution (conditional survivals at the histogram's edges, logit) and one GP per other statistic (log or logit scale), each node's seed or binomial noise plus a fitted nugget".into(),
            distribution,
            stats,
            attainable_share: fit_attainable(nodes),
            resolution_log_sd: resolution(nodes, distribution_first_last),
            thresholds_mpa,
        })
    }

    /// Factorise every GP once.
    pub fn index(&self) -> Option<SurrogateIndex<'_>> {
        let edges = self
            .distribution
            .edges
            .iter()
            .map(|e| match e {
                EdgeModel::Gp(g) => g.posterior().map(|p| EdgePost::Gp(Box::new(p))),
                EdgeModel::Pooled(r) => Some(EdgePost::Pooled(*r)),
            })
            .collect::<Option<Vec<_>>>()?;
        let stats = self
            .stats
            .iter()
            .map(|s| s.gp.posterior().map(|p| (s, p)))
            .collect::<Option<Vec<_>>>()?;
        let attainable = match &self.attainable_share {
            Some(g) => Some(g.posterior()?),
            None => None,
        };
        Some(SurrogateIndex {
            surrogate: self,
            edges,
            stats,
            attainable,
        })
    }
}

enum EdgePost {
    Gp(Box<Posterior>),
    Pooled(f64),
}

/// A surrogate ready to answer.
pub struct SurrogateIndex<'a> {
    pub surrogate: &'a Surrogate,
    edges: Vec<EdgePost>,
    stats: Vec<(&'a StatModel, Posterior)>,
    attainable: Option<Posterior>,
}

/// A statistic at one condition: value and its 95 % interval (SI), and the sd used to
/// propagate it (SI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub value: f64,
    pub lower: f64,
    pub upper: f64,
    pub sd: f64,
}

/// The surrogate's answer at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct SurrogateValue {
    pub stats: BTreeMap<Feature, Estimate>,
    /// Share of the disc ever covered (value, lower, upper).
    pub attainable_share: Option<Estimate>,
    /// The distribution's survival at the grid edges (point estimate): (edge MPa, S).
    pub survival: Vec<(f64, f64)>,
}

/// Survival at the edges from conditional survivals.
fn survival_of(r: &[f64]) -> Vec<f64> {
    let mut s = Vec::with_capacity(r.len() + 2);
    s.push(1.0);
    let mut acc = 1.0;
    for x in r {
        acc *= x;
        s.push(acc);
    }
    s.push(0.0);
    s
}

/// The statistics of a survival function at edges first..=last.
struct DistStats<'a> {
    first: i32,
    s: &'a [f64],
}

impl DistStats<'_> {
    fn ln_edge(&self, i: usize) -> f64 {
        edge_mpa(self.first + i as i32).ln()
    }
    /// P(peak >= x MPa).
    fn exceed(&self, x_mpa: f64) -> f64 {
        let lx = x_mpa.ln();
        let n = self.s.len();
        if lx <= self.ln_edge(0) {
            return 1.0;
        }
        if lx >= self.ln_edge(n - 1) {
            return 0.0;
        }
        let i = ((0..n - 1).find(|&i| lx < self.ln_edge(i + 1))).unwrap_or(n - 2);
        let t = (lx - self.ln_edge(i)) / (self.ln_edge(i + 1) - self.ln_edge(i));
        let (a, b) = (self.s[i], self.s[i + 1]);
        if a <= 0.0 {
            0.0
        } else if b <= 0.0 {
            a * (1.0 - t)
        } else {
            (a.ln() + t * (b.ln() - a.ln())).exp()
        }
    }
    /// The stress (MPa) where S falls to 1 - p (the inverse of `exceed`).
    fn quantile(&self, p: f64) -> f64 {
        let target = 1.0 - p;
        let n = self.s.len();
        let i = (0..n - 1)
            .find(|&i| self.s[i + 1] < target)
            .unwrap_or(n - 2);
        let (a, b) = (self.s[i], self.s[i + 1]);
        let t = if b <= 0.0 {
            (1.0 - target / a).clamp(0.0, 1.0)
        } else if a > b {
            ((target.ln() - a.ln()) / (b.ln() - a.ln())).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (self.ln_edge(i) + t * (self.ln_edge(i + 1) - self.ln_edge(i))).exp()
    }
    /// Mean (MPa): each bin's mass at its log-uniform mean.
    fn mean(&self) -> f64 {
        (0..self.s.len() - 1)
            .map(|i| {
                let (lo, hi) = (self.ln_edge(i).exp(), self.ln_edge(i + 1).exp());
                (self.s[i] - self.s[i + 1]) * (hi - lo) / (hi / lo).ln()
            })
            .sum()
    }
}

impl SurrogateIndex<'_> {
    /// The statistics of the condition at `x` with `balls` balls. `extra_var` adds a variance on every GP's own scale per
    /// edge / statistic (the held-out node's noise in the leave-one-out check); None for
    /// a prediction of the condition's mean.
    pub fn query(&self, x: [f64; 2], balls: usize, extra: Option<&ExtraNoise>) -> SurrogateValue {
        let w = rough_weight_of(balls);
        let d = &self.surrogate.distribution;
        let ne = self.edges.len();
        let mut means = Vec::with_capacity(ne);
        let mut sds = Vec::with_capacity(ne);
        for (i, e) in self.edges.iter().enumerate() {
            match e {
                EdgePost::Gp(p) => {
                    let (m, v) = p.predict_at(x, w);
                    let add = extra.map_or(0.0, |x| {
                        x.edge_var.get(i).copied().unwrap_or(0.0) + p.gp().nugget_var
                    });
                    means.push(m);
                    sds.push((v + add).sqrt());
                }
                EdgePost::Pooled(r) => {
                    means.push(Scale::Logit.forward(*r));
                    sds.push(0.0);
                }
            }
        }
        let sig = |z: f64| 1.0 / (1.0 + (-z).exp());
        let point_r: Vec<f64> = means.iter().map(|m| sig(*m)).collect();
        let point_s = survival_of(&point_r);
        let thresholds = &self.surrogate.thresholds_mpa;
        let derived = |s: &[f64]| -> Vec<f64> {
            let ds = DistStats {
                first: d.first_edge,
                s,
            };
            let mut v = vec![
                ds.mean(),
                ds.quantile(0.5),
                ds.quantile(0.9),
                ds.quantile(0.99),
            ];
            v.extend(thresholds.iter().map(|t| ds.exceed(*t as f64)));
            v
        };
        let point = derived(&point_s);
        // Every edge shifted by its own sd in one direction (EDGE_CORRELATION = 1): each
        // r_k rises with the shift, so S rises at every stress and every derived
        // statistic is monotone in it; its 95 % interval is exactly its value at -z / +z.
        let at = |shift: f64| {
            let r: Vec<f64> = means
                .iter()
                .zip(&sds)
                .map(|(m, s)| sig(m + shift * s))
                .collect();
            derived(&survival_of(&r))
        };
        let (lo, hi) = (at(-Z95), at(Z95));
        let mut stats = BTreeMap::new();
        let mut keys = vec![
            Feature::StressPeakMeanMpa,
            Feature::StressPeakP50Mpa,
            Feature::StressPeakP90Mpa,
            Feature::StressPeakP99Mpa,
        ];
        keys.extend(thresholds.iter().map(|t| Feature::FractionAbove(*t)));
        for (j, f) in keys.into_iter().enumerate() {
            let to_si = if is_share(f) { 1.0 } else { 1e6 };
            let (a, b) = (lo[j].min(point[j]), hi[j].max(point[j]));
            let (a, b) = match self.surrogate.resolution_log_sd.get(&f) {
                Some(r) if point[j] > 0.0 && a > 0.0 => {
                    let widen = |h: f64| (h * h + (Z95 * r).powi(2)).sqrt();
                    let v = point[j];
                    (
                        v * (-widen((v / a).ln())).exp(),
                        v * widen((b / v).ln()).exp(),
                    )
                }
                _ => (a, b),
            };
            stats.insert(
                f,
                Estimate {
                    value: point[j] * to_si,
                    lower: a * to_si,
                    upper: b * to_si,
                    sd: (b - a) / (2.0 * Z95) * to_si,
                },
            );
        }
        for (m, p) in &self.stats {
            let (mu, v) = p.predict_at(x, w);
            let add = extra.map_or(0.0, |x| {
                x.stat_var.get(&m.feature).copied().unwrap_or(0.0) + p.gp().nugget_var
            });
            let sd = (v + add).sqrt();
            let value = m.scale.inverse(mu);
            stats.insert(
                m.feature,
                Estimate {
                    value,
                    lower: m.scale.inverse(mu - Z95 * sd),
                    upper: m.scale.inverse(mu + Z95 * sd),
                    sd: sd / m.scale.slope(value),
                },
            );
        }
        // The sample maximum is at least the distribution's p99.
        if let (Some(p99), Some(mx)) = (
            stats.get(&Feature::StressPeakP99Mpa).copied(),
            stats.get_mut(&Feature::StressPeakMaxMpa),
        ) {
            mx.value = mx.value.max(p99.value);
            mx.lower = mx.lower.max(p99.lower);
            mx.upper = mx.upper.max(p99.upper).max(mx.value);
        }
        let attainable_share = self.attainable.as_ref().map(|p| {
            let (mu, v) = p.predict_at(x, w);
            let sd = (v + extra.map_or(0.0, |x| x.attainable_var + p.gp().nugget_var)).sqrt();
            let value = Scale::Logit.inverse(mu);
            Estimate {
                value,
                lower: Scale::Logit.inverse(mu - Z95 * sd),
                upper: Scale::Logit.inverse(mu + Z95 * sd),
                sd: sd / Scale::Logit.slope(value),
            }
        });
        let survival = (0..point_s.len())
            .map(|i| (edge_mpa(d.first_edge + i as i32), point_s[i]))
            .collect();
        SurrogateValue {
            stats,
            attainable_share,
            survival,
        }
    }
}

impl Surrogate {
    /// Refit one statistic's GP over `nodes` in place (dropped where it cannot be fitted):
    /// the coverage time at another definition ([`super::coverage`]).
    pub fn refit_stat(&mut self, nodes: &[NodeData], f: Feature) {
        let new = fit_stat(nodes, f);
        match (self.stats.iter().position(|s| s.feature == f), new) {
            (Some(i), Some(m)) => self.stats[i] = m,
            (Some(i), None) => {
                self.stats.remove(i);
            }
            (None, Some(m)) => self.stats.push(m),
            (None, None) => {}
        }
    }
}

/// Leave-one-out of one statistic's GP alone (each node left out, the GP refitted on the
/// others, the node's observed mean checked against the 95 % interval of its condition
/// plus its own noise): (nodes, inside, RMS relative error). None below 4 nodes.
pub fn stat_loo(nodes: &[NodeData], f: Feature) -> Option<(usize, usize, f64)> {
    let with: Vec<usize> = (0..nodes.len())
        .filter(|i| nodes[*i].values_si.contains_key(&f))
        .collect();
    if with.len() < 4 {
        return None;
    }
    let (mut n, mut inside, mut ss) = (0, 0, 0.0);
    for &i in &with {
        let others: Vec<NodeData> = nodes
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(_, x)| x.clone())
            .collect();
        let Some(m) = fit_stat(&others, f) else {
            continue;
        };
        let Some(post) = m.gp.posterior() else {
            continue;
        };
        let node = &nodes[i];
        let (mu, v) = post.predict_at(node.x, rough_weight(node));
        let noise = stat_noise_var(node, f, m.scale, pooled_rel_var(&others, f));
        let sd = (v + noise + m.gp.nugget_var).sqrt();
        let obs = node.values_si[&f];
        n += 1;
        inside += usize::from((m.scale.forward(obs) - mu).abs() <= Z95 * sd);
        ss += ((m.scale.inverse(mu) - obs) / obs).powi(2);
    }
    (n > 0).then(|| (n, inside, (ss / n as f64).sqrt()))
}

/// A held-out node's own noise, per GP, on each GP's scale (leave-one-out).
#[derive(Clone, Debug, Default)]
pub struct ExtraNoise {
    pub edge_var: Vec<f64>,
    pub stat_var: BTreeMap<Feature, f64>,
    pub attainable_var: f64,
}

impl Surrogate {
    /// The noise the fit would give `node` (for the leave-one-out check: a held-out
    /// node's observed mean = the condition's mean + this noise).
    pub fn node_noise(&self, nodes: &[NodeData], node: &NodeData) -> ExtraNoise {
        let d = &self.distribution;
        let edge_var = (d.first_edge + 1..d.last_edge)
            .map(|k| {
                let below = beyond(&node.stress_counts, k - 1);
                let above = beyond(&node.stress_counts, k);
                if below == 0 {
                    return 0.0;
                }
                let r = (above as f64 + 0.5) / (below as f64 + 1.0);
                1.0 / ((below as f64 + 1.0) * r * (1.0 - r))
            })
            .collect();
        let mut stat_var = BTreeMap::new();
        for s in &self.stats {
            let f = s.feature;
            if !node.values_si.contains_key(&f) {
                continue;
            }
            let v = stat_noise_var(node, f, s.scale, pooled_rel_var(nodes, f));
            stat_var.insert(f, v);
        }
        let attainable_var = node.attainable_share.map_or(0.0, |(m, sd)| {
            (sd * sd / node.seeds.max(1) as f64).max((0.25f64 / 40.0).powi(2))
                * Scale::Logit.slope(m).powi(2)
        });
        ExtraNoise {
            edge_var,
            stat_var,
            attainable_var,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_exceedances_invert_each_other() {
        // A survival over 20 edges from 10^0.5 MPa.
        let r: Vec<f64> = (0..18).map(|i| 0.95 - 0.04 * i as f64).collect();
        let s = survival_of(&r);
        let ds = DistStats { first: 5, s: &s };
        for p in [0.1, 0.5, 0.9, 0.99] {
            let q = ds.quantile(p);
            let back = ds.exceed(q);
            assert!((back - (1.0 - p)).abs() < 1e-9, "p {p}: q {q}, S(q) {back}");
        }
        let mut last = 1.0;
        for k in 0..100 {
            let x = 3.0 * 1.05f64.powi(k);
            let e = ds.exceed(x);
            assert!(e <= last + 1e-15);
            last = e;
        }
    }

    #[test]
    fn mean_of_a_single_bin_is_its_log_uniform_mean() {
        let s = vec![1.0, 0.0];
        let ds = DistStats { first: 30, s: &s };
        let (lo, hi) = (1000.0, edge_mpa(31));
        assert!((ds.mean() - (hi - lo) / (hi / lo).ln()).abs() < 1e-9);
    }
}
