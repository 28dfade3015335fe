//! The `summary.json` schema (keys per shared/design.md): one set of serde types for the
//! writer (`output.rs`) and every reader (adhesion, report), so a key cannot drift
//! between them. Readers accept extra keys; the enums keep the files' strings.

use super::stats::Quantiles;
use super::substrate::SubstrateSummary;
use crate::dem::law::{DampingRule, LawKind, TensilePolicy};
use crate::dem::material::SubstrateKind;
use crate::dem::stress::AreaDefinition;
use crate::dem::world::StageTimes;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub condition: ConditionOut,
    pub run: RunOut,
    pub top: WallOut,
    pub bottom: WallOut,
    pub ball_ball: BallBallOut,
    /// Where and how often the substrate is hit (`substrate_map.csv` holds the bins);
    /// absent when the map could not be made (the reason is in `run.warnings`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substrate: Option<SubstrateOut>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionOut {
    pub d_mm: f64,
    pub balls: usize,
    pub mass_g: f64,
    pub ff: f64,
    pub ff_convention: String,
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub chamber_radius_m: f64,
    pub chamber_height_m: f64,
    pub law: LawKind,
    pub tensile: TensilePolicy,
    pub damping: DampingRule,
    pub area_definition: AreaDefinition,
    pub restitution: f64,
    pub friction: f64,
    /// The top wall's own material and its law (absent: the chamber's ZrO2, the run's law).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substrate: Option<SubstrateModelOut>,
}

/// `condition.substrate`: what the top inner surface is made of.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubstrateModelOut {
    pub material: SubstrateKind,
    /// The ball–substrate law: the run's, or `thornton` when the substrate yields.
    pub law: LawKind,
    pub young_pa: f64,
    pub poisson: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yield_stress_pa: Option<f64>,
    /// Thornton's limiting contact pressure p_y.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yield_pressure_pa: Option<f64>,
    /// The ball–substrate E*.
    pub e_star_pa: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunOut {
    pub dt_s: f64,
    pub steps: u64,
    pub steps_per_contact: f64,
    pub simulated_s: f64,
    pub settle_s: f64,
    /// Settling step when it differs from `dt_s` (protocol `settle_steps_per_contact`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_dt_s: Option<f64>,
    pub vibration_s: f64,
    pub window_s: f64,
    /// Wall-clock keys, not results: a summary stripped of them (as bench/identity
    /// strips them) still reads, with zeros.
    #[serde(default)]
    pub wall_time_s: f64,
    #[serde(default)]
    pub particle_steps_per_s: f64,
    #[serde(default)]
    pub threads: usize,
    pub seed: u64,
    pub version: String,
    pub warnings: Vec<String>,
    /// Where the wall-clock time went, stage by stage (this process only: a resumed run
    /// counts from its resume).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_wall_s: Option<StagesOut>,
}

/// Wall-clock seconds per stage of the step, settling and vibration apart, and in the
/// recorder (vibration only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StagesOut {
    pub settle: StageTimes,
    pub vibration: StageTimes,
    pub record_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressOut {
    pub stress_peak_mpa: Quantiles,
    pub stress_sample_mpa: Quantiles,
}

/// `top` / `bottom`: one wall's impacts in the statistics window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallOut {
    pub impacts: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub top_impacts_per_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bottom_impacts_per_s: Option<f64>,
    /// Per-impact peak stress and per-step stress, headline area definition.
    pub stress_peak_mpa: Quantiles,
    pub stress_sample_mpa: Quantiles,
    /// Sum over impacts in the window of the ball's translational KE at onset, per second.
    pub ke_at_collision_rel_j_per_s: f64,
    pub ke_at_collision_lab_j_per_s: f64,
    pub ke_per_impact_rel_j: f64,
    pub ke_per_impact_lab_j: f64,
    pub onset_speed_m_per_s: Quantiles,
    pub peak_force_n: Quantiles,
    pub contact_duration_s: Quantiles,
    /// Fraction of impacts whose peak stress exceeds the threshold (MPa key, e.g. "3000").
    pub fraction_peak_above_mpa: BTreeMap<String, f64>,
    /// The same stress statistics for every area definition (string keys: the file's
    /// order is the names' order).
    pub by_area_definition: BTreeMap<String, StressOut>,
    /// Statistics of the impacts that arrive at >= `IMPACT_MIN_SPEED_M_PER_S` only: most
    /// contact episodes are slow re-contacts (chatter) of balls pressed against the wall
    /// by the group, which dominate counts and averages (docs/reproduction.md).
    pub fast_impacts: FastImpacts,
    /// A yielding substrate's plastic response (top wall only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plastic: Option<PlasticOut>,
}

impl WallOut {
    /// Impacts per second on this wall, whichever wall it is (NaN when the file has
    /// neither key; the writer always writes one).
    pub fn impacts_per_s(&self) -> f64 {
        self.top_impacts_per_s
            .or(self.bottom_impacts_per_s)
            .unwrap_or(f64::NAN)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FastImpacts {
    pub min_speed_m_per_s: f64,
    pub impacts: usize,
    pub impacts_per_s: f64,
    pub stress_peak_mpa: Quantiles,
    pub ke_at_collision_rel_j_per_s: f64,
    pub ke_at_collision_lab_j_per_s: f64,
    pub by_area_definition: BTreeMap<String, Quantiles>,
}

/// `top.plastic`: the elastic–plastic response of a yielding substrate over the window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlasticOut {
    pub yield_pressure_mpa: f64,
    /// Normal approach speed of first yield for this ball on this substrate (Thornton 1997).
    pub yield_speed_m_per_s: f64,
    /// Impacts that did plastic work on the substrate (past delta_y and past the
    /// contact's earlier largest overlap: a re-loading inside a dent left without
    /// separating does none), and their share of all impacts and of the fast ones.
    pub impacts_above_yield: usize,
    pub fraction_above_yield: f64,
    pub fast_fraction_above_yield: f64,
    /// Per-impact largest mean contact pressure on the law's contact radius (<= p_y).
    pub peak_mean_pressure_mpa: Quantiles,
    /// Per-impact plastic work and permanent indentation.
    pub plastic_work_j: Quantiles,
    pub plastic_depth_um: Quantiles,
    /// Plastic work done on the substrate per second, and per second and m^2 of the disc
    /// a contact point can reach (r <= R - d/2).
    pub plastic_work_j_per_s: f64,
    pub plastic_work_density_j_per_m2_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallBallOut {
    pub impacts_per_s: f64,
    /// Sum of 0.5 m* vn^2 at onset of ball–ball contacts, per second.
    pub ke_at_collision_j_per_s: f64,
}

/// `summary.json` `substrate`: the map's summary over the disc a ball's contact point can
/// reach (r <= R - d/2: a ball of diameter d cannot touch the top nearer the side wall),
/// and the rim outside it that is never hit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubstrateOut {
    #[serde(flatten)]
    pub map: SubstrateSummary,
    pub chamber_radius_m: f64,
    /// Share of the top surface outside the reachable disc, 1 - ((R - d/2) / R)^2.
    pub rim_share_never_hit: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_without_its_wall_clock_keys_reads() {
        let mut v = fixture::template();
        let run = v["run"].as_object_mut().unwrap();
        for k in ["wall_time_s", "particle_steps_per_s", "threads"] {
            assert!(run.remove(k).is_some(), "{k}");
        }
        let s: Summary = serde_json::from_value(v).unwrap();
        assert_eq!((s.run.wall_time_s, s.run.threads), (0.0, 0));
    }
}

/// Test fixtures: a committed summary as the template every fixture patches, so fixtures
/// carry every key the schema requires.
#[cfg(test)]
pub(crate) mod fixture {
    use serde_json::Value;

    /// `data/dem/paper-cross/hertz/d5_n125/summary.json` (no substrate or plastic block).
    pub fn template() -> Value {
        serde_json::from_str(include_str!(
            "../../data/dem/paper-cross/hertz/d5_n125/summary.json"
        ))
        .expect("template summary")
    }

    /// A committed `substrate` block (`data/dem/substrate/hertz/d5_n125`), for fixtures
    /// that set its statistics.
    pub fn substrate() -> super::SubstrateOut {
        let v: Value = serde_json::from_str(include_str!(
            "../../data/dem/substrate/hertz/d5_n125/summary.json"
        ))
        .expect("substrate summary");
        serde_json::from_value(v["substrate"].clone()).expect("substrate block")
    }

    /// The template with `patch` merged in, object by object (other values replaced).
    pub fn patched(patch: Value) -> Value {
        let mut v = template();
        merge(&mut v, patch);
        v
    }

    fn merge(base: &mut Value, patch: Value) {
        match (base, patch) {
            (Value::Object(b), Value::Object(p)) => {
                for (k, v) in p {
                    merge(b.entry(k).or_insert(Value::Null), v);
                }
            }
            (b, p) => *b = p,
        }
    }
}
