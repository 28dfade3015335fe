//! `bic predict` / `bic recommend` on the shipped models (models/*.json, fitted to the
//! committed DEM summaries and the illustrative adhesion data).

use bic::adhesion::{
    load_model, load_summaries, load_surface, parse_summary, predict, predict_from_summary,
    recommend,
};
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn predict_on_shipped_models() {
    let m = load_model(&root().join("models/adhesion.json")).unwrap();
    let s = load_surface(&root().join("models/dem_surface.json")).unwrap();
    assert!(
        m.data_is_illustrative,
        "the shipped data are illustrative and must say so"
    );
    let p = predict(0.005, 0.19, &m, &s).unwrap();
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
        "passes_iso_13779_15mpa",
        "data_is_illustrative",
        "model",
    ] {
        assert!(!v[k].is_null(), "{k}");
    }
    // Outside the surface's grid: a clear error pointing at --simulate.
    let e = predict(0.0005, 0.19, &m, &s).unwrap_err().to_string();
    assert!(e.contains("--simulate"), "{e}");
}

/// At a DEM node of the ff series (d = 5 mm) the surface gives that run's statistics, so predicting from the surface
/// equals predicting from the committed summary itself.
#[test]
fn surface_prediction_equals_node_summary() {
    let m = load_model(&root().join("models/adhesion.json")).unwrap();
    let s = load_surface(&root().join("models/dem_surface.json")).unwrap();
    let sums = load_summaries(&root().join("data/dem/hertz")).unwrap();
    let node = sums
        .iter()
        .find(|x| x.path.to_string_lossy().contains("d5_n188"))
        .expect("d5_n188 summary is shipped");
    let bytes = std::fs::read(&node.path).unwrap();
    let ds = parse_summary(&bytes, "d5_n188").unwrap();
    let from_summary = predict_from_summary(&ds, None, &m).unwrap();
    let from_surface = predict(ds.condition.d_mm * 1e-3, ds.condition.ff, &m, &s).unwrap();
    let a = from_summary.adhesion_mpa.unwrap().mean;
    let b = from_surface.adhesion_mpa.unwrap().mean;
    assert!((a - b).abs() < 1e-6 * a.abs().max(1.0), "{a} vs {b}");
}

#[test]
fn recommend_on_shipped_models() {
    let m = load_model(&root().join("models/adhesion.json")).unwrap();
    let s = load_surface(&root().join("models/dem_surface.json")).unwrap();
    let r = recommend(&m, &s, 10, 500, (0.003, 0.010)).unwrap();
    assert!(r.data_is_illustrative);
    assert!(!r.ranked.is_empty());
    let mut last = f64::INFINITY;
    for x in &r.ranked {
        let c = &x.prediction.condition;
        assert!((10..=500).contains(&c.balls), "{}", c.balls);
        assert!(c.d_mm >= 3.0 - 1e-9 && c.d_mm <= 10.0 + 1e-9, "{}", c.d_mm);
        let lo = x.prediction.adhesion_mpa.as_ref().unwrap().lower_mpa;
        assert!(lo <= last + 1e-9, "ranked by lower bound");
        last = lo;
    }
}
