//! Unit tests of `model` (a separate file to keep model.rs small), plus fixtures shared
//! with the surface / predict tests.

use super::*;
use crate::adhesion::data::AdhesionRecord;
use crate::adhesion::features::tests::loaded;

/// The paper's cross: (d_mm, balls, ff, mean peak stress MPa). The d series is at
/// ff = 0.19, the ff series at d = 5 mm; the stress values are made up but shaped like
/// the paper (rising with d, falling with ff).
pub(crate) const GRID: [(f64, usize, f64, f64); 12] = [
    (1.0, 15921, 0.19, 2500.0),
    (2.0, 1990, 0.19, 3200.0),
    (3.0, 590, 0.19, 3800.0),
    (5.0, 127, 0.19, 4300.0),
    (7.0, 46, 0.19, 5600.0),
    (10.0, 16, 0.19, 6000.0),
    (25.0, 1, 0.19, 6100.0),
    (5.0, 62, 0.093, 5200.0),
    (5.0, 94, 0.14, 4800.0),
    (5.0, 187, 0.28, 3900.0),
    (5.0, 247, 0.37, 3500.0),
    (5.0, 295, 0.44, 3300.0),
];

pub(crate) fn grid_summaries() -> Vec<LoadedSummary> {
    GRID.iter()
        .map(|&(d, n, ff, s)| loaded(d, n, ff, s, &format!("dem/d{d}_ff{ff}/summary.json")))
        .collect()
}

pub(crate) fn record(line: usize, d_mm: f64, ff: f64, y_mpa: f64) -> AdhesionRecord {
    AdhesionRecord {
        line,
        d_m: d_mm * 1e-3,
        ff: Some(ff),
        balls: None,
        amplitude_m: 0.04,
        frequency_hz: 20.0,
        treatment_time_s: None,
        powder: "HAp".into(),
        substrate: "Ti".into(),
        value_si: y_mpa * 1e6,
        unit: AdhesionUnit::MPa,
        test_method: TestMethod::TensilePullOffIso13779_4,
        replicates: Some(3),
        spread_sd_si: None,
        source: "test".into(),
        is_illustrative: false,
    }
}

pub(crate) fn dataset(records: Vec<AdhesionRecord>) -> AdhesionData {
    AdhesionData {
        path: "adh.csv".into(),
        sha256: "ab".repeat(32),
        records,
    }
}

/// Known law: y = 8 MPa + 2.0 MPa/GPa * stress_mean + 0.0002 MPa s * top_impacts_per_s
/// (+ deterministic noise of amplitude `noise` MPa).
fn law_data(noise: f64) -> AdhesionData {
    dataset(
        GRID.iter()
            .enumerate()
            .map(|(i, &(d, n, ff, s))| {
                let impacts = 200.0 + n as f64; // fixture_json's top_impacts_per_s
                let y =
                    8.0 + 2.0 * s / 1000.0 + 0.0002 * impacts + noise * ((i as f64) * 2.3).sin();
                record(i + 1, d, ff, y)
            })
            .collect(),
    )
}

#[test]
fn ols_recovers_known_coefficients() {
    let opts = FitOptions {
        features: vec![Feature::StressPeakMeanMpa, Feature::TopImpactsPerS],
        alphas: vec![],
        ..FitOptions::default()
    };
    let m = fit(&[law_data(0.02)], &grid_summaries(), &opts).unwrap();
    assert_eq!(m.method, Method::Ols);
    assert_eq!(
        m.feature_list(),
        [Feature::StressPeakMeanMpa, Feature::TopImpactsPerS]
    );
    let c = &m.coefficients;
    // 2.0 MPa per GPa = 2e-3 Pa/Pa; 0.0002 MPa per (1/s) = 200 Pa s.
    assert!(
        (c[0].per_si_unit - 2.0e-3).abs() < 0.01 * 2.0e-3,
        "{}",
        c[0].per_si_unit
    );
    assert!(
        (c[1].per_si_unit - 200.0).abs() < 0.01 * 200.0,
        "{}",
        c[1].per_si_unit
    );
    assert!(
        (m.intercept_raw_si - 8.0e6).abs() < 0.05e6,
        "{}",
        m.intercept_raw_si
    );
    assert!(
        m.metrics.r2 > 0.999 && m.metrics.loo_rmse_si < 0.05e6,
        "{:?}",
        m.metrics
    );
    assert_eq!(
        m.coefficients[0].display,
        "0.002000 MPa per MPa".replace("0.002000", &format!("{:.6}", c[0].per_si_unit))
    );
    assert_eq!(m.interval.method, "ols_t");
    assert_eq!(m.interval.dof, 12 - 3);
    assert!(!m.data_is_illustrative);
    assert_eq!(m.dem.law, "hertz");
    assert_eq!(m.dem.summaries.len(), 12);
    // 2 singles + 1 pair, OLS only.
    assert_eq!(m.candidates.len(), 3);
}

#[test]
fn selection_picks_the_true_pair_and_close_coefficients() {
    let opts = FitOptions {
        features: vec![
            Feature::StressPeakMeanMpa,
            Feature::TopImpactsPerS,
            Feature::FractionAbove(6000),
        ],
        ..FitOptions::default()
    };
    let m = fit(&[law_data(0.02)], &grid_summaries(), &opts).unwrap();
    // 3 singles + 3 pairs, x (1 OLS + 3 ridge + 3 elastic net); one pair is collinear.
    assert_eq!(m.candidates.len(), 6 * 7);
    // fraction_above_6000 = stress / 20000 in the fixture: collinear with stress, so
    // either of the two may carry the stress term; impacts must be in.
    assert!(
        m.feature_list().contains(&Feature::TopImpactsPerS),
        "{:?}",
        m.feature_list()
    );
    assert_eq!(m.features.len(), 2);
    assert!(m.metrics.loo_rmse_si < 0.1e6, "{:?}", m.metrics);
    let imp = m
        .coefficients
        .iter()
        .find(|c| c.feature == Feature::TopImpactsPerS)
        .unwrap();
    assert!(
        (imp.per_si_unit - 200.0).abs() < 0.03 * 200.0,
        "{}",
        imp.per_si_unit
    );
}

#[test]
fn loo_metrics_on_four_hand_checked_points() {
    // x = mean peak stress 1000, 2000, 3000, 4000 MPa; y = 10, 12, 12, 14 MPa.
    // Full OLS: slope 1.2 MPa per 1000 MPa, fitted 10.2, 11.4, 12.6, 13.8; residuals
    // -0.2, 0.6, -0.6, 0.2; RSS 0.8; SS_tot 8 -> R^2 = 0.9.
    // Leverages h = 1/4 + (x - 2500)^2 / 5e6 = 0.7, 0.3, 0.3, 0.7; LOO residuals
    // e / (1 - h) = -2/3, 6/7, -6/7, 2/3 (e.g. without x = 1000 the fit through
    // (2000, 12), (3000, 12), (4000, 14) is 32/3 - ... giving 10.667 at 1000: 10 - 10.667).
    // PRESS = 8/9 + 72/49 = 1040/441; LOO RMSE = sqrt(260/441) = 0.767834 MPa.
    // 95 % interval at x = 2500: s^2 = 0.8 / 2 = 0.4, t(0.975, 2) = 4.302653,
    // half width = 4.302653 * sqrt(0.4 * (1 + 1/4)) = 4.302653 * 0.707107 = 3.042435 MPa.
    let sums: Vec<LoadedSummary> = [
        (1.0, 15921, 1000.0),
        (2.0, 1990, 2000.0),
        (3.0, 590, 3000.0),
        (5.0, 127, 4000.0),
    ]
    .iter()
    .map(|&(d, n, s)| loaded(d, n, 0.19, s, &format!("d{d}")))
    .collect();
    let data = dataset(vec![
        record(1, 1.0, 0.19, 10.0),
        record(2, 2.0, 0.19, 12.0),
        record(3, 3.0, 0.19, 12.0),
        record(4, 5.0, 0.19, 14.0),
    ]);
    let opts = FitOptions {
        features: vec![Feature::StressPeakMeanMpa],
        alphas: vec![],
        ..FitOptions::default()
    };
    let m = fit(&[data], &sums, &opts).unwrap();
    assert!(
        (m.metrics.loo_rmse_si - 0.767834e6).abs() < 1.0,
        "{}",
        m.metrics.loo_rmse_si
    );
    assert!((m.metrics.r2 - 0.9).abs() < 1e-9);
    assert!((m.metrics.loo_r2 - (1.0 - 1040.0 / 441.0 / 8.0)).abs() < 1e-9);
    assert!((m.coefficients[0].per_si_unit - 1.2e-3).abs() < 1e-12);
    let loo: Vec<f64> = m
        .training
        .iter()
        .map(|t| (t.y_si - t.loo_si) / 1e6)
        .collect();
    for (a, b) in loo
        .iter()
        .zip([-2.0 / 3.0, 6.0 / 7.0, -6.0 / 7.0, 2.0 / 3.0])
    {
        assert!((a - b).abs() < 1e-9, "{loo:?}");
    }
    let mut v = FeatureValues::new();
    v.insert(Feature::StressPeakMeanMpa, 2.5e9);
    let (p, w) = m.predict_values(&v).unwrap();
    assert!(w.is_empty());
    assert!((p.mean_si - 12e6).abs() < 1e-3);
    assert!(
        (p.upper_si - p.mean_si - 3.042435e6).abs() < 2.0,
        "{}",
        p.upper_si - p.mean_si
    );
    v.insert(Feature::StressPeakMeanMpa, 9e9);
    assert!(m.predict_values(&v).unwrap().1[0].contains("extrapolation"));
    // Three rows are too few for any candidate.
    let three = dataset(vec![
        record(1, 1.0, 0.19, 10.0),
        record(2, 2.0, 0.19, 12.0),
        record(3, 3.0, 0.19, 12.0),
    ]);
    let e = fit(&[three], &sums, &opts).unwrap_err().to_string();
    assert!(e.contains("needs at least 4 rows"), "{e}");
}

#[test]
fn ridge_closed_form_matches_linfa_elasticnet_and_shrinks() {
    let x: Vec<Vec<f64>> = GRID
        .iter()
        .map(|g| vec![g.3 * 1e6, 200.0 + g.1 as f64])
        .collect();
    let y: Vec<f64> = GRID
        .iter()
        .enumerate()
        .map(|(i, g)| 1e7 + 2e-3 * g.3 * 1e6 + 1e5 * (i as f64).cos())
        .collect();
    let ridge = fit_once(&x, &y, Method::Ridge { alpha: 0.1 }).unwrap();
    // linfa-elasticnet at l1_ratio = 0 minimises the same objective (run to its
    // iteration cap, as it never reports convergence there).
    let (_, _, z) = standardise(&x).unwrap();
    let m = linfa_elasticnet::ElasticNet::params()
        .penalty(0.1)
        .l1_ratio(0.0)
        .tolerance(1e-12)
        .max_iterations(20_000)
        .fit(&Dataset::new(z, Array1::from(y.clone())))
        .unwrap();
    for j in 0..2 {
        assert!(
            (ridge.coef[j] - m.hyperplane()[j]).abs() < 1e-6 * ridge.coef[j].abs(),
            "{j}: {} vs {}",
            ridge.coef[j],
            m.hyperplane()[j]
        );
    }
    assert!((ridge.intercept - m.intercept()).abs() < 1e-6);
    // One standardised feature: w_ridge = w_ols * c / (c + alpha), c = (n - 1) / n.
    let x1: Vec<Vec<f64>> = x.iter().map(|r| vec![r[0]]).collect();
    let ols = fit_once(&x1, &y, Method::Ols).unwrap();
    let r1 = fit_once(&x1, &y, Method::Ridge { alpha: 0.1 }).unwrap();
    let c = 11.0 / 12.0;
    assert!((r1.coef[0] - ols.coef[0] * c / (c + 0.1)).abs() < 1e-9 * ols.coef[0].abs());
}

#[test]
fn penalised_models_use_the_loo_spread_interval() {
    let opts = FitOptions {
        features: vec![Feature::StressPeakMeanMpa],
        alphas: vec![0.1],
        l1_ratios: vec![0.0],
        ..FitOptions::default()
    };
    let m = fit(&[law_data(0.3)], &grid_summaries(), &opts).unwrap();
    assert_eq!(m.candidates.len(), 2);
    let ridge = m
        .candidates
        .iter()
        .find(|c| c.method == Method::Ridge { alpha: 0.1 })
        .unwrap();
    assert!(ridge.loo_rmse_si.is_some());
    // Rebuild the artifact as if ridge had won, to check its interval recipe.
    let mut m = m;
    m.interval = IntervalSpec {
        method: "loo_residual_t".into(),
        level: 0.95,
        dof: 11,
        t_quantile: t_quantile(0.975, 11.0).unwrap(),
        scale_si: m.metrics.loo_rmse_si,
        xtx_inv: None,
        selection_factor: 1.0,
    };
    let mut v = FeatureValues::new();
    v.insert(Feature::StressPeakMeanMpa, 4.0e9);
    let (p, _) = m.predict_values(&v).unwrap();
    let half = p.upper_si - p.mean_si;
    assert!((half - t_quantile(0.975, 11.0).unwrap() * m.metrics.loo_rmse_si).abs() < 1e-6);
}

#[test]
fn unmatched_rows_and_mixed_laws_are_errors() {
    let mut d = law_data(0.0);
    d.records.push(record(13, 3.5, 0.19, 15.0));
    d.records.push(record(14, 5.0, 0.25, 15.0));
    let e = fit(&[d], &grid_summaries(), &FitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("2 adhesion row(s) match no DEM summary"), "{e}");
    assert!(
        e.contains("adh.csv:13: d = 3.5 mm") && e.contains("adh.csv:14"),
        "{e}"
    );
    assert!(e.contains("nearest DEM point"), "{e}");
    let mut sums = grid_summaries();
    sums[3].summary.condition.law = crate::dem::LawKind::Linear;
    let e = fit(&[law_data(0.0)], &sums, &FitOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("mix contact laws"), "{e}");
}

#[test]
fn artifact_round_trips_with_stable_id() {
    let dir = tempfile::tempdir().unwrap();
    let dem = dir.path().join("dem");
    for &(d, n, ff, s) in &GRID {
        let p = dem.join(format!("d{d}_ff{ff}"));
        std::fs::create_dir_all(&p).unwrap();
        std::fs::write(
            p.join("summary.json"),
            crate::adhesion::summary::tests::fixture_json(d, n, ff, s),
        )
        .unwrap();
    }
    let csv = dir.path().join("adh.csv");
    let mut d = law_data(0.1);
    d.records.iter_mut().for_each(|r| r.is_illustrative = true);
    crate::adhesion::data::write_adhesion_csv(&csv, &d.records, "test data").unwrap();
    let out = dir.path().join("models").join("adhesion.json");
    let m = fit_to_file(
        &[csv],
        std::slice::from_ref(&dem),
        &out,
        &FitOptions::default(),
    )
    .unwrap();
    assert!(m.data_is_illustrative);
    assert_eq!(m.data_files[0].rows, 12);
    let back: AdhesionModel = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(back, m);
    assert_eq!(back.id(), m.id());
    let text = m.to_string();
    let banner = format!("*** {} ***", crate::adhesion::ILLUSTRATIVE_BANNER);
    assert!(
        text.starts_with(&banner) && text.ends_with(&banner),
        "{text}"
    );
    assert!(text.contains(CIRCULAR_FIT_NOTE), "{text}");
    let mut measured = m.clone();
    measured.data_is_illustrative = false;
    let text = measured.to_string();
    assert!(
        !text.contains("ILLUSTRATIVE") && !text.contains("CIRCULAR"),
        "{text}"
    );
}
