//! Streaming statistics: log-binned histograms with exact mean and max, percentiles; and
//! the mean, sample sd and median of a slice, the crate's one copy of each.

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
    /// The binning (the values at which the bin changes, found once from the log10 rule
    /// itself), shared per process.
    #[serde(skip)]
    binning: BinningCache,
}

/// The binning of one (log10_min, log10_max, bins), shared by every histogram with those:
/// `ext[c]` = the smallest positive f64 whose [`LogHistogram::code`] is >= c (c = 1 is the
/// lowest bin's start, c = bins + 1 the overflow's), `ext[0]` = -inf, `ext[bins + 2]` =
/// inf; `slice[s - slice_lo]` = the code at the start of slice s, the floats whose bits
/// shifted right by [`SLICE_SHIFT`] equal s. A slice (1/128 of an octave, 0.0024 of a
/// decade) is narrower than a bin for up to 425 bins a decade (the recorder's: 70), so it
/// holds at most one threshold: the code is its slice's or one more, found with one
/// comparison (a loop after it keeps finer binnings exact). Why: the recorder adds three
/// samples per touching wall contact and step, and the log10 guess with its correction
/// search cost 8.4 ns an add, ~60 % of the recorder's time (docs/performance.md).
#[derive(Debug)]
struct Binning {
    ext: Vec<f64>,
    slice: Vec<u16>,
    slice_lo: u64,
    /// Every slice holds at most one threshold (checked when built): one comparison is
    /// exact, and the guard loop (a second dependent load) is skipped.
    one_step: bool,
}

/// Bits of a positive f64 kept for its slice: sign, exponent and 7 bits of mantissa.
const SLICE_SHIFT: u32 = 45;

/// A transient cache of the histogram's [`Binning`]: equal whatever it holds, not
/// serialized.
#[derive(Clone, Debug, Default)]
struct BinningCache(Option<std::sync::Arc<Binning>>);

impl PartialEq for BinningCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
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
            binning: BinningCache::default(),
        }
    }

    /// Where the log10 rule puts x > 0: 0 under the range, 1 + k for bin k, bins + 1
    /// over it. Non-decreasing in x (log10 and the rounding of - / * are monotone).
    fn code(&self, x: f64) -> usize {
        let nb = self.counts.len();
        let f = (x.log10() - self.log10_min) / (self.log10_max - self.log10_min);
        if f < 0.0 {
            0
        } else if f >= 1.0 {
            nb + 1
        } else {
            1 + ((f * nb as f64) as usize).min(nb - 1)
        }
    }

    /// The thresholds of a [`Binning`] (`ext` without its padding), by bisection over
    /// the bit patterns of the positive floats (ordered as integers): 62 log10 per
    /// threshold, once per binning.
    fn find_thresholds(&self) -> Vec<f64> {
        let (lo0, hi0) = (f64::MIN_POSITIVE.to_bits(), f64::MAX.to_bits());
        (1..=self.counts.len() + 1)
            .map(|j| {
                let (mut lo, mut hi) = (lo0, hi0);
                if self.code(f64::from_bits(lo)) >= j {
                    return f64::from_bits(lo);
                }
                while hi - lo > 1 {
                    let mid = lo + (hi - lo) / 2;
                    if self.code(f64::from_bits(mid)) >= j {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                f64::from_bits(hi)
            })
            .collect()
    }

    /// This histogram's [`Binning`], built once per process for each (range, bins).
    fn shared_binning(&self) -> std::sync::Arc<Binning> {
        use std::sync::{Arc, Mutex, OnceLock};
        type Key = (u64, u64, usize);
        type Cache = Mutex<Vec<(Key, Arc<Binning>)>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let key = (
            self.log10_min.to_bits(),
            self.log10_max.to_bits(),
            self.counts.len(),
        );
        let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
        if let Some((_, b)) = cache
            .lock()
            .expect("binning")
            .iter()
            .find(|(k, _)| *k == key)
        {
            return b.clone();
        }
        let t = self.find_thresholds();
        assert!(t.len() < u16::MAX as usize, "too many bins for a u16 code");
        let mut ext = Vec::with_capacity(t.len() + 2);
        ext.push(f64::NEG_INFINITY);
        ext.extend(&t);
        ext.push(f64::INFINITY);
        let slice_lo = t[0].to_bits() >> SLICE_SHIFT;
        let slice_hi = t[t.len() - 1].to_bits() >> SLICE_SHIFT;
        let slice: Vec<u16> = (slice_lo..=slice_hi)
            .map(|s| self.code(f64::from_bits(s << SLICE_SHIFT).max(f64::MIN_POSITIVE)) as u16)
            .collect();
        // The last float of each slice at most one code above the slice's start.
        let one_step = (slice_lo..=slice_hi).zip(&slice).all(|(s, &c)| {
            self.code(f64::from_bits(((s + 1) << SLICE_SHIFT) - 1)) <= c as usize + 1
        });
        let b = Arc::new(Binning {
            ext,
            slice,
            slice_lo,
            one_step,
        });
        cache.lock().expect("binning").push((key, b.clone()));
        b
    }

    /// [`LogHistogram::code`] without a log10, from the float's slice and one comparison
    /// ([`Binning`]); x > 0 and finite.
    #[inline]
    fn code_fast(&mut self, x: f64) -> usize {
        if self.binning.0.is_none() {
            self.binning = BinningCache(Some(self.shared_binning()));
        }
        let b = self.binning.0.as_deref().expect("just set");
        let s = (x.to_bits() >> SLICE_SHIFT).wrapping_sub(b.slice_lo) as usize;
        match b.slice.get(s) {
            Some(&c) => {
                let mut c = c as usize;
                c += (x >= b.ext[c + 1]) as usize;
                if !b.one_step {
                    while x >= b.ext[c + 1] {
                        c += 1;
                    }
                }
                c
            }
            // Below the lowest threshold's slice (wrapped) or above the highest's.
            None if x < b.ext[1] => 0,
            None => self.counts.len() + 1,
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
        let nb = self.counts.len();
        match self.code_fast(x) {
            0 => self.under += 1,
            c if c > nb => self.over += 1,
            c => self.counts[c - 1] += 1,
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
            mean: mean(&v),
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

/// Mean of a slice (NaN for an empty slice).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation (n - 1 denominator; 0 for fewer than two values).
pub fn sample_sd(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// The middle value, the upper of the two middle ones for an even count (a value of the
/// sample: the medians of timings and spreads need no interpolation). Panics when empty.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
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

    /// The slice lookup bins every value exactly as the log10 rule does: at each
    /// threshold and one ulp below it, and over 200,000 values spread log-uniformly across
    /// and beyond the range (1e3 .. 1e16 Pa for the recorder's), subnormals and extremes
    /// included; for the recorder's binning, a coarse one and one finer than a slice
    /// (1,000 bins a decade: the loop after the comparison).
    #[test]
    fn threshold_binning_equals_the_log10_rule() {
        for (lo, hi, bins) in [(6.0, 13.0, 490), (-3.0, 3.0, 12), (2.0, 3.0, 1000)] {
            let mut h = LogHistogram::new(lo, hi, bins);
            // One comparison suffices below 425 bins a decade (the guard loop is off).
            assert_eq!(h.shared_binning().one_step, bins as f64 / (hi - lo) < 425.0);
            let t = h.find_thresholds();
            assert_eq!(t.len(), bins + 1);
            assert!(t.windows(2).all(|w| w[0] < w[1]));
            let mut xs: Vec<f64> = t
                .iter()
                .flat_map(|&x| [x, f64::from_bits(x.to_bits() - 1)])
                .collect();
            let mut u = 0x9e3779b97f4a7c15u64;
            let span = hi - lo + 6.0;
            for _ in 0..200_000 {
                u ^= u << 13;
                u ^= u >> 7;
                u ^= u << 17;
                let f = (u >> 11) as f64 / (1u64 << 53) as f64;
                xs.push(10f64.powf(lo - 3.0 + span * f));
            }
            xs.extend([f64::MIN_POSITIVE, 1e-310, f64::MAX, 1e6, 1e13]);
            for &x in &xs {
                assert_eq!(h.code_fast(x), h.code(x), "x = {x:e}, {bins} bins");
            }
        }
    }
}
