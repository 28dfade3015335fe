//! Regression features computed from DEM summaries, and DEM "points" (one per simulated
//! condition; several seeds of one condition are averaged).
//!
//! A feature's name is its JSON key and carries the unit of the summary key it comes
//! from (`stress_peak_mean_mpa` is `top.stress_peak_mpa.mean`); inside, values are SI
//! ([`Feature::si_unit`]): stresses in Pa.

use super::summary::{CoverageDef, LoadedSummary, SummaryRef};
use super::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// A statistic of the top-surface impacts of one DEM run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Feature {
    StressPeakMeanMpa,
    StressPeakP50Mpa,
    StressPeakP90Mpa,
    StressPeakP99Mpa,
    StressPeakMaxMpa,
    TopImpactsPerS,
    KeRelJPerS,
    KeLabJPerS,
    /// Fraction of top impacts whose peak stress exceeds the threshold (MPa).
    FractionAbove(u32),
    /// Coefficient of variation of the impact density over the substrate map's bins.
    UniformityCv,
    /// Time until the summary's share of the reachable disc has k impacts above sigma*.
    CoverageTimeS,
    /// Plastic work done on a yielding substrate per second and m^2 of the reachable disc.
    PlasticWorkDensityJPerM2S,
    /// Fraction of top impacts that yielded the substrate.
    FractionAboveYield,
}

/// Values of features, SI.
pub type FeatureValues = BTreeMap<Feature, f64>;

impl Feature {
    /// The features that do not depend on which thresholds a summary lists.
    pub const BASE: [Feature; 8] = [
        Feature::StressPeakMeanMpa,
        Feature::StressPeakP50Mpa,
        Feature::StressPeakP90Mpa,
        Feature::StressPeakP99Mpa,
        Feature::StressPeakMaxMpa,
        Feature::TopImpactsPerS,
        Feature::KeRelJPerS,
        Feature::KeLabJPerS,
    ];
    /// The substrate-map statistics (summaries written since the substrate map).
    pub const SUBSTRATE: [Feature; 2] = [Feature::UniformityCv, Feature::CoverageTimeS];
    /// The yielding substrate's statistics (summaries with `top.plastic`).
    pub const PLASTIC: [Feature; 2] = [
        Feature::PlasticWorkDensityJPerM2S,
        Feature::FractionAboveYield,
    ];
    /// Default regression candidates (plus `fraction_above_X` for every threshold that
    /// all matched summaries list).
    pub const DEFAULT_CANDIDATES: [Feature; 6] = [
        Feature::StressPeakMeanMpa,
        Feature::StressPeakP90Mpa,
        Feature::StressPeakMaxMpa,
        Feature::TopImpactsPerS,
        Feature::KeRelJPerS,
        Feature::KeLabJPerS,
    ];

    pub fn name(self) -> String {
        match self {
            Feature::StressPeakMeanMpa => "stress_peak_mean_mpa".into(),
            Feature::StressPeakP50Mpa => "stress_peak_p50_mpa".into(),
            Feature::StressPeakP90Mpa => "stress_peak_p90_mpa".into(),
            Feature::StressPeakP99Mpa => "stress_peak_p99_mpa".into(),
            Feature::StressPeakMaxMpa => "stress_peak_max_mpa".into(),
            Feature::TopImpactsPerS => "top_impacts_per_s".into(),
            Feature::KeRelJPerS => "ke_rel_j_per_s".into(),
            Feature::KeLabJPerS => "ke_lab_j_per_s".into(),
            Feature::FractionAbove(t) => format!("fraction_above_{t}"),
            Feature::UniformityCv => "uniformity_cv".into(),
            Feature::CoverageTimeS => "coverage_time_s".into(),
            Feature::PlasticWorkDensityJPerM2S => "plastic_work_density_j_per_m2_s".into(),
            Feature::FractionAboveYield => "fraction_above_yield".into(),
        }
    }

    pub fn parse(name: &str) -> Option<Feature> {
        if let Some(t) = name.strip_prefix("fraction_above_") {
            if let Ok(t) = t.parse() {
                return Some(Feature::FractionAbove(t));
            }
        }
        Feature::BASE
            .into_iter()
            .chain(Feature::SUBSTRATE)
            .chain(Feature::PLASTIC)
            .find(|f| f.name() == name)
    }

    /// SI unit of the value used inside.
    pub fn si_unit(self) -> &'static str {
        match self {
            Feature::TopImpactsPerS => "1/s",
            Feature::KeRelJPerS | Feature::KeLabJPerS => "J/s",
            Feature::FractionAbove(_) | Feature::UniformityCv | Feature::FractionAboveYield => "1",
            Feature::CoverageTimeS => "s",
            Feature::PlasticWorkDensityJPerM2S => "J/(m^2 s)",
            _ => "Pa",
        }
    }

    /// Unit the name refers to (the summary key's unit), and the factor to SI.
    pub fn key_unit(self) -> (&'static str, f64) {
        match self {
            Feature::TopImpactsPerS => ("1/s", 1.0),
            Feature::KeRelJPerS | Feature::KeLabJPerS => ("J/s", 1.0),
            Feature::FractionAbove(_) | Feature::UniformityCv | Feature::FractionAboveYield => {
                ("1", 1.0)
            }
            Feature::CoverageTimeS => ("s", 1.0),
            Feature::PlasticWorkDensityJPerM2S => ("J/(m^2 s)", 1.0),
            _ => ("MPa", 1e6),
        }
    }

    pub fn description(self) -> String {
        match self {
            Feature::StressPeakMeanMpa => "mean per-impact peak contact stress on the top surface (top.stress_peak_mpa.mean)".into(),
            Feature::StressPeakP50Mpa => "median per-impact peak contact stress on the top surface (top.stress_peak_mpa.p50)".into(),
            Feature::StressPeakP90Mpa => "90th percentile of per-impact peak stress, top surface (top.stress_peak_mpa.p90)".into(),
            Feature::StressPeakP99Mpa => "99th percentile of per-impact peak stress, top surface (top.stress_peak_mpa.p99)".into(),
            Feature::StressPeakMaxMpa => "maximum per-impact peak stress, top surface (top.stress_peak_mpa.max)".into(),
            Feature::TopImpactsPerS => "ball impacts on the top surface per second (top.top_impacts_per_s)".into(),
            Feature::KeRelJPerS => "kinetic energy at collision with the top surface, relative velocity, per second (top.ke_at_collision_rel_j_per_s)".into(),
            Feature::KeLabJPerS => "kinetic energy at collision with the top surface, lab frame, per second (top.ke_at_collision_lab_j_per_s)".into(),
            Feature::FractionAbove(t) => format!("fraction of top impacts with peak stress above {t} MPa (top.fraction_peak_above_mpa[\"{t}\"])"),
            Feature::UniformityCv => "coefficient of variation of the impact density over the substrate map's bins (substrate.uniformity_cv)".into(),
            Feature::CoverageTimeS => "time until the area share has k impacts above the stress threshold (substrate.coverage_time_s.value)".into(),
            Feature::PlasticWorkDensityJPerM2S => "plastic work done on the yielding substrate per second and m^2 of the reachable disc (top.plastic.plastic_work_density_j_per_m2_s)".into(),
            Feature::FractionAboveYield => "fraction of top impacts that yielded the substrate (top.plastic.fraction_above_yield)".into(),
        }
    }

    /// The value in SI from one summary.
    pub fn value_si(self, s: &LoadedSummary) -> Result<f64> {
        let top = &s.summary.top;
        let key = match self {
            Feature::StressPeakMeanMpa => top.stress_peak_mpa.mean,
            Feature::StressPeakP50Mpa => top.stress_peak_mpa.p50,
            Feature::StressPeakP90Mpa => top.stress_peak_mpa.p90,
            Feature::StressPeakP99Mpa => top.stress_peak_mpa.p99,
            Feature::StressPeakMaxMpa => top.stress_peak_mpa.max,
            Feature::TopImpactsPerS => top.impacts_per_s(),
            Feature::KeRelJPerS => top.ke_at_collision_rel_j_per_s,
            Feature::KeLabJPerS => top.ke_at_collision_lab_j_per_s,
            Feature::UniformityCv | Feature::CoverageTimeS => substrate_value(self, s)?,
            Feature::PlasticWorkDensityJPerM2S | Feature::FractionAboveYield => {
                let Some(p) = &top.plastic else {
                    return Err(Error::Summary(format!(
                        "{}: no top.plastic block; feature {} needs a run on a yielding substrate (--substrate ti-cp2 | ti6al4v)",
                        s.path.display(),
                        self.name()
                    )));
                };
                match self {
                    Feature::FractionAboveYield => p.fraction_above_yield,
                    _ => p.plastic_work_density_j_per_m2_s,
                }
            }
            Feature::FractionAbove(t) => match top.fraction_peak_above_mpa.get(&t.to_string()) {
                Some(v) => *v,
                None => return Err(Error::Summary(format!(
                    "{}: top.fraction_peak_above_mpa has no \"{t}\" entry (has: {}); feature {} needs it",
                    s.path.display(),
                    top.fraction_peak_above_mpa.keys().cloned().collect::<Vec<_>>().join(", "),
                    self.name()
                ))),
            },
        };
        if !key.is_finite() {
            return Err(Error::Summary(format!(
                "{}: {} is not finite ({key})",
                s.path.display(),
                self.name()
            )));
        }
        Ok(key * self.key_unit().1)
    }

    /// Express an SI value in the key unit (for JSON and human output).
    pub fn si_to_key(self, v: f64) -> f64 {
        v / self.key_unit().1
    }
}

/// A substrate statistic of one summary, or why it is missing.
fn substrate_value(f: Feature, s: &LoadedSummary) -> Result<f64> {
    let Some(sub) = &s.summary.substrate else {
        return Err(Error::Summary(format!(
            "{}: no substrate block; feature {f} needs a summary written since the substrate map",
            s.path.display()
        )));
    };
    match f {
        Feature::UniformityCv => Ok(sub.map.uniformity_cv),
        _ => match sub.map.coverage_time_s.value {
            Some(v) => Ok(v),
            None => Err(Error::Summary(format!(
                "{}: substrate.coverage_time_s has no value (the share is not covered)",
                s.path.display()
            ))),
        },
    }
}

/// Substrate statistics some summaries give but not all (a run from before the substrate
/// map, or a coverage share never reached): the response surface carries them where its
/// nodes have them ([`dem_points`]' `optional`); never regression candidates.
pub fn optional_features(summaries: &[LoadedSummary]) -> Vec<Feature> {
    let all = available_features(summaries);
    let mut out = Vec::new();
    if summaries.iter().any(|s| s.summary.substrate.is_some()) {
        out.push(Feature::UniformityCv);
    }
    if partial_coverage(summaries).is_some() {
        out.push(Feature::CoverageTimeS);
    }
    out.retain(|f| !all.contains(f));
    out
}

/// The coverage definition every summary with a coverage block shares, when at least one
/// has a coverage time under it (those without a time lack the statistic).
pub fn partial_coverage(summaries: &[LoadedSummary]) -> Option<CoverageDef> {
    let blocks: Vec<_> = summaries
        .iter()
        .filter_map(|s| Some(&s.summary.substrate.as_ref()?.map.coverage_time_s))
        .collect();
    let first = CoverageDef::of(blocks.first()?);
    let timed = blocks.iter().any(|c| c.value.is_some_and(f64::is_finite));
    (timed && blocks.iter().all(|c| CoverageDef::of(c) == first)).then_some(first)
}

/// The coverage definition all summaries share, if each has a coverage time under it.
pub fn common_coverage(summaries: &[LoadedSummary]) -> Option<CoverageDef> {
    let defs: Vec<CoverageDef> = summaries
        .iter()
        .map(|s| {
            let c = &s.summary.substrate.as_ref()?.map.coverage_time_s;
            c.value.filter(|v| v.is_finite())?;
            Some(CoverageDef::of(c))
        })
        .collect::<Option<_>>()?;
    let first = *defs.first()?;
    defs.iter().all(|d| *d == first).then_some(first)
}

impl fmt::Display for Feature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl From<Feature> for String {
    fn from(f: Feature) -> String {
        f.name()
    }
}

impl TryFrom<String> for Feature {
    type Error = Error;
    fn try_from(s: String) -> Result<Feature> {
        Feature::parse(&s).ok_or(Error::UnknownFeature(s))
    }
}

/// Features every summary in `summaries` can give: [`Feature::BASE`], `fraction_above_X`
/// for the thresholds all of them list, and the substrate statistics when all carry them
/// (the coverage time only under one common definition).
pub fn available_features(summaries: &[LoadedSummary]) -> Vec<Feature> {
    let mut out = Feature::BASE.to_vec();
    if let Some(first) = summaries.first() {
        for k in first.summary.top.fraction_peak_above_mpa.keys() {
            if let Ok(t) = k.parse::<u32>() {
                if summaries
                    .iter()
                    .all(|s| s.summary.top.fraction_peak_above_mpa.contains_key(k))
                {
                    out.push(Feature::FractionAbove(t));
                }
            }
        }
    }
    if !summaries.is_empty() && summaries.iter().all(|s| s.summary.substrate.is_some()) {
        out.push(Feature::UniformityCv);
    }
    if common_coverage(summaries).is_some() {
        out.push(Feature::CoverageTimeS);
    }
    if !summaries.is_empty() && summaries.iter().all(|s| s.summary.top.plastic.is_some()) {
        out.extend(Feature::PLASTIC);
    }
    out.sort();
    out
}

/// One simulated operating condition: the summaries (seeds) behind it and the mean of
/// each feature over them (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemPoint {
    pub d_m: f64,
    pub balls: usize,
    /// ff of the first summary (all share d and balls, so ff too).
    pub ff: f64,
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub summaries: Vec<SummaryRef>,
    pub values_si: FeatureValues,
    /// Sample standard deviation over seeds (0 for one seed).
    pub seed_sd_si: FeatureValues,
    /// The statistics window of its runs (s), where recorded.
    #[serde(default)]
    pub window_s: Option<f64>,
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// The seeds of one node must share the protocol: the statistics window and the step. A
/// node averaging runs of different protocols (e.g.
/// a short timed run and a full one of the same condition) would mix two quantities.
fn same_protocol(g: &[&LoadedSummary]) -> Result<()> {
    let r0 = &g[0].summary.run;
    let differs = |a: f64, b: f64| !close(a, b, 1e-9);
    let show = |v: f64| format!("{v:.4e}");
    for s in &g[1..] {
        let r = &s.summary.run;
        if differs(r0.window_s, r.window_s) || differs(r0.dt_s, r.dt_s) {
            return Err(Error::Incompatible(format!(
                "{} and {} are one condition (d = {} mm, {} balls) under different protocols (window {} s vs {} s, dt {} s vs {} s): a node averages seeds of one protocol; keep one of the two directories",
                g[0].path.display(),
                s.path.display(),
                s.summary.condition.d_mm,
                s.summary.condition.balls,
                show(r0.window_s),
                show(r.window_s),
                show(r0.dt_s),
                show(r.dt_s)
            )));
        }
    }
    Ok(())
}

/// Group summaries by condition (d, balls, amplitude, frequency; equal to 1e-6) in path
/// order and average `features` over each group (its runs must share one protocol); an
/// `optional` feature enters a group only when every one of its runs gives it.
pub fn dem_points(
    summaries: &[LoadedSummary],
    features: &[Feature],
    optional: &[Feature],
) -> Result<Vec<DemPoint>> {
    let mut groups: Vec<Vec<&LoadedSummary>> = Vec::new();
    for s in summaries {
        let c = &s.summary.condition;
        let g = groups.iter_mut().find(|g| {
            let c0 = &g[0].summary.condition;
            close(c0.d_mm, c.d_mm, 1e-6)
                && c0.balls == c.balls
                && close(c0.amplitude_m, c.amplitude_m, 1e-6)
                && close(c0.frequency_hz, c.frequency_hz, 1e-6)
        });
        match g {
            Some(g) => g.push(s),
            None => groups.push(vec![s]),
        }
    }
    for g in &groups {
        same_protocol(g)?;
    }
    groups
        .into_iter()
        .map(|g| {
            let c = &g[0].summary.condition;
            let mut values_si = FeatureValues::new();
            let mut seed_sd_si = FeatureValues::new();
            for &f in features {
                let v: Vec<f64> = g.iter().map(|s| f.value_si(s)).collect::<Result<_>>()?;
                values_si.insert(f, super::stats::mean(&v));
                seed_sd_si.insert(f, super::stats::sample_sd(&v));
            }
            for &f in optional {
                if let Ok(v) = g.iter().map(|s| f.value_si(s)).collect::<Result<Vec<_>>>() {
                    values_si.insert(f, super::stats::mean(&v));
                    seed_sd_si.insert(f, super::stats::sample_sd(&v));
                }
            }
            Ok(DemPoint {
                d_m: c.d_mm * 1e-3,
                balls: c.balls,
                ff: c.ff,
                amplitude_m: c.amplitude_m,
                frequency_hz: c.frequency_hz,
                summaries: g.iter().map(|s| s.reference()).collect(),
                values_si,
                seed_sd_si,
                window_s: Some(g[0].summary.run.window_s),
            })
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::summary::{parse_summary, tests::fixture_json};
    use super::*;

    pub fn loaded(d: f64, n: usize, ff: f64, s: f64, name: &str) -> LoadedSummary {
        LoadedSummary {
            path: name.into(),
            sha256: "0".repeat(64),
            summary: parse_summary(fixture_json(d, n, ff, s).as_bytes(), name).unwrap(),
        }
    }

    #[test]
    fn names_round_trip_and_values_are_si() {
        for f in Feature::BASE
            .into_iter()
            .chain([Feature::FractionAbove(3000)])
        {
            assert_eq!(Feature::parse(&f.name()), Some(f));
            let j = serde_json::to_string(&f).unwrap();
            assert_eq!(serde_json::from_str::<Feature>(&j).unwrap(), f);
        }
        assert!(serde_json::from_str::<Feature>("\"colour\"").is_err());
        let s = loaded(5.0, 127, 0.19, 4300.0, "a");
        assert_eq!(Feature::StressPeakMeanMpa.value_si(&s).unwrap(), 4.3e9);
        assert_eq!(Feature::FractionAbove(3000).value_si(&s).unwrap(), 0.43);
        let e = Feature::FractionAbove(5000)
            .value_si(&s)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("\"5000\"") && e.contains("1000, 3000, 6000"),
            "{e}"
        );
        let av = available_features(&[s]);
        assert!(av.contains(&Feature::FractionAbove(6000)) && av.len() == 11);
    }

    /// The plastic features come from `top.plastic`, only when every summary has it; a
    /// summary without it names the block and the flag that makes it.
    #[test]
    fn plastic_features_need_a_yielding_substrate() {
        for f in Feature::PLASTIC {
            assert_eq!(Feature::parse(&f.name()), Some(f));
        }
        let elastic = loaded(5.0, 127, 0.19, 4300.0, "a");
        let e = Feature::FractionAboveYield
            .value_si(&elastic)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("top.plastic") && e.contains("--substrate"),
            "{e}"
        );
        let mut plastic = loaded(5.0, 127, 0.19, 4300.0, "b");
        let q = crate::process::stats::Quantiles::default();
        plastic.summary.top.plastic = Some(crate::process::summary_schema::PlasticOut {
            yield_pressure_mpa: 900.0,
            yield_speed_m_per_s: 0.1,
            impacts_above_yield: 8,
            fraction_above_yield: 0.8,
            fast_fraction_above_yield: 0.9,
            peak_mean_pressure_mpa: q,
            plastic_work_j: q,
            plastic_depth_um: q,
            plastic_work_j_per_s: 1.0,
            plastic_work_density_j_per_m2_s: 120.0,
        });
        assert_eq!(Feature::FractionAboveYield.value_si(&plastic).unwrap(), 0.8);
        assert_eq!(
            Feature::PlasticWorkDensityJPerM2S
                .value_si(&plastic)
                .unwrap(),
            120.0
        );
        assert!(available_features(std::slice::from_ref(&plastic))
            .contains(&Feature::FractionAboveYield));
        assert!(!available_features(&[plastic, elastic]).contains(&Feature::FractionAboveYield));
    }

    #[test]
    fn seeds_of_one_condition_are_averaged() {
        let all = [
            loaded(5.0, 127, 0.19, 4000.0, "a"),
            loaded(5.0, 127, 0.19, 5000.0, "b"),
            loaded(1.0, 15921, 0.19, 3000.0, "c"),
        ];
        let p = dem_points(&all, &[Feature::StressPeakMeanMpa], &[]).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].summaries.len(), 2);
        assert_eq!(p[0].values_si[&Feature::StressPeakMeanMpa], 4.5e9);
        assert!((p[0].seed_sd_si[&Feature::StressPeakMeanMpa] - 0.5f64.sqrt() * 1e9).abs() < 1.0);
        assert_eq!(p[1].values_si[&Feature::StressPeakMeanMpa], 3.0e9);
    }
}
