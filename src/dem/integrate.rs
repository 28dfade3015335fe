//! Velocity Verlet (kick-drift-kick) over the balls: the integration scheme, apart from
//! the force computation. Per ball independent; the reductions (largest displacement,
//! largest speed, any non-finite value) are exact in any order, so the parallel loops give
//! the serial loops' bits.

use super::lane::simd_dispatch;
use super::state::{Particles, Vec3};
use super::team::{Exec, MaxF64, Parts};
use std::sync::atomic::{AtomicBool, Ordering};

/// 1 / m and 1 / I shared by every ball (a one-size system), for the flat loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UniformInverse {
    pub inv_mass: f64,
    pub inv_inertia: f64,
}

/// Balls per parallel chunk of the flat loops.
const FLAT_CHUNK_BALLS: usize = 1024;

/// Components as one flat array (x0, y0, z0, x1, ...): nalgebra's `Vector3<f64>` is three
/// contiguous f64 (its bytemuck `Pod`).
fn flat(v: &[Vec3]) -> &[f64] {
    bytemuck::cast_slice(v)
}

fn flat_mut(v: &mut [Vec3]) -> &mut [f64] {
    bytemuck::cast_slice_mut(v)
}

simd_dispatch! {
    /// Kick and drift of one chunk, component by component (the per-ball loop's operations
    /// on each component, so the same bits; one-size: the factors are shared, so the loop
    /// vectorises), then the largest squared displacement from `refs` ball by ball.
    #[allow(clippy::too_many_arguments)]
    fn kick_drift_flat_dispatch(
        x: &mut [f64],
        v: &mut [f64],
        w: &mut [f64],
        f: &[f64],
        t: &[f64],
        refs: Option<&[Vec3]>,
        cv: f64,
        cw: f64,
        dt: f64,
    ) -> f64 {
        for ((((x, v), w), &f), &t) in x
            .iter_mut()
            .zip(v.iter_mut())
            .zip(w.iter_mut())
            .zip(f)
            .zip(t)
        {
            let nv = *v + f * cv;
            *v = nv;
            *x += nv * dt;
            *w += t * cw;
        }
        let Some(refs) = refs else {
            return f64::INFINITY;
        };
        // Eight running maxima: one zmm with AVX-512 (four were ~2 % slower a step).
        let mut m = [0.0f64; 8];
        let xs: &[Vec3] = bytemuck::cast_slice(x);
        let mut blocks = xs.chunks_exact(8).zip(refs.chunks_exact(8));
        for (a, r) in blocks.by_ref() {
            for l in 0..8 {
                let d2 = (a[l] - r[l]).norm_squared();
                m[l] = if d2 > m[l] { d2 } else { m[l] };
            }
        }
        let rest = xs.len() / 8 * 8;
        for (a, r) in xs[rest..].iter().zip(&refs[rest..]) {
            let d2 = (a - r).norm_squared();
            m[0] = if d2 > m[0] { d2 } else { m[0] };
        }
        m.into_iter().fold(0.0, |a, b| if b > a { b } else { a })
    }
}

simd_dispatch! {
    /// Second half kick of one chunk, component by component; returns an upper bound of the
    /// largest squared speed (3 x the largest squared component) and whether any velocity or
    /// position component is non-finite.
    fn kick_flat_dispatch(
        v: &mut [f64],
        w: &mut [f64],
        x: &[f64],
        f: &[f64],
        t: &[f64],
        cv: f64,
        cw: f64,
    ) -> (f64, bool) {
        let mut m = [0.0f64; 8];
        // x * 0 is 0 for a finite x and NaN otherwise; NaN stays in the sum.
        let mut z = [0.0f64; 8];
        for (w, &t) in w.iter_mut().zip(t) {
            *w += t * cw;
        }
        for ((v, f), x) in v
            .chunks_exact_mut(8)
            .zip(f.chunks_exact(8))
            .zip(x.chunks_exact(8))
        {
            for l in 0..8 {
                let nv = v[l] + f[l] * cv;
                v[l] = nv;
                let v2 = nv * nv;
                m[l] = if v2 > m[l] { v2 } else { m[l] };
                z[l] += (nv + x[l]) * 0.0;
            }
        }
        let k = v.len() / 8 * 8;
        for ((v, &f), &x) in v[k..].iter_mut().zip(&f[k..]).zip(&x[k..]) {
            let nv = *v + f * cv;
            *v = nv;
            let v2 = nv * nv;
            m[0] = if v2 > m[0] { v2 } else { m[0] };
            z[0] += (nv + x) * 0.0;
        }
        let worst = m.into_iter().fold(0.0, |a, b| if b > a { b } else { a });
        // 3 (1 + 1e-6) covers the rounding of (vx² + vy²) + vz².
        (3.000003 * worst, !z.iter().sum::<f64>().is_finite())
    }
}

/// [`kick_drift`] for a one-size system: flat loops over the components.
pub fn kick_drift_uniform(
    p: &mut Particles,
    refs: &[Vec3],
    dt: f64,
    exec: Exec,
    u: UniformInverse,
) -> f64 {
    let h = 0.5 * dt;
    let (cv, cw) = (h * u.inv_mass, h * u.inv_inertia);
    let same = refs.len() == p.pos.len();
    let (x, v, w) = (
        flat_mut(&mut p.pos),
        flat_mut(&mut p.vel),
        flat_mut(&mut p.omega),
    );
    let (f, t) = (flat(&p.force), flat(&p.torque));
    if !exec.is_parallel() {
        return kick_drift_flat_dispatch(x, v, w, f, t, same.then_some(refs), cv, cw, dt);
    }
    let c = 3 * FLAT_CHUNK_BALLS;
    let parts = (Parts::new(x, c), Parts::new(v, c), Parts::new(w, c));
    let worst = MaxF64::new();
    exec.for_each_part(parts.0.count(), &parts, |b, (x, v, w)| {
        let s = b * c;
        let r = same.then(|| &refs[b * FLAT_CHUNK_BALLS..b * FLAT_CHUNK_BALLS + x.len() / 3]);
        let (f, t) = (&f[s..s + x.len()], &t[s..s + x.len()]);
        worst.add(kick_drift_flat_dispatch(x, v, w, f, t, r, cv, cw, dt));
    });
    worst.get()
}

/// [`kick`] for a one-size system: flat loops over the components. The speed returned is
/// an upper bound (3 x the largest squared velocity component): it only gates the exact
/// check in `World::step`. Serial: the parallel path kicks each part inside its force
/// assembly ([`kick_part`]).
pub fn kick_uniform(p: &mut Particles, h: f64, u: UniformInverse) -> (f64, bool) {
    let (cv, cw) = (h * u.inv_mass, h * u.inv_inertia);
    let (v, w, x) = (flat_mut(&mut p.vel), flat_mut(&mut p.omega), flat(&p.pos));
    let (f, t) = (flat(&p.force), flat(&p.torque));
    kick_flat_dispatch(v, w, x, f, t, cv, cw)
}

/// The second half kick of one part of a one-size system, in place: the flat loop of
/// [`kick_uniform`], so the same bits and the same speed bound; for the parallel force
/// assembly, which kicks each part once its forces are complete. `cv`, `cw` = h / m,
/// h / I as [`kick_uniform`] forms them.
pub fn kick_part(
    v: &mut [Vec3],
    w: &mut [Vec3],
    x: &[Vec3],
    f: &[Vec3],
    t: &[Vec3],
    cv: f64,
    cw: f64,
) -> (f64, bool) {
    kick_flat_dispatch(flat_mut(v), flat_mut(w), flat(x), flat(f), flat(t), cv, cw)
}

/// The first half kick and drift of one part of a one-size system, in place: the flat
/// loop of [`kick_drift_uniform`] (the same bits and the same largest displacement from
/// `refs`, the part's reference positions; infinity without them). For the force assembly,
/// which takes the next step's kick and drift part by part while the part is in cache.
#[allow(clippy::too_many_arguments)]
pub fn kick_drift_part(
    x: &mut [Vec3],
    v: &mut [Vec3],
    w: &mut [Vec3],
    f: &[Vec3],
    t: &[Vec3],
    refs: Option<&[Vec3]>,
    cv: f64,
    cw: f64,
    dt: f64,
) -> f64 {
    let (x, v, w) = (flat_mut(x), flat_mut(v), flat_mut(w));
    kick_drift_flat_dispatch(x, v, w, flat(f), flat(t), refs, cv, cw, dt)
}

/// Combines the (speed bound, any non-finite) of two parts: exact in any order.
pub fn merge_kick(a: (f64, bool), b: (f64, bool)) -> (f64, bool) {
    (if b.0 > a.0 { b.0 } else { a.0 }, a.1 | b.1)
}

/// First half kick and drift: v += f dt / 2m, x += v dt (and the spin's half kick).
/// Returns the largest squared displacement from `refs` (the positions at the last list
/// build; infinity when their count differs).
pub fn kick_drift(p: &mut Particles, refs: &[Vec3], dt: f64, exec: Exec) -> f64 {
    let h = 0.5 * dt;
    let same = refs.len() == p.pos.len();
    // Balls lo.. of one part (or all): x, v, w are the part's.
    let part = |lo: usize, x: &mut [Vec3], v: &mut [Vec3], w: &mut [Vec3]| -> f64 {
        // Plain compare (one maxsd): a NaN position is caught after the step.
        let mut m = 0.0f64;
        for (o, ((x, v), w)) in x.iter_mut().zip(v.iter_mut()).zip(w.iter_mut()).enumerate() {
            let k = lo + o;
            let (f, t, im, ii) = (p.force[k], p.torque[k], p.inv_mass[k], p.inv_inertia[k]);
            // Work on locals: reading back a Vec3 just stored as 16 + 8 bytes with a
            // differently split load stalls store forwarding (seen in perf, ~30 %).
            let nv = *v + f * (h * im);
            let nx = *x + nv * dt;
            *v = nv;
            *w += t * (h * ii);
            *x = nx;
            let d2 = if same {
                (nx - refs[k]).norm_squared()
            } else {
                f64::INFINITY
            };
            m = if d2 > m { d2 } else { m };
        }
        m
    };
    let (mut x, mut v, mut w) = (
        std::mem::take(&mut p.pos),
        std::mem::take(&mut p.vel),
        std::mem::take(&mut p.omega),
    );
    let worst = if exec.is_parallel() {
        let parts = (
            Parts::new(&mut x, FLAT_CHUNK_BALLS),
            Parts::new(&mut v, FLAT_CHUNK_BALLS),
            Parts::new(&mut w, FLAT_CHUNK_BALLS),
        );
        let worst = MaxF64::new();
        exec.for_each_part(parts.0.count(), &parts, |b, (x, v, w)| {
            worst.add(part(b * FLAT_CHUNK_BALLS, x, v, w));
        });
        worst.get()
    } else {
        part(0, &mut x, &mut v, &mut w)
    };
    (p.pos, p.vel, p.omega) = (x, v, w);
    worst
}

/// Second half kick with the new forces. Returns (largest squared speed, whether any
/// velocity or position is non-finite).
pub fn kick(p: &mut Particles, h: f64, exec: Exec) -> (f64, bool) {
    let part = |lo: usize, v: &mut [Vec3], w: &mut [Vec3]| -> (f64, bool) {
        let mut acc = (0.0f64, false);
        for (o, (v, w)) in v.iter_mut().zip(w.iter_mut()).enumerate() {
            let k = lo + o;
            let (x, f, t) = (&p.pos[k], p.force[k], p.torque[k]);
            let nv = *v + f * (h * p.inv_mass[k]);
            *v = nv;
            *w += t * (h * p.inv_inertia[k]);
            let v2 = nv.norm_squared();
            // NaN or infinity in the velocity or position makes this sum non-finite.
            acc = merge_kick(acc, (v2, !(v2 + x.x + x.y + x.z).is_finite()));
        }
        acc
    };
    let (mut v, mut w) = (std::mem::take(&mut p.vel), std::mem::take(&mut p.omega));
    let out = if exec.is_parallel() {
        let parts = (
            Parts::new(&mut v, FLAT_CHUNK_BALLS),
            Parts::new(&mut w, FLAT_CHUNK_BALLS),
        );
        let (worst, bad) = (MaxF64::new(), AtomicBool::new(false));
        exec.for_each_part(parts.0.count(), &parts, |b, (v, w)| {
            let (m, z) = part(b * FLAT_CHUNK_BALLS, v, w);
            worst.add(m);
            if z {
                bad.store(true, Ordering::Relaxed);
            }
        });
        (worst.get(), bad.into_inner())
    } else {
        part(0, &mut v, &mut w)
    };
    (p.vel, p.omega) = (v, w);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn balls(n: usize, seed: u64) -> Particles {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut v = |s: f64| {
            Vec3::new(
                rng.gen::<f64>() - 0.5,
                rng.gen::<f64>() - 0.5,
                rng.gen::<f64>() - 0.5,
            ) * s
        };
        let mut p = Particles::with_capacity(n);
        for _ in 0..n {
            p.push(v(0.04), v(2.0), 2.5e-3, 6000.0);
        }
        for i in 0..n {
            p.omega[i] = v(300.0);
            p.force[i] = v(5.0);
            p.torque[i] = v(1e-3);
        }
        p
    }

    fn bits(p: &Particles) -> Vec<u64> {
        [&p.pos, &p.vel, &p.omega]
            .iter()
            .flat_map(|a| a.iter().flat_map(|v| v.iter().map(|x| x.to_bits())))
            .collect()
    }

    /// The flat one-size loops give the per-ball loops' bits (serial and parallel, ball
    /// counts around the lane and chunk sizes); the speed bound is an upper bound.
    #[test]
    fn flat_loops_equal_per_ball_loops() {
        let team = crate::dem::team::Team::new(2);
        for (n, par) in [
            (1, Exec::Serial),
            (7, Exec::Serial),
            (125, Exec::Team(&team)),
            (2051, Exec::Team(&team)),
            (2051, Exec::Rayon),
            (3000, Exec::Serial),
        ] {
            let (mut a, dt) = (balls(n, n as u64), 1.8e-7);
            let refs: Vec<Vec3> = a
                .pos
                .iter()
                .map(|x| x + Vec3::new(1e-5, -2e-5, 3e-6))
                .collect();
            let mut b = a.clone();
            let u = UniformInverse {
                inv_mass: a.inv_mass[0],
                inv_inertia: a.inv_inertia[0],
            };
            let da = kick_drift(&mut a, &refs, dt, par);
            let db = kick_drift_uniform(&mut b, &refs, dt, par, u);
            assert_eq!(da.to_bits(), db.to_bits(), "{n} balls: displacement");
            assert_eq!(bits(&a), bits(&b), "{n} balls: kick + drift");
            let (va, bad_a) = kick(&mut a, 0.5 * dt, par);
            let (vb, bad_b) = kick_uniform(&mut b, 0.5 * dt, u);
            assert_eq!(bits(&a), bits(&b), "{n} balls: kick");
            assert!(
                vb >= va && vb <= 3.0001 * va,
                "{n} balls: bound {vb} vs {va}"
            );
            assert!(!bad_a && !bad_b);
            // Other refs count: no displacement (infinity) on both.
            assert_eq!(
                kick_drift_uniform(&mut b, &refs[1..], dt, par, u),
                f64::INFINITY
            );
            // A NaN is reported.
            b.vel[n / 2].y = f64::NAN;
            assert!(kick_uniform(&mut b, 0.5 * dt, u).1, "{n} balls: NaN");
        }
    }
}
