//! Velocity Verlet (kick-drift-kick) over the balls: the integration scheme, apart from
//! the force computation. Per ball independent; the reductions (largest displacement,
//! largest speed, any non-finite value) are exact in any order, so the parallel loops give
//! the serial loops' bits.

use super::lanes::avx2_dispatch;
use super::state::{Particles, Vec3};
use rayon::prelude::*;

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

avx2_dispatch! {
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
        let mut m = [0.0f64; 4];
        let xs: &[Vec3] = bytemuck::cast_slice(x);
        let mut blocks = xs.chunks_exact(4).zip(refs.chunks_exact(4));
        for (a, r) in blocks.by_ref() {
            for l in 0..4 {
                let d2 = (a[l] - r[l]).norm_squared();
                m[l] = if d2 > m[l] { d2 } else { m[l] };
            }
        }
        let rest = xs.len() / 4 * 4;
        for (a, r) in xs[rest..].iter().zip(&refs[rest..]) {
            let d2 = (a - r).norm_squared();
            m[0] = if d2 > m[0] { d2 } else { m[0] };
        }
        m.into_iter().fold(0.0, |a, b| if b > a { b } else { a })
    }
}

avx2_dispatch! {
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
        let mut m = [0.0f64; 4];
        // x * 0 is 0 for a finite x and NaN otherwise; NaN stays in the sum.
        let mut z = [0.0f64; 4];
        for (w, &t) in w.iter_mut().zip(t) {
            *w += t * cw;
        }
        for ((v, f), x) in v
            .chunks_exact_mut(4)
            .zip(f.chunks_exact(4))
            .zip(x.chunks_exact(4))
        {
            for l in 0..4 {
                let nv = v[l] + f[l] * cv;
                v[l] = nv;
                let v2 = nv * nv;
                m[l] = if v2 > m[l] { v2 } else { m[l] };
                z[l] += (nv + x[l]) * 0.0;
            }
        }
        let k = v.len() / 4 * 4;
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
    par: bool,
    u: UniformInverse,
) -> f64 {
    let h = 0.5 * dt;
    let (cv, cw) = (h * u.inv_mass, h * u.inv_inertia);
    let same = refs.len() == p.pos.len();
    let pick = |a: f64, b: f64| if b > a { b } else { a };
    let (x, v, w) = (
        flat_mut(&mut p.pos),
        flat_mut(&mut p.vel),
        flat_mut(&mut p.omega),
    );
    let (f, t) = (flat(&p.force), flat(&p.torque));
    if par {
        let c = 3 * FLAT_CHUNK_BALLS;
        x.par_chunks_mut(c)
            .zip(v.par_chunks_mut(c))
            .zip(w.par_chunks_mut(c))
            .zip(f.par_chunks(c).zip(t.par_chunks(c)))
            .enumerate()
            .map(|(b, (((x, v), w), (f, t)))| {
                let r = same.then(|| {
                    let s = b * FLAT_CHUNK_BALLS;
                    &refs[s..s + x.len() / 3]
                });
                kick_drift_flat_dispatch(x, v, w, f, t, r, cv, cw, dt)
            })
            .reduce(|| 0.0, pick)
    } else {
        kick_drift_flat_dispatch(x, v, w, f, t, same.then_some(refs), cv, cw, dt)
    }
}

/// [`kick`] for a one-size system: flat loops over the components. The speed returned is
/// an upper bound (3 x the largest squared velocity component): it only gates the exact
/// check in `World::step`.
pub fn kick_uniform(p: &mut Particles, h: f64, par: bool, u: UniformInverse) -> (f64, bool) {
    let (cv, cw) = (h * u.inv_mass, h * u.inv_inertia);
    let (v, w, x) = (flat_mut(&mut p.vel), flat_mut(&mut p.omega), flat(&p.pos));
    let (f, t) = (flat(&p.force), flat(&p.torque));
    if par {
        let c = 3 * FLAT_CHUNK_BALLS;
        v.par_chunks_mut(c)
            .zip(w.par_chunks_mut(c))
            .zip(x.par_chunks(c))
            .zip(f.par_chunks(c).zip(t.par_chunks(c)))
            .map(|(((v, w), x), (f, t))| kick_flat_dispatch(v, w, x, f, t, cv, cw))
            .reduce(|| (0.0, false), merge_kick)
    } else {
        kick_flat_dispatch(v, w, x, f, t, cv, cw)
    }
}

/// The second half kick of one part of a one-size system, written to `v_out`, `w_out`
/// (from `v`, `w`): the flat loop of [`kick_uniform`], so the same bits and the same
/// speed bound; for the parallel force assembly, which kicks each part once its forces
/// are complete. `cv`, `cw` = h / m, h / I as [`kick_uniform`] forms them.
#[allow(clippy::too_many_arguments)]
pub fn kick_part(
    v: &[Vec3],
    w: &[Vec3],
    v_out: &mut [Vec3],
    w_out: &mut [Vec3],
    x: &[Vec3],
    f: &[Vec3],
    t: &[Vec3],
    cv: f64,
    cw: f64,
) -> (f64, bool) {
    v_out.copy_from_slice(v);
    w_out.copy_from_slice(w);
    kick_flat_dispatch(
        flat_mut(v_out),
        flat_mut(w_out),
        flat(x),
        flat(f),
        flat(t),
        cv,
        cw,
    )
}

/// Combines the (speed bound, any non-finite) of two parts: exact in any order.
pub fn merge_kick(a: (f64, bool), b: (f64, bool)) -> (f64, bool) {
    (if b.0 > a.0 { b.0 } else { a.0 }, a.1 | b.1)
}

/// First half kick and drift: v += f dt / 2m, x += v dt (and the spin's half kick).
/// Returns the largest squared displacement from `refs` (the positions at the last list
/// build; infinity when their count differs).
pub fn kick_drift(p: &mut Particles, refs: &[Vec3], dt: f64, par: bool) -> f64 {
    let h = 0.5 * dt;
    let same = refs.len() == p.pos.len();
    let kick_drift = |k: usize,
                      x: &mut Vec3,
                      v: &mut Vec3,
                      w: &mut Vec3,
                      f: &Vec3,
                      t: &Vec3,
                      im: f64,
                      ii: f64|
     -> f64 {
        // Work on locals: reading back a Vec3 just stored as 16 + 8 bytes with a
        // differently split load stalls store forwarding (seen in perf, ~30 %).
        let nv = *v + f * (h * im);
        let nx = *x + nv * dt;
        *v = nv;
        *w += t * (h * ii);
        *x = nx;
        if same {
            (nx - refs[k]).norm_squared()
        } else {
            f64::INFINITY
        }
    };
    // Plain compare (one maxsd): a NaN position is caught after the step.
    let pick = |a: f64, b: f64| if b > a { b } else { a };
    if par {
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.omega.par_iter_mut())
            .zip(p.force.par_iter().zip(p.torque.par_iter()))
            .zip(p.inv_mass.par_iter().zip(p.inv_inertia.par_iter()))
            .enumerate()
            .with_min_len(1024)
            .map(|(k, ((((x, v), w), (f, t)), (&im, &ii)))| kick_drift(k, x, v, w, f, t, im, ii))
            .reduce(|| 0.0, pick)
    } else {
        let mut m = 0.0f64;
        for (k, ((((x, v), w), (f, t)), (&im, &ii))) in p
            .pos
            .iter_mut()
            .zip(p.vel.iter_mut())
            .zip(p.omega.iter_mut())
            .zip(p.force.iter().zip(p.torque.iter()))
            .zip(p.inv_mass.iter().zip(p.inv_inertia.iter()))
            .enumerate()
        {
            m = pick(m, kick_drift(k, x, v, w, f, t, im, ii));
        }
        m
    }
}

/// Second half kick with the new forces. Returns (largest squared speed, whether any
/// velocity or position is non-finite).
pub fn kick(p: &mut Particles, h: f64, par: bool) -> (f64, bool) {
    let kick = |v: &mut Vec3, w: &mut Vec3, x: &Vec3, f: &Vec3, t: &Vec3, im: f64, ii: f64| {
        let nv = *v + f * (h * im);
        *v = nv;
        *w += t * (h * ii);
        let v2 = nv.norm_squared();
        // NaN or infinity in the velocity or position makes this sum non-finite.
        (v2, !(v2 + x.x + x.y + x.z).is_finite())
    };
    let merge = |a: (f64, bool), b: (f64, bool)| (if b.0 > a.0 { b.0 } else { a.0 }, a.1 | b.1);
    if par {
        p.vel
            .par_iter_mut()
            .zip(p.omega.par_iter_mut())
            .zip(p.pos.par_iter())
            .zip(
                p.force
                    .par_iter()
                    .zip(p.torque.par_iter())
                    .zip(p.inv_mass.par_iter().zip(p.inv_inertia.par_iter())),
            )
            .with_min_len(1024)
            .map(|(((v, w), x), ((f, t), (&im, &ii)))| kick(v, w, x, f, t, im, ii))
            .reduce(|| (0.0, false), merge_kick)
    } else {
        let mut acc = (0.0f64, false);
        for (((v, w), x), ((f, t), (&im, &ii))) in p
            .vel
            .iter_mut()
            .zip(p.omega.iter_mut())
            .zip(p.pos.iter())
            .zip(
                p.force
                    .iter()
                    .zip(p.torque.iter())
                    .zip(p.inv_mass.iter().zip(p.inv_inertia.iter())),
            )
        {
            acc = merge(acc, kick(v, w, x, f, t, im, ii));
        }
        acc
    }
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
        for (n, par) in [
            (1, false),
            (7, false),
            (125, false),
            (2051, true),
            (3000, false),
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
            let (vb, bad_b) = kick_uniform(&mut b, 0.5 * dt, par, u);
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
            assert!(kick_uniform(&mut b, 0.5 * dt, par, u).1, "{n} balls: NaN");
        }
    }
}
