//! Test fixtures: a small synthetic repository tree (DEM summaries and CSVs for both
//! laws, the condition table, an illustrative adhesion dataset, a fitted model and a DEM
//! surface made with the adhesion module itself), and PNG checks.

use crate::adhesion::{
    fit_to_file, load_summaries, surface_to_file, write_illustrative_csv, FitOptions,
    IllustrativeLaw,
};
use serde_json::json;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::fs;
use std::path::Path;

/// Deterministic pseudo-random numbers (64-bit LCG, Knuth's constants).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

const V_REF_M3: f64 = 0.050 / (0.19 * 6000.0);

fn ff_of(d_mm: f64, balls: usize) -> f64 {
    let v = std::f64::consts::PI / 6.0 * (d_mm * 1e-3_f64).powi(3);
    balls as f64 * v / V_REF_M3
}

fn dist(mean: f64) -> serde_json::Value {
    json!({"mean": mean, "p50": 0.8 * mean, "p90": 1.8 * mean, "p99": 2.6 * mean, "max": 3.2 * mean})
}

/// Write one condition directory of the paper's cross.
fn condition(root: &Path, law: &str, d_mm: f64, balls: usize, stress_mean: f64, seed: u64) {
    let rel = format!("data/dem/paper-cross/{law}/d{d_mm}_n{balls}");
    condition_in(root, &rel, law, d_mm, balls, stress_mean, seed);
}

/// Write one run directory `root/rel`: summary, impacts table, its compact histogram
/// (derived as `bic report --histograms` does), per-step histogram and snapshots.
pub fn condition_in(
    root: &Path,
    rel: &str,
    law: &str,
    d_mm: f64,
    balls: usize,
    stress_mean: f64,
    seed: u64,
) {
    let dir = root.join(rel);
    fs::create_dir_all(&dir).unwrap();
    let (settle, vib) = (0.4, 1.0);
    let ff = ff_of(d_mm, balls);
    let area = "force_hertz";
    // The schema's template with this run's keys (the other keys a real run's).
    let summary = crate::process::summary_schema::fixture::patched(json!({
        "condition": {"d_mm": d_mm, "balls": balls, "mass_g": balls as f64 * 6000.0 * std::f64::consts::PI / 6.0 * (d_mm * 1e-3_f64).powi(3) * 1e3,
            "ff": ff, "ff_convention": "test", "amplitude_m": 0.04, "frequency_hz": 20.0,
            "chamber_radius_m": 0.02, "chamber_height_m": 0.04, "law": law, "area_definition": area},
        "run": {"dt_s": 1e-7, "steps": 1000, "simulated_s": settle + vib, "settle_s": settle,
            "vibration_s": vib, "window_s": 0.5, "wall_time_s": 1.0, "particle_steps_per_s": 1e7,
            "seed": seed, "version": "0.1.0"},
        "top": {"impacts": 600, "top_impacts_per_s": 600.0,
            "stress_peak_mpa": dist(stress_mean), "stress_sample_mpa": dist(stress_mean / 3.0),
            "ke_at_collision_rel_j_per_s": 5.0 + d_mm, "ke_at_collision_lab_j_per_s": 40.0 + d_mm,
            "fraction_peak_above_mpa": {"1000": (stress_mean / 10000.0).clamp(0.5, 1.0), "3000": (stress_mean / 10000.0).min(1.0), "6000": (stress_mean / 20000.0).min(1.0), "10000": 0.01},
            "by_area_definition": {area: {"stress_peak_mpa": dist(stress_mean), "stress_sample_mpa": dist(stress_mean / 3.0)}}},
        "bottom": {"impacts": 500, "bottom_impacts_per_s": 500.0, "stress_peak_mpa": dist(stress_mean),
            "ke_at_collision_rel_j_per_s": 1.0, "ke_at_collision_lab_j_per_s": 1.0},
        "ball_ball": {"impacts_per_s": 1000.0, "ke_at_collision_j_per_s": 2.0}
    }));
    fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
    fs::write(
        dir.join("impacts_top.csv"),
        impacts_top(balls, stress_mean, seed, (settle, vib)),
    )
    .unwrap();
    fs::write(
        dir.join("histogram_top.csv"),
        "bin_lo_mpa,bin_hi_mpa,samples_hertz_overlap,samples_geometric_cap,samples_force_hertz\n1.0,1.03,3,4,5\n",
    )
    .unwrap();
    fs::write(
        dir.join("snapshots.csv"),
        snapshots(d_mm, balls, (settle, vib)),
    )
    .unwrap();
    crate::process::impact_histogram::derive_in(&dir).unwrap();
}

/// A run's `impacts_top.csv`: 600 impacts over the vibration of (settle, vibration) s,
/// log-normal stress about `stress_mean`, drawn from the seed.
fn impacts_top(balls: usize, stress_mean: f64, seed: u64, (settle, vib): (f64, f64)) -> String {
    let mut rng = Lcg(seed.wrapping_mul(7919) + balls as u64);
    let mut s = String::from("ball,onset_s,vn_onset_m_per_s,ke_rel_j,ke_lab_j,peak_force_n,peak_stress_hertz_overlap_mpa,peak_stress_geometric_cap_mpa,peak_stress_force_hertz_mpa,duration_s\n");
    for k in 0..600 {
        let t = settle + vib * (k as f64 + rng.uniform()) / 600.0;
        let st = (stress_mean.ln() - 0.5 + 1.0 * rng.normal()).exp();
        let ke = 1e-3 * (0.5 + 4.0 * rng.uniform());
        let _ = writeln!(
            s,
            "{},{t:.9},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{st:.6e},{:.6e}",
            k % balls,
            3.0 * rng.uniform(),
            ke * rng.uniform(),
            ke,
            st * 0.1,
            st * 3.0,
            st * 1.5,
            2e-5
        );
    }
    s
}

/// A run's `snapshots.csv`: 8 phases of the last cycle, the bed rising and falling in
/// layers of 16 balls (at most 200 balls).
fn snapshots(d_mm: f64, balls: usize, (settle, vib): (f64, f64)) -> String {
    let mut s = String::from("time_s,phase,chamber_z_m,ball,x_m,y_m,z_m\n");
    let r_ball = d_mm * 5e-4;
    for ph in 0..8 {
        let phase = ph as f64 / 8.0;
        let t = settle + vib - 0.05 + 0.05 * phase;
        let cz = 0.04 * (2.0 * std::f64::consts::PI * phase).sin();
        let lift = 0.04 - 2.0 * r_ball;
        let zc = r_ball + lift * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * phase).cos());
        for b in 0..balls.min(200) {
            let per_layer = 16;
            let (layer, pos) = (b / per_layer, b % per_layer);
            let a = 2.0 * std::f64::consts::PI * pos as f64 / per_layer as f64;
            let rr = 0.015 * (0.3 + 0.7 * ((pos % 4) as f64 / 3.0));
            let z = (zc + layer as f64 * 2.0 * r_ball * if phase < 0.5 { 1.0 } else { -1.0 })
                .clamp(r_ball, 0.04 - r_ball);
            let _ = writeln!(
                s,
                "{t:.6},{phase:.4},{cz:.6e},{b},{:.6e},{:.6e},{z:.6e}",
                rr * a.cos(),
                rr * a.sin()
            );
        }
    }
    s
}

/// Two seeds of 5 mm / 125 balls (hertz) in the decision design's folder, each complete
/// for a condition card: summary (with the substrate fixture's `substrate` block),
/// snapshots, compact histogram and substrate map. Needs [`dem_tree`] first.
pub fn card_tree(root: &Path) {
    let sub = root.join(super::inputs::SUBSTRATE_RUN);
    let block: serde_json::Value =
        serde_json::from_slice(&fs::read(sub.join("summary.json")).unwrap()).unwrap();
    for (seed, stress) in [(1, 4300.0), (2, 3600.0)] {
        let rel = format!("data/dem/design/hertz/d5_n125_s{seed}");
        condition_in(root, &rel, "hertz", 5.0, 125, stress, seed);
        let dir = root.join(&rel);
        let p = dir.join("summary.json");
        let mut v: serde_json::Value = serde_json::from_slice(&fs::read(&p).unwrap()).unwrap();
        v["substrate"] = block["substrate"].clone();
        fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
        fs::copy(sub.join("substrate_map.csv"), dir.join("substrate_map.csv")).unwrap();
    }
}

/// The condition table (like `data/conditions/paper_table2.csv`, with one planned
/// condition that is never simulated, d1_n15921).
const TABLE: &str = "# test table\nname,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact\n\
d5_n64,ff,5.0,64,,,,\nd5_n125,ff+d,5.0,125,,,,\nd5_n188,ff,5.0,188,,,,\nd5_n250,ff,5.0,250,,,,\n\
d2_n1990,d,2.0,1990,,0.25,0.15,20\nd3_n590,d,3.0,590,,,,\nd10_n16,d,10.0,16,,,,\nd1_n15921,d,1.0,15921,,0.1,0.05,20\n";

/// DEM results (hertz: 7 conditions on the cross; linear: 3) and the condition table.
pub fn dem_tree(root: &Path) {
    for (d, n, s) in [
        (5.0, 64, 2500.0),
        (5.0, 125, 4300.0),
        (5.0, 188, 3900.0),
        (5.0, 250, 3300.0),
        (2.0, 1990, 1500.0),
        (3.0, 590, 2800.0),
        (10.0, 16, 6200.0),
    ] {
        condition(root, "hertz", d, n, s, 1);
    }
    for (d, n, s) in [(5.0, 64, 9000.0), (5.0, 125, 12000.0), (2.0, 1990, 8000.0)] {
        condition(root, "linear", d, n, s, 1);
    }
    fs::create_dir_all(root.join("data/conditions")).unwrap();
    fs::write(root.join("data/conditions/paper_table2.csv"), TABLE).unwrap();
    substrate_tree(root);
}

/// A substrate map of 5 mm / 125 balls under [`super::inputs::SUBSTRATE_RUN`]
/// (`substrate_map.csv` and `summary.json` with its `substrate` block), made by the
/// process module itself from synthetic impacts denser towards the centre.
pub fn substrate_tree(root: &Path) {
    use crate::process::substrate::{substrate_map, write_map_csv, ImpactSample, MapOptions};
    use crate::process::summary_schema::SubstrateOut;
    let dir = root.join(super::inputs::SUBSTRATE_RUN);
    fs::create_dir_all(&dir).unwrap();
    let (wall, d, window) = (0.02, 0.005, 0.5);
    let disc = wall - 0.5 * d;
    let mut rng = Lcg(11);
    let impacts: Vec<ImpactSample> = (0..4000)
        .map(|_| {
            let r = disc * rng.uniform().powf(0.7);
            let th = 2.0 * std::f64::consts::PI * rng.uniform();
            ImpactSample {
                x_m: r * th.cos(),
                y_m: r * th.sin(),
                onset_s: 0.9 + window * rng.uniform(),
                vn_onset_m_per_s: 3.0 * rng.uniform(),
                peak_stress_pa: (2000e6 + 1500e6 * th.cos()) * (0.5 + rng.uniform()),
                ke_rel_j: 1e-3 * rng.uniform(),
                contact_radius_m: 5e-5 + 2e-4 * rng.uniform(),
                plastic_work_j: None,
            }
        })
        .collect();
    let m = substrate_map(&impacts, disc, window, 1.0, &MapOptions::default()).unwrap();
    write_map_csv(&m, &dir.join("substrate_map.csv")).unwrap();
    let sub = SubstrateOut {
        map: m.summary,
        chamber_radius_m: wall,
        rim_share_never_hit: 1.0 - (disc / wall).powi(2),
    };
    // A whole summary (the run's blocks from `condition_in`) with the map's block.
    condition_in(
        root,
        super::inputs::SUBSTRATE_RUN,
        "hertz",
        5.0,
        125,
        4300.0,
        1,
    );
    let p = dir.join("summary.json");
    let mut summary: serde_json::Value = serde_json::from_slice(&fs::read(&p).unwrap()).unwrap();
    summary["run"]["window_s"] = json!(window);
    summary["substrate"] = serde_json::to_value(&sub).unwrap();
    fs::write(&p, serde_json::to_string_pretty(&summary).unwrap()).unwrap();
}

/// [`dem_tree`] plus an illustrative adhesion CSV, `models/adhesion.json` and
/// `models/dem_surface.json` made by the adhesion module from the hertz summaries.
pub fn full_tree(root: &Path) {
    dem_tree(root);
    fit_tree(root);
}

/// The adhesion artifacts of [`full_tree`] from whatever hertz summaries `root` holds.
pub fn fit_tree(root: &Path) {
    let dem = root.join("data/dem/paper-cross/hertz");
    let summaries = load_summaries(&dem).unwrap();
    let csv = root.join("data/adhesion/illustrative.csv");
    fs::create_dir_all(csv.parent().unwrap()).unwrap();
    write_illustrative_csv(&csv, &summaries, 7, &IllustrativeLaw::default()).unwrap();
    fs::create_dir_all(root.join("models")).unwrap();
    fit_to_file(
        &[csv],
        std::slice::from_ref(&dem),
        &root.join("models/adhesion.json"),
        &FitOptions::default(),
    )
    .unwrap();
    surface_to_file(&[dem], &root.join("models/dem_surface.json")).unwrap();
}

/// Decode a PNG and check it is a full-size chart with real content.
pub fn assert_png_drawn(path: &Path) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let (w, h) = img.dimensions();
    assert!(w >= 1200 && h >= 800, "{}: {w} x {h}", path.display());
    let mut colours = BTreeSet::new();
    let mut ink = 0usize;
    for p in img.pixels() {
        colours.insert(p.0);
        if p.0 != [255, 255, 255] {
            ink += 1;
        }
    }
    let frac = ink as f64 / (w * h) as f64;
    assert!(
        colours.len() > 100,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
    assert!(frac > 0.03, "{}: {frac} of pixels drawn", path.display());
}
