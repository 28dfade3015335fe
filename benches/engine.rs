//! Criterion benchmarks: the contact force kernel, one whole time step of the paper's
//! case (125 balls of 5 mm in the vibrating cylinder), the decision layer (`predict`
//! and `recommend` on the shipped models, targets predict < 50 ms, recommend < 1 s, suggest < 10 s, model loading included),
//! and the recorder's per-sample costs (cube roots in lanes, histogram samples).

use bic::dem::law::{ContactInput, ContactLaw, LawConfig, LawKind};
use bic::dem::material::Material;
use bic::dem::Vec3;
use bic::process::condition::{Amount, Condition};
use bic::process::protocol::{Phase, ProcessRun, Protocol};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::sync::atomic::AtomicBool;

fn force_kernel(c: &mut Criterion) {
    let m = Material::zro2();
    for law in [LawKind::Hertz, LawKind::Linear] {
        let l = ContactLaw::new(&LawConfig::new(law), &m, &m, false).unwrap();
        let input = ContactInput {
            delta: 1e-5,
            r_eff: 1.25e-3,
            r_linear: 1.25e-3,
            m_eff: 2e-4,
            n: Vec3::new(0.0, 0.0, 1.0),
            vn: -3.0,
            vt: Vec3::new(0.5, 0.2, 0.0),
            dt: 1e-7,
        };
        c.bench_function(&format!("contact_force_{}", law.name()), |b| {
            let mut h = Vec3::zeros();
            b.iter(|| {
                let o = l.force(black_box(&input), &mut h);
                black_box(o.fn_n)
            })
        });
    }
}

fn whole_step(c: &mut Criterion) {
    for law in [LawKind::Hertz, LawKind::Linear] {
        let cond = Condition::paper(0.005, Amount::Balls(125)).unwrap();
        let mut p = Protocol::new(LawConfig::new(law));
        p.settle_max_s = 0.05;
        p.vibration_s = 1e9;
        let mut run = ProcessRun::new(cond, p).unwrap();
        let stop = AtomicBool::new(false);
        while run.phase == Phase::Settle {
            run.advance(10_000, &stop).unwrap();
        }
        run.advance(20_000, &stop).unwrap();
        c.bench_function(&format!("step_125_balls_{}", law.name()), |b| {
            b.iter(|| {
                run.world.step().unwrap();
            })
        });
    }
}

fn decision(c: &mut Criterion) {
    use bic::adhesion::{load_models, predict, recommend, RecommendOptions};
    c.bench_function("predict_d5_ff019_with_loading", |b| {
        b.iter(|| {
            let (m, s, _) = load_models(None).unwrap();
            let cond = Condition::paper(0.005, Amount::FillFraction(0.19)).unwrap();
            black_box(predict(&cond, &m, &s.index().unwrap()).unwrap())
        })
    });
    c.bench_function("recommend_default_sizes_with_loading", |b| {
        b.iter(|| {
            let (m, s, _) = load_models(None).unwrap();
            let r = recommend(&m, &s.index().unwrap(), &RecommendOptions::default()).unwrap();
            black_box(r.evaluated)
        })
    });
    // Target < 10 s: every evaluated condition predicted, EI and the greedy batch.
    let mut g = c.benchmark_group("suggest");
    g.sample_size(10);
    g.bench_function("suggest_dem_k4_with_loading", |b| {
        b.iter(|| {
            let (m, s, _) = load_models(None).unwrap();
            let ix = s.index().unwrap();
            black_box(
                bic::adhesion::suggest::suggest_dem(&m, &ix, &RecommendOptions::default(), 4)
                    .unwrap(),
            )
        })
    });
    g.finish();
}

/// The recorder's per-sample costs: one step's 13 force-based cube roots (lanes, the
/// bits of `f64::cbrt`) and 39 histogram samples of resting-contact stresses.
fn recorder(c: &mut Criterion) {
    let roots: Vec<f64> = (0..13).map(|k| 1e-13 * (1.0 + 0.07 * k as f64)).collect();
    c.bench_function("cbrt_13_in_lanes", |b| {
        let mut x = roots.clone();
        b.iter(|| {
            x.copy_from_slice(&roots);
            bic::process::cbrt::cbrt_in_place(black_box(&mut x));
            black_box(&x);
        })
    });
    c.bench_function("cbrt_13_scalar", |b| {
        let mut x = roots.clone();
        b.iter(|| {
            x.copy_from_slice(&roots);
            for v in black_box(&mut x).iter_mut() {
                *v = v.cbrt();
            }
            black_box(&x);
        })
    });
    let stresses: Vec<f64> = (0..39).map(|k| 3e8 * (1.0 + 0.05 * k as f64)).collect();
    c.bench_function("histogram_39_samples", |b| {
        let mut h = bic::process::stats::LogHistogram::new(6.0, 13.0, 490);
        b.iter(|| {
            for &s in black_box(&stresses) {
                h.add(s);
            }
        })
    });
}

criterion_group!(benches, force_kernel, whole_step, decision, recorder);
criterion_main!(benches);
