//! End-to-end throughput (particle-steps per second) of the paper's case: balls in the
//! vibrating closed cylinder, as `bic bench` reports it. Timing lives here, not in tests.
//!
//! The timed window is the process's steady state, not its start: the balls settle by the
//! protocol's criterion (untimed, optionally at a coarser step), the chamber vibrates for
//! one untimed block, then `repeats` blocks of whole (or fixed fractions of) vibration
//! cycles are timed. bench/liggghts/run.sh gives LIGGGHTS the same settling time, warm-up
//! and blocks.

use crate::dem::world::StageTimes;
use crate::dem::{LawConfig, LawKind};
use crate::process::condition::{Amount, Condition};
use crate::process::protocol::{Checkpoint, Phase, ProcessRun, Protocol};
use crate::process::stats::median;
use crate::process::sweep::{self, Outcome};
use crate::process::Error;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What is timed.
#[derive(Clone, Debug)]
pub struct BenchWindow {
    /// Time step (s); `None`: the law's default.
    pub dt_s: Option<f64>,
    /// Steps per contact (sets dt from the contact duration, as `simulate`); `None`: the
    /// law's default. Not with `dt_s`.
    pub steps_per_contact: Option<f64>,
    /// Verlet skin of the timed blocks as a fraction of d; `None`: the protocol's
    /// (`neighbors::skin_for`).
    pub skin_d: Option<f64>,
    /// Steps per block; `None`: `block_cycles` vibration cycles.
    pub steps: Option<u64>,
    pub block_cycles: f64,
    pub repeats: usize,
    /// Settling runs at dt x this factor (untimed; 1 = the timed dt); `None`: at the
    /// protocol's settling step (`settle_steps_per_contact`).
    pub settle_dt_factor: Option<f64>,
    /// Cap on the settling time (s); `None`: the protocol's (1 s).
    pub settle_max_s: Option<f64>,
    /// Instead of one rayon pool: time each block under each of these thread counts, from
    /// the same state (the same work; the states after it must agree bit for bit), e.g.
    /// [1, 2] for the parallel speed-up.
    pub thread_counts: Vec<usize>,
    /// Run the serial code path whatever the ball count (the parallel one is chosen from
    /// 2,000 balls): the best single-thread reference for a large system.
    pub serial_path: bool,
    /// After each block: this many independent single-thread copies of the next block at
    /// once, against one alone (what the machine's cores give to independent work).
    pub copies: usize,
    /// With `thread_counts`: time each count above 1 a second time on rayon's shared pool
    /// (work stealing, as a sweep runs a large row) besides the team of dedicated threads.
    pub compare_shared: bool,
    /// Start from this run directory's checkpoint (a `bic simulate` / `bic sweep` row,
    /// interrupted while vibrating) instead of settling a new bed: its balls, law, dt and
    /// state, e.g. a bed deep in the vibration, in flight and mixed, where the start of
    /// the vibration (a resting bed) is not representative.
    pub from_run: Option<std::path::PathBuf>,
    /// Write the state the timed blocks start from as a run directory (its checkpoint),
    /// for later benches to start from with `from_run`: the same state again, without
    /// settling a new bed.
    pub save_state: Option<std::path::PathBuf>,
}

impl BenchWindow {
    /// The law's block ([`ContactModel::bench_block_cycles`](crate::dem::law::ContactModel::bench_block_cycles)):
    /// Hertz one whole cycle (0.05 s, 109,548 steps at 5 mm), linear (dt 40x smaller)
    /// 1/20 cycle. All settle as the protocol does.
    pub fn default_for(law: LawKind) -> Self {
        let block_cycles = law.model().bench_block_cycles();
        BenchWindow {
            dt_s: None,
            steps_per_contact: None,
            skin_d: None,
            steps: None,
            block_cycles,
            repeats: 5,
            settle_dt_factor: None,
            settle_max_s: None,
            thread_counts: Vec::new(),
            serial_path: false,
            copies: 0,
            compare_shared: false,
            from_run: None,
            save_state: None,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    pub law: String,
    pub d_mm: f64,
    pub balls: usize,
    pub dt_s: f64,
    /// Verlet skin of the timed blocks (m) and their list builds per simulated second.
    pub skin_m: f64,
    pub list_builds_per_simulated_s: f64,
    /// Settling: simulated time (protocol's criterion) and its time step.
    pub settle_s: f64,
    pub settle_dt_s: f64,
    /// Settling's wall time and particle-steps per second (0 with `from_run`): the
    /// protocol's settling, timed whole (one run, not a median).
    pub settle_wall_s: f64,
    pub settle_particle_steps_per_s: f64,
    /// Untimed vibration steps before the first timed block (one block).
    pub warmup_steps: u64,
    /// Simulated time at the first timed block (s); with `from_run`, settling ended at
    /// `settle_s` in that run.
    pub timed_from_s: f64,
    pub steps_per_repeat: u64,
    pub block_cycles: f64,
    pub repeats: usize,
    pub threads: usize,
    /// Particle-steps per second of each repeat, and their median.
    pub particle_steps_per_s: Vec<f64>,
    pub median_particle_steps_per_s: f64,
    pub simulated_s_per_wall_s: f64,
    /// One more block of `steps` with World::step alone (no recording).
    pub engine_only_particle_steps_per_s: f64,
    /// The serial code path was forced (`--serial-path`).
    pub serial_path: bool,
    /// Peak resident memory of the process (kB, Linux VmHWM; 0 where unknown).
    pub peak_rss_kb: u64,
    /// With `thread_counts`: per thread count, the blocks' rates and their median.
    pub by_threads: Vec<ThreadBlocks>,
    /// `copies` blocks (empty unless asked for).
    pub copies: Vec<CopiesBlock>,
    /// Median over `copies` of (sum of the copies' rates) / (rate alone).
    pub copies_throughput_factor: Option<f64>,
}

/// One block run alone on one thread, then by `n` single-thread copies at once (same
/// state, same steps).
#[derive(Clone, Debug, Serialize)]
pub struct CopiesBlock {
    pub alone_particle_steps_per_s: f64,
    pub each_particle_steps_per_s: Vec<f64>,
    /// Sum of the copies' rates over the rate alone (n for cores that do not slow each
    /// other down).
    pub throughput_factor: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ThreadBlocks {
    pub threads: usize,
    /// Run on rayon's shared pool (work stealing) instead of a team of dedicated threads.
    pub shared: bool,
    pub particle_steps_per_s: Vec<f64>,
    pub median_particle_steps_per_s: f64,
    /// Median over blocks of this rate / the first thread count's rate on the same block
    /// (paired: the same state and steps, so a drift of the machine's speed cancels).
    pub median_speedup_vs_first: f64,
    /// Per block: the team's median phase hand-off latency, ns (0 without a team): how
    /// far apart the host had placed the cores (`dem::team::Handoffs`).
    pub handoff_median_ns: Vec<f64>,
}

/// Peak resident set size of this process in kB (Linux `/proc/self/status` VmHWM).
/// Bits of the dynamic state (positions, velocities, spins, pair histories).
fn state_bits(r: &ProcessRun) -> Vec<u64> {
    let p = r.world.particles();
    let v3 = |v: &[crate::dem::Vec3]| v.iter().flat_map(|x| [x.x, x.y, x.z]).collect::<Vec<_>>();
    [
        v3(&p.pos),
        v3(&p.vel),
        v3(&p.omega),
        v3(&r.world.pairs().hist),
    ]
    .concat()
    .into_iter()
    .map(f64::to_bits)
    .collect()
}

/// A block's median phase hand-off over both of its phases, ns (0 without a team).
fn block_handoff_median_ns(settle: &StageTimes, vib: &StageTimes) -> f64 {
    let mut h = settle.handoffs;
    h.add(&vib.handoffs);
    h.median_ns().unwrap_or(0.0)
}

/// One rayon pool per thread count.
fn thread_pools(counts: &[usize]) -> Result<Vec<rayon::ThreadPool>, Error> {
    counts
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| Error::Invalid(e.to_string()))
        })
        .collect()
}

/// Keeps the first thread count's state bits (`first`, `None` before it) and checks every
/// later count's against them: results must not depend on the thread count.
fn same_state_as_first(
    first: &mut Option<Vec<u64>>,
    r: &ProcessRun,
    threads: usize,
    first_threads: usize,
) -> Result<(), Error> {
    let bits = state_bits(r);
    match first {
        None => *first = Some(bits),
        Some(b) if *b != bits => {
            return Err(Error::Invalid(format!(
                "{threads} threads gave a different state than {first_threads} (a bug: results must not depend on the thread count)"
            )))
        }
        Some(_) => {}
    }
    Ok(())
}

/// See [`CopiesBlock`]: `n` copies from a checkpoint of `run`, each in its own
/// one-thread pool on its own OS thread, started together.
fn copies_block(
    run: &ProcessRun,
    steps: u64,
    balls: usize,
    n: usize,
) -> Result<CopiesBlock, Error> {
    let start = run.checkpoint();
    let one = || {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .map_err(|e| Error::Invalid(e.to_string()))
    };
    let time_one = |c: Checkpoint| -> Result<f64, Error> {
        let mut r = ProcessRun::from_checkpoint(c)?;
        let pool = one()?;
        let stop = AtomicBool::new(false);
        let t = Instant::now();
        pool.install(|| r.advance(steps, &stop))?;
        Ok(steps as f64 * balls as f64 / t.elapsed().as_secs_f64())
    };
    let alone = time_one(start.clone())?;
    let each = std::thread::scope(|s| {
        let hs: Vec<_> = (0..n)
            .map(|_| {
                let c = start.clone();
                s.spawn(|| time_one(c))
            })
            .collect();
        hs.into_iter()
            .map(|h| {
                h.join()
                    .map_err(|_| Error::Invalid("a copy panicked".to_string()))?
            })
            .collect::<Result<Vec<f64>, Error>>()
    })?;
    Ok(CopiesBlock {
        alone_particle_steps_per_s: alone,
        throughput_factor: each.iter().sum::<f64>() / alone,
        each_particle_steps_per_s: each,
    })
}

pub fn peak_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

/// Settle, vibrate one untimed block, then time `repeats` blocks of the vibrating chamber.
pub fn throughput(
    d_m: f64,
    balls: usize,
    law: LawKind,
    win: BenchWindow,
) -> Result<BenchResult, Error> {
    validate(&win)?;
    let stop = AtomicBool::new(false);
    let (mut run, vibrating_since) = bench_run(d_m, balls, law, &win)?;
    // Vibrate on without end and outside any statistics window (new or saved run alike).
    run.protocol.vibration_s = 1e9;
    run.protocol.window_s = 1.0;
    if win.serial_path {
        run.world.set_parallel_min_balls(usize::MAX);
    }
    let dt = run.vibration_dt_s();
    let (settle_s, settle_dt, settle_wall_s, settle_steps) =
        settle_for_bench(&mut run, vibrating_since, &win, &stop)?;
    // The run's own size and law (a saved run's, whatever was passed).
    let (d_m, balls, law) = (
        run.condition.diameter_m,
        run.world.particles().len(),
        run.protocol.law.kind,
    );
    let f_hz = run.condition.vibration.frequency_hz;
    let steps = win
        .steps
        .unwrap_or_else(|| (win.block_cycles / (f_hz * dt)).round().max(1.0) as u64);
    if let Some(k) = win.skin_d {
        if !(k.is_finite() && k > 0.0 && k <= 1.0) {
            return Err(Error::Invalid(format!(
                "skin-d = {k}: allowed range is (0, 1] (a fraction of d)"
            )));
        }
        run.world.set_skin(k * run.condition.diameter_m)?;
    }
    run.advance(steps, &stop)?;
    let timed_from_s = run.world.time_s();
    if let Some(dir) = &win.save_state {
        // Creates the directory too (`io::atomic_write`).
        crate::process::sweep::write_checkpoint(&run, dir)?;
    }
    let mut by_threads = thread_blocks(&win);
    let counts: Vec<usize> = by_threads.iter().map(|tb| tb.threads).collect();
    let pools = thread_pools(&counts)?;
    let (rates, copies, builds) =
        timed_blocks(&mut run, steps, &win, &pools, &mut by_threads, &stop)?;
    medians_vs_first(&mut by_threads);
    if std::env::var_os("BIC_BENCH_DEBUG").is_some() {
        print_debug(&run.world);
    }
    let list_builds_per_simulated_s = builds as f64 / (run.world.time_s() - timed_from_s);
    // The engine alone (no recording, no protocol bookkeeping), same state.
    let t = Instant::now();
    for _ in 0..steps {
        run.world.step()?;
    }
    let engine_only = steps as f64 * balls as f64 / t.elapsed().as_secs_f64();
    let median_rate = median(&rates);
    Ok(BenchResult {
        law: law.name().into(),
        d_mm: d_m * 1e3,
        balls,
        dt_s: dt,
        skin_m: run.world.config().skin_m,
        list_builds_per_simulated_s,
        settle_s,
        settle_dt_s: settle_dt,
        settle_wall_s,
        settle_particle_steps_per_s: if settle_wall_s > 0.0 {
            settle_steps as f64 * balls as f64 / settle_wall_s
        } else {
            0.0
        },
        warmup_steps: steps,
        timed_from_s,
        steps_per_repeat: steps,
        block_cycles: steps as f64 * dt * f_hz,
        repeats: rates.len(),
        threads: rayon::current_num_threads(),
        median_particle_steps_per_s: median_rate,
        simulated_s_per_wall_s: median_rate / balls as f64 * dt,
        particle_steps_per_s: rates,
        engine_only_particle_steps_per_s: engine_only,
        serial_path: win.serial_path,
        peak_rss_kb: peak_rss_kb(),
        by_threads,
        copies_throughput_factor: (!copies.is_empty()).then(|| {
            median(
                &copies
                    .iter()
                    .map(|c| c.throughput_factor)
                    .collect::<Vec<_>>(),
            )
        }),
        copies,
    })
}

/// The window's own ranges (the rest is checked where it is used).
fn validate(win: &BenchWindow) -> Result<(), Error> {
    if let Some(f) = win.settle_dt_factor {
        if !(f.is_finite() && f >= 1.0) {
            return Err(Error::Invalid(format!(
                "settle-dt-factor = {f}: allowed range is >= 1"
            )));
        }
    }
    if !(win.block_cycles.is_finite() && win.block_cycles > 0.0) {
        return Err(Error::Invalid(format!(
            "block-cycles = {}: allowed range is > 0",
            win.block_cycles
        )));
    }
    Ok(())
}

/// A saved vibrating run (with its start of vibration), or a new bed still to settle.
fn bench_run(
    d_m: f64,
    balls: usize,
    law: LawKind,
    win: &BenchWindow,
) -> Result<(ProcessRun, Option<f64>), Error> {
    Ok(match &win.from_run {
        Some(dir) => {
            let run = crate::process::sweep::read_checkpoint(dir)?;
            let Phase::Vibrate { start_s } = run.phase else {
                return Err(Error::Invalid(format!(
                    "--from {}: that run is not vibrating (phase {:?}); bench it from a checkpoint written during the vibration",
                    dir.display(),
                    run.phase
                )));
            };
            (run, Some(start_s))
        }
        None => {
            let c = Condition::paper(d_m, Amount::Balls(balls))?;
            let mut p = Protocol::new(LawConfig::new(law));
            p.dt_s = win.dt_s;
            if let Some(spc) = win.steps_per_contact {
                if win.dt_s.is_some() {
                    return Err(Error::Invalid(
                        "steps-per-contact: not with --dt (one sets the other)".into(),
                    ));
                }
                p.steps_per_contact = spc;
            }
            if let Some(m) = win.settle_max_s {
                if !(m.is_finite() && m > 0.0) {
                    return Err(Error::Invalid(format!(
                        "settle-max-s = {m}: allowed range is > 0"
                    )));
                }
                p.settle_max_s = m;
            }
            (ProcessRun::new(c, p)?, None)
        }
    })
}

/// Settle a new bed (at `settle_dt_factor` x the vibration step when given); a saved run
/// is already vibrating. Returns (settled at s, settling step, wall s, settling steps).
fn settle_for_bench(
    run: &mut ProcessRun,
    vibrating_since: Option<f64>,
    win: &BenchWindow,
    stop: &AtomicBool,
) -> Result<(f64, f64, f64, u64), Error> {
    let dt = run.vibration_dt_s();
    Ok(match vibrating_since {
        Some(start_s) => (start_s, dt, 0.0, 0),
        None => {
            if let Some(f) = win.settle_dt_factor {
                run.world.set_dt(dt * f)?;
            }
            let settle_dt = run.world.config().dt_s;
            let t = Instant::now();
            while run.phase == Phase::Settle {
                run.advance(10_000, stop)?;
            }
            let wall = t.elapsed().as_secs_f64();
            (run.world.time_s(), settle_dt, wall, run.world.step_count())
        }
    })
}

/// One entry per thread count to compare (and its shared-pool twin with --compare-shared).
fn thread_blocks(win: &BenchWindow) -> Vec<ThreadBlocks> {
    win.thread_counts
        .iter()
        .flat_map(|&t| {
            let shared = win.compare_shared && t > 1;
            [(t, false)].into_iter().chain(shared.then_some((t, true)))
        })
        .map(|(t, shared)| ThreadBlocks {
            threads: t,
            shared,
            particle_steps_per_s: Vec::new(),
            median_particle_steps_per_s: 0.0,
            median_speedup_vs_first: 0.0,
            handoff_median_ns: Vec::new(),
        })
        .collect()
}

/// The timed blocks: on the default pool, or every thread count from the same state
/// (checked bit-equal), plus the independent copies. Returns every block's rate, the
/// copies, and the neighbour-list builds of the simulated time (each block counted once:
/// a run restored from a checkpoint counts its builds from 0).
fn timed_blocks(
    run: &mut ProcessRun,
    steps: u64,
    win: &BenchWindow,
    pools: &[rayon::ThreadPool],
    by_threads: &mut [ThreadBlocks],
    stop: &AtomicBool,
) -> Result<(Vec<f64>, Vec<CopiesBlock>, u64), Error> {
    let balls = run.world.particles().len();
    let mut rates = Vec::with_capacity(win.repeats);
    let mut copies: Vec<CopiesBlock> = Vec::new();
    let mut builds = 0u64;
    for _ in 0..win.repeats.max(1) {
        if pools.is_empty() {
            let (t, b0) = (Instant::now(), run.world.neighbor_builds());
            run.advance(steps, stop)?;
            rates.push(steps as f64 * balls as f64 / t.elapsed().as_secs_f64());
            builds += run.world.neighbor_builds() - b0;
        }
        // Every thread count runs this block from the same state (a checkpoint: the round
        // trip is exact), so the blocks do the same work; results must not depend on the
        // thread count, and that is checked here too.
        let start = (!pools.is_empty()).then(|| run.checkpoint());
        let mut first_bits: Option<Vec<u64>> = None;
        for (k, (pool, tb)) in pools.iter().zip(by_threads.iter_mut()).enumerate() {
            let mut r = ProcessRun::from_checkpoint(start.clone().expect("pools"))?;
            r.world.share_threads(tb.shared);
            let (t, b0) = (Instant::now(), r.world.neighbor_builds());
            pool.install(|| r.advance(steps, stop))?;
            if k == 0 {
                builds += r.world.neighbor_builds() - b0;
            }
            let rate = steps as f64 * balls as f64 / t.elapsed().as_secs_f64();
            tb.particle_steps_per_s.push(rate);
            let (settle, vib) = r.stage_times();
            tb.handoff_median_ns
                .push(block_handoff_median_ns(&settle, &vib));
            rates.push(rate);
            same_state_as_first(&mut first_bits, &r, tb.threads, win.thread_counts[0])?;
            *run = r;
        }
        if win.copies > 1 {
            copies.push(copies_block(run, steps, balls, win.copies)?);
        }
    }
    Ok((rates, copies, builds))
}

/// Each thread count's median rate and median speed-up against the first, block by block.
fn medians_vs_first(by_threads: &mut [ThreadBlocks]) {
    let first: Vec<f64> = by_threads
        .first()
        .map(|t| t.particle_steps_per_s.clone())
        .unwrap_or_default();
    for tb in by_threads.iter_mut() {
        tb.median_particle_steps_per_s = median(&tb.particle_steps_per_s);
        let paired: Vec<f64> = tb
            .particle_steps_per_s
            .iter()
            .zip(&first)
            .map(|(a, b)| a / b)
            .collect();
        tb.median_speedup_vs_first = median(&paired);
    }
}

/// BIC_BENCH_DEBUG: the list, contact and locality counts of the final state.
fn print_debug(w: &crate::dem::World) {
    let touching = w.pairs().touching.iter().filter(|&&t| t).count();
    let wall = w.walls_state().overlap.iter().filter(|&&o| o > 0.0).count();
    let cands: Vec<usize> = (0..w.n_walls())
        .map(|k| w.wall_candidates(k).len())
        .collect();
    // How far apart in index the listed pairs' balls are (locality of the force pass).
    let mut span: Vec<u32> = (w.neighbors().pair_i.iter().zip(&w.neighbors().pair_j))
        .map(|(&i, &j)| j - i)
        .collect();
    span.sort_unstable();
    let q = |f: f64| {
        span.get(((span.len() as f64 - 1.0) * f) as usize)
            .copied()
            .unwrap_or(0)
    };
    eprintln!(
        "pairs in list {}, touching {touching}, wall contacts {wall}, wall candidates {cands:?}, list builds {}, index span j - i: median {}, 90 % {}, 99 % {}, max {}",
        w.neighbors().len(),
        w.neighbor_builds(),
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
}

/// One thread count's share of a [`paired_run`].
#[derive(Clone, Debug, Serialize)]
pub struct PairedThreads {
    pub threads: usize,
    /// Wall seconds summed over the blocks, settling and vibration apart.
    pub settle_wall_s: f64,
    pub vibration_wall_s: f64,
    pub total_wall_s: f64,
    /// The same sums stage by stage (World::stage_times of every block).
    pub settle_stages: StageTimes,
    pub vibration_stages: StageTimes,
    /// The first thread count's total over this one's: the whole run's speed-up.
    pub speedup_vs_first: f64,
    /// Median over blocks of the same ratio block by block.
    pub median_block_speedup_vs_first: f64,
    /// Block by block: wall seconds, and the median phase hand-off latency of the team
    /// (ns; 0 without one), which tells how far apart the host had placed the cores
    /// (`dem::team::Handoffs`).
    pub block_wall_s: Vec<f64>,
    pub block_handoff_median_ns: Vec<f64>,
}

/// A whole run (settling and vibration, the protocol as `bic simulate` runs it) timed
/// under several thread counts at once, paired: every block of `block_steps` steps runs
/// from the same state under each count in turn (the states after it must agree bit for
/// bit), and the run goes on from there. On a shared, noisy machine two whole runs one
/// after the other see different machines; paired blocks see the same one, and their sums
/// are the whole runs' times.
#[derive(Clone, Debug, Serialize)]
pub struct PairedRun {
    pub balls: usize,
    pub block_steps: u64,
    pub blocks: usize,
    pub steps: u64,
    pub by_threads: Vec<PairedThreads>,
}

/// See [`PairedRun`]. Stops early (with the sums so far) when `stop` is set; `progress`
/// gets the fraction done and the simulated time after each block.
pub fn paired_run(
    run: &mut ProcessRun,
    thread_counts: &[usize],
    block_steps: u64,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<PairedRun, Error> {
    if thread_counts.is_empty() || thread_counts.contains(&0) {
        return Err(Error::Invalid(format!(
            "compare-threads = {thread_counts:?}: give one or more thread counts >= 1"
        )));
    }
    if block_steps == 0 {
        return Err(Error::Invalid(
            "block-steps = 0: allowed range is >= 1".into(),
        ));
    }
    let pools = thread_pools(thread_counts)?;
    let balls = run.world.particles().len();
    let mut out: Vec<PairedThreads> = thread_counts
        .iter()
        .map(|&threads| PairedThreads {
            threads,
            settle_wall_s: 0.0,
            vibration_wall_s: 0.0,
            total_wall_s: 0.0,
            settle_stages: StageTimes::default(),
            vibration_stages: StageTimes::default(),
            speedup_vs_first: 0.0,
            median_block_speedup_vs_first: 0.0,
            block_wall_s: Vec::new(),
            block_handoff_median_ns: Vec::new(),
        })
        .collect();
    let mut block_ratios: Vec<Vec<f64>> = vec![Vec::new(); thread_counts.len()];
    let (mut blocks, steps0) = (0usize, run.world.step_count());
    while !run.is_done() && !stop.load(Ordering::Relaxed) {
        let start = run.checkpoint();
        let settling = run.phase == Phase::Settle;
        let mut first_bits: Option<Vec<u64>> = None;
        // This block under each count: (wall s, settling stages, vibration stages).
        let mut times: Vec<(f64, StageTimes, StageTimes)> = Vec::with_capacity(pools.len());
        for (k, pool) in pools.iter().enumerate() {
            let mut r = ProcessRun::from_checkpoint(start.clone())?;
            let t = Instant::now();
            pool.install(|| r.advance(block_steps, stop))?;
            let s = t.elapsed().as_secs_f64();
            if stop.load(Ordering::Relaxed) {
                // Interrupted inside the block: go on from where this count stopped (a
                // valid state for the checkpoint); the partial block is not counted.
                *run = r;
                break;
            }
            same_state_as_first(&mut first_bits, &r, thread_counts[k], thread_counts[0])?;
            // The block's stages, split where the run splits them.
            let (settle, vib) = r.stage_times();
            times.push((s, settle, vib));
            if k + 1 == pools.len() {
                *run = r;
            }
        }
        if times.len() < pools.len() {
            break;
        }
        for (k, (s, settle, vib)) in times.iter().enumerate() {
            block_ratios[k].push(times[0].0 / s);
            // A block that crosses the end of the settling counts as settling.
            let o = &mut out[k];
            if settling {
                o.settle_wall_s += s;
            } else {
                o.vibration_wall_s += s;
            }
            o.settle_stages.add(settle);
            o.vibration_stages.add(vib);
            o.block_wall_s.push(*s);
            o.block_handoff_median_ns
                .push(block_handoff_median_ns(settle, vib));
        }
        blocks += 1;
        progress(
            (run.world.time_s() / run.planned_end_s()).min(1.0),
            run.world.time_s(),
        );
    }
    // The run's own timing = the last thread count's sums (the count it went on with).
    if let Some(o) = out.last() {
        run.settle_stages = o.settle_stages;
        run.world.set_stage_times(o.vibration_stages);
    }
    let first_total = out[0].settle_wall_s + out[0].vibration_wall_s;
    for (o, r) in out.iter_mut().zip(&block_ratios) {
        o.total_wall_s = o.settle_wall_s + o.vibration_wall_s;
        // No block finished (stopped at once): no ratio.
        o.speedup_vs_first = if o.total_wall_s > 0.0 {
            first_total / o.total_wall_s
        } else {
            0.0
        };
        o.median_block_speedup_vs_first = if r.is_empty() { 0.0 } else { median(r) };
    }
    Ok(PairedRun {
        balls,
        block_steps,
        blocks,
        steps: run.world.step_count() - steps0,
        by_threads: out,
    })
}

/// [`paired_run`] as `bic simulate --compare-threads` runs it: the outputs (the same as
/// any run's) and paired_threads.json in `dir` once done; a checkpoint when stopped (a
/// later `--resume` goes on unpaired).
pub fn paired_run_to_dir(
    run: &mut ProcessRun,
    dir: &std::path::Path,
    thread_counts: &[usize],
    block_steps: u64,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<(Outcome, PairedRun), Error> {
    let p = paired_run(run, thread_counts, block_steps, stop, progress)?;
    if !run.is_done() {
        let checkpoint = sweep::write_checkpoint(run, dir)?;
        let simulated_s = run.world.time_s();
        return Ok((
            Outcome::Interrupted {
                checkpoint,
                simulated_s,
            },
            p,
        ));
    }
    crate::io::write_json(&dir.join("paired_threads.json"), &p).map_err(|e| Error::io(dir, e))?;
    let s = run.write_outputs(dir).map_err(|e| Error::io(dir, e))?;
    let _ = std::fs::remove_file(dir.join(sweep::CHECKPOINT_FILE));
    Ok((Outcome::Completed(Box::new(s)), p))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parallel path (2,000 balls) under 1 and 2 threads (team and shared pool) from
    /// the same state: the bench itself fails if the states after a block differ; copies
    /// are timed too.
    #[test]
    fn compare_threads_runs_each_block_from_the_same_state() {
        let mut win = BenchWindow::default_for(LawKind::Hertz);
        win.steps = Some(20);
        win.repeats = 2;
        win.settle_max_s = Some(0.002);
        win.settle_dt_factor = Some(5.0);
        win.thread_counts = vec![1, 2];
        win.copies = 2;
        win.compare_shared = true;
        let r = throughput(0.002, 2000, LawKind::Hertz, win).expect("bench runs");
        // 1 thread, 2 on a team, 2 on the shared pool.
        let kinds: Vec<_> = r.by_threads.iter().map(|t| (t.threads, t.shared)).collect();
        assert_eq!(kinds, [(1, false), (2, false), (2, true)]);
        for tb in &r.by_threads {
            assert_eq!(tb.particle_steps_per_s.len(), 2);
            assert!(tb
                .particle_steps_per_s
                .iter()
                .all(|&x| x.is_finite() && x > 0.0));
            assert!(tb.median_speedup_vs_first.is_finite() && tb.median_speedup_vs_first > 0.0);
            // Hand-offs only where a team ran (not on one thread, not on rayon's pool; a
            // helper kept off the cores by other work may see none: the team's own test
            // covers the counting).
            let team = tb.threads > 1 && !tb.shared;
            assert_eq!(tb.handoff_median_ns.len(), 2);
            assert!(
                team || tb.handoff_median_ns.iter().all(|&ns| ns == 0.0),
                "{tb:?}"
            );
        }
        assert_eq!(r.by_threads[0].median_speedup_vs_first, 1.0);
        assert_eq!(r.copies.len(), 2);
        assert!(r
            .copies
            .iter()
            .all(|c| c.each_particle_steps_per_s.len() == 2));
        assert!(r
            .copies_throughput_factor
            .is_some_and(|f| f.is_finite() && f > 0.0));
    }

    /// `from_run`: the bench continues a saved run that vibrates (its balls, dt, time),
    /// and refuses one that is still settling, naming why.
    #[test]
    fn bench_from_a_saved_run() {
        use crate::process::sweep::{read_checkpoint, write_checkpoint};
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().to_path_buf();
        let c = Condition::paper(0.005, Amount::Balls(30)).unwrap();
        let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
        p.settle_max_s = 0.01;
        let mut run = ProcessRun::new(c, p).unwrap();
        let stop = AtomicBool::new(false);
        write_checkpoint(&run, &dir).unwrap();
        let mut win = BenchWindow::default_for(LawKind::Hertz);
        win.steps = Some(30);
        win.repeats = 1;
        win.from_run = Some(dir.clone());
        let e = throughput(0.001, 1, LawKind::Linear, win.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not vibrating"), "{e}");
        while run.phase == Phase::Settle {
            run.advance(1000, &stop).unwrap();
        }
        run.advance(10, &stop).unwrap();
        let (t0, dt) = (run.world.time_s(), run.world.config().dt_s);
        write_checkpoint(&run, &dir).unwrap();
        // --d, --balls and --law are the saved run's, whatever is passed.
        let r = throughput(0.001, 1, LawKind::Linear, win.clone()).unwrap();
        assert_eq!((r.balls, r.d_mm, r.law.as_str()), (30, 5.0, "hertz"));
        assert_eq!(r.dt_s, dt);
        // One untimed block of 30 steps after the saved time.
        assert!((r.timed_from_s - (t0 + 30.0 * dt)).abs() < 1e-12);
        assert!(r.median_particle_steps_per_s > 0.0);
        // `save_state`: the timed blocks' start, saved; a bench from it starts there
        // (one more untimed block later).
        let saved = tmp.path().join("saved");
        win.save_state = Some(saved.clone());
        let r = throughput(0.001, 1, LawKind::Linear, win.clone()).unwrap();
        let s = read_checkpoint(&saved).unwrap();
        assert_eq!(s.world.time_s(), r.timed_from_s);
        assert_eq!(s.world.particles().len(), 30);
        win.save_state = None;
        win.from_run = Some(saved);
        let again = throughput(0.001, 1, LawKind::Linear, win).unwrap();
        assert!((again.timed_from_s - (r.timed_from_s + 30.0 * dt)).abs() < 1e-12);
    }

    /// `paired_run`: a short whole run (settling, then vibration) under 1 and 2 threads on
    /// the parallel path, block by block from the same state, ends in the state and
    /// records of the same run done at once; every block is timed once per count, in its
    /// phase, and the stage sums cover every step.
    #[test]
    fn paired_run_equals_a_plain_run() {
        let mk = || {
            let c = Condition::paper(0.005, Amount::Balls(30)).unwrap();
            let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
            p.settle_max_s = 0.004;
            p.vibration_s = 0.001;
            p.window_s = 0.0005;
            let mut r = ProcessRun::new(c, p).unwrap();
            r.world.set_parallel_min_balls(0);
            r
        };
        let stop = AtomicBool::new(false);
        let mut plain = mk();
        while !plain.is_done() {
            plain.advance(100_000, &stop).unwrap();
        }
        let mut run = mk();
        let mut calls = 0;
        let p = paired_run(&mut run, &[1, 2], 4_000, &stop, &mut |f, _| {
            assert!((0.0..=1.0).contains(&f));
            calls += 1;
        })
        .unwrap();
        assert!(run.is_done());
        assert_eq!(state_bits(&run), state_bits(&plain));
        assert_eq!(run.recorder, plain.recorder);
        assert_eq!(p.steps, plain.world.step_count());
        assert_eq!(p.blocks as u64, plain.world.step_count().div_ceil(4_000));
        assert_eq!(calls, p.blocks);
        assert_eq!(p.by_threads.len(), 2);
        for t in &p.by_threads {
            let (s, v) = (&t.settle_stages, &t.vibration_stages);
            assert_eq!(s.steps + v.steps, plain.world.step_count());
            assert_eq!(v.steps, plain.vibration_steps);
            assert!(s.pairs_s > 0.0 && v.pairs_s > 0.0 && t.settle_wall_s > 0.0);
            assert!(t.vibration_wall_s > 0.0);
            assert!(t.speedup_vs_first.is_finite() && t.speedup_vs_first > 0.0);
            assert_eq!(t.block_wall_s.len(), p.blocks);
            let sum: f64 = t.block_wall_s.iter().sum();
            assert!((sum - t.total_wall_s).abs() <= 1e-9 * t.total_wall_s);
            assert_eq!(t.block_handoff_median_ns.len(), p.blocks);
        }
        assert_eq!(p.by_threads[0].speedup_vs_first, 1.0);
        // One thread has no team, so no hand-offs (30 balls make single-task phases,
        // which a team runs in place: the team's own test covers the counting).
        assert!(p.by_threads[0]
            .block_handoff_median_ns
            .iter()
            .all(|&ns| ns == 0.0));
        let e = paired_run(&mut mk(), &[1, 0], 10, &stop, &mut |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("compare-threads"), "{e}");
        // Interrupted (inside a block or between blocks): no false "different state",
        // only whole blocks counted, under every count alike.
        let early = AtomicBool::new(false);
        let mut r = mk();
        // Long enough not to finish before the stop.
        r.protocol.vibration_s = 10.0;
        let p = std::thread::scope(|sc| {
            sc.spawn(|| {
                std::thread::sleep(std::time::Duration::from_millis(300));
                early.store(true, Ordering::Relaxed);
            });
            paired_run(&mut r, &[1, 2], 4_000, &early, &mut |_, _| {}).unwrap()
        });
        assert!(!r.is_done());
        let steps = |t: &PairedThreads| t.settle_stages.steps + t.vibration_stages.steps;
        assert_eq!(steps(&p.by_threads[0]), steps(&p.by_threads[1]));
        assert_eq!(steps(&p.by_threads[0]), p.blocks as u64 * 4_000);
        assert!(p.by_threads.iter().all(|t| t.speedup_vs_first.is_finite()));
    }
}
