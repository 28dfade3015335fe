use super::*;
use crate::adhesion::gp::Gp;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A hidden response over the scaled design plane, not the illustrative law: a ridge
/// rising with u and a bump at (0.62, 0.35) (maximum 17.3 near it).
fn hidden(x: [f64; 2]) -> f64 {
    10.0 + 2.0 * x[0] + 6.0 * (-((x[0] - 0.62).powi(2) / 0.08 + (x[1] - 0.35).powi(2) / 0.12)).exp()
}

const NOISE_SD: f64 = 0.3;

fn candidates() -> Vec<[f64; 2]> {
    let n = 41;
    let mut out = Vec::new();
    for i in 0..n {
        for j in 0..n {
            out.push([i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64]);
        }
    }
    out
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap()
}

/// The GP's recommended optimum over the candidates: (its point, the true value there).
fn recommended(x: &[[f64; 2]], y: &[f64], cand: &[[f64; 2]]) -> [f64; 2] {
    let gp = Gp::fit(x.to_vec(), y.to_vec(), vec![NOISE_SD * NOISE_SD; x.len()]).unwrap();
    let post = gp.posterior().unwrap();
    let means: Vec<f64> = cand.iter().map(|c| post.predict(*c).0).collect();
    cand[argmax(&means)]
}

fn observe(rng: &mut ChaCha8Rng, x: [f64; 2]) -> f64 {
    let z: f64 = (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0;
    hidden(x) + NOISE_SD * z
}

/// 9 starting points, then 4 rounds of 4 suggestions by EI with the greedy batch; or 25
/// points of a 5 x 5 grid. Returns (distance of the recommended optimum from the true
/// one, regret in the response).
fn run(seed: u64, adaptive: bool) -> (f64, f64) {
    let cand = candidates();
    let truth: Vec<f64> = cand.iter().map(|c| hidden(*c)).collect();
    let opt = cand[argmax(&truth)];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let grid = |n: usize| -> Vec<[f64; 2]> {
        let t = |i: usize| 0.1 + 0.8 * i as f64 / (n - 1) as f64;
        (0..n)
            .flat_map(|i| (0..n).map(move |j| [t(i), t(j)]))
            .collect()
    };
    let mut x = if adaptive { grid(3) } else { grid(5) };
    let mut y: Vec<f64> = x.iter().map(|p| observe(&mut rng, *p)).collect();
    if adaptive {
        for _ in 0..4 {
            let gp = Gp::fit(x.clone(), y.clone(), vec![NOISE_SD * NOISE_SD; x.len()]).unwrap();
            let post = gp.posterior().unwrap();
            let pred: Vec<(f64, f64)> = cand.iter().map(|c| post.predict(*c)).collect();
            let best = x
                .iter()
                .map(|p| post.predict(*p).0)
                .fold(f64::NEG_INFINITY, f64::max);
            let scores: Vec<f64> = pred
                .iter()
                .map(|(m, v)| expected_improvement(*m, v.sqrt(), best))
                .collect();
            for i in greedy_batch(&cand, &scores, &x, 4, MIN_SEPARATION) {
                x.push(cand[i]);
                y.push(observe(&mut rng, cand[i]));
            }
        }
    }
    assert_eq!(x.len(), 25);
    let r = recommended(&x, &y, &cand);
    let d = ((r[0] - opt[0]).powi(2) + (r[1] - opt[1]).powi(2)).sqrt();
    (d, hidden(opt) - hidden(r))
}

/// Suggest's loop on a hidden closed-form law: from a 3 x 3 start, 4 rounds of 4
/// expected-improvement picks (25 points in all) put the recommended optimum within
/// 0.05 of the true one (scaled plane; median over 12 noise seeds) and beat a 5 x 5 grid
/// of the same size in mean distance and mean regret. Measured: docs/surrogate.md §2.
#[test]
fn suggestions_find_a_hidden_optimum_better_than_a_grid() {
    let seeds = 0..12u64;
    let a: Vec<(f64, f64)> = seeds.clone().map(|s| run(s, true)).collect();
    let g: Vec<(f64, f64)> = seeds.map(|s| run(s, false)).collect();
    let med = |v: &[(f64, f64)]| {
        let mut d: Vec<f64> = v.iter().map(|x| x.0).collect();
        d.sort_by(f64::total_cmp);
        0.5 * (d[d.len() / 2 - 1] + d[d.len() / 2])
    };
    let mean = |v: &[(f64, f64)], k: usize| {
        v.iter()
            .map(|x| if k == 0 { x.0 } else { x.1 })
            .sum::<f64>()
            / v.len() as f64
    };
    eprintln!(
        "adaptive: median distance {:.4}, mean {:.4}, mean regret {:.4}; grid: median {:.4}, mean {:.4}, mean regret {:.4}",
        med(&a), mean(&a, 0), mean(&a, 1), med(&g), mean(&g, 0), mean(&g, 1)
    );
    assert!(med(&a) <= 0.05, "median distance {}", med(&a));
    assert!(
        mean(&a, 0) < mean(&g, 0),
        "distance: adaptive {} vs grid {}",
        mean(&a, 0),
        mean(&g, 0)
    );
    assert!(
        mean(&a, 1) < mean(&g, 1),
        "regret: adaptive {} vs grid {}",
        mean(&a, 1),
        mean(&g, 1)
    );
}

#[test]
fn greedy_batch_keeps_its_distance() {
    let pts: Vec<[f64; 2]> = (0..10).map(|i| [i as f64 * 0.03, 0.0]).collect();
    let scores: Vec<f64> = (0..10).map(|i| 10.0 - i as f64).collect();
    let picks = greedy_batch(&pts, &scores, &[[0.27, 0.0]], 3, 0.1);
    assert_eq!(picks, vec![0, 4]);
}

#[test]
fn expected_improvement_matches_its_closed_form() {
    // At mu = best: sd * phi(0) = sd / sqrt(2 pi).
    let ei = expected_improvement(3.0, 2.0, 3.0);
    assert!((ei - 2.0 / (2.0 * std::f64::consts::PI).sqrt()).abs() < 1e-12);
    assert_eq!(expected_improvement(5.0, 0.0, 3.0), 2.0);
    assert!(expected_improvement(0.0, 1.0, 10.0) < 1e-20);
}

#[test]
fn i_optimal_picks_the_far_end_of_a_line() {
    // y = b0 + b1 z, trials at z = -1, 0, 1: the most informative new point for the
    // region z in [-2, 2] is at an end.
    let rows = [[1.0, -1.0], [1.0, 0.0], [1.0, 1.0]];
    let mut m = [[0.0; 2]; 2];
    for r in rows {
        for i in 0..2 {
            for j in 0..2 {
                m[i][j] += r[i] * r[j];
            }
        }
    }
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let inv = vec![
        vec![m[1][1] / det, -m[0][1] / det],
        vec![-m[1][0] / det, m[0][0] / det],
    ];
    let cand: Vec<Vec<f64>> = (-4..=4).map(|i| vec![1.0, i as f64 * 0.5]).collect();
    let picks = i_optimal(&inv, &cand, &cand, 1);
    assert!(picks[0].0 == 0 || picks[0].0 == 8, "{picks:?}");
    assert!(picks[0].1 > 0.0);
}

/// The CSV `suggest --out` writes is a conditions file the sweep reads as is, with the
/// reason kept and one row per seed.
#[test]
fn suggestions_csv_is_a_sweep_conditions_file() {
    let s = vec![Suggestion {
        d_mm: 5.0,
        balls: 222,
        ff: 0.33,
        score: 0.1,
        reason: "expected improvement 0.1 MPa, \"quoted\", with commas".into(),
    }];
    let text = conditions_csv(&s, 3, "suggest_dem", "a comment\nover two lines");
    let rows = crate::process::conditions_csv::parse_conditions(text.as_bytes(), "s.csv").unwrap();
    assert_eq!(rows.len(), 3);
    assert_eq!(rows[2].seed, Some(3));
    assert_eq!(rows[0].balls, Some(222));
    assert!(rows[0].reason.as_deref().unwrap().contains("with commas"));
}
