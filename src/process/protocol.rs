//! The paper's numerical experiment as a resumable run: balls on a jittered regular grid
//! fall to rest in the static chamber, then the chamber vibrates z(t) = A sin(2 pi f t)
//! (simulated in the chamber frame with the exact pseudo-force -m a(t)); contacts are
//! recorded in a steady-state window at the end.

use super::condition::Condition;
use super::error::Error;
use super::record::Recorder;
use super::substrate::MapOptions;
use super::vtk::VtkSeries;
use crate::consts::GRAVITY_M_PER_S2;
use crate::dem::law::LawConfig;
use crate::dem::neighbors::skin_for;
use crate::dem::stress::AreaDefinition;
use crate::dem::walls::{closed_cylinder, WallShape};
use crate::dem::world::{StageClock, StageTimes, WorldSnapshot};
use crate::dem::{timestep, FrameMotion, Particles, SimConfig, Vec3, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

/// Protocol settings. Defaults are documented in docs/process.md (window study).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    pub law: LawConfig,
    /// Fixed time step (s); `None`: shortest contact at `v_ref` / `steps_per_contact`.
    pub dt_s: Option<f64>,
    pub steps_per_contact: f64,
    pub seed: u64,
    /// Settling ends when the mean kinetic energy per ball is below that of a ball at
    /// `settle_speed_m_per_s`, or at `settle_max_s` (paper: 1 s).
    pub settle_max_s: f64,
    pub settle_speed_m_per_s: f64,
    /// Steps across the fastest settling contact (a ball falling the column height onto
    /// the floor or onto a resting ball); `None`: settle at the vibration step. The
    /// settling packing is erased by the first vibration cycles, so the bed settles at a
    /// coarser, still resolved and stable, step (default 10, docs/accuracy.md).
    pub settle_steps_per_contact: Option<f64>,
    /// Vibration time (paper: 5 s) and the statistics window at its end.
    pub vibration_s: f64,
    pub window_s: f64,
    /// Area definition of the headline stress statistics (all three are recorded).
    pub area: AreaDefinition,
    /// Grid jitter as a fraction of the grid gap, to break the symmetry of a perfect grid.
    pub jitter: f64,
    /// Number of snapshots across the last full cycle.
    pub snapshots_per_cycle: usize,
    /// Bins of the substrate map and the coverage-time thresholds.
    pub map: MapOptions,
    /// The top wall's own material (`--substrate`); `None`: the chamber's (the paper's).
    #[serde(default)]
    pub substrate: Option<crate::dem::material::Substrate>,
}

impl Protocol {
    pub fn new(law: LawConfig) -> Self {
        Protocol {
            law,
            dt_s: None,
            steps_per_contact: timestep::default_steps_per_contact(law.kind),
            seed: 1,
            settle_max_s: 1.0,
            settle_speed_m_per_s: 1e-3,
            settle_steps_per_contact: Some(timestep::DEFAULT_SETTLE_STEPS_PER_CONTACT),
            vibration_s: 1.0,
            window_s: 0.5,
            area: AreaDefinition::ForceHertz,
            jitter: 0.2,
            snapshots_per_cycle: 8,
            map: MapOptions::default(),
            substrate: None,
        }
    }

    pub fn validate(&self) -> Result<(), Error> {
        let pos = |name: &str, v: f64| {
            if !v.is_finite() || v <= 0.0 {
                Err(Error::Invalid(format!("{name} = {v}: must be > 0")))
            } else {
                Ok(())
            }
        };
        pos("time", self.vibration_s)?;
        pos("window", self.window_s)?;
        pos("settle-max", self.settle_max_s)?;
        pos("steps-per-contact", self.steps_per_contact)?;
        if let Some(dt) = self.dt_s {
            pos("dt", dt)?;
        }
        if let Some(n) = self.settle_steps_per_contact {
            pos("settle-steps-per-contact", n)?;
        }
        if self.window_s > self.vibration_s {
            return Err(Error::Invalid(format!(
                "window = {} s must be <= time = {} s (the statistics window lies at the end of the vibration)",
                self.window_s, self.vibration_s
            )));
        }
        self.map.validate()?;
        if !(0.0..=0.45).contains(&self.jitter) {
            return Err(Error::Invalid(format!(
                "jitter = {}: must be in [0, 0.45]",
                self.jitter
            )));
        }
        Ok(())
    }
}

/// Which vibration steps write a VTK frame (`bic simulate --vtk`, `--vtk-every N`).
#[derive(Debug)]
pub struct VtkOutput {
    pub series: VtkSeries,
    /// A frame at each snapshot phase of the last cycle.
    pub at_snapshots: bool,
    /// A frame every this many vibration steps (>= 1).
    pub every_steps: Option<u64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    Settle,
    Vibrate { start_s: f64 },
    Done { start_s: f64 },
}

impl Phase {
    /// Start of the statistics window (s): the last `window_s` of the vibration; while
    /// settling the vibration is taken to start now, at 0.
    pub fn window_start_s(&self, protocol: &Protocol) -> f64 {
        let start = match *self {
            Phase::Settle => 0.0,
            Phase::Vibrate { start_s } | Phase::Done { start_s } => start_s,
        };
        start + protocol.vibration_s - protocol.window_s
    }
}

/// Speed that sets the default time step: the largest relative impact speed expected,
/// twice the chamber's peak speed plus free fall over the chamber height.
pub fn reference_speed(c: &Condition) -> f64 {
    let w = 2.0 * std::f64::consts::PI * c.vibration.frequency_hz;
    (2.0 * c.vibration.amplitude_m * w + (2.0 * GRAVITY_M_PER_S2 * c.chamber.height_m).sqrt())
        .max(1.0)
}

/// Fastest approach speed while settling: free fall over the column height (at least
/// 0.1 m/s, for a column of one ball).
pub fn settle_speed_limit(column_top_m: f64) -> f64 {
    (2.0 * GRAVITY_M_PER_S2 * column_top_m).sqrt().max(0.1)
}

/// A run in progress: the world, the protocol phase and the recorder. Serializable as a
/// checkpoint; resuming gives the same numbers as an uninterrupted run.
pub struct ProcessRun {
    pub condition: Condition,
    pub protocol: Protocol,
    pub world: World,
    pub phase: Phase,
    pub recorder: Recorder,
    pub warnings: Vec<String>,
    /// Wall-clock seconds spent so far (carried over checkpoints).
    pub wall_time_s: f64,
    pub vibration_steps: u64,
    pub settle_end_s: f64,
    lid_z_m: f64,
    /// Step of the vibration phase (the world runs at the settling step before it).
    vibration_dt_s: f64,
    /// Step of the settling phase (= `vibration_dt_s` unless `settle_steps_per_contact`).
    pub settle_dt_s: f64,
    /// This process's wall-clock time per stage of the settling steps (the vibration's are
    /// in `world.stage_times`) and in the recorder; not carried over checkpoints.
    pub settle_stages: StageTimes,
    pub record_s: f64,
    /// Let each step take the next one's kick and drift where nothing but the recorder
    /// looks at the state in between ([`World::step_ahead`]; the same bits either way).
    /// On by default; off for the tests that check it changes nothing.
    pub step_ahead: bool,
    /// VTK frames for ParaView (not part of the checkpoint: set again on resume).
    pub vtk: Option<VtkOutput>,
}

#[derive(Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The writer's crate version, for provenance only: `sweep::CHECKPOINT_FORMAT` in the
    /// file's header decides whether a checkpoint resumes.
    pub version: String,
    pub condition: Condition,
    pub protocol: Protocol,
    pub world: WorldSnapshot,
    pub phase: Phase,
    pub recorder: Recorder,
    pub wall_time_s: f64,
    pub vibration_steps: u64,
    pub settle_end_s: f64,
    pub lid_z_m: f64,
    pub vibration_dt_s: f64,
    pub settle_dt_s: f64,
}

impl Checkpoint {
    /// Drop the recorded impacts whose onset precedes the statistics window: no summary,
    /// histogram or substrate map reads them (they all take onset >= the window start),
    /// only the full per-impact tables `impacts_*.csv` list them. A checkpoint of a large
    /// run then carries its state and not its history (the 1 mm design row: ~400,000 top
    /// impacts a simulated second, ~124 B each). Returns how many were dropped (none
    /// while settling: nothing is recorded before the vibration).
    pub fn drop_impacts_before_window(&mut self) -> usize {
        let t0 = self.phase.window_start_s(&self.protocol);
        let mut dropped = 0;
        for rec in [&mut self.recorder.top, &mut self.recorder.bottom] {
            let n = rec.impacts.len();
            rec.impacts.retain(|i| i.in_window(t0));
            dropped += n - rec.impacts.len();
        }
        dropped
    }
}

/// Regular grid positions in the cylinder, from the floor up; the settling column is made
/// taller than the chamber when the grid does not fit (the lid closes after settling).
fn grid_positions(c: &Condition, rng: &mut ChaCha8Rng, jitter: f64) -> (Vec<Vec3>, f64) {
    let d = c.diameter_m;
    let r = 0.5 * d;
    let gap = 0.25 * d;
    let s = d + gap;
    let rmax = c.chamber.radius_m - r - 0.5 * gap;
    let m = (rmax / s).floor() as i64;
    // The sites of one layer, row by row; each row scans only the span of the circle
    // (one site past it each side, the test below decides), and the layer stops once it
    // holds every ball: the same sites in the same order as a scan of the whole square,
    // in time of the balls placed, not of (R/d)^2 (1e15 sites for balls of 1 nm).
    let mut layer = Vec::new();
    'rows: for ix in -m..=m {
        let x = ix as f64 * s;
        let span = ((rmax * rmax - x * x).max(0.0).sqrt() / s).floor() as i64 + 1;
        for iy in -span.min(m)..=span.min(m) {
            let y = iy as f64 * s;
            if (x * x + y * y).sqrt() <= rmax {
                layer.push((x, y));
                if layer.len() >= c.balls {
                    break 'rows;
                }
            }
        }
    }
    if layer.is_empty() {
        layer.push((0.0, 0.0));
    }
    let mut out = Vec::with_capacity(c.balls);
    let mut k = 0usize;
    while out.len() < c.balls {
        let z = r + 0.5 * gap + k as f64 * s;
        for &(x, y) in &layer {
            if out.len() == c.balls {
                break;
            }
            let j = jitter * gap;
            let mut p = Vec3::new(
                x + rng.gen_range(-j..=j),
                y + rng.gen_range(-j..=j),
                z + rng.gen_range(-j..=j),
            );
            // Stay inside the side wall after jitter.
            let rho = (p.x * p.x + p.y * p.y).sqrt();
            if rho > rmax + 0.25 * gap {
                let f = (rmax + 0.25 * gap) / rho;
                p.x *= f;
                p.y *= f;
            }
            out.push(p);
        }
        k += 1;
    }
    let top = out.iter().map(|p| p.z).fold(0.0, f64::max) + r + 0.5 * gap;
    (out, top.max(c.chamber.height_m))
}

/// Times of the snapshots across the last full vibration cycle, increasing (empty when the
/// vibration is shorter than one cycle).
fn snapshot_times(p: &Protocol, f: f64, start_s: f64) -> Vec<f64> {
    let cycles = (p.vibration_s * f).floor();
    if cycles < 1.0 || p.snapshots_per_cycle == 0 {
        return Vec::new();
    }
    let c0 = start_s + (cycles - 1.0) / f;
    let k = p.snapshots_per_cycle;
    (0..k).map(|j| c0 + j as f64 / (k as f64 * f)).collect()
}

/// Steps a vibration period needs at least: the recorder samples the motion within a
/// cycle, and a step of a sizeable share of the period is a contact far softer (or a ball
/// far heavier) than any the laws were calibrated for, which blows up at the first step.
pub const MIN_STEPS_PER_PERIOD: f64 = 50.0;

/// Refuse a vibration step above 1/[`MIN_STEPS_PER_PERIOD`] of the vibration period
/// (ZrO2 balls of 1-25 mm step at 1e-7..1e-6 s, the period is 0.05 s).
fn check_dt_against_period(dt_s: f64, c: &Condition, p: &Protocol) -> Result<(), Error> {
    let period = 1.0 / c.vibration.frequency_hz;
    if dt_s.is_finite() && dt_s > 0.0 && dt_s <= period / MIN_STEPS_PER_PERIOD {
        return Ok(());
    }
    Err(Error::Invalid(format!(
        "time step {dt_s:.3e} s{}: allowed > 0 and at most 1/{MIN_STEPS_PER_PERIOD} of the vibration period ({:.3e} s); \
         the contact is too soft or too stiff, or the balls too heavy or too light, for the laws (check --young-gpa, --density, --d{})",
        if p.dt_s.is_some() { " (--dt)" } else { "" },
        period / MIN_STEPS_PER_PERIOD,
        if p.dt_s.is_some() { ", --dt" } else { "" }
    )))
}

impl ProcessRun {
    /// The step of the vibration phase.
    pub fn vibration_dt_s(&self) -> f64 {
        self.vibration_dt_s
    }

    /// The Verlet skin of the vibration: for its step and the reference speed.
    pub fn vibration_skin_m(&self) -> f64 {
        skin_for(
            self.vibration_dt_s,
            reference_speed(&self.condition),
            self.condition.diameter_m,
        )
    }

    pub fn new(condition: Condition, protocol: Protocol) -> Result<ProcessRun, Error> {
        protocol.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(protocol.seed);
        let (pos, column_top) = grid_positions(&condition, &mut rng, protocol.jitter);
        let mut particles = Particles::with_capacity(condition.balls);
        for p in pos {
            particles.push(
                p,
                Vec3::zeros(),
                0.5 * condition.diameter_m,
                condition.material.density_kg_per_m3,
            );
        }
        let walls = closed_cylinder(condition.chamber.radius_m, column_top);
        let cfg = SimConfig {
            law: protocol.law,
            ball_material: condition.material,
            wall_material: condition.material,
            substrate: protocol.substrate,
            gravity: Vec3::new(0.0, 0.0, -GRAVITY_M_PER_S2),
            frame: FrameMotion::Static,
            dt_s: 1.0,
            // Placeholder; set with the step below (`neighbors::skin_for`).
            skin_m: 0.025 * condition.diameter_m,
            parallel_min_balls: 2000,
            v_limit_m_per_s: 100.0,
        };
        let v_ref = reference_speed(&condition);
        // Build once with a placeholder step, then set the step from its contact scales.
        let (mut world, _) = World::new(cfg, walls, particles)?;
        let (_, duration) = world.contact_limits(v_ref);
        let vibration_dt_s = protocol
            .dt_s
            .unwrap_or(duration / protocol.steps_per_contact);
        check_dt_against_period(vibration_dt_s, &condition, &protocol)?;
        world.set_dt(vibration_dt_s)?;
        let mut warnings = world.dt_warnings(v_ref);
        if let Some(n) = protocol.settle_steps_per_contact {
            let v_fall = settle_speed_limit(column_top);
            let (stable, settle_duration) = world.contact_limits(v_fall);
            let settle_dt = settle_duration / n;
            if settle_dt > 0.5 * stable {
                return Err(Error::Invalid(format!(
                    "settle-steps-per-contact = {n}: the settling step {settle_dt:.3e} s exceeds half the \
                     stability bound {stable:.3e} s at the free-fall speed {v_fall:.2} m/s; use at least {:.1}",
                    2.0 * n * settle_dt / stable
                )));
            }
            if settle_dt < vibration_dt_s {
                warnings.push(format!(
                    "settling step {settle_dt:.3e} s is finer than the vibration step {vibration_dt_s:.3e} s"
                ));
            }
            world.set_dt(settle_dt)?;
        }
        let settle_skin_m = skin_for(
            world.config().dt_s,
            settle_speed_limit(column_top),
            condition.diameter_m,
        );
        world.set_skin(settle_skin_m)?;
        let settle_dt_s = world.config().dt_s;
        let n = condition.balls;
        Ok(ProcessRun {
            condition,
            protocol,
            world,
            phase: Phase::Settle,
            recorder: Recorder::new(n, 2, 1),
            warnings,
            wall_time_s: 0.0,
            vibration_steps: 0,
            settle_end_s: 0.0,
            lid_z_m: column_top,
            vibration_dt_s,
            settle_dt_s,
            settle_stages: StageTimes::default(),
            record_s: 0.0,
            step_ahead: true,
            vtk: None,
        })
    }

    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            version: env!("CARGO_PKG_VERSION").to_string(),
            condition: self.condition,
            protocol: self.protocol.clone(),
            world: self.world.snapshot(),
            phase: self.phase,
            recorder: self.recorder.clone(),
            wall_time_s: self.wall_time_s,
            vibration_steps: self.vibration_steps,
            settle_end_s: self.settle_end_s,
            lid_z_m: self.lid_z_m,
            vibration_dt_s: self.vibration_dt_s,
            settle_dt_s: self.settle_dt_s,
        }
    }

    pub fn from_checkpoint(c: Checkpoint) -> Result<ProcessRun, Error> {
        let world = World::from_snapshot(c.world)?;
        let v_ref = reference_speed(&c.condition);
        // Warnings are about the vibration step, also when resuming while settling.
        let warnings = world.dt_warnings_for(c.vibration_dt_s, v_ref);
        Ok(ProcessRun {
            condition: c.condition,
            protocol: c.protocol,
            world,
            phase: c.phase,
            recorder: c.recorder,
            warnings,
            wall_time_s: c.wall_time_s,
            vibration_steps: c.vibration_steps,
            settle_end_s: c.settle_end_s,
            lid_z_m: c.lid_z_m,
            vibration_dt_s: c.vibration_dt_s,
            settle_dt_s: c.settle_dt_s,
            settle_stages: StageTimes::default(),
            record_s: 0.0,
            step_ahead: true,
            vtk: None,
        })
    }

    /// Planned end time of the whole run (s) given the current phase; the settling end is
    /// estimated by its maximum while settling.
    pub fn planned_end_s(&self) -> f64 {
        match self.phase {
            Phase::Settle => self.protocol.settle_max_s + self.protocol.vibration_s,
            Phase::Vibrate { start_s } | Phase::Done { start_s } => {
                start_s + self.protocol.vibration_s
            }
        }
    }

    /// This process's stage times of the settling and of the vibration steps (the world
    /// holds the current phase's; the settling's move aside when the vibration starts).
    pub fn stage_times(&self) -> (StageTimes, StageTimes) {
        match self.phase {
            Phase::Settle => (*self.world.stage_times(), StageTimes::default()),
            _ => (self.settle_stages, *self.world.stage_times()),
        }
    }

    pub fn is_done(&self) -> bool {
        matches!(self.phase, Phase::Done { .. })
    }

    fn settled(&self) -> bool {
        let p = self.world.particles();
        let m = p.mass.iter().sum::<f64>() / p.len() as f64;
        let ke = p.kinetic_energy() / p.len() as f64;
        ke < 0.5 * m * self.protocol.settle_speed_m_per_s.powi(2)
    }

    fn close_lid(&mut self) -> Result<(), Error> {
        let h = self.condition.chamber.height_m;
        let p = self.world.particles();
        let highest = (0..p.len())
            .map(|i| p.pos[i].z + p.radius[i])
            .fold(0.0, f64::max);
        if highest > h {
            return Err(Error::Invalid(format!(
                "the settled packing is {:.2} mm high, above the chamber height {:.2} mm: fewer balls needed",
                highest * 1e3,
                h * 1e3
            )));
        }
        let lids: Vec<usize> = (0..self.world.walls().len())
            .filter(|&k| {
                matches!(
                    self.world.walls()[k].shape,
                    WallShape::HorizontalPlane {
                        facing_up: false,
                        ..
                    }
                )
            })
            .collect();
        for k in lids {
            let lid = WallShape::HorizontalPlane {
                z_m: h,
                facing_up: false,
            };
            self.world.set_wall_shape(k, lid)?;
        }
        self.lid_z_m = h;
        Ok(())
    }

    /// Advance up to `max_steps` steps or until `stop` is set or the run is done.
    pub fn advance(&mut self, max_steps: u64, stop: &AtomicBool) -> Result<(), Error> {
        let t_wall = std::time::Instant::now();
        let res = self.advance_inner(max_steps, stop);
        self.world.flush_stage_times();
        self.wall_time_s += t_wall.elapsed().as_secs_f64();
        res
    }

    fn advance_inner(&mut self, max_steps: u64, stop: &AtomicBool) -> Result<(), Error> {
        let check_every = 200u64;
        let f = self.condition.vibration.frequency_hz;
        let mut snap_times: Option<Vec<f64>> = None;
        // Settled: not before the top layer could have fallen to the floor twice over
        // (the lid height changes only when settling ends).
        let settle_min_s =
            (2.0 * (2.0 * self.lid_z_m / GRAVITY_M_PER_S2).sqrt()).min(self.protocol.settle_max_s);
        for s in 0..max_steps {
            // A world stepped ahead takes its next step before anything else.
            if !self.world.is_ahead() && stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            // Another step follows this one in this call (the phase may still say no).
            let more = self.step_ahead && s + 1 < max_steps && !stop.load(Ordering::Relaxed);
            let t_next = self.world.next_time_s();
            match self.phase {
                Phase::Done { .. } => return Ok(()),
                Phase::Settle => {
                    // Not before a settle check or the time-out: they read every ball.
                    let follows = more
                        && t_next < self.protocol.settle_max_s
                        && !(self.world.step_count() + 1).is_multiple_of(check_every);
                    let (t, step) = {
                        let v = self.world.step_ahead(follows)?;
                        (v.time_s(), v.step_count())
                    };
                    let timed_out = t >= self.protocol.settle_max_s;
                    if timed_out
                        || (t >= settle_min_s && step.is_multiple_of(check_every) && self.settled())
                    {
                        self.close_lid()?;
                        if self.world.config().dt_s != self.vibration_dt_s {
                            self.world.set_dt(self.vibration_dt_s)?;
                        }
                        let skin_m = self.vibration_skin_m();
                        if self.world.config().skin_m != skin_m {
                            self.world.set_skin(skin_m)?;
                        }
                        let start_s = self.world.time_s();
                        self.settle_end_s = start_s;
                        self.settle_stages = self.world.take_stage_times();
                        self.world.set_frame(FrameMotion::VerticalSine {
                            amplitude_m: self.condition.vibration.amplitude_m,
                            frequency_hz: f,
                            start_s,
                        })?;
                        self.phase = Phase::Vibrate { start_s };
                    }
                }
                Phase::Vibrate { start_s } => {
                    let t_prev = self.world.time_s();
                    let end = start_s + self.protocol.vibration_s;
                    // Snapshots over the last full cycle before the end (schedule computed
                    // once per call, not per step).
                    let times = snap_times
                        .get_or_insert_with(|| snapshot_times(&self.protocol, f, start_s));
                    // The snapshots in (t_prev, t_next] (increasing times) come after this
                    // step; they read every ball, so it is not stepped ahead.
                    let due = times.partition_point(|&ts| ts <= t_prev)
                        ..times.partition_point(|&ts| ts <= t_next);
                    // A VTK frame reads every ball too.
                    let vtk_due = self.vtk.as_ref().is_some_and(|v| {
                        v.every_steps
                            .is_some_and(|n| (self.vibration_steps + 1).is_multiple_of(n))
                            || (v.at_snapshots && !due.is_empty())
                    });
                    let follows = more && t_next < end && due.is_empty() && !vtk_due;
                    // (The frame motion does not change in a step.)
                    let frame = self.world.config().frame;
                    // Until the next step only the view's reads are the last step's.
                    let view = self.world.step_ahead(follows)?;
                    self.vibration_steps += 1;
                    let t = view.time_s();
                    let in_window = t > end - self.protocol.window_s;
                    // Sampled as the world's stages are (the update is every step);
                    // snapshots and frames, rare, are timed whenever they are taken.
                    let mut clock = StageClock::start(self.vibration_steps);
                    self.recorder.update(&view, &frame, in_window);
                    self.record_s += clock.lap();
                    let clock = (!due.is_empty() || vtk_due).then(std::time::Instant::now);
                    // (`t` is `t_next`, bit for bit.)
                    let k = times.len();
                    for j in due {
                        self.recorder.snapshot(
                            &self.world,
                            j as f64 / k as f64,
                            frame.displacement(t),
                        );
                    }
                    if vtk_due {
                        self.write_vtk_frame(start_s)?;
                    }
                    if let Some(c) = clock {
                        self.record_s += c.elapsed().as_secs_f64();
                    }
                    if t >= end {
                        self.phase = Phase::Done { start_s };
                    }
                }
            }
        }
        Ok(())
    }
}
