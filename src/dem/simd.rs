//! The engine's hand-written intrinsics kernels, apart from the lane passes' dispatch
//! (`dem::lane`): the AVX2 narrow phase of one-size systems (`dem::narrow`) and the
//! AVX-512 cube roots of the recorder (`process::cbrt`). Each has a safe entry that checks
//! the CPU and the lengths; with `dem::team` and `dem::lane` this is one of the three
//! files that hold `unsafe`.

use super::state::Vec3;

/// Whether the CPU has AVX2 (cached by std after the first call).
#[inline]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `dem::narrow::touching_pairs` four pairs at a time with AVX2, the same decisions bit
/// for bit. Panics without AVX2 ([`has_avx2`]), if `pair_j`, `was` or `touch` is shorter
/// than `pair_i`, or if a pair names a ball outside `pos`.
#[inline]
#[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
pub fn touching_pairs_avx2(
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
    assert!(has_avx2(), "touching_pairs_avx2 without AVX2");
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: AVX2 and the lengths are asserted just above; ball indices are checked
        // inside.
        unsafe { touching_avx2(pos, pair_i, pair_j, rsum2, was, touch, separated) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!()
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

/// # Safety
/// The CPU supports AVX2; `pair_j.len() == pair_i.len()` and `was`, `touch` are at least
/// that long (every ball index is checked against `pos` inside).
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
        // SAFETY: a COMPRESS row is four u32, the 16 bytes of one unaligned load.
        let offs = unsafe { _mm_loadu_si128(COMPRESS[now as usize].as_ptr() as *const __m128i) };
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
    super::narrow::touching_scalar(pos, pair_i, pair_j, rsum2, was, touch, separated, k, m)
}

/// The recorder's cube roots eight at a time with AVX-512, bit for bit `f64::cbrt`
/// (`process::cbrt`); false, touching nothing, where the CPU lacks AVX-512 F/DQ or FMA.
#[inline]
pub fn cbrt_in_place_avx512(xs: &mut [f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx512_fma() {
            // SAFETY: the CPU has AVX-512 F/DQ and FMA (checked just above).
            unsafe { cbrt_avx512(xs) };
            return true;
        }
    }
    let _ = xs;
    false
}

/// The lane passes' AVX-512 subset (`dem::lane`) and FMA.
#[cfg(target_arch = "x86_64")]
fn has_avx512_fma() -> bool {
    super::lane::has_avx512() && std::arch::is_x86_feature_detected!("fma")
}

/// # Safety
/// The CPU supports AVX-512 F and DQ and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,fma")]
unsafe fn cbrt_avx512(xs: &mut [f64]) {
    use std::arch::x86_64::*;
    let pd = _mm512_set1_pd;
    let pi = _mm512_set1_epi64;
    let hex = f64::from_bits;
    // The constants of libm's cbrt (see there).
    let escale1 = pd(hex(0x3FF428A2F98D728B)); // 2^(1/3)
    let escale2 = pd(hex(0x3FF965FEA53D6E3D)); // 2^(2/3)
    let c0 = pd(hex(0x3FE1B0BABCCFEF9C));
    let c1 = pd(hex(0x3FE2C9A3E94D1DA5));
    let c2 = pd(-hex(0x3FC4DC30B1A1DDBA));
    let c3 = pd(hex(0x3F97A8D3E4EC9B07));
    let u0 = pd(hex(0x3FD5555555555555));
    let u1 = pd(hex(0x3FCC71C71C71C71C));
    let off = pd(hex(0x3CA0000000000000)); // 2^-53
    let off1 = pd(hex(0x3CB0000000000000) + hex(0x3CA0000000000000)); // 2^-52 + 2^-53
    let tiny = pd(hex(0x3B40000000000000)); // 2^-75
    let one = pd(1.0);
    for chunk in xs.chunks_mut(8) {
        let n = chunk.len();
        let mut lanes = [1.0f64; 8];
        lanes[..n].copy_from_slice(chunk);
        // SAFETY: `lanes` holds the eight f64 of one unaligned load.
        let x = unsafe { _mm512_loadu_pd(lanes.as_ptr()) };
        let hx = _mm512_castpd_si512(x);
        let mant = _mm512_and_si512(hx, pi((1i64 << 52) - 1));
        let e0 = _mm512_srli_epi64::<52>(hx); // sign 0 for the fast lanes
                                              // Fast lanes: positive, normal, finite (1 <= e <= 2046, sign bit clear).
        let normal = _mm512_cmpge_epu64_mask(e0, pi(1)) & _mm512_cmple_epu64_mask(e0, pi(2046));
        let e = _mm512_add_epi64(e0, pi(3072));
        let cvt1 = _mm512_or_si512(mant, pi(0x3ff << 52));
        // e / 3 and e % 3 (exact for e < 2^16).
        let et = _mm512_srli_epi64::<17>(_mm512_mullo_epi64(e, pi(43691)));
        let it = _mm512_sub_epi64(e, _mm512_mullo_epi64(et, pi(3)));
        let it1 = _mm512_cmpeq_epi64_mask(it, pi(1));
        let it2 = _mm512_cmpeq_epi64_mask(it, pi(2));
        let zz = _mm512_castsi512_pd(_mm512_add_epi64(cvt1, _mm512_slli_epi64::<52>(it)));
        let isc = _mm512_mask_blend_pd(it2, _mm512_mask_blend_pd(it1, one, escale1), escale2);
        let rs = _mm512_mask_blend_pd(it2, _mm512_mask_blend_pd(it1, one, pd(0.5)), pd(0.25));
        let z = _mm512_castsi512_pd(cvt1);
        let r = _mm512_div_pd(one, z);
        let rr = _mm512_mul_pd(r, rs);
        let z2 = _mm512_mul_pd(z, z);
        let k0 = _mm512_add_pd(c0, _mm512_mul_pd(z, c1));
        let k2 = _mm512_add_pd(c2, _mm512_mul_pd(z, c3));
        let mut y = _mm512_add_pd(k0, _mm512_mul_pd(z2, k2));
        let y2 = _mm512_mul_pd(y, y);
        let h = _mm512_sub_pd(_mm512_mul_pd(y2, _mm512_mul_pd(y, r)), one);
        let corr = _mm512_mul_pd(_mm512_mul_pd(h, y), _mm512_sub_pd(u0, _mm512_mul_pd(u1, h)));
        y = _mm512_sub_pd(y, corr);
        y = _mm512_mul_pd(y, isc);
        let y2 = _mm512_mul_pd(y, y);
        let y2l = _mm512_fmsub_pd(y, y, y2);
        let y3 = _mm512_mul_pd(y2, y);
        let y3l = _mm512_add_pd(_mm512_fmsub_pd(y, y2, y3), _mm512_mul_pd(y, y2l));
        let h = _mm512_mul_pd(_mm512_add_pd(_mm512_sub_pd(y3, zz), y3l), rr);
        let mut dy = _mm512_mul_pd(h, _mm512_mul_pd(y, u0));
        let y1 = _mm512_sub_pd(y, dy);
        dy = _mm512_sub_pd(_mm512_sub_pd(y, y1), dy);
        let ady = _mm512_abs_pd(dy);
        let ady0 = _mm512_abs_pd(_mm512_sub_pd(ady, off));
        let ady1 = _mm512_abs_pd(_mm512_sub_pd(ady, off1));
        let near = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(ady0, tiny)
            | _mm512_cmp_pd_mask::<_CMP_LT_OQ>(ady1, tiny)
            // NaN in any step (not expected on the fast lanes): the slow path.
            | _mm512_cmp_pd_mask::<_CMP_UNORD_Q>(ady, ady);
        let cvt3 = _mm512_add_epi64(
            _mm512_castpd_si512(y1),
            _mm512_slli_epi64::<52>(_mm512_sub_epi64(et, pi(342 + 1023))),
        );
        let m0 = _mm512_slli_epi64::<30>(cvt3);
        let m1 = _mm512_srli_epi64::<63>(m0);
        let exact = _mm512_cmple_epu64_mask(_mm512_xor_si512(m0, m1), pi(1 << 30));
        let ok = normal & !near & !exact;
        let mut out = [0.0f64; 8];
        // SAFETY: `out` holds the eight f64 of one unaligned store.
        unsafe { _mm512_storeu_pd(out.as_mut_ptr(), _mm512_castsi512_pd(cvt3)) };
        for (l, v) in chunk.iter_mut().enumerate() {
            *v = if ok >> l & 1 != 0 { out[l] } else { v.cbrt() };
        }
    }
}
