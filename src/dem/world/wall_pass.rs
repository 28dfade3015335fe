//! Wall pass of a step: wall by wall, the wall's candidates probed, then the wall's law
//! (the chamber's, or the substrate's for the top wall) on `LANES` touching contacts at
//! once. One function, [`wall_range`], serves the serial assembly (all balls) and each
//! part of the parallel one.

use super::sizes::Sizes;
use crate::dem::contact_state::WallState;
use crate::dem::kernel::{self, WallIn};
use crate::dem::lane::{simd_dispatch, FL, LANES, V3};
use crate::dem::law::{ContactForce, LawKind, LawVisitor};
use crate::dem::state::{Particles, Vec3};
use crate::dem::walls::{Wall, WallProbe, WallRole};

/// The wall state of a range of balls: slot `(i - lo) * n_walls + w`.
pub(super) struct WallSlices<'a> {
    pub hist: &'a mut [Vec3],
    pub overlap: &'a mut [f64],
    pub fn_n: &'a mut [f64],
    pub vn: &'a mut [f64],
    pub dmax: &'a mut [f64],
}

impl<'a> WallSlices<'a> {
    pub fn all(ws: &'a mut WallState) -> WallSlices<'a> {
        WallSlices {
            hist: &mut ws.hist,
            overlap: &mut ws.overlap,
            fn_n: &mut ws.fn_n,
            vn: &mut ws.vn,
            dmax: &mut ws.dmax,
        }
    }
}

/// The balls lo..lo + x.len(): positions, velocities and spins (the particles' or, in a
/// parallel part that kicks, the part's own), and where their forces and torques add up.
pub(super) struct Bodies<'a> {
    pub lo: usize,
    pub x: &'a [Vec3],
    pub v: &'a [Vec3],
    pub w: &'a [Vec3],
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
}

/// The walls and their candidates: `by_wall[w]`, the balls (increasing) that may touch
/// wall w before the next list build; the laws of the chamber walls and of the top wall
/// (the substrate).
#[derive(Clone, Copy)]
pub(super) struct Candidates<'a> {
    pub walls: &'a [Wall],
    pub by_wall: &'a [Vec<u32>],
    pub chamber: LawKind,
    pub substrate: LawKind,
}

/// A touching candidate waiting for its lane block: ball offset, slot, probe.
pub(super) type Pending = (u32, u32, WallProbe);

simd_dispatch! {
    /// Wall by wall, probes the candidates of balls `b.lo..` (resetting the state of
    /// contacts that ended) into `buf`, then runs the walls' law on blocks of `LANES`
    /// touching contacts of the consecutive walls that share it (the side and the bottom:
    /// fewer part-filled blocks); each ball's wall forces are added in wall order after
    /// whatever `b.force` holds. Calls `touched(offset)` for each touching contact (a
    /// ball on two walls twice). `buf` holds at least one entry per candidate. Wall by
    /// wall, not ball by ball: the probe of one wall shape runs in a loop of its own.
    pub(super) fn wall_range<Z: Sizes, T: FnMut(usize)>(
        z: &Z,
        cand: Candidates,
        p: &Particles,
        b: Bodies,
        st: WallSlices,
        buf: &mut [Pending],
        touched: T,
    ) {
        let (mut b, mut st, mut touched) = (b, st, touched);
        let nw = cand.walls.len();
        let (lo, hi) = (b.lo, b.lo + b.x.len());
        // Touching contacts wait in `buf` until the next wall has another law: the chamber
        // walls (side, bottom) share blocks, contacts in wall order, so each ball still
        // gets its wall forces in wall order.
        let mut np = 0usize;
        for (w, balls) in cand.by_wall.iter().enumerate() {
            let first = balls.partition_point(|&i| (i as usize) < lo);
            let end = balls.partition_point(|&i| (i as usize) < hi);
            for &i in &balls[first..end] {
                let o = i as usize - lo;
                let s = o * nw + w;
                match cand.walls[w].probe(&b.x[o], z.radius(p, i as usize)) {
                    Some(pr) => {
                        buf[np] = (o as u32, s as u32, pr);
                        np += 1;
                        touched(o);
                    }
                    None => {
                        // Reset only on separation (most candidates touch no wall).
                        if st.overlap[s] != 0.0 {
                            st.hist[s] = Vec3::zeros();
                            st.overlap[s] = 0.0;
                            st.fn_n[s] = 0.0;
                            st.vn[s] = 0.0;
                            st.dmax[s] = 0.0;
                        }
                    }
                }
            }
            let top = cand.walls[w].role == WallRole::Top;
            let next_top = cand.walls.get(w + 1).map(|x| x.role == WallRole::Top);
            if np == 0 || next_top == Some(top) {
                continue;
            }
            let kind = if top { cand.substrate } else { cand.chamber };
            kind.visit(Flush {
                z,
                p,
                pending: &buf[..np],
                b: &mut b,
                st: &mut st,
                top,
            });
            np = 0;
        }
    }
}

/// The touching contacts of one or more walls under their law.
struct Flush<'a, 'b, 'c, Z> {
    z: &'a Z,
    p: &'a Particles,
    pending: &'a [Pending],
    b: &'a mut Bodies<'b>,
    st: &'a mut WallSlices<'c>,
    top: bool,
}

impl<Z: Sizes> LawVisitor for Flush<'_, '_, '_, Z> {
    type Out = ();
    #[inline(always)]
    fn visit<M: ContactForce>(self) {
        for block in self.pending.chunks(LANES) {
            flush::<M, Z>(self.z, self.p, block, self.b, self.st, self.top);
        }
    }
}

simd_dispatch! {
    /// Law `M` on one block of touching contacts (a short block repeats its last contact:
    /// computed, not applied); state and forces written in block order. Out of line and
    /// compiled as one SIMD unit with the kernel, as the pair pass is: the gathers build
    /// the lanes in registers. (With the kernel alone out of line, the lane inputs went
    /// through the stack, scalar stores read back as vectors: the store-forwarding stalls
    /// were ~15 % of the wall pass's samples in `perf`; inlined into the probe loop, LLVM
    /// scalarised the kernel.)
    #[inline(never)]
    fn flush<M: ContactForce, Z: Sizes>(
        z: &Z,
        p: &Particles,
        block: &[Pending],
        b: &mut Bodies,
        st: &mut WallSlices,
        top: bool,
    ) {
    let e = |l: usize| &block[l.min(block.len() - 1)];
    let balls: [usize; LANES] = std::array::from_fn(|l| b.lo + e(l).0 as usize);
    let (c, radius) = z.walls(p, &balls, top);
    let inp = WallIn {
        n: V3::from_lanes(|l| e(l).2.n),
        delta: FL(std::array::from_fn(|l| e(l).2.delta)),
        radius,
        v: V3::from_lanes(|l| b.v[e(l).0 as usize]),
        w: V3::from_lanes(|l| b.w[e(l).0 as usize]),
        hist: V3::from_lanes(|l| st.hist[e(l).1 as usize]),
        s: FL(std::array::from_fn(|l| st.dmax[e(l).1 as usize])),
    };
    let o = kernel::ball_wall::<M, FL>(&c, &inp);
    for (l, &(off, s, pr)) in block.iter().enumerate() {
        let (off, s) = (off as usize, s as usize);
        st.hist[s] = o.hist.lane(l);
        st.overlap[s] = pr.delta;
        st.fn_n[s] = o.fn_n.0[l];
        st.vn[s] = o.vn.0[l];
        st.dmax[s] = o.s.0[l];
        b.force[off] += o.f.lane(l);
        b.torque[off] += o.t.lane(l);
    }
}
}
