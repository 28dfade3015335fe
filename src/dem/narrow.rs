//! Narrow phase of a one-size system: which listed pairs touch this step.
//!
//! Why its own kernel: the scan over every listed pair (about 2 per ball, most of them
//! apart) costs as much as the law on the few that touch, so four pairs share one AVX2
//! compare. Each position is one masked 3-lane load and the squared distance is summed
//! as (x^2 + y^2) + z^2, nalgebra's order, so the decision is the scalar test
//! `d.norm_squared() < rsum^2` bit for bit (tested below); the touching indices are
//! written without branches.

use super::state::Vec3;

/// Writes the list indices `k` of the pairs with |x_i - x_j|^2 < `rsum2` to
/// `touch[..count]` in increasing order and returns the count. For every pair that was
/// touching (`was[k]`) and no longer is, clears `was[k]` and calls `separated(k)` (in
/// increasing k) to reset the rest of its state.
///
/// Panics if `touch` or `was` is shorter than the list or a pair names a ball outside
/// `pos`.
#[inline]
pub fn touching_pairs(
    pos: &[Vec3],
    pair_i: &[u32],
    pair_j: &[u32],
    rsum2: f64,
    was: &mut [bool],
    touch: &mut [u32],
    separated: impl FnMut(usize),
) -> usize {
    let n = pair_i.len();
    assert!(pair_j.len() == n && was.len() >= n && touch.len() >= n);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above); the lengths are checked
            // above and every ball index against `pos` inside.
            return unsafe { touching_avx2(pos, pair_i, pair_j, rsum2, was, touch, separated) };
        }
    }
    touching_scalar(pos, pair_i, pair_j, rsum2, was, touch, separated, 0, 0)
}

/// The scalar test from list index `k0` on, `m0` touching pairs already written.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn touching_scalar(
    pos: &[Vec3],
    pair_i: &[u32],
    pair_j: &[u32],
    rsum2: f64,
    was: &mut [bool],
    touch: &mut [u32],
    mut separated: impl FnMut(usize),
    k0: usize,
    m0: usize,
) -> usize {
    let mut m = m0;
    for k in k0..pair_i.len() {
        let d = pos[pair_i[k] as usize] - pos[pair_j[k] as usize];
        let now = d.norm_squared() < rsum2;
        touch[m] = k as u32;
        m += now as usize;
        if !now & was[k] {
            was[k] = false;
            separated(k);
        }
    }
    m
}

/// For each 4-bit mask, the lanes that are set, in increasing order (unused slots 0).
#[cfg(target_arch = "x86_64")]
const COMPRESS: [[u32; 4]; 16] = {
    let mut t = [[0u32; 4]; 16];
    let mut mask = 0;
    while mask < 16 {
        let (mut l, mut c) = (0, 0);
        while l < 4 {
            if mask & (1 << l) != 0 {
                t[mask][c] = l as u32;
                c += 1;
            }
            l += 1;
        }
        mask += 1;
    }
    t
};

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn touching_avx2(
    pos: &[Vec3],
    pair_i: &[u32],
    pair_j: &[u32],
    rsum2: f64,
    was: &mut [bool],
    touch: &mut [u32],
    mut separated: impl FnMut(usize),
) -> usize {
    use std::arch::x86_64::*;
    let n = pair_i.len();
    let nb = pos.len();
    let base = pos.as_ptr() as *const f64;
    // x, y, z of a ball; the fourth lane is not read (it would run past the last ball).
    let xyz = _mm256_setr_epi64x(-1, -1, -1, 0);
    let r2 = _mm256_set1_pd(rsum2);
    // Every ball index checked once for the whole list (one vectorised max), not per
    // pair (the per-lane checks were ~1/6 of the loop's instructions).
    let top = pair_i.iter().chain(pair_j).fold(0u32, |a, &b| a.max(b));
    assert!(
        n == 0 || (top as usize) < nb,
        "pair names a ball outside the system"
    );
    let mut m = 0usize;
    let mut k = 0usize;
    while k + 4 <= n {
        let sq = |l: usize| {
            // SAFETY: k + l < n = pair_i.len() = pair_j.len() (checked by the caller).
            let (i, j) = unsafe {
                (
                    *pair_i.get_unchecked(k + l) as usize,
                    *pair_j.get_unchecked(k + l) as usize,
                )
            };
            // SAFETY: i, j <= top < pos.len(); Vec3 is three contiguous f64 (nalgebra's
            // ArrayStorage); the masked load reads three of them.
            let (a, b) = unsafe {
                (
                    _mm256_maskload_pd(base.add(3 * i), xyz),
                    _mm256_maskload_pd(base.add(3 * j), xyz),
                )
            };
            let d = _mm256_sub_pd(a, b);
            _mm256_mul_pd(d, d)
        };
        let (s0, s1, s2, s3) = (sq(0), sq(1), sq(2), sq(3));
        // [x0²+y0², x1²+y1², z0²+0, z1²+0] and the same for pairs 2, 3.
        let a = _mm256_hadd_pd(s0, s1);
        let b = _mm256_hadd_pd(s2, s3);
        let xy = _mm256_permute2f128_pd::<0x20>(a, b);
        let z = _mm256_permute2f128_pd::<0x31>(a, b);
        let d2 = _mm256_add_pd(xy, z);
        let now = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d2, r2)) as u32;
        // Compress: the offsets of the set lanes, as one 4 x u32 store at touch[m..m + 4]
        // (m <= k, so the store stays inside the first k + 4 <= n entries; entries past
        // the new count are overwritten later or ignored).
        let offs = _mm_loadu_si128(COMPRESS[now as usize].as_ptr() as *const __m128i);
        let idx = _mm_add_epi32(_mm_set1_epi32(k as i32), offs);
        // SAFETY: m <= k and k + 4 <= n <= touch.len() (checked by the caller).
        unsafe { _mm_storeu_si128(touch.as_mut_ptr().add(m) as *mut __m128i, idx) };
        m += now.count_ones() as usize;
        // The four flags as bits: each bool byte's bit 0 to bit 7, then the byte signs.
        // SAFETY: k + 4 <= n <= was.len() (checked by the caller); a bool is 0 or 1.
        let flags = unsafe { (was.as_ptr().add(k) as *const u32).read_unaligned() };
        let spread = _mm_slli_epi64::<7>(_mm_cvtsi32_si128(flags as i32));
        let was_bits = (_mm_movemask_epi8(spread) & 0xf) as u32;
        let sep = was_bits & !now;
        if sep != 0 {
            for l in 0..4 {
                if (sep >> l) & 1 != 0 {
                    was[k + l] = false;
                    separated(k + l);
                }
            }
        }
        k += 4;
    }
    touching_scalar(pos, pair_i, pair_j, rsum2, was, touch, separated, k, m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Same touching set and separations as the plain scalar test, including pairs at
    /// exactly the contact distance and in the tail block, on random clusters.
    #[test]
    fn same_decisions_as_the_scalar_test() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for trial in 0..50 {
            let nb = 40 + trial;
            let r = 1e-3;
            let pos: Vec<Vec3> = (0..nb)
                .map(|_| Vec3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()) * 8e-3)
                .collect();
            let (mut pi, mut pj) = (Vec::new(), Vec::new());
            for i in 0..nb {
                for j in i + 1..nb {
                    if (pos[i] - pos[j]).norm() < 3.0 * r {
                        pi.push(i as u32);
                        pj.push(j as u32);
                    }
                }
            }
            // One pair at exactly the threshold distance.
            let rsum2 = if pi.is_empty() {
                4.0 * r * r
            } else {
                (pos[pi[0] as usize] - pos[pj[0] as usize]).norm_squared()
            };
            let was0: Vec<bool> = (0..pi.len()).map(|_| rng.gen::<bool>()).collect();
            let mut was = was0.clone();
            let mut touch = vec![0u32; pi.len()];
            let mut sep = Vec::new();
            let m = touching_pairs(&pos, &pi, &pj, rsum2, &mut was, &mut touch, |k| sep.push(k));
            let (mut want, mut want_sep) = (Vec::new(), Vec::new());
            for k in 0..pi.len() {
                let now = (pos[pi[k] as usize] - pos[pj[k] as usize]).norm_squared() < rsum2;
                if now {
                    want.push(k as u32);
                } else if was0[k] {
                    want_sep.push(k);
                }
                assert_eq!(was[k], was0[k] && now, "trial {trial}, pair {k}");
            }
            assert_eq!(&touch[..m], &want[..], "trial {trial}");
            assert_eq!(sep, want_sep, "trial {trial}");
            assert!(m > 0 && m < pi.len(), "trial {trial}: {m} of {}", pi.len());
        }
    }
}
