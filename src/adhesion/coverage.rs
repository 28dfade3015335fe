//! Coverage at a definition other than the design's: `recommend --coverage-k K
//! --coverage-share S`.
//!
//! The design's runs reduced their substrate maps at one definition (k impacts above
//! sigma* on a share of the disc). The Avrami model behind a run's coverage time
//! (`process::substrate`, Kirk & Abyaneh 1995) needs only the map's per-bin rates mu_b,
//! which the surface keeps per seed (`SurfaceNode::coverage_rates_per_s`), so another k or
//! share is solved again per seed by the map's own solver, the node's seed mean and sd
//! recomputed, the coverage-time GP refitted and its leave-one-out measured anew. The
//! rates count impacts above the design's sigma* only, so another stress threshold needs
//! the runs' impact lists and is refused.

use super::features::Feature;
use super::stats::{mean, sample_sd};
use super::summary::CoverageDef;
use super::surface::{node_data, Calibration, DemSurface};
use super::surrogate::stat_loo;
use super::{Error, Result};
use crate::process::substrate::{coverage_time_of_rates, MAX_COVERAGE_K};

/// A surface re-reduced at another coverage definition.
#[derive(Clone, Debug)]
pub struct Recomputed {
    pub surface: DemSurface,
    /// Leave-one-out of the refitted coverage-time GP (None below 4 covering nodes).
    pub calibration: Option<Calibration>,
    /// Nodes with a map whose seeds do not all reach the share.
    pub never_covering_nodes: usize,
}

impl DemSurface {
    /// This surface at `k` impacts on `share` of the disc (the design's stress threshold).
    pub fn with_coverage(&self, k: u32, share: f64) -> Result<Recomputed> {
        let Some(def) = self.coverage else {
            return Err(Error::Invalid(
                "--coverage-k / --coverage-share: the design carries no substrate coverage to recompute".into(),
            ));
        };
        if !(1..=MAX_COVERAGE_K).contains(&k) {
            return Err(Error::Invalid(format!(
                "--coverage-k: {k}; allowed: 1..={MAX_COVERAGE_K} impacts"
            )));
        }
        if !(share.is_finite() && share > 0.0 && share < 1.0) {
            return Err(Error::Invalid(format!(
                "--coverage-share: {share}; allowed: a share of the disc in (0, 1)"
            )));
        }
        if let Some(n) = self
            .nodes
            .iter()
            .find(|n| n.attainable_share.is_some() && n.coverage_rates_per_s.is_empty())
        {
            return Err(Error::Invalid(format!(
                "--coverage-k / --coverage-share: the node {} carries no substrate-map rates; refit the models with `bic fit` from runs that have substrate_map.csv",
                n.label()
            )));
        }
        let mut s = self.clone();
        let mut never = 0;
        for n in &mut s.nodes {
            if n.coverage_rates_per_s.is_empty() {
                continue;
            }
            let t: Option<Vec<f64>> = n
                .coverage_rates_per_s
                .iter()
                .map(|mu| coverage_time_of_rates(mu, k, share))
                .collect();
            match t {
                Some(t) => {
                    n.values_si.insert(Feature::CoverageTimeS, mean(&t));
                    n.seed_sd_si.insert(Feature::CoverageTimeS, sample_sd(&t));
                }
                None => {
                    never += 1;
                    n.values_si.remove(&Feature::CoverageTimeS);
                    n.seed_sd_si.remove(&Feature::CoverageTimeS);
                }
            }
        }
        s.coverage = Some(CoverageDef {
            k_impacts: k,
            area_share: share,
            ..def
        });
        let data = node_data(&s.bounds, &s.nodes);
        let calibration =
            stat_loo(&data, Feature::CoverageTimeS).map(|(n, inside, rms)| Calibration {
                nodes: n,
                inside,
                coverage: inside as f64 / n as f64,
                rms,
            });
        if let Some(g) = &mut s.surrogate {
            g.refit_stat(&data, Feature::CoverageTimeS);
        }
        match &calibration {
            Some(c) => {
                s.surrogate_loo.insert(Feature::CoverageTimeS, c.clone());
            }
            None => {
                s.surrogate_loo.remove(&Feature::CoverageTimeS);
            }
        }
        Ok(Recomputed {
            surface: s,
            calibration,
            never_covering_nodes: never,
        })
    }
}

impl Recomputed {
    /// One line for the user: the definition, the nodes that never reach it and the
    /// refitted GP's leave-one-out.
    pub fn note(&self) -> String {
        let c = self.surface.coverage.expect("recomputed at a definition");
        let loo = self.calibration.as_ref().map_or(
            "too few covering nodes for a leave-one-out check".to_string(),
            |l| {
                format!(
                    "leave-one-out: {} of {} nodes inside their 95 % interval, RMS {:.1} %",
                    l.inside,
                    l.nodes,
                    100.0 * l.rms
                )
            },
        );
        format!(
            "coverage recomputed from the substrate maps' rates at {:.0} % of the disc with >= {} impacts above {} MPa: {} node(s) never reach it; coverage-time GP refitted ({loo})",
            100.0 * c.area_share,
            c.k_impacts,
            c.stress_threshold_mpa,
            self.never_covering_nodes
        )
    }
}
