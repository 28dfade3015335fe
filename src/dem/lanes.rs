//! The ball–ball contact kernel over `LANES` contacts at once, for one-size systems.
//!
//! Why: a Hertz contact is a dependent chain of square roots and divisions (distance,
//! normal, sqrt(delta), delta^(1/4), history rotation, Coulomb cap), so the scalar kernel
//! waits on latency, one contact at a time (perf: the `mulsd` after each `sqrtsd` carried
//! ~30 % of the kernel's samples). Independent contacts side by side in SIMD lanes share
//! each instruction. Every lane performs exactly the operations of the scalar path
//! ([`ContactLaw::force_with`] and the pair kernel in `world.rs`), in the same order,
//! with selects in place of branches; IEEE add, mul, div and sqrt round the same in a
//! lane as in a scalar register and nothing is fused (no FMA), so the results are the
//! same bits (tested against the scalar kernel below and end to end).

use super::contact::{ContactLaw, LawCoefs, TensilePolicy};
use super::state::Vec3;

/// `$vis fn $name(args) -> R` that runs `$inner(args)` (first form) or its own body
/// (second form: the function written once, inside the macro) compiled with AVX2 when the
/// CPU has it (runtime check) and as plain code otherwise: the same source, so the same
/// results (no FMA is enabled). Used for every kernel of the one-size fast paths.
macro_rules! avx2_dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($a: $t),*) $(-> $r)? {
            #[inline(always)]
            fn body($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($a: $t),*) $(-> $r)? {
                    body($($a),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    return unsafe { avx2($($a),*) };
                }
            }
            body($($a),*)
        }
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident => $inner:ident($($a:ident: $t:ty),* $(,)?) -> $r:ty) => {
        $(#[$m])*
        $vis fn $name($($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($a: $t),*) -> $r {
                    $inner($($a),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above).
                    return unsafe { avx2($($a),*) };
                }
            }
            $inner($($a),*)
        }
    };
}
pub(crate) use avx2_dispatch;

pub const LANES: usize = 4;
type V = [f64; LANES];

/// Three components, each over the lanes.
#[derive(Clone, Copy, Debug, Default)]
pub struct V3 {
    pub x: V,
    pub y: V,
    pub z: V,
}

#[inline(always)]
fn map(f: impl Fn(usize) -> f64) -> V {
    std::array::from_fn(f)
}

#[inline(always)]
fn sel(c: [bool; LANES], a: V, b: V) -> V {
    map(|l| if c[l] { a[l] } else { b[l] })
}

impl V3 {
    #[inline(always)]
    fn zip(a: &V3, b: &V3, f: impl Fn(f64, f64) -> f64) -> V3 {
        V3 {
            x: map(|l| f(a.x[l], b.x[l])),
            y: map(|l| f(a.y[l], b.y[l])),
            z: map(|l| f(a.z[l], b.z[l])),
        }
    }
    #[inline(always)]
    fn scale(&self, s: &V) -> V3 {
        V3 {
            x: map(|l| self.x[l] * s[l]),
            y: map(|l| self.y[l] * s[l]),
            z: map(|l| self.z[l] * s[l]),
        }
    }
    /// nalgebra's order: (x x' + y y') + z z'.
    #[inline(always)]
    fn dot(&self, b: &V3) -> V {
        map(|l| self.x[l] * b.x[l] + self.y[l] * b.y[l] + self.z[l] * b.z[l])
    }
    /// nalgebra's `cross`.
    #[inline(always)]
    fn cross(&self, b: &V3) -> V3 {
        V3 {
            x: map(|l| self.y[l] * b.z[l] - self.z[l] * b.y[l]),
            y: map(|l| self.z[l] * b.x[l] - self.x[l] * b.z[l]),
            z: map(|l| self.x[l] * b.y[l] - self.y[l] * b.x[l]),
        }
    }
    #[inline(always)]
    fn select(c: [bool; LANES], a: &V3, b: &V3) -> V3 {
        V3 {
            x: sel(c, a.x, b.x),
            y: sel(c, a.y, b.y),
            z: sel(c, a.z, b.z),
        }
    }
}

impl V3 {
    /// Lane l := `f(l)` (built in place: no zeroing first).
    #[inline(always)]
    pub fn from_lanes(f: impl Fn(usize) -> Vec3) -> V3 {
        let mut v = V3 {
            x: [0.0; LANES],
            y: [0.0; LANES],
            z: [0.0; LANES],
        };
        for l in 0..LANES {
            let a = f(l);
            v.x[l] = a.x;
            v.y[l] = a.y;
            v.z[l] = a.z;
        }
        v
    }
}

/// Lane `l` of `v`.
#[inline(always)]
pub fn get(v: &V3, l: usize) -> Vec3 {
    Vec3::new(v.x[l], v.y[l], v.z[l])
}

/// Gathered inputs of `LANES` touching pairs (i, j) of one size.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairIn {
    /// pos_i - pos_j.
    pub d: V3,
    /// vel_i - vel_j.
    pub dv: V3,
    pub wi: V3,
    pub wj: V3,
    /// Tangential spring (history) before this step.
    pub hist: V3,
}

/// Results per lane: force on i, torques on i and j, normal approach speed, overlap,
/// normal force, updated history.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairOut {
    pub f: V3,
    pub ti: V3,
    pub tj: V3,
    pub vn: V,
    pub delta: V,
    pub fn_n: V,
    pub hist: V3,
}

/// One-size pairing constants.
#[derive(Clone, Copy, Debug)]
pub struct PairConst<'a> {
    pub law: &'a ContactLaw,
    pub k: LawCoefs,
    pub radius: f64,
    pub rsum: f64,
    pub dt: f64,
}

/// [`ContactLaw::force_with`] over the lanes: returns (normal force, tangential force,
/// updated history).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn law(
    law: &ContactLaw,
    k: &LawCoefs,
    dt: f64,
    delta: &V,
    n: &V3,
    vn: &V,
    vt: &V3,
    h: &V3,
) -> (V, V3, V3) {
    // History: rotate into the tangent plane keeping its length, then add vt dt.
    let h2 = h.dot(h);
    let hn = h.dot(n);
    let proj = V3::zip(h, &n.scale(&hn), |x, y| x - y);
    let p2 = proj.dot(&proj);
    let ratio = map(|l| (h2[l] / p2[l]).sqrt());
    let p2_pos: [bool; LANES] = std::array::from_fn(|l| p2[l] > 0.0);
    let rotated = V3::select(p2_pos, &proj.scale(&ratio), &proj);
    let hist = V3::select(std::array::from_fn(|l| h2[l] > 0.0), &rotated, h);
    let dtv = [dt; LANES];
    let hist = V3::zip(&hist, &vt.scale(&dtv), |x, y| x + y);
    let (s, q) = if k.hertz {
        let s = map(|l| delta[l].sqrt());
        (s, map(|l| s[l].sqrt()))
    } else {
        ([1.0; LANES], [1.0; LANES])
    };
    let mut fn_n = map(|l| k.kn * s[l] * delta[l] - k.cn * q[l] * vn[l]);
    if law.tensile == TensilePolicy::Clip {
        fn_n = map(|l| if fn_n[l] < 0.0 { 0.0 } else { fn_n[l] });
    }
    let kt = map(|l| k.kt * s[l]);
    let ct = map(|l| k.ct * q[l]);
    let limit = map(|l| law.friction * fn_n[l].max(0.0));
    let lim2 = map(|l| limit[l] * limit[l]);
    // Coulomb slider, both branches of `force_with`, then selected per lane.
    let ft0 = V3 {
        x: map(|l| -(hist.x[l] * kt[l])),
        y: map(|l| -(hist.y[l] * kt[l])),
        z: map(|l| -(hist.z[l] * kt[l])),
    };
    let fs2 = ft0.dot(&ft0);
    let slip: [bool; LANES] = std::array::from_fn(|l| fs2[l] > lim2[l]);
    let sc = map(|l| {
        if fs2[l] > 0.0 {
            limit[l] / fs2[l].sqrt()
        } else {
            0.0
        }
    });
    let ft1 = V3::zip(&ft0, &vt.scale(&ct), |x, y| x - y);
    let f2 = ft1.dot(&ft1);
    let cap: [bool; LANES] = std::array::from_fn(|l| f2[l] > lim2[l]);
    let cap_s = map(|l| limit[l] / f2[l].sqrt());
    let ft_stick = V3::select(cap, &ft1.scale(&cap_s), &ft1);
    let ft = V3::select(slip, &ft0.scale(&sc), &ft_stick);
    let hist = V3::select(slip, &hist.scale(&sc), &hist);
    (fn_n, ft, hist)
}

#[inline(always)]
pub(super) fn kernel(c: &PairConst, p: &PairIn) -> PairOut {
    let d = &p.d;
    let dist2 = d.dot(d);
    let dist = map(|l| dist2[l].sqrt());
    let inv = map(|l| 1.0 / dist[l]);
    let n = d.scale(&inv);
    let delta = map(|l| c.rsum - dist[l]);
    let lv = map(|l| c.radius - 0.5 * delta[l]);
    // Contact-point velocity: (v_i - v_j) - (w_i li + w_j lj) x n, li = lj.
    let a = V3::zip(&p.wi.scale(&lv), &p.wj.scale(&lv), |x, y| x + y);
    let vr = V3::zip(&p.dv, &a.cross(&n), |x, y| x - y);
    let vn = vr.dot(&n);
    let vt = V3::zip(&vr, &n.scale(&vn), |x, y| x - y);
    let (fn_n, ft, hist) = law(c.law, &c.k, c.dt, &delta, &n, &vn, &vt, &p.hist);
    let f = V3::zip(&n.scale(&fn_n), &ft, |x, y| x + y);
    let cr = n.cross(&f);
    let neg_l = map(|l| -lv[l]);
    let t = cr.scale(&neg_l);
    PairOut {
        f,
        ti: t,
        tj: t,
        vn,
        delta,
        fn_n,
        hist,
    }
}

avx2_dispatch!(
    /// The kernel on `LANES` pairs, with AVX2 where the CPU has it (same results either way).
    #[inline]
    pub fn ball_ball => kernel(c: &PairConst, p: &PairIn) -> PairOut
);

/// Gathered inputs of `LANES` ball–wall contacts of one ball size (from the wall probe).
#[derive(Clone, Copy, Debug, Default)]
pub struct WallIn {
    /// Unit normal from the wall into the ball.
    pub n: V3,
    pub delta: V,
    pub v: V3,
    pub w: V3,
    pub hist: V3,
}

/// Results per lane: force and torque on the ball, normal speed, normal force, history.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallOut {
    pub f: V3,
    pub t: V3,
    pub vn: V,
    pub fn_n: V,
    pub hist: V3,
}

/// The ball–wall contact of `world.rs` (`wall_contact`) over the lanes.
#[inline(always)]
pub(super) fn wall_kernel(c: &PairConst, p: &WallIn) -> WallOut {
    let n = &p.n;
    let lever = map(|l| c.radius - p.delta[l]);
    // v - (w x n) lever
    let vc = V3::zip(&p.v, &p.w.cross(n).scale(&lever), |x, y| x - y);
    let vn = vc.dot(n);
    let vt = V3::zip(&vc, &n.scale(&vn), |x, y| x - y);
    let (fn_n, ft, hist) = law(c.law, &c.k, c.dt, &p.delta, n, &vn, &vt, &p.hist);
    let f = V3::zip(&n.scale(&fn_n), &ft, |x, y| x + y);
    let cr = n.cross(&f).scale(&lever);
    let t = V3 {
        x: map(|l| -cr.x[l]),
        y: map(|l| -cr.y[l]),
        z: map(|l| -cr.z[l]),
    };
    WallOut {
        f,
        t,
        vn,
        fn_n,
        hist,
    }
}

avx2_dispatch!(
    /// The ball–wall kernel on `LANES` contacts (`c.k` holds the wall coefficients).
    #[inline]
    pub fn ball_wall => wall_kernel(c: &PairConst, p: &WallIn) -> WallOut
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::contact::{LawConfig, LawKind};
    use crate::dem::material::{harmonic, Material};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Scalar reference: the pair kernel of `world.rs` for one size.
    #[allow(clippy::type_complexity)]
    fn scalar(c: &PairConst, p: &PairIn, l: usize) -> (Vec3, Vec3, f64, f64, f64, Vec3, usize) {
        let g = |v: &V3| Vec3::new(v.x[l], v.y[l], v.z[l]);
        let d = g(&p.d);
        let dist = d.norm_squared().sqrt();
        let n = d * (1.0 / dist);
        let delta = c.radius + c.radius - dist;
        let li = c.radius - 0.5 * delta;
        let vr = g(&p.dv) - (g(&p.wi) * li + g(&p.wj) * li).cross(&n);
        let vn = vr.dot(&n);
        let vt = vr - n * vn;
        let mut hist = g(&p.hist);
        let o = c.law.force_with(&c.k, delta, &n, vn, &vt, c.dt, &mut hist);
        let f = n * o.fn_n + o.ft;
        let t = n.cross(&f) * -li;
        // Which branch of the slider ran: 0 slip, 1 stick capped, 2 stick.
        let limit = c.law.friction * o.fn_n.max(0.0);
        let branch = if o.ft.norm() < 1e-9 * limit.max(1e-300) {
            2
        } else if (hist * (c.k.kt * delta.sqrt())).norm() >= limit * (1.0 - 1e-9) {
            0
        } else if (o.ft.norm() - limit).abs() <= 1e-9 * limit {
            1
        } else {
            2
        };
        (f, t, vn, delta, o.fn_n, hist, branch)
    }

    /// Ball–wall lanes against the scalar `wall_contact` arithmetic of `world.rs`.
    #[test]
    fn wall_lanes_equal_scalar_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let cfg = LawConfig::new(LawKind::Hertz);
        let m = Material::zro2();
        let law = ContactLaw::new(&cfg, &m, &m, true).unwrap();
        let r: f64 = 2.5e-3;
        let mass = m.density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let (r_eff, r_lin) = law.radii(r, f64::INFINITY);
        let c = PairConst {
            law: &law,
            k: law.coefs(r_eff, r_lin, mass),
            radius: r,
            rsum: r + r,
            dt: 1.8e-7,
        };
        let u = |rng: &mut ChaCha8Rng, s: f64| rng.gen_range(-s..s);
        for _ in 0..4000 {
            let mut p = WallIn::default();
            let mut sc = Vec::new();
            for l in 0..LANES {
                let n = Vec3::new(u(&mut rng, 1.0), u(&mut rng, 1.0), u(&mut rng, 1.0)).normalize();
                let delta = rng.gen_range(0.0..5e-6);
                let v = Vec3::new(u(&mut rng, 3.0), u(&mut rng, 3.0), u(&mut rng, 3.0));
                let w = Vec3::new(u(&mut rng, 300.0), u(&mut rng, 300.0), u(&mut rng, 300.0));
                let h = if rng.gen_bool(0.2) {
                    Vec3::zeros()
                } else {
                    Vec3::new(u(&mut rng, 1e-6), u(&mut rng, 1e-6), u(&mut rng, 1e-6))
                };
                for (v3, x) in [
                    (&mut p.n, n),
                    (&mut p.v, v),
                    (&mut p.w, w),
                    (&mut p.hist, h),
                ] {
                    v3.x[l] = x.x;
                    v3.y[l] = x.y;
                    v3.z[l] = x.z;
                }
                p.delta[l] = delta;
                // Scalar reference (world.rs, wall_contact).
                let lever = r - delta;
                let vc = v - w.cross(&n) * lever;
                let vn = vc.dot(&n);
                let vt = vc - n * vn;
                let mut hist = h;
                let out = law.force_with(&c.k, delta, &n, vn, &vt, c.dt, &mut hist);
                let f = n * out.fn_n + out.ft;
                sc.push((f, -(n.cross(&f) * lever), vn, out.fn_n, hist));
            }
            let (o1, o2) = (ball_wall(&c, &p), wall_kernel(&c, &p));
            for (l, (f, t, vn, fn_n, hist)) in sc.into_iter().enumerate() {
                let g = |v: &V3| Vec3::new(v.x[l], v.y[l], v.z[l]);
                let bits = |v: Vec3| v.map(|x| x.to_bits());
                for o in [&o1, &o2] {
                    assert_eq!(bits(g(&o.f)), bits(f));
                    assert_eq!(bits(g(&o.t)), bits(t));
                    assert_eq!(bits(g(&o.hist)), bits(hist));
                    assert_eq!(o.vn[l].to_bits(), vn.to_bits());
                    assert_eq!(o.fn_n[l].to_bits(), fn_n.to_bits());
                }
            }
        }
    }

    /// Random touching pairs with sticking, slipping, loading and unloading contacts, on
    /// both tensile policies: every output of every lane has the scalar kernel's bits.
    #[test]
    fn lanes_equal_scalar_bits() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for tensile in [TensilePolicy::Allow, TensilePolicy::Clip] {
            for kind in [LawKind::Hertz, LawKind::Linear] {
                let mut cfg = LawConfig::new(kind);
                cfg.tensile = tensile;
                let m = Material::zro2();
                let law = ContactLaw::new(&cfg, &m, &m, false).unwrap();
                let r: f64 = 2.5e-3;
                let mass = m.density_kg_per_m3 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
                let (r_eff, r_lin) = law.radii(r, r);
                let k = law.coefs(r_eff, r_lin, harmonic(mass, mass));
                let c = PairConst {
                    law: &law,
                    k,
                    radius: r,
                    rsum: r + r,
                    dt: 1.8e-7,
                };
                let mut seen = [0usize; 3];
                for _ in 0..2000 {
                    let mut p = PairIn::default();
                    let u = |rng: &mut ChaCha8Rng, s: f64| {
                        if s > 0.0 {
                            rng.gen_range(-s..s)
                        } else {
                            0.0
                        }
                    };
                    for l in 0..LANES {
                        let dir = Vec3::new(u(&mut rng, 1.0), u(&mut rng, 1.0), u(&mut rng, 1.0))
                            .normalize();
                        let dist = 2.0 * r * (1.0 - rng.gen_range(0.0..2e-3));
                        let d = dir * dist;
                        let hs = if rng.gen_bool(0.2) { 0.0 } else { 1e-6 };
                        let vals = [
                            d,
                            Vec3::new(u(&mut rng, 3.0), u(&mut rng, 3.0), u(&mut rng, 3.0)),
                            Vec3::new(u(&mut rng, 300.0), u(&mut rng, 300.0), u(&mut rng, 300.0)),
                            Vec3::new(u(&mut rng, 300.0), u(&mut rng, 300.0), u(&mut rng, 300.0)),
                            Vec3::new(u(&mut rng, hs), u(&mut rng, hs), u(&mut rng, hs)),
                        ];
                        for (v3, v) in [&mut p.d, &mut p.dv, &mut p.wi, &mut p.wj, &mut p.hist]
                            .into_iter()
                            .zip(vals)
                        {
                            v3.x[l] = v.x;
                            v3.y[l] = v.y;
                            v3.z[l] = v.z;
                        }
                    }
                    let o = ball_ball(&c, &p);
                    let o2 = kernel(&c, &p);
                    for l in 0..LANES {
                        let (f, t, vn, delta, fn_n, hist, b) = scalar(&c, &p, l);
                        seen[b] += 1;
                        let g = |v: &V3| Vec3::new(v.x[l], v.y[l], v.z[l]);
                        let bits = |v: Vec3| v.map(|x| x.to_bits());
                        for o in [&o, &o2] {
                            assert_eq!(bits(g(&o.f)), bits(f));
                            assert_eq!(bits(g(&o.ti)), bits(t));
                            assert_eq!(bits(g(&o.hist)), bits(hist));
                            assert_eq!(o.vn[l].to_bits(), vn.to_bits());
                            assert_eq!(o.delta[l].to_bits(), delta.to_bits());
                            assert_eq!(o.fn_n[l].to_bits(), fn_n.to_bits());
                        }
                    }
                }
                // Slip, capped stick and free stick all occurred.
                println!("{kind:?} {tensile:?}: slip / capped / stick lanes {seen:?}");
                if kind == LawKind::Hertz {
                    assert!(seen.iter().all(|&n| n > 50), "{seen:?}");
                }
            }
        }
    }
}
