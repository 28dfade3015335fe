//! Elastic–perfectly-plastic normal contact of an elastic sphere on a yielding substrate
//! (Thornton, J. Appl. Mech. 64 (1997) 383). The Hertz pressure is capped at the limiting
//! contact pressure p_y; past first yield (overlap delta_y) the force grows linearly:
//!
//! - loading, delta <= delta_y: F = (4/3) E* sqrt(R*) delta^1.5 (Hertz);
//! - loading past yield: F = F_y + pi p_y R* (delta - delta_y), with
//!   delta_y = R* (pi p_y / (2 E*))^2 and a^2 = R* delta;
//! - unloading from delta_max (force F_max, contact radius a_p = sqrt(R* delta_max)): Hertz
//!   with the flattened radius R_p = 4 E* a_p^3 / (3 F_max) from the permanent indentation
//!   delta_p = delta_max - 3 F_max / (4 E* a_p), F = (4/3) E* sqrt(R_p) (delta - delta_p)^1.5.
//!
//! The restitution follows from p_y (no dashpot): e = 1 below the yield speed
//! v_y = 1.56 (p_y^5 / (E*^4 rho))^(1/2), and Thornton's closed form above it. Chosen over
//! its successors (Thornton & Ning 1998's unloading, Vu-Quoc & Zhang 1999, Wu, Li &
//! Thornton 2005) because it is the one with a closed form for e(v), peak force and
//! duration that the implementation can be verified against, and LIGGGHTS' `thornton_ning`
//! differs from it only in the unloading radius (shared/reference.md). The tangential part
//! is the shared Mindlin spring and Coulomb slider, on the model's contact radius
//! (8 G* a); it has no dashpot, like the normal part.
//!
//! The law keeps one normal state per contact, its largest overlap so far; a contact that
//! separates forgets it (the next impact lands on fresh substrate).

use super::hertz::HERTZ_DURATION_INTEGRAL;
use super::TensilePolicy;
use super::{Coefs, ContactLaw, ContactForce, ContactModel, DampingRule, LawCoefs, LawConst, Normal, Plastic};
use crate::dem::error::Error;
use crate::dem::impact::{ImpactTheory, LawTheory, Shown};
use crate::dem::lane::Lane;
use crate::dem::timestep::ContactScales;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, Default)]
pub struct Thornton;

/// One pairing of Thornton's model: E*, R*, p_y and the yield point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThorntonPair {
    pub e_star_pa: f64,
    pub r_eff_m: f64,
    pub yield_pressure_pa: f64,
    /// Hertz coefficient k = (4/3) E* sqrt(R*).
    pub k: f64,
    /// Overlap and force at first yield.
    pub delta_y_m: f64,
    pub force_y_n: f64,
    /// Plastic loading stiffness pi p_y R* (N/m).
    pub k_plastic: f64,
}

/// The unloading branch from the largest overlap `dmax`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unloading {
    pub force_max_n: f64,
    /// Radius of the unloading Hertz contact (R* when elastic).
    pub r_p_m: f64,
    /// Permanent indentation.
    pub delta_p_m: f64,
}

/// Closed-form results of one normal impact at speed v (effective mass m*).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThorntonImpact {
    pub yield_speed_m_per_s: f64,
    pub max_overlap_m: f64,
    pub max_force_n: f64,
    pub restitution: f64,
    /// From first touch until the force returns to zero (at the permanent indentation).
    pub contact_time_s: f64,
    /// The unloading part of it.
    pub unloading_time_s: f64,
    pub plastic: Plastic,
}

impl ThorntonPair {
    pub fn new(e_star_pa: f64, r_eff_m: f64, yield_pressure_pa: f64) -> ThorntonPair {
        let k = 4.0 / 3.0 * e_star_pa * r_eff_m.sqrt();
        let delta_y_m = r_eff_m * (PI * yield_pressure_pa / (2.0 * e_star_pa)).powi(2);
        ThorntonPair {
            e_star_pa,
            r_eff_m,
            yield_pressure_pa,
            k,
            delta_y_m,
            force_y_n: k * delta_y_m.powf(1.5),
            k_plastic: PI * yield_pressure_pa * r_eff_m,
        }
    }

    /// The pairing of `law` (a wall: R* = the ball's radius).
    pub fn of(law: &ContactLaw, r_eff: f64) -> ThorntonPair {
        ThorntonPair::new(law.e_star_pa, r_eff, law.yield_pressure_pa)
    }

    /// Work of the loading curve from 0 to `d` (J).
    pub fn loading_work(&self, d: f64) -> f64 {
        let dy = self.delta_y_m;
        if d <= dy {
            return 0.4 * self.k * d.powf(2.5);
        }
        let x = d - dy;
        0.4 * self.force_y_n * dy + self.force_y_n * x + 0.5 * self.k_plastic * x * x
    }

    pub fn unloading(&self, dmax: f64) -> Unloading {
        let dy = self.delta_y_m;
        if dmax <= dy {
            return Unloading {
                force_max_n: self.k * dmax.powf(1.5),
                r_p_m: self.r_eff_m,
                delta_p_m: 0.0,
            };
        }
        let fm = self.force_y_n + self.k_plastic * (dmax - dy);
        let ap = (self.r_eff_m * dmax).sqrt();
        Unloading {
            force_max_n: fm,
            r_p_m: 4.0 * self.e_star_pa * ap.powi(3) / (3.0 * fm),
            delta_p_m: dmax - 3.0 * fm / (4.0 * self.e_star_pa * ap),
        }
    }

    /// Elastic energy stored at `delta` on the branch of `dmax` (J).
    pub fn elastic_energy(&self, delta: f64, dmax: f64) -> f64 {
        let u = self.unloading(dmax.max(delta));
        let x = (delta - u.delta_p_m).max(0.0);
        0.4 * 4.0 / 3.0 * self.e_star_pa * u.r_p_m.sqrt() * x.powf(2.5)
    }

    /// Permanent indentation and plastic work of an impact that reached `dmax`.
    pub fn plastic(&self, dmax: f64) -> Plastic {
        if dmax <= self.delta_y_m {
            return Plastic::default();
        }
        let u = self.unloading(dmax);
        Plastic {
            depth_m: u.delta_p_m,
            work_j: self.loading_work(dmax) - 0.4 * u.force_max_n * (dmax - u.delta_p_m),
        }
    }

    /// Speed of first yield for effective mass `m` (J = the loading work to delta_y).
    pub fn yield_speed(&self, m: f64) -> f64 {
        (2.0 * self.loading_work(self.delta_y_m) / m).sqrt()
    }

    /// Largest overlap of an impact at `v` (energy balance on the loading curve).
    pub fn max_overlap(&self, m: f64, v: f64) -> f64 {
        let w = 0.5 * m * v * v;
        let wy = self.loading_work(self.delta_y_m);
        if w <= wy {
            return (w / (0.4 * self.k)).powf(0.4);
        }
        let (fy, kp) = (self.force_y_n, self.k_plastic);
        self.delta_y_m + ((fy * fy + 2.0 * kp * (w - wy)).sqrt() - fy) / kp
    }

    /// Restitution, peak force, duration and plastic results of an impact at `v`: the
    /// energy balance on each branch; durations from the Hertz quadrature (elastic part),
    /// the harmonic arc (plastic loading) and the half Hertz contact of the unloading.
    pub fn impact(&self, m: f64, v: f64) -> ThorntonImpact {
        let dmax = self.max_overlap(m, v);
        let u = self.unloading(dmax);
        let xm = dmax - u.delta_p_m;
        let v_out = (2.0 * 0.4 * u.force_max_n * xm / m).sqrt();
        let unloading_time_s = HERTZ_DURATION_INTEGRAL * xm / v_out;
        let loading_time_s = if dmax <= self.delta_y_m {
            HERTZ_DURATION_INTEGRAL * dmax / v
        } else {
            let w = 0.5 * m * v * v;
            let d0 = (w / (0.4 * self.k)).powf(0.4);
            let t_el = d0 / v * hertz_rise_integral(self.delta_y_m / d0);
            let v1 = (v * v - 2.0 * self.loading_work(self.delta_y_m) / m).sqrt();
            let omega = (self.k_plastic / m).sqrt();
            let u0 = self.force_y_n / self.k_plastic;
            let amp = (u0 * u0 + (v1 / omega).powi(2)).sqrt();
            t_el + (0.5 * PI - (u0 / amp).asin()) / omega
        };
        ThorntonImpact {
            yield_speed_m_per_s: self.yield_speed(m),
            max_overlap_m: dmax,
            max_force_n: u.force_max_n,
            restitution: v_out / v,
            contact_time_s: loading_time_s + unloading_time_s,
            unloading_time_s,
            plastic: self.plastic(dmax),
        }
    }
}

/// Thornton's closed form of the restitution (1997, for v > v_y), in r = v_y / v:
/// e = (6 sqrt(3) / 5)^(1/2) (1 - r^2 / 6)^(1/2) (r / (r + 2 (6/5 - r^2 / 5)^(1/2)))^(1/4).
pub fn thornton_restitution(vy_over_v: f64) -> f64 {
    let r = vy_over_v;
    if r >= 1.0 {
        return 1.0;
    }
    (6.0 * 3f64.sqrt() / 5.0).sqrt()
        * (1.0 - r * r / 6.0).sqrt()
        * (r / (r + 2.0 * (1.2 - 0.2 * r * r).sqrt())).powf(0.25)
}

/// int_0^x (1 - u^(5/2))^(-1/2) du for 0 <= x <= 1: the time of a Hertz approach from
/// touch to overlap x delta_0, in units of delta_0 / v (x = 1: HERTZ_DURATION_INTEGRAL).
/// With u = 1 - w^2 the integrand 2 w / sqrt(1 - (1 - w^2)^(5/2)) is smooth on
/// [sqrt(1 - x), 1] (-> 2 / sqrt(5/2) at w = 0); composite Simpson, 2,000 intervals.
pub fn hertz_rise_integral(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    let f = |w: f64| {
        if w < 1e-6 {
            2.0 / 2.5f64.sqrt()
        } else {
            2.0 * w / (1.0 - (1.0 - w * w).powf(2.5)).sqrt()
        }
    };
    let (a, b) = ((1.0 - x).sqrt(), 1.0);
    let n = 2000;
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

impl ContactModel for Thornton {
    /// No dashpot: the restitution follows from p_y.
    fn damping(&self, _: f64, _: DampingRule, _: TensilePolicy) -> Result<f64, Error> {
        Ok(0.0)
    }

    /// kn and kt as the Hertz law forms them (the same bits in the elastic limit);
    /// no dashpots.
    fn coefs(&self, law: &ContactLaw, r_eff: f64, _r_lin: f64, _m_eff: f64) -> LawCoefs {
        let sr = r_eff.sqrt();
        let sn = 2.0 * law.e_star_pa * sr;
        Coefs {
            kn: 2.0 / 3.0 * sn,
            cn: 0.0,
            kt: 8.0 * law.g_star_pa * sr,
            ct: 0.0,
        }
    }

    fn potential(&self, law: &ContactLaw, delta: f64, dmax: f64, r_eff: f64, _: f64) -> f64 {
        ThorntonPair::of(law, r_eff).elastic_energy(delta, dmax)
    }

    fn yields(&self) -> bool {
        true
    }

    fn plastic(&self, law: &ContactLaw, r_eff: f64, dmax: f64) -> Plastic {
        ThorntonPair::of(law, r_eff).plastic(dmax)
    }

    fn contact_radius(&self, law: &ContactLaw, delta: f64, dmax: f64, r_eff: f64) -> f64 {
        let t = ThorntonPair::of(law, r_eff);
        if delta >= dmax || dmax <= t.delta_y_m {
            return (r_eff * delta.max(0.0)).sqrt();
        }
        let u = t.unloading(dmax);
        (u.r_p_m * (delta - u.delta_p_m).max(0.0)).sqrt()
    }

    /// Duration: below yield the Hertz contact's; above, twice the unloading time (the
    /// stiffest part of the contact, which the step has to resolve). Stability: the
    /// unloading stiffness at the peak, 2 E* a_p (normal) and 8 G* a_p (tangential, mass
    /// 2/7 m*).
    fn scales(
        &self,
        law: &ContactLaw,
        r_eff: f64,
        _r_lin: f64,
        m_eff: f64,
        v_ref: f64,
    ) -> ContactScales {
        let t = ThorntonPair::of(law, r_eff);
        let i = t.impact(m_eff, v_ref);
        let duration_s = if i.max_overlap_m <= t.delta_y_m {
            i.contact_time_s
        } else {
            2.0 * i.unloading_time_s
        };
        let ap = (r_eff * i.max_overlap_m).sqrt();
        let wn = (2.0 * law.e_star_pa * ap / m_eff).sqrt();
        let wt = (8.0 * law.g_star_pa * ap / (2.0 / 7.0 * m_eff)).sqrt();
        ContactScales {
            duration_s,
            stable_dt_s: 2.0 / wn.max(wt),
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
        let i = ThorntonPair::of(law, r_eff).impact(m_eff, v);
        let (vy, dm, e) = (i.yield_speed_m_per_s, i.max_overlap_m, i.restitution);
        let mut th = LawTheory::new("elastic-plastic theory (Thornton 1997)")
            .with("thornton_yield_speed_m_per_s", "v_y", vy, "m/s", Shown::Fixed(4))
            .with("thornton_max_overlap_m", "overlap", dm, "m", Shown::Sci(4))
            .with("thornton_max_force_n", "force", i.max_force_n, "N", Shown::Sci(4))
            .with("thornton_restitution", "restitution", e, "", Shown::Fixed(5))
            // Until the force returns to zero at the permanent indentation.
            .with("thornton_contact_time_s", "time", i.contact_time_s, "s", Shown::Sci(4))
            .with("thornton_plastic_work_j", "plastic work", i.plastic.work_j, "J", Shown::Sci(4))
            .with("thornton_plastic_depth_m", "dent", i.plastic.depth_m, "m", Shown::Sci(4))
            .print(&[0, 3, 2, 4, 5, 6]);
        th.restitution = Some(e);
        t.law = Some(th);
    }

    /// Across the unloading-equivalent duration (`scales`): 50 keep the restitution
    /// within 0.3 % from v/v_y = 0.5 to 100 (tests/verification.rs).
    fn impact_steps_per_contact(&self) -> f64 {
        50.0
    }

    /// Never a run's law (only the substrate's); the Hertz process default.
    fn default_steps_per_contact(&self) -> f64 {
        crate::dem::timestep::DEFAULT_STEPS_PER_CONTACT
    }
}

impl ContactForce for Thornton {
    /// The largest overlap so far is the unloading branch's reference.
    const STATEFUL: bool = true;

    /// Branch-free over the lanes: sqrt(R*) from kn = (4/3) E* sqrt(R*), the Hertz force
    /// while the largest overlap is below delta_y, else the unloading branch of the
    /// largest overlap (which is the loading line at delta = delta_max).
    #[inline(always)]
    fn normal<L: Lane>(c: &LawConst<L>, delta: L, _vn: L, s: L) -> Normal<L> {
        let k = &c.k;
        let (e, py) = (c.e_star_pa, c.yield_pressure_pa);
        let zero = L::splat(0.0);
        let sd = delta.sqrt();
        let f_el = k.kn * sd * delta;
        let kt_el = k.kt * sd;
        let sr = k.kn * L::splat(0.75 / e);
        let r = sr * sr;
        let dy = r * L::splat((PI * py / (2.0 * e)).powi(2));
        let dm = s.max(delta);
        let fm = k.kn * dy * dy.sqrt() + L::splat(PI * py) * r * (dm - dy);
        let ap = (r * dm).sqrt();
        let dp = dm - L::splat(0.75 / e) * fm / ap;
        let rp = L::splat(4.0 / 3.0 * e) * ap * ap * ap / fm;
        let x = (delta - dp).max(zero);
        let a = (rp * x).sqrt();
        let plastic = dm.gt(dy);
        Normal {
            fn_n: L::select(plastic, L::splat(4.0 / 3.0 * e) * a * x, f_el),
            kt: L::select(plastic, k.kt / sr * a, kt_el),
            ct: k.ct,
            s: dm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rise_integral_ends_at_the_hertz_duration_integral() {
        assert!((hertz_rise_integral(1.0) - HERTZ_DURATION_INTEGRAL).abs() < 1e-8);
        // Small x: the integrand is 1 + O(x^2.5).
        let x = 0.01f64;
        assert!((hertz_rise_integral(x) - x).abs() < 1e-6);
    }

    /// The energy balance of the branches gives Thornton's closed form exactly.
    #[test]
    fn energy_balance_is_thorntons_restitution() {
        let t = ThorntonPair::new(8.1e10, 2.5e-3, 1.4e9);
        let m = 6000.0 * 4.0 / 3.0 * PI * 2.5e-3f64.powi(3);
        let vy = t.yield_speed(m);
        // v_y = 1.56 (p_y^5 / (E*^4 rho))^(1/2) (Thornton 1997; 1.5605 = (pi^4 / 40)^(1/2)).
        let vy_th =
            (PI.powi(4) / 40.0).sqrt() * (1.4e9f64.powi(5) / (8.1e10f64.powi(4) * 6000.0)).sqrt();
        assert!((vy - vy_th).abs() / vy_th < 1e-12, "{vy} {vy_th}");
        for q in [0.5, 1.0, 1.5, 3.0, 10.0, 30.0, 100.0] {
            let i = t.impact(m, q * vy);
            let e = thornton_restitution(1.0 / q);
            assert!(
                (i.restitution - e).abs() < 1e-9,
                "v/vy = {q}: {} vs {e}",
                i.restitution
            );
            // Kinetic energy = recovered + plastic work.
            let w = 0.5 * m * (q * vy).powi(2);
            let back = 0.5 * m * (i.restitution * q * vy).powi(2);
            assert!((back + i.plastic.work_j - w).abs() < 1e-12 * w);
        }
    }

    /// Elastic below yield: the Hertz closed forms.
    #[test]
    fn below_yield_is_hertz() {
        let t = ThorntonPair::new(8.1e10, 2.5e-3, 1.4e9);
        let m = 3.9e-4;
        let v = 0.5 * t.yield_speed(m);
        let i = t.impact(m, v);
        let (dmax, fmax, tc) = super::super::hertz::hertz_elastic_impact(m, 2.5e-3, 8.1e10, v);
        assert!((i.restitution - 1.0).abs() < 1e-12, "{}", i.restitution);
        assert!((i.max_overlap_m - dmax).abs() < 1e-12 * dmax);
        assert!((i.max_force_n - fmax).abs() < 1e-9 * fmax);
        assert!((i.contact_time_s - tc).abs() < 1e-9 * tc);
        assert_eq!(i.plastic, Plastic::default());
    }

    /// The lane force follows the closed-form branches: loading, unloading, zero below
    /// the permanent indentation.
    #[test]
    fn lane_force_follows_the_branches() {
        use crate::dem::law::{LawConfig, LawKind};
        use crate::dem::material::{Material, Substrate, SubstrateKind};
        let ball = Material::zro2();
        let sub = Substrate::preset(SubstrateKind::TiCp2);
        let law = ContactLaw::substrate(&LawConfig::new(LawKind::Hertz), &ball, &sub).unwrap();
        let r = 2.5e-3;
        let t = ThorntonPair::of(&law, r);
        let c = law.constants(law.coefs(r, r, 1.0), 1e-7);
        let f = |d: f64, s: f64| Thornton::normal::<f64>(&c, d, 0.0, s);
        let dy = t.delta_y_m;
        // Elastic loading, plastic loading, unloading.
        assert!((f(0.5 * dy, 0.0).fn_n - t.k * (0.5 * dy).powf(1.5)).abs() < 1e-9 * t.force_y_n);
        let dm = 20.0 * dy;
        let fm = t.force_y_n + t.k_plastic * (dm - dy);
        assert!((f(dm, 0.0).fn_n - fm).abs() < 1e-9 * fm);
        assert_eq!(f(dm, 0.0).s, dm);
        let u = t.unloading(dm);
        let d = 0.5 * (dm + u.delta_p_m);
        let fu = 4.0 / 3.0 * t.e_star_pa * u.r_p_m.sqrt() * (d - u.delta_p_m).powf(1.5);
        assert!((f(d, dm).fn_n - fu).abs() < 1e-9 * fm);
        assert_eq!(f(0.9 * u.delta_p_m, dm).fn_n, 0.0);
        // The contact radius of the branch (law object): a_p at the peak.
        let a = Thornton.contact_radius(&law, dm, dm, r);
        assert!((a - (r * dm).sqrt()).abs() < 1e-15);
        assert!(Thornton.contact_radius(&law, d, dm, r) < a);
    }
}
