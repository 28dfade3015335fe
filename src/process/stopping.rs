//! When a run's statistics are accurate enough: MSER truncation of the start-up
//! transient, then the standard error of every headline statistic from batches of whole
//! vibration cycles, against a relative target, between a floor and a cap in cycles.
//!
//! **Records.** The recorder keeps, per vibration cycle, one fixed-length vector of
//! additive sums (impact count, the sum of peak stresses, the counts above thresholds,
//! the KE sum, histogram bins, per-bin map counts, ...). A statistic is any function of
//! the sums over a set of cycles ([`Statistic`]): a rate, a ratio (mean peak stress =
//! stress sum / count), a quantile read off histogram bins, a coverage time solved from
//! per-bin rates.
//!
//! **Transient** (MSER-5; White 1997, "An effective truncation heuristic for bias
//! reduction in simulation output", Simulation 69(6); White, Cobb & Spratt 2000): the
//! per-cycle series of a statistic is averaged in groups of 5 cycles, and the truncation
//! d (in groups, at most half the series) minimises
//! MSER(d) = sum_{i>d} (y_i - mean_{>d})^2 / (n - d)^2. The run's truncation is the
//! largest over the statistics.
//!
//! **Standard error** (batch means, Schmeiser 1982, "Batch size effects in the analysis
//! of simulation output", Oper. Res. 30(3): 10-30 batches): the cycles after the
//! truncation are cut into `batches` equal batches of whole cycles (a remainder of fewer
//! cycles than a batch is left out at the start, next to the transient). For a
//! statistic that is not a mean of batch values (a ratio, a quantile, a coverage time) the
//! batch-means estimate is the delete-one-batch jackknife of the statistic of the pooled
//! sums (Efron & Stein 1981; for a mean it is exactly the batch-means standard error):
//! SE^2 = (B - 1) / B sum_b (theta_(-b) - mean theta_(-.))^2.
//!
//! **Rule.** Stop at the first check at or after `floor_cycles` where every statistic's
//! SE / |value| <= `target_rel_se`; at `cap_cycles` stop anyway, reason [`StopReason::Cap`].
//! A statistic whose value is 0 or not finite (no impact yet) does not meet the target.

use serde::{Deserialize, Serialize};

/// Vibration cycles per MSER group (MSER-5).
pub const MSER_GROUP_CYCLES: usize = 5;
/// Default relative standard-error target (issue 38: 2 %).
pub const DEFAULT_TARGET_REL_SE: f64 = 0.02;
/// Default number of batches (Schmeiser 1982: 10-30).
pub const DEFAULT_BATCHES: usize = 20;

/// A headline statistic: its name and how it is computed from summed records.
pub struct Statistic<'a> {
    pub name: &'a str,
    pub of: &'a dyn Fn(&[f64]) -> f64,
}

/// The stopping rule's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StopRule {
    /// Target standard error relative to the value.
    pub target_rel_se: f64,
    /// No stop before this many cycles (the transient and a first estimate).
    pub floor_cycles: usize,
    /// Stop at this many cycles whatever the standard errors.
    pub cap_cycles: usize,
    pub batches: usize,
}

impl Default for StopRule {
    fn default() -> Self {
        StopRule {
            target_rel_se: DEFAULT_TARGET_REL_SE,
            floor_cycles: 40,
            cap_cycles: 2000,
            batches: DEFAULT_BATCHES,
        }
    }
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every statistic reached the target.
    Target,
    /// The cap in cycles.
    Cap,
}

/// One statistic at a check.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Achieved {
    pub name: String,
    pub value: f64,
    /// Batch standard error (same unit as the value).
    pub se: f64,
    /// se / |value| (infinite for a zero value).
    pub rel_se: f64,
}

/// The rule's verdict after some cycles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub cycles: usize,
    /// Cycles dropped as the start-up transient (a multiple of [`MSER_GROUP_CYCLES`]).
    pub transient_cycles: usize,
    /// Cycles in each batch.
    pub batch_cycles: usize,
    pub achieved: Vec<Achieved>,
    /// Some once the run should stop.
    pub stop: Option<StopReason>,
}

/// A settings error, naming the field and the allowed range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {value}; allowed: {allowed}")]
pub struct RuleError {
    pub field: &'static str,
    pub value: String,
    pub allowed: &'static str,
}

impl StopRule {
    pub fn validate(&self) -> Result<(), RuleError> {
        let bad = |field, value: String, allowed| {
            Err(RuleError {
                field,
                value,
                allowed,
            })
        };
        if !(self.target_rel_se > 0.0 && self.target_rel_se < 1.0) {
            return bad(
                "--target-rel-se",
                self.target_rel_se.to_string(),
                "a relative standard error in (0, 1)",
            );
        }
        if !(2..=1000).contains(&self.batches) {
            return bad("--batches", self.batches.to_string(), "2..=1000 batches");
        }
        if self.floor_cycles < 2 * MSER_GROUP_CYCLES + self.batches {
            return bad(
                "--floor-cycles",
                self.floor_cycles.to_string(),
                "at least 2 x 5 cycles (the transient check) + one cycle per batch",
            );
        }
        if self.cap_cycles < self.floor_cycles {
            return bad(
                "--cap-cycles",
                self.cap_cycles.to_string(),
                "at least --floor-cycles",
            );
        }
        Ok(())
    }

    /// The verdict on per-cycle `records` (each of one length) for `stats`.
    pub fn check(&self, records: &[Vec<f64>], stats: &[Statistic]) -> Check {
        let n = records.len();
        let width = records.first().map_or(0, Vec::len);
        // The sums are shared by every statistic: grouped once, batched once.
        let groups = group_sums(records, width);
        let transient_cycles = stats
            .iter()
            .map(|s| {
                let y: Vec<f64> = groups.iter().map(|g| (s.of)(g)).collect();
                mser_truncation(&y) * MSER_GROUP_CYCLES
            })
            .max()
            .unwrap_or(0);
        let kept = n - transient_cycles.min(n);
        let batch_cycles = kept / self.batches;
        let jack = (batch_cycles > 0).then(|| {
            let start = n - batch_cycles * self.batches;
            let batches: Vec<Vec<f64>> = (0..self.batches)
                .map(|b| {
                    let lo = start + b * batch_cycles;
                    sum_records(&records[lo..lo + batch_cycles], width)
                })
                .collect();
            Jackknife::new(&batches)
        });
        let mut achieved = Vec::with_capacity(stats.len());
        let mut all_met = jack.is_some();
        for s in stats {
            let (value, se) = jack
                .as_ref()
                .map_or((f64::NAN, f64::INFINITY), |j| j.of(s.of));
            let rel_se = if value.is_finite() && value != 0.0 {
                se / value.abs()
            } else {
                f64::INFINITY
            };
            all_met &= rel_se <= self.target_rel_se;
            achieved.push(Achieved {
                name: s.name.to_string(),
                value,
                se,
                rel_se,
            });
        }
        let stop = if n >= self.floor_cycles && all_met {
            Some(StopReason::Target)
        } else if n >= self.cap_cycles {
            Some(StopReason::Cap)
        } else {
            None
        };
        Check {
            cycles: n,
            transient_cycles,
            batch_cycles,
            achieved,
            stop,
        }
    }
}

/// Element-wise sum of records of length `width`.
fn sum_records(records: &[Vec<f64>], width: usize) -> Vec<f64> {
    let mut acc = vec![0.0; width];
    for r in records {
        for (a, x) in acc.iter_mut().zip(r) {
            *a += x;
        }
    }
    acc
}

/// The summed records of each group of [`MSER_GROUP_CYCLES`] whole cycles (a last,
/// partial group left out).
fn group_sums(records: &[Vec<f64>], width: usize) -> Vec<Vec<f64>> {
    records
        .chunks_exact(MSER_GROUP_CYCLES)
        .map(|g| sum_records(g, width))
        .collect()
}

/// MSER truncation point (in elements of `y`, at most half of them): the d minimising
/// sum_{i>=d} (y_i - mean)^2 / (n - d)^2. Non-finite elements count as the transient
/// (a group with no impact has no mean peak stress).
pub fn mser_truncation(y: &[f64]) -> usize {
    let n = y.len();
    if n < 2 {
        return 0;
    }
    // The last non-finite element bounds the truncation from below.
    let first_ok = y.iter().rposition(|v| !v.is_finite()).map_or(0, |i| i + 1);
    let (mut best, mut best_d) = (f64::INFINITY, first_ok);
    // Suffix sums for O(n).
    let (mut s, mut s2) = (0.0, 0.0);
    let mut score = vec![f64::INFINITY; n];
    for d in (first_ok..n).rev() {
        s += y[d];
        s2 += y[d] * y[d];
        let m = (n - d) as f64;
        let ss = (s2 - s * s / m).max(0.0);
        score[d] = ss / (m * m);
    }
    for (d, v) in score.iter().enumerate().take(n / 2 + 1).skip(first_ok) {
        if *v < best {
            best = *v;
            best_d = d;
        }
    }
    best_d.min(n)
}

/// The pooled sums of the batches and the sums without each batch, computed once for
/// every statistic's delete-one-batch jackknife.
struct Jackknife {
    total: Vec<f64>,
    rests: Vec<Vec<f64>>,
}

impl Jackknife {
    fn new(batches: &[Vec<f64>]) -> Jackknife {
        let total = sum_records(batches, batches[0].len());
        let rests = batches
            .iter()
            .map(|x| total.iter().zip(x).map(|(t, v)| t - v).collect())
            .collect();
        Jackknife { total, rests }
    }

    /// (statistic of the pooled batches, its jackknife SE).
    fn of(&self, f: &dyn Fn(&[f64]) -> f64) -> (f64, f64) {
        let b = self.rests.len();
        let value = f(&self.total);
        let loo: Vec<f64> = self.rests.iter().map(|r| f(r)).collect();
        if loo.iter().any(|v| !v.is_finite()) || !value.is_finite() {
            return (value, f64::INFINITY);
        }
        let m = loo.iter().sum::<f64>() / b as f64;
        let ss: f64 = loo.iter().map(|v| (v - m) * (v - m)).sum();
        (value, ((b - 1) as f64 / b as f64 * ss).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        let u1: f64 = 1.0 - rng.gen::<f64>();
        let u2: f64 = rng.gen::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// AR(1) per-cycle values x_t = mu + phi (x_{t-1} - mu) + e_t, e ~ N(0, s^2): the
    /// mean of n has the asymptotic variance s^2 / (1 - phi)^2 / n (closed form).
    fn ar1(rng: &mut ChaCha8Rng, n: usize, mu: f64, phi: f64, s: f64) -> Vec<Vec<f64>> {
        let mut x = mu;
        (0..n)
            .map(|_| {
                x = mu + phi * (x - mu) + s * normal(rng);
                vec![x, 1.0]
            })
            .collect()
    }

    fn mean_stat(r: &[f64]) -> f64 {
        r[0] / r[1]
    }

    #[test]
    fn batch_se_matches_the_ar1_closed_form_and_covers() {
        let (mu, phi, s, n) = (10.0, 0.6, 1.0, 4000);
        let truth_se = s / (1.0 - phi) / (n as f64).sqrt();
        let rule = StopRule {
            floor_cycles: 100,
            cap_cycles: n,
            ..Default::default()
        };
        let stats = [Statistic {
            name: "mean",
            of: &mean_stat,
        }];
        let (mut inside, mut ratios) = (0, vec![]);
        let reps = 200;
        for rep in 0..reps {
            let mut rng = ChaCha8Rng::seed_from_u64(rep);
            let c = rule.check(&ar1(&mut rng, n, mu, phi, s), &stats);
            let a = &c.achieved[0];
            ratios.push(a.se / truth_se);
            // t(19) at 0.975.
            inside += usize::from((a.value - mu).abs() <= 2.093 * a.se);
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios[reps as usize / 2];
        // 20 batches of ~200 cycles (autocorrelation time 4 cycles): the estimate is
        // unbiased to ~2 %, its median within 10 % of the closed form.
        assert!((0.9..1.1).contains(&median), "median SE ratio {median}");
        // 95 % t intervals: binomial sd over 200 reps 1.5 %.
        let cov = inside as f64 / reps as f64;
        assert!((0.91..=0.99).contains(&cov), "coverage {cov}");
    }

    #[test]
    fn mser_drops_an_exponential_start_up() {
        // y_t = 1 + 5 exp(-t / 30) + N(0, 0.1^2) over 2000 cycles: the start-up falls
        // below the noise's group sd (0.045) after ~30 ln(5 / 0.045) = 141 cycles.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let records: Vec<Vec<f64>> = (0..2000)
            .map(|t| {
                vec![
                    1.0 + 5.0 * (-(t as f64) / 30.0).exp() + 0.1 * normal(&mut rng),
                    1.0,
                ]
            })
            .collect();
        let y: Vec<f64> = group_sums(&records, 2)
            .iter()
            .map(|g| mean_stat(g))
            .collect();
        let d = mser_truncation(&y) * MSER_GROUP_CYCLES;
        assert!((60..=400).contains(&d), "truncated {d} cycles");
        let kept: f64 = records[d..].iter().map(|r| r[0]).sum::<f64>() / (2000 - d) as f64;
        let all: f64 = records.iter().map(|r| r[0]).sum::<f64>() / 2000.0;
        assert!((kept - 1.0).abs() < 0.01, "truncated mean {kept}");
        assert!(
            (all - 1.0).abs() > 0.05,
            "untruncated mean {all} (the test needs a bias)"
        );
        // A stationary series is not truncated by much.
        let flat: Vec<f64> = (0..400).map(|_| normal(&mut rng)).collect();
        assert!(mser_truncation(&flat) < 100, "{}", mser_truncation(&flat));
    }

    #[test]
    fn the_rule_stops_at_the_target_not_before_the_floor_and_at_the_cap() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let records = ar1(&mut rng, 3000, 10.0, 0.3, 1.0);
        let stats = [Statistic {
            name: "mean",
            of: &mean_stat,
        }];
        // Relative SE of the mean after n cycles ~ 1 / 0.7 / 10 / sqrt(n): 2 % at ~50.
        let rule = StopRule {
            target_rel_se: 0.02,
            floor_cycles: 200,
            cap_cycles: 2000,
            batches: 20,
        };
        rule.validate().unwrap();
        assert_eq!(rule.check(&records[..150], &stats).stop, None);
        let c = rule.check(&records[..200], &stats);
        assert_eq!(c.stop, Some(StopReason::Target), "{c:?}");
        assert!(c.achieved[0].rel_se <= 0.02);
        let strict = StopRule {
            target_rel_se: 1e-4,
            ..rule
        };
        assert_eq!(strict.check(&records[..1999], &stats).stop, None);
        assert_eq!(
            strict.check(&records[..2000], &stats).stop,
            Some(StopReason::Cap)
        );
        // A statistic that is 0 (no impact above a threshold yet) never meets the target.
        let zero = [Statistic {
            name: "zero",
            of: &|_r: &[f64]| 0.0,
        }];
        assert_eq!(rule.check(&records[..400], &zero).stop, None);
    }

    #[test]
    fn jackknife_of_a_ratio_matches_the_delta_method() {
        // Per cycle: count ~ Poisson-like, stress sum = count x mean + noise; the ratio
        // estimator's SE by the delta method from independent batches.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let records: Vec<Vec<f64>> = (0..2000)
            .map(|_| {
                let n = (50.0 + 7.0 * normal(&mut rng)).round().max(1.0);
                let s: f64 = (0..n as usize)
                    .map(|_| 1000.0 + 300.0 * normal(&mut rng))
                    .sum();
                vec![s, n]
            })
            .collect();
        let rule = StopRule {
            floor_cycles: 100,
            cap_cycles: 2000,
            batches: 20,
            ..Default::default()
        };
        let c = rule.check(
            &records,
            &[Statistic {
                name: "ratio",
                of: &mean_stat,
            }],
        );
        // i.i.d. impacts: SE of the mean stress = 300 / sqrt(total impacts).
        let total: f64 = records.iter().map(|r| r[1]).sum();
        let delta = 300.0 / total.sqrt();
        let r = c.achieved[0].se / delta;
        // 20 batches: the SE estimate has a relative sd ~ 1 / sqrt(2 x 19) = 16 %.
        assert!((0.65..1.35).contains(&r), "jackknife / delta {r}");
    }

    #[test]
    fn bad_settings_name_the_field() {
        let ok = StopRule::default();
        ok.validate().unwrap();
        for (r, field) in [
            (
                StopRule {
                    target_rel_se: 0.0,
                    ..ok
                },
                "--target-rel-se",
            ),
            (
                StopRule {
                    target_rel_se: f64::NAN,
                    ..ok
                },
                "--target-rel-se",
            ),
            (StopRule { batches: 1, ..ok }, "--batches"),
            (
                StopRule {
                    floor_cycles: 5,
                    ..ok
                },
                "--floor-cycles",
            ),
            (
                StopRule {
                    cap_cycles: 10,
                    ..ok
                },
                "--cap-cycles",
            ),
        ] {
            let e = r.validate().unwrap_err();
            assert_eq!(e.field, field);
            assert!(e.to_string().contains("allowed"), "{e}");
        }
    }
}
