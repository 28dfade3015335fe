//! End-to-end throughput (particle-steps per second) of the paper's case: balls in the
//! vibrating closed cylinder, as `bic bench` reports it. Timing lives here, not in tests.

use crate::dem::{LawConfig, LawKind};
use crate::process::condition::{Amount, Condition};
use crate::process::protocol::{Phase, ProcessRun, Protocol};
use serde::Serialize;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    pub law: String,
    pub d_mm: f64,
    pub balls: usize,
    pub dt_s: f64,
    pub steps_per_repeat: u64,
    pub repeats: usize,
    pub threads: usize,
    /// Particle-steps per second of each repeat, and their median.
    pub particle_steps_per_s: Vec<f64>,
    pub median_particle_steps_per_s: f64,
    pub simulated_s_per_wall_s: f64,
    /// One more block of `steps` with World::step alone (no recording).
    pub engine_only_particle_steps_per_s: f64,
}

/// Settle briefly (0.05 s cap), vibrate for `warmup` steps, then time `repeats` blocks of
/// `steps` steps of the vibrating chamber.
pub fn throughput(
    d_m: f64,
    balls: usize,
    law: LawKind,
    dt_s: Option<f64>,
    steps: u64,
    repeats: usize,
    warmup: u64,
) -> Result<BenchResult, String> {
    let c = Condition::paper(d_m, Amount::Balls(balls)).map_err(|e| e.to_string())?;
    let mut p = Protocol::new(LawConfig::new(law));
    p.settle_max_s = 0.05;
    p.vibration_s = 1e9;
    p.window_s = 1.0;
    p.dt_s = dt_s;
    let mut run = ProcessRun::new(c, p)?;
    let stop = AtomicBool::new(false);
    while run.phase == Phase::Settle {
        run.advance(10_000, &stop)?;
    }
    run.advance(warmup, &stop)?;
    let mut rates = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        run.advance(steps, &stop)?;
        rates.push(steps as f64 * balls as f64 / t.elapsed().as_secs_f64());
    }
    if std::env::var_os("BIC_BENCH_DEBUG").is_some() {
        let w = &run.world;
        let touching = w.pairs.touching.iter().filter(|&&t| t).count();
        let wall = w.walls_state.overlap.iter().filter(|&&o| o > 0.0).count();
        eprintln!(
            "pairs in list {}, touching {touching}, wall contacts {wall}, list builds {}",
            w.neighbors.len(),
            w.neighbors.builds
        );
    }
    // The engine alone (no recording, no protocol bookkeeping), same state.
    let t = Instant::now();
    for _ in 0..steps {
        run.world.step().map_err(|e| e.to_string())?;
    }
    let engine_only = steps as f64 * balls as f64 / t.elapsed().as_secs_f64();
    let mut sorted = rates.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).expect("finite rates"));
    let median = sorted[sorted.len() / 2];
    Ok(BenchResult {
        law: law.name().into(),
        d_mm: d_m * 1e3,
        balls,
        dt_s: run.world.config.dt_s,
        steps_per_repeat: steps,
        repeats: rates.len(),
        threads: rayon::current_num_threads(),
        median_particle_steps_per_s: median,
        simulated_s_per_wall_s: median / balls as f64 * run.world.config.dt_s,
        particle_steps_per_s: rates,
        engine_only_particle_steps_per_s: engine_only,
    })
}
