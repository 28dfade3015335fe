//! The simulation pipeline, one step at a time (cf. rapier's stages):
//! kick -> drift -> broad phase (Verlet list, rebuilt on demand) -> narrow phase + contact
//! laws (pairs, then walls) -> deterministic force assembly -> kick -> checks.
//!
//! Integration is velocity Verlet (kick-drift-kick) for translation and rotation; velocity
//! dependent forces use the half-step velocity, as LIGGGHTS does.

use super::contact::{ContactLaw, LawCoefs, LawConfig};
use super::integrate;
use super::lanes;
use super::material::{harmonic, Material};
use super::narrow;
use super::neighbors::VerletList;
use super::state::{Particles, Vec3};
use super::timestep;
use super::walls::{Wall, WallProbe};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;

use super::contacts::{self, ChunkOut, PairOut, PAIR_CHUNK, PART_BALLS};
pub use super::contacts::{PairState, StepEvents, WallState};
pub use super::frame::FrameMotion;

/// Everything that defines the dynamics, apart from the particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub law: LawConfig,
    pub ball_material: Material,
    pub wall_material: Material,
    pub gravity: Vec3,
    pub frame: FrameMotion,
    pub dt_s: f64,
    /// Verlet skin (m).
    pub skin_m: f64,
    /// Use rayon inside the step from this many balls on (results are identical either way).
    pub parallel_min_balls: usize,
    /// A ball faster than this (m/s, simulation frame) stops the run with an error.
    pub v_limit_m_per_s: f64,
}

/// A run-stopping failure, naming the step and the ball.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    pub step: u64,
    pub time_s: f64,
    pub ball: usize,
    pub what: String,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "simulation blew up at step {} (t = {:.6e} s), ball {}: {}; the time step is probably too large",
            self.step, self.time_s, self.ball, self.what
        )
    }
}

impl std::error::Error for StepError {}

/// Serializable snapshot of the full dynamic state, for checkpoints.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub config: SimConfig,
    pub walls: Vec<Wall>,
    pub particles: Particles,
    pub time_s: f64,
    pub step: u64,
    pub pair_i: Vec<u32>,
    pub pair_j: Vec<u32>,
    pub pair_hist: Vec<Vec3>,
    pub pair_touching: Vec<bool>,
    pub wall_state: WallState,
    pub list_ref_pos: Vec<Vec3>,
}

pub struct World {
    pub config: SimConfig,
    pub walls: Vec<Wall>,
    pub particles: Particles,
    pub time_s: f64,
    pub step: u64,
    pub ball_law: ContactLaw,
    pub wall_law: ContactLaw,
    pub neighbors: VerletList,
    pub pairs: PairState,
    pub walls_state: WallState,
    pub events: StepEvents,
    old_i: Vec<u32>,
    old_j: Vec<u32>,
    old_hist: Vec<Vec3>,
    old_touching: Vec<bool>,
    initialised: bool,
    uniform: Option<Uniform>,
    /// Walls each ball may reach before the next list build (gap < skin at the build):
    /// CSR by ball, `wall_of[wall_start[b]..wall_start[b + 1]]`, increasing wall index.
    wall_start: Vec<u32>,
    wall_of: Vec<u32>,
    /// The same candidates by wall: balls (increasing) that may touch wall w.
    wall_balls: Vec<Vec<u32>>,
    /// Scratch: indices of this step's touching pairs (serial path).
    touch_buf: Vec<u32>,
    /// Scratch: contact events per fixed chunk of listed pairs (parallel path).
    /// Scratch: per fixed chunk of listed pairs, its contact events and touching pairs
    /// (parallel path).
    chunk_events: Vec<ChunkOut>,
    /// Scratch: this step's touching ball–wall candidates (ball, slot `ball * n_walls +
    /// wall`, probe), wall by wall (serial path, one size).
    wall_buf: Vec<(u32, u32, WallProbe)>,
    /// Largest squared displacement since the last list build (set by the drift).
    displacement2_since_build: f64,
    /// Scratch: velocities and spins after the second half kick when the parallel
    /// assembly does it (swapped with the particles' after the assembly).
    vel_next: Vec<Vec3>,
    omega_next: Vec<Vec3>,
}

fn check_dt(dt_s: f64) -> Result<(), String> {
    if !dt_s.is_finite() || dt_s <= 0.0 {
        return Err(format!("dt = {dt_s} s must be > 0"));
    }
    Ok(())
}

/// Contact coefficients of a one-size system, see [`World::uniform_coefs`].
#[derive(Clone, Copy)]
struct Uniform {
    ball: LawCoefs,
    wall: LawCoefs,
    /// r_i + r_j of every pair.
    rsum: f64,
    radius: f64,
    mass: f64,
    /// The laws these coefficients came from (cache key with radius and mass).
    laws: (ContactLaw, ContactLaw),
    /// 1 / m and 1 / I of every ball, when they are shared too (the flat integration loops).
    inverse: Option<integrate::UniformInverse>,
}

impl World {
    /// Build a world; returns warnings (e.g. a time step above the stability bound).
    pub fn new(
        config: SimConfig,
        walls: Vec<Wall>,
        particles: Particles,
    ) -> Result<(World, Vec<String>), String> {
        check_dt(config.dt_s)?;
        if !config.skin_m.is_finite() || config.skin_m <= 0.0 {
            return Err(format!("skin = {} m must be > 0", config.skin_m));
        }
        let ball_law = ContactLaw::new(
            &config.law,
            &config.ball_material,
            &config.ball_material,
            false,
        )?;
        let wall_law = ContactLaw::new(
            &config.law,
            &config.ball_material,
            &config.wall_material,
            true,
        )?;
        let n = particles.len();
        let nw = walls.len();
        let w = World {
            neighbors: VerletList::new(config.skin_m),
            config,
            walls,
            particles,
            time_s: 0.0,
            step: 0,
            ball_law,
            wall_law,
            pairs: PairState::default(),
            walls_state: WallState {
                hist: vec![Vec3::zeros(); n * nw],
                overlap: vec![0.0; n * nw],
                fn_n: vec![0.0; n * nw],
                vn: vec![0.0; n * nw],
            },
            events: StepEvents::default(),
            old_i: Vec::new(),
            old_j: Vec::new(),
            old_hist: Vec::new(),
            old_touching: Vec::new(),
            initialised: false,
            uniform: None,
            wall_start: Vec::new(),
            wall_of: Vec::new(),
            wall_balls: Vec::new(),
            touch_buf: Vec::new(),
            chunk_events: Vec::new(),
            wall_buf: Vec::new(),
            displacement2_since_build: f64::INFINITY,
            vel_next: Vec::new(),
            omega_next: Vec::new(),
        };
        let warnings = w.dt_warnings(10.0);
        Ok((w, warnings))
    }

    /// Change the time step (e.g. once the contact scales of the built world are known);
    /// returns the same warnings as [`World::new`].
    pub fn set_dt(&mut self, dt_s: f64) -> Result<Vec<String>, String> {
        check_dt(dt_s)?;
        self.config.dt_s = dt_s;
        Ok(self.dt_warnings(10.0))
    }

    /// Restore from a checkpoint snapshot; continuing gives the same bits as never stopping.
    pub fn from_snapshot(s: WorldSnapshot) -> Result<World, String> {
        let (mut w, _) = World::new(s.config, s.walls, s.particles)?;
        w.time_s = s.time_s;
        w.step = s.step;
        w.walls_state = s.wall_state;
        // Rebuild the same Verlet list (same reference positions), then take the saved
        // per-pair state. Forces and torques come from the snapshot: no recomputation.
        w.neighbors.build(&s.list_ref_pos, &w.particles.radius);
        if w.neighbors.pair_i != s.pair_i || w.neighbors.pair_j != s.pair_j {
            return Err(
                "checkpoint is inconsistent: the neighbour list does not rebuild identically"
                    .into(),
            );
        }
        w.old_i = s.pair_i;
        w.old_j = s.pair_j;
        w.old_hist = s.pair_hist;
        w.old_touching = s.pair_touching;
        w.restore_pairs();
        w.after_list_build();
        w.initialised = true;
        Ok(w)
    }

    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            config: self.config.clone(),
            walls: self.walls.clone(),
            particles: self.particles.clone(),
            time_s: self.time_s,
            step: self.step,
            pair_i: self.neighbors.pair_i.clone(),
            pair_j: self.neighbors.pair_j.clone(),
            pair_hist: self.pairs.hist.clone(),
            pair_touching: self.pairs.touching.clone(),
            wall_state: self.walls_state.clone(),
            list_ref_pos: self.neighbors.ref_positions().to_vec(),
        }
    }

    /// Warnings about the time step: above the stability bound of the stiffest pairing,
    /// or fewer than 10 steps across the shortest contact at `v_ref`.
    pub fn dt_warnings(&self, v_ref: f64) -> Vec<String> {
        let mut out = Vec::new();
        if self.particles.is_empty() {
            return out;
        }
        let (stable, dur) = self.contact_limits(v_ref);
        let dt = self.config.dt_s;
        if dt > stable {
            out.push(format!(
                "dt = {dt:.3e} s exceeds the stability bound {stable:.3e} s of the stiffest contact: expect a blow-up"
            ));
        }
        if dt > dur / 10.0 {
            out.push(format!(
                "dt = {dt:.3e} s resolves the shortest contact ({dur:.3e} s at {v_ref} m/s) with only {:.1} steps; \
                 forces and restitution will be inaccurate (default: {} steps)",
                dur / dt,
                timestep::DEFAULT_STEPS_PER_CONTACT
            ));
        }
        out
    }

    /// (stable dt bound, shortest contact duration) over ball–ball and ball–wall pairings
    /// of the smallest and largest balls, at approach speed v_ref.
    pub fn contact_limits(&self, v_ref: f64) -> (f64, f64) {
        let p = &self.particles;
        let (imin, imax) = {
            let mut a = 0;
            let mut b = 0;
            for i in 0..p.len() {
                if p.radius[i] < p.radius[a] {
                    a = i;
                }
                if p.radius[i] > p.radius[b] {
                    b = i;
                }
            }
            (a, b)
        };
        let mut stable = f64::INFINITY;
        let mut dur = f64::INFINITY;
        for &i in &[imin, imax] {
            for &(law, rj, mj) in &[
                (&self.ball_law, p.radius[i], p.mass[i]),
                (&self.wall_law, f64::INFINITY, f64::INFINITY),
            ] {
                let s = timestep::scales(law, p.radius[i], rj, p.mass[i], mj, v_ref);
                stable = stable.min(s.stable_dt_s);
                dur = dur.min(s.duration_s);
            }
        }
        (stable, dur)
    }

    fn rebuild_keep_old(&mut self) {
        let par = self.parallel();
        let p = &self.particles;
        self.neighbors.build_with(&p.pos, &p.radius, par);
        self.restore_pairs();
        self.after_list_build();
    }

    /// Refresh what is valid until the next list build: the one-size coefficients and the
    /// ball–wall candidates (the broad phase of the walls). A ball with gap >= skin cannot
    /// touch the wall before the next build (it moves at most skin / 2 until then).
    fn after_list_build(&mut self) {
        self.uniform = self.uniform_coefs();
        let p = &self.particles;
        let nw = self.walls.len();
        let skin = self.config.skin_m;
        self.wall_start.clear();
        self.wall_of.clear();
        self.wall_start.push(0);
        self.wall_balls.resize(nw, Vec::new());
        self.wall_balls.iter_mut().for_each(Vec::clear);
        let ws = &mut self.walls_state;
        for i in 0..p.len() {
            for (w, wall) in self.walls.iter().enumerate() {
                if wall.gap(&p.pos[i], p.radius[i]) < skin {
                    self.wall_of.push(w as u32);
                    self.wall_balls[w].push(i as u32);
                } else if ws.overlap[i * nw + w] != 0.0 {
                    // Not reachable: cannot be touching (kept for safety).
                    let k = i * nw + w;
                    ws.hist[k] = Vec3::zeros();
                    ws.overlap[k] = 0.0;
                    ws.fn_n[k] = 0.0;
                    ws.vn[k] = 0.0;
                }
            }
            self.wall_start.push(self.wall_of.len() as u32);
        }
    }

    /// Size the per-pair arrays for the current list and carry the old history over.
    fn restore_pairs(&mut self) {
        let np = self.neighbors.len();
        // Per-pair force buffers of the parallel path: read only for pairs touching in
        // the same step (which writes them first), so stale values need no zeroing.
        let np_par = if self.parallel() { np } else { 0 };
        let ps = &mut self.pairs;
        ps.hist.clear();
        ps.hist.resize(np, Vec3::zeros());
        ps.touching.clear();
        ps.touching.resize(np, false);
        // Merge old history into the new (both sorted by (i, j)).
        let (mut a, mut b) = (0usize, 0usize);
        while a < self.old_i.len() && b < np {
            let ka = (self.old_i[a], self.old_j[a]);
            let kb = (self.neighbors.pair_i[b], self.neighbors.pair_j[b]);
            match ka.cmp(&kb) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    ps.hist[b] = self.old_hist[a];
                    ps.touching[b] = self.old_touching[a];
                    a += 1;
                    b += 1;
                }
            }
        }
        for v in [&mut ps.force, &mut ps.torque_i, &mut ps.torque_j] {
            v.resize(np_par, Vec3::zeros());
        }
        for v in [&mut ps.overlap, &mut ps.fn_n] {
            v.clear();
            v.resize(np, 0.0);
        }
    }

    fn rebuild(&mut self) {
        std::mem::swap(&mut self.old_i, &mut self.neighbors.pair_i);
        std::mem::swap(&mut self.old_j, &mut self.neighbors.pair_j);
        std::mem::swap(&mut self.old_hist, &mut self.pairs.hist);
        std::mem::swap(&mut self.old_touching, &mut self.pairs.touching);
        // neighbors.build clears pair_i/pair_j (now holding the older buffers).
        self.rebuild_keep_old();
    }

    fn parallel(&self) -> bool {
        self.particles.len() >= self.config.parallel_min_balls
    }

    /// Body acceleration in the simulation frame at time t: gravity minus frame acceleration.
    pub fn body_acceleration(&self, t: f64) -> Vec3 {
        self.config.gravity - Vec3::new(0.0, 0.0, self.config.frame.acceleration(t))
    }

    /// Coefficients shared by every contact when all balls have the same radius and mass
    /// (every run of the paper's protocol); `None` for a size mix.
    fn uniform_coefs(&self) -> Option<Uniform> {
        let p = &self.particles;
        let (r, m) = (*p.radius.first()?, *p.mass.first()?);
        if p.radius.iter().any(|&x| x != r) || p.mass.iter().any(|&x| x != m) {
            return None;
        }
        let (im, ii) = (p.inv_mass[0], p.inv_inertia[0]);
        let inverse = (p.inv_mass.iter().all(|&x| x == im)
            && p.inv_inertia.iter().all(|&x| x == ii))
        .then_some(integrate::UniformInverse {
            inv_mass: im,
            inv_inertia: ii,
        });
        // The coefficients (damping calibration included) only change with size and mass.
        if let Some(u) = self.uniform {
            if u.radius == r && u.mass == m && u.laws == (self.ball_law, self.wall_law) {
                return Some(Uniform { inverse, ..u });
            }
        }
        let (re, rl) = self.ball_law.radii(r, r);
        let (we, wl) = self.wall_law.radii(r, f64::INFINITY);
        Some(Uniform {
            ball: self.ball_law.coefs(re, rl, harmonic(m, m)),
            wall: self.wall_law.coefs(we, wl, m),
            rsum: 2.0 * r,
            radius: r,
            mass: m,
            laws: (self.ball_law, self.wall_law),
            inverse,
        })
    }

    /// Forces and torques of the current positions. With `kick_h` (the half step), the
    /// parallel path of a one-size system also does the second half kick part by part
    /// inside its assembly (one pass over the balls and one fork–join fewer per step) and
    /// returns what [`integrate::kick_uniform`] would have; `None`: not done, the caller
    /// kicks.
    fn compute_forces(&mut self, kick_h: Option<f64>) -> Option<(f64, bool)> {
        let lim = 0.5 * self.config.skin_m;
        if self.displacement2_since_build > lim * lim
            || self.neighbors.ref_positions().len() != self.particles.len()
        {
            self.rebuild();
            self.uniform = self.uniform_coefs();
        }
        let dt = self.config.dt_s;
        let par = self.parallel();
        let uniform = self.uniform;
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let mut touch_buf = std::mem::take(&mut self.touch_buf);
        let mut chunk_events = std::mem::take(&mut self.chunk_events);
        let mut wall_buf = std::mem::take(&mut self.wall_buf);
        let mut vel_next = std::mem::take(&mut self.vel_next);
        let mut omega_next = std::mem::take(&mut self.omega_next);
        let mut kicked: Option<(f64, bool)> = None;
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
            // Each chunk writes the list offsets of its touching pairs to its part of
            // `touched` and their forces and torques compactly (entry e of the chunk's
            // part: its e-th touching pair), for the assembly below.
            let chunk = |((((((((h, t), f), ti), tj), ov), fnn), (pi, pj)), touch): PairChunk| {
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
                if let Some(u) = uniform {
                    let c = lanes::PairConst {
                        law,
                        k: u.ball,
                        radius: u.radius,
                        rsum: u.rsum,
                        dt,
                    };
                    contacts::chunk_one_size(
                        &c,
                        p,
                        pi,
                        pj,
                        &touch[..m],
                        h,
                        t,
                        (f, ti, tj),
                        ov,
                        fnn,
                        &mut e,
                    );
                } else {
                    for (e_out, &k) in touch[..m].iter().enumerate() {
                        let k = k as usize;
                        let (i, j) = (pi[k] as usize, pj[k] as usize);
                        let d = p.pos[i] - p.pos[j];
                        let o = pair_kernel(i, j, d, d.norm_squared(), &mut h[k]);
                        if !t[k] {
                            t[k] = true;
                            onset(&mut e, i, j, o.vn.abs());
                        }
                        f[e_out] = o.f;
                        ti[e_out] = o.ti;
                        tj[e_out] = o.tj;
                        ov[k] = o.overlap;
                        fnn[k] = o.fn_n;
                    }
                }
                // The chunk's ball range (pairs are sorted by i): the assembly skips chunks
                // that touch none of its balls.
                let (first_i, max_j) = touch[..m].iter().fold((u32::MAX, 0), |(a, b), &k| {
                    (a.min(pi[k as usize]), b.max(pj[k as usize]))
                });
                ChunkOut {
                    events: e,
                    touching: m as u32,
                    first_i,
                    max_j,
                }
            };
            type PairChunk<'a> = (
                (
                    (
                        (
                            (
                                (
                                    ((&'a mut [Vec3], &'a mut [bool]), &'a mut [Vec3]),
                                    &'a mut [Vec3],
                                ),
                                &'a mut [Vec3],
                            ),
                            &'a mut [f64],
                        ),
                        &'a mut [f64],
                    ),
                    (&'a [u32], &'a [u32]),
                ),
                &'a mut [u32],
            );
            // Sized at the list build when the path was parallel; the path may have been
            // switched (config.parallel_min_balls) since.
            let np = nl.pair_i.len();
            for v in [&mut ps.force, &mut ps.torque_i, &mut ps.torque_j] {
                v.resize(np, Vec3::zeros());
            }
            ps.touched.resize(np, 0);
            ps.hist
                .par_chunks_mut(PAIR_CHUNK)
                .zip(ps.touching.par_chunks_mut(PAIR_CHUNK))
                .zip(ps.force.par_chunks_mut(PAIR_CHUNK))
                .zip(ps.torque_i.par_chunks_mut(PAIR_CHUNK))
                .zip(ps.torque_j.par_chunks_mut(PAIR_CHUNK))
                .zip(ps.overlap.par_chunks_mut(PAIR_CHUNK))
                .zip(ps.fn_n.par_chunks_mut(PAIR_CHUNK))
                .zip(
                    nl.pair_i
                        .par_chunks(PAIR_CHUNK)
                        .zip(nl.pair_j.par_chunks(PAIR_CHUNK)),
                )
                .zip(ps.touched.par_chunks_mut(PAIR_CHUNK))
                // Small tasks: dense and loose regions of the list differ in work.
                .with_max_len(8)
                .map(chunk)
                .collect_into_vec(&mut chunk_events);
            for c in &chunk_events {
                ev.ball_ball_onsets += c.events.ball_ball_onsets;
                ev.ball_ball_onset_ke_j += c.events.ball_ball_onset_ke_j;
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
                let c = lanes::PairConst {
                    law,
                    k: u.ball,
                    radius: u.radius,
                    rsum: u.rsum,
                    dt,
                };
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
                    force[i] += o.f;
                    force[j] -= o.f;
                    torque[i] += o.ti;
                    torque[j] += o.tj;
                }
            }
        }
        self.events = ev;

        // Assembly: pair forces in list order (above, or per part below), walls, body force.
        let nw = self.walls.len();
        let walls = &self.walls;
        let wlaw = &self.wall_law;
        let acc = self.body_acceleration(self.time_s);
        let ps = &self.pairs;
        let (wall_start, wall_of) = (&self.wall_start, &self.wall_of);
        // One ball–wall candidate: updates the contact state, returns force and torque.
        let wall_contact = |i: usize,
                            w: usize,
                            h: &mut Vec3,
                            o: &mut f64,
                            fw: &mut f64,
                            v: &mut f64|
         -> Option<(Vec3, Vec3)> {
            let r = p.radius[i];
            match walls[w].probe(&p.pos[i], r) {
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
                    let vc = p.vel[i] - p.omega[i].cross(&pr.n) * lever;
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
        let n = p.len();
        if let (false, Some(u)) = (par, uniform) {
            // Serial, one size: probe the candidates (resetting separated ones), then the
            // law on LANES touching candidates at once (dem/lanes.rs, same bits); then the
            // body force.
            let c = lanes::PairConst {
                law: wlaw,
                k: u.wall,
                radius: u.radius,
                rsum: u.rsum,
                dt,
            };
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
            // Parallel: by parts of the balls (their number does not change the bits). A part sums, for each of its balls, the touching pairs'
            // forces in list order (the chunks' compact results, chunk by chunk), then the
            // ball's walls in wall order, then the body force: the serial path's order of
            // additions, so both paths give the same bits (tests/engine.rs).
            let chunk_events = &chunk_events;
            let assemble = |lo: usize,
                            fo: &mut [Vec3],
                            to: &mut [Vec3],
                            wh: &mut [Vec3],
                            wo: &mut [f64],
                            wf: &mut [f64],
                            wv: &mut [f64]| {
                let hi = lo + fo.len();
                fo.fill(Vec3::zeros());
                to.fill(Vec3::zeros());
                for (c, out) in chunk_events.iter().enumerate() {
                    if out.touching == 0 {
                        continue;
                    }
                    if out.first_i as usize >= hi {
                        // Sorted by i: no later chunk has a pair of this part either.
                        break;
                    }
                    if (out.max_j as usize) < lo {
                        continue;
                    }
                    let base = c * PAIR_CHUNK;
                    for e in base..base + out.touching as usize {
                        let k = base + ps.touched[e] as usize;
                        let (i, j) = (nl.pair_i[k] as usize, nl.pair_j[k] as usize);
                        if (lo..hi).contains(&i) {
                            fo[i - lo] += ps.force[e];
                            to[i - lo] += ps.torque_i[e];
                        }
                        if (lo..hi).contains(&j) {
                            fo[j - lo] -= ps.force[e];
                            to[j - lo] += ps.torque_j[e];
                        }
                    }
                }
                for i in lo..hi {
                    let (cs, ce) = (wall_start[i] as usize, wall_start[i + 1] as usize);
                    for &w in &wall_of[cs..ce] {
                        let w = w as usize;
                        let s = (i - lo) * nw + w;
                        if let Some((fc, tc)) =
                            wall_contact(i, w, &mut wh[s], &mut wo[s], &mut wf[s], &mut wv[s])
                        {
                            fo[i - lo] += fc;
                            to[i - lo] += tc;
                        }
                    }
                    fo[i - lo] += acc * p.mass[i];
                }
            };
            // Parts of PART_BALLS balls (not one per thread): the bottom of a bed holds
            // more contacts than its top, and small parts let the threads even out.
            let cb = PART_BALLS;
            if nw == 0 {
                // chunks_mut(0) is not allowed; the walls arrays are empty.
                force
                    .par_chunks_mut(cb)
                    .zip(torque.par_chunks_mut(cb))
                    .enumerate()
                    .for_each(|(c, (fo, to))| {
                        assemble(c * cb, fo, to, &mut [], &mut [], &mut [], &mut [])
                    });
            } else {
                type Part<'a> = (
                    usize,
                    (
                        (
                            ((&'a mut [Vec3], &'a mut [Vec3]), &'a mut [Vec3]),
                            &'a mut [f64],
                        ),
                        (&'a mut [f64], &'a mut [f64]),
                    ),
                );
                let cw = cb * nw;
                let parts = force
                    .par_chunks_mut(cb)
                    .zip(torque.par_chunks_mut(cb))
                    .zip(ws.hist.par_chunks_mut(cw))
                    .zip(ws.overlap.par_chunks_mut(cw))
                    .zip(ws.fn_n.par_chunks_mut(cw).zip(ws.vn.par_chunks_mut(cw)))
                    .enumerate();
                if let Some((h, u)) = kick_h.zip(uniform.and_then(|u| u.inverse)) {
                    // Each part, once assembled, takes its second half kick (into the
                    // scratch arrays: the wall contacts above read the old velocities).
                    let (cv, cw) = (h * u.inv_mass, h * u.inv_inertia);
                    vel_next.resize(n, Vec3::zeros());
                    omega_next.resize(n, Vec3::zeros());
                    kicked = Some(
                        parts
                            .zip(
                                vel_next
                                    .par_chunks_mut(cb)
                                    .zip(omega_next.par_chunks_mut(cb)),
                            )
                            .map(
                                |((c, ((((fo, to), wh), wo), (wf, wv))), (vo, om)): (Part, _)| {
                                    let lo = c * cb;
                                    assemble(lo, fo, to, wh, wo, wf, wv);
                                    let r = lo..lo + fo.len();
                                    integrate::kick_part(
                                        &p.vel[r.clone()],
                                        &p.omega[r.clone()],
                                        vo,
                                        om,
                                        &p.pos[r],
                                        fo,
                                        to,
                                        cv,
                                        cw,
                                    )
                                },
                            )
                            .reduce(|| (0.0, false), integrate::merge_kick),
                    );
                } else {
                    parts.for_each(|(c, ((((fo, to), wh), wo), (wf, wv))): Part| {
                        assemble(c * cb, fo, to, wh, wo, wf, wv)
                    });
                }
            }
        }
        debug_assert_eq!(force.len(), n);
        self.particles.force = force;
        self.particles.torque = torque;
        if kicked.is_some() {
            std::mem::swap(&mut self.particles.vel, &mut vel_next);
            std::mem::swap(&mut self.particles.omega, &mut omega_next);
        }
        self.vel_next = vel_next;
        self.omega_next = omega_next;
        self.touch_buf = touch_buf;
        self.chunk_events = chunk_events;
        self.wall_buf = wall_buf;
        kicked
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<(), StepError> {
        if !self.initialised {
            self.compute_forces(None);
            self.initialised = true;
        }
        let dt = self.config.dt_s;
        let h = 0.5 * dt;
        // Kick + drift (dem/integrate.rs), tracking the largest displacement since the
        // last list build.
        let par = self.parallel();
        // One size (shared 1/m, 1/I; cached at list builds): flat loops, the same bits.
        let inverse = self.uniform.and_then(|u| u.inverse);
        let refs = self.neighbors.ref_positions();
        let max_d2 = match inverse {
            Some(u) => integrate::kick_drift_uniform(&mut self.particles, refs, dt, par, u),
            None => integrate::kick_drift(&mut self.particles, refs, dt, par),
        };
        self.displacement2_since_build = max_d2;
        self.time_s += dt;
        self.step += 1;
        let fused = self.compute_forces(Some(h));
        let vlim2 = self.config.v_limit_m_per_s * self.config.v_limit_m_per_s;
        let inverse = self.uniform.and_then(|u| u.inverse);
        // `worst` may be an upper bound: it only gates the exact check below.
        let (worst, any_bad) = match (fused, inverse) {
            (Some(k), _) => k,
            (None, Some(u)) => integrate::kick_uniform(&mut self.particles, h, par, u),
            (None, None) => integrate::kick(&mut self.particles, h, par),
        };
        let p = &mut self.particles;
        let mut bad: Option<(usize, String)> = None;
        if any_bad || worst > vlim2 {
            // Rare path: find the first offending ball.
            for i in 0..p.len() {
                let v2 = p.vel[i].norm_squared();
                if !v2.is_finite() || !p.pos[i].norm_squared().is_finite() || v2 > vlim2 {
                    bad = Some((
                        i,
                        if v2.is_finite() {
                            format!(
                                "speed {:.3e} m/s exceeds the limit {} m/s (kinetic energy blow-up)",
                                v2.sqrt(),
                                self.config.v_limit_m_per_s
                            )
                        } else {
                            "position or velocity is NaN/infinite".to_string()
                        },
                    ));
                    break;
                }
            }
        }
        if let Some((ball, what)) = bad {
            return Err(StepError {
                step: self.step,
                time_s: self.time_s,
                ball,
                what,
            });
        }
        Ok(())
    }

    /// Balls that may touch wall `w` until the next neighbour-list build (every ball
    /// touching it now is among them), in increasing order. Changes only when
    /// `neighbors.builds` does.
    pub fn wall_candidates(&self, w: usize) -> &[u32] {
        self.wall_balls.get(w).map_or(&[], |v| v.as_slice())
    }

    /// Number of walls (for indexing `walls_state`).
    pub fn n_walls(&self) -> usize {
        self.walls.len()
    }

    /// Total mechanical energy in the simulation frame (kinetic + gravitational potential
    /// along -gravity + elastic energy of the normal springs), J. Used by the energy test
    /// (valid for a static frame).
    pub fn mechanical_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = p.kinetic_energy();
        for i in 0..p.len() {
            e -= p.mass[i] * self.config.gravity.dot(&p.pos[i]);
            for w in 0..self.walls.len() {
                let d = self.walls_state.overlap[i * self.walls.len() + w];
                let (re, rl) = self.wall_law.radii(p.radius[i], f64::INFINITY);
                e += self.wall_law.normal_potential(d, re, rl);
            }
        }
        for k in 0..self.neighbors.len() {
            let (i, j) = (
                self.neighbors.pair_i[k] as usize,
                self.neighbors.pair_j[k] as usize,
            );
            let (re, rl) = self.ball_law.radii(p.radius[i], p.radius[j]);
            e += self
                .ball_law
                .normal_potential(self.pairs.overlap[k], re, rl);
        }
        e
    }
}
