//! Unit tests of `feasibility`.

use super::*;
use crate::process::condition::Amount;

const MM: f64 = 1e-3;

fn ch() -> Chamber {
    Chamber::default()
}

/// Independent check of a placement: every centre in the centre region (within
/// TOUCH_TOL d) and every pair >= d (1 - TOUCH_TOL) apart; O(N^2) for small N, a cell
/// grid of pitch d for large N.
fn verify(pos: &[[f64; 3]], d: f64, c: &Chamber) -> Result<(), String> {
    let tol = TOUCH_TOL * d;
    let rho = c.radius_m - 0.5 * d + tol;
    let (z_lo, z_hi) = (0.5 * d - tol, c.height_m - 0.5 * d + tol);
    for (i, p) in pos.iter().enumerate() {
        if !(p[0].hypot(p[1]) <= rho && p[2] >= z_lo && p[2] <= z_hi) {
            return Err(format!("centre {i} {p:?} outside the centre region"));
        }
    }
    let dmin = d * (1.0 - TOUCH_TOL);
    let close = |a: &[f64; 3], b: &[f64; 3]| {
        let r2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2);
        r2 < dmin * dmin
    };
    if pos.len() <= 400 {
        for (i, p) in pos.iter().enumerate() {
            for (j, q) in pos[..i].iter().enumerate() {
                if close(p, q) {
                    return Err(format!("centres {i} and {j} overlap"));
                }
            }
        }
        return Ok(());
    }
    let cell = |v: f64| (v / d).floor() as i64;
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<usize>> =
        std::collections::HashMap::new();
    for (i, p) in pos.iter().enumerate() {
        grid.entry((cell(p[0]), cell(p[1]), cell(p[2])))
            .or_default()
            .push(i);
    }
    for (i, p) in pos.iter().enumerate() {
        let (cx, cy, cz) = (cell(p[0]), cell(p[1]), cell(p[2]));
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        for &j in v {
                            if j < i && close(p, &pos[j]) {
                                return Err(format!("centres {i} and {j} overlap"));
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// Expected fit class.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fit {
    /// Shown to fit by construction.
    Yes,
    /// Refused by a proven bound.
    No,
    /// Neither shown nor disproved (refused).
    Unknown,
    /// Invalid input.
    Invalid,
}

#[test]
fn verdict_table() {
    use Fit::*;
    let nan = f64::NAN;
    assert_verdicts(&[
        (
            25.0,
            2,
            No,
            Some(false),
            "balls",
            &["25 mm", "7.5 mm", "15 mm", "at most 1"],
        ),
        (
            39.0,
            1,
            Yes,
            Some(false),
            "d",
            &["39 mm", "1.0 mm", "19.5 mm", "26.667 mm"],
        ),
        (1.0, 15921, Yes, Some(true), "", &[]),
        (5.0, 125, Yes, Some(true), "", &[]),
        (5.0, 307, Yes, Some(true), "", &[]),
        (25.0, 1, Yes, Some(true), "", &[]),
        // ff 0.7 of 5 mm: 469 balls; the bed would stand 41.6 mm.
        (
            5.0,
            469,
            Unknown,
            Some(false),
            "balls",
            &["does not fit at random packing", "41.6 mm"],
        ),
        (
            22.0,
            3,
            No,
            None,
            "balls",
            &["22 mm", "9 mm", "12.649 mm", "18 mm", "at most 2"],
        ),
        (
            20.0,
            5,
            Unknown,
            Some(false),
            "balls",
            &["could not show that 5 balls", "found only 4"],
        ),
        (0.0, 1, Invalid, None, "d", &["0 mm"]),
        (nan, 1, Invalid, None, "d", &["NaN"]),
        (-3.0, 1, Invalid, None, "d", &["-3 mm"]),
        (f64::INFINITY, 1, Invalid, None, "d", &["inf"]),
        (5.0, 0, Invalid, None, "balls", &["0"]),
        (40.0, 1, Yes, Some(false), "d", &["40 mm", "0.0 mm"]),
        (
            45.0,
            1,
            No,
            None,
            "d",
            &["45 mm", "40.0 mm x 40.0 mm", "<= 40 mm"],
        ),
        (1e3, 10, No, None, "d", &["1000 mm"]),
    ]);
}

/// Few large balls: constructed and with room at random packing, but bic's free-fall fill
/// decides (the design's jammed conditions and their neighbours that ran).
#[test]
fn verdict_table_large_balls() {
    use Fit::*;
    assert_verdicts(&[
        // Constructed and room at random packing, but bic's fill jams (4 of 4 seeds).
        (
            20.0,
            4,
            Yes,
            Some(true),
            "balls",
            &[
                "free-fall fill",
                "43.0 mm high",
                "3.0 mm above",
                "at most 3",
            ],
        ),
        (20.0, 3, Yes, Some(true), "", &[]),
        (
            15.0,
            11,
            Yes,
            Some(true),
            "balls",
            &["free-fall fill", "42.1 mm high", "at most 9 balls"],
        ),
        (15.0, 9, Yes, Some(true), "", &[]),
    ]);
}

/// (d mm, balls, fit, room ok (None: not asserted), field ("": feasible), texts of the
/// refusal)
type Case<'a> = (f64, usize, Fit, Option<bool>, &'a str, &'a [&'a str]);

/// Check each case's verdict, field and refusal texts.
fn assert_verdicts(cases: &[Case]) {
    use Fit::*;
    for &(d_mm, n, want_fit, want_room, field, texts) in cases {
        let f = check(d_mm * MM, n, &ch());
        let got = if f.input_error.is_some() {
            Invalid
        } else {
            match f.fit.as_ref().unwrap() {
                FitVerdict::DoesNotFit { .. } => No,
                FitVerdict::Unknown { .. } => Unknown,
                FitVerdict::Fits { .. } => Yes,
            }
        };
        let room_ok = f.room.map(|r| r.ok);
        println!(
            "{d_mm} mm x {n}: fit {got:?}, room ok {room_ok:?}, feasible {}\n    {}",
            f.is_feasible(),
            f.refusal().unwrap_or_else(|| f.to_string())
        );
        assert_eq!(got, want_fit, "{d_mm} mm x {n}: {f:?}");
        if want_room.is_some() {
            assert_eq!(room_ok, want_room, "{d_mm} mm x {n}: {f:?}");
        }
        let feasible = field.is_empty();
        assert!(!feasible || (want_fit == Yes && want_room == Some(true)));
        assert_eq!(f.is_feasible(), feasible, "{d_mm} mm x {n}");
        if feasible {
            assert!(f.refusal().is_none());
            assert_eq!(f.field(), None);
            continue;
        }
        let r = f.refusal().unwrap();
        assert_eq!(f.field(), Some(field), "{d_mm} mm x {n}: {r}");
        if want_fit != Invalid {
            assert!(r.contains(" mm"), "{r}");
        }
        for t in texts {
            assert!(r.contains(t), "{d_mm} mm x {n}: {t:?} not in {r:?}");
        }
    }
}

#[test]
fn bound_examples() {
    // 2 x 25 mm: rho 7.5, h 15, s_z = 20 > 15: at most one ball, bound (b).
    match fit(25.0 * MM, 2, &ch()) {
        FitVerdict::DoesNotFit {
            bound: Bound::VerticalSeparation { s_z_m },
            max_balls: 1,
        } => assert!((s_z_m - 0.020).abs() < 1e-9, "{s_z_m}"),
        v => panic!("{v:?}"),
    }
    // 3 x 22 mm: rho 9, h 18, s_z = 12.65: at most 2, bound (b); and 2 fit.
    match fit(22.0 * MM, 3, &ch()) {
        FitVerdict::DoesNotFit {
            bound: Bound::VerticalSeparation { s_z_m },
            max_balls: 2,
        } => assert!((s_z_m - 0.012649).abs() < 1e-6, "{s_z_m}"),
        v => panic!("{v:?}"),
    }
    assert!(matches!(fit(22.0 * MM, 2, &ch()), FitVerdict::Fits { .. }));
    // 4 x 20 mm: two layers of two, touching everywhere.
    let p = placement(20.0 * MM, &ch(), 4).unwrap();
    assert_eq!(p.positions.len(), 4);
    verify(&p.positions, 20.0 * MM, &ch()).unwrap();
    // 5 x 20 mm: only the volume bound applies (12), the constructions find 4.
    match fit(20.0 * MM, 5, &ch()) {
        FitVerdict::Unknown {
            constructed: 4,
            upper_bound: 12,
            bound: Bound::Volume,
        } => {}
        v => panic!("{v:?}"),
    }
    // Bound (c): a flat chamber (40 mm wide, 12 mm tall) and 10 mm balls: h = 2 mm,
    // s = sqrt(100 - 4) = 9.80 mm, rho = 15 mm: N <= floor((1 + 30/9.80)^2) = 16.
    let flat = Chamber {
        radius_m: 0.020,
        height_m: 0.012,
    };
    let ub = upper_bound(10.0 * MM, &flat);
    assert!(
        matches!(ub.bound, Bound::HorizontalSeparation { .. }),
        "{ub:?}"
    );
    assert_eq!(ub.max_balls, 16);
}

#[test]
fn dixon_branches_meet() {
    let f = packing_fraction_dixon;
    assert!((f(0.5) - f(0.5 + 1e-12)).abs() < 1e-3);
    assert!((f(0.536) - f(0.536 + 1e-12)).abs() < 1e-3);
    assert!((f(0.025) - 0.5985).abs() < 1e-4, "{}", f(0.025));
    assert!((f(0.125) - 0.5873).abs() < 1e-4, "{}", f(0.125));
    for i in 0..=1000 {
        let x = i as f64 / 1000.0;
        let phi = f(x);
        assert!(phi > 0.3 && phi <= 0.667 + 1e-12, "{x}: {phi}");
        assert!(x > 0.94 || phi <= 0.6, "{x}: {phi}");
    }
    assert!((f(1.0) - 0.667).abs() < 1e-12);
    assert_eq!(f(f64::NAN), 0.6);
}

#[test]
fn room_numbers() {
    // 307 x 5 mm: phi 0.587, bed 27.2 mm, 12.8 mm free of the 10 mm needed.
    let r = room(5.0 * MM, 307, &ch());
    assert!((r.bed_height_m - 0.02722).abs() < 5e-5, "{r:?}");
    assert!(r.ok);
    // K is consistent with the predicate.
    assert!(room(5.0 * MM, r.max_balls, &ch()).ok);
    assert!(!room(5.0 * MM, r.max_balls + 1, &ch()).ok);
    // 1 x 39 mm: bed 39 mm, 1 mm free, needs 19.5 mm.
    let r = room(39.0 * MM, 1, &ch());
    assert!((r.free_height_m - 0.001).abs() < 1e-12 && !r.ok && r.max_balls == 0);
}

/// Every condition a 0.60 solid-fraction cap rejects at d <= 20 mm is refused here too
/// (feasibility is monotone in N, so the smallest rejected count suffices).
#[test]
fn at_least_as_strict_as_a_solid_fraction_cap() {
    const MAX_SOLID_FRACTION: f64 = 0.60;
    let v = ch().volume_m3();
    for i in 1..=200 {
        let d = i as f64 * 0.1 * MM;
        let v_ball = PI / 6.0 * d.powi(3);
        let n = (MAX_SOLID_FRACTION * v / v_ball).floor() as usize + 1;
        assert!(n as f64 * v_ball / v > MAX_SOLID_FRACTION);
        assert!(!check(d, n, &ch()).is_feasible(), "{} mm x {n}", d / MM);
        assert!(max_feasible_balls(d, &ch()) < n);
    }
    // And through Condition: ff 0.7 of 5 mm is refused.
    let c = Condition::paper(5.0 * MM, Amount::FillFraction(0.7)).unwrap();
    assert!(require(&c).is_err());
    let c = Condition::paper(5.0 * MM, Amount::FillFraction(0.55)).unwrap();
    let e = require(&c).unwrap_err();
    assert_eq!(e.field, "balls");
    assert!(
        e.to_string().starts_with("infeasible balls: a bed of"),
        "{e}"
    );
    let c = Condition::paper(5.0 * MM, Amount::Balls(125)).unwrap();
    assert!(require(&c).is_ok());
}

/// Every Fits verdict comes with a verified placement, no DoesNotFit case has a
/// constructed placement of >= N, and the largest construction never beats the bound.
#[test]
fn bounds_and_constructions_agree() {
    let ns: Vec<usize> = vec![
        1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16, 20, 25, 32, 40, 50, 64, 80, 100, 128, 160, 200,
        256, 320, 400, 512, 640, 800, 1000, 1280, 1600, 2000,
    ];
    let (mut fits, mut nofit, mut unknown) = (0, 0, 0);
    for i in 2..=60 {
        let d = i as f64 * 0.5 * MM;
        let full = placement(d, &ch(), usize::MAX).unwrap();
        verify(&full.positions, d, &ch()).unwrap_or_else(|e| panic!("{} mm: {e}", d / MM));
        let ub = upper_bound(d, &ch());
        assert!(
            full.positions.len() <= ub.max_balls,
            "{} mm: built {} > bound {ub:?}",
            d / MM,
            full.positions.len()
        );
        for &n in &ns {
            match fit(d, n, &ch()) {
                FitVerdict::Fits {
                    method,
                    constructed,
                    ..
                } => {
                    fits += 1;
                    assert!(constructed >= n);
                    let p = placement(d, &ch(), n).unwrap();
                    assert_eq!(p.method, method);
                    assert_eq!(p.positions.len(), n, "{} mm x {n}", d / MM);
                    verify(&p.positions, d, &ch())
                        .unwrap_or_else(|e| panic!("{} mm x {n}: {e}", d / MM));
                }
                FitVerdict::DoesNotFit { max_balls, .. } => {
                    nofit += 1;
                    assert!(max_balls < n);
                    assert!(full.positions.len() < n, "{} mm x {n}", d / MM);
                }
                FitVerdict::Unknown {
                    constructed,
                    upper_bound,
                    ..
                } => {
                    unknown += 1;
                    assert!(constructed < n && n <= upper_bound);
                    assert_eq!(constructed, full.positions.len());
                }
            }
        }
    }
    println!("grid: {fits} fit, {nofit} do not fit, {unknown} unknown");
    assert!(fits > 0 && nofit > 0);
}

#[test]
fn large_placement_verifies() {
    // 15,921 x 1 mm, and the largest 1 mm and 2 mm placements, on the cell grid.
    let p = placement(1.0 * MM, &ch(), 15921).unwrap();
    assert_eq!(p.positions.len(), 15921);
    verify(&p.positions, 1.0 * MM, &ch()).unwrap();
    for d in [1.0, 2.0, 3.3] {
        let p = placement(d * MM, &ch(), usize::MAX).unwrap();
        verify(&p.positions, d * MM, &ch()).unwrap();
        println!(
            "{d} mm: largest construction {} ({:?}, {})",
            p.positions.len(),
            p.method,
            p.variant
        );
    }
}

#[test]
fn never_panics() {
    let odd = [
        0.0,
        -0.0,
        -1.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e-300,
        1e-12,
        1e-7,
        f64::MIN_POSITIVE,
        0.04,
        0.0400000001,
        1e300,
        f64::MAX,
    ];
    let chambers = [
        ch(),
        Chamber {
            radius_m: f64::NAN,
            height_m: 0.04,
        },
        Chamber {
            radius_m: 0.02,
            height_m: 0.0,
        },
        Chamber {
            radius_m: 1e-9,
            height_m: 1e9,
        },
    ];
    for c in &chambers {
        for &d in &odd {
            for n in [0, 1, 2, 1000, usize::MAX] {
                let f = check(d, n, c);
                let _ = f.refusal();
                let _ = serde_json::to_string(&f).unwrap();
                let _ = max_feasible_balls(d, c);
            }
        }
    }
    let f = check(f64::NAN, 3, &ch());
    assert_eq!(f.field(), Some("d"));
    let f = check(0.005, 3, &chambers[1]);
    assert_eq!(f.field(), Some("chamber radius"));
}

#[test]
fn json_round_trip_and_display() {
    for (d_mm, n) in [
        (5.0, 125),
        (25.0, 2),
        (20.0, 5),
        (39.0, 1),
        (45.0, 1),
        (5.0, 0),
    ] {
        let f = check(d_mm * MM, n, &ch());
        let j = serde_json::to_string(&f).unwrap();
        let back: Feasibility = serde_json::from_str(&j).unwrap();
        assert_eq!(back, f, "{j}");
    }
    let s = check(5.0 * MM, 125, &ch()).to_string();
    assert!(
        s.starts_with("feasible: 125 balls of 5 mm placed by construction"),
        "{s}"
    );
    let s = check(25.0 * MM, 2, &ch()).to_string();
    assert!(
        s.starts_with("infeasible: 2 balls of 25 mm do not fit"),
        "{s}"
    );
}

#[test]
fn json_shape() {
    let f = check(5.0 * MM, 125, &ch());
    let j = serde_json::to_value(&f).unwrap();
    assert_eq!(j["fit"]["verdict"], "fits");
    let Some(FitVerdict::Fits { method, .. }) = f.fit else {
        panic!("{f:?}")
    };
    assert_eq!(j["fit"]["method"], method.as_str());
    assert!(j["room"]["phi"].as_f64().unwrap() > 0.58);
    let j = serde_json::to_value(check(25.0 * MM, 2, &ch())).unwrap();
    assert_eq!(j["fit"]["verdict"], "does_not_fit");
    assert_eq!(j["fit"]["bound"], "vertical_separation");
    assert_eq!(j["fit"]["max_balls"], 1);
}

#[test]
fn max_feasible_table() {
    println!(
        "{:>6} {:>8} {:>7} {:>8} {:>8} {:>6}",
        "d mm", "max N", "ff", "room K", "built", "phi"
    );
    let mut best_ff: (f64, f64) = (0.0, 0.0);
    for d_mm in [1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 25.0, 26.0, 27.0] {
        let d = d_mm * MM;
        let n = max_feasible_balls(d, &ch());
        let r = room(d, 1, &ch());
        let built = placement(d, &ch(), usize::MAX).map_or(0, |p| p.positions.len());
        let ff = n as f64 * PI / 6.0 * d.powi(3) / consts::FF_REFERENCE_VOLUME_M3;
        println!(
            "{d_mm:>6} {n:>8} {ff:>7.3} {:>8} {built:>8} {:>6.3}",
            r.max_balls, r.phi
        );
        if n > 0 {
            assert!(check(d, n, &ch()).is_feasible(), "{d_mm} x {n}");
        }
        assert!(!check(d, n + 1, &ch()).is_feasible(), "{d_mm} x {}", n + 1);
        if ff > best_ff.1 {
            best_ff = (d_mm, ff);
        }
    }
    // Largest feasible ff over d (0.1 mm steps).
    let mut top = (0.0, 0usize, 0.0);
    for i in 1..=300 {
        let d = i as f64 * 0.1 * MM;
        let n = max_feasible_balls(d, &ch());
        let ff = n as f64 * PI / 6.0 * d.powi(3) / consts::FF_REFERENCE_VOLUME_M3;
        if ff > top.2 {
            top = (d / MM, n, ff);
        }
    }
    println!(
        "largest feasible ff: {:.3} ({} balls of {:.1} mm); of the table: {:.3} at {} mm",
        top.2, top.1, top.0, best_ff.1, best_ff.0
    );
}

/// The fill model against the DEM fills it was fitted to (data/dem/fill/fills.csv,
/// `bench/fill/run.sh`): refitting the two coefficients by least squares on the median
/// settled top of every multi-layer condition gives the constants, and the check refuses
/// every condition whose fill jammed in at least half its seeds while passing every one
/// that never jammed (where the room at random packing passes).
#[test]
fn fill_model_reproduces_the_dem_fills() {
    use std::collections::BTreeMap;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/dem/fill/fills.csv");
    let text = std::fs::read_to_string(path).unwrap();
    // (d in um, balls) -> (tops in mm, jammed seeds)
    let mut by: BTreeMap<(u64, usize), (Vec<f64>, usize)> = BTreeMap::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let d_mm: f64 = f[0].parse().unwrap();
        let e = by
            .entry(((d_mm * 1e3).round() as u64, f[1].parse().unwrap()))
            .or_default();
        e.0.push(f[3].parse().unwrap());
        e.1 += (f[4] == "1") as usize;
    }
    assert!(by.len() >= 40, "{} conditions", by.len());
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        }
    };
    // Least squares of median top = a h_rcp + b d over the multi-layer conditions.
    let (mut s11, mut s12, mut s22, mut t1, mut t2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut rows = Vec::new();
    for (&(d_um, n), (tops, _)) in &by {
        let d = d_um as f64 * 1e-6;
        let med = median(tops) * MM;
        if med <= d * (1.0 + 1e-6) {
            continue;
        }
        let h = room(d, n, &ch()).bed_height_m;
        (s11, s12, s22) = (s11 + h * h, s12 + h * d, s22 + d * d);
        (t1, t2) = (t1 + h * med, t2 + d * med);
        rows.push((h, d, med));
    }
    let det = s11 * s22 - s12 * s12;
    let a = (t1 * s22 - t2 * s12) / det;
    let b = (s11 * t2 - s12 * t1) / det;
    let rms = (rows
        .iter()
        .map(|(h, d, m)| (m - a * h - b * d).powi(2))
        .sum::<f64>()
        / rows.len() as f64)
        .sqrt();
    println!(
        "{} multi-layer conditions: a = {a:.4}, b = {b:.4}, rms {:.3} mm",
        rows.len(),
        rms / MM
    );
    assert!((a - consts::FILL_BULK_FACTOR).abs() < 1e-3, "a = {a}");
    assert!((b - consts::FILL_TOP_PER_D).abs() < 1e-3, "b = {b}");
    assert!(
        (rms - consts::FILL_CLEARANCE_M).abs() < 0.01e-3,
        "rms = {rms}"
    );
    for (&(d_um, n), (tops, jams)) in &by {
        let d = d_um as f64 * 1e-6;
        let c = check(d, n, &ch());
        let fill = c.fill.unwrap();
        println!(
            "{:>5} mm x {n:>5}: median top {:5.1} mm, jammed {jams}/{}, fill estimate {:5.1} mm, feasible {}",
            d / MM,
            median(tops),
            tops.len(),
            fill.height_m / MM,
            c.is_feasible()
        );
        if 2 * jams >= tops.len() {
            assert!(
                !c.is_feasible(),
                "{} mm x {n} jammed {jams}/{}",
                d / MM,
                tops.len()
            );
        }
        if *jams == 0 && c.room.unwrap().ok {
            assert!(fill.ok, "{} mm x {n} never jammed", d / MM);
        }
    }
}
