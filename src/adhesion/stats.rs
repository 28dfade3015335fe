//! Small numerical helpers: Student t quantile (statrs), monotone cubic (PCHIP)
//! interpolation, mean / sample standard deviation (from `process::stats`) and the
//! inverse of the small symmetric positive definite systems of the fits (linfa-linalg on
//! ndarray, linfa's matrix type).

use super::{Error, Result};
use linfa_linalg::cholesky::{Cholesky, InverseC};
use ndarray::Array2;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Student t quantile (statrs): the `p` quantile of the t distribution with `df` degrees
/// of freedom.
pub fn t_quantile(p: f64, df: f64) -> Result<f64> {
    if !(p > 0.0 && p < 1.0) {
        return Err(Error::Invalid(format!(
            "t quantile: probability = {p}: allowed range is (0, 1)"
        )));
    }
    let t = StudentsT::new(0.0, 1.0, df).map_err(|_| {
        Error::Invalid(format!(
            "t quantile: degrees of freedom = {df}: allowed range is > 0"
        ))
    })?;
    Ok(t.inverse_cdf(p))
}

/// Mean and sample sd live with the process layer's statistics (one copy in the crate).
pub use crate::process::stats::{mean, sample_sd};

/// Inverse of a symmetric positive definite matrix (Cholesky, linfa-linalg); `None` when
/// it is (numerically) singular: a pivot below 1e-12 of its largest entry.
pub fn spd_inverse(a: &Array2<f64>) -> Option<Array2<f64>> {
    let scale = a
        .iter()
        .fold(0.0_f64, |m, x| m.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    let l = a.cholesky().ok()?;
    if l.diag().iter().any(|&d| d * d < 1e-12 * scale) {
        return None;
    }
    a.invc().ok()
}

/// Monotone piecewise-cubic Hermite slopes (Fritsch & Carlson 1980, with the
/// Fritsch & Butland weighted harmonic mean and the shape-preserving three-point end
/// condition, as in scipy's `PchipInterpolator`). `x` strictly increasing.
pub fn pchip_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    match n {
        0 => return vec![],
        1 => return vec![0.0],
        2 => {
            let d = (y[1] - y[0]) / (x[1] - x[0]);
            return vec![d, d];
        }
        _ => {}
    }
    let h: Vec<f64> = (0..n - 1).map(|k| x[k + 1] - x[k]).collect();
    let d: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    let mut m = vec![0.0; n];
    for k in 1..n - 1 {
        if d[k - 1] * d[k] > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            m[k] = (w1 + w2) / (w1 / d[k - 1] + w2 / d[k]);
        }
    }
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if s * d0 <= 0.0 {
            0.0
        } else if d0 * d1 < 0.0 && s.abs() > 3.0 * d0.abs() {
            3.0 * d0
        } else {
            s
        }
    };
    m[0] = end(h[0], h[1], d[0], d[1]);
    m[n - 1] = end(h[n - 2], h[n - 3], d[n - 2], d[n - 3]);
    m
}

/// Evaluate the PCHIP interpolant with nodes `x`, values `y`, slopes `m` at `xq`
/// (`xq` must lie in [x[0], x[n-1]]; exact at the nodes).
pub fn pchip_eval(x: &[f64], y: &[f64], m: &[f64], xq: f64) -> f64 {
    let n = x.len();
    if n == 1 {
        return y[0];
    }
    if let Some(i) = x.iter().position(|&v| v == xq) {
        return y[i];
    }
    let k = match x.iter().position(|&v| v > xq) {
        Some(0) => 0,
        Some(i) => i - 1,
        None => n - 2,
    };
    let h = x[k + 1] - x[k];
    let t = (xq - x[k]) / h;
    let (t2, t3) = (t * t, t * t * t);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + t;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    h00 * y[k] + h10 * h * m[k] + h01 * y[k + 1] + h11 * h * m[k + 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        // Two-sided 95 % critical values (any statistics table).
        for (df, t) in [
            (1.0, 12.706_204_736),
            (2.0, 4.302_652_730),
            (5.0, 2.570_581_836),
            (10.0, 2.228_138_852),
            (30.0, 2.042_272_456),
        ] {
            let q = t_quantile(0.975, df).unwrap();
            assert!((q - t).abs() < 1e-6, "df {df}: {q} vs {t}");
        }
        assert!((t_quantile(0.025, 4.0).unwrap() + 2.776_445_105).abs() < 1e-6);
        assert!(t_quantile(0.5, 3.0).unwrap().abs() < 1e-12);
        let e = t_quantile(1.0, 3.0).unwrap_err().to_string();
        assert!(e.contains("probability = 1") && e.contains("(0, 1)"), "{e}");
        let e = t_quantile(0.975, 0.0).unwrap_err().to_string();
        assert!(
            e.contains("degrees of freedom = 0") && e.contains("> 0"),
            "{e}"
        );
    }

    #[test]
    fn spd_inverse_3x3() {
        let a = ndarray::arr2(&[[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]]);
        let inv = spd_inverse(&a).unwrap();
        let eye = a.dot(&inv);
        for ((i, j), v) in eye.indexed_iter() {
            assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
        }
        assert!(spd_inverse(&ndarray::arr2(&[[1.0, 2.0], [2.0, 4.0]])).is_none());
        // Singular up to rounding: refused too.
        assert!(spd_inverse(&ndarray::arr2(&[[1.0, 1.0], [1.0, 1.0 + 1e-15]])).is_none());
    }

    #[test]
    fn pchip_exact_at_nodes_monotone_between_and_linear_reproduction() {
        let x = [0.0, 1.0, 1.5, 4.0, 5.0];
        let y = [1.0, 1.2, 3.0, 3.1, 10.0];
        let m = pchip_slopes(&x, &y);
        for i in 0..x.len() {
            assert_eq!(pchip_eval(&x, &y, &m, x[i]), y[i]);
        }
        let mut prev = f64::NEG_INFINITY;
        for i in 0..=500 {
            let v = pchip_eval(&x, &y, &m, 5.0 * i as f64 / 500.0);
            assert!(v >= prev - 1e-12, "not monotone at {i}");
            assert!((1.0..=10.0).contains(&v));
            prev = v;
        }
        // Linear data are reproduced exactly.
        let yl = [2.0, 4.0, 5.0, 10.0, 12.0];
        let ml = pchip_slopes(&x, &yl);
        assert!((pchip_eval(&x, &yl, &ml, 2.5) - 7.0).abs() < 1e-12);
        // A flat segment stays flat (no overshoot).
        let yf = [0.0, 1.0, 1.0, 1.0, 2.0];
        let mf = pchip_slopes(&x, &yf);
        assert!((pchip_eval(&x, &yf, &mf, 3.0) - 1.0).abs() < 1e-15);
    }
}
