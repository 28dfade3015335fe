//! Unit tests of `substrate`.

use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const R: f64 = 0.02;

fn sample(x: f64, y: f64) -> ImpactSample {
    ImpactSample {
        x_m: x,
        y_m: y,
        onset_s: 0.0,
        vn_onset_m_per_s: 2.0,
        peak_stress_pa: 2000e6,
        ke_rel_j: 1e-3,
        contact_radius_m: 1e-4,
        plastic_work_j: None,
    }
}

fn uniform_on_disc(rng: &mut ChaCha8Rng, n: usize) -> Vec<ImpactSample> {
    (0..n)
        .map(|_| {
            let r = R * rng.gen::<f64>().sqrt();
            let th = 2.0 * PI * rng.gen::<f64>();
            ImpactSample {
                x_m: r * th.cos(),
                y_m: r * th.sin(),
                onset_s: rng.gen::<f64>() * 0.5,
                vn_onset_m_per_s: rng.gen::<f64>() * 3.0,
                peak_stress_pa: rng.gen::<f64>() * 4000e6,
                ke_rel_j: rng.gen::<f64>() * 5e-3,
                contact_radius_m: 5e-5 + rng.gen::<f64>() * 2e-4,
                plastic_work_j: None,
            }
        })
        .collect()
}

fn map(imp: &[ImpactSample], window: f64, opts: &MapOptions) -> SubstrateMap {
    substrate_map(imp, R, window, 1.0, opts).expect("valid input")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn map_adds_up_to_the_totals() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let imp = uniform_on_disc(&mut rng, 3000);
    let w = 0.5;
    let m = map(&imp, w, &MapOptions::default());
    assert_eq!(m.bins.len(), 40);
    let per_s: f64 = m.bins.iter().map(|b| b.impacts_per_s).sum();
    assert!(rel(per_s, imp.len() as f64 / w) < 1e-12);
    let fast = imp.iter().filter(|s| s.vn_onset_m_per_s >= 1.0).count();
    let fast_per_s: f64 = m.bins.iter().map(|b| b.fast_impacts_per_s).sum();
    assert!(rel(fast_per_s, fast as f64 / w) < 1e-12);
    assert_eq!(m.summary.fast_impacts, fast);
    let ke: f64 = imp.iter().map(|s| s.ke_rel_j).sum();
    let e: f64 = m
        .bins
        .iter()
        .map(|b| b.energy_j_per_m2_per_s * b.area_m2)
        .sum();
    assert!(rel(e, ke / w) < 1e-12);
    let onsets: f64 = m
        .bins
        .iter()
        .map(|b| b.onsets_per_m2_per_s * b.area_m2)
        .sum();
    assert!(rel(onsets, imp.len() as f64 / w) < 1e-12);
    assert_eq!(m.bins.iter().map(|b| b.impacts).sum::<usize>(), imp.len());
    // The radial profile adds up too, and the max stress is the sample's max.
    let ring_per_s: f64 = m
        .summary
        .radial_profile
        .iter()
        .map(|r| r.impacts_per_s)
        .sum();
    assert!(rel(ring_per_s, imp.len() as f64 / w) < 1e-12);
    let smax = imp.iter().map(|s| s.peak_stress_pa).fold(0.0, f64::max) * 1e-6;
    let bmax = m
        .bins
        .iter()
        .map(|b| b.stress_peak_max_mpa)
        .fold(0.0, f64::max);
    assert_eq!(smax, bmax);
    // Per-bin stress statistics follow Quantiles (p90 by interpolated order statistics).
    let b = &m.bins[17];
    let v: Vec<f64> = imp
        .iter()
        .filter(|s| bin_of(s.x_m, s.y_m, R, 5, 8) == (b.ring, b.sector))
        .map(|s| s.peak_stress_pa)
        .collect();
    let q = Quantiles::of_sample(&v).scaled(1e-6);
    assert_eq!(
        (b.stress_peak_mean_mpa, b.stress_peak_p90_mpa),
        (q.mean, q.p90)
    );
}

#[test]
fn impacts_land_in_the_bin_that_contains_them() {
    let opts = MapOptions::default();
    let (nr, ns) = (opts.rings, opts.sectors);
    // Middle of ring 3, sector 5.
    let r = 0.5 * (ring_edge_m(R, nr, 3) + ring_edge_m(R, nr, 4));
    let th = 0.5 * (sector_edge_rad(ns, 5) + sector_edge_rad(ns, 6));
    let imp: Vec<_> = (0..50)
        .map(|_| sample(r * th.cos(), r * th.sin()))
        .collect();
    let m = map(&imp, 0.5, &opts);
    for b in &m.bins {
        if (b.ring, b.sector) == (3, 5) {
            assert_eq!(b.impacts, 50);
            assert!(b.r_inner_m <= r && r < b.r_outer_m);
            assert!(b.theta_lo_rad <= th && th < b.theta_hi_rad);
        } else {
            assert_eq!(b.impacts, 0, "bin {} {}", b.ring, b.sector);
            assert_eq!(b.energy_j_per_m2_per_s, 0.0);
            assert_eq!(b.stress_peak_max_mpa, 0.0);
        }
    }
    // Edges, deterministically: r = 0 (any signed zeros) is ring 0 at theta = 0;
    // theta = pi and -pi are sector 0; a point on an edge belongs to the bin above.
    let e2 = ring_edge_m(R, nr, 2);
    let cases = [
        ((0.0, 0.0), (0, 4)),
        ((-0.0, -0.0), (0, 4)),
        ((0.0, -0.0), (0, 4)),
        ((-0.01, 0.0), (1, 0)),
        ((-0.01, -0.0), (1, 0)),
        ((0.0, -0.01), (1, 2)),   // theta = -pi/2: lower edge of sector 2
        ((0.01, 0.0), (1, 4)),    // theta = 0: lower edge of sector 4
        ((e2, 0.0), (2, 4)),      // r on the inner edge of ring 2
        ((R, 0.0), (4, 4)),       // r = R: outer ring
        ((0.03, 0.0), (4, 4)),    // beyond the disc: outer ring
        ((0.0, 0.01), (1, 6)),    // theta = pi/2
        ((-0.01, 1e-12), (1, 7)), // just below pi
    ];
    for ((x, y), want) in cases {
        assert_eq!(bin_of(x, y, R, nr, ns), want, "({x}, {y})");
    }
    let m = map(&[sample(0.03, 0.0)], 0.5, &opts);
    assert_eq!(m.summary.impacts_outside_disc, 1);
    assert_eq!(m.bins[4 * ns + 4].impacts, 1);
    // Random points and layouts: the assigned bin's reported ranges hold the point.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for &(nr, ns) in &[(1, 1), (3, 7), (7, 12), (5, 8)] {
        for _ in 0..5000 {
            let x = (rng.gen::<f64>() * 2.0 - 1.0) * R;
            let y = (rng.gen::<f64>() * 2.0 - 1.0) * R;
            let (k, j) = bin_of(x, y, R, nr, ns);
            let r = x.hypot(y);
            let th = y.atan2(x);
            assert!(ring_edge_m(R, nr, k) <= r);
            assert!(r < ring_edge_m(R, nr, k + 1) || k == nr - 1);
            assert!(sector_edge_rad(ns, j) <= th && th < sector_edge_rad(ns, j + 1));
        }
    }
}

#[test]
fn bins_have_equal_areas() {
    for &(nr, ns) in &[(5, 8), (1, 1), (3, 7), (10, 36)] {
        let opts = MapOptions {
            rings: nr,
            sectors: ns,
            ..MapOptions::default()
        };
        let m = map(&[], 0.5, &opts);
        assert_eq!(m.bins.len(), nr * ns);
        let want = PI * R * R / (nr * ns) as f64;
        let mut total = 0.0;
        for b in &m.bins {
            assert!(rel(b.area_m2, want) < 1e-14);
            // ... and the area the reported edges enclose.
            let geo = 0.5
                * (b.theta_hi_rad - b.theta_lo_rad)
                * (b.r_outer_m.powi(2) - b.r_inner_m.powi(2));
            assert!(rel(geo, want) < 1e-12, "{geo} {want}");
            total += geo;
        }
        assert!(rel(total, PI * R * R) < 1e-12);
        assert_eq!(m.bins[0].r_inner_m, 0.0);
        assert_eq!(m.bins.last().expect("bins").r_outer_m, R);
        assert_eq!(m.bins[0].theta_lo_rad, -PI);
        assert_eq!(m.bins[ns - 1].theta_hi_rad, PI);
    }
}

/// Pearson chi-square homogeneity of a ring's sector counts: true when rejected at
/// level `alpha`.
fn sectors_differ(m: &SubstrateMap, ring: usize, alpha: f64) -> bool {
    let c: Vec<f64> = m
        .bins
        .iter()
        .filter(|b| b.ring == ring)
        .map(|b| b.impacts as f64)
        .collect();
    let e = c.iter().sum::<f64>() / c.len() as f64;
    let chi2: f64 = c.iter().map(|x| (x - e).powi(2) / e).sum();
    let crit = ChiSquared::new((c.len() - 1) as f64)
        .expect("dof")
        .inverse_cdf(1.0 - alpha);
    let reported = &m.summary.radial_profile[ring];
    assert!(rel(reported.sector_chi2, chi2) < 1e-12);
    assert_eq!(reported.sector_chi2_p_value < alpha, chi2 > crit);
    chi2 > crit
}

#[test]
fn axisymmetric_input_gives_homogeneous_sectors() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut imp = uniform_on_disc(&mut rng, 20_000);
    let opts = MapOptions::default();
    let m = map(&imp, 0.5, &opts);
    // Family-wise false-alarm rate 1e-3 over the rings (Bonferroni: 2e-4 per ring).
    let alpha = 1e-3 / opts.rings as f64;
    for k in 0..opts.rings {
        assert!(!sectors_differ(&m, k, alpha), "ring {k}");
    }
    // Per-bin Poisson noise ~ 1/sqrt(500) = 4.5 %: the CV stays within 3x of it.
    let mean = 20_000.0 / 40.0;
    assert!(m.summary.uniformity_cv < 3.0 / f64::sqrt(mean));
    assert!(m.summary.uniformity_cv_rings < 3.0 / f64::sqrt(mean * 8.0));
    let ratio = m.summary.centre_to_edge_ratio.expect("outer ring hit");
    assert!((ratio - 1.0).abs() < 4.0 * f64::sqrt(2.0 / (mean * 8.0)));
    // Half the impacts moved into sector 0 of their ring (same radius): rejected.
    for s in imp.iter_mut().step_by(2) {
        let r = s.x_m.hypot(s.y_m);
        let th = -PI + 0.5 * (2.0 * PI / opts.sectors as f64);
        (s.x_m, s.y_m) = (r * th.cos(), r * th.sin());
    }
    let m = map(&imp, 0.5, &opts);
    for k in 0..opts.rings {
        assert!(sectors_differ(&m, k, alpha), "ring {k}");
    }
    assert!(m.summary.uniformity_cv > 1.0);
    // The rings are untouched by a rotation: still uniform over the rings.
    assert!(m.summary.uniformity_cv_rings < 3.0 / f64::sqrt(mean * 8.0));
}

/// `per_bin` qualifying impacts at every bin's centre for the listed bins.
fn grid(
    opts: &MapOptions,
    per_bin: usize,
    a: f64,
    keep: impl Fn(usize) -> bool,
) -> Vec<ImpactSample> {
    let mut v = Vec::new();
    for k in 0..opts.rings {
        for j in 0..opts.sectors {
            if !keep(k * opts.sectors + j) {
                continue;
            }
            let r = 0.5 * (ring_edge_m(R, opts.rings, k) + ring_edge_m(R, opts.rings, k + 1));
            let th =
                0.5 * (sector_edge_rad(opts.sectors, j) + sector_edge_rad(opts.sectors, j + 1));
            for _ in 0..per_bin {
                let mut s = sample(r * th.cos(), r * th.sin());
                s.contact_radius_m = a;
                v.push(s);
            }
        }
    }
    v
}

#[test]
fn coverage_time_matches_the_closed_form() {
    let w = 0.5;
    let a = 2e-4;
    let per_bin = 30;
    let mut opts = MapOptions::default();
    let mut imp = grid(&opts, per_bin, a, |_| true);
    // Impacts below the threshold do not count.
    for s in grid(&opts, 5, 1e-3, |b| b % 3 == 0) {
        imp.push(ImpactSample {
            peak_stress_pa: 500e6,
            ..s
        });
    }
    let bin_area = PI * R * R / 40.0;
    let mu = per_bin as f64 / w * PI * a * a / bin_area;
    let m = map(&imp, w, &opts);
    let c = &m.summary.coverage_time_s;
    let t = c.value.expect("reached");
    let want = -(1.0 - opts.coverage_share).ln() / mu;
    assert!(rel(t, want) < 1e-9, "{t} {want}");
    assert_eq!(c.qualifying_impacts, 40 * per_bin);
    assert!(rel(c.footprint_mean_m2.expect("some"), PI * a * a) < 1e-12);
    let (lo, hi) = (c.lower.expect("lower"), c.upper.expect("upper"));
    assert!(lo <= t && t <= hi, "{lo} {t} {hi}");
    // Every bin's count at its Garwood bound: the closed form at those counts.
    let (nlo, nhi) = garwood_interval(per_bin as u64, 0.95);
    assert!(rel(hi, want * per_bin as f64 / nlo) < 1e-9);
    assert!(rel(lo, want * per_bin as f64 / nhi) < 1e-9);
    assert_eq!(c.attainable_share, 1.0);
    // The grid's outermost impacts sit mid outer ring (r = 18.94 mm): the rim caveat.
    let note = c.note.as_deref().expect("caveat");
    assert!(
        note.starts_with("caveat") && note.contains("18.94 mm"),
        "{note}"
    );

    // k = 2: P(N >= 2) = 1 - e^-x (1 + x) = share, solved here by Newton.
    opts.coverage_k = 2;
    let q = opts.coverage_share;
    let mut x: f64 = 3.0;
    for _ in 0..50 {
        let f = 1.0 - (-x).exp() * (1.0 + x) - q;
        let df = x * (-x).exp();
        x -= f / df;
    }
    let t2 = map(&imp, w, &opts)
        .summary
        .coverage_time_s
        .value
        .expect("k=2");
    assert!(rel(t2, x / mu) < 1e-9, "{t2} {}", x / mu);
    // And a higher k against the regularized gamma identity, share 0.5.
    opts.coverage_k = 5;
    opts.coverage_share = 0.5;
    let t5 = map(&imp, w, &opts)
        .summary
        .coverage_time_s
        .value
        .expect("k=5");
    let x5 = t5 * mu;
    let p: f64 = 1.0
        - (0..5)
            .map(|j| (-x5).exp() * x5.powi(j) / (1..=j).product::<i32>() as f64)
            .sum::<f64>();
    assert!((p - 0.5).abs() < 1e-9, "{p}");

    // Nothing hit beyond r = 0.95 R (balls of 2 mm in the 40 mm chamber), yet every bin
    // is hit: a value, with the rim caveat.
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let rim: Vec<_> = uniform_on_disc(&mut rng, 4000)
        .into_iter()
        .map(|s| ImpactSample {
            x_m: 0.95 * s.x_m,
            y_m: 0.95 * s.y_m,
            peak_stress_pa: 2000e6,
            ..s
        })
        .collect();
    let c = map(&rim, w, &MapOptions::default()).summary.coverage_time_s;
    assert!(c.value.is_some() && c.share_inside_farthest_impact < 0.9025 + 1e-9);
    assert!(
        c.note.as_deref().expect("caveat").contains("never hit"),
        "{:?}",
        c.note
    );

    // Zero-rate area beyond 1 - share: None with a note; bounds consistent.
    let opts = MapOptions::default();
    let inner = grid(&opts, per_bin, a, |b| b < opts.sectors); // ring 0 only: 20 %
    let c = map(&inner, w, &opts).summary.coverage_time_s;
    assert!(c.value.is_none() && c.upper.is_none());
    assert!(c
        .note
        .as_deref()
        .expect("note")
        .contains("never exceeds 20.0 %"));
    assert!((c.attainable_share - 0.2).abs() < 1e-12);
    // The empty bins' upper count bound (3.69) still bounds the time from below.
    assert!(c.lower.expect("lower") > 0.0);
    // 39 of 40 bins hit: 97.5 % > 95 % attainable; 38 of 40: exactly 95 %, not reached.
    let c39 = map(&grid(&opts, per_bin, a, |b| b != 0), w, &opts)
        .summary
        .coverage_time_s;
    assert!(c39.value.expect("39 bins") > want);
    let c38 = map(&grid(&opts, per_bin, a, |b| b > 1), w, &opts)
        .summary
        .coverage_time_s;
    assert!(c38.value.is_none() && c38.note.is_some());
}

#[test]
fn garwood_and_poisson_tail_reference_values() {
    // Tabulated exact 95 % Poisson limits.
    for (n, lo, hi) in [(0, 0.0, 3.6889), (1, 0.0253, 5.5716), (10, 4.7954, 18.3904)] {
        let (l, h) = garwood_interval(n, 0.95);
        assert!(
            (l - lo).abs() < 1e-3 && (h - hi).abs() < 1e-3,
            "{n}: {l} {h}"
        );
    }
    assert!((poisson_tail(2, 1.5) - (1.0 - (-1.5f64).exp() * 2.5)).abs() < 1e-14);
    assert_eq!(poisson_tail(3, 0.0), 0.0);
    assert_eq!(poisson_tail(1, f64::INFINITY), 1.0);
    assert!((poisson_tail(1000, 1000.0) - 0.5).abs() < 0.01);
}

#[test]
fn bad_input_is_refused_with_the_flag_and_range() {
    let ok = MapOptions::default();
    assert!(ok.validate().is_ok());
    let cases: Vec<(MapOptions, &str, &str)> = vec![
        (
            MapOptions {
                rings: 0,
                ..ok.clone()
            },
            "--map-rings",
            "1..=100",
        ),
        (
            MapOptions {
                sectors: 0,
                ..ok.clone()
            },
            "--map-sectors",
            "1..=360",
        ),
        (
            MapOptions {
                sectors: 361,
                ..ok.clone()
            },
            "--map-sectors",
            "1..=360",
        ),
        (
            MapOptions {
                coverage_k: 0,
                ..ok.clone()
            },
            "--coverage-k",
            "1..=1000",
        ),
        (
            MapOptions {
                coverage_share: 0.0,
                ..ok.clone()
            },
            "--coverage-share",
            "0 < share < 1",
        ),
        (
            MapOptions {
                coverage_share: 1.0,
                ..ok.clone()
            },
            "--coverage-share",
            "0 < share < 1",
        ),
        (
            MapOptions {
                coverage_share: 1.5,
                ..ok.clone()
            },
            "--coverage-share",
            "0 < share < 1",
        ),
        (
            MapOptions {
                coverage_share: f64::NAN,
                ..ok.clone()
            },
            "--coverage-share",
            "0 < share < 1",
        ),
        (
            MapOptions {
                coverage_stress_pa: -5e6,
                ..ok.clone()
            },
            "--coverage-stress-mpa = -5",
            ">= 0 MPa",
        ),
        (
            MapOptions {
                coverage_stress_pa: f64::NAN,
                ..ok.clone()
            },
            "--coverage-stress-mpa",
            ">= 0 MPa",
        ),
    ];
    for (o, flag, range) in cases {
        let e = substrate_map(&[], R, 0.5, 1.0, &o).expect_err("refused");
        let msg = e.to_string();
        assert!(msg.contains(flag) && msg.contains(range), "{msg}");
        assert_eq!(o.validate(), Err(e));
    }
    for (r, w, fast, field) in [
        (R, 0.0, 1.0, "window_s"),
        (R, -1.0, 1.0, "window_s"),
        (R, f64::NAN, 1.0, "window_s"),
        (0.0, 0.5, 1.0, "disc_radius_m"),
        (-R, 0.5, 1.0, "disc_radius_m"),
        (f64::INFINITY, 0.5, 1.0, "disc_radius_m"),
        (R, 0.5, -1.0, "fast_min_speed_m_per_s"),
    ] {
        let msg = substrate_map(&[], r, w, fast, &ok)
            .expect_err("refused")
            .to_string();
        assert!(msg.contains(field) && msg.contains("allowed"), "{msg}");
    }
    let mut bad = sample(0.0, 0.0);
    bad.contact_radius_m = f64::NAN;
    let msg = substrate_map(&[sample(0.0, 0.0), bad], R, 0.5, 1.0, &ok)
        .expect_err("refused")
        .to_string();
    assert!(
        msg.contains("impact 1") && msg.contains("contact_radius_m"),
        "{msg}"
    );
}

/// Paths of the JSON nulls in a value.
fn nulls(v: &serde_json::Value, path: String, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null => out.push(path),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| nulls(x, format!("{path}[{i}]"), out)),
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| nulls(x, format!("{path}.{k}"), out)),
        _ => {}
    }
}

#[test]
fn empty_input_gives_a_valid_map_without_nan() {
    let m = map(&[], 0.5, &MapOptions::default());
    assert!(m
        .bins
        .iter()
        .all(|b| b.impacts == 0 && b.impacts_per_s == 0.0));
    let s = &m.summary;
    assert_eq!(
        (s.impacts, s.uniformity_cv, s.uniformity_cv_rings),
        (0, 0.0, 0.0)
    );
    assert_eq!(s.centre_to_edge_ratio, None);
    assert!(s.coverage_time_s.value.is_none() && s.coverage_time_s.note.is_some());
    // serde_json writes a NaN or an infinity as null: only the optional fields may be.
    let json = serde_json::to_string(&m).expect("json");
    assert!(!json.contains("NaN"));
    let v: serde_json::Value = serde_json::from_str(&json).expect("parse");
    let mut found = Vec::new();
    nulls(&v, String::new(), &mut found);
    let allowed = [
        ".summary.centre_to_edge_ratio",
        ".summary.coverage_time_s.value",
        ".summary.coverage_time_s.lower",
        ".summary.coverage_time_s.upper",
        ".summary.coverage_time_s.footprint_mean_m2",
    ];
    for p in &found {
        assert!(allowed.contains(&p.as_str()), "null at {p}");
    }
    let back: SubstrateMap = serde_json::from_str(&json).expect("round trip");
    assert_eq!(back, m);
    // A populated map, covered everywhere: numbers everywhere, no note.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let full = map(&uniform_on_disc(&mut rng, 500), 0.5, &MapOptions::default());
    let v = serde_json::to_value(&full).expect("json");
    let mut found = Vec::new();
    nulls(&v, String::new(), &mut found);
    assert_eq!(found, [".summary.coverage_time_s.note"], "{found:?}");
    assert!(full.summary.coverage_time_s.value.is_some());
}

#[test]
fn csv_has_the_design_columns_first() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let m = map(&uniform_on_disc(&mut rng, 400), 0.5, &MapOptions::default());
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("substrate_map.csv");
    write_map_csv(&m, &path).expect("write");
    let mut r = csv::Reader::from_path(&path).expect("read");
    let head: Vec<String> = r
        .headers()
        .expect("headers")
        .iter()
        .map(String::from)
        .collect();
    let design = [
        "r_inner_m",
        "r_outer_m",
        "theta_lo_rad",
        "theta_hi_rad",
        "area_m2",
        "impacts_per_s",
        "fast_impacts_per_s",
        "stress_peak_mean_mpa",
        "stress_peak_p90_mpa",
        "stress_peak_max_mpa",
        "energy_j_per_m2_per_s",
    ];
    assert_eq!(&head[..design.len()], &design[..]);
    assert_eq!(
        &head[11..15],
        &["ring", "sector", "impacts", "onsets_per_m2_per_s"]
    );
    let rows: Vec<MapBin> = r.deserialize().collect::<Result<_, _>>().expect("rows");
    assert_eq!(rows, m.bins);
    assert!(!std::fs::read_dir(dir.path()).expect("dir").any(|e| e
        .expect("entry")
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));
}

/// The coverage notes read as they did before they were typed.
#[test]
fn coverage_refusals_read_as_before() {
    let e = coverage_solve(&[1.0, 0.0, 0.0, 0.0, 0.0], 1, 0.95).unwrap_err();
    assert!(matches!(e, MapError::Unattainable { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "bins holding 80.0 % of the disc area have no qualifying impact (rate 0), more than \
         1 - share = 5.0 %: the covered share never exceeds 20.0 %"
    );
    assert_eq!(
        MapError::Unrepresentable.to_string(),
        "the covered share is not reached in a representable time"
    );
}
