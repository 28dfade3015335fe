//! `bic predict` / `bic recommend` on the shipped models (models/*.json, fitted to the
//! committed DEM summaries and the illustrative adhesion data), and the built-in copies.

use bic::adhesion::predict::{paper_condition, RecommendOptions};
use bic::adhesion::{
    load_model, load_models, load_surface, predict, predict_from_summary, recommend,
};
use bic::process::condition::Amount;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn built_in_models_are_the_shipped_files() {
    let (m, s, _) = load_models(None).unwrap();
    assert_eq!(m, load_model(&root().join("models/adhesion.json")).unwrap());
    assert_eq!(
        s,
        load_surface(&root().join("models/dem_surface.json")).unwrap()
    );
}

#[test]
fn predict_on_shipped_models() {
    let (m, s, _) = load_models(None).unwrap();
    let ix = s.index().unwrap();
    assert!(
        m.data_is_illustrative,
        "the shipped data are illustrative and must say so"
    );
    let c = paper_condition(0.005, Amount::FillFraction(0.19)).unwrap();
    let p = predict(&c, &m, &ix).unwrap();
    assert_eq!(p.condition.balls, 127);
    assert!(p.data_is_illustrative);
    let a = p.adhesion_mpa.as_ref().expect("tensile model gives MPa");
    assert!(
        a.mean.is_finite() && a.lower_mpa < a.mean && a.mean < a.upper_mpa,
        "{a:?}"
    );
    assert_eq!(p.passes_iso_13779_15mpa, Some(a.mean >= 15.0));
    let text = format!("{p}");
    assert!(text.contains(bic::adhesion::ILLUSTRATIVE_BANNER));
    let v = serde_json::to_value(&p).unwrap();
    for k in [
        "condition",
        "dem",
        "adhesion_mpa",
        "interval_parts",
        "passes_iso_13779_15mpa",
        "data_is_illustrative",
        "model",
    ] {
        assert!(!v[k].is_null(), "{k}");
    }
    // Below the smallest simulated d: refused, pointing at --simulate.
    let c = paper_condition(0.0005, Amount::FillFraction(0.19)).unwrap();
    let e = predict(&c, &m, &ix).unwrap_err().to_string();
    assert!(e.contains("--simulate"), "{e}");
}

/// At a DEM node (5 mm, 188 balls: three seeds of the decision design) the surrogate
/// smooths the node's seed means: the model's feature lies within its own 95 % interval
/// of the committed seeds' mean, its sd is within 4x the seed standard error (the
/// comonotone draws of the stress distribution are conservative: docs/surrogate.md §1),
/// and between nodes (4 mm, ff 0.25) the sd is larger than at the node.
#[test]
fn surface_prediction_at_a_node_holds_the_seed_means() {
    let (m, s, _) = load_models(None).unwrap();
    let sums =
        bic::adhesion::load_summaries_in(root(), &bic::adhesion::default_dem_dirs()).unwrap();
    let node: Vec<_> = sums
        .iter()
        .filter(|x| x.path.to_string_lossy().contains("/d5_n188_s"))
        .collect();
    assert_eq!(node.len(), 3, "three seeds of 5 mm / 188 are shipped");
    let ix = s.index().unwrap();
    let c = paper_condition(5e-3, Amount::Balls(188)).unwrap();
    let at = predict(&c, &m, &ix).unwrap();
    assert_eq!(at.dem.at_node, Some(true));
    let between = predict(
        &paper_condition(4e-3, Amount::FillFraction(0.25)).unwrap(),
        &m,
        &ix,
    )
    .unwrap();
    for f in m.features.iter().map(|d| d.name) {
        let v: Vec<f64> = node.iter().map(|x| f.value_si(x).unwrap()).collect();
        let mean = f.si_to_key(v.iter().sum::<f64>() / 3.0);
        let sd_seeds = {
            let mk = v.iter().map(|x| f.si_to_key(*x)).collect::<Vec<_>>();
            let mm = mk.iter().sum::<f64>() / 3.0;
            (mk.iter().map(|x| (x - mm).powi(2)).sum::<f64>() / 2.0).sqrt() / 3f64.sqrt()
        };
        let u = &at.features[&f.name()];
        let sd = (u.seed_se.powi(2) + u.interpolation_sd.powi(2)).sqrt();
        assert!(
            (u.value - mean).abs() <= 1.96 * sd,
            "{f}: {} vs seeds {mean} (sd {sd})",
            u.value
        );
        assert!(
            sd <= 4.0 * sd_seeds.max(1e-12),
            "{f}: sd {sd} vs seed se {sd_seeds}"
        );
        let b = &between.features[&f.name()];
        let sd_b = (b.seed_se.powi(2) + b.interpolation_sd.powi(2)).sqrt();
        assert!(
            sd_b > sd,
            "{f}: sd between nodes {sd_b} <= at the node {sd}"
        );
    }
    // And one summary alone is one seed, not the node.
    let one = predict_from_summary(&node[0].summary, None, &m).unwrap();
    assert!(one.adhesion_mpa.unwrap().mean.is_finite());
}

/// The shipped recommendation never ranks a condition that does not fit the chamber
/// (the old separable surface ranked 2 x 25 mm first), and ranks by the lower bound
/// within the conditions inside the training range and within the extrapolations
/// (which come after).
#[test]
fn recommend_on_shipped_models_is_feasible() {
    let (m, s, _) = load_models(None).unwrap();
    let r = recommend(&m, &s.index().unwrap(), &RecommendOptions::default()).unwrap();
    assert!(r.data_is_illustrative);
    assert!(!r.ranked.is_empty());
    let mut last = (false, f64::INFINITY);
    for x in &r.ranked {
        assert!(x.prediction.feasibility.is_feasible());
        let (ex, lo) = (x.prediction.extrapolation, x.prediction.bounds().0);
        if ex == last.0 {
            assert!(lo <= last.1 + 1e-9, "ranked by lower bound");
        } else {
            assert!(
                ex,
                "an extrapolation ranked above a condition inside the range"
            );
        }
        last = (ex, lo);
    }
}

/// Every condition `recommend` evaluates (ranked or excluded) prints quantiles and
/// exceedance fractions of one monotone distribution: p50 <= p90 <= p99 <= max, the
/// fractions fall with the threshold, and a quantile below a threshold X goes with a
/// fraction above X no larger than the quantile's tail (and the reverse), to 1e-9.
#[test]
fn every_evaluated_condition_has_one_distribution() {
    let (m, s, _) = load_models(None).unwrap();
    let ix = s.index().unwrap();
    let r = recommend(&m, &ix, &RecommendOptions::default()).unwrap();
    let mut preds: Vec<_> = r.ranked.iter().map(|x| x.prediction.clone()).collect();
    for e in &r.excluded {
        let c = paper_condition(e.condition.d_mm * 1e-3, Amount::Balls(e.condition.balls)).unwrap();
        preds.push(predict(&c, &m, &ix).unwrap());
    }
    assert_eq!(preds.len(), r.evaluated);
    assert!(preds.len() > 400, "{} conditions", preds.len());
    for p in &preds {
        let st = &p.dem.stats;
        let q = |k: &str| st[k];
        let id = format!("{} mm x {}", p.condition.d_mm, p.condition.balls);
        let chain = [
            q("stress_peak_p50_mpa"),
            q("stress_peak_p90_mpa"),
            q("stress_peak_p99_mpa"),
            q("stress_peak_max_mpa"),
        ];
        assert!(
            chain.windows(2).all(|w| w[0] <= w[1] * (1.0 + 1e-12)),
            "{id}: {chain:?}"
        );
        let mut fr: Vec<(u32, f64)> = st
            .iter()
            .filter_map(|(k, v)| Some((k.strip_prefix("fraction_above_")?.parse().ok()?, *v)))
            .collect();
        fr.sort_by_key(|x| x.0);
        assert!(fr.len() >= 2, "{id}");
        assert!(
            fr.windows(2).all(|w| w[1].1 <= w[0].1 + 1e-12),
            "{id}: {fr:?}"
        );
        for (x, f) in &fr {
            for (pk, tail) in [("p50", 0.5), ("p90", 0.1), ("p99", 0.01)] {
                let qv = q(&format!("stress_peak_{pk}_mpa"));
                if qv < *x as f64 * (1.0 - 1e-9) {
                    assert!(
                        *f <= tail + 1e-9,
                        "{id}: {pk} = {qv} MPa < {x} MPa but {f} above it"
                    );
                }
                if qv > *x as f64 * (1.0 + 1e-9) {
                    assert!(
                        *f >= tail - 1e-9,
                        "{id}: {pk} = {qv} MPa > {x} MPa but only {f} above it"
                    );
                }
            }
        }
    }
}

/// The surrogate's leave-one-out calibration, recomputed from the committed design: the
/// shipped table is what the design gives, and no headline statistic's 95 % interval
/// holds fewer than 85 % of the held-out node means (docs/surrogate.md §1).
#[test]
fn surrogate_calibration_holds_on_the_design() {
    let (_, shipped, _) = load_models(None).unwrap();
    let sums =
        bic::adhesion::load_summaries_in(root(), &bic::adhesion::default_dem_dirs()).unwrap();
    let rebuilt = bic::adhesion::build_surface(&sums).unwrap();
    assert_eq!(rebuilt.surrogate_loo, shipped.surrogate_loo);
    use bic::adhesion::Feature as F;
    for f in [
        F::StressPeakMeanMpa,
        F::StressPeakP50Mpa,
        F::StressPeakP90Mpa,
        F::StressPeakP99Mpa,
        F::FractionAbove(1000),
        F::TopImpactsPerS,
        F::KeRelJPerS,
        F::KeLabJPerS,
        F::UniformityCv,
        F::CoverageTimeS,
    ] {
        let c = &rebuilt.surrogate_loo[&f];
        assert!(c.nodes >= 10, "{f}: {} nodes", c.nodes);
        assert!(c.coverage >= 0.85, "{f}: {}/{} inside", c.inside, c.nodes);
    }
}

/// Coverage first: on the shipped design the conditions that never cover 95 % of the
/// disc at 1,000 MPa (the illustrative law's old favourites 10 x 8, 15 x 2, 20 x 1) are
/// excluded with their reason, a short treatment time excludes slow ones as `too_slow`,
/// extrapolations rank after every condition inside the training range, and
/// `--rank-by coverage-time` orders by coverage time.
#[test]
fn recommend_excludes_what_cannot_cover_and_orders_as_asked() {
    use bic::adhesion::predict::RankBy;
    let (m, s, _) = load_models(None).unwrap();
    let ix = s.index().unwrap();
    let r = recommend(&m, &ix, &RecommendOptions::default()).unwrap();
    for (d, n) in [(10.0, 8), (15.0, 2), (20.0, 1)] {
        let e = r
            .excluded
            .iter()
            .find(|e| e.condition.d_mm == d && e.condition.balls == n)
            .unwrap_or_else(|| panic!("{d} mm x {n} not excluded"));
        assert_eq!(e.code, "never_covers", "{}", e.reason);
        assert!(e.reason.contains("never covers 95 %"), "{}", e.reason);
    }
    for x in &r.ranked {
        let c = x.prediction.coverage_time_s.unwrap();
        assert!(
            c.value.unwrap() <= r.treatment_s,
            "{:?}",
            x.prediction.condition
        );
        assert!(c.lower.unwrap() <= c.value.unwrap() && c.value.unwrap() <= c.upper.unwrap());
    }
    let first_out = r.ranked.iter().position(|x| x.prediction.extrapolation);
    if let Some(k) = first_out {
        assert!(r.ranked[k..].iter().all(|x| x.prediction.extrapolation));
    }
    assert!(r.ranked.len() + r.excluded.len() == r.evaluated);
    let quick = RecommendOptions {
        treatment_s: 30.0,
        ..Default::default()
    };
    let q = recommend(&m, &ix, &quick).unwrap();
    assert!(q.excluded.iter().any(|e| e.code == "too_slow"));
    assert!(q.ranked.len() < r.ranked.len());
    let cov = RecommendOptions {
        rank_by: RankBy::CoverageTime,
        ..Default::default()
    };
    let c = recommend(&m, &ix, &cov).unwrap();
    let t: Vec<f64> = c
        .ranked
        .iter()
        .map(|x| x.prediction.coverage_time_s.unwrap().value.unwrap())
        .collect();
    assert!(t.windows(2).all(|w| w[0] <= w[1]));
    let dup = RecommendOptions {
        sizes_m: vec![5e-3, 5e-3],
        ..Default::default()
    };
    let one = RecommendOptions {
        sizes_m: vec![5e-3],
        ..Default::default()
    };
    assert_eq!(
        recommend(&m, &ix, &dup).unwrap().evaluated,
        recommend(&m, &ix, &one).unwrap().evaluated
    );
}

/// Each shipped node left out in turn: the surface without it (surrogate refitted), in
/// parallel. Shared by the two combined-interval tests below.
fn leave_one_out_surfaces(shipped: &bic::adhesion::DemSurface) -> Vec<bic::adhesion::DemSurface> {
    use bic::adhesion::surface::fit_surrogate;
    use rayon::prelude::*;
    let features: Vec<_> = shipped.loo.keys().copied().collect();
    (0..shipped.nodes.len())
        .into_par_iter()
        .map(|i| {
            let mut s = shipped.clone();
            s.nodes.remove(i);
            s.surrogate = fit_surrogate(&s.bounds, &s.nodes, &features);
            s
        })
        .collect()
}

/// The illustrative data's generating law (the header of
/// data/adhesion/illustrative_hap_ti.csv): 5 + 8 x mean peak stress in GPa, sd 1 MPa.
fn generating_law() -> bic::adhesion::IllustrativeLaw {
    let header =
        std::fs::read_to_string(root().join("data/adhesion/illustrative_hap_ti.csv")).unwrap();
    assert!(
        header.contains("adhesion_MPa = 5 + 8 * stress_peak_mean_GPa + N(0, 1 MPa)"),
        "the law changed: update this test"
    );
    bic::adhesion::IllustrativeLaw {
        intercept_mpa: 5.0,
        slope_mpa_per_gpa: 8.0,
        noise_sd_mpa: 1.0,
    }
}

/// The combined adhesion interval (regression + DEM surrogate) on the real design, in
/// two checks that leave each node out of the surrogate:
/// 1. Shipped model: the generating law at the node's own mean peak stress lies inside
///    the predicted 95 % interval at >= 85 % of the nodes inside the design.
/// 2. Recovery (the regression's recovery test, `adhesion::model::recovery_tests`, extended to
///    the combined interval): the nodes are split into two alternating halves; adhesion
///    is drawn from the known law + N(0, 1) at one half, the regression fitted as `bic
///    fit` does it, and at each node of the other half (surrogate refitted without it)
///    a fresh observation of the law must fall inside the 95 % interval at >= 85 % of
///    10 draws x 2 halves. The right feature must be selected in most fits.
///
/// docs/surrogate.md §1 gives the measured shares.
#[test]
fn combined_interval_recovers_a_known_law_at_held_out_nodes() {
    use bic::adhesion::{
        illustrative::illustrative_dataset_with, AdhesionData, Feature, FitOptions,
    };
    use rand::{Rng, SeedableRng};
    let (m, shipped, _) = load_models(None).unwrap();
    let law = generating_law();
    let law_mpa = |mean_pa: f64| law.intercept_mpa + law.slope_mpa_per_gpa * mean_pa / 1e9;
    let loo = leave_one_out_surfaces(&shipped);
    // loo[i] leaves node i out.
    let indices: Vec<_> = loo.iter().map(|s| s.index().unwrap()).collect();
    let predict_at = |i: usize, model: &bic::adhesion::AdhesionModel| {
        let n = &shipped.nodes[i];
        let c = paper_condition(n.d_m, Amount::Balls(n.balls)).ok()?;
        predict(&c, model, &indices[i]).ok()?.adhesion_mpa
    };
    // 1. The shipped model against the law.
    let (mut inside, mut total) = (0, 0);
    for i in 0..shipped.nodes.len() {
        let Some(a) = predict_at(i, &m) else { continue };
        let truth = law_mpa(shipped.nodes[i].values_si[&Feature::StressPeakMeanMpa]);
        total += 1;
        inside += usize::from(a.lower_mpa <= truth && truth <= a.upper_mpa);
    }
    eprintln!("generating law inside the combined interval at {inside} of {total} held-out nodes");
    assert!(total >= 20, "{total} nodes");
    assert!(inside as f64 >= 0.85 * total as f64, "{inside} / {total}");
    // 2. Recovery from data drawn from the law at the other half.
    let sums =
        bic::adhesion::load_summaries_in(root(), &bic::adhesion::default_dem_dirs()).unwrap();
    let of_node = |i: usize| -> Vec<_> {
        let n = &shipped.nodes[i];
        sums.iter()
            .filter(|s| n.summaries.iter().any(|r| s.path.ends_with(&r.path)))
            .cloned()
            .collect()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    let (mut inside, mut total, mut right, mut fits) = (0, 0, 0, 0);
    for draw in 0..10u64 {
        for half in 0..2 {
            let train: Vec<_> = (0..shipped.nodes.len())
                .filter(|i| i % 2 == half)
                .flat_map(of_node)
                .collect();
            let records =
                illustrative_dataset_with(&train, 100 * draw + half as u64, &law).unwrap();
            let data = AdhesionData {
                path: "recovery.csv".into(),
                sha256: String::new(),
                records,
            };
            let model = bic::adhesion::fit(&[data], &sums, &FitOptions::default()).unwrap();
            fits += 1;
            right += usize::from(
                model.features.len() == 1 && model.features[0].name == Feature::StressPeakMeanMpa,
            );
            for i in (0..shipped.nodes.len()).filter(|i| i % 2 != half) {
                let Some(a) = predict_at(i, &model) else {
                    continue;
                };
                let u1: f64 = 1.0 - rng.gen::<f64>();
                let u2: f64 = rng.gen::<f64>();
                let z = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                let mean_pa = shipped.nodes[i].values_si[&Feature::StressPeakMeanMpa];
                let y = law_mpa(mean_pa) + law.noise_sd_mpa * z;
                total += 1;
                inside += usize::from(a.lower_mpa <= y && y <= a.upper_mpa);
            }
        }
    }
    eprintln!(
        "recovery: {inside} of {total} fresh observations inside the combined interval; mean peak stress selected in {right} of {fits} fits"
    );
    assert!(total >= 200, "{total} checks");
    assert!(inside as f64 >= 0.85 * total as f64, "{inside} / {total}");
    assert!(
        right * 2 > fits,
        "{right} of {fits} fits chose the law's feature"
    );
}

/// Another coverage definition (`recommend --coverage-k/--coverage-share`), recomputed
/// from the substrate maps' per-bin rates the surface keeps: at the design's own
/// definition it reproduces every seed's summary to 1e-9; k = 3 takes longer than k = 1
/// at every node; the refitted coverage-time GP's leave-one-out holds >= 85 %; the
/// recommendation then checks the new definition; and what the maps cannot answer (another
/// stress threshold, k = 0, a share outside (0, 1), NaN) is refused naming the flag.
#[test]
fn coverage_at_another_definition_comes_from_the_maps() {
    use bic::adhesion::predict::check_coverage_definition;
    use bic::adhesion::Feature as F;
    let (m, s, _) = load_models(None).unwrap();
    let def = s.coverage.unwrap();
    let same = s.with_coverage(def.k_impacts, def.area_share).unwrap();
    let mut compared = 0;
    for (a, b) in s.nodes.iter().zip(&same.surface.nodes) {
        assert!(!a.coverage_rates_per_s.is_empty(), "{}", a.label());
        match (
            a.values_si.get(&F::CoverageTimeS),
            b.values_si.get(&F::CoverageTimeS),
        ) {
            (Some(x), Some(y)) => {
                assert!((x - y).abs() <= 1e-9 * x, "{}: {x} vs {y}", a.label());
                compared += 1;
            }
            (None, None) => {}
            other => panic!("{}: {other:?}", a.label()),
        }
    }
    assert!(compared >= 10, "{compared} nodes cover");
    let k3 = s.with_coverage(3, def.area_share).unwrap();
    for (a, b) in s.nodes.iter().zip(&k3.surface.nodes) {
        if let (Some(x), Some(y)) = (
            a.values_si.get(&F::CoverageTimeS),
            b.values_si.get(&F::CoverageTimeS),
        ) {
            assert!(y > x, "{}: k = 3 {y} s, k = 1 {x} s", a.label());
        }
    }
    for (k, share) in [(3, def.area_share), (1, 0.9), (5, 0.99)] {
        let r = s.with_coverage(k, share).unwrap();
        let c = r.calibration.clone().unwrap();
        eprintln!("k = {k}, share {share}: {}", r.note());
        assert!(
            c.nodes >= 10 && c.coverage >= 0.85,
            "k {k} share {share}: {c:?}"
        );
        let ix = r.surface.index().unwrap();
        let rec = recommend(&m, &ix, &RecommendOptions::default()).unwrap();
        for x in &rec.ranked {
            let t = x.prediction.coverage_time_s.unwrap().value.unwrap();
            assert!(t <= rec.treatment_s, "{:?}", x.prediction.condition);
        }
    }
    assert_eq!(
        check_coverage_definition(&s, None, None, None).unwrap(),
        None
    );
    assert_eq!(
        check_coverage_definition(&s, Some(0.9), Some(3), None).unwrap(),
        Some((3, 0.9))
    );
    for (share, k, stress, flag) in [
        (None, None, Some(800.0), "--coverage-stress-mpa"),
        (None, None, Some(f64::NAN), "--coverage-stress-mpa"),
    ] {
        let e = check_coverage_definition(&s, share, k, stress)
            .unwrap_err()
            .to_string();
        assert!(e.contains(flag) && e.contains("allowed"), "{e}");
    }
    for (k, share, flag) in [
        (0, 0.95, "--coverage-k"),
        (1, 1.5, "--coverage-share"),
        (1, f64::NAN, "--coverage-share"),
        (1, 0.0, "--coverage-share"),
    ] {
        let e = s.with_coverage(k, share).unwrap_err().to_string();
        assert!(e.contains(flag) && e.contains("allowed"), "{e}");
    }
}
