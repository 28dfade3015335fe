//! Contact geometry, written once over [`Lane`]: ball–ball and ball–wall contacts from
//! the bodies' state to the force and torques, through a law's [`contact_force`].
//! The passes in `world/` gather [`LANES`](super::lane::LANES) contacts into [`FL`]
//! lanes; `f64` is one contact.

use super::lane::{Lane, V3};
use super::law::{contact_force, ContactForce, LawConst};

/// Inputs of touching ball pairs (i, j).
#[derive(Clone, Copy, Debug, Default)]
pub struct PairIn<L> {
    /// pos_i - pos_j.
    pub d: V3<L>,
    /// vel_i - vel_j.
    pub dv: V3<L>,
    pub wi: V3<L>,
    pub wj: V3<L>,
    pub ri: L,
    pub rj: L,
    /// Tangential spring (history) before this step.
    pub hist: V3<L>,
    /// The law's normal state before this step (largest overlap so far; 0 when new).
    pub s: L,
}

/// Results per pair: force on i (-f on j), torques on i and j, normal approach speed,
/// overlap, normal force, updated history and normal state.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairOut<L> {
    pub f: V3<L>,
    pub ti: V3<L>,
    pub tj: V3<L>,
    pub vn: L,
    pub delta: L,
    pub fn_n: L,
    pub hist: V3<L>,
    pub s: L,
}

/// A touching ball pair (|d| < ri + rj) under law `M`.
#[inline(always)]
pub fn ball_ball<M: ContactForce, L: Lane>(c: &LawConst<L>, p: &PairIn<L>) -> PairOut<L> {
    let half = L::splat(0.5);
    let dist = p.d.dot(&p.d).sqrt();
    let n = p.d.scale(L::splat(1.0) / dist);
    let delta = p.ri + p.rj - dist;
    let li = p.ri - half * delta;
    let lj = p.rj - half * delta;
    // Contact-point velocities: v_i + w_i x (-li n) minus v_j + w_j x (lj n).
    let vr = p.dv - (p.wi.scale(li) + p.wj.scale(lj)).cross(&n);
    let vn = vr.dot(&n);
    let vt = vr - n.scale(vn);
    let (fn_n, ft, hist, s) = contact_force::<M, L>(c, delta, &n, vn, &vt, &p.hist, p.s);
    let f = n.scale(fn_n) + ft;
    // Torques (-li n) x f and (lj n) x (-f): both are -l (n x f).
    let cr = n.cross(&f);
    PairOut {
        f,
        ti: cr.scale(-li),
        tj: cr.scale(-lj),
        vn,
        delta,
        fn_n,
        hist,
        s,
    }
}

/// Inputs of ball–wall contacts (from the wall's probe).
#[derive(Clone, Copy, Debug, Default)]
pub struct WallIn<L> {
    /// Unit normal from the wall into the ball.
    pub n: V3<L>,
    pub delta: L,
    pub radius: L,
    pub v: V3<L>,
    pub w: V3<L>,
    pub hist: V3<L>,
    /// The law's normal state before this step (largest overlap so far; 0 when new).
    pub s: L,
}

/// Results per contact: force and torque on the ball, normal speed, normal force,
/// history, normal state.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallOut<L> {
    pub f: V3<L>,
    pub t: V3<L>,
    pub vn: L,
    pub fn_n: L,
    pub hist: V3<L>,
    pub s: L,
}

/// A ball touching a wall under law `M`.
#[inline(always)]
pub fn ball_wall<M: ContactForce, L: Lane>(c: &LawConst<L>, p: &WallIn<L>) -> WallOut<L> {
    let n = &p.n;
    let lever = p.radius - p.delta;
    // Contact-point velocity v + w x (-lever n).
    let vc = p.v - p.w.cross(n).scale(lever);
    let vn = vc.dot(n);
    let vt = vc - n.scale(vn);
    let (fn_n, ft, hist, s) = contact_force::<M, L>(c, p.delta, n, vn, &vt, &p.hist, p.s);
    let f = n.scale(fn_n) + ft;
    WallOut {
        f,
        t: -n.cross(&f).scale(lever),
        vn,
        fn_n,
        hist,
        s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::lane::{FL, LANES};
    use crate::dem::law::hertz::Hertz;
    use crate::dem::law::linear::Linear;
    use crate::dem::law::{ContactLaw, LawCoefs, LawConfig, LawKind, TensilePolicy};
    use crate::dem::material::{harmonic, Material};
    use crate::dem::state::Vec3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// An independent scalar reference, with branches, in nalgebra: the contact force of
    /// the Hertz (`hertz`) or linear law as written before the kernels were generic.
    /// Returns (fn_n, ft) and updates `hist`; the branch taken (0 slip, 1 capped stick,
    /// 2 stick) too.
    #[allow(clippy::too_many_arguments)]
    fn reference(
        law: &ContactLaw,
        k: &LawCoefs,
        hertz: bool,
        delta: f64,
        n: &Vec3,
        vn: f64,
        vt: &Vec3,
        dt: f64,
        hist: &mut Vec3,
    ) -> (f64, Vec3, usize) {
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
        let (s, q) = if hertz {
            let s = delta.sqrt();
            (s, s.sqrt())
        } else {
            (1.0, 1.0)
        };
        let mut fn_n = k.kn * s * delta - k.cn * q * vn;
        if law.tensile == TensilePolicy::Clip && fn_n < 0.0 {
            fn_n = 0.0;
        }
        let (kt, ct) = (k.kt * s, k.ct * q);
        let limit = law.friction * fn_n.max(0.0);
        let mut ft = -(*hist * kt);
        let fs2 = ft.norm_squared();
        if fs2 > limit * limit {
            let sc = if fs2 > 0.0 { limit / fs2.sqrt() } else { 0.0 };
            *hist *= sc;
            ft *= sc;
            return (fn_n, ft, 0);
        }
        ft -= vt * ct;
        let f2 = ft.norm_squared();
        if f2 > limit * limit {
            ft *= limit / f2.sqrt();
            return (fn_n, ft, 1);
        }
        (fn_n, ft, 2)
    }

    fn bits(v: Vec3) -> [u64; 3] {
        [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
    }

    fn u(rng: &mut ChaCha8Rng, s: f64) -> f64 {
        if s > 0.0 {
            rng.gen_range(-s..s)
        } else {
            0.0
        }
    }

    fn rand_vec(rng: &mut ChaCha8Rng, s: f64) -> Vec3 {
        Vec3::new(u(rng, s), u(rng, s), u(rng, s))
    }

    /// One random touching pair per lane (radii ri, rj; a fifth without tangential
    /// history).
    fn random_pairs(rng: &mut ChaCha8Rng, ri: f64, rj: f64) -> Vec<PairIn<f64>> {
        (0..LANES)
            .map(|_| {
                let dir = rand_vec(rng, 1.0).normalize();
                let dist = (ri + rj) * (1.0 - rng.gen_range(0.0..2e-3));
                let hs = if rng.gen_bool(0.2) { 0.0 } else { 1e-6 };
                PairIn::<f64> {
                    d: (dir * dist).into(),
                    dv: rand_vec(rng, 3.0).into(),
                    wi: rand_vec(rng, 300.0).into(),
                    wj: rand_vec(rng, 300.0).into(),
                    ri,
                    rj,
                    hist: rand_vec(rng, hs).into(),
                    s: 0.0,
                }
            })
            .collect()
    }

    /// The pairs as the lanes of one [`FL`] group.
    fn lanes_of(inp: &[PairIn<f64>]) -> PairIn<FL> {
        let g = |f: &dyn Fn(&PairIn<f64>) -> V3<f64>| V3::<FL>::from_lanes(|l| f(&inp[l]).into());
        PairIn::<FL> {
            d: g(&|p| p.d),
            dv: g(&|p| p.dv),
            wi: g(&|p| p.wi),
            wj: g(&|p| p.wj),
            ri: FL::splat(inp[0].ri),
            rj: FL::splat(inp[0].rj),
            hist: g(&|p| p.hist),
            s: FL::default(),
        }
    }

    /// (force, torque on i, torque on j, vn, overlap, normal force, history) of the
    /// reference law from the bodies' state, and which friction branch it took.
    #[allow(clippy::type_complexity)]
    fn reference_out(
        law: &ContactLaw,
        k: &LawCoefs,
        kind: LawKind,
        p: &PairIn<f64>,
    ) -> ((Vec3, Vec3, Vec3, f64, f64, f64, Vec3), usize) {
        let (ri, rj) = (p.ri, p.rj);
        let d: Vec3 = p.d.into();
        let dist = d.norm_squared().sqrt();
        let n = d * (1.0 / dist);
        let delta = ri + rj - dist;
        let (li, lj) = (ri - 0.5 * delta, rj - 0.5 * delta);
        let (wi, wj): (Vec3, Vec3) = (p.wi.into(), p.wj.into());
        let vr = Vec3::from(p.dv) - (wi * li + wj * lj).cross(&n);
        let vn = vr.dot(&n);
        let vt = vr - n * vn;
        let mut hist: Vec3 = p.hist.into();
        let hertz = kind == LawKind::Hertz;
        let (fn_n, ft, b) = reference(law, k, hertz, delta, &n, vn, &vt, 1.8e-7, &mut hist);
        let f = n * fn_n + ft;
        let cr = n.cross(&f);
        ((f, cr * -li, cr * -lj, vn, delta, fn_n, hist), b)
    }

    /// Random touching pairs of two sizes with sticking, slipping, loading and unloading
    /// contacts, for both laws and both tensile policies: the generic kernel gives the
    /// reference's bits, alone (`f64`) and in every lane of [`FL`].
    #[test]
    fn pair_kernel_equals_reference_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for tensile in [TensilePolicy::Allow, TensilePolicy::Clip] {
            for kind in [LawKind::Hertz, LawKind::Linear] {
                let mut cfg = LawConfig::new(kind);
                cfg.tensile = tensile;
                let m = Material::zro2();
                let law = ContactLaw::new(&cfg, &m, &m, false).unwrap();
                let mut seen = [0usize; 3];
                for _ in 0..2000 {
                    let (ri, rj) = if rng.gen_bool(0.5) {
                        (2.5e-3, 2.5e-3)
                    } else {
                        (2.5e-3, 1.5e-3)
                    };
                    let mass =
                        |r: f64| m.density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
                    let (r_eff, r_lin) = law.radii(ri, rj);
                    let k = law.coefs(r_eff, r_lin, harmonic(mass(ri), mass(rj)));
                    let c4 = law.constants(k.splat::<FL>(), 1.8e-7);
                    let c1 = law.constants(k, 1.8e-7);
                    let inp = random_pairs(&mut rng, ri, rj);
                    let p4 = lanes_of(&inp);
                    let o4 = match kind {
                        LawKind::Hertz => ball_ball::<Hertz, FL>(&c4, &p4),
                        LawKind::Linear => ball_ball::<Linear, FL>(&c4, &p4),
                        _ => unreachable!("the reference is of hertz and linear"),
                    };
                    for (l, p) in inp.iter().enumerate() {
                        let o1 = match kind {
                            LawKind::Hertz => ball_ball::<Hertz, f64>(&c1, p),
                            LawKind::Linear => ball_ball::<Linear, f64>(&c1, p),
                            _ => unreachable!("the reference is of hertz and linear"),
                        };
                        let (want, branch) = reference_out(&law, &k, kind, p);
                        seen[branch] += 1;
                        for got in [
                            (
                                o1.f.into(),
                                o1.ti.into(),
                                o1.tj.into(),
                                o1.vn,
                                o1.delta,
                                o1.fn_n,
                                o1.hist.into(),
                            ),
                            (
                                o4.f.lane(l),
                                o4.ti.lane(l),
                                o4.tj.lane(l),
                                o4.vn.0[l],
                                o4.delta.0[l],
                                o4.fn_n.0[l],
                                o4.hist.lane(l),
                            ),
                        ] {
                            let (gf, gti, gtj, gvn, gd, gfn, gh): (
                                Vec3,
                                Vec3,
                                Vec3,
                                f64,
                                f64,
                                f64,
                                Vec3,
                            ) = got;
                            assert_eq!(bits(gf), bits(want.0));
                            assert_eq!(bits(gti), bits(want.1));
                            assert_eq!(bits(gtj), bits(want.2));
                            assert_eq!(gvn.to_bits(), want.3.to_bits());
                            assert_eq!(gd.to_bits(), want.4.to_bits());
                            assert_eq!(gfn.to_bits(), want.5.to_bits());
                            assert_eq!(bits(gh), bits(want.6));
                        }
                    }
                }
                // Slip, capped stick and free stick all occurred.
                println!("{kind:?} {tensile:?}: slip / capped / stick {seen:?}");
                if kind == LawKind::Hertz {
                    assert!(seen.iter().all(|&n| n > 50), "{seen:?}");
                }
            }
        }
    }

    /// Ball–wall contacts: the generic kernel gives the reference's bits, alone and in
    /// every lane.
    #[test]
    fn wall_kernel_equals_reference_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let m = Material::zro2();
        let law = ContactLaw::new(&LawConfig::new(LawKind::Hertz), &m, &m, true).unwrap();
        let r: f64 = 2.5e-3;
        let mass = m.density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let (r_eff, r_lin) = law.radii(r, f64::INFINITY);
        let k = law.coefs(r_eff, r_lin, mass);
        let (c1, c4) = (
            law.constants(k, 1.8e-7),
            law.constants(k.splat::<FL>(), 1.8e-7),
        );
        for _ in 0..4000 {
            let inp: Vec<WallIn<f64>> = (0..LANES)
                .map(|_| {
                    let hs = if rng.gen_bool(0.2) { 0.0 } else { 1e-6 };
                    WallIn {
                        n: rand_vec(&mut rng, 1.0).normalize().into(),
                        delta: rng.gen_range(0.0..5e-6),
                        radius: r,
                        v: rand_vec(&mut rng, 3.0).into(),
                        w: rand_vec(&mut rng, 300.0).into(),
                        hist: rand_vec(&mut rng, hs).into(),
                        s: 0.0,
                    }
                })
                .collect();
            let g =
                |f: &dyn Fn(&WallIn<f64>) -> V3<f64>| V3::<FL>::from_lanes(|l| f(&inp[l]).into());
            let p4 = WallIn::<FL> {
                n: g(&|p| p.n),
                delta: FL(std::array::from_fn(|l| inp[l].delta)),
                radius: FL::splat(r),
                v: g(&|p| p.v),
                w: g(&|p| p.w),
                hist: g(&|p| p.hist),
                s: FL::splat(0.0),
            };
            let o4 = ball_wall::<Hertz, FL>(&c4, &p4);
            for (l, p) in inp.iter().enumerate() {
                let o1 = ball_wall::<Hertz, f64>(&c1, p);
                let n: Vec3 = p.n.into();
                let lever = r - p.delta;
                let vc = Vec3::from(p.v) - Vec3::from(p.w).cross(&n) * lever;
                let vn = vc.dot(&n);
                let vt = vc - n * vn;
                let mut hist: Vec3 = p.hist.into();
                let (fn_n, ft, _) =
                    reference(&law, &k, true, p.delta, &n, vn, &vt, 1.8e-7, &mut hist);
                let f = n * fn_n + ft;
                let t = -(n.cross(&f) * lever);
                for (gf, gt, gvn, gfn, gh) in [
                    (
                        Vec3::from(o1.f),
                        Vec3::from(o1.t),
                        o1.vn,
                        o1.fn_n,
                        Vec3::from(o1.hist),
                    ),
                    (
                        o4.f.lane(l),
                        o4.t.lane(l),
                        o4.vn.0[l],
                        o4.fn_n.0[l],
                        o4.hist.lane(l),
                    ),
                ] {
                    assert_eq!(bits(gf), bits(f));
                    assert_eq!(bits(gt), bits(t));
                    assert_eq!(gvn.to_bits(), vn.to_bits());
                    assert_eq!(gfn.to_bits(), fn_n.to_bits());
                    assert_eq!(bits(gh), bits(hist));
                }
            }
        }
    }
}
