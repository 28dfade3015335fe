//! DEM response surface over (d, ff): scattered interpolation between simulated nodes.
//!
//! Each node is one simulated condition (its seeds averaged, `features::dem_points`).
//! Between nodes the surface uses natural-neighbour (Sibson) interpolation in the plane
//! u = ln d, v = ff, each axis scaled to [0, 1] over the nodes (spade's Delaunay
//! triangulation). Sibson weights are >= 0 and sum to 1. Fractions are interpolated as
//! the weighted mean of the node values, every statistic that is > 0 at all nodes
//! (stresses, rates, energies, times) as their weighted geometric mean (log space: they
//! span decades over the design). Both are monotone in each node value, so any
//! inequality between two statistics that holds at every node holds everywhere
//! (p50 <= p90 <= p99 <= max, mean <= max), and values stay within the nodes' range
//! (fractions in [0, 1], rates >= 0); the nodes are checked for exactly those when the
//! surface is built. Outside the convex hull of the nodes the surface refuses and names
//! the nearest node.
//!
//! The interpolation error is measured by leaving each node out in turn (only nodes
//! inside the hull of the others can be predicted) and kept per statistic (`loo`).

use super::features::{
    available_features, common_coverage, dem_points, optional_features, partial_coverage, DemPoint,
    Feature, FeatureValues,
};
use super::stats::mean;
use super::summary::{common_law, CoverageDef, LoadedSummary, SummaryRef};
use super::surrogate::{Estimate, NodeData, Surrogate, SurrogateIndex};
use super::{Error, Result};
use serde::{Deserialize, Serialize};
use spade::{DelaunayTriangulation, Point2, Triangulation};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Artifact schema identifier.
pub const SURFACE_SCHEMA: &str = "bic.dem_surface/3";

/// Relative slack of the node validity checks (rounding in the summaries' JSON).
const ORDER_SLACK: f64 = 1e-9;

/// A query of a node's d whose ff is within this relative distance of the node's ff but
/// just outside the hull (a corner node queried with a ball count rounded differently,
/// e.g. 15,916 instead of 15,921 balls of 1 mm) takes the node's values, with a warning.
pub const NODE_SNAP_FF_REL: f64 = 0.01;

/// One simulated condition of the design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceNode {
    pub d_m: f64,
    pub ff: f64,
    pub balls: usize,
    /// The runs behind the node (one per seed).
    pub summaries: Vec<SummaryRef>,
    /// Mean over the seeds, SI.
    pub values_si: FeatureValues,
    /// Sample sd over the seeds (0 for one seed), SI.
    pub seed_sd_si: FeatureValues,
    /// The statistics window of its runs (s), where recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_s: Option<f64>,
    /// Top-surface peak-stress histogram (the law's area definition), pooled over the
    /// seeds: (bin k of the 10-a-decade grid, count); empty when a seed has none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stress_counts: Vec<(i32, u64)>,
    /// Share of the disc ever covered at the coverage definition: seed mean and sd.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attainable_share: Option<(f64, f64)>,
    /// Per seed, its substrate map's per-bin coverage rates mu_b (1/s, at the design's
    /// stress threshold): another k or share is recomputed from them
    /// ([`super::coverage`]). Empty when a seed has no map.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub coverage_rates_per_s: Vec<Vec<f64>>,
}

impl SurfaceNode {
    pub fn seeds(&self) -> usize {
        self.summaries.len()
    }
    /// "d = 5 mm, 125 balls (ff 0.1865)".
    pub fn label(&self) -> String {
        format!(
            "d = {} mm, {} balls (ff {:.4})",
            self.d_m * 1e3,
            self.balls,
            self.ff
        )
    }
}

/// Leave-one-out interpolation error of one statistic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LooError {
    /// Nodes that could be left out (inside the hull of the others).
    pub nodes: usize,
    /// Fractions: RMS absolute error; other statistics: RMS error relative to the
    /// left-out node's value.
    pub rms: f64,
    /// Largest error in the same measure.
    pub max: f64,
    /// "absolute" or "relative".
    pub measure: String,
}

/// The range of the nodes (the axes are scaled over it).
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
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub nodes: Vec<SurfaceNode>,
    pub bounds: Bounds,
    pub interpolation: String,
    /// Statistics interpolated in log space (weighted geometric mean of the node values);
    /// the others linearly. Absent in older artifacts: all linear.
    #[serde(default)]
    pub log_features: Vec<Feature>,
    pub loo: BTreeMap<Feature, LooError>,
    /// Pooled relative seed sd per statistic over the nodes with >= 2 seeds (absolute
    /// for fractions); stands in for the spread at one-seed nodes.
    pub pooled_seed_sd: BTreeMap<Feature, f64>,
    /// Nodes with >= 2 seeds behind `pooled_seed_sd`.
    pub multi_seed_nodes: usize,
    pub summaries: Vec<SummaryRef>,
    /// The thresholds of the nodes' `coverage_time_s` (absent when the nodes carry none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<CoverageDef>,
    /// The Gaussian-process surrogate that answers queries; absent when a node lacks its
    /// impact histogram, and then the natural-neighbour interpolation answers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surrogate: Option<Surrogate>,
    /// The surrogate's leave-one-out calibration per statistic (empty without one).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub surrogate_loo: BTreeMap<Feature, Calibration>,
}

/// Leave-one-out calibration of one statistic: each node is left out, the surrogate
/// refitted on the others and its 95 % predictive interval for the node's observed seed
/// mean (the condition's mean plus the node's own noise) checked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub nodes: usize,
    /// Nodes whose observed mean lies inside the interval.
    pub inside: usize,
    /// inside / nodes.
    pub coverage: f64,
    /// RMS error of the point prediction (relative; absolute for fractions).
    pub rms: f64,
}

/// `v` without its element `i` (a leave-one-out fold).
fn all_but<T: Clone>(v: &[T], i: usize) -> Vec<T> {
    v.iter()
        .enumerate()
        .filter(|(k, _)| *k != i)
        .map(|(_, x)| x.clone())
        .collect()
}

fn beyond_total(c: &[(i32, u64)]) -> u64 {
    c.iter().map(|x| x.1).sum()
}

/// The surrogate's leave-one-out calibration over `nodes` (refits in parallel).
pub fn surrogate_loo(
    b: &Bounds,
    nodes: &[SurfaceNode],
    features: &[Feature],
) -> BTreeMap<Feature, Calibration> {
    use rayon::prelude::*;
    let data = node_data(b, nodes);
    let per_node: Vec<Vec<(Feature, bool, f64)>> = (0..nodes.len())
        .into_par_iter()
        .map(|i| {
            let others = all_but(nodes, i);
            let Some(g) = fit_surrogate(b, &others, features) else {
                return vec![];
            };
            let Some(ix) = g.index() else { return vec![] };
            let others_data = node_data(b, &others);
            let extra = g.node_noise(&others_data, &data[i]);
            let v = ix.query(data[i].x, nodes[i].balls, Some(&extra));
            v.stats
                .iter()
                .filter_map(|(f, e)| {
                    let obs = *nodes[i].values_si.get(f)?;
                    let err = if is_fraction(*f) || obs == 0.0 {
                        e.value - obs
                    } else {
                        (e.value - obs) / obs
                    };
                    // A sample fraction resolves 1 / impacts: 0 observed means "below it".
                    let slack = if is_fraction(*f) {
                        1.0 / beyond_total(&nodes[i].stress_counts).max(1) as f64
                    } else {
                        0.0
                    };
                    Some((*f, e.lower - slack <= obs && obs <= e.upper + slack, err))
                })
                .collect()
        })
        .collect();
    let mut out: BTreeMap<Feature, (usize, usize, f64)> = BTreeMap::new();
    for (f, inside, err) in per_node.into_iter().flatten() {
        let e = out.entry(f).or_insert((0, 0, 0.0));
        e.0 += 1;
        e.1 += usize::from(inside);
        e.2 += err * err;
    }
    out.into_iter()
        .map(|(f, (n, k, ss))| {
            (
                f,
                Calibration {
                    nodes: n,
                    inside: k,
                    coverage: k as f64 / n as f64,
                    rms: (ss / n as f64).sqrt(),
                },
            )
        })
        .collect()
}

/// A query outside the simulated design.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct OutsideDesign {
    pub message: String,
    /// Index of the nearest node.
    pub nearest: Option<usize>,
}

/// The surface's answer at one (d, ff).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceValue {
    pub values_si: FeatureValues,
    /// Standard error of the seed mean at this condition (interpolated), SI.
    pub seed_se_si: FeatureValues,
    /// One-sigma interpolation error (0 at a node), SI.
    pub interpolation_sd_si: FeatureValues,
    /// The node when (d, balls) is a simulated condition.
    pub at_node: Option<usize>,
    /// Node indices and natural-neighbour weights.
    pub weights: Vec<(usize, f64)>,
    /// Each statistic's value, 95 % interval and sd from the surrogate (SI); empty on
    /// the natural-neighbour path.
    pub estimates_si: BTreeMap<Feature, Estimate>,
    /// Share of the disc ever covered at the coverage definition.
    pub attainable_share: Option<Estimate>,
    pub warnings: Vec<String>,
}

fn is_fraction(f: Feature) -> bool {
    matches!(f, Feature::FractionAbove(_) | Feature::FractionAboveYield)
}

/// A statistic that breaks one of the inequalities of [`check_valid`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct NotADistribution(pub String);

/// The linear inequalities every node (and so every interpolated value) satisfies.
pub fn check_valid(values: &FeatureValues) -> Result<(), NotADistribution> {
    let g = |f: Feature| values.get(&f).copied();
    for (f, v) in values {
        if !v.is_finite() {
            return Err(NotADistribution(format!("{f} = {v} is not finite")));
        }
        if *v < 0.0 {
            return Err(NotADistribution(format!("{f} = {v} is negative")));
        }
        if is_fraction(*f) && *v > 1.0 + ORDER_SLACK {
            return Err(NotADistribution(format!("{f} = {v} is above 1")));
        }
    }
    let chain = [
        Feature::StressPeakP50Mpa,
        Feature::StressPeakP90Mpa,
        Feature::StressPeakP99Mpa,
        Feature::StressPeakMaxMpa,
    ];
    let present: Vec<(Feature, f64)> = chain
        .iter()
        .filter_map(|f| g(*f).map(|v| (*f, v)))
        .collect();
    for w in present.windows(2) {
        if w[0].1 > w[1].1 * (1.0 + ORDER_SLACK) {
            return Err(NotADistribution(format!(
                "{} = {} is above {} = {}",
                w[0].0, w[0].1, w[1].0, w[1].1
            )));
        }
    }
    if let (Some(m), Some(x)) = (g(Feature::StressPeakMeanMpa), g(Feature::StressPeakMaxMpa)) {
        if m > x * (1.0 + ORDER_SLACK) {
            return Err(NotADistribution(format!(
                "mean peak stress {m} is above the max {x}"
            )));
        }
    }
    let fr: Vec<(u32, f64)> = values
        .iter()
        .filter_map(|(f, v)| match f {
            Feature::FractionAbove(t) => Some((*t, *v)),
            _ => None,
        })
        .collect();
    for w in fr.windows(2) {
        if w[1].1 > w[0].1 + ORDER_SLACK {
            return Err(NotADistribution(format!(
                "fraction above {} MPa ({}) exceeds the fraction above {} MPa ({})",
                w[1].0, w[1].1, w[0].0, w[0].1
            )));
        }
    }
    Ok(())
}

fn node(p: &DemPoint, summaries: &[LoadedSummary], area: &str) -> SurfaceNode {
    let seeds: Vec<&LoadedSummary> = summaries
        .iter()
        .filter(|s| {
            p.summaries
                .iter()
                .any(|r| r.path == s.path.display().to_string())
        })
        .collect();
    SurfaceNode {
        d_m: p.d_m,
        ff: p.ff,
        balls: p.balls,
        summaries: p.summaries.clone(),
        values_si: p.values_si.clone(),
        seed_sd_si: p.seed_sd_si.clone(),
        window_s: p.window_s,
        stress_counts: pooled_stress_counts(&seeds, area).unwrap_or_default(),
        attainable_share: attainable_of(&seeds),
        coverage_rates_per_s: coverage_rates_of(&seeds).unwrap_or_default(),
    }
}

/// Each seed's map rates; None when a seed has no `substrate_map.csv`.
fn coverage_rates_of(seeds: &[&LoadedSummary]) -> Option<Vec<Vec<f64>>> {
    seeds
        .iter()
        .map(|s| {
            let path = s.path.parent()?.join("substrate_map.csv");
            crate::process::substrate::read_coverage_rates(&path).ok()
        })
        .collect()
}

/// The seeds' peak-stress histograms added bin by bin; None when a seed has none (or
/// its histogram holds impacts outside the grid).
fn pooled_stress_counts(seeds: &[&LoadedSummary], area: &str) -> Option<Vec<(i32, u64)>> {
    use crate::process::impact_histogram::{self as ih, Slot};
    let q = ih::stress_quantity(area)?;
    let mut acc: BTreeMap<i32, u64> = BTreeMap::new();
    for s in seeds {
        let path = s.path.parent()?.join(ih::FILE);
        if !path.exists() {
            return None;
        }
        let shown = path.display().to_string();
        let h = ih::read(&path, &shown, "bic report --histograms DIR").ok()?;
        for &(slot, c) in h.of(q.name) {
            match slot {
                Slot::Bin(k) => *acc.entry(k).or_insert(0) += c,
                _ => return None,
            }
        }
    }
    (!acc.is_empty()).then(|| acc.into_iter().collect())
}

/// Mean and sample sd over the seeds of the share of the disc ever covered.
fn attainable_of(seeds: &[&LoadedSummary]) -> Option<(f64, f64)> {
    let v: Vec<f64> = seeds
        .iter()
        .map(|s| {
            Some(
                s.summary
                    .substrate
                    .as_ref()?
                    .map
                    .coverage_time_s
                    .attainable_share,
            )
        })
        .collect::<Option<_>>()?;
    (!v.is_empty()).then(|| (mean(&v), super::stats::sample_sd(&v)))
}

/// The surrogate's inputs, one per node.
pub fn node_data(b: &Bounds, nodes: &[SurfaceNode]) -> Vec<NodeData> {
    nodes
        .iter()
        .map(|n| {
            let p = scaled(b, n.d_m, n.ff);
            NodeData {
                x: [p.x, p.y],
                seeds: n.seeds(),
                balls: n.balls,
                stress_counts: n.stress_counts.clone(),
                values_si: n.values_si.clone(),
                seed_sd_si: n.seed_sd_si.clone(),
                attainable_share: n.attainable_share,
            }
        })
        .collect()
}

/// Fit the surrogate over `nodes` (None when a node lacks its histogram).
pub fn fit_surrogate(b: &Bounds, nodes: &[SurfaceNode], features: &[Feature]) -> Option<Surrogate> {
    if nodes.iter().any(|n| n.stress_counts.is_empty()) {
        return None;
    }
    let thresholds: Vec<u32> = features
        .iter()
        .filter_map(|f| match f {
            Feature::FractionAbove(t) => Some(*t),
            _ => None,
        })
        .collect();
    Surrogate::fit(&node_data(b, nodes), features, thresholds)
}

/// Node positions in the scaled plane.
fn scaled(b: &Bounds, d_m: f64, ff: f64) -> Point2<f64> {
    let (l0, l1) = (b.d_min_m.ln(), b.d_max_m.ln());
    Point2::new(
        (d_m.ln() - l0) / (l1 - l0),
        (ff - b.ff_min) / (b.ff_max - b.ff_min),
    )
}

type Tri = DelaunayTriangulation<Point2<f64>>;

fn triangulate(points: Vec<Point2<f64>>) -> Option<Tri> {
    let n = points.len();
    let t = Tri::bulk_load_stable(points).ok()?;
    (t.num_vertices() == n && t.num_inner_faces() > 0).then_some(t)
}

/// Natural-neighbour weights at `q` (node index, weight), clipped at 0 and renormalised
/// against rounding; empty outside the hull.
fn weights(t: &Tri, q: Point2<f64>) -> Vec<(usize, f64)> {
    let mut w = Vec::new();
    t.natural_neighbor().get_weights(q, &mut w);
    let mut out: Vec<(usize, f64)> = w.iter().map(|(h, x)| (h.index(), x.max(0.0))).collect();
    let s: f64 = out.iter().map(|x| x.1).sum();
    if s > 0.0 {
        for x in &mut out {
            x.1 /= s;
        }
    } else {
        out.clear();
    }
    out
}

fn combine(nodes: &[SurfaceNode], w: &[(usize, f64)], pick: impl Fn(&SurfaceNode) -> f64) -> f64 {
    w.iter().map(|(i, x)| x * pick(&nodes[*i])).sum()
}

/// Whether `f` is interpolated in log space: a statistic other than a fraction whose
/// value is > 0 at every node (stresses, rates, energies, times span decades over the
/// design; a fraction, or a statistic that is 0 somewhere, stays linear).
fn log_space(nodes: &[SurfaceNode], f: Feature) -> bool {
    !is_fraction(f)
        && nodes
            .iter()
            .filter_map(|n| n.values_si.get(&f))
            .all(|v| *v > 0.0)
}

/// The interpolated value of `f`: the weighted mean of the node values, or in log space
/// their weighted geometric mean. With weights >= 0 summing to 1 both are monotone in
/// every node value, so an inequality between two statistics that holds at every node
/// (p50 <= p90, mean <= max) holds at every query, and values stay within the nodes'
/// range. None when a weighted node lacks `f` (an optional substrate statistic).
fn interpolate(nodes: &[SurfaceNode], w: &[(usize, f64)], f: Feature, log: bool) -> Option<f64> {
    if let [(i, _)] = w {
        // At a node: its own value, bit for bit (exp(ln v) may differ in the last bit).
        return nodes[*i].values_si.get(&f).copied();
    }
    let mut acc = 0.0;
    for (i, x) in w {
        let v = *nodes[*i].values_si.get(&f)?;
        acc += x * if log { v.ln() } else { v };
    }
    Some(if log { acc.exp() } else { acc })
}

/// Build the surface from summaries (all of one law, area definition and vibration).
pub fn build_surface(summaries: &[LoadedSummary]) -> Result<DemSurface> {
    let (law, area_definition) = common_law(summaries)?;
    let required = available_features(summaries);
    let optional = optional_features(summaries);
    check_summaries(summaries, &required)?;
    let points = dem_points(summaries, &required, &optional)?;
    let mut features = [required, optional].concat();
    features.sort();
    let p0 = &points[0];
    if let Some(p) = points.iter().find(|p| {
        (p.amplitude_m - p0.amplitude_m).abs() > 1e-9
            || (p.frequency_hz - p0.frequency_hz).abs() > 1e-9
    }) {
        return Err(Error::Incompatible(format!(
            "DEM summaries mix vibrations: {} has {} m / {} Hz, {} has {} m / {} Hz; one surface covers one vibration",
            p0.summaries[0].path, p0.amplitude_m, p0.frequency_hz,
            p.summaries[0].path, p.amplitude_m, p.frequency_hz
        )));
    }
    let nodes: Vec<SurfaceNode> = points
        .iter()
        .map(|p| node(p, summaries, &area_definition))
        .collect();
    for n in &nodes {
        check_valid(&n.values_si).map_err(|e| {
            Error::Summary(format!(
                "DEM node {} ({}) is not a valid distribution summary: {e}",
                n.label(),
                n.summaries[0].path
            ))
        })?;
    }
    let bounds = bounds_of(&nodes);
    let pos: Vec<Point2<f64>> = nodes.iter().map(|n| scaled(&bounds, n.d_m, n.ff)).collect();
    if bounds.d_max_m <= bounds.d_min_m
        || bounds.ff_max <= bounds.ff_min
        || triangulate(pos.clone()).is_none()
    {
        return Err(Error::Degenerate(format!(
            "the {} DEM nodes do not span an area in (ln d, ff) (d {}..{} mm, ff {:.4}..{:.4}): the surface needs a two-dimensional design of at least 3 nodes not on one line",
            nodes.len(),
            bounds.d_min_m * 1e3,
            bounds.d_max_m * 1e3,
            bounds.ff_min,
            bounds.ff_max
        )));
    }
    let log_features: Vec<Feature> = features
        .iter()
        .copied()
        .filter(|f| log_space(&nodes, *f))
        .collect();
    let loo = leave_one_out(&nodes, &pos, &features, &log_features);
    let multi_seed_nodes = nodes.iter().filter(|n| n.seeds() >= 2).count();
    let pooled_seed_sd = pooled_seed_sd(&nodes, &features);
    let surrogate = fit_surrogate(&bounds, &nodes, &features);
    let surrogate_loo = if surrogate.is_some() {
        surrogate_loo(&bounds, &nodes, &features)
    } else {
        BTreeMap::new()
    };
    Ok(DemSurface {
        schema: SURFACE_SCHEMA.into(),
        crate_version: env!("CARGO_PKG_VERSION").into(),
        law,
        area_definition,
        amplitude_m: p0.amplitude_m,
        frequency_hz: p0.frequency_hz,
        multi_seed_nodes,
        nodes,
        bounds,
        interpolation: "natural-neighbour (Sibson) interpolation in (ln d, ff), each axis scaled to [0, 1] over the nodes; weights >= 0 summing to 1; fractions (and any statistic that is 0 at a node) as weighted means, every other statistic as the weighted geometric mean (log space, log_features); both keep node inequalities and stay within the nodes' range; refused outside the convex hull of the nodes".into(),
        log_features,
        loo,
        pooled_seed_sd,
        summaries: summaries.iter().map(|s| s.reference()).collect(),
        coverage: common_coverage(summaries).or_else(|| partial_coverage(summaries)),
        surrogate,
        surrogate_loo,
    })
}

/// Every summary is a valid distribution summary ([`check_valid`]) in every feature.
fn check_summaries(summaries: &[LoadedSummary], features: &[Feature]) -> Result<()> {
    for l in summaries {
        let v: FeatureValues = features
            .iter()
            .map(|f| Ok((*f, f.value_si(l)?)))
            .collect::<Result<_>>()?;
        check_valid(&v).map_err(|e| {
            Error::Summary(format!(
                "{} is not a valid distribution summary: {e}",
                l.path.display()
            ))
        })?;
    }
    Ok(())
}

/// The range of the nodes in d and ff.
fn bounds_of(nodes: &[SurfaceNode]) -> Bounds {
    let fold = |f: fn(f64, f64) -> f64, init: f64, g: fn(&SurfaceNode) -> f64| {
        nodes.iter().map(g).fold(init, f)
    };
    Bounds {
        d_min_m: fold(f64::min, f64::INFINITY, |n| n.d_m),
        d_max_m: fold(f64::max, f64::NEG_INFINITY, |n| n.d_m),
        ff_min: fold(f64::min, f64::INFINITY, |n| n.ff),
        ff_max: fold(f64::max, f64::NEG_INFINITY, |n| n.ff),
    }
}

/// Leave each node out and predict it from the others where it is inside their hull:
/// the RMS and largest error per statistic (absolute for fractions, else relative).
fn leave_one_out(
    nodes: &[SurfaceNode],
    pos: &[Point2<f64>],
    features: &[Feature],
    log_features: &[Feature],
) -> BTreeMap<Feature, LooError> {
    let mut errs: BTreeMap<Feature, Vec<f64>> = features.iter().map(|f| (*f, vec![])).collect();
    for i in 0..nodes.len() {
        let others = all_but(nodes, i);
        let opos = all_but(pos, i);
        let Some(t) = triangulate(opos) else { continue };
        let w = weights(&t, pos[i]);
        if w.is_empty() {
            continue;
        }
        for f in features {
            let (Some(&actual), Some(pred)) = (
                nodes[i].values_si.get(f),
                interpolate(&others, &w, *f, log_features.contains(f)),
            ) else {
                continue;
            };
            let e = if is_fraction(*f) || actual == 0.0 {
                pred - actual
            } else {
                (pred - actual) / actual
            };
            errs.get_mut(f).unwrap().push(e);
        }
    }
    errs.into_iter()
        .map(|(f, e)| {
            let rms = if e.is_empty() {
                0.0
            } else {
                (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
            };
            let measure = if is_fraction(f) {
                "absolute"
            } else {
                "relative"
            };
            (
                f,
                LooError {
                    nodes: e.len(),
                    rms,
                    max: e.iter().fold(0.0, |a: f64, x| a.max(x.abs())),
                    measure: measure.into(),
                },
            )
        })
        .collect()
}

/// Pooled seed sd per statistic over the nodes with >= 2 seeds: relative (RMS of sd /
/// value), absolute for fractions; 0 without such nodes.
fn pooled_seed_sd(nodes: &[SurfaceNode], features: &[Feature]) -> BTreeMap<Feature, f64> {
    let multi: Vec<&SurfaceNode> = nodes.iter().filter(|n| n.seeds() >= 2).collect();
    features
        .iter()
        .map(|f| {
            let rel: Vec<f64> = multi
                .iter()
                .filter(|n| n.values_si.contains_key(f))
                .map(|n| {
                    let (sd, v) = (n.seed_sd_si[f], n.values_si[f]);
                    if is_fraction(*f) || v == 0.0 {
                        sd * sd
                    } else {
                        (sd / v) * (sd / v)
                    }
                })
                .collect();
            (
                *f,
                if rel.is_empty() {
                    0.0
                } else {
                    mean(&rel).sqrt()
                },
            )
        })
        .collect()
}

/// Load summaries under each of `dem_dirs`, build the surface and write it atomically.
pub fn surface_to_file(dem_dirs: &[PathBuf], out: &Path) -> Result<DemSurface> {
    let all = super::load_summaries_in(Path::new(""), dem_dirs)?;
    let s = build_surface(&all)?;
    super::io::write_json_atomic(out, &s)?;
    Ok(s)
}

/// A surface ready to answer queries (its triangulation built once).
pub struct SurfaceIndex<'a> {
    pub surface: &'a DemSurface,
    tri: Tri,
    surrogate: Option<SurrogateIndex<'a>>,
}

impl DemSurface {
    pub fn index(&self) -> Result<SurfaceIndex<'_>> {
        let pos = self
            .nodes
            .iter()
            .map(|n| scaled(&self.bounds, n.d_m, n.ff))
            .collect();
        let tri = triangulate(pos).ok_or_else(|| {
            Error::Degenerate("the DEM surface's nodes do not span an area".into())
        })?;
        let surrogate = match &self.surrogate {
            Some(s) => Some(s.index().ok_or_else(|| {
                Error::Degenerate(
                    "the DEM surface's Gaussian processes are not positive definite: rerun `bic fit`".into(),
                )
            })?),
            None => None,
        };
        Ok(SurfaceIndex {
            surface: self,
            tri,
            surrogate,
        })
    }

    /// The node nearest to (d, ff) in the scaled plane.
    pub fn nearest_node(&self, d_m: f64, ff: f64) -> Option<usize> {
        let q = scaled(&self.bounds, d_m, ff);
        (0..self.nodes.len()).min_by(|&a, &b| {
            let dist = |i: usize| {
                let p = scaled(&self.bounds, self.nodes[i].d_m, self.nodes[i].ff);
                (p.x - q.x).powi(2) + (p.y - q.y).powi(2)
            };
            dist(a).total_cmp(&dist(b))
        })
    }

    /// The statistics window most nodes share (s), when recorded.
    pub fn common_window_s(&self) -> Option<f64> {
        let mut counts: Vec<(f64, usize)> = Vec::new();
        for w in self.nodes.iter().filter_map(|n| n.window_s) {
            match counts.iter_mut().find(|(v, _)| (v - w).abs() <= 1e-9 * w) {
                Some(c) => c.1 += 1,
                None => counts.push((w, 1)),
            }
        }
        counts.into_iter().max_by_key(|c| c.1).map(|c| c.0)
    }

    /// The node simulated at exactly this d and ball count.
    pub fn node_at(&self, d_m: f64, balls: usize) -> Option<usize> {
        self.nodes
            .iter()
            .position(|n| n.balls == balls && (n.d_m - d_m).abs() <= 1e-6 * n.d_m)
    }
}

/// Node indices and their weights (>= 0, summing to 1).
type Weights = Vec<(usize, f64)>;

impl SurfaceIndex<'_> {
    /// DEM statistics at (d, balls, ff); `ff` must be the ff of (d, balls).
    pub fn query(&self, d_m: f64, balls: usize, ff: f64) -> Result<SurfaceValue, OutsideDesign> {
        if !(d_m.is_finite() && ff.is_finite() && d_m > 0.0) {
            return Err(OutsideDesign {
                message: format!("d = {d_m} m, ff = {ff}: not a valid condition"),
                nearest: None,
            });
        }
        let mut warnings = Vec::new();
        let (w, at_node) = self.weights_at(d_m, balls, ff, &mut warnings)?;
        let mut v = self.interpolated(&w, at_node);
        self.overlay_surrogate(&mut v, d_m, balls, ff);
        self.warn_about_nodes(&w, at_node, &v.values_si, &mut warnings);
        v.warnings = warnings;
        Ok(v)
    }

    /// The nodes a query weighs: the node itself, the natural neighbours inside the hull,
    /// or a node of the same d within [`NODE_SNAP_FF_REL`] in ff just outside it.
    fn weights_at(
        &self,
        d_m: f64,
        balls: usize,
        ff: f64,
        warnings: &mut Vec<String>,
    ) -> Result<(Weights, Option<usize>), OutsideDesign> {
        let s = self.surface;
        if let Some(i) = s.node_at(d_m, balls) {
            return Ok((vec![(i, 1.0)], Some(i)));
        }
        let w = weights(&self.tri, scaled(&s.bounds, d_m, ff));
        if !w.is_empty() {
            return Ok((w, None));
        }
        let Some(i) = s.nodes.iter().position(|n| {
            (n.d_m - d_m).abs() <= 1e-6 * n.d_m && (ff / n.ff - 1.0).abs() <= NODE_SNAP_FF_REL
        }) else {
            return Err(self.outside(d_m, balls, ff));
        };
        warnings.push(format!(
            "{balls} balls lie just outside the simulated design, within {:.0} % in ff of the node {}: its values are used",
            NODE_SNAP_FF_REL * 100.0,
            s.nodes[i].label()
        ));
        Ok((vec![(i, 1.0)], Some(i)))
    }

    /// The natural-neighbour values with their seed and interpolation sds (the
    /// comparison, and the answer without a surrogate).
    fn interpolated(&self, w: &[(usize, f64)], at_node: Option<usize>) -> SurfaceValue {
        let s = self.surface;
        let mut values_si = FeatureValues::new();
        let mut seed_se_si = FeatureValues::new();
        let mut interpolation_sd_si = FeatureValues::new();
        for (f, loo) in &s.loo {
            // An optional statistic some node used here lacks: left out at this condition.
            let Some(v) = interpolate(&s.nodes, w, *f, s.log_features.contains(f)) else {
                continue;
            };
            let pooled = s.pooled_seed_sd[f];
            let se = combine(&s.nodes, w, |n| {
                let sd = if n.seeds() >= 2 {
                    n.seed_sd_si[f]
                } else if is_fraction(*f) {
                    pooled
                } else {
                    pooled * n.values_si[f]
                };
                sd / (n.seeds() as f64).sqrt()
            });
            let interp = match at_node {
                Some(_) => 0.0,
                None if is_fraction(*f) => loo.rms,
                None => loo.rms * v.abs(),
            };
            values_si.insert(*f, v);
            seed_se_si.insert(*f, se);
            interpolation_sd_si.insert(*f, interp);
        }
        SurfaceValue {
            values_si,
            seed_se_si,
            interpolation_sd_si,
            at_node,
            weights: w.to_vec(),
            estimates_si: BTreeMap::new(),
            attainable_share: None,
            warnings: Vec::new(),
        }
    }

    /// The surrogate's estimates over the interpolated values, where there is one: its
    /// sd split into the node-level seed se and the rest; the coverage time only where
    /// the share of the disc ever covered reaches the definition's share.
    fn overlay_surrogate(&self, v: &mut SurfaceValue, d_m: f64, balls: usize, ff: f64) {
        let s = self.surface;
        let Some(g) = &self.surrogate else { return };
        let p = scaled(&s.bounds, d_m, ff);
        let sv = g.query([p.x, p.y], balls, None);
        for (f, e) in &sv.stats {
            if !v.values_si.contains_key(f) && !matches!(f, Feature::CoverageTimeS) {
                continue;
            }
            v.values_si.insert(*f, e.value);
            let se = v.seed_se_si.get(f).copied().unwrap_or(0.0);
            v.seed_se_si.insert(*f, se.min(e.sd));
            v.interpolation_sd_si
                .insert(*f, (e.sd * e.sd - se * se).max(0.0).sqrt());
        }
        v.estimates_si = sv.stats;
        v.attainable_share = sv.attainable_share;
        if let (Some(a), Some(c)) = (v.attainable_share, &s.coverage) {
            if a.value < c.area_share {
                let f = Feature::CoverageTimeS;
                v.values_si.remove(&f);
                v.seed_se_si.remove(&f);
                v.interpolation_sd_si.remove(&f);
                v.estimates_si.remove(&f);
            }
        }
        let keep = v.values_si.clone();
        v.estimates_si.retain(|f, _| keep.contains_key(f));
    }

    /// Warnings about the nodes a query used: another statistics window, one seed, no
    /// node that could be left out.
    fn warn_about_nodes(
        &self,
        w: &[(usize, f64)],
        at_node: Option<usize>,
        values_si: &FeatureValues,
        warnings: &mut Vec<String>,
    ) {
        let s = self.surface;
        if let Some(common) = s.common_window_s() {
            for (i, x) in w {
                let n = &s.nodes[*i];
                match n.window_s {
                    Some(win) if *x > 0.0 && (win - common).abs() > 1e-9 * common => {
                        warnings.push(format!(
                            "the node {} comes from runs with a {win} s statistics window, most nodes from {common} s (a shorter window is noisier; {})",
                            n.label(),
                            n.summaries[0].path
                        ))
                    }
                    _ => {}
                }
            }
        }
        if w.iter().any(|(i, _)| s.nodes[*i].seeds() < 2) {
            warnings.push(if s.multi_seed_nodes > 0 {
                format!(
                    "some DEM nodes used here have one seed: their seed spread is the pooled relative spread of the {} node(s) with several seeds",
                    s.multi_seed_nodes
                )
            } else {
                "the DEM nodes used here have one seed each and no node has several: the seed spread is unknown (counted as 0)".into()
            });
        }
        if at_node.is_none()
            && s.loo
                .iter()
                .any(|(f, l)| l.nodes == 0 && values_si.contains_key(f))
        {
            warnings.push("no node of the design could be left out (all on the hull): the interpolation error is unknown (counted as 0)".into());
        }
    }

    fn outside(&self, d_m: f64, balls: usize, ff: f64) -> OutsideDesign {
        let s = self.surface;
        let nearest = s.nearest_node(d_m, ff);
        let hint = nearest.map_or(String::new(), |i| {
            let n = &s.nodes[i];
            format!(
                "; nearest simulated condition: {} (`bic predict --d {} --balls {}`)",
                n.label(),
                n.d_m * 1e3,
                n.balls
            )
        });
        OutsideDesign {
            message: format!(
                "d = {} mm, {balls} balls (ff {ff:.4}) lies outside the simulated design (the convex hull of {} DEM nodes in (ln d, ff); d {}..{} mm, ff {:.4}..{:.4}, law {}){hint}; or run the DEM for this condition: `bic predict --d {} --balls {balls} --simulate`",
                d_m * 1e3,
                s.nodes.len(),
                s.bounds.d_min_m * 1e3,
                s.bounds.d_max_m * 1e3,
                s.bounds.ff_min,
                s.bounds.ff_max,
                s.law,
                d_m * 1e3,
            ),
            nearest,
        }
    }

    /// Whether (d, ff) lies inside the simulated design.
    pub fn inside(&self, d_m: f64, ff: f64) -> bool {
        d_m > 0.0 && !weights(&self.tri, scaled(&self.surface.bounds, d_m, ff)).is_empty()
    }
}

impl fmt::Display for DemSurface {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = &self.bounds;
        writeln!(
            f,
            "DEM surface (law {}, area {}): {} nodes ({} with several seeds), d {}..{} mm, ff {:.4}..{:.4}; natural-neighbour interpolation in (ln d, ff)",
            self.law,
            self.area_definition,
            self.nodes.len(),
            self.multi_seed_nodes,
            b.d_min_m * 1e3,
            b.d_max_m * 1e3,
            b.ff_min,
            b.ff_max
        )?;
        write!(f, "  leave-one-out interpolation error (RMS):")?;
        for (k, l) in &self.loo {
            let (v, u) = if l.measure == "relative" {
                (format!("{:.1}", l.rms * 100.0), " %")
            } else {
                (format!("{:.4}", l.rms), " (absolute)")
            };
            write!(f, "\n    {k}: {v}{u} over {} nodes", l.nodes)?;
        }
        if !self.surrogate_loo.is_empty() {
            write!(f, "\n  Gaussian-process surrogate (answers queries), leave-one-out over the nodes: share of held-out node means inside their 95 % interval; RMS error")?;
            for (k, c) in &self.surrogate_loo {
                let rms = if is_fraction(*k) {
                    format!("{:.4} (absolute)", c.rms)
                } else {
                    format!("{:.1} %", c.rms * 100.0)
                };
                write!(
                    f,
                    "\n    {k}: {}/{} = {:.0} %; {rms}",
                    c.inside,
                    c.nodes,
                    c.coverage * 100.0
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
