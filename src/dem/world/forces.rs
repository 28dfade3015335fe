//! The force pass of a step: narrow phase and contact laws over the listed pairs
//! (serial, or fixed chunks in parallel), then the deterministic assembly of pair, wall
//! and body forces per ball (the parallel path also takes the second half kick there).

use super::{bad_ball, lap, Kicked, StepEvents, World};
use crate::dem::contacts::{
    self, BallSums, ChunkBuckets, Contributions, PairOut, PairSink, PAIR_CHUNK, PART_BALLS,
};
use crate::dem::integrate;
use crate::dem::material::harmonic;
use crate::dem::narrow;
use crate::dem::state::Vec3;
use crate::dem::team::{Exec, MaxF64, Parts};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

impl World {
    /// Forces and torques of the current positions. With `kick_h` (the half step), the
    /// parallel path of a one-size system also does the second half kick part by part
    /// inside its assembly (one pass over the balls and one fork–join fewer per step) and
    /// returns what [`integrate::kick_uniform`] would have; with `drift_next` too, each
    /// part then takes the exact velocity check and the next step's first half kick and
    /// drift (`World::step_ahead`). [`Kicked::No`]: not done, the caller kicks.
    pub(super) fn compute_forces(
        &mut self,
        exec: Exec,
        kick_h: Option<f64>,
        drift_next: bool,
    ) -> Kicked {
        let mut clock = std::time::Instant::now();
        let lim = 0.5 * self.config.skin_m;
        if self.lists_stale
            || self.displacement2_since_build > lim * lim
            || self.neighbors.ref_positions().len() != self.particles.len()
        {
            // (`after_list_build` refreshes the one-size coefficients.)
            self.rebuild(exec);
            self.stage_times.list_builds += 1;
            self.stage_times.lists_s += lap(&mut clock);
        }
        let dt = self.config.dt_s;
        let par = self.parallel();
        let uniform = self.uniform;
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let mut touch_buf = std::mem::take(&mut self.touch_buf);
        let mut chunk_events = std::mem::take(&mut self.chunk_events);
        let mut contrib = std::mem::take(&mut self.contrib);
        let mut wall_buf = std::mem::take(&mut self.wall_buf);
        let mut kicked = Kicked::No;
        let mut moved_d2 = f64::INFINITY;
        let p = &self.particles;
        let law = &self.ball_law;
        let nl = &self.neighbors;
        // The contact kernel of one touching pair (dist2 < (ri + rj)^2).
        let pair_kernel = |i: usize, j: usize, d: Vec3, dist2: f64, hist: &mut Vec3| -> PairOut {
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let dist = dist2.sqrt();
            let n = d * (1.0 / dist);
            let delta = ri + rj - dist;
            let li = ri - 0.5 * delta;
            let lj = rj - 0.5 * delta;
            // Contact-point velocities: v_i + w_i x (-li n) minus v_j + w_j x (lj n).
            let vr = (p.vel[i] - p.vel[j]) - (p.omega[i] * li + p.omega[j] * lj).cross(&n);
            let vn = vr.dot(&n);
            let vt = vr - n * vn;
            let k = match uniform {
                Some(u) => u.ball,
                None => {
                    let (r_eff, r_lin) = law.radii(ri, rj);
                    law.coefs(r_eff, r_lin, harmonic(p.mass[i], p.mass[j]))
                }
            };
            let o = law.force_with(&k, delta, &n, vn, &vt, dt, hist);
            let f = n * o.fn_n + o.ft;
            // Torques (-li n) x f and (lj n) x (-f): both are -l (n x f).
            let c = n.cross(&f);
            PairOut {
                f,
                ti: c * -li,
                tj: c * -lj,
                vn,
                overlap: delta,
                fn_n: o.fn_n,
            }
        };
        let ps = &mut self.pairs;
        let mut ev = StepEvents::default();
        let onset = |ev: &mut StepEvents, i: usize, j: usize, vn: f64| {
            ev.onset(p.mass[i], p.mass[j], vn);
        };
        if par {
            // Fixed chunks of listed pairs (not one per thread): each chunk sums its own
            // onset events in pair order and the chunk sums are added in chunk order, so
            // the events do not depend on the thread count and need no serial pass.
            // Each chunk puts its touching pairs' forces and torques into its buckets
            // (`Contributions`), one per part of the receiving balls, for the assembly.
            let np = nl.pair_i.len();
            let nchunks = np.div_ceil(PAIR_CHUNK);
            chunk_events.resize(nchunks, StepEvents::default());
            contrib.size(nchunks, p.len());
            if touch_buf.len() < np {
                touch_buf.resize(np, 0);
            }
            let c = PAIR_CHUNK;
            let (hs, ts) = (Parts::new(&mut ps.hist, c), Parts::new(&mut ps.touching, c));
            let (ovs, fns) = (Parts::new(&mut ps.overlap, c), Parts::new(&mut ps.fn_n, c));
            let (tds, ce) = (Parts::new(&mut touch_buf, c), Contributions::PER_CHUNK);
            let (ces, ends) = (
                Parts::new(&mut contrib.entries, ce),
                Parts::new(&mut contrib.ends, contrib.parts),
            );
            let outs = Parts::new(&mut chunk_events, 1);
            let chunk = |k: usize| {
                // SAFETY: task k takes part k of each array, once.
                let (h, t, ov, fnn, touch, out) = unsafe {
                    (
                        hs.get(k),
                        ts.get(k),
                        ovs.get(k),
                        fns.get(k),
                        tds.get(k),
                        &mut outs.get(k)[0],
                    )
                };
                // SAFETY: as above.
                let mut buckets = unsafe {
                    ChunkBuckets {
                        entries: ces.get(k),
                        next: ends.get(k),
                        // The one-size lane kernel's torques on i and j are one value.
                        combine: uniform.is_some(),
                    }
                };
                let r = k * c..(k * c + c).min(np);
                let (pi, pj) = (&nl.pair_i[r.clone()], &nl.pair_j[r]);
                let mut e = StepEvents::default();
                // Narrow phase into the chunk's touching-pair buffer (as the serial path).
                let mut m = 0usize;
                if let Some(u) = uniform {
                    // A pair that was not touching already has zero history and overlap.
                    m = narrow::touching_pairs(&p.pos, pi, pj, u.rsum * u.rsum, t, touch, |k| {
                        h[k] = Vec3::zeros();
                        ov[k] = 0.0;
                        fnn[k] = 0.0;
                    });
                } else {
                    for k in 0..pi.len() {
                        let (i, j) = (pi[k] as usize, pj[k] as usize);
                        let d = p.pos[i] - p.pos[j];
                        let rsum = p.radius[i] + p.radius[j];
                        let now = d.norm_squared() < rsum * rsum;
                        touch[m] = k as u32;
                        m += now as usize;
                        if !now && t[k] {
                            // A pair that was not touching already has zero history and overlap.
                            t[k] = false;
                            h[k] = Vec3::zeros();
                            ov[k] = 0.0;
                            fnn[k] = 0.0;
                        }
                    }
                }
                buckets.lay_out(pi, pj, &touch[..m]);
                if let Some(u) = uniform {
                    let c = u.lane_const(law, u.ball, dt);
                    contacts::chunk_one_size(
                        &c,
                        p,
                        pi,
                        pj,
                        &touch[..m],
                        h,
                        t,
                        &mut buckets,
                        ov,
                        fnn,
                        &mut e,
                    );
                } else {
                    for &k in &touch[..m] {
                        let k = k as usize;
                        let (i, j) = (pi[k] as usize, pj[k] as usize);
                        let d = p.pos[i] - p.pos[j];
                        let o = pair_kernel(i, j, d, d.norm_squared(), &mut h[k]);
                        if !t[k] {
                            t[k] = true;
                            onset(&mut e, i, j, o.vn.abs());
                        }
                        buckets.pair(i, j, o.f, o.ti, o.tj);
                        ov[k] = o.overlap;
                        fnn[k] = o.fn_n;
                    }
                }
                *out = e;
            };
            exec.for_each(nchunks, chunk);
            for c in &chunk_events {
                ev.ball_ball_onsets += c.ball_ball_onsets;
                ev.ball_ball_onset_ke_j += c.ball_ball_onset_ke_j;
            }
        } else {
            // Serial path (chosen by ball count only, never by thread count): accumulate
            // pair forces straight into the balls, in pair order.
            force.iter_mut().for_each(|f| *f = Vec3::zeros());
            torque.iter_mut().for_each(|t| *t = Vec3::zeros());
            // Narrow phase first, without branches on the outcome: the indices of touching
            // pairs go to a buffer (most listed pairs are apart); pairs that just separated
            // lose their history. Then the contact law runs on the touching pairs only, in
            // pair order, so independent contacts overlap in the CPU.
            let np = nl.pair_i.len();
            if touch_buf.len() < np {
                touch_buf.resize(np, 0);
            }
            let mut m = 0usize;
            if let Some(u) = uniform {
                let (hist, overlap, fn_n) = (&mut ps.hist, &mut ps.overlap, &mut ps.fn_n);
                m = narrow::touching_pairs(
                    &p.pos,
                    &nl.pair_i,
                    &nl.pair_j,
                    u.rsum * u.rsum,
                    &mut ps.touching,
                    &mut touch_buf,
                    |k| {
                        hist[k] = Vec3::zeros();
                        overlap[k] = 0.0;
                        fn_n[k] = 0.0;
                    },
                );
            } else {
                for (k, (&i, &j)) in nl.pair_i.iter().zip(&nl.pair_j).enumerate() {
                    let (i, j) = (i as usize, j as usize);
                    let d = p.pos[i] - p.pos[j];
                    let rsum = p.radius[i] + p.radius[j];
                    let now = d.norm_squared() < rsum * rsum;
                    touch_buf[m] = k as u32;
                    m += now as usize;
                    if !now && ps.touching[k] {
                        ps.touching[k] = false;
                        ps.hist[k] = Vec3::zeros();
                        ps.overlap[k] = 0.0;
                        ps.fn_n[k] = 0.0;
                    }
                }
            }
            if let Some(u) = uniform {
                // One size: the law on LANES contacts at once (same bits as the scalar
                // kernel, dem/lanes.rs); gathered, computed, then applied in pair order.
                let c = u.lane_const(law, u.ball, dt);
                contacts::pairs_one_size(
                    &c,
                    p,
                    &nl.pair_i,
                    &nl.pair_j,
                    &touch_buf[..m],
                    ps,
                    &mut force,
                    &mut torque,
                    &mut ev,
                );
            } else {
                let mut sums = BallSums {
                    force: &mut force,
                    torque: &mut torque,
                };
                for &k in &touch_buf[..m] {
                    let k = k as usize;
                    let (i, j) = (nl.pair_i[k] as usize, nl.pair_j[k] as usize);
                    let d = p.pos[i] - p.pos[j];
                    let o = pair_kernel(i, j, d, d.norm_squared(), &mut ps.hist[k]);
                    if !ps.touching[k] {
                        ps.touching[k] = true;
                        onset(&mut ev, i, j, o.vn.abs());
                    }
                    ps.overlap[k] = o.overlap;
                    ps.fn_n[k] = o.fn_n;
                    sums.pair(i, j, o.f, o.ti, o.tj);
                }
            }
        }
        self.events = ev;
        let pairs_s = lap(&mut clock);

        // With the second half kick (parallel path, one size): each part, once assembled,
        // takes it in place (its wall contacts, which read its balls' velocities, come
        // first). h / m and h / I, formed as `integrate::kick_uniform` forms them.
        let kick = kick_h
            .zip(uniform.and_then(|u| u.inverse))
            .filter(|_| par)
            .map(|(h, u)| (h * u.inv_mass, h * u.inv_inertia));
        let n = self.particles.len();
        // The parts' velocities and spins, taken out to be kicked in place (the particles
        // are only read from here on); with the next step's drift, the positions too.
        let (mut vel, mut omega) = match kick {
            Some(_) => (
                std::mem::take(&mut self.particles.vel),
                std::mem::take(&mut self.particles.omega),
            ),
            None => (Vec::new(), Vec::new()),
        };
        let drift = drift_next && kick.is_some();
        let (mut pos, mut step_vel, mut step_pos) = if drift {
            self.step_vel.resize(n, Vec3::zeros());
            self.step_pos.resize(n, Vec3::zeros());
            (
                std::mem::take(&mut self.particles.pos),
                std::mem::take(&mut self.step_vel),
                std::mem::take(&mut self.step_pos),
            )
        } else {
            (Vec::new(), Vec::new(), Vec::new())
        };
        let p = &self.particles;

        // Assembly: pair forces in list order (above, or per part below), walls, body force.
        let nw = self.walls.len();
        let walls = &self.walls;
        let wlaw = &self.wall_law;
        let acc = self.body_acceleration(self.time_s);
        let (wall_start, wall_of) = (&self.wall_start, &self.wall_of);
        // One ball–wall candidate: updates the contact state, returns force and torque.
        // `xi`, `vi`, `wi`: the ball's position, velocity and spin.
        let wall_contact = |i: usize,
                            xi: &Vec3,
                            vi: &Vec3,
                            wi: &Vec3,
                            w: usize,
                            h: &mut Vec3,
                            o: &mut f64,
                            fw: &mut f64,
                            v: &mut f64|
         -> Option<(Vec3, Vec3)> {
            let r = p.radius[i];
            match walls[w].probe(xi, r) {
                None => {
                    // Reset only on separation (most candidates touch no wall).
                    if *o != 0.0 {
                        *h = Vec3::zeros();
                        *o = 0.0;
                        *fw = 0.0;
                        *v = 0.0;
                    }
                    None
                }
                Some(pr) => {
                    let lever = r - pr.delta;
                    let vc = vi - wi.cross(&pr.n) * lever;
                    let vn = vc.dot(&pr.n);
                    let vt = vc - pr.n * vn;
                    let k = match uniform {
                        Some(u) => u.wall,
                        None => {
                            let (r_eff, r_lin) = wlaw.radii(r, f64::INFINITY);
                            wlaw.coefs(r_eff, r_lin, p.mass[i])
                        }
                    };
                    let out = wlaw.force_with(&k, pr.delta, &pr.n, vn, &vt, dt, h);
                    let fwall = pr.n * out.fn_n + out.ft;
                    *o = pr.delta;
                    *fw = out.fn_n;
                    *v = vn;
                    Some((fwall, -(pr.n.cross(&fwall) * lever)))
                }
            }
        };
        let ws = &mut self.walls_state;
        if let (false, Some(u)) = (par, uniform) {
            // Serial, one size: probe the candidates (resetting separated ones), then the
            // law on LANES touching candidates at once (dem/lanes.rs, same bits); then the
            // body force.
            let c = u.lane_const(wlaw, u.wall, dt);
            contacts::walls_one_size(
                &c,
                walls,
                &self.wall_balls,
                p,
                ws,
                &mut wall_buf,
                &mut force,
                &mut torque,
            );
            for (f, &m) in force.iter_mut().zip(&p.mass) {
                *f += acc * m;
            }
        } else if !par {
            // Serial: walls (candidates, wall by wall: each ball still sums its walls in
            // wall order after its pairs), then the body force, as the parallel path does.
            for (w, balls) in self.wall_balls.iter().enumerate() {
                for &i in balls {
                    let i = i as usize;
                    let k = i * nw + w;
                    if let Some((fc, tc)) = wall_contact(
                        i,
                        &p.pos[i],
                        &p.vel[i],
                        &p.omega[i],
                        w,
                        &mut ws.hist[k],
                        &mut ws.overlap[k],
                        &mut ws.fn_n[k],
                        &mut ws.vn[k],
                    ) {
                        force[i] += fc;
                        torque[i] += tc;
                    }
                }
            }
            for (f, &m) in force.iter_mut().zip(&p.mass) {
                *f += acc * m;
            }
        } else {
            // Parallel: by parts of the balls (their number does not change the bits). A
            // part sums, for each of its balls, its pair contributions in list order (its
            // bucket of each chunk, chunk by chunk), then the ball's walls in wall order,
            // then the body force: the serial path's order of additions, so both paths give
            // the same bits (tests/engine.rs).
            let nchunks = chunk_events.len();
            let contrib = &contrib;
            // `xq`, `vq`, `wq`: the part's positions, velocities and spins. Returns how
            // many of its balls touched a wall, their offsets in `touched`.
            #[allow(clippy::too_many_arguments)]
            let assemble = |q: usize,
                            fo: &mut [Vec3],
                            to: &mut [Vec3],
                            wh: &mut [Vec3],
                            wo: &mut [f64],
                            wf: &mut [f64],
                            wv: &mut [f64],
                            xq: &[Vec3],
                            vq: &[Vec3],
                            wq: &[Vec3],
                            touched: &mut [u16; PART_BALLS]|
             -> usize {
                let lo = q * PART_BALLS;
                let hi = lo + fo.len();
                fo.fill(Vec3::zeros());
                to.fill(Vec3::zeros());
                for c in 0..nchunks {
                    if nl.pair_i[c * PAIR_CHUNK] as usize >= hi {
                        // Sorted by i (and i < j): no later chunk has a pair of this part.
                        break;
                    }
                    for e in contrib.bucket(c, q) {
                        e.add_to(lo, fo, to);
                    }
                }
                let mut m = 0usize;
                for i in lo..hi {
                    let (cs, ce) = (wall_start[i] as usize, wall_start[i + 1] as usize);
                    let mut any = false;
                    for &w in &wall_of[cs..ce] {
                        let w = w as usize;
                        let s = (i - lo) * nw + w;
                        if let Some((fc, tc)) = wall_contact(
                            i,
                            &xq[i - lo],
                            &vq[i - lo],
                            &wq[i - lo],
                            w,
                            &mut wh[s],
                            &mut wo[s],
                            &mut wf[s],
                            &mut wv[s],
                        ) {
                            fo[i - lo] += fc;
                            to[i - lo] += tc;
                            any = true;
                        }
                    }
                    touched[m] = (i - lo) as u16;
                    m += any as usize;
                    fo[i - lo] += acc * p.mass[i];
                }
                m
            };
            // Parts of PART_BALLS balls (not one per thread): the bottom of a bed holds
            // more contacts than its top, and small parts let the threads even out.
            let cb = PART_BALLS;
            let cw = cb * nw;
            let (fs, ts) = (Parts::new(&mut force, cb), Parts::new(&mut torque, cb));
            // Wall arrays of a part: `cw` slots (empty arrays without walls).
            let cw1 = cw.max(1);
            let (whs, wos) = (
                Parts::new(&mut ws.hist, cw1),
                Parts::new(&mut ws.overlap, cw1),
            );
            let (wfs, wvs) = (Parts::new(&mut ws.fn_n, cw1), Parts::new(&mut ws.vn, cw1));
            // Empty (unused) without the kick, or without the drift.
            let (vos, oms) = (Parts::new(&mut vel, cb), Parts::new(&mut omega, cb));
            let (xs, svs) = (Parts::new(&mut pos, cb), Parts::new(&mut step_vel, cb));
            let sps = Parts::new(&mut step_pos, cb);
            let (worst, bad) = (MaxF64::new(), AtomicBool::new(false));
            // The drift's largest displacement; the first offending ball (`usize::MAX`:
            // none).
            let (moved, first_bad) = (MaxF64::new(), AtomicUsize::new(usize::MAX));
            let vlim2 = self.config.v_limit_m_per_s * self.config.v_limit_m_per_s;
            let refs = nl.ref_positions();
            let same = refs.len() == n;
            exec.for_each(n.div_ceil(cb), |c| {
                // SAFETY: task c takes part c of each array, once.
                let (fo, to, wh, wo, wf, wv) = unsafe {
                    (
                        fs.get(c),
                        ts.get(c),
                        whs.get(c),
                        wos.get(c),
                        wfs.get(c),
                        wvs.get(c),
                    )
                };
                let r = c * cb..c * cb + fo.len();
                let mut touched = [0u16; PART_BALLS];
                let Some((cv, c_spin)) = kick else {
                    let (xq, vq, wq) = (&p.pos[r.clone()], &p.vel[r.clone()], &p.omega[r]);
                    assemble(c, fo, to, wh, wo, wf, wv, xq, vq, wq, &mut touched);
                    return;
                };
                // SAFETY: as above.
                let (vq, wq) = unsafe { (vos.get(c), oms.get(c)) };
                if !drift {
                    let xq = &p.pos[r];
                    assemble(c, fo, to, wh, wo, wf, wv, xq, vq, wq, &mut touched);
                    let (m, z) = integrate::kick_part(vq, wq, xq, fo, to, cv, c_spin);
                    worst.add(m);
                    if z {
                        bad.store(true, Ordering::Relaxed);
                    }
                    return;
                }
                // SAFETY: as above.
                let (xq, sv, sp) = unsafe { (xs.get(c), svs.get(c), sps.get(c)) };
                let m = assemble(c, fo, to, wh, wo, wf, wv, xq, vq, wq, &mut touched);
                let (v2, z) = integrate::kick_part(vq, wq, xq, fo, to, cv, c_spin);
                if z || v2 > vlim2 {
                    // Rare: the exact check (World::step's), on the full step's values.
                    if let Some(o) = (0..xq.len()).find(|&o| bad_ball(xq, vq, o, vlim2)) {
                        // Left at the full step for the error message.
                        first_bad.fetch_min(r.start + o, Ordering::Relaxed);
                        return;
                    }
                }
                // The full-step velocity and position of the balls on walls (their impact
                // energy and point).
                for &o in &touched[..m] {
                    sv[o as usize] = vq[o as usize];
                    sp[o as usize] = xq[o as usize];
                }
                let rq = same.then(|| &refs[r]);
                let d2 = integrate::kick_drift_part(xq, vq, wq, fo, to, rq, cv, c_spin, dt);
                moved.add(d2);
            });
            kicked = if drift {
                let first = first_bad.into_inner();
                moved_d2 = moved.get();
                Kicked::Checked((first != usize::MAX).then_some(first))
            } else if kick.is_some() {
                Kicked::Bound(worst.get(), bad.into_inner())
            } else {
                Kicked::No
            };
        }
        debug_assert_eq!(force.len(), n);
        self.particles.force = force;
        self.particles.torque = torque;
        if kick.is_some() {
            self.particles.vel = vel;
            self.particles.omega = omega;
        }
        if drift {
            self.particles.pos = pos;
            self.step_vel = step_vel;
            self.step_pos = step_pos;
            self.displacement2_since_build = moved_d2;
            self.ahead = true;
        }
        self.touch_buf = touch_buf;
        self.chunk_events = chunk_events;
        self.contrib = contrib;
        self.wall_buf = wall_buf;
        self.stage_times.pairs_s += pairs_s;
        self.stage_times.assembly_s += lap(&mut clock);
        kicked
    }
}
