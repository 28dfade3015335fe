//! Unit tests of `surface`.

use super::*;
use crate::adhesion::features::tests::loaded;
use crate::adhesion::model::tests::grid_summaries;
use crate::process::condition::{Amount, Condition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 2-D design like the decision issue's: d x ff where a whole ball count exists, with
/// random but valid statistics (p50 < p90 < p99 < max, decreasing fractions), seeds 1..3.
fn random_design(seed: u64) -> Vec<LoadedSummary> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for d in [2.0, 3.0, 5.0, 7.0, 10.0, 15.0] {
        for ff in [0.10, 0.19, 0.28, 0.37, 0.44] {
            let c = Condition::paper(d * 1e-3, Amount::FillFraction(ff)).unwrap();
            for s in 1..=3 {
                let name = format!("dem/d{d}_n{}_seed{s}/summary.json", c.balls);
                // The grid's ff exactly (a rectangle in the plane), the count it rounds to.
                let mut l = loaded(d, c.balls, ff, 1000.0, &name);
                let t = &mut l.summary.top;
                let sp = &mut t.stress_peak_mpa;
                sp.p50 = rng.gen_range(200.0..3000.0);
                sp.p90 = sp.p50 * rng.gen_range(1.0..3.0);
                sp.p99 = sp.p90 * rng.gen_range(1.0..2.0);
                sp.max = sp.p99 * rng.gen_range(1.0..1.5);
                sp.mean = rng.gen_range(sp.p50 * 0.5..sp.p90);
                t.top_impacts_per_s = Some(rng.gen_range(0.0..30000.0));
                t.ke_at_collision_rel_j_per_s = rng.gen_range(0.0..10.0);
                t.ke_at_collision_lab_j_per_s = rng.gen_range(0.0..50.0);
                let f1: f64 = rng.gen_range(0.0..1.0);
                let f3 = f1 * rng.gen_range(0.0..1.0);
                let f6 = f3 * rng.gen_range(0.0..1.0);
                t.fraction_peak_above_mpa = [("1000", f1), ("3000", f3), ("6000", f6)]
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v))
                    .collect();
                out.push(l);
            }
        }
    }
    out
}

#[test]
fn nodes_are_reproduced_exactly_with_their_seed_spread() {
    let sums = random_design(1);
    let s = build_surface(&sums).unwrap();
    assert_eq!(s.nodes.len(), 30);
    assert_eq!(s.multi_seed_nodes, 30);
    let ix = s.index().unwrap();
    for n in &s.nodes {
        let v = ix.query(n.d_m, n.balls, n.ff).unwrap();
        assert!(v.at_node.is_some());
        assert_eq!(v.values_si, n.values_si);
        for (f, sd) in &n.seed_sd_si {
            assert!((v.seed_se_si[f] - sd / 3f64.sqrt()).abs() <= 1e-12 * sd.max(1.0));
            assert_eq!(v.interpolation_sd_si[f], 0.0);
        }
    }
}

/// Every statistic the surface gives over a dense grid of the whole domain is a valid
/// distribution summary; outside the hull it refuses, naming the nearest node.
#[test]
fn every_answer_is_valid_over_a_dense_grid() {
    for seed in 1..=3 {
        let s = build_surface(&random_design(seed)).unwrap();
        let ix = s.index().unwrap();
        let (mut inside, mut outside) = (0, 0);
        for i in 0..=120 {
            let d = (0.8e-3f64.ln() + (30e-3f64.ln() - 0.8e-3f64.ln()) * i as f64 / 120.0).exp();
            for j in 0..=120 {
                let ff = 0.05 + 0.5 * j as f64 / 120.0;
                match ix.query(d, 0, ff) {
                    Ok(v) => {
                        inside += 1;
                        check_valid(&v.values_si).unwrap_or_else(|e| panic!("d {d} ff {ff}: {e}"));
                        for m in [&v.seed_se_si, &v.interpolation_sd_si] {
                            assert!(m.values().all(|x| x.is_finite() && *x >= 0.0));
                        }
                        let wsum: f64 = v.weights.iter().map(|w| w.1).sum();
                        assert!((wsum - 1.0).abs() < 1e-9);
                    }
                    Err(e) => {
                        outside += 1;
                        assert!(e.nearest.is_some());
                        assert!(e.message.contains("outside the simulated design"));
                        assert!(e.message.contains("--simulate"), "{}", e.message);
                        assert!(e.message.contains("nearest simulated condition"));
                    }
                }
            }
        }
        assert!(inside > 3000 && outside > 3000, "{inside} {outside}");
    }
}

/// Sibson coordinates reproduce linear functions exactly, so a statistic linear in the
/// scaled (ln d, ff) has zero leave-one-out error at every interior node.
#[test]
fn log_linear_and_linear_fields_are_interpolated_exactly_and_loo_counts_interior_nodes() {
    // Positive statistics are interpolated in log space, fractions linearly: a field
    // exp(linear in (ln d, ff)) resp. linear in (ln d, ff) is reproduced exactly.
    let field = |d_mm: f64, ff: f64| (7.0 + 0.3 * d_mm.ln() - 1.5 * ff).exp();
    let frac = |d_mm: f64, ff: f64| 0.2 + 0.1 * d_mm.ln() + 0.5 * ff;
    let mut sums = random_design(7);
    for l in &mut sums {
        let c = &l.summary.condition;
        let v = field(c.d_mm, c.ff);
        let sp = &mut l.summary.top.stress_peak_mpa;
        sp.max = sp.max.max(v);
        sp.mean = v;
        let fr = frac(c.d_mm, c.ff);
        for (t, x) in l.summary.top.fraction_peak_above_mpa.iter_mut() {
            *x = if t == "1000" { fr } else { x.min(fr) };
        }
    }
    let s = build_surface(&sums).unwrap();
    assert!(s.log_features.contains(&Feature::StressPeakMeanMpa));
    assert!(!s.log_features.contains(&Feature::FractionAbove(1000)));
    let loo = &s.loo[&Feature::StressPeakMeanMpa];
    // 6 x 5 grid: every node but the 4 corners stays inside (or on an edge of) the hull
    // of the others when left out.
    assert_eq!(loo.nodes, 26);
    assert!(loo.rms < 1e-9, "{loo:?}");
    assert!(s.loo[&Feature::FractionAbove(1000)].rms < 1e-9);
    // A random field has a real error.
    assert!(s.loo[&Feature::StressPeakP50Mpa].rms > 0.05);
    let ix = s.index().unwrap();
    let v = ix.query(4e-3, 0, 0.23).unwrap();
    let exact = field(4.0, 0.23);
    assert!((v.values_si[&Feature::StressPeakMeanMpa] / 1e6 - exact).abs() < 1e-9 * exact);
    let fr = v.values_si[&Feature::FractionAbove(1000)];
    assert!((fr - frac(4.0, 0.23)).abs() < 1e-12, "{fr}");
    assert!(v.at_node.is_none());
    let sd = v.interpolation_sd_si[&Feature::StressPeakP50Mpa];
    let rel = s.loo[&Feature::StressPeakP50Mpa].rms;
    assert!((sd - rel * v.values_si[&Feature::StressPeakP50Mpa]).abs() < 1e-6 * sd);
}

#[test]
fn invalid_nodes_collinear_nodes_and_mixed_vibrations_are_refused() {
    let mut sums = random_design(2);
    sums[4].summary.top.stress_peak_mpa.p50 = sums[4].summary.top.stress_peak_mpa.p90 * 2.0;
    let e = build_surface(&sums).unwrap_err().to_string();
    assert!(
        e.contains("not a valid distribution summary") && e.contains("p50"),
        "{e}"
    );

    let line: Vec<_> = [(2.0, 1990), (5.0, 127), (10.0, 16)]
        .iter()
        .map(|&(d, n)| loaded(d, n, 0.19, 1000.0, &format!("d{d}")))
        .collect();
    let e = build_surface(&line).unwrap_err().to_string();
    assert!(e.contains("do not span an area"), "{e}");

    let mut sums = random_design(3);
    sums[0].summary.condition.frequency_hz = 25.0;
    let e = build_surface(&sums).unwrap_err().to_string();
    assert!(e.contains("mix vibrations"), "{e}");
}

#[test]
fn one_seed_nodes_borrow_the_pooled_spread_and_say_so() {
    // The paper's cross (one seed per node) plus two more seeds at its centre.
    let mut sums = grid_summaries();
    sums.push(loaded(5.0, 127, 0.19, 4500.0, "dem/seed2/summary.json"));
    sums.push(loaded(5.0, 127, 0.19, 4100.0, "dem/seed3/summary.json"));
    let s = build_surface(&sums).unwrap();
    assert_eq!(s.multi_seed_nodes, 1);
    let centre = s.node_at(5e-3, 127).unwrap();
    let rel = s.nodes[centre].seed_sd_si[&Feature::StressPeakMeanMpa]
        / s.nodes[centre].values_si[&Feature::StressPeakMeanMpa];
    assert!((s.pooled_seed_sd[&Feature::StressPeakMeanMpa] - rel).abs() < 1e-12);
    let ix = s.index().unwrap();
    let v = ix.query(10e-3, 16, 0.19).unwrap();
    assert!(v.at_node.is_some());
    let m = v.values_si[&Feature::StressPeakMeanMpa];
    assert!((v.seed_se_si[&Feature::StressPeakMeanMpa] - rel * m).abs() < 1e-6 * m);
    assert!(
        v.warnings.iter().any(|w| w.contains("pooled")),
        "{:?}",
        v.warnings
    );
}

#[test]
fn artifact_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let dem = dir.path().join("dem");
    for (i, l) in random_design(5).iter().enumerate() {
        let p = dem.join(format!("run{i:02}"));
        std::fs::create_dir_all(&p).unwrap();
        std::fs::write(
            p.join("summary.json"),
            serde_json::to_vec(&l.summary).unwrap(),
        )
        .unwrap();
    }
    let out = dir.path().join("models/dem_surface.json");
    let s = surface_to_file(&[dem], &out).unwrap();
    let back: DemSurface = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(back, s);
    let (a, b) = (back.index().unwrap(), s.index().unwrap());
    assert_eq!(
        a.query(4e-3, 0, 0.3).unwrap(),
        b.query(4e-3, 0, 0.3).unwrap()
    );
}

/// Substrate statistics that some nodes lack (a run from before the substrate map, a
/// coverage share never reached) are carried where the nodes have them: a query gives one
/// exactly when every node it weights has it, and never fails for it.
#[test]
fn optional_substrate_statistics_only_where_every_weighted_node_has_them() {
    let mut sums = random_design(11);
    for (i, s) in sums.iter_mut().enumerate() {
        let node = i / 3;
        s.summary.substrate = (node != 0).then(|| {
            let mut sub = crate::process::summary_schema::fixture::substrate();
            sub.map.uniformity_cv = 0.3 + 0.01 * node as f64;
            let c = &mut sub.map.coverage_time_s;
            c.attainable_share = 1.0;
            // Node 7 never covers its share.
            c.value = (node != 7).then_some(10.0 + node as f64);
            c.k_impacts = 1;
            c.stress_threshold_mpa = 1000.0;
            c.area_share = 0.95;
            sub
        });
    }
    let s = build_surface(&sums).unwrap();
    assert!(s.loo.contains_key(&Feature::UniformityCv));
    assert!(s.loo.contains_key(&Feature::CoverageTimeS));
    assert!(s.coverage.is_some());
    assert!(!s.nodes[0].values_si.contains_key(&Feature::UniformityCv));
    assert!(!s.nodes[7].values_si.contains_key(&Feature::CoverageTimeS));
    assert!(s.nodes[7].values_si.contains_key(&Feature::UniformityCv));
    let ix = s.index().unwrap();
    let (mut with, mut without) = (0, 0);
    for i in 0..=20 {
        for j in 0..=20 {
            let d = (2f64.ln() + (15f64.ln() - 2f64.ln()) * i as f64 / 20.0).exp() * 1e-3;
            let ff = 0.10 + 0.34 * j as f64 / 20.0;
            let Ok(v) = ix.query(d, 0, ff) else { continue };
            let has = |f: Feature| {
                v.weights
                    .iter()
                    .all(|(k, _)| s.nodes[*k].values_si.contains_key(&f))
            };
            for f in [Feature::UniformityCv, Feature::CoverageTimeS] {
                assert_eq!(
                    v.values_si.contains_key(&f),
                    has(f),
                    "{f} at d {d}, ff {ff}"
                );
                assert_eq!(v.seed_se_si.contains_key(&f), has(f));
            }
            if has(Feature::UniformityCv) {
                with += 1;
            } else {
                without += 1;
            }
            assert!(check_valid(&v.values_si).is_ok());
        }
    }
    assert!(with > 0 && without > 0, "{with} with, {without} without");
}

/// Seeds of one condition under different protocols are refused; a node whose runs have
/// another statistics window than most is named in a warning where it is used.
#[test]
fn mixed_protocols_are_refused_per_node_and_named_across_nodes() {
    let mut sums = random_design(5);
    sums[1].summary.run.window_s = 0.15;
    let e = build_surface(&sums).unwrap_err().to_string();
    assert!(
        e.contains("different protocols") && e.contains("1.5000e-1"),
        "{e}"
    );
    let mut sums = random_design(5);
    for s in &mut sums[..3] {
        s.summary.run.window_s = 0.15;
    }
    let s = build_surface(&sums).unwrap();
    assert_eq!(s.common_window_s(), Some(5.0));
    let ix = s.index().unwrap();
    let n = &s.nodes[0];
    let at = ix.query(n.d_m, n.balls, n.ff).unwrap();
    assert!(
        at.warnings
            .iter()
            .any(|w| w.contains("0.15 s statistics window")),
        "{:?}",
        at.warnings
    );
    let far = &s.nodes[s.nodes.len() - 1];
    let v = ix.query(far.d_m, far.balls, far.ff).unwrap();
    assert!(!v.warnings.iter().any(|w| w.contains("statistics window")));
}
