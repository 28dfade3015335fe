//! Contact state kept between steps (per listed pair, per ball–wall candidate), the
//! step's event counters, and what the force passes of `World::compute_forces` hand to
//! each other: the lane gather of touching pairs, the parallel path's chunk results and
//! its task sizes.

use super::lanes::{self, V3};
use super::material::harmonic;
use super::state::{Particles, Vec3};
use super::walls::{Wall, WallProbe};
use serde::{Deserialize, Serialize};

/// Per-pair state, parallel to the Verlet list.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairState {
    pub hist: Vec<Vec3>,
    pub touching: Vec<bool>,
    #[serde(skip)]
    pub force: Vec<Vec3>,
    #[serde(skip)]
    pub torque_i: Vec<Vec3>,
    #[serde(skip)]
    pub torque_j: Vec<Vec3>,
    /// Parallel path: per chunk of listed pairs, the offsets (in the chunk) of its touching
    /// pairs; `force`, `torque_i`, `torque_j` hold their results at the same positions.
    #[serde(skip)]
    pub touched: Vec<u32>,
    #[serde(skip)]
    pub overlap: Vec<f64>,
    #[serde(skip)]
    pub fn_n: Vec<f64>,
}

/// Per ball–wall state, index `ball * n_walls + wall`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WallState {
    pub hist: Vec<Vec3>,
    pub overlap: Vec<f64>,
    pub fn_n: Vec<f64>,
    /// Normal velocity of the ball's contact point relative to the wall (m/s, negative = approaching).
    pub vn: Vec<f64>,
}

/// Counters of this step's events.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEvents {
    pub ball_ball_onsets: u32,
    /// Sum over new ball–ball contacts of 0.5 m* vn^2 (J).
    pub ball_ball_onset_ke_j: f64,
}

impl StepEvents {
    /// A new ball–ball contact of balls of masses `mi`, `mj` at normal speed `vn`.
    #[inline(always)]
    pub fn onset(&mut self, mi: f64, mj: f64, vn: f64) {
        self.ball_ball_onsets += 1;
        self.ball_ball_onset_ke_j += 0.5 * harmonic(mi, mj) * vn * vn;
    }
}

/// Balls per part of the parallel force assembly.
pub(super) const PART_BALLS: usize = 1024;

/// What one chunk of the parallel pair loop hands to the assembly.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ChunkOut {
    pub events: StepEvents,
    /// Touching pairs (their offsets and results are in the chunk's part of the buffers).
    pub touching: u32,
    /// Smallest i and largest j among them (u32::MAX and 0 when none).
    pub first_i: u32,
    pub max_j: u32,
}

/// Listed pairs per task of the parallel pair loop (fixed, so that the per-chunk sums do
/// not depend on the thread count).
pub(super) const PAIR_CHUNK: usize = 256;

/// Inputs of the lane kernel for one block of at most `LANES` touching pairs (indices
/// into `pair_i`, `pair_j`, `hist`); a short last block repeats its last pair (the copies
/// are computed, not applied).
#[inline(always)]
pub(super) fn gather_pairs(
    p: &Particles,
    pair_i: &[u32],
    pair_j: &[u32],
    hist: &[Vec3],
    block: &[u32],
) -> lanes::PairIn {
    let (mut k, mut i, mut j) = (
        [0usize; lanes::LANES],
        [0usize; lanes::LANES],
        [0usize; lanes::LANES],
    );
    for l in 0..lanes::LANES {
        k[l] = block[l.min(block.len() - 1)] as usize;
        (i[l], j[l]) = (pair_i[k[l]] as usize, pair_j[k[l]] as usize);
    }
    lanes::PairIn {
        d: V3::from_lanes(|l| p.pos[i[l]] - p.pos[j[l]]),
        dv: V3::from_lanes(|l| p.vel[i[l]] - p.vel[j[l]]),
        wi: V3::from_lanes(|l| p.omega[i[l]]),
        wj: V3::from_lanes(|l| p.omega[j[l]]),
        hist: V3::from_lanes(|l| hist[k[l]]),
    }
}

#[derive(Clone, Copy)]
/// Result of the scalar pair kernel.
pub(super) struct PairOut {
    pub f: Vec3,
    pub ti: Vec3,
    pub tj: Vec3,
    pub vn: f64,
    pub overlap: f64,
    pub fn_n: f64,
}

lanes::avx2_dispatch! {
    /// Serial ball–wall pass of a one-size system: probes every wall's candidates (resetting
    /// the state of those that separated), then runs the law (`c`, wall coefficients) on
    /// `LANES` touching candidates at once and adds the results to `force` and `torque`.
    /// The touching candidates of all walls go into one buffer, wall by wall: a lane block
    /// may mix walls (same coefficients; the normal is per lane), so few contacts fill fewer
    /// blocks, and applied in buffer order each ball still gets its walls in wall order.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn walls_one_size(
        c: &lanes::PairConst,
        walls: &[Wall],
        wall_balls: &[Vec<u32>],
        p: &Particles,
        ws: &mut WallState,
        wall_buf: &mut Vec<(u32, u32, WallProbe)>,
        force: &mut [Vec3],
        torque: &mut [Vec3],
    ) {
        let nw = walls.len();
        wall_buf.clear();
        for (w, balls) in wall_balls.iter().enumerate() {
            for &i in balls {
                let iu = i as usize;
                let k = iu * nw + w;
                match walls[w].probe(&p.pos[iu], c.radius) {
                    Some(pr) => wall_buf.push((i, k as u32, pr)),
                    None => {
                        if ws.overlap[k] != 0.0 {
                            ws.hist[k] = Vec3::zeros();
                            ws.overlap[k] = 0.0;
                            ws.fn_n[k] = 0.0;
                            ws.vn[k] = 0.0;
                        }
                    }
                }
            }
        }
        for block in wall_buf.chunks(lanes::LANES) {
            let e = |l: usize| &block[l.min(block.len() - 1)];
            let mut delta = [0.0; lanes::LANES];
            for (l, d) in delta.iter_mut().enumerate() {
                *d = e(l).2.delta;
            }
            let inp = lanes::WallIn {
                n: V3::from_lanes(|l| e(l).2.n),
                delta,
                v: V3::from_lanes(|l| p.vel[e(l).0 as usize]),
                w: V3::from_lanes(|l| p.omega[e(l).0 as usize]),
                hist: V3::from_lanes(|l| ws.hist[e(l).1 as usize]),
            };
            let o = lanes::ball_wall(c, &inp);
            for (l, &(i, k, pr)) in block.iter().enumerate() {
                let (i, k) = (i as usize, k as usize);
                ws.hist[k] = lanes::get(&o.hist, l);
                ws.overlap[k] = pr.delta;
                ws.fn_n[k] = o.fn_n[l];
                ws.vn[k] = o.vn[l];
                force[i] += lanes::get(&o.f, l);
                torque[i] += lanes::get(&o.t, l);
            }
        }
    }
}

lanes::avx2_dispatch! {
    /// Serial ball–ball pass of a one-size system over this step's touching pairs `touch`
    /// (list offsets, increasing): the law on `LANES` pairs at once, then, in pair order,
    /// the contact state, the onset events and the forces and torques added to the balls.
    /// Why one function: compiled as one AVX2 unit the gathers, the kernel and the scatters
    /// share registers instead of passing the lane structs through memory (perf: the glue
    /// around the kernel was ~25 % of a 125-ball step).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn pairs_one_size(
        c: &lanes::PairConst,
        p: &Particles,
        pair_i: &[u32],
        pair_j: &[u32],
        touch: &[u32],
        ps: &mut PairState,
        force: &mut [Vec3],
        torque: &mut [Vec3],
        ev: &mut StepEvents,
    ) {
        let (hist, touching) = (&mut ps.hist, &mut ps.touching);
        let (overlap, fn_n) = (&mut ps.overlap, &mut ps.fn_n);
        lane_law(
            c,
            p,
            (pair_i, pair_j),
            touch,
            (hist, touching, overlap, fn_n),
            ev,
            |_, i, j, f, ti, tj| {
                force[i] += f;
                force[j] -= f;
                torque[i] += ti;
                torque[j] += tj;
            },
        );
    }
}

lanes::avx2_dispatch! {
    /// The parallel path's lane loop over one chunk's touching pairs `touch` (offsets in
    /// the chunk): contact state and onset events in pair order, and the forces and
    /// torques written compactly (entry e: the chunk's e-th touching pair) for the assembly.
    /// One AVX2 unit for the same reason as [`pairs_one_size`].
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    pub(super) fn chunk_one_size(
        c: &lanes::PairConst,
        p: &Particles,
        pair_i: &[u32],
        pair_j: &[u32],
        touch: &[u32],
        hist: &mut [Vec3],
        touching: &mut [bool],
        out: (&mut [Vec3], &mut [Vec3], &mut [Vec3]),
        overlap: &mut [f64],
        fn_n: &mut [f64],
        ev: &mut StepEvents,
    ) {
        let (f, ti, tj) = out;
        lane_law(
            c,
            p,
            (pair_i, pair_j),
            touch,
            (hist, touching, overlap, fn_n),
            ev,
            |e, _, _, fo, a, b| {
                f[e] = fo;
                ti[e] = a;
                tj[e] = b;
            },
        );
    }
}

/// The lane kernel over the touching pairs `touch` (list offsets, increasing) in blocks
/// of `LANES`: updates each pair's state (history, touching flag with its onset event,
/// overlap, normal force) in pair order and hands `apply` its entry e (position in
/// `touch`), balls i and j, force on i and torques on i and j. Shared by the serial and
/// the parallel pass, inlined into each one's AVX2 unit.
#[allow(clippy::type_complexity)]
#[inline(always)]
fn lane_law(
    c: &lanes::PairConst,
    p: &Particles,
    (pair_i, pair_j): (&[u32], &[u32]),
    touch: &[u32],
    (hist, touching, overlap, fn_n): (&mut [Vec3], &mut [bool], &mut [f64], &mut [f64]),
    ev: &mut StepEvents,
    mut apply: impl FnMut(usize, usize, usize, Vec3, Vec3, Vec3),
) {
    for (b, block) in touch.chunks(lanes::LANES).enumerate() {
        let o = lanes::kernel(c, &gather_pairs(p, pair_i, pair_j, hist, block));
        for (l, &k) in block.iter().enumerate() {
            let k = k as usize;
            let (i, j) = (pair_i[k] as usize, pair_j[k] as usize);
            hist[k] = lanes::get(&o.hist, l);
            if !touching[k] {
                touching[k] = true;
                ev.onset(p.mass[i], p.mass[j], o.vn[l].abs());
            }
            overlap[k] = o.delta[l];
            fn_n[k] = o.fn_n[l];
            let (f, ti, tj) = (
                lanes::get(&o.f, l),
                lanes::get(&o.ti, l),
                lanes::get(&o.tj, l),
            );
            apply(b * lanes::LANES + l, i, j, f, ti, tj);
        }
    }
}
