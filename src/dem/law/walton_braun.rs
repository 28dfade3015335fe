//! Walton & Braun's hysteretic linear-plastic normal contact (J. Rheol. 30 (1986) 949;
//! EDEM's "linear plastic", LIGGGHTS' `walton_braun` family): a stiff linear spring
//! K1 while loading and a stiffer one K2 while unloading and reloading, which leaves a
//! permanent overlap delta_0 = delta_max (1 - K1 / K2):
//!
//! - loading (delta = delta_max, the largest overlap so far): F = K1 delta;
//! - unloading and reloading below delta_max: F = K2 (delta - delta_0), never tensile.
//!
//! The work of loading is K1 delta_max^2 / 2, the recovered work K2 (delta_max -
//! delta_0)^2 / 2 = K1^2 delta_max^2 / (2 K2), so e = sqrt(K1 / K2) at every speed and
//! size: K2 = K1 / e^2 for the pairing's restitution e, and the law has no dashpot.
//! K1 is the paper's linear stiffness rule, (4/3) E* sqrt(R*) as a constant (the linear
//! law's convention for walls too); the tangential part is the shared Coulomb slider on
//! the linear law's spring K1 / (2 (1 + nu)), without a dashpot. The normal state is the
//! contact's largest overlap (per pair and per ball–wall contact, checkpointed); a
//! contact that separates forgets it.

use super::{Coefs, ContactForce, ContactLaw, ContactModel, DampingRule, LawCoefs, LawConst};
use super::{Normal, TensilePolicy};
use crate::dem::error::Error;
use crate::dem::impact::{ImpactTheory, LawTheory, Shown};
use crate::dem::lane::Lane;
use crate::dem::timestep::ContactScales;
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, Default)]
pub struct WaltonBraun;

impl WaltonBraun {
    /// K1 and K2 of a pairing (N/m): the paper's rule and K1 / e^2 (`law.damping` holds
    /// K2 / K1 = 1 / e^2, [`ContactModel::damping`]).
    fn stiffness(law: &ContactLaw, r_lin: f64) -> (f64, f64) {
        let k1 = 4.0 / 3.0 * law.e_star_pa * r_lin.sqrt();
        (k1, k1 * law.damping)
    }
}

impl ContactModel for WaltonBraun {
    /// The unloading-to-loading stiffness ratio K2 / K1 = 1 / e^2, the same under either
    /// rule and tensile policy (the force is never tensile).
    fn damping(&self, e: f64, _: DampingRule, _: TensilePolicy) -> Result<f64, Error> {
        Ok(1.0 / (e * e))
    }

    /// kn = K1, and K2 in the dashpot's place (the law has none); kt as the linear law's.
    fn coefs(&self, law: &ContactLaw, _r_eff: f64, r_lin: f64, _m_eff: f64) -> LawCoefs {
        let (k1, k2) = WaltonBraun::stiffness(law, r_lin);
        Coefs {
            kn: k1,
            cn: k2,
            kt: k1 * law.linear_shear_ratio,
            ct: 0.0,
        }
    }

    /// The energy the unloading spring gives back from `delta` on the branch of `dmax`.
    fn potential(&self, law: &ContactLaw, delta: f64, dmax: f64, _: f64, r_lin: f64) -> f64 {
        let (k1, k2) = WaltonBraun::stiffness(law, r_lin);
        let dm = dmax.max(delta);
        let x = (delta - dm * (1.0 - k1 / k2)).max(0.0);
        0.5 * k2 * x * x
    }

    fn force_ends_in_overlap(&self) -> bool {
        true
    }

    /// Duration: a quarter period on K1 and one on K2 (to the force's end). Stability:
    /// the stiffer of K2 and the tangential spring (mass 2/7 m*).
    fn scales(&self, law: &ContactLaw, _: f64, r_lin: f64, m_eff: f64, _: f64) -> ContactScales {
        let (k1, k2) = WaltonBraun::stiffness(law, r_lin);
        let (w1, w2) = ((k1 / m_eff).sqrt(), (k2 / m_eff).sqrt());
        let wt = (k1 * law.linear_shear_ratio / (2.0 / 7.0 * m_eff)).sqrt();
        ContactScales {
            duration_s: 0.5 * PI * (1.0 / w1 + 1.0 / w2),
            stable_dt_s: 2.0 / w2.max(wt),
        }
    }

    fn theory(&self, law: &ContactLaw, _: f64, r_lin: f64, m: f64, v: f64, t: &mut ImpactTheory) {
        let (k1, k2) = WaltonBraun::stiffness(law, r_lin);
        let (w1, w2) = ((k1 / m).sqrt(), (k2 / m).sqrt());
        t.law = Some(
            LawTheory::new("linear-plastic theory (Walton & Braun 1986)")
                .with("walton_braun_max_overlap_m", "overlap", v / w1, "m", Shown::Sci(4))
                .with("walton_braun_max_force_n", "force", k1 * v / w1, "N", Shown::Sci(4))
                .with("walton_braun_restitution", "restitution", (k1 / k2).sqrt(), "", Shown::Fixed(5))
                .with("walton_braun_contact_time_s", "time", 0.5 * PI * (1.0 / w1 + 1.0 / w2), "s", Shown::Sci(4)),
        );
    }

    /// The force is continuous (zero at first touch and at its end); the turn from K1 to
    /// K2 falls between steps, so the largest overlap is sampled: 100 steps keep the
    /// restitution within 0.1 % (the tests below).
    fn impact_steps_per_contact(&self) -> f64 {
        100.0
    }

    /// Not studied by docs/accuracy.md: the linear law's setting (the same stiff spring).
    fn default_steps_per_contact(&self) -> f64 {
        15.0
    }

    /// The linear law's block (its dt is as small).
    fn bench_block_cycles(&self) -> f64 {
        0.05
    }
}

impl ContactForce for WaltonBraun {
    const STATEFUL: bool = true;

    /// F = max(K2 (delta - delta_max) + K1 delta_max, 0) with delta_max updated first:
    /// K1 delta on the loading line, the K2 branch below it (branch-free over the lanes).
    #[inline(always)]
    fn normal<L: Lane>(c: &LawConst<L>, delta: L, _vn: L, s: L) -> Normal<L> {
        let k = &c.k;
        let dm = s.max(delta);
        let f = k.cn * (delta - dm) + k.kn * dm;
        Normal {
            fn_n: f.max(L::splat(0.0)),
            kt: k.kt,
            ct: k.ct,
            s: dm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::impact::{run_impact, ImpactSpec, Target};
    use crate::dem::law::{LawConfig, LawKind};
    use crate::dem::material::Material;
    use crate::dem::state::{Particles, Vec3};
    use crate::dem::world::{FrameMotion, SimConfig, World};

    /// Head-on restitution of a 5 mm ZrO2 ball at 5 m/s, ball–ball and ball–wall, is
    /// sqrt(K1 / K2) = e within 0.5 % (the bound) at e = 0.9, 0.5, 0.2, and the
    /// peak force and overlap follow the closed forms.
    #[test]
    fn head_on_restitution_is_sqrt_k1_over_k2() {
        println!("target  e     measured  rel. error");
        for target in [Target::Ball, Target::Wall] {
            for e in [0.9, 0.5, 0.2] {
                let mut s = ImpactSpec::new(0.005, 5.0, target, LawKind::WaltonBraun);
                s.material.restitution = e;
                let r = run_impact(&s).unwrap();
                let th = &r.theory;
                let err = (r.restitution - e).abs() / e;
                println!("{target:?}  {e}  {:.6}  {err:.2e}", r.restitution);
                assert!(err < 5e-3, "{target:?} e = {e}: {}", r.restitution);
                let e_th = th.get("walton_braun_restitution").unwrap();
                assert!((e_th - e).abs() < 1e-12, "{e_th}");
                let f_th = th.get("walton_braun_max_force_n").unwrap();
                assert!((r.max_force_n - f_th).abs() < 5e-3 * f_th, "{}", r.max_force_n);
                let d_th = th.get("walton_braun_max_overlap_m").unwrap();
                assert!((r.max_overlap_m - d_th).abs() < 5e-3 * d_th);
            }
        }
    }

    /// The lane force: K1 delta loading, the K2 branch below the largest overlap
    /// (reloading too), zero below the permanent overlap.
    #[test]
    fn lane_force_follows_the_branches() {
        let m = Material::zro2();
        let law = ContactLaw::new(&LawConfig::new(LawKind::WaltonBraun), &m, &m, false).unwrap();
        let (k1, k2) = WaltonBraun::stiffness(&law, 1.25e-3);
        let c = law.constants(law.coefs(1.25e-3, 1.25e-3, 1e-4), 1e-8);
        let f = |d: f64, s: f64| WaltonBraun::normal::<f64>(&c, d, 0.0, s);
        let dm = 2e-6;
        assert_eq!(f(dm, 0.0).fn_n, k1 * dm);
        assert_eq!(f(dm, 0.0).s, dm);
        let d0 = dm * (1.0 - k1 / k2);
        let d = 0.5 * (dm + d0);
        assert!((f(d, dm).fn_n - k2 * (d - d0)).abs() < 1e-9 * k1 * dm);
        assert_eq!(f(0.9 * d0, dm).fn_n, 0.0);
        assert_eq!(f(d, dm).s, dm);
    }

    /// A ball–ball contact checkpointed while unloading (its largest overlap in the
    /// pair state, through the snapshot's bincode) continues with the same bits.
    #[test]
    fn pair_state_survives_a_snapshot() {
        let m = Material::zro2();
        let mut law = LawConfig::new(LawKind::WaltonBraun);
        law.damping = DampingRule::Formula;
        let cfg = SimConfig {
            law,
            ball_material: m,
            wall_material: m,
            substrate: None,
            gravity: Vec3::zeros(),
            frame: FrameMotion::Static,
            dt_s: 2e-9,
            skin_m: 5e-4,
            parallel_min_balls: usize::MAX,
            v_limit_m_per_s: 100.0,
        };
        let mut p = Particles::with_capacity(2);
        p.push(Vec3::zeros(), Vec3::new(0.0, 0.0, 5.0), 2.5e-3, m.density_kg_per_m3);
        p.push(Vec3::new(0.0, 0.0, 5e-3), Vec3::zeros(), 2.5e-3, m.density_kg_per_m3);
        let (mut a, _) = World::new(cfg, Vec::new(), p).unwrap();
        // Past the peak: the pair's largest overlap is above its overlap.
        while !(a.pairs().dmax.first().is_some_and(|&dm| dm > 1.01 * a.pairs().overlap[0])) {
            a.step().unwrap();
        }
        let bytes = bincode::serialize(&a.snapshot()).unwrap();
        let mut b = World::from_snapshot(bincode::deserialize(&bytes).unwrap()).unwrap();
        for _ in 0..2000 {
            a.step().unwrap();
            b.step().unwrap();
        }
        let (pa, pb) = (a.particles(), b.particles());
        for i in 0..2 {
            for c in 0..3 {
                assert_eq!(pa.vel[i][c].to_bits(), pb.vel[i][c].to_bits());
                assert_eq!(pa.pos[i][c].to_bits(), pb.pos[i][c].to_bits());
            }
        }
        assert!(pa.vel[1].z > 0.0 && pa.vel[0].z < pa.vel[1].z);
    }
}
