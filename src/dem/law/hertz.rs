//! Hertz–Mindlin with the damping of Tsuji et al. (1992), in the form LIGGGHTS uses
//! (`model hertz`, Di Renzo & Di Maio 2004): S_n = 2 E* sqrt(R* delta),
//! S_t = 8 G* sqrt(R* delta), elastic Fn = (2/3) S_n delta,
//! gamma_n,t = 2 sqrt(5/6) beta sqrt(S_n,t m*).

use super::{
    formula_beta, solve_decreasing, Coefs, ContactLaw, ContactForce, ContactModel, DampingRule, LawCoefs,
};
use super::{LawConst, Normal, TensilePolicy};
use crate::dem::error::Error;
use crate::dem::impact::{ImpactTheory, LawTheory, Shown};
use crate::dem::lane::Lane;
use crate::dem::timestep::ContactScales;

#[derive(Clone, Copy, Debug, Default)]
pub struct Hertz;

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
pub const HERTZ_DURATION_INTEGRAL: f64 = 1.471_637_592_162_352;

impl ContactModel for Hertz {
    fn damping(&self, e: f64, rule: DampingRule, tensile: TensilePolicy) -> Result<f64, Error> {
        match rule {
            DampingRule::Formula => Ok(formula_beta(e)),
            DampingRule::Calibrated => calibrate_hertz(e, tensile),
        }
    }

    fn coefs(&self, law: &ContactLaw, r_eff: f64, _r_lin: f64, m_eff: f64) -> LawCoefs {
        let sr = r_eff.sqrt();
        let g = 2.0 * (5.0f64 / 6.0).sqrt() * law.damping * m_eff.sqrt();
        let sn = 2.0 * law.e_star_pa * sr;
        let st = 8.0 * law.g_star_pa * sr;
        Coefs {
            kn: 2.0 / 3.0 * sn,
            cn: g * sn.sqrt(),
            kt: st,
            ct: g * st.sqrt(),
        }
    }

    fn potential(&self, law: &ContactLaw, delta: f64, _: f64, r_eff: f64, _r_lin: f64) -> f64 {
        0.4 * law.hertz_k(r_eff) * delta.powf(2.5)
    }

    fn scales(
        &self,
        law: &ContactLaw,
        r_eff: f64,
        _r_lin: f64,
        m_eff: f64,
        v_ref: f64,
    ) -> ContactScales {
        let (dmax, _, _) = hertz_elastic_impact(m_eff, r_eff, law.e_star_pa, v_ref);
        // Dimensionless duration with damping; length scale delta_max / X_max.
        let (_, tau, _) = hertz_dimensionless(law.damping, law.tensile);
        let duration = tau * (dmax / 1.25f64.powf(0.4)) / v_ref;
        // Tangential mode of a sphere: effective mass 2/7 m* (rolling coupling).
        let m_tan = 2.0 / 7.0 * m_eff;
        let sn = 2.0 * law.e_star_pa * (r_eff * dmax).sqrt();
        let st = 8.0 * law.g_star_pa * (r_eff * dmax).sqrt();
        let wmax = (sn / m_eff).sqrt().max((st / m_tan).sqrt());
        let z = law.damping;
        ContactScales {
            duration_s: duration,
            stable_dt_s: 2.0 / wmax * ((1.0 + z * z).sqrt() - z),
        }
    }

    fn theory(
        &self,
        law: &ContactLaw,
        r_eff: f64,
        _r_lin: f64,
        m_eff: f64,
        v: f64,
        t: &mut ImpactTheory,
    ) {
        let (a, _, c) = hertz_elastic_impact(m_eff, r_eff, law.e_star_pa, v);
        // The peak force is the law's own elastic force at the peak overlap (vn = 0
        // there), through the same `normal` the engine runs: one formula, not a copy.
        let k = self.coefs(law, r_eff, r_eff, m_eff);
        let at_peak = LawConst {
            k,
            friction: law.friction,
            clip: false,
            dt: 0.0,
            e_star_pa: law.e_star_pa,
            yield_pressure_pa: f64::INFINITY,
        };
        let b = <Hertz as ContactForce>::normal::<f64>(&at_peak, a, 0.0, 0.0).fn_n;
        t.law = Some(
            LawTheory::new("elastic Hertz theory")
                .with("hertz_max_overlap_m", "overlap", a, "m", Shown::Sci(4))
                .with("hertz_max_force_n", "force", b, "N", Shown::Sci(4))
                .with("hertz_contact_time_s", "time", c, "s", Shown::Sci(4)),
        );
    }

    /// 50 steps give duration, peak force and restitution within 0.3 % for e >= 0.4 (the
    /// force starts from zero; very strong damping, e = 0.2, needs ~400 steps for 0.5 %;
    /// tests/verification.rs).
    fn impact_steps_per_contact(&self) -> f64 {
        50.0
    }

    /// The cheapest setting whose process statistics agree with 200 steps within 1 % or
    /// the seed spread (docs/accuracy.md); 10 and 15 miss on the KE at collision at 5 mm.
    fn default_steps_per_contact(&self) -> f64 {
        crate::dem::timestep::DEFAULT_STEPS_PER_CONTACT
    }
}

impl ContactForce for Hertz {
    /// With s = sqrt(delta), q = sqrt(s): Fn = kn s delta - cn q vn, kt s, ct q.
    #[inline(always)]
    fn normal<L: Lane>(c: &LawConst<L>, delta: L, vn: L, state: L) -> Normal<L> {
        let k = &c.k;
        let s = delta.sqrt();
        let q = s.sqrt();
        Normal {
            fn_n: k.kn * s * delta - k.cn * q * vn,
            kt: k.kt * s,
            ct: k.ct * q,
            s: state,
        }
    }
}

/// Outcome of the dimensionless Hertz–Tsuji contact X'' = -X^1.5 - sqrt(5) beta X^0.25 X'
/// (X'(0) = 1; the scaling makes restitution independent of speed and size).
/// Returns (restitution, duration, max overlap) in dimensionless units.
///
/// One integration is ~16,000 RK4 steps (~1.5 ms); it depends on (beta, tensile) alone,
/// and a run asks for the same few values many times (the damping calibration's root
/// search, the contact scales of every dt and skin choice, every row of a sweep), so
/// results are kept for the process.
pub fn hertz_dimensionless(beta: f64, tensile: TensilePolicy) -> (f64, f64, f64) {
    use std::sync::{Mutex, OnceLock};
    type Memo = Mutex<Vec<((u64, bool), (f64, f64, f64))>>;
    static MEMO: OnceLock<Memo> = OnceLock::new();
    let key = (beta.to_bits(), tensile == TensilePolicy::Clip);
    let memo = MEMO.get_or_init(|| Mutex::new(Vec::new()));
    if let Some(&(_, r)) = memo.lock().expect("memo").iter().find(|(k, _)| *k == key) {
        return r;
    }
    let r = integrate_hertz_dimensionless(beta, tensile);
    let mut m = memo.lock().expect("memo");
    if m.len() < 4096 {
        m.push((key, r));
    }
    r
}

fn integrate_hertz_dimensionless(beta: f64, tensile: TensilePolicy) -> (f64, f64, f64) {
    let c = 5.0f64.sqrt() * beta;
    let acc = |x: f64, v: f64| {
        let xp = x.max(0.0);
        let mut f = xp * xp.sqrt() + c * xp.sqrt().sqrt() * v;
        if tensile == TensilePolicy::Clip && f < 0.0 {
            f = 0.0;
        }
        -f
    };
    let h = 2.0e-4;
    let (mut x, mut v, mut t, mut xmax) = (0.0f64, 1.0f64, 0.0f64, 0.0f64);
    for _ in 0..1_000_000 {
        // Classic RK4.
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        xmax = xmax.max(xn);
        let ended = xn <= 0.0 || (tensile == TensilePolicy::Clip && acc(xn, vn) == 0.0 && vn < 0.0);
        if ended {
            // Linear interpolation of the end instant on x (or on the force for Clip).
            let frac = if xn <= 0.0 { x / (x - xn) } else { 1.0 };
            let vend = v + frac * (vn - v);
            return (-vend, t + frac * h, xmax);
        }
        x = xn;
        v = vn;
        t += h;
    }
    (0.0, t, xmax)
}

/// |beta| that gives restitution `e` for the Hertz–Tsuji law under `tensile`.
pub fn calibrate_hertz(e: f64, tensile: TensilePolicy) -> Result<f64, Error> {
    if e >= 1.0 {
        return Ok(0.0);
    }
    // The linear-oscillator formula is within 1e-5 of the root without clipping
    // (LIGGGHTS' rule) and below it with clipping.
    let guess = formula_beta(e);
    solve_decreasing(
        e,
        (0.0, 3.0),
        guess,
        |b| hertz_dimensionless(b, tensile).0,
        "hertz",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_elastic_dimensionless_matches_theory() {
        // Undamped: X_max = (5/4)^(2/5), duration = 2 * 1.47164 * X_max.
        let (e, t, xm) = hertz_dimensionless(0.0, TensilePolicy::Allow);
        let xm_th = 1.25f64.powf(0.4);
        assert!((e - 1.0).abs() < 1e-6, "{e}");
        assert!((xm - xm_th).abs() / xm_th < 1e-6, "{xm}");
        assert!((t - 2.0 * 1.471_64 * xm_th).abs() / t < 1e-4, "{t}");
    }

    #[test]
    fn formula_beta_exact_for_hertz_only_without_clipping() {
        // With the tensile force kept, the LIGGGHTS coefficient 2 sqrt(5/6) beta makes the
        // Hertz–Tsuji restitution equal the requested e (to 1e-5, measured here); clipping
        // the tensile force raises it (0.5 -> 0.550, 0.2 -> 0.325), which the calibrated
        // rule corrects with a larger beta.
        for &e in &[0.2, 0.5, 0.8] {
            let b = formula_beta(e);
            let (ea, _, _) = hertz_dimensionless(b, TensilePolicy::Allow);
            assert!((ea - e).abs() < 1e-5, "allow: e = {ea} for {e}");
            let (ec, _, _) = hertz_dimensionless(b, TensilePolicy::Clip);
            assert!(ec > e + 0.005, "clip: e = {ec} for {e}");
            let bc = calibrate_hertz(e, TensilePolicy::Clip).unwrap();
            assert!(bc > b);
            assert!((hertz_dimensionless(bc, TensilePolicy::Clip).0 - e).abs() < 1e-6);
        }
    }
}
