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
    // The lanes (`dem::simd`), where the CPU has AVX-512 F/DQ and FMA.
    if crate::dem::simd::cbrt_in_place_avx512(xs) {
        return;
    }
    for x in xs {
        *x = x.cbrt();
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
