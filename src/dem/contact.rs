//! Contact laws ("styles", as in LAMMPS/LIGGGHTS `pair_style`): one interface, two laws,
//! used for ball–ball and ball–wall contacts alike.
//!
//! Sign conventions: `n` is the unit normal pointing from the other body into this ball,
//! `delta > 0` the overlap, `vn = v_rel . n` the normal relative velocity of this ball
//! (negative while approaching), `vt` the tangential relative velocity at the contact point.
//! The normal force on this ball is `fn_n * n` (compressive when positive).

use super::material::{effective_shear, effective_young, harmonic, Material};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Which force–overlap law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// The paper's Voigt model: linear spring + dashpot, normal and tangential (Cundall & Strack 1979).
    Linear,
    /// Hertz–Mindlin with the damping of Tsuji et al. (1992) in the form LIGGGHTS uses.
    Hertz,
}

impl LawKind {
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Linear => "linear",
            LawKind::Hertz => "hertz",
        }
    }
}

impl std::str::FromStr for LawKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "linear" => Ok(LawKind::Linear),
            "hertz" => Ok(LawKind::Hertz),
            _ => Err(format!("law = {s:?}: allowed values are linear, hertz")),
        }
    }
}

/// What happens when the dashpot pulls harder than the spring pushes at the end of a
/// damped contact (the normal force turns tensile while the bodies still overlap).
///
/// `Allow` (default) keeps the signed force until the overlap is zero: it is the Voigt model
/// as written, the closed-form damped oscillator holds exactly, and it is LIGGGHTS' default
/// (`limitForce off`). `Clip` sets a tensile normal force to zero (non-adhesive bodies cannot
/// pull), which ends the contact earlier and raises the restitution of a given dashpot
/// (Schwager & Pöschel 2007); with [`DampingRule::Calibrated`] the dashpot is re-fitted so
/// the restitution still equals the requested value. Tensile samples are never recorded as
/// substrate stress (process::record keeps Fn > 0 only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TensilePolicy {
    Allow,
    Clip,
}

/// How the dashpot coefficient is derived from the restitution coefficient.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingRule {
    /// The dashpot that gives exactly the requested restitution for this law and tensile
    /// policy (closed form for linear/allow, otherwise solved once from the dimensionless
    /// contact equation). Default.
    Calibrated,
    /// beta = ln e / sqrt(ln^2 e + pi^2) used as is (LIGGGHTS, Chrono, Yade). With `Allow`
    /// this is exact for both laws (Hertz: to 1e-5, see the tests); with `Clip` it gives a
    /// higher restitution (e = 0.5 -> 0.550 Hertz, 0.551 linear).
    Formula,
}

/// Contact-law settings shared by every contact of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LawConfig {
    pub kind: LawKind,
    pub tensile: TensilePolicy,
    pub damping: DampingRule,
    /// Linear law only: a fixed normal stiffness (N/m) instead of the paper's rule.
    pub linear_kn_override: Option<f64>,
}

impl LawConfig {
    pub fn new(kind: LawKind) -> Self {
        LawConfig {
            kind,
            tensile: TensilePolicy::Allow,
            damping: DampingRule::Calibrated,
            linear_kn_override: None,
        }
    }
}

/// Precomputed parameters of one pairing of materials (ball–ball or ball–wall).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    pub kind: LawKind,
    pub tensile: TensilePolicy,
    pub e_star_pa: f64,
    pub g_star_pa: f64,
    pub friction: f64,
    pub restitution: f64,
    /// Ks / Kn of the linear law: 1 / (2 (1 + nu)) (paper: 2.1e9 / 5.5e9).
    pub linear_shear_ratio: f64,
    /// Linear law damping ratio zeta (c = 2 zeta sqrt(m* k)).
    pub zeta: f64,
    /// Hertz law damping magnitude |beta| (gamma = 2 sqrt(5/6) |beta| sqrt(S m*)).
    pub beta: f64,
    pub linear_kn_override: Option<f64>,
    /// True when one body is a wall: the linear stiffness then uses the paper's single
    /// stiffness for the ball (R* of two equal balls).
    pub is_wall: bool,
}

/// Per-pairing coefficients of a law, see [`ContactLaw::coefs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawCoefs {
    pub hertz: bool,
    pub kn: f64,
    pub cn: f64,
    pub kt: f64,
    pub ct: f64,
}

/// Geometry and kinematics of one contact at one instant.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    pub delta: f64,
    /// Effective radius R* (m) for the Hertz law and contact area.
    pub r_eff: f64,
    /// Radius that sets the linear law's stiffness (the paper's convention).
    pub r_linear: f64,
    pub m_eff: f64,
    pub n: Vector3<f64>,
    pub vn: f64,
    pub vt: Vector3<f64>,
    pub dt: f64,
}

/// The force on this ball: normal (signed scalar along n) and tangential vector.
#[derive(Clone, Copy, Debug)]
pub struct ContactOutput {
    pub fn_n: f64,
    pub ft: Vector3<f64>,
}

impl ContactLaw {
    pub fn new(cfg: &LawConfig, a: &Material, b: &Material, is_wall: bool) -> Result<Self, String> {
        a.validate()?;
        b.validate()?;
        let e = a.restitution.min(b.restitution);
        let friction = a.friction.min(b.friction);
        let nu = 0.5 * (a.poisson + b.poisson);
        let (zeta, beta) = match (cfg.kind, cfg.damping) {
            (LawKind::Linear, DampingRule::Formula) => (formula_beta(e), 0.0),
            (LawKind::Linear, DampingRule::Calibrated) => (calibrate_linear(e, cfg.tensile)?, 0.0),
            (LawKind::Hertz, DampingRule::Formula) => (0.0, formula_beta(e)),
            (LawKind::Hertz, DampingRule::Calibrated) => (0.0, calibrate_hertz(e, cfg.tensile)?),
        };
        if let Some(k) = cfg.linear_kn_override {
            if !k.is_finite() || k <= 0.0 {
                return Err(format!("kn = {k} N/m must be > 0"));
            }
        }
        Ok(ContactLaw {
            kind: cfg.kind,
            tensile: cfg.tensile,
            e_star_pa: effective_young(a, b),
            g_star_pa: effective_shear(a, b),
            friction,
            restitution: e,
            linear_shear_ratio: 1.0 / (2.0 * (1.0 + nu)),
            zeta,
            beta,
            linear_kn_override: cfg.linear_kn_override,
            is_wall,
        })
    }

    /// Linear law normal stiffness: the paper's rule Kn = (4/3) E* sqrt(R*) used as a constant.
    #[inline]
    pub fn linear_kn(&self, r_linear: f64) -> f64 {
        match self.linear_kn_override {
            Some(k) => k,
            None => 4.0 / 3.0 * self.e_star_pa * r_linear.sqrt(),
        }
    }

    /// Hertz coefficient k in F = k delta^1.5.
    #[inline]
    pub fn hertz_k(&self, r_eff: f64) -> f64 {
        4.0 / 3.0 * self.e_star_pa * r_eff.sqrt()
    }

    /// Coefficients of one pairing of bodies (R*, the linear-rule radius, m*), computed once
    /// per pairing so that a contact costs two square roots (Hertz) or none (linear) for
    /// its stiffness and damping. With s = sqrt(delta) and q = sqrt(s) (Hertz; s = q = 1
    /// for the linear law):
    /// Fn = kn s delta - cn q vn, kt_eff = kt s, ct_eff = ct q.
    /// Hertz–Mindlin (LIGGGHTS `model hertz`, Di Renzo & Di Maio 2004; Tsuji et al. 1992):
    /// S_n = 2 E* sqrt(R* delta), S_t = 8 G* sqrt(R* delta), elastic Fn = (2/3) S_n delta,
    /// gamma_n,t = 2 sqrt(5/6) beta sqrt(S_n,t m*). Linear (the paper, eq. 1–4):
    /// Kn = (4/3) E* sqrt(R*), Ks = Kn / (2 (1 + nu)), c = 2 zeta sqrt(m* K).
    pub fn coefs(&self, r_eff: f64, r_linear: f64, m_eff: f64) -> LawCoefs {
        match self.kind {
            LawKind::Linear => {
                let kn = self.linear_kn(r_linear);
                let kt = kn * self.linear_shear_ratio;
                let f = 2.0 * self.zeta * m_eff.sqrt();
                LawCoefs {
                    hertz: false,
                    kn,
                    cn: f * kn.sqrt(),
                    kt,
                    ct: f * kt.sqrt(),
                }
            }
            LawKind::Hertz => {
                let sr = r_eff.sqrt();
                let g = 2.0 * (5.0f64 / 6.0).sqrt() * self.beta * m_eff.sqrt();
                let sn = 2.0 * self.e_star_pa * sr;
                let st = 8.0 * self.g_star_pa * sr;
                LawCoefs {
                    hertz: true,
                    kn: 2.0 / 3.0 * sn,
                    cn: g * sn.sqrt(),
                    kt: st,
                    ct: g * st.sqrt(),
                }
            }
        }
    }

    /// Evaluate the contact force and update the tangential spring `hist` (elastic
    /// tangential displacement, m) in place.
    #[inline]
    pub fn force(&self, c: &ContactInput, hist: &mut Vector3<f64>) -> ContactOutput {
        let k = self.coefs(c.r_eff, c.r_linear, c.m_eff);
        self.force_with(&k, c.delta, &c.n, c.vn, &c.vt, c.dt, hist)
    }

    /// [`ContactLaw::force`] with the pairing's coefficients precomputed (the hot path).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn force_with(
        &self,
        k: &LawCoefs,
        delta: f64,
        n: &Vector3<f64>,
        vn: f64,
        vt: &Vector3<f64>,
        dt: f64,
        hist: &mut Vector3<f64>,
    ) -> ContactOutput {
        // Keep the history in the current tangent plane (rotate with the contact, keep its
        // length), then add this step's tangential displacement.
        let h2 = hist.norm_squared();
        if h2 > 0.0 {
            let proj = *hist - n * hist.dot(n);
            let p2 = proj.norm_squared();
            *hist = if p2 > 0.0 {
                proj * (h2 / p2).sqrt()
            } else {
                proj
            };
        }
        *hist += vt * dt;
        let (s, q) = if k.hertz {
            let s = delta.sqrt();
            (s, s.sqrt())
        } else {
            (1.0, 1.0)
        };
        let mut fn_n = k.kn * s * delta - k.cn * q * vn;
        if self.tensile == TensilePolicy::Clip && fn_n < 0.0 {
            fn_n = 0.0;
        }
        let (kt, ct) = (k.kt * s, k.ct * q);
        // Coulomb slider (Cundall & Strack 1979; Luding 2008): the slip test is on the
        // spring. In slip the spring is cut back to the Coulomb force and the dashpot is off;
        // while sticking the dashpot acts, capped so that |Ft| never exceeds mu Fn. Testing
        // spring + dashpot instead (and storing -(Ft + ct vt)/kt) lets a large dashpot force
        // wind the spring backwards early in a damped Hertz contact, which then pushes the
        // ball forward and loses ~7 % of the friction impulse (seen in the oblique tests).
        let limit = self.friction * fn_n.max(0.0);
        let mut ft = -(*hist * kt);
        let fs2 = ft.norm_squared();
        if fs2 > limit * limit {
            let sc = if fs2 > 0.0 { limit / fs2.sqrt() } else { 0.0 };
            *hist *= sc;
            ft *= sc;
        } else {
            ft -= vt * ct;
            let f2 = ft.norm_squared();
            if f2 > limit * limit {
                ft *= limit / f2.sqrt();
            }
        }
        ContactOutput { fn_n, ft }
    }

    /// Normal force before any tensile clipping (N): elastic part minus dashpot.
    pub fn normal_force_raw(
        &self,
        delta: f64,
        vn: f64,
        r_eff: f64,
        r_linear: f64,
        m_eff: f64,
    ) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        match self.kind {
            LawKind::Linear => {
                let kn = self.linear_kn(r_linear);
                kn * delta - 2.0 * self.zeta * (m_eff * kn).sqrt() * vn
            }
            LawKind::Hertz => {
                let sn = 2.0 * self.e_star_pa * (r_eff * delta).sqrt();
                2.0 / 3.0 * sn * delta
                    - 2.0 * (5.0f64 / 6.0).sqrt() * self.beta * (sn * m_eff).sqrt() * vn
            }
        }
    }

    /// Elastic potential energy stored in the normal spring (J), for energy checks.
    pub fn normal_potential(&self, delta: f64, r_eff: f64, r_linear: f64) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        match self.kind {
            LawKind::Linear => 0.5 * self.linear_kn(r_linear) * delta * delta,
            LawKind::Hertz => 0.4 * self.hertz_k(r_eff) * delta.powf(2.5),
        }
    }

    /// Effective radius pairs (R* for area/Hertz, radius for the linear stiffness rule).
    pub fn radii(&self, ri: f64, rj: f64) -> (f64, f64) {
        let r_eff = harmonic(ri, rj);
        let r_lin = if self.is_wall { 0.5 * ri } else { r_eff };
        (r_eff, r_lin)
    }
}

/// |beta| = -ln e / sqrt(ln^2 e + pi^2): the damping ratio of a linear oscillator whose
/// restitution is e (e.g. Schäfer, Dippel & Wolf 1996); LIGGGHTS uses it for Hertz too.
pub fn formula_beta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    -l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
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

/// Outcome of the dimensionless Hertz–Tsuji contact X'' = -X^1.5 - sqrt(5) beta X^0.25 X'
/// (X'(0) = 1; the scaling makes restitution independent of speed and size).
/// Returns (restitution, duration, max overlap) in dimensionless units.
///
/// One integration is ~5,000 RK4 steps; it depends on (beta, tensile) alone, and a run
/// asks for the same few values many times (the damping calibration's bisection, the
/// contact scales of every dt and skin choice, every row of a sweep), so results are
/// kept for the process.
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

fn bisect(
    target: f64,
    lo: f64,
    hi: f64,
    f: impl Fn(f64) -> f64,
    what: &str,
) -> Result<f64, String> {
    // f is decreasing in its argument (more damping, less restitution).
    let (mut a, mut b) = (lo, hi);
    if f(b) > target {
        return Err(format!(
            "restitution = {target} is below what the {what} law can reach (min {:.3}); use a larger e",
            f(b)
        ));
    }
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if f(m) > target {
            a = m;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}

/// Damping ratio that gives restitution `e` for the linear law under `tensile`.
pub fn calibrate_linear(e: f64, tensile: TensilePolicy) -> Result<f64, String> {
    if e >= 1.0 {
        return Ok(0.0);
    }
    match tensile {
        TensilePolicy::Allow => Ok(formula_beta(e)),
        TensilePolicy::Clip => bisect(
            e,
            0.0,
            0.999,
            |z| linear_restitution(z, tensile),
            "linear (clip)",
        ),
    }
}

/// |beta| that gives restitution `e` for the Hertz–Tsuji law under `tensile`.
pub fn calibrate_hertz(e: f64, tensile: TensilePolicy) -> Result<f64, String> {
    if e >= 1.0 {
        return Ok(0.0);
    }
    bisect(e, 0.0, 3.0, |b| hertz_dimensionless(b, tensile).0, "hertz")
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
