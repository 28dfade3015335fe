//! The paper's Voigt model (its eq. 1–4): linear spring and dashpot, normal and
//! tangential (Cundall & Strack 1979). Kn = (4/3) E* sqrt(R*) used as a constant,
//! Ks = Kn / (2 (1 + nu)), c = 2 zeta sqrt(m* K).

use super::{
    formula_beta, solve_decreasing, Coefs, ContactLaw, ContactForce, ContactModel, DampingRule, LawCoefs,
};
use super::{LawConst, Normal, ParamSpec, TensilePolicy};
use crate::dem::error::Error;
use crate::dem::impact::{ImpactTheory, LawTheory, Shown};
use crate::dem::lane::Lane;
use crate::dem::timestep::ContactScales;

#[derive(Clone, Copy, Debug, Default)]
pub struct Linear;

impl ContactModel for Linear {
    fn damping(&self, e: f64, rule: DampingRule, tensile: TensilePolicy) -> Result<f64, Error> {
        match rule {
            DampingRule::Formula => Ok(formula_beta(e)),
            DampingRule::Calibrated => calibrate_linear(e, tensile),
        }
    }

    fn coefs(&self, law: &ContactLaw, _r_eff: f64, r_lin: f64, m_eff: f64) -> LawCoefs {
        let kn = kn(law, r_lin);
        let kt = kn * law.linear_shear_ratio;
        let f = 2.0 * law.damping * m_eff.sqrt();
        Coefs {
            kn,
            cn: f * kn.sqrt(),
            kt,
            ct: f * kt.sqrt(),
        }
    }

    fn potential(&self, law: &ContactLaw, delta: f64, _: f64, _r_eff: f64, r_lin: f64) -> f64 {
        0.5 * kn(law, r_lin) * delta * delta
    }

    fn scales(
        &self,
        law: &ContactLaw,
        _r_eff: f64,
        r_lin: f64,
        m_eff: f64,
        _v_ref: f64,
    ) -> ContactScales {
        let kn = kn(law, r_lin);
        let w0 = (kn / m_eff).sqrt();
        // Tangential mode of a sphere: effective mass 2/7 m* (rolling coupling).
        let wt = (kn * law.linear_shear_ratio / (2.0 / 7.0 * m_eff)).sqrt();
        let z = law.damping;
        ContactScales {
            duration_s: linear_duration(z, law.tensile) / w0,
            stable_dt_s: 2.0 / w0.max(wt) * ((1.0 + z * z).sqrt() - z),
        }
    }

    fn theory(
        &self,
        law: &ContactLaw,
        _r_eff: f64,
        r_lin: f64,
        m_eff: f64,
        _v: f64,
        t: &mut ImpactTheory,
    ) {
        let w0 = (kn(law, r_lin) / m_eff).sqrt();
        let time = linear_duration(law.damping, law.tensile) / w0;
        let e = linear_restitution(law.damping, law.tensile);
        t.law = Some(
            LawTheory::new("damped oscillator theory")
                .with("linear_contact_time_s", "time", time, "s", Shown::Sci(4))
                .with("linear_restitution", "restitution", e, "", Shown::Fixed(5)),
        );
    }

    /// `kn`: a fixed normal stiffness instead of the paper's rule.
    fn params(&self) -> &'static [ParamSpec] {
        PARAMS
    }

    /// The dashpot force jumps to c v at first touch and back at separation, so the
    /// step-sampled impulse carries an O(dt) error; 200 steps keep duration and
    /// restitution within 0.35 % for ball–ball, the harder case (100 steps: 0.7 %;
    /// tests/verification.rs).
    fn impact_steps_per_contact(&self) -> f64 {
        200.0
    }

    /// The convergence study's decision (docs/accuracy.md): the cheapest setting whose
    /// process statistics agree with 200 steps in both of its conditions (at 10 the
    /// fast-impact mean at 3 mm is 1.2 % high). A single impact keeps 200.
    fn default_steps_per_contact(&self) -> f64 {
        15.0
    }

    /// Its step is ~40x the Hertz law's smaller: blocks of 1/20 cycle.
    fn bench_block_cycles(&self) -> f64 {
        0.05
    }
}

impl ContactForce for Linear {
    /// Fn = kn delta - cn vn; the tangential spring and dashpot are constants.
    #[inline(always)]
    fn normal<L: Lane>(c: &LawConst<L>, delta: L, vn: L, s: L) -> Normal<L> {
        let k = &c.k;
        Normal {
            fn_n: k.kn * delta - k.cn * vn,
            kt: k.kt,
            ct: k.ct,
            s,
        }
    }
}

/// The law's parameters: `kn` (slot 0).
const PARAMS: &[ParamSpec] = &[ParamSpec {
    name: "kn",
    unit: "N/m",
    ok: positive,
    allowed: "must be > 0",
}];

fn positive(x: f64) -> bool {
    x > 0.0
}

/// The law's normal stiffness (N/m): the paper's rule Kn = (4/3) E* sqrt(R*) used as a
/// constant, or the `kn` parameter (slot 0) when set.
#[inline]
pub fn kn(law: &ContactLaw, r_linear: f64) -> f64 {
    match law.params.get(0) {
        Some(k) => k,
        None => 4.0 / 3.0 * law.e_star_pa * r_linear.sqrt(),
    }
}

/// Restitution of the linear spring–dashpot with damping ratio zeta (units: omega0 = 1).
/// Allow: e = exp(-zeta pi / sqrt(1 - zeta^2)). Clip: the force vanishes at
/// omega t = pi - atan2(2 zeta omega, 1 - 2 zeta^2) and the ball leaves with the velocity
/// it has then (Schwager & Pöschel 2007).
pub fn linear_restitution(zeta: f64, tensile: TensilePolicy) -> f64 {
    let w = (1.0 - zeta * zeta).sqrt();
    match tensile {
        TensilePolicy::Allow => (-zeta * std::f64::consts::PI / w).exp(),
        TensilePolicy::Clip => {
            let wt = std::f64::consts::PI - (2.0 * zeta * w).atan2(1.0 - 2.0 * zeta * zeta);
            let t = wt / w;
            ((-zeta * t).exp() * (wt.cos() - zeta / w * wt.sin())).abs()
        }
    }
}

/// Contact duration of the linear law in units of 1/omega0.
pub fn linear_duration(zeta: f64, tensile: TensilePolicy) -> f64 {
    let w = (1.0 - zeta * zeta).sqrt();
    match tensile {
        TensilePolicy::Allow => std::f64::consts::PI / w,
        TensilePolicy::Clip => {
            (std::f64::consts::PI - (2.0 * zeta * w).atan2(1.0 - 2.0 * zeta * zeta)) / w
        }
    }
}

/// Damping ratio that gives restitution `e` for the linear law under `tensile`.
pub fn calibrate_linear(e: f64, tensile: TensilePolicy) -> Result<f64, Error> {
    if e >= 1.0 {
        return Ok(0.0);
    }
    match tensile {
        TensilePolicy::Allow => Ok(formula_beta(e)),
        TensilePolicy::Clip => solve_decreasing(
            e,
            (0.0, 0.999),
            formula_beta(e),
            |z| linear_restitution(z, tensile),
            "linear (clip)",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_closed_form_inverts() {
        for &e in &[0.2, 0.5, 0.9] {
            let z = calibrate_linear(e, TensilePolicy::Allow).unwrap();
            assert!((linear_restitution(z, TensilePolicy::Allow) - e).abs() < 1e-12);
            let zc = calibrate_linear(e, TensilePolicy::Clip).unwrap();
            assert!((linear_restitution(zc, TensilePolicy::Clip) - e).abs() < 1e-9);
            // Clipping the tensile force needs a stronger dashpot for the same e.
            assert!(zc > z);
        }
        // e = 0.5: zeta = 0.2155 (reference.md).
        assert!((formula_beta(0.5) - 0.2155).abs() < 1e-4);
    }
}
