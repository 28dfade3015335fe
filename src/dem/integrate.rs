//! Velocity Verlet (kick-drift-kick) over the balls: the integration scheme, apart from
//! the force computation. Per ball independent; the reductions (largest displacement,
//! largest speed, any non-finite value) are exact in any order, so the parallel loops give
//! the serial loops' bits.

use super::state::{Particles, Vec3};
use rayon::prelude::*;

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
            .reduce(|| (0.0, false), merge)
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
