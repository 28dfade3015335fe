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
    if super::simd::has_avx2() {
        return super::simd::touching_pairs_avx2(pos, pair_i, pair_j, rsum2, was, touch, separated);
    }
    touching_scalar(pos, pair_i, pair_j, rsum2, was, touch, separated, 0, 0)
}

/// The scalar test from list index `k0` on, `m0` touching pairs already written (the
/// AVX2 kernel's tail too, `dem::simd`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn touching_scalar(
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
