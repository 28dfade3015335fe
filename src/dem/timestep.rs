//! Time-step selection: contact duration estimates, explicit-scheme stability bounds and
//! the paper's rule.

use super::contact::{hertz_dimensionless, linear_duration, ContactLaw, LawKind};

/// Hertz elastic impact closed forms (Johnson 1985, section 11.4): for effective mass m*,
/// radius R*, modulus E* and approach speed v:
/// delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), F_max = (4/3) E* sqrt(R*) delta_max^1.5,
/// t_c = 2 I delta_max / v with I = int_0^1 (1 - x^(5/2))^(-1/2) dx = 1.47164
/// (= (2/5) B(2/5, 1/2)).
pub fn hertz_elastic_impact(m_eff: f64, r_eff: f64, e_star: f64, v: f64) -> (f64, f64, f64) {
    let dmax = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    let fmax = 4.0 / 3.0 * e_star * r_eff.sqrt() * dmax.powf(1.5);
    let tc = 2.0 * HERTZ_DURATION_INTEGRAL * dmax / v;
    (dmax, fmax, tc)
}

/// int_0^1 (1 - x^(5/2))^(-1/2) dx = (2/5) Gamma(2/5) Gamma(1/2) / Gamma(9/10).
pub const HERTZ_DURATION_INTEGRAL: f64 = 1.471_643;

/// Characteristic scales of one pairing at approach speed v_ref.
#[derive(Clone, Copy, Debug)]
pub struct ContactScales {
    /// Duration of a normal impact at v_ref (s), including the damping.
    pub duration_s: f64,
    /// Largest stable explicit step (s): 2 / omega_max with the damping correction
    /// (sqrt(1 + zeta^2) - zeta), omega_max over the normal and tangential modes.
    pub stable_dt_s: f64,
}

/// Duration and stability bound of a ball–ball (or ball–wall, `rj = inf`, `mj = inf`) contact.
pub fn scales(law: &ContactLaw, ri: f64, rj: f64, mi: f64, mj: f64, v_ref: f64) -> ContactScales {
    let (r_eff, r_lin) = law.radii(ri, rj);
    let m_eff = super::material::harmonic(mi, mj);
    // Tangential mode of a sphere: effective mass 2/7 m* (rolling coupling).
    let m_tan = 2.0 / 7.0 * m_eff;
    match law.kind {
        LawKind::Linear => {
            let kn = law.linear_kn(r_lin);
            let w0 = (kn / m_eff).sqrt();
            let wt = (kn * law.linear_shear_ratio / m_tan).sqrt();
            let z = law.zeta;
            let wmax = w0.max(wt);
            ContactScales {
                duration_s: linear_duration(z, law.tensile) / w0,
                stable_dt_s: 2.0 / wmax * ((1.0 + z * z).sqrt() - z),
            }
        }
        LawKind::Hertz => {
            let (dmax, _, _) = hertz_elastic_impact(m_eff, r_eff, law.e_star_pa, v_ref);
            // Dimensionless duration with damping; length scale delta_max / X_max.
            let (_, tau, xmax) = hertz_dimensionless(law.beta, law.tensile);
            let l = dmax / 1.25f64.powf(0.4);
            let duration = tau * l / v_ref;
            let _ = xmax;
            let sn = 2.0 * law.e_star_pa * (r_eff * dmax).sqrt();
            let st = 8.0 * law.g_star_pa * (r_eff * dmax).sqrt();
            let wmax = (sn / m_eff).sqrt().max((st / m_tan).sqrt());
            let z = law.beta;
            ContactScales {
                duration_s: duration,
                stable_dt_s: 2.0 / wmax * ((1.0 + z * z).sqrt() - z),
            }
        }
    }
}

/// The paper's rule dt = 2 sqrt(m / Kn) (its eq. in section 2.1, ref. [11]).
pub fn paper_dt(mass: f64, kn: f64) -> f64 {
    2.0 * (mass / kn).sqrt()
}

/// Steps across the shortest contact that resolve one impact, per law (`bic impact` and the
/// verification tests).
///
/// Hertz: 50 steps give duration, peak force and restitution within 0.3 % for e >= 0.4 (the
/// force starts from zero; very strong damping, e = 0.2, needs ~400 steps for 0.5 %).
/// Linear (Voigt): the dashpot force jumps to c v at first touch and back at separation, so
/// the step-sampled impulse carries an O(dt) error; 200 steps keep duration and restitution
/// within 0.35 % for ball–ball, the harder case (100 steps: 0.7 %). Measured in
/// tests/verification.rs.
pub fn impact_steps_per_contact(kind: LawKind) -> f64 {
    match kind {
        LawKind::Hertz => 50.0,
        LawKind::Linear => 200.0,
    }
}

/// Default steps across the shortest contact of a process run, per law: the cheapest
/// setting whose process statistics (peak-stress mean, p90, p99, max, fast-impact mean,
/// impacts per second, KE at collision) agree with 200 steps within 1 % or the seed
/// spread (docs/accuracy.md, `bench/convergence/`). Hertz: 20 (10 and 15 miss on the KE
/// at collision at 5 mm). Linear: the impact resolution until its study is complete.
pub fn default_steps_per_contact(kind: LawKind) -> f64 {
    match kind {
        LawKind::Hertz => DEFAULT_STEPS_PER_CONTACT,
        LawKind::Linear => impact_steps_per_contact(kind),
    }
}

/// The Hertz process default (docs/accuracy.md), also printed in messages.
pub const DEFAULT_STEPS_PER_CONTACT: f64 = 20.0;

/// Default steps across the fastest settling contact (free fall over the column): the
/// setting every run of the convergence study settled at (docs/accuracy.md); the settled
/// packing is erased by the first vibration cycles.
pub const DEFAULT_SETTLE_STEPS_PER_CONTACT: f64 = 10.0;
