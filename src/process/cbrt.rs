//! Cube roots of a batch of positive numbers, eight at a time with AVX-512, bit for bit
//! `f64::cbrt`: the fast path of the correctly rounded CORE-MATH cube root that Rust's
//! libm uses (Sibidanov 2021, `core-math/src/binary64/cbrt/cbrt.c`), in SIMD lanes, with
//! every lane that would leave that path (zero, subnormal or non-finite input, a result
//! within 2^-75 of a rounding boundary, or an exact cube) recomputed by `f64::cbrt`. A
//! correctly rounded result is unique, so the bits are `f64::cbrt`'s (tested over
//! millions of values).
//!
//! Why: the recorder takes the force-based Hertz stress of every touching wall contact
//! in every step of the statistics window, and its scalar `cbrt` was ~5 % of a 125-ball
//! vibration step in `perf` (13 contacts a step).

/// `xs[k] := xs[k].cbrt()` for every k.
pub fn cbrt_in_place(xs: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx512_fma() {
            // SAFETY: the CPU has AVX-512 F/DQ and FMA (checked just above).
            unsafe { cbrt_avx512(xs) };
            return;
        }
    }
    for x in xs {
        *x = x.cbrt();
    }
}

/// The lane passes' AVX-512 subset (`dem::lane`) and FMA.
#[cfg(target_arch = "x86_64")]
fn has_avx512_fma() -> bool {
    crate::dem::lane::has_avx512() && std::arch::is_x86_feature_detected!("fma")
}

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
        let x = _mm512_loadu_pd(lanes.as_ptr());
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
        _mm512_storeu_pd(out.as_mut_ptr(), _mm512_castsi512_pd(cvt3));
        for (l, v) in chunk.iter_mut().enumerate() {
            *v = if ok >> l & 1 != 0 { out[l] } else { v.cbrt() };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bits of `f64::cbrt` over 4 million values log-uniform over 1e-30 .. 1e30 (the
    /// recorder's 3 F R / (4 E*) lies near 1e-14 .. 1e-8 m^3), every batch length 1..=9,
    /// and the inputs that leave the fast path: exact cubes, 0, subnormals, inf, NaN,
    /// negatives.
    #[test]
    fn cbrt_in_place_gives_the_bits_of_f64_cbrt() {
        let mut u = 0x2545F4914F6CDD1Du64;
        let mut xs = Vec::new();
        for _ in 0..4_000_000 {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            let f = (u >> 11) as f64 / (1u64 << 53) as f64;
            xs.push(10f64.powf(-30.0 + 60.0 * f));
        }
        for k in 1..200 {
            let c = k as f64;
            xs.extend([c * c * c, (c / 8.0).powi(3)]);
        }
        xs.extend([
            0.0,
            5e-324,
            1e-310,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::INFINITY,
        ]);
        xs.extend([f64::NAN, -8.0, -1e-9, 1.0, 8.0, 27.0]);
        for len in 1..=9 {
            let mut ys: Vec<f64> = xs[..100_000].to_vec();
            for batch in ys.chunks_mut(len) {
                cbrt_in_place(batch);
            }
            for (x, y) in xs.iter().zip(&ys) {
                assert_eq!(y.to_bits(), x.cbrt().to_bits(), "len {len}, x = {x:e}");
            }
        }
        let mut ys = xs.clone();
        cbrt_in_place(&mut ys);
        for (x, y) in xs.iter().zip(&ys) {
            let want = x.cbrt();
            assert!(
                y.to_bits() == want.to_bits() || (y.is_nan() && want.is_nan()),
                "x = {x:e}: {y:e} vs {want:e}"
            );
        }
    }
}
