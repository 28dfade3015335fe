//! Assembly of a step's forces per ball, in a fixed order of additions: its pair
//! forces in list order, its walls in wall order, the body force. Serial: after the pair
//! pass has summed into the balls. Parallel: by parts of `PART_BALLS` balls, each reading
//! its buckets of the pair chunks; a part may then take the second half kick and the next
//! step's drift in place (`World::step_ahead`). Both orders are the same, so both paths
//! give the same bits (tests/engine.rs).

use super::pair_pass::{Contributions, PairScratch, PAIR_CHUNK, PART_BALLS};
use super::sizes::Sizes;
use super::wall_pass::{wall_range, Bodies, Candidates, Pending, WallSlices};
use super::{bad_ball, Kicked, World};
use crate::dem::integrate;
use crate::dem::state::{Particles, Vec3};
use crate::dem::team::{Exec, MaxF64, Parts};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// What a parallel part does after its sums: nothing, the second half kick (h / m,
/// h / I), or the kick, the exact velocity check and the next step's drift too.
#[derive(Clone, Copy)]
pub(super) enum PartKick {
    None,
    Kick(f64, f64),
    KickDrift(f64, f64),
}

/// `buf` with at least `len` entries (it grows at the first steps, then stays).
fn sized(buf: &mut Vec<Pending>, len: usize) -> &mut [Pending] {
    if buf.len() < len.max(1) {
        buf.resize(len.max(1), Pending::default());
    }
    buf
}

impl World {
    /// Serial assembly: the wall pass over all balls, then the body force.
    pub(super) fn assemble_serial<Z: Sizes>(
        &mut self,
        z: &Z,
        force: &mut [Vec3],
        torque: &mut [Vec3],
    ) {
        let acc = self.body_acceleration(self.time_s);
        let p = &self.particles;
        let cand = Candidates {
            walls: &self.walls,
            by_wall: &self.wall_balls,
            chamber: self.wall_law.kind,
            substrate: self.substrate_law.kind,
        };
        let bodies = Bodies {
            lo: 0,
            x: &p.pos,
            v: &p.vel,
            w: &p.omega,
            force: &mut *force,
            torque: &mut *torque,
        };
        let st = WallSlices::all(&mut self.walls_state);
        let buf = sized(&mut self.wall_buf, p.len() * self.walls.len());
        wall_range::<Z, _>(z, cand, p, bodies, st, buf, |_| {});
        for (f, &m) in force.iter_mut().zip(&p.mass) {
            *f += acc * m;
        }
    }

    /// Parallel assembly by parts (their number does not change the bits), with `kick`.
    pub(super) fn assemble_parts<Z: Sizes>(
        &mut self,
        exec: Exec,
        z: &Z,
        sc: &PairScratch,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        kick: PartKick,
    ) -> Kicked {
        let n = self.particles.len();
        let nw = self.walls.len();
        let acc = self.body_acceleration(self.time_s);
        let dt = self.config.dt_s;
        let vlim2 = self.config.v_limit_m_per_s * self.config.v_limit_m_per_s;
        let drift = matches!(kick, PartKick::KickDrift(..));
        // The velocities and spins, taken out to be kicked in place (the particles are
        // only read from here on); with the drift, the positions too.
        let kicks = !matches!(kick, PartKick::None);
        let take = |v: &mut Vec<Vec3>, on: bool| if on { std::mem::take(v) } else { Vec::new() };
        let mut vel = take(&mut self.particles.vel, kicks);
        let mut omega = take(&mut self.particles.omega, kicks);
        let mut pos = take(&mut self.particles.pos, drift);
        if drift {
            self.step_vel.resize(n, Vec3::zeros());
            self.step_pos.resize(n, Vec3::zeros());
        }
        let mut step_vel = take(&mut self.step_vel, drift);
        let mut step_pos = take(&mut self.step_pos, drift);
        let p = &self.particles;
        let nl = &self.neighbors;
        let cand = Candidates {
            walls: &self.walls,
            by_wall: &self.wall_balls,
            chamber: self.wall_law.kind,
            substrate: self.substrate_law.kind,
        };
        let contrib = &sc.contrib;
        let nchunks = sc.chunk_events.len();
        // Parts of PART_BALLS balls (not one per thread): the bottom of a bed holds more
        // contacts than its top, and small parts let the threads even out.
        let cb = PART_BALLS;
        // Wall arrays of a part: `cb * nw` slots (at least 1: empty arrays without walls).
        let cw = (cb * nw).max(1);
        let ws = &mut self.walls_state;
        let (fs, ts) = (Parts::new(force, cb), Parts::new(torque, cb));
        let (whs, wos) = (
            Parts::new(&mut ws.hist, cw),
            Parts::new(&mut ws.overlap, cw),
        );
        let (wfs, wvs) = (Parts::new(&mut ws.fn_n, cw), Parts::new(&mut ws.vn, cw));
        let wds = Parts::new(&mut ws.dmax, cw);
        let bufs = Parts::new(sized(&mut self.wall_buf, n * nw), cw);
        // Empty (unused) without the kick, or without the drift.
        let (vos, oms) = (Parts::new(&mut vel, cb), Parts::new(&mut omega, cb));
        let (xs, svs) = (Parts::new(&mut pos, cb), Parts::new(&mut step_vel, cb));
        let sps = Parts::new(&mut step_pos, cb);
        let (worst, bad) = (MaxF64::new(), AtomicBool::new(false));
        // The drift's largest displacement; the first offending ball (`usize::MAX`: none).
        let (moved, first_bad) = (MaxF64::new(), AtomicUsize::new(usize::MAX));
        let refs = nl.ref_positions();
        let ctx = PartCtx {
            z,
            p,
            cand,
            contrib,
            pair_i: &nl.pair_i,
            nchunks,
            acc,
            dt,
            vlim2,
            refs: (refs.len() == n).then_some(refs),
            kick,
        };
        exec.for_each(n.div_ceil(cb), |q| {
            // SAFETY: task q takes part q of each array, once (empty parts without the
            // kick or the drift).
            let a = unsafe {
                PartArrays {
                    force: fs.get(q),
                    torque: ts.get(q),
                    walls: WallSlices {
                        hist: whs.get(q),
                        overlap: wos.get(q),
                        fn_n: wfs.get(q),
                        vn: wvs.get(q),
                        dmax: wds.get(q),
                    },
                    buf: bufs.get(q),
                    vel: vos.get(q),
                    omega: oms.get(q),
                    pos: xs.get(q),
                    step_vel: svs.get(q),
                    step_pos: sps.get(q),
                }
            };
            match assemble_part::<Z>(&ctx, q, a) {
                PartOut::Summed => {}
                PartOut::Kicked(v2, z) => {
                    worst.add(v2);
                    if z {
                        bad.store(true, Ordering::Relaxed);
                    }
                }
                PartOut::Drifted(d2) => moved.add(d2),
                PartOut::Bad(i) => {
                    first_bad.fetch_min(i, Ordering::Relaxed);
                }
            }
        });
        if kicks {
            self.particles.vel = vel;
            self.particles.omega = omega;
        }
        match kick {
            PartKick::None => Kicked::No,
            PartKick::Kick(..) => Kicked::Bound(worst.get(), bad.into_inner()),
            PartKick::KickDrift(..) => {
                self.particles.pos = pos;
                self.step_vel = step_vel;
                self.step_pos = step_pos;
                self.displacement2_since_build = moved.get();
                self.ahead = true;
                let first = first_bad.into_inner();
                Kicked::Checked((first != usize::MAX).then_some(first))
            }
        }
    }
}

/// What every part of the parallel assembly reads.
struct PartCtx<'a, Z> {
    z: &'a Z,
    p: &'a Particles,
    cand: Candidates<'a>,
    contrib: &'a Contributions,
    pair_i: &'a [u32],
    nchunks: usize,
    /// Body acceleration (gravity and the frame's pseudo-force).
    acc: Vec3,
    dt: f64,
    vlim2: f64,
    /// The list's reference positions, when they are the balls' (the drift's displacement).
    refs: Option<&'a [Vec3]>,
    kick: PartKick,
}

/// One part's arrays; the velocities and spins are empty without the kick, the positions
/// and full-step copies without the drift.
struct PartArrays<'a> {
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    walls: WallSlices<'a>,
    buf: &'a mut [Pending],
    vel: &'a mut [Vec3],
    omega: &'a mut [Vec3],
    pos: &'a mut [Vec3],
    step_vel: &'a mut [Vec3],
    step_pos: &'a mut [Vec3],
}

/// What a part reports.
enum PartOut {
    /// Forces only.
    Summed,
    /// Kicked: the bound of its largest squared speed, and whether anything is non-finite.
    Kicked(f64, bool),
    /// Kicked and drifted: its largest squared displacement since the list build.
    Drifted(f64),
    /// The exact check failed at this ball (left at the full step).
    Bad(usize),
}

/// Part q: its pair sums (its bucket of each chunk, chunk by chunk), its walls, the body
/// force; then the kick, or the kick, the exact velocity check and the drift.
fn assemble_part<Z: Sizes>(c: &PartCtx<Z>, q: usize, a: PartArrays) -> PartOut {
    let PartArrays {
        force: fo,
        torque: to,
        walls: st,
        buf,
        vel: vq,
        omega: wq,
        pos: xq,
        step_vel: sv,
        step_pos: sp,
    } = a;
    let p = c.p;
    let r = q * PART_BALLS..q * PART_BALLS + fo.len();
    fo.fill(Vec3::zeros());
    to.fill(Vec3::zeros());
    for k in 0..c.nchunks {
        if c.pair_i[k * PAIR_CHUNK] as usize >= r.end {
            // Sorted by i (and i < j): no later chunk has a pair of this part.
            break;
        }
        for e in c.contrib.bucket(k, q) {
            e.add_to(r.start, fo, to);
        }
    }
    let (x, v, w): (&[Vec3], &[Vec3], &[Vec3]) = match c.kick {
        PartKick::None => (&p.pos[r.clone()], &p.vel[r.clone()], &p.omega[r.clone()]),
        PartKick::Kick(..) => (&p.pos[r.clone()], vq, wq),
        PartKick::KickDrift(..) => (xq, vq, wq),
    };
    // Balls on walls, each once per wall it touches.
    let mut touched = [0u16; 2 * PART_BALLS];
    let mut m = 0usize;
    let bodies = Bodies {
        lo: r.start,
        x,
        v,
        w,
        force: &mut *fo,
        torque: &mut *to,
    };
    wall_range::<Z, _>(c.z, c.cand, p, bodies, st, buf, |o| {
        if m < touched.len() {
            touched[m] = o as u16;
        }
        m += 1;
    });
    for (f, &mass) in fo.iter_mut().zip(&p.mass[r.clone()]) {
        *f += c.acc * mass;
    }
    match c.kick {
        PartKick::None => PartOut::Summed,
        PartKick::Kick(cv, cw) => {
            let (v2, z) = integrate::kick_part(vq, wq, &p.pos[r], fo, to, cv, cw);
            PartOut::Kicked(v2, z)
        }
        PartKick::KickDrift(cv, cw) => {
            let (v2, z) = integrate::kick_part(vq, wq, xq, fo, to, cv, cw);
            if z || v2 > c.vlim2 {
                // Rare: the exact check (World::step's), on the full step's values.
                if let Some(o) = (0..xq.len()).find(|&o| bad_ball(xq, vq, o, c.vlim2)) {
                    return PartOut::Bad(r.start + o);
                }
            }
            // The full-step velocity and position of the balls on walls (their impact
            // energy and point); all of the part's if more contacts touched than the list
            // holds.
            if m <= touched.len() {
                for &o in &touched[..m] {
                    sv[o as usize] = vq[o as usize];
                    sp[o as usize] = xq[o as usize];
                }
            } else {
                sv.copy_from_slice(vq);
                sp.copy_from_slice(xq);
            }
            let rq = c.refs.map(|refs| &refs[r]);
            PartOut::Drifted(integrate::kick_drift_part(
                xq, vq, wq, fo, to, rq, cv, cw, c.dt,
            ))
        }
    }
}
