//! Time-step selection: contact duration estimates, explicit-scheme stability bounds and
//! the paper's rule.

pub use super::law::hertz::{hertz_elastic_impact, HERTZ_DURATION_INTEGRAL};
use super::law::{ContactLaw, LawKind};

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
    law.model().scales(law, r_eff, r_lin, m_eff, v_ref)
}

/// The paper's rule dt = 2 sqrt(m / Kn) (its eq. in section 2.1, ref. [11]).
pub fn paper_dt(mass: f64, kn: f64) -> f64 {
    2.0 * (mass / kn).sqrt()
}

/// Steps across the shortest contact that resolve one impact, per law (`bic impact` and the
/// verification tests; each law states its reason).
pub fn impact_steps_per_contact(kind: LawKind) -> f64 {
    kind.model().impact_steps_per_contact()
}

/// Default steps across the shortest contact of a process run, per law: the cheapest
/// setting whose process statistics (peak-stress mean, p90, p99, max, fast-impact mean,
/// impacts per second, KE at collision) agree with 200 steps within 1 % or the seed
/// spread (docs/accuracy.md, `bench/convergence/`).
pub fn default_steps_per_contact(kind: LawKind) -> f64 {
    kind.model().default_steps_per_contact()
}

/// The Hertz process default (docs/accuracy.md), also printed in messages.
pub const DEFAULT_STEPS_PER_CONTACT: f64 = 20.0;

/// Default steps across the fastest settling contact (free fall over the column): the
/// setting every run of the convergence study settled at (docs/accuracy.md); the settled
/// packing is erased by the first vibration cycles.
pub const DEFAULT_SETTLE_STEPS_PER_CONTACT: f64 = 10.0;
