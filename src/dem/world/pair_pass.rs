//! Pair pass of a step: the narrow phase and the contact law over the listed pairs, in
//! blocks of `LANES` touching pairs, into a sink: the balls' sums (serial) or a fixed
//! chunk's buckets for the assembly (parallel). One function, [`pair_range`], serves
//! both; [`World::pair_pass`] splits the list by the executor.

use super::sizes::Sizes;
use super::World;
use crate::dem::contact_state::{PairState, StepEvents};
use crate::dem::kernel::{self, PairIn};
use crate::dem::lane::{simd_dispatch, FL, LANES, V3};
use crate::dem::law::ContactForce;
use crate::dem::state::{zero_vecs, Particles, Vec3};
use crate::dem::team::{split_struct, Exec, Parts};

/// Balls per part of the parallel force assembly (also the parts the chunks' contributions
/// are bucketed by).
pub(super) const PART_BALLS: usize = 1024;

/// The parallel path's pair results on their way to the assembly: per fixed chunk of
/// listed pairs, each touching pair's contributions to its two balls (ball i: force f and
/// torque t_i; ball j: -f and t_j), bucketed by the part (`PART_BALLS`) of the receiving
/// ball, stable, so that within a bucket each ball's contributions are in pair order. In a
/// one-size system t_i = t_j bit for bit (equal lever arms), so a pair whose two balls lie
/// in the same part takes one record for both (half the bytes for those pairs). The
/// assembly of part q then reads chunk after chunk only its own bucket: every ball gets
/// its pair forces in list order (the serial path's additions, `a - f` being `a + (-f)`
/// exactly), with no scan over other parts' pairs (docs/performance.md).
#[derive(Clone, Debug, Default)]
pub(super) struct Contributions {
    /// Chunk c's entries at `c * PER_CHUNK ..`.
    pub entries: Vec<Contribution>,
    /// `ends[c * parts + q]`: end (offset in chunk c's entries) of its bucket for part q;
    /// the bucket starts at the previous part's end (0 for part 0).
    pub ends: Vec<u32>,
    /// Parts of the balls (`ends` has this many per chunk), set by [`Self::size`].
    pub parts: usize,
}

/// One pair's contribution to one ball (`other` = [`Contribution::ALONE`]), or to both of
/// its balls (ball: +force, other: -force, each + torque): one record, so that writing and
/// reading it touches one or two cache lines rather than one per array. 56 bytes either
/// way (the second index fills what was padding).
#[derive(Clone, Copy, Debug)]
pub(super) struct Contribution {
    pub force: Vec3,
    pub torque: Vec3,
    pub ball: u32,
    pub other: u32,
}

impl Default for Contribution {
    fn default() -> Self {
        Contribution {
            force: Vec3::zeros(),
            torque: Vec3::zeros(),
            ball: 0,
            other: Self::ALONE,
        }
    }
}

impl Contribution {
    /// `other` of a record for one ball only.
    pub const ALONE: u32 = u32::MAX;

    /// Adds the record to the sums of the part whose first ball is `lo`: ball's then
    /// other's, the order of the pair's two additions in the serial path (`a - f` is
    /// `a + (-f)` exactly).
    #[inline(always)]
    pub fn add_to(&self, lo: usize, force: &mut [Vec3], torque: &mut [Vec3]) {
        let b = self.ball as usize - lo;
        force[b] += self.force;
        torque[b] += self.torque;
        if self.other != Self::ALONE {
            let o = self.other as usize - lo;
            force[o] += -self.force;
            torque[o] += self.torque;
        }
    }
}

impl Contributions {
    /// Entries per chunk: two per listed pair.
    pub const PER_CHUNK: usize = 2 * PAIR_CHUNK;

    /// Sizes the buffers for `chunks` chunks of pairs and `balls` balls (allocates only when
    /// the list outgrows its largest size, at a list build: not from step to step).
    pub fn size(&mut self, chunks: usize, balls: usize) {
        self.parts = balls.div_ceil(PART_BALLS);
        self.entries
            .resize(chunks * Self::PER_CHUNK, Contribution::default());
        self.ends.resize(chunks * self.parts, 0);
    }

    /// Chunk c's bucket for part q (after the chunk has filled it).
    #[inline]
    pub fn bucket(&self, c: usize, q: usize) -> &[Contribution] {
        let ends = &self.ends[c * self.parts..(c + 1) * self.parts];
        let start = if q == 0 { 0 } else { ends[q - 1] as usize };
        let base = c * Self::PER_CHUNK;
        &self.entries[base + start..base + ends[q] as usize]
    }
}

/// Where the lane loop puts each touching pair's force (on i) and torques, in pair order.
pub(super) trait PairSink {
    /// Called with this step's touching pairs (list offsets) before any [`Self::pair`].
    fn prepare(&mut self, _pair_i: &[u32], _pair_j: &[u32], _touch: &[u32]) {}
    fn pair(&mut self, i: usize, j: usize, f: Vec3, ti: Vec3, tj: Vec3);
}

/// The serial path's sink: straight into the balls' sums.
pub(super) struct BallSums<'a> {
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
}

impl PairSink for BallSums<'_> {
    #[inline(always)]
    fn pair(&mut self, i: usize, j: usize, f: Vec3, ti: Vec3, tj: Vec3) {
        self.force[i] += f;
        self.force[j] -= f;
        self.torque[i] += ti;
        self.torque[j] += tj;
    }
}

/// One chunk's part of [`Contributions`] while its pairs are computed: `next[q]` is where
/// part q's bucket takes its next entry, and its end once the chunk is done.
pub(super) struct ChunkBuckets<'a> {
    pub entries: &'a mut [Contribution],
    pub next: &'a mut [u32],
    /// One record for a pair whose balls share a part: only where the law gives t_i = t_j
    /// bit for bit (the one-size lane kernel).
    pub combine: bool,
}

impl ChunkBuckets<'_> {
    /// Lays out the buckets for the touching pairs `touch` (offsets into `pair_i`,
    /// `pair_j`): counts per part, then each bucket's start.
    pub fn lay_out(&mut self, pair_i: &[u32], pair_j: &[u32], touch: &[u32]) {
        self.next.fill(0);
        for &k in touch {
            let k = k as usize;
            let (qi, qj) = (
                pair_i[k] as usize / PART_BALLS,
                pair_j[k] as usize / PART_BALLS,
            );
            self.next[qi] += 1;
            if !(self.combine && qi == qj) {
                self.next[qj] += 1;
            }
        }
        let mut start = 0;
        for n in self.next.iter_mut() {
            let count = *n;
            *n = start;
            start += count;
        }
    }

    #[inline(always)]
    fn put(&mut self, b: usize, other: u32, force: Vec3, torque: Vec3) {
        let e = &mut self.next[b / PART_BALLS];
        let x = *e as usize;
        *e += 1;
        self.entries[x] = Contribution {
            force,
            torque,
            ball: b as u32,
            other,
        };
    }
}

impl PairSink for ChunkBuckets<'_> {
    fn prepare(&mut self, pair_i: &[u32], pair_j: &[u32], touch: &[u32]) {
        self.lay_out(pair_i, pair_j, touch);
    }

    /// Pair (i, j)'s entries (after [`ChunkBuckets::lay_out`]): one for both balls when
    /// they share a part and `combine` is on, else one each.
    #[inline(always)]
    fn pair(&mut self, i: usize, j: usize, f: Vec3, ti: Vec3, tj: Vec3) {
        if self.combine && i / PART_BALLS == j / PART_BALLS {
            debug_assert!(ti
                .iter()
                .zip(tj.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits()));
            self.put(i, j as u32, f, ti);
        } else {
            self.put(i, Contribution::ALONE, f, ti);
            self.put(j, Contribution::ALONE, -f, tj);
        }
    }
}

/// Listed pairs per task of the parallel pair loop (fixed, so that the per-chunk sums do
/// not depend on the thread count).
pub(super) const PAIR_CHUNK: usize = 256;

/// One range of the list's pair state.
pub(super) struct PairSlices<'a> {
    pub hist: &'a mut [Vec3],
    pub touching: &'a mut [bool],
    pub dmax: &'a mut [f64],
    pub overlap: &'a mut [f64],
    pub fn_n: &'a mut [f64],
}

split_struct! {
    /// The list's pair state in parts of [`PAIR_CHUNK`] pairs, one per task.
    struct PairParts<'a> => PairSlices {
        hist: Parts<'a, Vec3>,
        touching: Parts<'a, bool>,
        dmax: Parts<'a, f64>,
        overlap: Parts<'a, f64>,
        fn_n: Parts<'a, f64>,
    }
}

simd_dispatch! {
    /// The pair pass over one range of the list (`pair_i`, `pair_j` and `st` cover the same
    /// pairs): the narrow phase into `touch`, which resets the state of pairs that
    /// separated, then law `M` on `LANES` touching pairs at once; in pair order, each
    /// pair's state and onset event and its forces and torques into `sink`. Compiled as one
    /// AVX2 unit so that the gathers, the kernel and the scatters share registers instead
    /// of passing the lane structs through memory.
    pub(super) fn pair_range<M: ContactForce, Z: Sizes, S: PairSink>(
        z: &Z,
        p: &Particles,
        pairs: (&[u32], &[u32]),
        st: PairSlices,
        touch: &mut [u32],
        ev: &mut StepEvents,
        sink: &mut S,
    ) {
        let (pair_i, pair_j) = pairs;
        let PairSlices { hist, touching, dmax, overlap, fn_n } = st;
        // A pair that was not touching already has zero history, overlap and state.
        let m = z.touching(p, pair_i, pair_j, touching, touch, |k| {
            hist[k] = Vec3::zeros();
            if M::STATEFUL {
                dmax[k] = 0.0;
            }
            overlap[k] = 0.0;
            fn_n[k] = 0.0;
        });
        let touch = &touch[..m];
        sink.prepare(pair_i, pair_j, touch);
        for block in touch.chunks(LANES) {
            // A short last block repeats its last pair (computed, not applied).
            let (mut k, mut i, mut j) = ([0usize; LANES], [0usize; LANES], [0usize; LANES]);
            for l in 0..LANES {
                k[l] = block[l.min(block.len() - 1)] as usize;
                (i[l], j[l]) = (pair_i[k[l]] as usize, pair_j[k[l]] as usize);
            }
            let (c, ri, rj) = z.pairs(p, &i, &j);
            let inp = PairIn {
                d: V3::from_lanes(|l| p.pos[i[l]] - p.pos[j[l]]),
                dv: V3::from_lanes(|l| p.vel[i[l]] - p.vel[j[l]]),
                wi: V3::from_lanes(|l| p.omega[i[l]]),
                wj: V3::from_lanes(|l| p.omega[j[l]]),
                ri,
                rj,
                hist: V3::from_lanes(|l| hist[k[l]]),
                // An elastic law's state is not read (it passes it through): no load.
                s: if M::STATEFUL {
                    FL(std::array::from_fn(|l| dmax[k[l]]))
                } else {
                    FL::default()
                },
            };
            let o = kernel::ball_ball::<M, FL>(&c, &inp);
            for (l, &kl) in block.iter().enumerate() {
                let kl = kl as usize;
                hist[kl] = o.hist.lane(l);
                if M::STATEFUL {
                    dmax[kl] = o.s.0[l];
                }
                if !touching[kl] {
                    touching[kl] = true;
                    ev.onset(p.mass[i[l]], p.mass[j[l]], o.vn.0[l].abs());
                }
                overlap[kl] = o.delta.0[l];
                fn_n[kl] = o.fn_n.0[l];
                sink.pair(i[l], j[l], o.f.lane(l), o.ti.lane(l), o.tj.lane(l));
            }
        }
    }
}

/// The pair pass's scratch, kept between steps (no allocation in the time loop).
#[derive(Debug, Default)]
pub(super) struct PairScratch {
    /// Offsets of this step's touching pairs.
    pub touch: Vec<u32>,
    /// Onset events per fixed chunk of listed pairs (parallel).
    pub chunk_events: Vec<StepEvents>,
    /// The chunks' forces and torques, bucketed for the assembly (parallel).
    pub contrib: Contributions,
}

impl World {
    /// The pair pass over the whole list. Serial (`par` false, chosen by ball count only,
    /// never by thread count): one range, straight into `force` and `torque` (zeroed
    /// first), in pair order. Parallel: fixed chunks of `PAIR_CHUNK` pairs (not one per
    /// thread), each summing its own onset events in pair order, added in chunk order, so
    /// that nothing depends on the thread count; the forces go to the chunks' buckets in
    /// `sc.contrib` for the assembly. Returns the step's events.
    pub(super) fn pair_pass<M: ContactForce, Z: Sizes>(
        &mut self,
        exec: Exec,
        z: &Z,
        par: bool,
        sc: &mut PairScratch,
        force: &mut [Vec3],
        torque: &mut [Vec3],
    ) -> StepEvents {
        let p = &self.particles;
        let nl = &self.neighbors;
        let ps: &mut PairState = &mut self.pairs;
        let np = nl.pair_i.len();
        if sc.touch.len() < np {
            sc.touch.resize(np, 0);
        }
        let mut ev = StepEvents::default();
        if !par {
            zero_vecs(force);
            zero_vecs(torque);
            let st = PairSlices {
                hist: &mut ps.hist,
                touching: &mut ps.touching,
                dmax: &mut ps.dmax,
                overlap: &mut ps.overlap,
                fn_n: &mut ps.fn_n,
            };
            let mut sums = BallSums { force, torque };
            let pairs = (&nl.pair_i[..], &nl.pair_j[..]);
            pair_range::<M, Z, BallSums>(z, p, pairs, st, &mut sc.touch, &mut ev, &mut sums);
            return ev;
        }
        let nchunks = np.div_ceil(PAIR_CHUNK);
        sc.chunk_events.resize(nchunks, StepEvents::default());
        sc.contrib.size(nchunks, p.len());
        let c = PAIR_CHUNK;
        let contrib = &mut sc.contrib;
        let parts = (
            PairParts {
                hist: Parts::new(&mut ps.hist, c),
                touching: Parts::new(&mut ps.touching, c),
                dmax: Parts::new(&mut ps.dmax, c),
                overlap: Parts::new(&mut ps.overlap, c),
                fn_n: Parts::new(&mut ps.fn_n, c),
            },
            Parts::new(&mut sc.touch, c),
            Parts::new(&mut sc.chunk_events, 1),
            Parts::new(&mut contrib.entries, Contributions::PER_CHUNK),
            Parts::new(&mut contrib.ends, contrib.parts),
        );
        exec.for_each_part(nchunks, &parts, |k, (st, touch, out, entries, next)| {
            let (out, mut buckets) = (
                &mut out[0],
                ChunkBuckets {
                    entries,
                    next,
                    combine: Z::ONE_SIZE,
                },
            );
            let r = k * c..(k * c + c).min(np);
            let pairs = (&nl.pair_i[r.clone()], &nl.pair_j[r]);
            let mut e = StepEvents::default();
            pair_range::<M, Z, ChunkBuckets>(z, p, pairs, st, touch, &mut e, &mut buckets);
            *out = e;
        });
        for c in &sc.chunk_events {
            ev.ball_ball_onsets += c.ball_ball_onsets;
            ev.ball_ball_onset_ke_j += c.ball_ball_onset_ke_j;
        }
        ev
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::state::Vec3;
    use rand::{Rng, SeedableRng};

    /// Every bucket holds exactly its part's contributions, each ball's in pair order, with
    /// +f on i and -f on j: what the assembly's order of additions relies on. With
    /// `combine` (t_i = t_j) a pair inside one part is one record, read as the same two
    /// additions in the same place; and the parts' sums are the serial sink's, bit for bit.
    #[test]
    fn buckets_keep_each_balls_contributions_in_pair_order() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 5 * PART_BALLS + 17;
        let parts = n.div_ceil(PART_BALLS);
        // A chunk's listed pairs, sorted by (i, j) with i < j, j up to ~3 parts away.
        let mut pairs: Vec<(u32, u32)> = (0..PAIR_CHUNK)
            .map(|_| {
                let i = rng.gen_range(0..n - 1);
                let j = (i + 1 + rng.gen_range(0..3 * PART_BALLS)).min(n - 1);
                (i as u32, j as u32)
            })
            .collect();
        pairs.sort_unstable();
        let (pi, pj): (Vec<u32>, Vec<u32>) = pairs.iter().copied().unzip();
        let touch: Vec<u32> = (0..PAIR_CHUNK as u32)
            .filter(|_| rng.gen_bool(0.4))
            .collect();
        let f = |k: u32| {
            Vec3::new(
                (k as f64 + 0.5) * 1.1e-3,
                -(k as f64) * 0.7,
                1.0 / (k as f64 + 3.0),
            )
        };
        for combine in [false, true] {
            let t = |k: u32, on_j: bool| {
                let s = if on_j && !combine { -1.0 } else { 1.0 };
                Vec3::new(s * k as f64 / 7.0, 0.3 + k as f64, -1e-4 * k as f64)
            };
            let mut entries = vec![Contribution::default(); Contributions::PER_CHUNK];
            let mut next = vec![0u32; parts];
            let mut b = ChunkBuckets {
                entries: &mut entries,
                next: &mut next,
                combine,
            };
            b.lay_out(&pi, &pj, &touch);
            let mut serial = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
            let mut sums = BallSums {
                force: &mut serial.0,
                torque: &mut serial.1,
            };
            for &k in &touch {
                let (i, j) = (pi[k as usize] as usize, pj[k as usize] as usize);
                b.pair(i, j, f(k), t(k, false), t(k, true));
                sums.pair(i, j, f(k), t(k, false), t(k, true));
            }
            let (mut force, mut torque) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
            let mut records = 0;
            for q in 0..parts {
                let start = if q == 0 { 0 } else { next[q - 1] as usize };
                let bucket = &entries[start..next[q] as usize];
                records += bucket.len();
                let mut got: Vec<(u32, Vec3, Vec3)> = Vec::new();
                for e in bucket {
                    got.push((e.ball, e.force, e.torque));
                    if e.other != Contribution::ALONE {
                        assert!(combine, "a combined record without combine");
                        got.push((e.other, -e.force, e.torque));
                    }
                }
                let mut want = Vec::new();
                for &k in &touch {
                    let (i, j) = (pi[k as usize], pj[k as usize]);
                    if i as usize / PART_BALLS == q {
                        want.push((i, f(k), t(k, false)));
                    }
                    if j as usize / PART_BALLS == q {
                        want.push((j, -f(k), t(k, true)));
                    }
                }
                assert_eq!(got, want, "part {q}, combine {combine}");
                let lo = q * PART_BALLS;
                let hi = (lo + PART_BALLS).min(n);
                for e in bucket {
                    e.add_to(lo, &mut force[lo..hi], &mut torque[lo..hi]);
                }
            }
            let same = |a: &[Vec3], b: &[Vec3]| {
                a.iter().zip(b).all(|(x, y)| {
                    x.iter()
                        .zip(y.iter())
                        .all(|(p, q)| p.to_bits() == q.to_bits())
                })
            };
            assert!(same(&force, &serial.0) && same(&torque, &serial.1));
            let inside = touch
                .iter()
                .filter(|&&k| {
                    pi[k as usize] as usize / PART_BALLS == pj[k as usize] as usize / PART_BALLS
                })
                .count();
            assert!(
                inside > 0 && inside < touch.len(),
                "the test needs both kinds of pair"
            );
            let want_records = 2 * touch.len() - if combine { inside } else { 0 };
            assert_eq!(records, want_records, "combine {combine}");
        }
    }
}
