//! Streaming statistics: log-binned histograms with exact mean and max, percentiles.

use serde::{Deserialize, Serialize};

/// Histogram over log10(x) with fixed bins, plus exact count, sum and max.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogHistogram {
    pub log10_min: f64,
    pub log10_max: f64,
    pub counts: Vec<u64>,
    pub n: u64,
    pub sum: f64,
    pub max: f64,
    /// Values below / above the range (counted in n, sum, max).
    pub under: u64,
    pub over: u64,
}

impl LogHistogram {
    pub fn new(log10_min: f64, log10_max: f64, bins: usize) -> Self {
        LogHistogram {
            log10_min,
            log10_max,
            counts: vec![0; bins],
            n: 0,
            sum: 0.0,
            max: 0.0,
            under: 0,
            over: 0,
        }
    }

    #[inline]
    pub fn add(&mut self, x: f64) {
        if x.is_nan() || x <= 0.0 || !x.is_finite() {
            return;
        }
        self.n += 1;
        self.sum += x;
        if x > self.max {
            self.max = x;
        }
        let l = x.log10();
        let nb = self.counts.len();
        let f = (l - self.log10_min) / (self.log10_max - self.log10_min);
        if f < 0.0 {
            self.under += 1;
        } else if f >= 1.0 {
            self.over += 1;
        } else {
            self.counts[((f * nb as f64) as usize).min(nb - 1)] += 1;
        }
    }

    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }

    /// Bin edges (value units).
    pub fn edge(&self, k: usize) -> f64 {
        let nb = self.counts.len() as f64;
        10f64.powf(self.log10_min + (self.log10_max - self.log10_min) * k as f64 / nb)
    }

    /// Percentile q in [0, 1] by geometric interpolation inside the bin.
    pub fn percentile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let target = q * self.n as f64;
        let mut acc = self.under as f64;
        if acc >= target {
            return self.edge(0);
        }
        for (k, &c) in self.counts.iter().enumerate() {
            if c > 0 && acc + c as f64 >= target {
                let f = (target - acc) / c as f64;
                let (a, b) = (self.edge(k).ln(), self.edge(k + 1).ln());
                return (a + f * (b - a)).exp().min(self.max);
            }
            acc += c as f64;
        }
        self.max
    }
}

/// Exact percentile of a sample (linear interpolation between order statistics).
pub fn percentile_exact(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let x = q * (sorted.len() - 1) as f64;
    let i = x.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (x - i as f64) * (sorted[j] - sorted[i])
}

/// mean, p50, p90, p99, max.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

impl Quantiles {
    pub fn of_sample(values: &[f64]) -> Quantiles {
        let mut v: Vec<f64> = values.iter().cloned().filter(|x| x.is_finite()).collect();
        v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        if v.is_empty() {
            return Quantiles::default();
        }
        Quantiles {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            p50: percentile_exact(&v, 0.5),
            p90: percentile_exact(&v, 0.9),
            p99: percentile_exact(&v, 0.99),
            max: *v.last().expect("non-empty"),
        }
    }

    pub fn of_histogram(h: &LogHistogram) -> Quantiles {
        Quantiles {
            mean: h.mean(),
            p50: h.percentile(0.5),
            p90: h.percentile(0.9),
            p99: h.percentile(0.99),
            max: h.max,
        }
    }

    pub fn scaled(self, k: f64) -> Quantiles {
        Quantiles {
            mean: self.mean * k,
            p50: self.p50 * k,
            p90: self.p90 * k,
            p99: self.p99 * k,
            max: self.max * k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_percentiles_close_to_exact() {
        let v: Vec<f64> = (1..=10000).map(|i| i as f64).collect();
        let mut h = LogHistogram::new(0.0, 5.0, 500);
        v.iter().for_each(|&x| h.add(x));
        let q = Quantiles::of_histogram(&h);
        let e = Quantiles::of_sample(&v);
        assert_eq!(q.max, 10000.0);
        assert!((q.mean - e.mean).abs() < 1e-9);
        for (a, b) in [(q.p50, e.p50), (q.p90, e.p90), (q.p99, e.p99)] {
            assert!((a - b).abs() / b < 0.025, "{a} {b}");
        }
    }
}
