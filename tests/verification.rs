//! Verification of the DEM engine against closed-form results (Chung & Ooi 2011 tests 1–4,
//! damped linear oscillator, energy conservation) with the tolerances stated per test.

use bic::dem::impact::{run_impact, ImpactSpec, Target};
use bic::dem::law::{calibrate_linear, linear_restitution, DampingRule, LawKind, TensilePolicy};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn elastic(d: f64, v: f64, target: Target) -> ImpactSpec {
    let mut s = ImpactSpec::new(d, v, target, LawKind::Hertz);
    s.material.restitution = 1.0;
    s
}

/// Chung & Ooi test 1 (sphere–plane) and test 2 (sphere–sphere): elastic normal impact.
/// Max overlap, max force and contact time within 1 % of Hertz theory, default time step.
#[test]
fn chung_ooi_1_2_elastic_normal_impact() {
    for target in [Target::Wall, Target::Ball] {
        for &(d, v) in &[(0.005, 10.0), (0.005, 0.2), (0.001, 5.0), (0.025, 3.0)] {
            let r = run_impact(&elastic(d, v, target)).unwrap();
            let t = &r.theory;
            let e1 = rel(r.max_overlap_m, t.get("hertz_max_overlap_m").unwrap());
            let e2 = rel(r.max_force_n, t.get("hertz_max_force_n").unwrap());
            let e3 = rel(r.contact_time_s, t.get("hertz_contact_time_s").unwrap());
            println!(
                "{target:?} d={d} v={v}: overlap {e1:.2e} force {e2:.2e} time {e3:.2e} e={}",
                r.restitution
            );
            assert!(
                e1 < 0.01 && e2 < 0.01 && e3 < 0.01,
                "{target:?} d={d} v={v}: {e1} {e2} {e3}"
            );
            assert!(rel(r.restitution, 1.0) < 0.005);
        }
    }
}

/// Chung & Ooi test 3: restitution sweep. The output restitution is within 0.5 % of the
/// input, for both laws, both targets and both tensile policies (calibrated damping).
#[test]
fn chung_ooi_3_restitution_sweep() {
    for law in [LawKind::Hertz, LawKind::Linear] {
        for tensile in [TensilePolicy::Allow, TensilePolicy::Clip] {
            for target in [Target::Wall, Target::Ball] {
                for &e in &[0.2, 0.4, 0.5, 0.6, 0.8, 1.0] {
                    let mut s = ImpactSpec::new(0.005, 5.0, target, law);
                    s.material.restitution = e;
                    s.law.tensile = tensile;
                    if e < 0.3 {
                        // Very strong damping: the O(dt) onset/separation error of the
                        // dashpot needs ~400 steps per contact for 0.5 % (50: 0.7 %).
                        s.steps_per_contact = 400.0;
                    }
                    let r = run_impact(&s).unwrap();
                    let err = rel(r.restitution, e);
                    println!(
                        "{law:?} {tensile:?} {target:?} e_in={e} e_out={:.5} err={err:.2e}",
                        r.restitution
                    );
                    assert!(
                        err < 0.005,
                        "{law:?} {tensile:?} {target:?} e={e}: e_out={}",
                        r.restitution
                    );
                }
            }
        }
    }
}

/// Linear law: contact duration and restitution against the damped-oscillator formulas
/// (allow: t = pi / (w0 sqrt(1 - zeta^2)), e = exp(-zeta pi / sqrt(1 - zeta^2)); clip:
/// Schwager & Pöschel 2007), within 0.5 %; default time step (200 steps per contact).
#[test]
fn linear_law_matches_damped_oscillator() {
    for tensile in [TensilePolicy::Allow, TensilePolicy::Clip] {
        for target in [Target::Wall, Target::Ball] {
            let mut s = ImpactSpec::new(0.005, 10.0, target, LawKind::Linear);
            s.law.tensile = tensile;
            s.law.damping = DampingRule::Formula;
            let r = run_impact(&s).unwrap();
            let t = &r.theory;
            let et = rel(r.contact_time_s, t.get("linear_contact_time_s").unwrap());
            let ee = rel(r.restitution, t.get("linear_restitution").unwrap());
            println!(
                "{tensile:?} {target:?}: time err {et:.2e}, e err {ee:.2e} (e = {})",
                r.restitution
            );
            assert!(
                et < 0.005 && ee < 0.005,
                "{tensile:?} {target:?}: {et} {ee}"
            );
        }
    }
    // The paper's stiffness: ball–wall contact 0.86 us, ball–ball 0.61 us (reference.md).
    let w = run_impact(&ImpactSpec::new(0.005, 10.0, Target::Wall, LawKind::Linear)).unwrap();
    let b = run_impact(&ImpactSpec::new(0.005, 10.0, Target::Ball, LawKind::Linear)).unwrap();
    assert!(
        rel(w.contact_time_s, 0.86e-6) < 0.01,
        "{}",
        w.contact_time_s
    );
    assert!(
        rel(b.contact_time_s, 0.61e-6) < 0.01,
        "{}",
        b.contact_time_s
    );
}

/// The tensile-force choice and its effect on e: with the plain formula dashpot, clipping
/// the tensile force raises e for the linear law (0.5 -> 0.551 by the closed form), and the
/// simulation follows the closed form within 0.5 %.
#[test]
fn tensile_clipping_raises_restitution() {
    let zeta = calibrate_linear(0.5, TensilePolicy::Allow).unwrap();
    let e_clip = linear_restitution(zeta, TensilePolicy::Clip);
    assert!(e_clip > 0.55 && e_clip < 0.65, "{e_clip}");
    let mut s = ImpactSpec::new(0.005, 10.0, Target::Wall, LawKind::Linear);
    s.law.tensile = TensilePolicy::Clip;
    s.law.damping = DampingRule::Formula;
    s.steps_per_contact = 200.0;
    let r = run_impact(&s).unwrap();
    assert!(
        rel(r.restitution, e_clip) < 0.005,
        "{} vs {e_clip}",
        r.restitution
    );
    // Hertz: the formula beta gives a restitution off the requested value (documented);
    // calibration removes the offset.
    let mut h = ImpactSpec::new(0.005, 10.0, Target::Wall, LawKind::Hertz);
    h.law.tensile = TensilePolicy::Clip;
    h.law.damping = DampingRule::Formula;
    let rf = run_impact(&h).unwrap();
    h.law.damping = DampingRule::Calibrated;
    let rc = run_impact(&h).unwrap();
    println!(
        "hertz clip: formula e = {}, calibrated e = {}",
        rf.restitution, rc.restitution
    );
    assert!(rel(rc.restitution, 0.5) < 0.005);
    assert!(rf.restitution > rc.restitution);
}

/// Chung & Ooi test 4: oblique impact on a plane. In gross sliding (tan(theta) >
/// 3.5 mu (1 + e)) rigid-body theory gives v_t'/v_t = 1 - mu (1 + e) / tan(theta) and
/// omega' = 5 mu (1 + e) v_n / (2 R). Within 1 % (the lever arm is R - delta, up to 0.5 %
/// shorter than the rigid R). The tensile force is clipped here so that the friction
/// impulse is exactly mu times the normal impulse, as the theory assumes (with `Allow` the
/// slider sees only the compressive part: ~3 % more spin). Below the sliding limit the
/// tangential restitution stays in [-1, 1] and the spin below the rolling value.
#[test]
fn chung_ooi_4_oblique_impact() {
    for &e in &[1.0, 0.5] {
        for &ang in &[45.0, 60.0, 75.0, 85.0] {
            let mut s = ImpactSpec::new(0.005, 5.0, Target::Wall, LawKind::Hertz);
            s.material.restitution = e;
            s.material.friction = 0.1;
            s.law.tensile = TensilePolicy::Clip;
            s.angle_deg = ang;
            let r = run_impact(&s).unwrap();
            let t = &r.theory;
            let et = r.restitution_tangential.unwrap();
            let e1 = rel(et, t.sliding_restitution_tangential.unwrap());
            let e2 = rel(r.rebound_spin_rad_per_s, t.sliding_spin_rad_per_s.unwrap());
            println!("e={e} angle={ang}: e_t {et:.5} (err {e1:.2e}), spin err {e2:.2e}");
            assert!(e1 < 0.01 && e2 < 0.01, "e={e} angle={ang}: {e1} {e2}");
        }
        for &ang in &[5.0, 15.0] {
            let mut s = ImpactSpec::new(0.005, 5.0, Target::Wall, LawKind::Hertz);
            s.material.restitution = e;
            s.material.friction = 0.1;
            s.angle_deg = ang;
            let r = run_impact(&s).unwrap();
            let et = r.restitution_tangential.unwrap();
            let vt = 5.0 * ang.to_radians().sin();
            assert!((-1.0..=1.0).contains(&et), "{et}");
            assert!(r.rebound_spin_rad_per_s * 0.0025 <= vt * 1.001);
        }
    }
}

/// Peak contact stress: with the Hertz law the overlap- and force-based areas agree for an
/// elastic impact, and the mean pressure at 10 m/s ball–wall is ~5,700 MPa for any d
/// (reference.md), since Hertz pressure is size-independent at a given speed.
#[test]
fn hertz_peak_stress_is_size_independent() {
    let mut vals = Vec::new();
    for &d in &[0.001, 0.005, 0.025] {
        let r = run_impact(&elastic(d, 10.0, Target::Wall)).unwrap();
        let a = r.peak_stress_pa["hertz_overlap"];
        let b = r.peak_stress_pa["force_hertz"];
        assert!(rel(a, b) < 1e-3, "{a} {b}");
        vals.push(b);
    }
    for v in &vals {
        assert!(rel(*v, vals[1]) < 0.005, "{vals:?}");
        assert!(rel(*v, 5.7e9) < 0.02, "{vals:?}");
    }
}
