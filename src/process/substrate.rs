//! Substrate impact map: where on the top inner surface (the coated substrate) the balls
//! hit, how hard, how uniformly, and how long the process needs to cover the surface.
//!
//! Pure post-processing of the recorded top-wall impacts of a run's statistics window
//! (no engine knowledge): the caller turns each recorded impact into an [`ImpactSample`]
//! (chamber-frame contact point, onset speed, headline peak stress, KE at collision and the
//! Hertz contact radius at the peak force) and calls [`substrate_map`].
//!
//! **Bins.** The top disc of radius R (the chamber radius) is cut into `rings` equal-area
//! rings, ring k spanning r = R sqrt(k/n) .. R sqrt((k+1)/n), each cut into `sectors`
//! equal-angle sectors of theta = atan2(y, x) in [-pi, pi), sector 0 starting at -pi. So
//! every bin has the area pi R^2 / (rings sectors) and a uniform impact density gives every
//! bin the same expected count. Ranges are half-open, [r_inner, r_outer) x [theta_lo,
//! theta_hi): a point on an edge belongs to the bin above it; theta = pi is -pi (sector 0);
//! a point at r = 0 is given theta = 0 (ring 0, the sector that starts at or holds 0).
//! Impacts beyond R (which the chamber should not produce) go in the outer ring and are
//! counted in `impacts_outside_disc`.
//!
//! **Coverage time** ([`CoverageTime`], model text in [`COVERAGE_MODEL`]): the Avrami /
//! shot-peening coverage model (Kirk & Abyaneh 1995, "Theoretical basis of shot peening
//! coverage control", The Shot Peener 9(2)). The impacts with peak stress above sigma* in
//! bin b are a Poisson process in time at their measured rate; each covers its contact
//! footprint pi a^2; a point of bin b is hit at rate
//! mu_b = (qualifying impacts in b / window) mean(pi a^2) / area_b, so its hits by time t
//! are Poisson(mu_b t) (coverage 1 - exp(-mu t) for k = 1), and the covered share of the
//! disc is C(t) = sum_b (area_b / A) P(Poisson(mu_b t) >= k). C rises monotonically from 0
//! to the share of the area with mu_b > 0; the coverage time solves C(t) = share
//! (bracketing by doubling, then bisection on log t).

use super::stats::Quantiles;
use crate::io::atomic_write;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::PI;
use std::path::Path;

/// Largest `--map-rings`.
pub const MAX_RINGS: usize = 100;
/// Largest `--map-sectors`.
pub const MAX_SECTORS: usize = 360;
/// Largest `--coverage-k`.
pub const MAX_COVERAGE_K: u32 = 1000;
/// Confidence of the exact Poisson (Garwood) bounds on each bin's count.
pub const COVERAGE_CONFIDENCE: f64 = 0.95;

/// The coverage model, as written into `summary.json` `substrate.coverage_time_s.model`.
pub const COVERAGE_MODEL: &str = "Avrami / shot-peening coverage model (Kirk & Abyaneh 1995, \
'Theoretical basis of shot peening coverage control', The Shot Peener 9(2)): impacts with peak \
stress above the threshold in each map bin form a Poisson process in time at the rate measured \
in the statistics window; each covers its Hertz contact footprint pi a^2 (a at the peak force); \
a point of bin b is hit at rate mu_b = (qualifying impacts in b / window) * mean(pi a^2) / \
area_b, so its hits by time t are Poisson(mu_b t) (coverage 1 - exp(-mu t) for k = 1), and the \
covered share is sum_b (area_b / A) P(Poisson(mu_b t) >= k); value solves covered share = \
area_share. lower / upper: every bin's count at its exact Poisson (Garwood) 95 % upper / lower \
bound at once (an empty bin's upper bound 3.69 impacts with the mean footprint of all \
qualifying impacts); footprint sizes are taken as known. This treats the bins' counts as \
independent Poisson counts; real impacts come in bursts (the bed hits the top once per cycle), \
so the counts are over-dispersed and the bounds are a floor on the true uncertainty from the \
window length. Overlapping footprints of one burst, impacts outside the window's conditions \
and the footprint's spread inside a bin are not modelled.";

/// One impact on the substrate, in the chamber frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactSample {
    /// Contact point on the top surface (m); the chamber axis is x = y = 0.
    pub x_m: f64,
    pub y_m: f64,
    pub onset_s: f64,
    /// Normal approach speed at onset (m/s).
    pub vn_onset_m_per_s: f64,
    /// Per-impact peak stress of the headline area definition (Pa).
    pub peak_stress_pa: f64,
    /// Translational KE of the ball at onset, chamber frame (J).
    pub ke_rel_j: f64,
    /// Hertz contact radius at the peak force, a = (3 F R / (4 E*))^(1/3) (m); see
    /// [`hertz_contact_radius_m`].
    pub contact_radius_m: f64,
    /// Plastic work the impact did on a yielding substrate (J); `None`: elastic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plastic_work_j: Option<f64>,
}

impl ImpactSample {
    /// Contact footprint pi a^2 (m^2).
    pub fn footprint_m2(&self) -> f64 {
        PI * self.contact_radius_m * self.contact_radius_m
    }
}

/// Hertz contact radius a = (3 F R / (4 E*))^(1/3) (m) for normal force F (N), effective
/// radius R (m; the ball radius against a flat wall) and effective modulus E* (Pa).
/// 0 for F <= 0 or non-finite input.
pub fn hertz_contact_radius_m(force_n: f64, r_eff_m: f64, e_star_pa: f64) -> f64 {
    let a = (3.0 * force_n * r_eff_m / (4.0 * e_star_pa)).cbrt();
    if force_n > 0.0 && a.is_finite() && a > 0.0 {
        a
    } else {
        0.0
    }
}

/// Options of the map and the coverage time (CLI flags in brackets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapOptions {
    /// Equal-area rings (`--map-rings`, 1..=100).
    pub rings: usize,
    /// Equal-angle sectors per ring (`--map-sectors`, 1..=360).
    pub sectors: usize,
    /// Impacts above the stress threshold a point needs to count as covered
    /// (`--coverage-k`, 1..=1000).
    pub coverage_k: u32,
    /// Peak-stress threshold sigma* (Pa; `--coverage-stress-mpa` in MPa, finite, >= 0).
    pub coverage_stress_pa: f64,
    /// Share of the disc area to cover (`--coverage-share`, 0 < share < 1).
    pub coverage_share: f64,
}

impl Default for MapOptions {
    /// 5 rings x 8 sectors = 40 equal-area bins of 31.4 mm^2 in the 40 mm chamber (rings at
    /// r = 0, 8.9, 12.6, 15.5, 17.9, 20 mm): at 5 mm / 125 balls the 0.5 s window's ~10,000
    /// top impacts give ~250 per bin (Poisson noise ~6 %) and its ~750 fast ones ~19, while
    /// 8 sectors still resolve an m = 1..4 azimuthal pattern; the outer ring (2.1 mm wide)
    /// isolates the rim. Geometry to keep in mind: a ball of diameter d touches the flat
    /// top at r <= R - d/2, so the outer ring is never hit for d > 4.2 mm
    /// (`centre_to_edge_ratio` None) and no share above (1 - d/2R)^2 is ever covered (95 %
    /// needs d <= 1.0 mm; `share_inside_farthest_impact` and the note say so). k = 1 impact: the classic coverage definition (a point is covered
    /// once it has been dented). sigma* = 1000 MPa: about the Hertz mean pressure at which a
    /// Ti-6Al-4V substrate starts to yield (1.1 Y, Y ~ 880 MPa), the lowest threshold of
    /// `fraction_peak_above_mpa`, and near the median peak stress of the shipped runs
    /// (27-50 % of impacts exceed it), so it selects the impacts that deform the substrate.
    /// share 0.95: 100 % is only reached asymptotically; the shot-peening convention of
    /// "full coverage" is 98 % (SAE J2277), but with 40 bins 98 % hinges on the single
    /// sparsest bin (2.5 % of the area), 95 % on the two sparsest: less noise, and
    /// `--coverage-share 0.98` gives the convention.
    fn default() -> Self {
        MapOptions {
            rings: 5,
            sectors: 8,
            coverage_k: 1,
            coverage_stress_pa: 1000e6,
            coverage_share: 0.95,
        }
    }
}

/// A refused option or input: names the CLI flag or the field, the value and what is
/// allowed; or a coverage time that cannot be solved for (a note of the map, not a refusal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum MapError {
    /// A CLI option outside what is allowed.
    #[error("invalid {flag} = {value}: allowed {allowed}")]
    Flag {
        flag: String,
        value: String,
        allowed: String,
    },
    /// An input of the map (window, reach, speed) outside what is allowed.
    #[error("invalid {field} = {value}: allowed {allowed}")]
    Input {
        field: String,
        value: String,
        allowed: String,
    },
    /// An impact sample with a field outside what is allowed.
    #[error("invalid impact {index}: {field} = {value}: allowed {allowed}")]
    Impact {
        index: usize,
        field: String,
        value: String,
        allowed: String,
    },
    /// The bins that no qualifying impact reaches hold more than 1 - `share` of the disc:
    /// the covered share never exceeds `attainable`.
    #[error(
        "bins holding {:.1} % of the disc area have no qualifying impact (rate 0), more \
         than 1 - share = {:.1} %: the covered share never exceeds {:.1} %",
        100.0 * (1.0 - .attainable),
        100.0 * (1.0 - .share),
        100.0 * .attainable
    )]
    Unattainable { attainable: f64, share: f64 },
    /// The coverage time is beyond what an f64 represents (or below it).
    #[error("the covered share is not reached in a representable time")]
    Unrepresentable,
}

fn flag_err(flag: &str, value: impl std::fmt::Display, allowed: &str) -> MapError {
    MapError::Flag {
        flag: flag.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

fn input_err(field: &str, value: f64, allowed: &str) -> MapError {
    MapError::Input {
        field: field.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

impl MapOptions {
    pub fn validate(&self) -> Result<(), MapError> {
        if !(1..=MAX_RINGS).contains(&self.rings) {
            return Err(flag_err(
                "--map-rings",
                self.rings,
                &format!("1..={MAX_RINGS} (whole rings)"),
            ));
        }
        if !(1..=MAX_SECTORS).contains(&self.sectors) {
            return Err(flag_err(
                "--map-sectors",
                self.sectors,
                &format!("1..={MAX_SECTORS} (sectors per ring)"),
            ));
        }
        if !(1..=MAX_COVERAGE_K).contains(&self.coverage_k) {
            return Err(flag_err(
                "--coverage-k",
                self.coverage_k,
                &format!("1..={MAX_COVERAGE_K} impacts"),
            ));
        }
        let s = self.coverage_stress_pa;
        if !(s.is_finite() && s >= 0.0) {
            return Err(flag_err(
                "--coverage-stress-mpa",
                s * 1e-6,
                "a finite stress >= 0 MPa",
            ));
        }
        let q = self.coverage_share;
        if !(q > 0.0 && q < 1.0) {
            return Err(flag_err(
                "--coverage-share",
                q,
                "0 < share < 1 (exclusive; e.g. 0.95)",
            ));
        }
        Ok(())
    }
}

/// One bin of the map (a row of `substrate_map.csv`; the first eleven columns are fixed
/// by shared/design.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapBin {
    pub r_inner_m: f64,
    pub r_outer_m: f64,
    pub theta_lo_rad: f64,
    pub theta_hi_rad: f64,
    pub area_m2: f64,
    /// Impacts per second in the bin (count / window).
    pub impacts_per_s: f64,
    /// Impacts with approach speed >= the fast cut, per second.
    pub fast_impacts_per_s: f64,
    /// Mean / p90 / max of the per-impact peak stress (MPa; 0 for an empty bin).
    pub stress_peak_mean_mpa: f64,
    pub stress_peak_p90_mpa: f64,
    pub stress_peak_max_mpa: f64,
    /// Sum of KE at collision (chamber frame) / area / window (J m^-2 s^-1).
    pub energy_j_per_m2_per_s: f64,
    pub ring: usize,
    pub sector: usize,
    /// Impacts in the window.
    pub impacts: usize,
    /// Impact onsets per area and second (the impact density).
    pub onsets_per_m2_per_s: f64,
    pub fast_impacts: usize,
    pub stress_peak_p50_mpa: f64,
    /// Impacts with peak stress above the coverage threshold.
    pub coverage_impacts: usize,
    /// Mean footprint pi a^2 of those (m^2; 0 when there are none).
    pub coverage_footprint_mean_m2: f64,
    /// mu_b: rate at which a point of the bin is hit above the threshold (1/s).
    pub coverage_rate_per_s: f64,
    /// Plastic work done on a yielding substrate / area / window (J m^-2 s^-1); absent
    /// (no column) for an elastic one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plastic_work_j_per_m2_per_s: Option<f64>,
}

/// One ring of the radial profile (all its sectors together).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RingProfile {
    pub ring: usize,
    pub r_inner_m: f64,
    pub r_outer_m: f64,
    pub area_m2: f64,
    pub impacts: usize,
    pub impacts_per_s: f64,
    /// Impact density (impacts per second per m^2).
    pub impacts_per_s_per_m2: f64,
    pub fast_impacts_per_s_per_m2: f64,
    pub stress_peak_mean_mpa: f64,
    pub stress_peak_p90_mpa: f64,
    pub stress_peak_max_mpa: f64,
    pub energy_j_per_m2_per_s: f64,
    /// Rate at which a point of the ring is hit above the coverage threshold (1/s).
    pub coverage_rate_per_s: f64,
    /// Coefficient of variation of the impact density over the ring's sectors (0 if empty).
    pub sector_cv: f64,
    /// Pearson chi-square of the sectors' counts against equal counts (sectors - 1 degrees
    /// of freedom) and its p-value under independent Poisson counts (1 for an empty ring
    /// or one sector). Bursty arrival makes small p-values more common than stated.
    pub sector_chi2: f64,
    pub sector_chi2_p_value: f64,
}

/// Time to cover `area_share` of the disc with `k_impacts` impacts above the threshold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageTime {
    /// Coverage time (s); None when the share is not reached (see `note`).
    pub value: Option<f64>,
    pub k_impacts: u32,
    pub stress_threshold_mpa: f64,
    pub area_share: f64,
    /// Bounds from the window length (s; `confidence`, see `model`): `lower` from every
    /// bin's upper count bound (None when no impact qualifies, so no footprint is known),
    /// `upper` from the lower count bounds (None when unbounded).
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub confidence: f64,
    /// Impacts above the threshold in the window.
    pub qualifying_impacts: usize,
    /// Mean footprint pi a^2 of the qualifying impacts (m^2; None when there are none).
    pub footprint_mean_m2: Option<f64>,
    /// Share of the disc area with a rate > 0: the coverage reached as t -> infinity.
    pub attainable_share: f64,
    /// Share of the disc inside the farthest impact, (r_max / R)^2: beyond r_max nothing
    /// was hit (a ball of diameter d touches the top at r <= R - d/2), which the bins'
    /// uniform spreading hides when r_max lies inside the outer ring.
    pub share_inside_farthest_impact: f64,
    pub model: String,
    /// Why `value` (or a bound) is missing, or the rim caveat when `area_share` exceeds
    /// `share_inside_farthest_impact`.
    pub note: Option<String>,
}

/// `summary.json` `substrate`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubstrateSummary {
    pub rings: usize,
    pub sectors: usize,
    pub bins: usize,
    pub window_s: f64,
    pub disc_radius_m: f64,
    pub disc_area_m2: f64,
    pub impacts: usize,
    pub fast_impacts: usize,
    pub fast_min_speed_m_per_s: f64,
    /// Impacts beyond the disc radius (counted in the outer ring; should be 0).
    pub impacts_outside_disc: usize,
    /// Distance of the farthest impact from the axis (m; 0 when there are none).
    pub impact_radius_max_m: f64,
    /// Mean impact density over the disc (impacts per second per m^2).
    pub impacts_per_s_per_m2: f64,
    /// Population sd / mean of the impact density over the bins (0 when there are no impacts).
    pub uniformity_cv: f64,
    /// The same over the rings' densities (the chamber is axisymmetric).
    pub uniformity_cv_rings: f64,
    /// The same as `uniformity_cv` for the fast impacts only.
    pub uniformity_cv_fast: f64,
    /// Density of the innermost ring / density of the outermost ring (None when the outer
    /// ring is empty).
    pub centre_to_edge_ratio: Option<f64>,
    pub radial_profile: Vec<RingProfile>,
    pub coverage_time_s: CoverageTime,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubstrateMap {
    pub bins: Vec<MapBin>,
    pub summary: SubstrateSummary,
}

/// Inner radius of ring k of `rings` equal-area rings (k = rings gives the disc radius).
pub fn ring_edge_m(disc_radius_m: f64, rings: usize, k: usize) -> f64 {
    if k >= rings {
        disc_radius_m
    } else {
        disc_radius_m * (k as f64 / rings as f64).sqrt()
    }
}

/// Lower angle of sector j of `sectors` (j = sectors gives pi).
pub fn sector_edge_rad(sectors: usize, j: usize) -> f64 {
    if j >= sectors {
        PI
    } else {
        -PI + 2.0 * PI * (j as f64 / sectors as f64)
    }
}

/// (ring, sector) of a point; rings, sectors >= 1, R > 0, finite x, y. Consistent with
/// the edges [`ring_edge_m`] and [`sector_edge_rad`] report: r_inner <= r < r_outer
/// (r >= R in the outer ring), theta_lo <= theta < theta_hi.
fn bin_of(x: f64, y: f64, disc_radius_m: f64, rings: usize, sectors: usize) -> (usize, usize) {
    let r = x.hypot(y);
    let guess = (r / disc_radius_m).powi(2) * rings as f64;
    let mut k = if guess.is_finite() && guess >= 0.0 {
        (guess.floor() as usize).min(rings - 1)
    } else {
        rings - 1
    };
    while k + 1 < rings && r >= ring_edge_m(disc_radius_m, rings, k + 1) {
        k += 1;
    }
    while k > 0 && r < ring_edge_m(disc_radius_m, rings, k) {
        k -= 1;
    }
    let theta = if r == 0.0 {
        0.0
    } else {
        let t = y.atan2(x);
        if t >= PI {
            -PI
        } else {
            t
        }
    };
    let g = (theta + PI) / (2.0 * PI) * sectors as f64;
    let mut j = if g.is_finite() && g >= 0.0 {
        (g.floor() as usize).min(sectors - 1)
    } else {
        0
    };
    while j + 1 < sectors && theta >= sector_edge_rad(sectors, j + 1) {
        j += 1;
    }
    while j > 0 && theta < sector_edge_rad(sectors, j) {
        j -= 1;
    }
    (k, j)
}

/// Population coefficient of variation; 0 for an empty or all-zero sample.
fn cv(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if mean <= 0.0 {
        return 0.0;
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    var.sqrt() / mean
}

/// P(N >= k) for N ~ Poisson(x).
pub fn poisson_tail(k: u32, x: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x == f64::INFINITY {
        return 1.0;
    }
    if k == 1 {
        return -(-x).exp_m1();
    }
    // P(N >= k) = P(k, x), the regularized lower incomplete gamma function.
    statrs::function::gamma::checked_gamma_lr(k as f64, x).unwrap_or(0.0)
}

/// Exact (Garwood) two-sided Poisson confidence interval on the mean of a count n:
/// (chi2_{a/2}(2n) / 2, chi2_{1-a/2}(2n + 2) / 2), a = 1 - confidence; lower 0 for n = 0.
pub fn garwood_interval(n: u64, confidence: f64) -> (f64, f64) {
    let a = 1.0 - confidence;
    let lower = if n == 0 {
        0.0
    } else {
        0.5 * ChiSquared::new(2.0 * n as f64)
            .expect("2n > 0 degrees of freedom")
            .inverse_cdf(a / 2.0)
    };
    let upper = 0.5
        * ChiSquared::new(2.0 * (n + 1) as f64)
            .expect("2n + 2 > 0 degrees of freedom")
            .inverse_cdf(1.0 - a / 2.0);
    (lower, upper)
}

/// Covered share (1/B) sum_b P(Poisson(mu_b t) >= k) over B equal-area bins.
pub fn covered_share(mu: &[f64], k: u32, t: f64) -> f64 {
    mu.iter().map(|&m| poisson_tail(k, m * t)).sum::<f64>() / mu.len() as f64
}

/// Share of the area of equal-area bins with a rate > 0 (exact for equal counts).
fn attainable_share(mu: &[f64]) -> f64 {
    mu.iter().filter(|&&m| m > 0.0).count() as f64 / mu.len() as f64
}

/// Solves covered share(t) = share over equal-area bins with rates `mu`; Err(reason)
/// when it is never reached.
fn coverage_solve(mu: &[f64], k: u32, share: f64) -> Result<f64, MapError> {
    let attainable = attainable_share(mu);
    if attainable <= share {
        return Err(MapError::Unattainable { attainable, share });
    }
    let mu_max = mu.iter().cloned().fold(0.0, f64::max);
    let c = |t: f64| covered_share(mu, k, t);
    let mut hi = k as f64 / mu_max;
    let mut n = 0;
    while c(hi) < share {
        hi *= 2.0;
        n += 1;
        if !hi.is_finite() || n > 4000 {
            return Err(MapError::Unrepresentable);
        }
    }
    let mut lo = hi;
    n = 0;
    while c(lo) >= share {
        lo *= 0.5;
        n += 1;
        if lo == 0.0 || n > 4000 {
            return Err(MapError::Unrepresentable);
        }
    }
    // c(lo) < share <= c(hi): bisection on log t.
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if !(mid > lo && mid < hi) {
            break;
        }
        if c(mid) >= share {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi / lo - 1.0 < 1e-15 {
            break;
        }
    }
    Ok(hi)
}

fn check_input(field: &str, v: f64, ok: bool, allowed: &str) -> Result<(), MapError> {
    if ok {
        Ok(())
    } else {
        Err(input_err(field, v, allowed))
    }
}

fn check_impact(index: usize, s: &ImpactSample) -> Result<(), MapError> {
    let fields = [
        ("x_m", s.x_m, s.x_m.is_finite(), "a finite value (m)"),
        ("y_m", s.y_m, s.y_m.is_finite(), "a finite value (m)"),
        (
            "onset_s",
            s.onset_s,
            s.onset_s.is_finite(),
            "a finite value (s)",
        ),
        (
            "vn_onset_m_per_s",
            s.vn_onset_m_per_s,
            s.vn_onset_m_per_s.is_finite(),
            "a finite value (m/s)",
        ),
        (
            "peak_stress_pa",
            s.peak_stress_pa,
            s.peak_stress_pa.is_finite() && s.peak_stress_pa >= 0.0,
            "a finite value >= 0 (Pa)",
        ),
        (
            "ke_rel_j",
            s.ke_rel_j,
            s.ke_rel_j.is_finite() && s.ke_rel_j >= 0.0,
            "a finite value >= 0 (J)",
        ),
        (
            "contact_radius_m",
            s.contact_radius_m,
            s.contact_radius_m.is_finite() && s.contact_radius_m >= 0.0,
            "a finite value >= 0 (m)",
        ),
    ];
    for (field, v, ok, allowed) in fields {
        if !ok {
            return Err(MapError::Impact {
                index,
                field: field.to_string(),
                value: v.to_string(),
                allowed: allowed.to_string(),
            });
        }
    }
    Ok(())
}

/// Per-group accumulations (a bin or a ring).
struct Group<'a> {
    members: Vec<&'a ImpactSample>,
}

impl Group<'_> {
    fn fast(&self, cut: f64) -> usize {
        self.members
            .iter()
            .filter(|s| s.vn_onset_m_per_s >= cut)
            .count()
    }
    fn stress(&self) -> Quantiles {
        let v: Vec<f64> = self.members.iter().map(|s| s.peak_stress_pa).collect();
        Quantiles::of_sample(&v).scaled(1e-6)
    }
    fn ke(&self) -> f64 {
        self.members.iter().map(|s| s.ke_rel_j).sum()
    }
    fn plastic_work(&self) -> f64 {
        self.members.iter().filter_map(|s| s.plastic_work_j).sum()
    }
    /// (qualifying count, sum of their footprints).
    fn qualifying(&self, stress_pa: f64) -> (usize, f64) {
        self.members
            .iter()
            .filter(|s| s.peak_stress_pa > stress_pa)
            .fold((0, 0.0), |(n, f), s| (n + 1, f + s.footprint_m2()))
    }
}

/// The coverage-time stage of [`substrate_map`]: the value from the bins' rates, its
/// Garwood bounds from their counts, and the notes on what limits it.
#[allow(clippy::too_many_arguments)]
fn coverage_time(
    bins: &[MapBin],
    qual_counts: &[usize],
    qual_footprint: &[f64],
    r_max: f64,
    disc_radius_m: f64,
    window_s: f64,
    bin_area: f64,
    opts: &MapOptions,
) -> CoverageTime {
    let nb = bins.len();
    let sigma = opts.coverage_stress_pa;
    let mu: Vec<f64> = bins.iter().map(|b| b.coverage_rate_per_s).collect();
    let nq_total: usize = qual_counts.iter().sum();
    let fsum_total: f64 = qual_counts
        .iter()
        .zip(qual_footprint)
        .map(|(&n, &f)| n as f64 * f)
        .sum();
    let footprint_mean = (nq_total > 0).then(|| fsum_total / nq_total as f64);
    let k_cov = opts.coverage_k;
    let share = opts.coverage_share;
    let mut notes = Vec::new();
    let value = match coverage_solve(&mu, k_cov, share) {
        Ok(t) => Some(t),
        Err(why) => {
            notes.push(format!(
                "value: {why} (farthest impact at r = {:.2} mm of R = {:.2} mm)",
                r_max * 1e3,
                disc_radius_m * 1e3
            ));
            None
        }
    };
    let inside = (r_max / disc_radius_m).powi(2).min(1.0);
    if value.is_some() && inside < share {
        notes.push(format!(
            "caveat: the farthest impact is at r = {:.2} mm of R = {:.2} mm, so {:.1} % of \
             the disc was never hit and a share of {:.1} % is not covered in reality; the \
             value spreads the outer ring's impacts over the whole ring",
            r_max * 1e3,
            disc_radius_m * 1e3,
            100.0 * (1.0 - inside),
            100.0 * share
        ));
    }
    let rate = |n: f64, f: f64| n / window_s * f / bin_area;
    let mut mu_lo = Vec::with_capacity(nb);
    let mut mu_hi = Vec::with_capacity(nb);
    for (&n, &f) in qual_counts.iter().zip(qual_footprint) {
        let (lo, hi) = garwood_interval(n as u64, COVERAGE_CONFIDENCE);
        mu_lo.push(rate(lo, f));
        mu_hi.push(rate(
            hi,
            if n > 0 {
                f
            } else {
                footprint_mean.unwrap_or(0.0)
            },
        ));
    }
    let lower = match footprint_mean {
        None => {
            notes.push(
                "lower: no impact above the threshold, so no footprint to size an upper rate"
                    .to_string(),
            );
            None
        }
        Some(_) => match coverage_solve(&mu_hi, k_cov, share) {
            Ok(t) => Some(t),
            Err(why) => {
                notes.push(format!("lower: {why}"));
                None
            }
        },
    };
    let upper = match coverage_solve(&mu_lo, k_cov, share) {
        Ok(t) => Some(t),
        Err(_) if value.is_none() => None,
        Err(why) => {
            notes.push(format!("upper: unbounded: {why}"));
            None
        }
    };
    CoverageTime {
        value,
        k_impacts: k_cov,
        stress_threshold_mpa: sigma * 1e-6,
        area_share: share,
        lower,
        upper,
        confidence: COVERAGE_CONFIDENCE,
        qualifying_impacts: nq_total,
        footprint_mean_m2: footprint_mean,
        attainable_share: attainable_share(&mu),
        share_inside_farthest_impact: inside,
        model: COVERAGE_MODEL.to_string(),
        note: (!notes.is_empty()).then(|| notes.join("; ")),
    }
}

/// The radial profile: each ring's impacts, rates, stresses, energy and coverage rate,
/// and how evenly its sectors are hit (CV and a chi-squared test of equal counts).
fn ring_profiles(
    bins: &[MapBin],
    groups: &[Group],
    opts: &MapOptions,
    disc_radius_m: f64,
    window_s: f64,
    cut: f64,
) -> Vec<RingProfile> {
    let (nr, ns) = (opts.rings, opts.sectors);
    let ring_area = PI * disc_radius_m * disc_radius_m / nr as f64;
    let sigma = opts.coverage_stress_pa;
    let mut radial_profile = Vec::with_capacity(nr);
    for k in 0..nr {
        let ring_bins = &bins[k * ns..(k + 1) * ns];
        let ring = Group {
            members: (0..ns)
                .flat_map(|j| groups[k * ns + j].members.iter().copied())
                .collect(),
        };
        let n = ring.members.len();
        let q = ring.stress();
        let (_, fsum) = ring.qualifying(sigma);
        let dens: Vec<f64> = ring_bins.iter().map(|b| b.onsets_per_m2_per_s).collect();
        let expected = n as f64 / ns as f64;
        let (chi2, p) = if n == 0 || ns == 1 {
            (0.0, 1.0)
        } else {
            let chi2: f64 = ring_bins
                .iter()
                .map(|b| (b.impacts as f64 - expected).powi(2) / expected)
                .sum();
            let p = ChiSquared::new((ns - 1) as f64)
                .map(|d| d.sf(chi2))
                .unwrap_or(1.0);
            (chi2, p)
        };
        radial_profile.push(RingProfile {
            ring: k,
            r_inner_m: ring_edge_m(disc_radius_m, nr, k),
            r_outer_m: ring_edge_m(disc_radius_m, nr, k + 1),
            area_m2: ring_area,
            impacts: n,
            impacts_per_s: n as f64 / window_s,
            impacts_per_s_per_m2: n as f64 / window_s / ring_area,
            fast_impacts_per_s_per_m2: ring.fast(cut) as f64 / window_s / ring_area,
            stress_peak_mean_mpa: q.mean,
            stress_peak_p90_mpa: q.p90,
            stress_peak_max_mpa: q.max,
            energy_j_per_m2_per_s: ring.ke() / ring_area / window_s,
            coverage_rate_per_s: fsum / window_s / ring_area,
            sector_cv: cv(&dens),
            sector_chi2: chi2,
            sector_chi2_p_value: p,
        });
    }
    radial_profile
}

/// The checks of [`substrate_map`]'s arguments: options, finite geometry, every impact.
fn check_map_input(
    impacts: &[ImpactSample],
    disc_radius_m: f64,
    window_s: f64,
    fast_min_speed_m_per_s: f64,
    opts: &MapOptions,
) -> Result<(), MapError> {
    opts.validate()?;
    check_input(
        "disc_radius_m",
        disc_radius_m,
        disc_radius_m.is_finite() && disc_radius_m > 0.0,
        "a finite radius > 0 m",
    )?;
    check_input(
        "window_s",
        window_s,
        window_s.is_finite() && window_s > 0.0,
        "a finite window > 0 s",
    )?;
    check_input(
        "fast_min_speed_m_per_s",
        fast_min_speed_m_per_s,
        fast_min_speed_m_per_s.is_finite() && fast_min_speed_m_per_s >= 0.0,
        "a finite speed >= 0 m/s",
    )?;
    for (i, s) in impacts.iter().enumerate() {
        check_impact(i, s)?;
    }
    Ok(())
}

/// The disc's equal-area bins and the window they count over.
struct BinGrid {
    radius_m: f64,
    rings: usize,
    sectors: usize,
    bin_area_m2: f64,
    window_s: f64,
}

/// One [`MapBin`] per group (ring-major), with each bin's count of impacts above the
/// coverage stress `sigma` and their mean footprint (the coverage time's inputs).
fn map_bins(
    groups: &[Group],
    disc: &BinGrid,
    cut: f64,
    sigma: f64,
    plastic: bool,
) -> (Vec<MapBin>, Vec<usize>, Vec<f64>) {
    let (nr, ns) = (disc.rings, disc.sectors);
    let (bin_area, window_s) = (disc.bin_area_m2, disc.window_s);
    let mut bins = Vec::with_capacity(nr * ns);
    let mut qual_counts = Vec::with_capacity(nr * ns);
    let mut qual_footprint = Vec::with_capacity(nr * ns);
    for k in 0..nr {
        for j in 0..ns {
            let g = &groups[k * ns + j];
            let n = g.members.len();
            let fast = g.fast(cut);
            let q = g.stress();
            let (nq, fsum) = g.qualifying(sigma);
            qual_counts.push(nq);
            qual_footprint.push(if nq > 0 { fsum / nq as f64 } else { 0.0 });
            bins.push(MapBin {
                r_inner_m: ring_edge_m(disc.radius_m, nr, k),
                r_outer_m: ring_edge_m(disc.radius_m, nr, k + 1),
                theta_lo_rad: sector_edge_rad(ns, j),
                theta_hi_rad: sector_edge_rad(ns, j + 1),
                area_m2: bin_area,
                impacts_per_s: n as f64 / window_s,
                fast_impacts_per_s: fast as f64 / window_s,
                stress_peak_mean_mpa: q.mean,
                stress_peak_p90_mpa: q.p90,
                stress_peak_max_mpa: q.max,
                energy_j_per_m2_per_s: g.ke() / bin_area / window_s,
                ring: k,
                sector: j,
                impacts: n,
                onsets_per_m2_per_s: n as f64 / bin_area / window_s,
                fast_impacts: fast,
                stress_peak_p50_mpa: q.p50,
                coverage_impacts: nq,
                coverage_footprint_mean_m2: if nq > 0 { fsum / nq as f64 } else { 0.0 },
                coverage_rate_per_s: fsum / window_s / bin_area,
                plastic_work_j_per_m2_per_s: plastic
                    .then(|| g.plastic_work() / bin_area / window_s),
            });
        }
    }
    (bins, qual_counts, qual_footprint)
}

/// The substrate map of the impacts of one statistics window (already restricted to the
/// window by the caller) on the top disc of radius `disc_radius_m` (the chamber radius),
/// window length `window_s`, fast impacts at approach >= `fast_min_speed_m_per_s`
/// (`output::IMPACT_MIN_SPEED_M_PER_S`). Refuses invalid options and non-finite inputs.
pub fn substrate_map(
    impacts: &[ImpactSample],
    disc_radius_m: f64,
    window_s: f64,
    fast_min_speed_m_per_s: f64,
    opts: &MapOptions,
) -> Result<SubstrateMap, MapError> {
    check_map_input(
        impacts,
        disc_radius_m,
        window_s,
        fast_min_speed_m_per_s,
        opts,
    )?;
    let (nr, ns) = (opts.rings, opts.sectors);
    let nb = nr * ns;
    let disc_area = PI * disc_radius_m * disc_radius_m;
    let bin_area = disc_area / nb as f64;
    let cut = fast_min_speed_m_per_s;

    let mut groups: Vec<Group> = (0..nb)
        .map(|_| Group {
            members: Vec::new(),
        })
        .collect();
    let mut outside = 0;
    let mut r_max: f64 = 0.0;
    for s in impacts {
        let r = s.x_m.hypot(s.y_m);
        r_max = r_max.max(r);
        if r > disc_radius_m {
            outside += 1;
        }
        let (k, j) = bin_of(s.x_m, s.y_m, disc_radius_m, nr, ns);
        groups[k * ns + j].members.push(s);
    }

    let plastic = impacts.iter().any(|s| s.plastic_work_j.is_some());
    let disc = BinGrid {
        radius_m: disc_radius_m,
        rings: nr,
        sectors: ns,
        bin_area_m2: bin_area,
        window_s,
    };
    let (bins, qual_counts, qual_footprint) =
        map_bins(&groups, &disc, cut, opts.coverage_stress_pa, plastic);

    let radial_profile = ring_profiles(&bins, &groups, opts, disc_radius_m, window_s, cut);

    let coverage_time_s = coverage_time(
        &bins,
        &qual_counts,
        &qual_footprint,
        r_max,
        disc_radius_m,
        window_s,
        bin_area,
        opts,
    );

    let n_total = impacts.len();
    let fast_total = bins.iter().map(|b| b.fast_impacts).sum();
    let dens: Vec<f64> = bins.iter().map(|b| b.onsets_per_m2_per_s).collect();
    let dens_fast: Vec<f64> = bins
        .iter()
        .map(|b| b.fast_impacts_per_s / b.area_m2)
        .collect();
    let dens_rings: Vec<f64> = radial_profile
        .iter()
        .map(|r| r.impacts_per_s_per_m2)
        .collect();
    let inner = radial_profile[0].impacts_per_s_per_m2;
    let outer = radial_profile[nr - 1].impacts_per_s_per_m2;
    let summary = SubstrateSummary {
        rings: nr,
        sectors: ns,
        bins: nb,
        window_s,
        disc_radius_m,
        disc_area_m2: disc_area,
        impacts: n_total,
        fast_impacts: fast_total,
        fast_min_speed_m_per_s: cut,
        impacts_outside_disc: outside,
        impact_radius_max_m: r_max,
        impacts_per_s_per_m2: n_total as f64 / window_s / disc_area,
        uniformity_cv: cv(&dens),
        uniformity_cv_rings: cv(&dens_rings),
        uniformity_cv_fast: cv(&dens_fast),
        centre_to_edge_ratio: (outer > 0.0).then(|| inner / outer),
        radial_profile,
        coverage_time_s,
    };
    Ok(SubstrateMap { bins, summary })
}

/// Coverage time of equal-area bins hit at rates `mu` (1/s) with `k` impacts on
/// `share` of the disc, by the map's own solver: a run's coverage at another definition
/// from its `substrate_map.csv` rates. None when the share is never reached.
pub fn coverage_time_of_rates(mu: &[f64], k: u32, share: f64) -> Option<f64> {
    if mu.is_empty() {
        return None;
    }
    coverage_solve(mu, k, share).ok()
}

/// The per-bin coverage rates mu_b (`coverage_rate_per_s`) of a `substrate_map.csv`.
pub fn read_coverage_rates(path: &Path) -> std::io::Result<Vec<f64>> {
    let mut r = csv::Reader::from_path(path).map_err(std::io::Error::other)?;
    r.deserialize::<MapBin>()
        .map(|b| {
            b.map(|b| b.coverage_rate_per_s)
                .map_err(std::io::Error::other)
        })
        .collect()
}

/// Writes `substrate_map.csv` (one row per bin, columns in [`MapBin`] order) atomically.
pub fn write_map_csv(map: &SubstrateMap, path: &Path) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for b in &map.bins {
        w.serialize(b).map_err(std::io::Error::other)?;
    }
    let bytes = w.into_inner().map_err(std::io::Error::other)?;
    atomic_write(path, &bytes)
}

#[cfg(test)]
mod tests;
