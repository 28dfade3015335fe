//! Unit tests of `predict`.

use super::*;
use crate::adhesion::data::{AdhesionData, TestMethod};
use crate::adhesion::features::tests::loaded;
use crate::adhesion::illustrative::illustrative_dataset;
use crate::adhesion::model::tests::{grid_summaries, GRID};
use crate::adhesion::model::{fit, FitOptions};
use crate::adhesion::surface::build_surface;

fn setup(illustrative: bool) -> (AdhesionModel, DemSurface) {
    let sums = grid_summaries();
    let mut rows = illustrative_dataset(&sums, 3).unwrap();
    rows.iter_mut().enumerate().for_each(|(i, r)| {
        r.line = i + 10;
        r.is_illustrative = illustrative;
    });
    let data = AdhesionData {
        path: "adh.csv".into(),
        sha256: "cd".repeat(32),
        records: rows,
    };
    let opts = FitOptions {
        max_features: 1,
        ..FitOptions::default()
    };
    let m = fit(&[data], &sums, &opts).unwrap();
    let s = build_surface(&sums).unwrap();
    (m, s)
}

fn cond(d_mm: f64, amount: Amount) -> Condition {
    Condition::paper(d_mm * 1e-3, amount).unwrap()
}

#[test]
fn predict_at_a_node_uses_it_and_design_keys() {
    let (m, s) = setup(true);
    let ix = s.index().unwrap();
    let p = predict(&cond(5.0, Amount::FillFraction(0.19)), &m, &ix).unwrap();
    assert_eq!(p.condition.balls, 127);
    assert_eq!(p.dem.source, "surface");
    assert_eq!(p.dem.at_node, Some(true));
    assert_eq!(p.dem.stats["stress_peak_mean_mpa"], 4300.0);
    let a = p.adhesion_mpa.as_ref().unwrap();
    let node = s.node_at(5e-3, 127).unwrap();
    let (pp, _) = m.predict_values(&s.nodes[node].values_si).unwrap();
    assert!((a.mean - pp.mean_si / 1e6).abs() < 1e-12);
    // One seed everywhere, at a node: only the regression part is left, and it says so.
    let ip = &p.interval_parts;
    assert!((ip.regression_half_width - (pp.upper_si - pp.mean_si) / 1e6).abs() < 1e-9);
    assert_eq!(ip.seed_half_width, 0.0);
    assert_eq!(ip.interpolation_half_width, 0.0);
    assert!((ip.combined_half_width - ip.regression_half_width).abs() < 1e-12);
    assert!(p
        .warnings
        .iter()
        .any(|w| w.contains("seed spread is unknown")));
    assert!(a.lower_mpa < a.mean && a.mean < a.upper_mpa);
    assert_eq!(p.passes_iso_13779_15mpa, Some(a.mean >= 15.0));
    assert_eq!(
        p.lower_bound_passes_iso_13779_15mpa,
        Some(a.lower_mpa >= 15.0)
    );
    assert!(p.data_is_illustrative);
    assert_eq!(p.model, m.id());
    let j = serde_json::to_value(&p).unwrap();
    for k in [
        "condition",
        "feasibility",
        "dem",
        "features",
        "adhesion_mpa",
        "interval_parts",
        "passes_iso_13779_15mpa",
        "data_is_illustrative",
        "model",
    ] {
        assert!(j.get(k).is_some(), "missing key {k}");
    }
    for k in ["mean", "lower_mpa", "upper_mpa", "interval"] {
        assert!(
            j["adhesion_mpa"].get(k).is_some(),
            "missing adhesion_mpa.{k}"
        );
    }
    for k in [
        "d_mm",
        "balls",
        "mass_g",
        "ff",
        "ff_convention",
        "amplitude_m",
        "frequency_hz",
        "law",
        "area_definition",
    ] {
        assert!(j["condition"].get(k).is_some(), "missing condition.{k}");
    }
    let f = m.features[0].name.name();
    assert!(j["features"][&f]["value"].is_number(), "{}", j["features"]);
    let text = p.to_string();
    assert!(
        text.starts_with("*** ILLUSTRATIVE DATA — not measured"),
        "{text}"
    );
    assert!(
        text.trim_end()
            .ends_with("ILLUSTRATIVE DATA — not measured ***"),
        "{text}"
    );
    assert!(
        text.contains("half-widths: regression") && text.contains(&f),
        "{text}"
    );
    let (m2, s2) = setup(false);
    let t2 = predict(
        &cond(5.0, Amount::FillFraction(0.19)),
        &m2,
        &s2.index().unwrap(),
    )
    .unwrap()
    .to_string();
    assert!(!t2.contains("ILLUSTRATIVE"), "{t2}");
}

#[test]
fn count_mass_and_ff_name_the_same_condition() {
    let (m, s) = setup(true);
    let ix = s.index().unwrap();
    let by_ff = predict(&cond(5.0, Amount::FillFraction(0.19)), &m, &ix).unwrap();
    let by_n = predict(&cond(5.0, Amount::Balls(127)), &m, &ix).unwrap();
    let by_m = predict(
        &cond(5.0, Amount::MassKg(by_n.condition.mass_g * 1e-3)),
        &m,
        &ix,
    )
    .unwrap();
    assert_eq!(by_ff, by_n);
    assert_eq!(by_n, by_m);
}

#[test]
fn between_nodes_the_interval_grows_by_the_interpolation_error() {
    let (m, s) = setup(true);
    let ix = s.index().unwrap();
    let p = predict(&cond(4.0, Amount::FillFraction(0.25)), &m, &ix).unwrap();
    assert_eq!(p.dem.at_node, Some(false));
    assert!(p.dem.nodes.len() >= 2);
    let ip = &p.interval_parts;
    assert!(ip.interpolation_half_width > 0.0, "{ip:?}");
    let q = ip.regression_half_width.powi(2)
        + ip.seed_half_width.powi(2)
        + ip.interpolation_half_width.powi(2);
    assert!((ip.combined_half_width - q.sqrt()).abs() < 1e-9);
    let (lo, mean, up) = p.bounds();
    assert!((mean - lo - ip.combined_half_width).abs() < 1e-9);
    assert!((up - mean - ip.combined_half_width).abs() < 1e-9);
    assert!(p.warnings.iter().any(|w| w.contains("interpolated")));
}

#[test]
fn infeasible_outside_and_mismatched_conditions_are_refused() {
    let (m, mut s) = setup(true);
    let ix = s.index().unwrap();
    // Two 25 mm balls cannot be placed in the 40 x 40 mm chamber.
    let e = predict(&cond(25.0, Amount::Balls(2)), &m, &ix)
        .unwrap_err()
        .to_string();
    assert!(e.contains("mm"), "{e}");
    // Outside the hull of the cross (large d at large ff).
    let e = predict(&cond(10.0, Amount::FillFraction(0.40)), &m, &ix)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("outside the simulated design")
            && e.contains("--simulate")
            && e.contains("nearest"),
        "{e}"
    );
    let e = paper_condition(5e-3, Amount::FillFraction(19.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("ff") && e.contains("0.19"), "{e}");
    s.law = "linear".into();
    let ix = s.index().unwrap();
    let e = predict(&cond(5.0, Amount::Balls(127)), &m, &ix)
        .unwrap_err()
        .to_string();
    assert!(e.contains("fitted on DEM law hertz"), "{e}");
}

#[test]
fn predict_from_summary_matches_surface_at_a_node() {
    let (m, s) = setup(true);
    let sums = grid_summaries();
    let node = &sums[4]; // d = 7 mm, ff = 0.19
    let p = predict_from_summary(&node.summary, Some(node.reference()), &m).unwrap();
    assert_eq!(p.dem.source, "simulated");
    assert_eq!(
        p.dem.summary.as_ref().unwrap().path,
        node.path.display().to_string()
    );
    assert_eq!(p.condition.balls, GRID[4].1);
    let q = predict(
        &cond(7.0, Amount::Balls(GRID[4].1)),
        &m,
        &s.index().unwrap(),
    )
    .unwrap();
    let (a, b) = (p.adhesion_mpa.unwrap(), q.adhesion_mpa.unwrap());
    assert!((a.mean - b.mean).abs() < 1e-9, "{} vs {}", a.mean, b.mean);
    let mut other = node.summary.clone();
    other.condition.area_definition = crate::dem::stress::AreaDefinition::HertzOverlap;
    assert!(predict_from_summary(&other, None, &m)
        .unwrap_err()
        .to_string()
        .contains("area"));
}

#[test]
fn recommend_ranks_feasible_buyable_conditions_by_lower_bound() {
    let (m, s) = setup(true);
    let ix = s.index().unwrap();
    let opts = RecommendOptions {
        min_balls: 5,
        max_balls: 400,
        ..Default::default()
    };
    let r = recommend(&m, &ix, &opts).unwrap();
    assert!(r.evaluated > 50, "{}", r.evaluated);
    let lows: Vec<f64> = r.ranked.iter().map(|x| x.prediction.bounds().0).collect();
    assert!(lows.windows(2).all(|w| w[0] >= w[1]));
    for x in &r.ranked {
        let c = &x.prediction.condition;
        assert!(x.feasible && x.prediction.feasibility.is_feasible());
        assert!((5..=400).contains(&c.balls), "{c:?}");
        assert!(DEFAULT_SIZES_MM.contains(&c.d_mm), "{c:?}");
        assert!(ix.query(c.d_mm * 1e-3, c.balls, c.ff).is_ok());
    }
    assert!(r.rejected.get("balls_range").copied().unwrap_or(0) > 0);
    assert!(r.rejected.get("outside_design").copied().unwrap_or(0) > 0);
    assert_eq!(r.ranked[0].rank, 1);
    let text = r.to_string();
    assert!(text.starts_with("*** ILLUSTRATIVE DATA"), "{text}");
    assert!(text.contains("warning (rank"), "{text}");
    let bad = RecommendOptions {
        min_balls: 10,
        max_balls: 5,
        ..Default::default()
    };
    assert!(recommend(&m, &ix, &bad).is_err());
    let none = RecommendOptions {
        sizes_m: vec![],
        ..Default::default()
    };
    assert!(recommend(&m, &ix, &none)
        .unwrap_err()
        .to_string()
        .contains("sizes"));
}

#[test]
fn scratch_models_report_newtons_and_no_pass_line() {
    let (mut m, s) = setup(false);
    m.test_method = TestMethod::ScratchCriticalLoad;
    m.data_unit = crate::adhesion::data::AdhesionUnit::N;
    let p = predict(&cond(5.0, Amount::Balls(127)), &m, &s.index().unwrap()).unwrap();
    assert!(p.adhesion_mpa.is_none() && p.adhesion_n.is_some());
    assert_eq!(p.passes_iso_13779_15mpa, None);
    assert!(p.to_string().contains("tensile adhesion only"));
}

#[test]
fn seed_spread_enters_the_interval() {
    let mut sums = grid_summaries();
    sums.push(loaded(5.0, 127, 0.19, 4700.0, "dem/seed2/summary.json"));
    sums.push(loaded(5.0, 127, 0.19, 3900.0, "dem/seed3/summary.json"));
    let (m, _) = setup(true);
    let s = build_surface(&sums).unwrap();
    let p = predict(&cond(5.0, Amount::Balls(127)), &m, &s.index().unwrap()).unwrap();
    assert!(p.interval_parts.seed_half_width > 0.0);
    assert!(p.interval_parts.combined_half_width > p.interval_parts.regression_half_width);
}

#[test]
fn loaders_name_the_file_and_the_command() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("models/adhesion.json");
    let e = format!("{:#}", load_model(&p).unwrap_err());
    assert!(
        e.contains("models/adhesion.json") && e.contains("bic fit"),
        "{e}"
    );
    let (m, s) = setup(true);
    crate::adhesion::io::write_json_atomic(&p, &m).unwrap();
    assert_eq!(load_model(&p).unwrap(), m);
    let sp = dir.path().join("models/dem_surface.json");
    crate::adhesion::io::write_json_atomic(&sp, &s).unwrap();
    assert_eq!(load_surface(&sp).unwrap(), s);
    let (m2, s2, from) = load_models(Some(&dir.path().join("models"))).unwrap();
    assert_eq!((m2, s2), (m, s));
    assert!(from.contains("models"));
    let e = format!("{:#}", load_surface(&p).unwrap_err());
    assert!(
        e.contains("not a valid DEM surface") && e.contains("bic fit"),
        "{e}"
    );
    // The built-in copies parse.
    let (bm, bs, from) = load_models(None).unwrap();
    assert!(bm.data_is_illustrative && !bs.nodes.is_empty() && from.contains("built-in"));
}

/// Summaries with a substrate block carry uniformity and coverage time onto the surface:
/// at a node `predict` returns the node's values, between nodes a convex combination with
/// an uncertainty, with the coverage thresholds beside them; a mixed coverage definition
/// drops the coverage time (uniformity stays), and summaries without the block give none.
#[test]
fn substrate_statistics_reach_predict_when_the_surface_carries_them() {
    let (m, plain) = setup(true);
    let with = |k: u32| -> Vec<_> {
        let mut sums = grid_summaries();
        for (i, s) in sums.iter_mut().enumerate() {
            let mut sub = crate::process::summary_schema::fixture::substrate();
            sub.map.uniformity_cv = 0.3 + 0.02 * i as f64;
            let c = &mut sub.map.coverage_time_s;
            c.attainable_share = 1.0;
            c.value = Some(10.0 + i as f64);
            c.k_impacts = if i == 0 { k } else { 1 };
            c.stress_threshold_mpa = 1000.0;
            c.area_share = 0.95;
            s.summary.substrate = Some(sub);
        }
        sums
    };
    let sums = with(1);
    let s = build_surface(&sums).unwrap();
    let def = s.coverage.expect("common coverage definition");
    assert_eq!((def.k_impacts, def.stress_threshold_mpa), (1, 1000.0));
    let ix = s.index().unwrap();
    let at = predict(&cond(7.0, Amount::Balls(GRID[4].1)), &m, &ix).unwrap();
    let sub = at.dem.substrate.clone().expect("substrate block");
    assert_eq!(sub.coverage_time_s.unwrap().value, 14.0);
    assert!((sub.uniformity_cv.unwrap().value - 0.38).abs() < 1e-12);
    let text = at.to_string();
    assert!(text.contains("coverage_time_s = 14.0"), "{text}");
    assert!(text.contains("95 % of the reachable disc with >= 1 impacts above 1000 MPa"));
    let between = predict(&cond(6.0, Amount::FillFraction(0.25)), &m, &ix).unwrap();
    let t = between.dem.substrate.unwrap().coverage_time_s.unwrap();
    let (lo, hi) = (10.0, 10.0 + (sums.len() - 1) as f64);
    assert!(t.value > lo && t.value < hi && t.sd.unwrap() > 0.0, "{t:?}");
    // One node under another k: no common definition, no coverage time.
    let mixed = build_surface(&with(2)).unwrap();
    assert!(mixed.coverage.is_none());
    let p = predict(
        &cond(7.0, Amount::Balls(GRID[4].1)),
        &m,
        &mixed.index().unwrap(),
    )
    .unwrap();
    let sub = p.dem.substrate.unwrap();
    assert!(sub.coverage_time_s.is_none() && sub.uniformity_cv.is_some());
    // Without substrate blocks: nothing, and no key in the JSON.
    let p = predict(
        &cond(7.0, Amount::Balls(GRID[4].1)),
        &m,
        &plain.index().unwrap(),
    )
    .unwrap();
    assert!(p.dem.substrate.is_none());
    assert!(!serde_json::to_string(&p).unwrap().contains("substrate"));
}

/// `predict_simulated` hands a run's summary to the prediction in memory; with an output
/// directory the run keeps its files too, and the prediction is the one its saved
/// summary.json gives. A stopped run without a directory is refused, naming `--out`.
#[test]
fn predict_simulated_in_memory_equals_the_saved_summary() {
    let (m, _, _) = load_models(None).unwrap();
    let mut protocol = simulation_protocol(&m).unwrap();
    protocol.settle_max_s = 0.02;
    protocol.vibration_s = 0.04;
    protocol.window_s = 0.02;
    let c = cond(5.0, Amount::Balls(60));
    let go = AtomicBool::new(false);
    let in_memory = predict_simulated(c, protocol.clone(), &m, None, &go).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let kept = predict_simulated(c, protocol.clone(), &m, Some(dir.path()), &go).unwrap();
    let path = dir.path().join("summary.json");
    let r = kept.dem.summary.clone().expect("a kept run is referenced");
    assert_eq!(r.path, path.display().to_string());
    let saved = crate::adhesion::parse_summary(&std::fs::read(&path).unwrap(), "saved").unwrap();
    assert_eq!(predict_from_summary(&saved, Some(r), &m).unwrap(), kept);
    let mut without_ref = kept.clone();
    without_ref.dem.summary = None;
    assert_eq!(in_memory, without_ref);
    let e = predict_simulated(c, protocol, &m, None, &AtomicBool::new(true))
        .unwrap_err()
        .to_string();
    assert!(e.contains("--out"), "{e}");
}
