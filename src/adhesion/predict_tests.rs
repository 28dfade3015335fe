//! Unit tests of `predict`.

use super::*;
use crate::adhesion::data::{AdhesionData, TestMethod};
use crate::adhesion::illustrative::illustrative_dataset;
use crate::adhesion::model::tests::{grid_summaries, GRID};
use crate::adhesion::model::{fit, FitOptions};
use crate::adhesion::surface::{build_surface, SurfaceOptions};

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
    let s = build_surface(&sums, &SurfaceOptions::default()).unwrap();
    (m, s)
}

#[test]
fn predict_on_a_grid_point_uses_the_node_and_design_keys() {
    let (m, s) = setup(true);
    let p = predict(5e-3, 0.19, &m, &s).unwrap();
    assert_eq!(p.condition.balls, 127);
    assert_eq!(p.dem.source, "surface");
    assert_eq!(p.dem.stats["stress_peak_mean_mpa"], 4300.0);
    assert_eq!(p.dem.on_cross, Some(true));
    let a = p.adhesion_mpa.as_ref().unwrap();
    let (pp, _) = m
        .predict_values(&s.query(5e-3, 0.19).unwrap().values_si)
        .unwrap();
    assert!((a.mean - pp.mean_si / 1e6).abs() < 1e-12);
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
        "dem",
        "adhesion_mpa",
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
    let (m2, s2) = setup(false);
    let t2 = predict(5e-3, 0.19, &m2, &s2).unwrap().to_string();
    assert!(!t2.contains("ILLUSTRATIVE"), "{t2}");
}

#[test]
fn predict_errors_out_of_bounds_and_on_law_mismatch() {
    let (m, mut s) = setup(true);
    let e = predict(30e-3, 0.19, &m, &s).unwrap_err().to_string();
    assert!(
        e.contains("above the largest d") && e.contains("bic predict --simulate"),
        "{e}"
    );
    let e = predict(5e-3, 19.0, &m, &s).unwrap_err().to_string();
    assert!(e.contains("ff") && e.contains("0.19"), "{e}");
    let off = predict(10e-3, 0.40, &m, &s).unwrap();
    assert_eq!(off.dem.on_cross, Some(false));
    assert!(off
        .warnings
        .iter()
        .any(|w| w.contains("off the simulated cross")));
    s.law = "linear".into();
    let e = predict(5e-3, 0.19, &m, &s).unwrap_err().to_string();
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
    let q = predict(7e-3, s.center.ff, &m, &s).unwrap();
    let (a, b) = (p.adhesion_mpa.unwrap(), q.adhesion_mpa.unwrap());
    assert!((a.mean - b.mean).abs() < 1e-9, "{} vs {}", a.mean, b.mean);
    let mut other = node.summary.clone();
    other.condition.area_definition = "overlap_hertz".into();
    assert!(predict_from_summary(&other, None, &m)
        .unwrap_err()
        .to_string()
        .contains("area"));
}

#[test]
fn recommend_ranks_by_lower_bound_within_limits() {
    let (m, s) = setup(true);
    let r = recommend(&m, &s, 10, 400, (2e-3, 12e-3)).unwrap();
    assert!(r.evaluated > 50, "{}", r.evaluated);
    let lows: Vec<f64> = r
        .ranked
        .iter()
        .map(|x| x.prediction.adhesion_mpa.as_ref().unwrap().lower_mpa)
        .collect();
    assert!(lows.windows(2).all(|w| w[0] >= w[1]));
    for x in &r.ranked {
        let c = &x.prediction.condition;
        assert!(
            (10..=400).contains(&c.balls) && c.d_mm >= 2.0 - 1e-9 && c.d_mm <= 12.0 + 1e-9,
            "{c:?}"
        );
    }
    assert_eq!(r.ranked[0].rank, 1);
    let text = r.to_string();
    assert!(text.starts_with("*** ILLUSTRATIVE DATA"), "{text}");
    assert!(recommend(&m, &s, 10, 400, (30e-3, 40e-3))
        .unwrap_err()
        .to_string()
        .contains("does not overlap"));
    assert!(recommend(&m, &s, 10, 5, (2e-3, 12e-3)).is_err());
}

#[test]
fn scratch_models_report_newtons_and_no_pass_line() {
    let (mut m, s) = setup(false);
    m.test_method = TestMethod::ScratchCriticalLoad;
    m.data_unit = crate::adhesion::data::AdhesionUnit::N;
    let p = predict(5e-3, 0.19, &m, &s).unwrap();
    assert!(p.adhesion_mpa.is_none() && p.adhesion_n.is_some());
    assert_eq!(p.passes_iso_13779_15mpa, None);
    assert!(p.to_string().contains("tensile adhesion only"));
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
    let e = format!("{:#}", load_surface(&p).unwrap_err());
    assert!(
        e.contains("not a valid DEM surface") && e.contains("bic fit"),
        "{e}"
    );
}
