//! Recovery test of the regression pipeline: adhesion generated from a KNOWN law on one
//! feature plus Gaussian noise of known sd, fitted by the real [`fit`], then checked at
//! new conditions: does the 95 % interval cover, and is the right feature selected?
//! (docs/adhesion.md, "Recovery test".)
//!
//! What "true value" means: a prediction interval promises to cover a NEW observation
//! at the new condition (law mean + a fresh noise draw), so coverage is counted against
//! a fresh noisy observation. Reported for information: the coverage of the noiseless law
//! mean (which a prediction interval over-covers), and the exact conditional probability
//! that the interval covers a new observation, Phi((U - mu) / sd) - Phi((L - mu) / sd)
//! (the same quantity as the fresh-draw coverage, without the draw's noise).
//!
//! Options: the default [`FitOptions`] without elastic net (`l1_ratios = [0]`: OLS and
//! ridge at the three default alphas, over every single feature and pair of the 9
//! default candidates, 180 candidates). Reason: runtime only. With the selection redone
//! in every LOO fold (the interval's selection factor) a dataset costs ~0.19 s of CPU
//! with the full defaults, more than half of it in linfa's elastic-net fits, against
//! ~0.08 s without them: within ~60 s the defaults allow ~300 datasets (clustered se of
//! the coverage ~0.005), these options 400 in ~35 s (se 0.0045). A penalised model won
//! only 0.7 % of the default fits. The full defaults were measured once with the same
//! code (docs/adhesion.md): coverage 0.9472.

use super::*;
use crate::adhesion::features::tests::loaded;
use crate::adhesion::illustrative::IllustrativeLaw;
use crate::adhesion::model::tests::{dataset, record, GRID};
use crate::process::stats::median;
use crate::process::summary_schema::WallOut;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Datasets (each with its own randomly drawn DEM design and its own noise).
const DATASETS: usize = 400;
/// New conditions per dataset at which coverage is checked.
const TEST_POINTS: usize = 25;

/// The known law: the one `bic illustrative-data` uses by default (5 MPa + 8 MPa/GPa x
/// mean peak stress, sd 1 MPa), over the shipped DEM's 0.9-2.4 GPa mean peak stress.
const LAW: IllustrativeLaw = IllustrativeLaw {
    intercept_mpa: 5.0,
    slope_mpa_per_gpa: 8.0,
    noise_sd_mpa: 1.0,
};

/// Standard normal deviate (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Standard normal CDF (erfc after Numerical Recipes' `erfcc`, |error| < 1.2e-7).
fn phi(x: f64) -> f64 {
    const C: [f64; 10] = [
        -1.265_512_23,
        1.000_023_68,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_203_98,
        1.488_515_87,
        -0.822_152_23,
        0.170_872_77,
    ];
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = C.iter().rev().fold(0.0, |acc, c| acc * t + c);
    let erfc = t * (-z * z + poly).exp();
    if x >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

/// Overwrite the top-surface statistics of a fixture summary (whose every statistic is
/// proportional to the mean peak stress, i.e. collinear) with independently varied values,
/// so that the 9 default candidate features are not nearly collinear. Mean peak stress in
/// 900-2400 MPa (the shipped DEM's range); the percentiles and the max are the mean times
/// a random ratio (correlated with the mean, as in real runs, but far from collinear);
/// the rest independent.
fn vary_top(t: &mut WallOut, rng: &mut ChaCha8Rng) {
    let mean = rng.gen_range(900.0..2400.0);
    t.stress_peak_mpa.mean = mean;
    t.stress_peak_mpa.p50 = mean * rng.gen_range(0.8..0.95);
    t.stress_peak_mpa.p90 = mean * rng.gen_range(1.2..2.8);
    t.stress_peak_mpa.p99 = mean * rng.gen_range(2.8..3.5);
    t.stress_peak_mpa.max = mean * rng.gen_range(3.5..10.0);
    t.top_impacts_per_s = Some(rng.gen_range(50.0..3000.0));
    t.ke_at_collision_rel_j_per_s = rng.gen_range(0.01..0.5);
    t.ke_at_collision_lab_j_per_s = rng.gen_range(0.01..0.5);
    for (k, lo, hi) in [
        ("1000", 0.3, 0.95),
        ("3000", 0.02, 0.3),
        ("6000", 0.0, 0.05),
    ] {
        t.fraction_peak_above_mpa
            .insert(k.to_string(), rng.gen_range(lo..hi));
    }
}

/// One summary per GRID condition (its d, balls and ff label the condition; the
/// statistics are drawn by [`vary_top`]).
fn design(rng: &mut ChaCha8Rng) -> Vec<LoadedSummary> {
    GRID.iter()
        .map(|&(d, n, ff, s)| {
            let mut x = loaded(d, n, ff, s, &format!("dem/d{d}_ff{ff}/summary.json"));
            vary_top(&mut x.summary.top, rng);
            x
        })
        .collect()
}

/// The law's mean adhesion (MPa) at a summary.
fn law_mean_mpa(s: &LoadedSummary) -> f64 {
    LAW.intercept_mpa + LAW.slope_mpa_per_gpa * s.summary.top.stress_peak_mpa.mean / 1000.0
}

fn candidates(sums: &[LoadedSummary]) -> Vec<Feature> {
    let mut v = Feature::DEFAULT_CANDIDATES.to_vec();
    v.extend(
        available_features(sums)
            .into_iter()
            .filter(|f| matches!(f, Feature::FractionAbove(_))),
    );
    v
}

/// Largest |r| between two candidate features over the design's rows, and the pair.
fn max_abs_correlation(sums: &[LoadedSummary]) -> (f64, String) {
    let fs = candidates(sums);
    let cols: Vec<Vec<f64>> = fs
        .iter()
        .map(|f| sums.iter().map(|s| f.value_si(s).unwrap()).collect())
        .collect();
    let mut worst = (0.0_f64, String::new());
    for a in 0..cols.len() {
        for b in a + 1..cols.len() {
            let (ma, mb) = (mean(&cols[a]), mean(&cols[b]));
            let (sa, sb) = (sample_sd(&cols[a]), sample_sd(&cols[b]));
            let cov: f64 = cols[a]
                .iter()
                .zip(&cols[b])
                .map(|(x, y)| (x - ma) * (y - mb))
                .sum::<f64>()
                / (cols[a].len() - 1) as f64;
            let r = (cov / (sa * sb)).abs();
            if r > worst.0 {
                worst = (r, format!("{} / {}", fs[a], fs[b]));
            }
        }
    }
    worst
}

#[derive(Default)]
struct Tally {
    datasets: usize,
    selected_right: usize,
    contains_right: usize,
    ols: usize,
    points: usize,
    covered_obs: usize,
    covered_mean: usize,
    expected_obs: f64,
    /// Per-dataset coverage of fresh observations (for the clustered standard error).
    per_dataset: Vec<f64>,
    /// Largest |r| between two candidate features over all designs, and the pair.
    worst_correlation: (f64, String),
    /// Per design, the largest |r| between two candidate features.
    design_max_correlation: Vec<f64>,
    /// Candidates the fits skipped as collinear or singular.
    skipped_collinear: usize,
}

fn run(datasets: usize, test_points: usize, seed: u64, opts: &FitOptions) -> Tally {
    let sd_pa = LAW.noise_sd_mpa * 1e6;
    let mut tally = Tally::default();
    for k in 0..datasets {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(k as u64));
        let sums = design(&mut rng);
        let r = max_abs_correlation(&sums);
        tally.design_max_correlation.push(r.0);
        if r.0 > tally.worst_correlation.0 {
            tally.worst_correlation = r;
        }
        let rows = GRID
            .iter()
            .zip(&sums)
            .enumerate()
            .map(|(i, (&(d, _, ff, _), s))| {
                record(
                    i + 1,
                    d,
                    ff,
                    law_mean_mpa(s) + LAW.noise_sd_mpa * normal(&mut rng),
                )
            })
            .collect();
        let m = fit(&[dataset(rows)], &sums, opts).unwrap();
        tally.datasets += 1;
        tally.skipped_collinear += m
            .candidates
            .iter()
            .filter(|c| {
                c.note
                    .as_ref()
                    .is_some_and(|n| n.contains("collinear") || n.contains("singular"))
            })
            .count();
        let fl = m.feature_list();
        tally.selected_right += usize::from(fl == [Feature::StressPeakMeanMpa]);
        tally.contains_right += usize::from(fl.contains(&Feature::StressPeakMeanMpa));
        tally.ols += usize::from(m.method == Method::Ols);
        let mut covered_here = 0;
        for _ in 0..test_points {
            // A new condition drawn like the training ones; its features as `predict`
            // would pass them (SI, every available feature).
            let mut s = loaded(5.0, 127, 0.19, 1000.0, "new");
            vary_top(&mut s.summary.top, &mut rng);
            let values: FeatureValues = available_features(std::slice::from_ref(&s))
                .into_iter()
                .map(|f| (f, f.value_si(&s).unwrap()))
                .collect();
            let (p, _) = m.predict_values(&values).unwrap();
            let mu = law_mean_mpa(&s) * 1e6;
            let obs = mu + sd_pa * normal(&mut rng);
            let inside = |v: f64| p.lower_si <= v && v <= p.upper_si;
            covered_here += usize::from(inside(obs));
            tally.covered_mean += usize::from(inside(mu));
            tally.expected_obs += phi((p.upper_si - mu) / sd_pa) - phi((p.lower_si - mu) / sd_pa);
        }
        tally.points += test_points;
        tally.covered_obs += covered_here;
        tally
            .per_dataset
            .push(covered_here as f64 / test_points as f64);
    }
    tally
}

#[test]
fn normal_cdf_helper() {
    assert!((phi(0.0) - 0.5).abs() < 1e-7);
    assert!((phi(1.959_963_985) - 0.975).abs() < 2e-7);
    assert!((phi(-1.0) - 0.158_655_254).abs() < 2e-7);
}

/// The test's options: the defaults without elastic net (runtime; see the module doc).
fn test_options() -> FitOptions {
    FitOptions {
        l1_ratios: vec![0.0],
        ..FitOptions::default()
    }
}

/// Run and print the measured numbers; returns the tally, the coverage of new
/// observations, its clustered se, the rate at which exactly the law's feature was
/// selected and the rate at which the selected set contained it.
fn run_and_report(datasets: usize, opts: &FitOptions, label: &str) -> (Tally, f64, f64, f64, f64) {
    let t0 = std::time::Instant::now();
    let t = run(datasets, TEST_POINTS, 20_000, opts);
    let n = t.points as f64;
    let cov = t.covered_obs as f64 / n;
    let se_binomial = (0.95 * 0.05 / n).sqrt();
    let se_cluster = sample_sd(&t.per_dataset) / (t.datasets as f64).sqrt();
    let sel = t.selected_right as f64 / t.datasets as f64;
    let contains = t.contains_right as f64 / t.datasets as f64;
    eprintln!(
        "recovery ({label}): {} datasets x {TEST_POINTS} points in {:.1} s; coverage of a new \
         observation {cov:.4} (binomial se {se_binomial:.4}, clustered se {se_cluster:.4}); \
         expected coverage given the intervals {:.4}; coverage of the law mean {:.4}; \
         selected exactly stress_peak_mean_mpa {sel:.3}, a set containing it {contains:.3}, \
         OLS winner {:.3}; largest |r| between candidates {:.3} ({}), median over designs \
         of the largest {:.3}; candidates skipped as collinear {}",
        t.datasets,
        t0.elapsed().as_secs_f64(),
        t.expected_obs / n,
        t.covered_mean as f64 / n,
        t.ols as f64 / t.datasets as f64,
        t.worst_correlation.0,
        t.worst_correlation.1,
        median(&t.design_max_correlation),
        t.skipped_collinear,
    );
    (t, cov, se_cluster, sel, contains)
}

/// DATASETS x TEST_POINTS new conditions. Binomial standard error at 95 %:
/// sqrt(0.95 * 0.05 / (DATASETS * TEST_POINTS)); but the checks of one dataset share its
/// fitted model, so the test computes the clustered standard error (sd of the per-dataset
/// coverage / sqrt(DATASETS)) and requires it below 0.006, i.e. the [0.93, 0.97] band is
/// at least +-3.3 standard errors wide around 0.95 (measured: 0.0045, +-4.4 se).
#[test]
fn fit_recovers_a_known_law_with_calibrated_intervals() {
    let (t, cov, se_cluster, sel, contains) =
        run_and_report(DATASETS, &test_options(), "test options");
    // Not nearly collinear: no design has two candidates with |r| >= 0.99 (the fit's
    // guard skips pairs above MAX_ABS_CORRELATION = 0.999), the typical design's largest
    // |r| is far lower, and no candidate of any fit was skipped as collinear.
    assert!(
        t.worst_correlation.0 < 0.99,
        "candidate features too collinear: |r| = {:?}",
        t.worst_correlation
    );
    assert!(median(&t.design_max_correlation) < 0.9);
    assert_eq!(t.skipped_collinear, 0);
    assert!(
        (0.93..=0.97).contains(&cov),
        "95 % prediction intervals covered {cov:.4} of new observations"
    );
    assert!(
        se_cluster < 0.006,
        "coverage estimate too noisy for the band: clustered se {se_cluster}"
    );
    // Measured: 0.757 exactly stress_peak_mean_mpa, 0.998 a set containing it (400
    // datasets; binomial se of the first 0.021). Asserted with a margin of ~5 se.
    assert!(
        sel >= 0.65,
        "the law's feature alone was selected in only {sel:.3} of datasets"
    );
    assert!(
        contains >= 0.95,
        "the law's feature was in the selected set in only {contains:.3} of datasets"
    );
}
