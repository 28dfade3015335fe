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
use crate::dem::contact_state::WallState;
use crate::dem::integrate;
use crate::dem::state::{zero_vecs, Particles, Vec3};
use crate::dem::team::{split_struct, Exec, MaxF64, Parts};
use std::ops::Range;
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
        let vlim2 = self.config.v_limit_m_per_s * self.config.v_limit_m_per_s;
        let mut taken = Taken::take(self, kick);
        let nl = &self.neighbors;
        let refs = nl.ref_positions();
        let ctx = PartCtx {
            z,
            p: &self.particles,
            cand: Candidates {
                walls: &self.walls,
                by_wall: &self.wall_balls,
                chamber: self.wall_law.kind,
                substrate: self.substrate_law.kind,
            },
            contrib: &sc.contrib,
            pair_i: &nl.pair_i,
            nchunks: sc.chunk_events.len(),
            acc,
            dt: self.config.dt_s,
            vlim2,
            refs: (refs.len() == n).then_some(refs),
            kick,
        };
        let buf = sized(&mut self.wall_buf, n * nw);
        let views = PartViews::new(force, torque, &mut self.walls_state, buf, &mut taken, nw);
        let tally = Tally::new();
        // Part q of each array (empty parts without the kick or the drift).
        exec.for_each_part(n.div_ceil(PART_BALLS), &views, |q, a| {
            tally.add(assemble_part::<Z>(&ctx, q, a));
        });
        taken.put_back(self);
        tally.finish(self, kick)
    }
}

/// The arrays the parts kick or drift in place, taken out of the world for the phase (the
/// particles are only read meanwhile): the velocities and spins with the kick; with the
/// drift, the positions and the full-step copies too. Empty where unused.
struct Taken {
    kick: PartKick,
    vel: Vec<Vec3>,
    omega: Vec<Vec3>,
    pos: Vec<Vec3>,
    step_vel: Vec<Vec3>,
    step_pos: Vec<Vec3>,
}

impl Taken {
    fn take(w: &mut World, kick: PartKick) -> Taken {
        let (kicks, drift) = Taken::what(kick);
        let n = w.particles.len();
        if drift {
            w.step_vel.resize(n, Vec3::zeros());
            w.step_pos.resize(n, Vec3::zeros());
        }
        let take = |v: &mut Vec<Vec3>, on: bool| if on { std::mem::take(v) } else { Vec::new() };
        Taken {
            kick,
            vel: take(&mut w.particles.vel, kicks),
            omega: take(&mut w.particles.omega, kicks),
            pos: take(&mut w.particles.pos, drift),
            step_vel: take(&mut w.step_vel, drift),
            step_pos: take(&mut w.step_pos, drift),
        }
    }

    /// Back into the world, the arrays that were taken.
    fn put_back(self, w: &mut World) {
        let (kicks, drift) = Taken::what(self.kick);
        if kicks {
            w.particles.vel = self.vel;
            w.particles.omega = self.omega;
        }
        if drift {
            w.particles.pos = self.pos;
            w.step_vel = self.step_vel;
            w.step_pos = self.step_pos;
        }
    }

    /// Whether `kick` kicks, and whether it drifts.
    fn what(kick: PartKick) -> (bool, bool) {
        let kicks = !matches!(kick, PartKick::None);
        (kicks, matches!(kick, PartKick::KickDrift(..)))
    }
}

split_struct! {
    /// The walls' contact state in parts of `PART_BALLS * nw` slots.
    struct WallParts<'a> => WallSlices {
        hist: Parts<'a, Vec3>,
        overlap: Parts<'a, f64>,
        fn_n: Parts<'a, f64>,
        vn: Parts<'a, f64>,
        dmax: Parts<'a, f64>,
    }
}

split_struct! {
    /// The balls' sums and own state in parts of `PART_BALLS` balls.
    struct MotionParts<'a> => PartMotion {
        force: Parts<'a, Vec3>,
        torque: Parts<'a, Vec3>,
        vel: Parts<'a, Vec3>,
        omega: Parts<'a, Vec3>,
        pos: Parts<'a, Vec3>,
        step_vel: Parts<'a, Vec3>,
        step_pos: Parts<'a, Vec3>,
    }
}

split_struct! {
    /// The phase's arrays, handed out by part: `PART_BALLS` balls each, with their walls'
    /// `PART_BALLS * nw` slots (at least 1: empty arrays without walls).
    struct PartViews<'a> => PartArrays {
        walls: WallParts<'a>,
        buf: Parts<'a, Pending>,
        m: MotionParts<'a>,
    }
}

impl<'a> PartViews<'a> {
    fn new(
        force: &'a mut [Vec3],
        torque: &'a mut [Vec3],
        ws: &'a mut WallState,
        buf: &'a mut [Pending],
        t: &'a mut Taken,
        nw: usize,
    ) -> Self {
        // Parts of PART_BALLS balls (not one per thread): the bottom of a bed holds more
        // contacts than its top, and small parts let the threads even out.
        let (cb, cw) = (PART_BALLS, (PART_BALLS * nw).max(1));
        PartViews {
            walls: WallParts {
                hist: Parts::new(&mut ws.hist, cw),
                overlap: Parts::new(&mut ws.overlap, cw),
                fn_n: Parts::new(&mut ws.fn_n, cw),
                vn: Parts::new(&mut ws.vn, cw),
                dmax: Parts::new(&mut ws.dmax, cw),
            },
            buf: Parts::new(buf, cw),
            m: MotionParts {
                force: Parts::new(force, cb),
                torque: Parts::new(torque, cb),
                vel: Parts::new(&mut t.vel, cb),
                omega: Parts::new(&mut t.omega, cb),
                pos: Parts::new(&mut t.pos, cb),
                step_vel: Parts::new(&mut t.step_vel, cb),
                step_pos: Parts::new(&mut t.step_pos, cb),
            },
        }
    }
}

/// The parts' reports, reduced across tasks (exact in any order).
struct Tally {
    /// The kick's largest squared speed bound, and whether anything is non-finite.
    worst: MaxF64,
    bad: AtomicBool,
    /// The drift's largest displacement; the first offending ball (`usize::MAX`: none).
    moved: MaxF64,
    first_bad: AtomicUsize,
}

impl Tally {
    fn new() -> Tally {
        Tally {
            worst: MaxF64::new(),
            bad: AtomicBool::new(false),
            moved: MaxF64::new(),
            first_bad: AtomicUsize::new(usize::MAX),
        }
    }

    #[inline]
    fn add(&self, out: PartOut) {
        match out {
            PartOut::Summed => {}
            PartOut::Kicked(v2, z) => {
                self.worst.add(v2);
                if z {
                    self.bad.store(true, Ordering::Relaxed);
                }
            }
            PartOut::Drifted(d2) => self.moved.add(d2),
            PartOut::Bad(i) => {
                self.first_bad.fetch_min(i, Ordering::Relaxed);
            }
        }
    }

    /// What `kick` found; after the drift, the world is ahead, with its displacement.
    fn finish(self, w: &mut World, kick: PartKick) -> Kicked {
        match kick {
            PartKick::None => Kicked::No,
            PartKick::Kick(..) => Kicked::Bound(self.worst.get(), self.bad.into_inner()),
            PartKick::KickDrift(..) => {
                w.displacement2_since_build = self.moved.get();
                w.ahead = true;
                let first = self.first_bad.into_inner();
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

/// One part's arrays.
struct PartArrays<'a> {
    walls: WallSlices<'a>,
    buf: &'a mut [Pending],
    m: PartMotion<'a>,
}

/// One part's sums and own state: the velocities and spins are empty without the kick,
/// the positions and full-step copies without the drift.
struct PartMotion<'a> {
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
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

/// The balls of a part on walls (offsets, once per wall each touches), the first
/// `2 * PART_BALLS` of them; `m` counts them all.
struct Touched {
    ids: [u16; 2 * PART_BALLS],
    m: usize,
}

impl Touched {
    #[inline(always)]
    fn new() -> Touched {
        Touched {
            ids: [0u16; 2 * PART_BALLS],
            m: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, o: usize) {
        if self.m < self.ids.len() {
            self.ids[self.m] = o as u16;
        }
        self.m += 1;
    }

    /// The full-step velocity `v` and position `x` of the touched balls into `sv`, `sp`
    /// (their impact energy and point); all of the part's if more touched than it holds.
    #[inline]
    fn keep(&self, v: &[Vec3], x: &[Vec3], sv: &mut [Vec3], sp: &mut [Vec3]) {
        if self.m <= self.ids.len() {
            for &o in &self.ids[..self.m] {
                sv[o as usize] = v[o as usize];
                sp[o as usize] = x[o as usize];
            }
        } else {
            sv.copy_from_slice(v);
            sp.copy_from_slice(x);
        }
    }
}

/// Part q: its pair sums, its walls, the body force; then the kick, or the kick, the
/// exact velocity check and the drift.
fn assemble_part<Z: Sizes>(c: &PartCtx<Z>, q: usize, a: PartArrays) -> PartOut {
    let PartArrays { walls, buf, m } = a;
    let p = c.p;
    let r = q * PART_BALLS..q * PART_BALLS + m.force.len();
    add_pair_buckets(c, q, &r, m.force, m.torque);
    let (x, v, w): (&[Vec3], &[Vec3], &[Vec3]) = match c.kick {
        PartKick::None => (&p.pos[r.clone()], &p.vel[r.clone()], &p.omega[r.clone()]),
        PartKick::Kick(..) => (&p.pos[r.clone()], m.vel, m.omega),
        PartKick::KickDrift(..) => (m.pos, m.vel, m.omega),
    };
    // Balls on walls, each once per wall it touches.
    let mut touched = Touched::new();
    let bodies = Bodies {
        lo: r.start,
        x,
        v,
        w,
        force: &mut *m.force,
        torque: &mut *m.torque,
    };
    wall_range::<Z, _>(c.z, c.cand, p, bodies, walls, buf, |o| touched.push(o));
    for (f, &mass) in m.force.iter_mut().zip(&p.mass[r.clone()]) {
        *f += c.acc * mass;
    }
    match c.kick {
        PartKick::None => PartOut::Summed,
        PartKick::Kick(cv, cw) => {
            let (v2, z) =
                integrate::kick_part(m.vel, m.omega, &p.pos[r], m.force, m.torque, cv, cw);
            PartOut::Kicked(v2, z)
        }
        PartKick::KickDrift(cv, cw) => kick_check_drift(c, r, m, &touched, cv, cw),
    }
}

/// Zeroes the sums of part q (balls `r`) and adds its pair forces: its bucket of each
/// chunk, chunk by chunk, up to the first chunk past the part.
#[inline]
fn add_pair_buckets<Z>(
    c: &PartCtx<Z>,
    q: usize,
    r: &Range<usize>,
    fo: &mut [Vec3],
    to: &mut [Vec3],
) {
    zero_vecs(fo);
    zero_vecs(to);
    for k in 0..c.nchunks {
        if c.pair_i[k * PAIR_CHUNK] as usize >= r.end {
            // Sorted by i (and i < j): no later chunk has a pair of this part.
            break;
        }
        for e in c.contrib.bucket(k, q) {
            e.add_to(r.start, fo, to);
        }
    }
}

/// The part `r`'s second half kick, the exact velocity check, the touched balls'
/// full-step state kept, and the next step's first half kick and drift.
#[inline]
fn kick_check_drift<Z>(
    c: &PartCtx<Z>,
    r: Range<usize>,
    m: PartMotion,
    touched: &Touched,
    cv: f64,
    cw: f64,
) -> PartOut {
    let (xq, vq, wq) = (m.pos, m.vel, m.omega);
    let (v2, z) = integrate::kick_part(vq, wq, xq, m.force, m.torque, cv, cw);
    if z || v2 > c.vlim2 {
        // Rare: the exact check (World::step's), on the full step's values.
        if let Some(o) = (0..xq.len()).find(|&o| bad_ball(xq, vq, o, c.vlim2)) {
            return PartOut::Bad(r.start + o);
        }
    }
    touched.keep(vq, xq, m.step_vel, m.step_pos);
    let rq = c.refs.map(|refs| &refs[r]);
    PartOut::Drifted(integrate::kick_drift_part(
        xq, vq, wq, m.force, m.torque, rq, cv, cw, c.dt,
    ))
}
