//! `bic predict` / `bic recommend` on the shipped models (models/*.json, fitted to the
//! committed DEM summaries and the illustrative adhesion data), and the built-in copies.

use bic::adhesion::predict::{paper_condition, RecommendOptions};
use bic::adhesion::{
    load_model, load_models, load_summaries, load_surface, predict, predict_from_summary, recommend,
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
    let sums = load_summaries(&root().join("data/dem/design/hertz")).unwrap();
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
    let sums = load_summaries(&root().join("data/dem/design/hertz")).unwrap();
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

/// The combined adhesion interval against the illustrative data's generating law,
/// which is known exactly (5 + 8 x mean peak stress in GPa, the header of
/// data/adhesion/illustrative_hap_ti.csv): each design node inside the hull of the others
/// is left out, the surrogate refitted without it, and the law at the node's own mean
/// peak stress must lie inside the predicted 95 % interval at >= 85 % of the nodes
/// (docs/surrogate.md §1 gives the measured share).
#[test]
fn combined_interval_covers_the_generating_law_leaving_nodes_out() {
    use bic::adhesion::surface::fit_surrogate;
    let (m, shipped, _) = load_models(None).unwrap();
    let header =
        std::fs::read_to_string(root().join("data/adhesion/illustrative_hap_ti.csv")).unwrap();
    assert!(
        header.contains("adhesion_MPa = 5 + 8 * stress_peak_mean_GPa"),
        "the law changed: update this test"
    );
    let law = |mean_pa: f64| 5.0 + 8.0 * mean_pa / 1e9;
    let features: Vec<_> = shipped.loo.keys().copied().collect();
    let (mut inside, mut total) = (0, 0);
    for i in 0..shipped.nodes.len() {
        let mut s = shipped.clone();
        let n = s.nodes.remove(i);
        s.surrogate = fit_surrogate(&s.bounds, &s.nodes, &features);
        let ix = s.index().unwrap();
        let Ok(c) = paper_condition(n.d_m, Amount::Balls(n.balls)) else {
            continue;
        };
        let Ok(p) = predict(&c, &m, &ix) else {
            continue;
        };
        let a = p.adhesion_mpa.unwrap();
        let truth = law(n.values_si[&bic::adhesion::Feature::StressPeakMeanMpa]);
        total += 1;
        inside += usize::from(a.lower_mpa <= truth && truth <= a.upper_mpa);
    }
    eprintln!("generating law inside the combined interval at {inside} of {total} held-out nodes");
    assert!(total >= 20, "{total} nodes");
    assert!(inside as f64 >= 0.85 * total as f64, "{inside} / {total}");
}
