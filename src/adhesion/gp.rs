//! Gaussian-process (kriging) regression in the design plane, with a known noise
//! variance per node (the DEM seed spread) and a fitted nugget.
//!
//! Model (Rasmussen & Williams 2006, "Gaussian Processes for Machine Learning", ch. 2
//! and eq. 2.41 for the trend; Santner, Williams & Notz 2003, "The Design and Analysis of
//! Computer Experiments", §3.3 for universal kriging):
//! y_i = h(x_i)' beta + f(x_i) + g_i + e_i, f ~ GP(0, s2 k(x, x')), e_i ~ N(0, n_i + tau2),
//! with h = [1, u, v] (a linear trend; [1] below [`TREND_MIN_NODES`] nodes), k the
//! anisotropic Matérn 5/2 correlation, n_i the node's own noise variance (its seed
//! standard error squared, or a binomial variance) and tau2 a nugget for what the n_i
//! miss (over-dispersion of bursts of impacts). g_i ~ N(0, rho2 w_i) is a roughness of
//! the condition itself, white across conditions, with w_i = 1 / balls: a few balls
//! settle into one of a handful of arrangements, so a condition of 1-10 balls sits off
//! the smooth field by an amount its own seeds agree on (20 mm x 1, 2, 3 balls: relative
//! KE 5.8, 10.4, 1.5 J/s, each within 3-9 % over three seeds). It is a kernel term, not
//! noise: a node keeps its own g_i (the prediction at a node is the node's value), a new
//! condition's interval carries rho2 w ([`Gp::fit_rough`], [`Posterior::predict_at`]).
//! The hyperparameters (s2, l_u, l_v, tau2[, rho2]) maximise the restricted (REML)
//! marginal likelihood, beta is its generalised
//! least-squares estimate, and the predictive variance of f + h'beta includes the
//! uncertainty of beta. So the sd falls to about the node's noise level at a node and
//! grows away from the nodes, towards sqrt(s2) plus the trend's uncertainty.
//!
//! Why hand-written and not `egobox-gp`: its `GaussianProcess` takes one scalar nugget
//! (a numerical regulariser), not a known noise variance per training point, which is
//! the seed spread this surface must carry; and its current releases are on ndarray 0.16
//! while linfa 0.7 here is on 0.15. The whole model is a 34 x 34 Cholesky (linfa-linalg)
//! and a four- or five-parameter Nelder–Mead search, which is deterministic.

use linfa_linalg::cholesky::Cholesky;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Below this many nodes the trend is a constant (a plane needs several residual
/// degrees of freedom to be estimated).
pub const TREND_MIN_NODES: usize = 8;

/// Length-scale bounds in the unit-square design plane.
const LEN_BOUNDS: (f64, f64) = (0.04, 4.0);

/// Fitted hyperparameters and the training data (the posterior is rebuilt from these
/// by [`Gp::posterior`], so the artifact stays small).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gp {
    /// Training inputs in the scaled plane (u, v).
    pub x: Vec<[f64; 2]>,
    /// Training targets (on the statistic's transformed scale).
    pub y: Vec<f64>,
    /// Known noise variance of each target.
    pub noise_var: Vec<f64>,
    /// Signal variance s2.
    pub signal_var: f64,
    /// Length scales (l_u, l_v).
    pub length_scales: [f64; 2],
    /// Nugget tau2, added to every node's noise variance.
    pub nugget_var: f64,
    /// Trend basis size: 1 (constant) or 3 (plane).
    pub trend: usize,
    /// Roughness variance rho2 of a condition of weight 1 (one ball); 0 without the term.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rough_var: f64,
    /// Each node's roughness weight w_i (1 / balls); empty without the term.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rough_weight: Vec<f64>,
    /// Negative restricted log-likelihood at the optimum (up to a constant).
    pub neg_log_likelihood: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Two scaled positions closer than this are one condition (the roughness term's
/// identity; a node queried with its ff recomputed from d and balls lands within 1e-12).
const SAME_CONDITION: f64 = 1e-9;

fn same_condition(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).abs() <= SAME_CONDITION && (a[1] - b[1]).abs() <= SAME_CONDITION
}

/// The covariance matrix K of the observations (signal + roughness + noise + nugget).
struct KernelParams<'a> {
    s2: f64,
    l: [f64; 2],
    tau2: f64,
    rho2: f64,
    rough_weight: &'a [f64],
}

impl KernelParams<'_> {
    fn matrix(&self, x: &[[f64; 2]], noise: &[f64]) -> Array2<f64> {
        let n = x.len();
        let mut k = Array2::zeros((n, n));
        for i in 0..n {
            for j in 0..=i {
                let c = self.s2 * corr(x[i], x[j], self.l);
                k[[i, j]] = c;
                k[[j, i]] = c;
            }
            let w = self.rough_weight.get(i).copied().unwrap_or(0.0);
            k[[i, i]] += noise[i] + self.tau2 + self.rho2 * w;
        }
        k
    }
}

/// A fitted GP ready to predict.
#[derive(Clone, Debug)]
pub struct Posterior {
    gp: Gp,
    /// Cholesky factor of K (lower).
    l: Array2<f64>,
    /// L^-1 H (n x p).
    w: Array2<f64>,
    /// (H' K^-1 H)^-1 (p x p).
    a_inv: Array2<f64>,
    beta: Vec<f64>,
    /// K^-1 (y - H beta).
    alpha: Vec<f64>,
}

fn basis(x: [f64; 2], p: usize) -> [f64; 3] {
    if p == 3 {
        [1.0, x[0], x[1]]
    } else {
        [1.0, 0.0, 0.0]
    }
}

/// Matérn 5/2 correlation at scaled distance r.
fn matern52(r: f64) -> f64 {
    let s = 5f64.sqrt() * r;
    (1.0 + s + s * s / 3.0) * (-s).exp()
}

fn corr(a: [f64; 2], b: [f64; 2], l: [f64; 2]) -> f64 {
    let du = (a[0] - b[0]) / l[0];
    let dv = (a[1] - b[1]) / l[1];
    matern52((du * du + dv * dv).sqrt())
}

/// Solve L z = b (L lower triangular).
fn forward(l: &Array2<f64>, b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut z = vec![0.0; n];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[[i, k]] * z[k];
        }
        z[i] = s / l[[i, i]];
    }
    z
}

/// Solve L' z = b.
fn backward(l: &Array2<f64>, b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut z = vec![0.0; n];
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[[k, i]] * z[k];
        }
        z[i] = s / l[[i, i]];
    }
    z
}

/// Inverse of a small SPD matrix (p <= 3) with its log-determinant.
fn small_spd_inverse(a: &Array2<f64>) -> Option<(Array2<f64>, f64)> {
    let l = a.cholesky().ok()?;
    let p = a.nrows();
    let logdet = 2.0 * (0..p).map(|i| l[[i, i]].ln()).sum::<f64>();
    if !logdet.is_finite() {
        return None;
    }
    let mut inv = Array2::zeros((p, p));
    for j in 0..p {
        let mut e = vec![0.0; p];
        e[j] = 1.0;
        let col = backward(&l, &forward(&l, &e));
        for i in 0..p {
            inv[[i, j]] = col[i];
        }
    }
    Some((inv, logdet))
}

impl Gp {
    fn kernel(&self) -> KernelParams<'_> {
        KernelParams {
            s2: self.signal_var,
            l: self.length_scales,
            tau2: self.nugget_var,
            rho2: self.rough_var,
            rough_weight: &self.rough_weight,
        }
    }

    /// Factorise K and estimate the trend; None when K is not positive definite.
    pub fn posterior(&self) -> Option<Posterior> {
        let n = self.x.len();
        let p = self.trend;
        let k = self.kernel().matrix(&self.x, &self.noise_var);
        let l = k.cholesky().ok()?;
        if (0..n).any(|i| l[[i, i]].is_nan() || l[[i, i]] <= 0.0 || !l[[i, i]].is_finite()) {
            return None;
        }
        let mut w = Array2::zeros((n, p));
        for j in 0..p {
            let col: Vec<f64> = self.x.iter().map(|x| basis(*x, p)[j]).collect();
            for (i, v) in forward(&l, &col).into_iter().enumerate() {
                w[[i, j]] = v;
            }
        }
        let zy = forward(&l, &self.y);
        let a = w.t().dot(&w);
        let (a_inv, _) = small_spd_inverse(&a)?;
        let wty: Vec<f64> = (0..p)
            .map(|j| (0..n).map(|i| w[[i, j]] * zy[i]).sum())
            .collect();
        let beta: Vec<f64> = (0..p)
            .map(|i| (0..p).map(|j| a_inv[[i, j]] * wty[j]).sum())
            .collect();
        let r: Vec<f64> = self
            .x
            .iter()
            .zip(&self.y)
            .map(|(x, y)| {
                let h = basis(*x, p);
                y - (0..p).map(|j| h[j] * beta[j]).sum::<f64>()
            })
            .collect();
        let alpha = backward(&l, &forward(&l, &r));
        Some(Posterior {
            gp: self.clone(),
            l,
            w,
            a_inv,
            beta,
            alpha,
        })
    }

    /// Negative REML log-likelihood (without the constant) of the kernel `kp`;
    /// infinite where K is singular.
    fn nll(x: &[[f64; 2]], y: &[f64], noise: &[f64], p: usize, kp: &KernelParams) -> f64 {
        let n = x.len();
        let k = kp.matrix(x, noise);
        let Ok(lk) = k.cholesky() else {
            return f64::INFINITY;
        };
        let logdet_k = 2.0 * (0..n).map(|i| lk[[i, i]].ln()).sum::<f64>();
        let mut w = Array2::zeros((n, p));
        for j in 0..p {
            let col: Vec<f64> = x.iter().map(|xi| basis(*xi, p)[j]).collect();
            for (i, v) in forward(&lk, &col).into_iter().enumerate() {
                w[[i, j]] = v;
            }
        }
        let zy = forward(&lk, y);
        let a = w.t().dot(&w);
        let Some((a_inv, logdet_a)) = small_spd_inverse(&a) else {
            return f64::INFINITY;
        };
        let wty: Vec<f64> = (0..p)
            .map(|j| (0..n).map(|i| w[[i, j]] * zy[i]).sum())
            .collect();
        // y'K^-1 y - (W'zy)' A^-1 (W'zy): the GLS residual quadratic form.
        let yy: f64 = zy.iter().map(|v| v * v).sum();
        let mut proj = 0.0;
        for i in 0..p {
            for j in 0..p {
                proj += wty[i] * a_inv[[i, j]] * wty[j];
            }
        }
        let v = 0.5 * ((yy - proj) + logdet_k + logdet_a);
        if v.is_finite() {
            v
        } else {
            f64::INFINITY
        }
    }

    /// Fit by REML. `noise_var` >= 0 per node; needs >= 2 nodes with finite targets.
    pub fn fit(x: Vec<[f64; 2]>, y: Vec<f64>, noise_var: Vec<f64>) -> Option<Gp> {
        Gp::fit_with(x, y, noise_var, Vec::new())
    }

    /// Fit by REML with the condition roughness term: `rough_weight[i]` = 1 / balls of
    /// node i (> 0), rho2 fitted beside the other hyperparameters.
    pub fn fit_rough(
        x: Vec<[f64; 2]>,
        y: Vec<f64>,
        noise_var: Vec<f64>,
        rough_weight: Vec<f64>,
    ) -> Option<Gp> {
        if rough_weight.len() != x.len() || rough_weight.iter().any(|w| !w.is_finite() || *w <= 0.0)
        {
            return None;
        }
        Gp::fit_with(x, y, noise_var, rough_weight)
    }

    fn fit_with(
        x: Vec<[f64; 2]>,
        y: Vec<f64>,
        noise_var: Vec<f64>,
        rough_weight: Vec<f64>,
    ) -> Option<Gp> {
        let n = x.len();
        if n < 2 || y.len() != n || noise_var.len() != n {
            return None;
        }
        if y.iter().chain(&noise_var).any(|v| !v.is_finite()) || noise_var.iter().any(|v| *v < 0.0)
        {
            return None;
        }
        let p = if n >= TREND_MIN_NODES { 3 } else { 1 };
        let m = y.iter().sum::<f64>() / n as f64;
        let var_y = (y.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64)
            .max(noise_var.iter().sum::<f64>() / n as f64)
            .max(1e-12);
        // theta = (ln s2, ln l_u, ln l_v, ln tau2, ln rho2); rho2 stays at its floor
        // (and is reported as 0) without roughness weights.
        let rough = !rough_weight.is_empty();
        let lo = [
            (1e-4 * var_y).ln(),
            LEN_BOUNDS.0.ln(),
            LEN_BOUNDS.0.ln(),
            (1e-8 * var_y).ln(),
            (1e-8 * var_y).ln(),
        ];
        let hi = [
            (100.0 * var_y).ln(),
            LEN_BOUNDS.1.ln(),
            LEN_BOUNDS.1.ln(),
            var_y.ln(),
            (10.0 * var_y).ln(),
        ];
        let clamp = |t: &[f64; 5]| {
            let mut c = *t;
            for i in 0..5 {
                c[i] = c[i].clamp(lo[i], hi[i]);
            }
            c
        };
        let kernel = |t: &[f64; 5]| KernelParams {
            s2: t[0].exp(),
            l: [t[1].exp(), t[2].exp()],
            tau2: t[3].exp(),
            rho2: if rough { t[4].exp() } else { 0.0 },
            rough_weight: &rough_weight,
        };
        let f5 = |t: &[f64; 5]| Gp::nll(&x, &y, &noise_var, p, &kernel(&clamp(t)));
        let starts = [
            [var_y.ln(), 0.3f64.ln(), 0.3f64.ln(), (0.01 * var_y).ln()],
            [var_y.ln(), 1.0f64.ln(), 1.0f64.ln(), (1e-4 * var_y).ln()],
            [
                (0.3 * var_y).ln(),
                0.12f64.ln(),
                0.5f64.ln(),
                (0.1 * var_y).ln(),
            ],
        ];
        let mut best: Option<([f64; 5], f64)> = None;
        for s in starts {
            let (t, v) = if rough {
                let s5 = [s[0], s[1], s[2], s[3], (0.1 * var_y).ln()];
                nelder_mead(&f5, s5, 0.7, 900)
            } else {
                let f4 = |t: &[f64; 4]| f5(&[t[0], t[1], t[2], t[3], lo[4]]);
                let (t, v) = nelder_mead(&f4, s, 0.7, 600);
                ([t[0], t[1], t[2], t[3], lo[4]], v)
            };
            if v.is_finite() && best.as_ref().is_none_or(|b| v < b.1) {
                best = Some((clamp(&t), v));
            }
        }
        let (t, v) = best?;
        let kp = kernel(&t);
        let gp = Gp {
            signal_var: kp.s2,
            length_scales: kp.l,
            nugget_var: kp.tau2,
            rough_var: kp.rho2,
            trend: p,
            neg_log_likelihood: v,
            rough_weight: rough_weight.clone(),
            x,
            y,
            noise_var,
        };
        gp.posterior().map(|_| gp)
    }
}

impl Posterior {
    pub fn gp(&self) -> &Gp {
        &self.gp
    }

    /// Predictive mean and variance of the smooth latent function (trend + f, without
    /// the noise or a condition's own roughness) at `x`.
    pub fn predict(&self, x: [f64; 2]) -> (f64, f64) {
        self.predict_at(x, 0.0)
    }

    /// Predictive mean and variance of the condition at `x` of roughness weight `w`
    /// (1 / balls): trend + f + g. At a node (same position) g is the node's own, so the
    /// node's roughness is learnt from its data; elsewhere it adds rho2 w.
    pub fn predict_at(&self, x: [f64; 2], w: f64) -> (f64, f64) {
        let g = &self.gp;
        let n = g.x.len();
        let p = g.trend;
        let k: Vec<f64> =
            g.x.iter()
                .enumerate()
                .map(|(i, xi)| {
                    let mut c = g.signal_var * corr(*xi, x, g.length_scales);
                    if g.rough_var > 0.0 && same_condition(*xi, x) {
                        c += g.rough_var * g.rough_weight[i];
                    }
                    c
                })
                .collect();
        let h = basis(x, p);
        let mut mean = (0..p).map(|j| h[j] * self.beta[j]).sum::<f64>();
        mean += k.iter().zip(&self.alpha).map(|(a, b)| a * b).sum::<f64>();
        let v = forward(&self.l, &k);
        let kk: f64 = v.iter().map(|a| a * a).sum();
        // R = h - H'K^-1 k = h - W' v.
        let mut r = [0.0; 3];
        for j in 0..p {
            r[j] = h[j] - (0..n).map(|i| self.w[[i, j]] * v[i]).sum::<f64>();
        }
        let mut trend_var = 0.0;
        for i in 0..p {
            for j in 0..p {
                trend_var += r[i] * self.a_inv[[i, j]] * r[j];
            }
        }
        let var = (g.signal_var + g.rough_var * w - kk + trend_var).max(0.0);
        (mean, var)
    }
}

/// Nelder–Mead minimisation in N dimensions (Lagarias et al. 1998 coefficients:
/// reflection 1, expansion 2, contraction 0.5, shrink 0.5), from `x0` with initial step
/// `step` on every axis, at most `max_eval` evaluations. Deterministic.
fn nelder_mead<const N: usize>(
    f: &dyn Fn(&[f64; N]) -> f64,
    x0: [f64; N],
    step: f64,
    max_eval: usize,
) -> ([f64; N], f64) {
    let mut simplex: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    simplex.push((x0, f(&x0)));
    for i in 0..N {
        let mut x = x0;
        x[i] += step;
        simplex.push((x, f(&x)));
    }
    let mut evals = N + 1;
    let comb = |a: &[f64; N], b: &[f64; N], t: f64| {
        let mut c = [0.0; N];
        for i in 0..N {
            c[i] = a[i] + t * (b[i] - a[i]);
        }
        c
    };
    while evals < max_eval {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (fb, fw) = (simplex[0].1, simplex[N].1);
        if (fw - fb).abs() <= 1e-9 * (1.0 + fb.abs()) && fw.is_finite() {
            break;
        }
        let mut cen = [0.0; N];
        for s in &simplex[..N] {
            for (c, x) in cen.iter_mut().zip(&s.0) {
                *c += x / N as f64;
            }
        }
        let worst = simplex[N].0;
        let xr = comb(&cen, &worst, -1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < simplex[0].1 {
            let xe = comb(&cen, &worst, -2.0);
            let fe = f(&xe);
            evals += 1;
            simplex[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[N - 1].1 {
            simplex[N] = (xr, fr);
        } else {
            let (xc, fc) = if fr < simplex[N].1 {
                let xc = comb(&cen, &xr, 0.5);
                (xc, f(&xc))
            } else {
                let xc = comb(&cen, &worst, 0.5);
                (xc, f(&xc))
            };
            evals += 1;
            if fc < simplex[N].1.min(fr) {
                simplex[N] = (xc, fc);
            } else {
                let best = simplex[0].0;
                for s in simplex.iter_mut().skip(1) {
                    s.0 = comb(&best, &s.0, 0.5);
                    s.1 = f(&s.0);
                }
                evals += N;
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn truth(x: [f64; 2]) -> f64 {
        (3.0 * x[0]).sin() + 0.5 * x[1] * x[1] + 0.3 * x[0] * x[1]
    }

    fn grid(n: usize) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        for i in 0..n {
            for j in 0..n {
                out.push([i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64]);
            }
        }
        out
    }

    #[test]
    fn reproduces_a_smooth_function_between_nodes() {
        let x = grid(6);
        let y: Vec<f64> = x.iter().map(|p| truth(*p)).collect();
        let gp = Gp::fit(x.clone(), y, vec![1e-6; x.len()]).unwrap();
        let post = gp.posterior().unwrap();
        let mut worst: f64 = 0.0;
        for q in grid(11) {
            let (m, _) = post.predict(q);
            worst = worst.max((m - truth(q)).abs());
        }
        // The function spans ~1.6; six nodes a side resolve it to within 2 % of that.
        assert!(worst < 0.03, "worst error {worst}");
    }

    #[test]
    fn sd_falls_to_the_noise_at_a_node_and_grows_away() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let x: Vec<[f64; 2]> = (0..20)
            .map(|_| [rng.gen::<f64>() * 0.6, rng.gen::<f64>() * 0.6])
            .collect();
        let noise = 0.02f64;
        let y: Vec<f64> = x
            .iter()
            .map(|p| truth(*p) + noise * (rng.gen::<f64>() * 2.0 - 1.0) * 3f64.sqrt())
            .collect();
        let gp = Gp::fit(x.clone(), y, vec![noise * noise; x.len()]).unwrap();
        let post = gp.posterior().unwrap();
        // At a node the latent sd is at most the node's noise sd (other nodes only help).
        for p in &x {
            let sd = post.predict(*p).1.sqrt();
            assert!(
                sd <= noise * 1.05 + gp.nugget_var.sqrt(),
                "sd {sd} at a node"
            );
        }
        // Away from the data (the far corner) it is several times larger.
        let far = post.predict([1.0, 1.0]).1.sqrt();
        let mid = post.predict([0.3, 0.3]).1.sqrt();
        assert!(far > 3.0 * noise, "far sd {far}");
        assert!(far > 2.0 * mid, "far {far} vs mid {mid}");
    }

    #[test]
    fn intervals_cover_held_out_points() {
        // Leave-one-out on a noisy field: the 95 % predictive interval (latent variance
        // + the point's noise + nugget) covers the held-out observation about 95 % of
        // the time. 5 fields x 30 points = 150 checks; binomial sd 1.8 %.
        let mut hits = 0;
        let mut total = 0;
        for seed in 0..5 {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let x: Vec<[f64; 2]> = (0..30).map(|_| [rng.gen(), rng.gen()]).collect();
            let sd = 0.05;
            let y: Vec<f64> = x
                .iter()
                .map(|p| {
                    let z: f64 = (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0;
                    truth(*p) + sd * z
                })
                .collect();
            for i in 0..x.len() {
                let keep = |v: &Vec<f64>| -> Vec<f64> {
                    v.iter()
                        .enumerate()
                        .filter(|(k, _)| *k != i)
                        .map(|(_, a)| *a)
                        .collect()
                };
                let xs: Vec<[f64; 2]> = x
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != i)
                    .map(|(_, a)| *a)
                    .collect();
                let gp = Gp::fit(xs, keep(&y), vec![sd * sd; x.len() - 1]).unwrap();
                let (m, v) = gp.posterior().unwrap().predict(x[i]);
                let half = 1.96 * (v + sd * sd + gp.nugget_var).sqrt();
                hits += usize::from((y[i] - m).abs() <= half);
                total += 1;
            }
        }
        let cov = hits as f64 / total as f64;
        assert!((0.88..=0.99).contains(&cov), "coverage {cov}");
    }

    /// A smooth field plus a roughness g_i ~ N(0, rho2 / balls_i) per condition: REML
    /// recovers rho2, a rough node keeps its own value, and a new condition's sd carries
    /// rho2 / balls (large for one ball, small for a thousand).
    #[test]
    fn roughness_is_fitted_kept_at_nodes_and_carried_by_new_conditions() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let normal = |rng: &mut ChaCha8Rng| (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0;
        let (rho2, noise): (f64, f64) = (0.25, 0.01);
        let counts = [1usize, 2, 3, 5, 8, 20, 60, 200, 1000];
        let (mut x, mut y, mut w) = (vec![], vec![], vec![]);
        for i in 0..45 {
            let p = [rng.gen::<f64>(), rng.gen::<f64>()];
            let balls = counts[i % counts.len()];
            let g = (rho2 / balls as f64).sqrt() * normal(&mut rng);
            x.push(p);
            y.push(truth(p) + g + noise * normal(&mut rng));
            w.push(1.0 / balls as f64);
        }
        let gp = Gp::fit_rough(
            x.clone(),
            y.clone(),
            vec![noise * noise; x.len()],
            w.clone(),
        )
        .unwrap();
        assert!(
            (rho2 / 3.0..=rho2 * 3.0).contains(&gp.rough_var),
            "rho2 fitted {}",
            gp.rough_var
        );
        let post = gp.posterior().unwrap();
        let (i, _) = w.iter().enumerate().find(|(_, w)| **w == 1.0).unwrap();
        let (m, v) = post.predict_at(x[i], w[i]);
        assert!((m - y[i]).abs() < 0.05, "rough node {} predicted {m}", y[i]);
        assert!(v.sqrt() < 0.05, "sd {} at a rough node", v.sqrt());
        let q = [0.5, 0.5];
        let rough = post.predict_at(q, 1.0).1.sqrt();
        let smooth = post.predict_at(q, 1e-3).1.sqrt();
        assert!(
            rough > 0.5 * rho2.sqrt(),
            "sd {rough} at a new one-ball condition"
        );
        assert!(rough > 4.0 * smooth, "rough {rough} vs smooth {smooth}");
        assert!(
            Gp::fit_rough(x.clone(), y.clone(), vec![0.0; x.len()], vec![0.0; x.len()]).is_none()
        );
    }

    #[test]
    fn refuses_bad_data() {
        assert!(Gp::fit(vec![[0.0, 0.0]], vec![1.0], vec![0.0]).is_none());
        assert!(Gp::fit(
            vec![[0.0, 0.0], [1.0, 1.0]],
            vec![1.0, f64::NAN],
            vec![0.0, 0.0]
        )
        .is_none());
        assert!(Gp::fit(
            vec![[0.0, 0.0], [1.0, 1.0]],
            vec![1.0, 2.0],
            vec![0.0, -1.0]
        )
        .is_none());
    }
}
