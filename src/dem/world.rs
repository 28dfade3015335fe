//! The simulation pipeline, one step at a time (cf. rapier's stages):
//! kick -> drift -> broad phase (Verlet list, rebuilt on demand) -> narrow phase + contact
//! laws (pairs, then walls) -> deterministic force assembly -> kick -> checks.
//!
//! Integration is velocity Verlet (kick-drift-kick) for translation and rotation; velocity
//! dependent forces use the half-step velocity, as LIGGGHTS does.

use super::error::Error;
use super::integrate;
use super::law::{ContactLaw, LawCoefs, LawConfig};
use super::material::{Material, Substrate};
use super::neighbors::VerletList;
use super::state::{Particles, Vec3};
use super::team::{Exec, Handoffs, Team};
use super::timestep;
use super::walls::{Wall, WallShape};
use serde::{Deserialize, Serialize};
use std::fmt;

pub use super::contact_state::{PairState, StepEvents, WallState};
pub use super::frame::FrameMotion;
use pair_pass::PairScratch;

mod assembly;
mod forces;
mod lists;
mod pair_pass;
mod sizes;
mod view;
mod wall_pass;

pub use view::StepView;

/// Everything that defines the dynamics, apart from the particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub law: LawConfig,
    pub ball_material: Material,
    pub wall_material: Material,
    /// The top wall's own material (the substrate being coated); `None`: the chamber's.
    #[serde(default)]
    pub substrate: Option<Substrate>,
    pub gravity: Vec3,
    pub frame: FrameMotion,
    pub dt_s: f64,
    /// Verlet skin (m).
    pub skin_m: f64,
    /// Use rayon inside the step from this many balls on (results are identical either way).
    pub parallel_min_balls: usize,
    /// A ball faster than this (m/s, simulation frame) stops the run with an error.
    pub v_limit_m_per_s: f64,
}

/// A run-stopping failure, naming the step and the ball.
#[derive(Clone, Debug, PartialEq)]
pub struct StepError {
    pub step: u64,
    pub time_s: f64,
    pub ball: usize,
    pub what: String,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "simulation blew up at step {} (t = {:.6e} s), ball {}: {}; the time step is probably too large",
            self.step, self.time_s, self.ball, self.what
        )
    }
}

impl std::error::Error for StepError {}

/// Wall-clock seconds spent in each stage of the step (LAMMPS' loop-time breakdown):
/// where a run's time goes, and which stage scales how with threads. Not part of the
/// state: a restored world starts from zero. The stages are timed on every
/// [`STAGE_SAMPLE_STEPS`]-th step, list builds at every build.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    pub steps: u64,
    /// Kicks, drift and the step's velocity checks.
    pub integrate_s: f64,
    /// Neighbour-list builds: broad phase, history carried over, wall candidates.
    pub lists_s: f64,
    pub list_builds: u64,
    /// Narrow phase and ball–ball contact laws.
    pub pairs_s: f64,
    /// Ball–wall contacts, force assembly and body force (the parallel path's second half
    /// kick too).
    pub assembly_s: f64,
    /// The team's phase hand-off latencies (none on one thread): how far apart the host
    /// has placed the cores ([`Handoffs`]).
    #[serde(default)]
    pub handoffs: Handoffs,
}

impl StageTimes {
    /// Add another run's (or block's) times to these.
    pub fn add(&mut self, o: &StageTimes) {
        self.steps += o.steps;
        self.integrate_s += o.integrate_s;
        self.lists_s += o.lists_s;
        self.list_builds += o.list_builds;
        self.pairs_s += o.pairs_s;
        self.assembly_s += o.assembly_s;
        self.handoffs.add(&o.handoffs);
    }
}

/// Whether ball `i`'s velocity or position is non-finite or its speed exceeds the limit
/// (squared, `vlim2`): the step's exact velocity check.
pub(crate) fn bad_ball(pos: &[Vec3], vel: &[Vec3], i: usize, vlim2: f64) -> bool {
    let v2 = vel[i].norm_squared();
    !v2.is_finite() || !pos[i].norm_squared().is_finite() || v2 > vlim2
}

/// What the force pass did about the second half kick.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Kicked {
    /// Not done: the caller kicks.
    No,
    /// Done; an upper bound of the largest squared speed and whether anything is
    /// non-finite (they gate the caller's exact check).
    Bound(f64, bool),
    /// Done, the exact check too, and the next step's kick and drift: the first
    /// offending ball, if any.
    Checked(Option<usize>),
}

/// One step in this many reads the clock between its stages and counts each stage's time
/// that many times over ([`StageClock`]): at 7–9 reads a step the clock was 6 % of a
/// 125-ball step at the paper's dt in `perf` (`__vdso_clock_gettime`). The stages'
/// shares are then estimates from every 16th step (millions of steps in a run); list
/// builds, rare and long, are timed at every build.
pub const STAGE_SAMPLE_STEPS: u64 = 16;

/// The stage clock of one step: running on a sampled step, idle (no clock read) on the
/// others.
pub(crate) struct StageClock(Option<std::time::Instant>);

impl StageClock {
    /// Running when `step` (the step being taken) is a sampled one.
    pub(crate) fn start(step: u64) -> Self {
        StageClock(
            step.is_multiple_of(STAGE_SAMPLE_STEPS)
                .then(std::time::Instant::now),
        )
    }

    /// The stage's seconds since the last lap, scaled to every step (0 when idle), and
    /// restart there.
    pub(crate) fn lap(&mut self) -> f64 {
        match &mut self.0 {
            Some(t) => {
                let now = std::time::Instant::now();
                let s = now.duration_since(*t).as_secs_f64();
                *t = now;
                s * STAGE_SAMPLE_STEPS as f64
            }
            None => 0.0,
        }
    }

    /// Restart a running clock (after a stage timed on its own).
    pub(crate) fn restart(&mut self) {
        if let Some(t) = &mut self.0 {
            *t = std::time::Instant::now();
        }
    }
}

/// Serializable snapshot of the full dynamic state, for checkpoints.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub config: SimConfig,
    pub walls: Vec<Wall>,
    pub particles: Particles,
    pub time_s: f64,
    pub step: u64,
    pub pair_i: Vec<u32>,
    pub pair_j: Vec<u32>,
    pub pair_hist: Vec<Vec3>,
    pub pair_touching: Vec<bool>,
    /// The pairs' normal state (`PairState::dmax`; checkpoint format 5 on).
    pub pair_dmax: Vec<f64>,
    pub wall_state: WallState,
    pub list_ref_pos: Vec<Vec3>,
}

/// The simulation: particles, walls, contact state and the pipeline that steps them.
///
/// Its state is private: read through the accessors, changed through the setters, which
/// keep the invariants (lists rebuilt where a change invalidates them) and refuse a
/// change between a step taken ahead and the next one ([`World::step_ahead`]).
pub struct World {
    config: SimConfig,
    /// Changed only through [`World::set_wall_shape`], which refreshes the wall candidates.
    walls: Vec<Wall>,
    particles: Particles,
    time_s: f64,
    step: u64,
    ball_law: ContactLaw,
    /// The chamber walls' pairing (side and bottom), and the top wall's (the substrate:
    /// the chamber's law and material unless `config.substrate` says otherwise).
    wall_law: ContactLaw,
    substrate_law: ContactLaw,
    neighbors: VerletList,
    pairs: PairState,
    walls_state: WallState,
    events: StepEvents,
    old_i: Vec<u32>,
    old_j: Vec<u32>,
    old_hist: Vec<Vec3>,
    old_touching: Vec<bool>,
    old_dmax: Vec<f64>,
    initialised: bool,
    uniform: Option<Uniform>,
    /// Ball–wall candidates (gap < skin at the last list build) by wall: the balls
    /// (increasing) that may touch wall w.
    wall_balls: Vec<Vec<u32>>,
    /// Scratch of the pair pass (touching pairs, the parallel chunks' events and
    /// buckets).
    pair_scratch: PairScratch,
    /// Scratch of the wall pass: the touching candidates, `n_walls` slots per ball.
    wall_buf: Vec<wall_pass::Pending>,
    /// Largest squared displacement since the last list build (set by the drift).
    displacement2_since_build: f64,
    /// The lists no longer match the skin or the walls: rebuild before the next forces
    /// (a flag of its own: the drift overwrites `displacement2_since_build`).
    lists_stale: bool,
    /// The next step's first half kick and drift are done already, inside the last
    /// step's force assembly ([`World::step_ahead`]).
    ahead: bool,
    /// While `ahead`: the full-step velocity of each ball that touched a wall in the last
    /// step (the others' slots are stale), for [`StepView::step_velocity`].
    step_vel: Vec<Vec3>,
    /// While `ahead`: the same balls' full-step positions, for [`StepView::step_position`].
    step_pos: Vec<Vec3>,
    /// Dedicated threads of the parallel path (created at the first parallel step, sized
    /// by the current rayon pool; see dem/team.rs).
    team: Option<Team>,
    /// The step's threads are shared with other work (a sweep): rayon work stealing
    /// instead of a team.
    shared_threads: bool,
    /// Wall-clock time per stage since the world was made or restored.
    stage_times: StageTimes,
}

fn check_dt(dt_s: f64) -> Result<(), Error> {
    if !dt_s.is_finite() || dt_s <= 0.0 {
        return Err(Error::TimeStep { dt_s });
    }
    Ok(())
}

/// A Verlet skin must be finite and > 0.
fn check_skin(skin_m: f64) -> Result<(), Error> {
    if !skin_m.is_finite() || skin_m <= 0.0 {
        return Err(Error::OutOfRange {
            field: "skin",
            value: skin_m,
            unit: "m",
            allowed: "must be > 0",
        });
    }
    Ok(())
}

/// Contact coefficients of a one-size system, see [`World::uniform_coefs`].
#[derive(Clone, Copy)]
struct Uniform {
    ball: LawCoefs,
    wall: LawCoefs,
    substrate: LawCoefs,
    /// r_i + r_j of every pair.
    rsum: f64,
    radius: f64,
    mass: f64,
    /// The laws these coefficients came from (cache key with radius and mass).
    laws: (ContactLaw, ContactLaw, ContactLaw),
    /// 1 / m and 1 / I of every ball, when they are shared too (the flat integration loops).
    inverse: Option<integrate::UniformInverse>,
}

impl World {
    /// Build a world; returns warnings (e.g. a time step above the stability bound).
    pub fn new(
        config: SimConfig,
        walls: Vec<Wall>,
        particles: Particles,
    ) -> Result<(World, Vec<String>), Error> {
        check_dt(config.dt_s)?;
        check_skin(config.skin_m)?;
        let ball_law = ContactLaw::new(
            &config.law,
            &config.ball_material,
            &config.ball_material,
            false,
        )?;
        let wall_law = ContactLaw::new(
            &config.law,
            &config.ball_material,
            &config.wall_material,
            true,
        )?;
        let substrate_law = match &config.substrate {
            Some(s) => ContactLaw::substrate(&config.law, &config.ball_material, s)?,
            None => wall_law,
        };
        let n = particles.len();
        let nw = walls.len();
        let mut neighbors = VerletList::new(config.skin_m);
        neighbors.range_m = ball_law.range_m;
        let w = World {
            neighbors,
            config,
            walls,
            particles,
            time_s: 0.0,
            step: 0,
            ball_law,
            wall_law,
            substrate_law,
            pairs: PairState::default(),
            walls_state: WallState {
                hist: vec![Vec3::zeros(); n * nw],
                overlap: vec![0.0; n * nw],
                fn_n: vec![0.0; n * nw],
                vn: vec![0.0; n * nw],
                dmax: vec![0.0; n * nw],
            },
            events: StepEvents::default(),
            old_i: Vec::new(),
            old_j: Vec::new(),
            old_hist: Vec::new(),
            old_touching: Vec::new(),
            old_dmax: Vec::new(),
            initialised: false,
            uniform: None,
            wall_balls: Vec::new(),
            pair_scratch: PairScratch::default(),
            wall_buf: Vec::new(),
            displacement2_since_build: f64::INFINITY,
            lists_stale: false,
            ahead: false,
            step_vel: Vec::new(),
            step_pos: Vec::new(),
            team: None,
            shared_threads: false,
            stage_times: StageTimes::default(),
        };
        let warnings = w.dt_warnings(10.0);
        Ok((w, warnings))
    }

    /// Change the time step (e.g. once the contact scales of the built world are known);
    /// returns the same warnings as [`World::new`].
    pub fn set_dt(&mut self, dt_s: f64) -> Result<Vec<String>, Error> {
        check_dt(dt_s)?;
        self.check_not_ahead("dt")?;
        self.config.dt_s = dt_s;
        Ok(self.dt_warnings(10.0))
    }

    /// The walls, in the order of the wall state's columns.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The dynamics' settings (changed only through the setters: [`World::set_dt`],
    /// [`World::set_skin`], [`World::set_frame`], [`World::set_parallel_min_balls`]).
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The balls.
    ///
    /// # Panics
    /// While the world is ahead ([`World::step_ahead`]): positions and velocities are then
    /// the next step's, half done. Read the last step through its [`StepView`] instead.
    pub fn particles(&self) -> &Particles {
        self.assert_not_ahead("the particles");
        &self.particles
    }

    /// Simulated time, s (after the last step).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken since the world was built (a restored world counts on).
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The ball–ball pairing.
    pub fn ball_law(&self) -> &ContactLaw {
        &self.ball_law
    }

    /// The chamber walls' pairing (side and bottom walls).
    pub fn wall_law(&self) -> &ContactLaw {
        &self.wall_law
    }

    /// The top wall's pairing (the substrate; the chamber's unless `config.substrate`).
    pub fn substrate_law(&self) -> &ContactLaw {
        &self.substrate_law
    }

    /// The Verlet list (pairs within the skin at the last build).
    pub fn neighbors(&self) -> &VerletList {
        &self.neighbors
    }

    /// Neighbour-list builds so far: the wall candidates change only when this does.
    pub fn neighbor_builds(&self) -> u64 {
        self.neighbors.builds
    }

    /// The ball–ball contacts' state, by pair of the Verlet list.
    pub fn pairs(&self) -> &PairState {
        &self.pairs
    }

    /// The ball–wall contacts' state, `n_walls` slots per ball (ball i, wall w: slot
    /// `i * n_walls + w`).
    pub fn walls_state(&self) -> &WallState {
        &self.walls_state
    }

    /// What happened in the last step (contact onsets).
    pub fn events(&self) -> &StepEvents {
        &self.events
    }

    /// Wall-clock time per stage since the world was made or restored (the team's
    /// hand-offs as of the last [`World::flush_stage_times`]).
    pub fn stage_times(&self) -> &StageTimes {
        &self.stage_times
    }

    /// The stage times up to now (flushed), and restart them from zero: a caller timing
    /// phases of a run separately.
    pub fn take_stage_times(&mut self) -> StageTimes {
        self.flush_stage_times();
        std::mem::take(&mut self.stage_times)
    }

    /// Replace the stage times (a harness reporting its own sums for the run).
    pub fn set_stage_times(&mut self, t: StageTimes) {
        self.stage_times = t;
    }

    /// Move the frame differently from now on (e.g. the vibration starting after
    /// settling).
    pub fn set_frame(&mut self, frame: FrameMotion) -> Result<(), Error> {
        self.check_not_ahead("the frame motion")?;
        self.config.frame = frame;
        Ok(())
    }

    /// Take the parallel path from this many balls on (the results are the same either
    /// way; any time, also while ahead).
    pub fn set_parallel_min_balls(&mut self, n: usize) {
        self.config.parallel_min_balls = n;
    }

    /// Place ball `i` at `pos` (e.g. a test's initial condition). The lists are rebuilt
    /// before the next force computation; the forces are those of the old position until
    /// then (the next step's first half kick uses them).
    pub fn set_position(&mut self, i: usize, pos: Vec3) -> Result<(), Error> {
        self.check_ball_edit(i, "a ball's position")?;
        self.particles.pos[i] = pos;
        self.lists_stale = true;
        Ok(())
    }

    /// Give ball `i` the velocity `vel` (simulation frame; e.g. a test's kick).
    pub fn set_velocity(&mut self, i: usize, vel: Vec3) -> Result<(), Error> {
        self.check_ball_edit(i, "a ball's velocity")?;
        self.particles.vel[i] = vel;
        Ok(())
    }

    fn check_ball_edit(&self, i: usize, what: &'static str) -> Result<(), Error> {
        let len = self.particles.len();
        if i >= len {
            return Err(Error::NoBall { index: i, len });
        }
        self.check_not_ahead(what)
    }

    /// Refuse to change `what` while ahead: the next step is half taken with the old one.
    fn check_not_ahead(&self, what: &'static str) -> Result<(), Error> {
        if self.ahead {
            return Err(Error::Ahead { what });
        }
        Ok(())
    }

    /// Panic if the world is ahead: `what` would be the next step's, half done.
    fn assert_not_ahead(&self, what: &str) {
        assert!(
            !self.ahead,
            "{what} of a world stepped ahead: positions and velocities are the next step's, \
             half done, until it is taken (read the last step through its StepView)"
        );
    }

    /// Replace wall `k`'s shape (e.g. the lid closing after settling). The ball–wall
    /// candidates are chosen at list builds from the walls as they were, so the lists
    /// are rebuilt before the next force computation: a ball already within the skin of
    /// the new shape is a candidate at once (test: `moved_lid_is_seen_at_once`).
    pub fn set_wall_shape(&mut self, k: usize, shape: WallShape) -> Result<(), Error> {
        self.check_not_ahead("a wall")?;
        let len = self.walls.len();
        let w = self
            .walls
            .get_mut(k)
            .ok_or(Error::NoWall { index: k, len })?;
        w.shape = shape;
        self.lists_stale = true;
        Ok(())
    }

    /// Change the Verlet skin (e.g. with the step: [`skin_for`](super::neighbors::skin_for)); the lists are
    /// rebuilt before the next force computation, so they are valid for the new skin.
    pub fn set_skin(&mut self, skin_m: f64) -> Result<(), Error> {
        check_skin(skin_m)?;
        self.check_not_ahead("the skin")?;
        self.config.skin_m = skin_m;
        self.neighbors.skin_m = skin_m;
        self.lists_stale = true;
        Ok(())
    }

    /// Restore from a checkpoint snapshot; continuing gives the same bits as never stopping.
    pub fn from_snapshot(s: WorldSnapshot) -> Result<World, Error> {
        let (mut w, _) = World::new(s.config, s.walls, s.particles)?;
        w.time_s = s.time_s;
        w.step = s.step;
        w.walls_state = s.wall_state;
        // Written before the normal state existed (elastic walls only): zeros.
        let slots = w.walls_state.overlap.len();
        w.walls_state.dmax.resize(slots, 0.0);
        // Rebuild the same Verlet list (same reference positions), then take the saved
        // per-pair state. Forces and torques come from the snapshot: no recomputation.
        w.neighbors.build(&s.list_ref_pos, &w.particles.radius);
        if w.neighbors.pair_i != s.pair_i || w.neighbors.pair_j != s.pair_j {
            return Err(Error::SnapshotMismatch);
        }
        w.old_i = s.pair_i;
        w.old_j = s.pair_j;
        w.old_hist = s.pair_hist;
        w.old_touching = s.pair_touching;
        w.old_dmax = s.pair_dmax;
        w.restore_pairs();
        w.after_list_build();
        // A world is initialised (its forces computed) by its first step, just before the
        // step count moves on: a snapshot of a world never stepped has no forces yet.
        w.initialised = s.step > 0;
        Ok(w)
    }

    /// The full dynamic state, for a checkpoint.
    ///
    /// # Panics
    /// While the world is ahead ([`World::step_ahead`]): not a state to keep.
    pub fn snapshot(&self) -> WorldSnapshot {
        self.assert_not_ahead("a snapshot");
        WorldSnapshot {
            config: self.config.clone(),
            walls: self.walls.clone(),
            particles: self.particles.clone(),
            time_s: self.time_s,
            step: self.step,
            pair_i: self.neighbors.pair_i.clone(),
            pair_j: self.neighbors.pair_j.clone(),
            pair_hist: self.pairs.hist.clone(),
            pair_touching: self.pairs.touching.clone(),
            pair_dmax: self.pairs.dmax.clone(),
            wall_state: self.walls_state.clone(),
            list_ref_pos: self.neighbors.ref_positions().to_vec(),
        }
    }

    /// Warnings about the time step: above the stability bound of the stiffest pairing,
    /// or fewer than 10 steps across the shortest contact at `v_ref`.
    pub fn dt_warnings(&self, v_ref: f64) -> Vec<String> {
        self.dt_warnings_for(self.config.dt_s, v_ref)
    }

    /// [`World::dt_warnings`] for a time step `dt` other than the world's (e.g. a later
    /// phase's).
    pub fn dt_warnings_for(&self, dt: f64, v_ref: f64) -> Vec<String> {
        let mut out = Vec::new();
        if self.particles.is_empty() {
            return out;
        }
        let (stable, dur) = self.contact_limits(v_ref);
        if dt > stable {
            out.push(format!(
                "dt = {dt:.3e} s exceeds the stability bound {stable:.3e} s of the stiffest contact: expect a blow-up"
            ));
        }
        if dt > dur / 10.0 {
            out.push(format!(
                "dt = {dt:.3e} s resolves the shortest contact ({dur:.3e} s at {v_ref} m/s) with only {:.1} steps; \
                 forces and restitution will be inaccurate (default: {} steps)",
                dur / dt,
                timestep::DEFAULT_STEPS_PER_CONTACT
            ));
        }
        out
    }

    /// (stable dt bound, shortest contact duration) over ball–ball and ball–wall pairings
    /// of the smallest and largest balls, at approach speed v_ref.
    pub fn contact_limits(&self, v_ref: f64) -> (f64, f64) {
        let p = &self.particles;
        let (imin, imax) = {
            let mut a = 0;
            let mut b = 0;
            for i in 0..p.len() {
                if p.radius[i] < p.radius[a] {
                    a = i;
                }
                if p.radius[i] > p.radius[b] {
                    b = i;
                }
            }
            (a, b)
        };
        let mut stable = f64::INFINITY;
        let mut dur = f64::INFINITY;
        for &i in &[imin, imax] {
            for &(law, rj, mj) in &[
                (&self.ball_law, p.radius[i], p.mass[i]),
                (&self.wall_law, f64::INFINITY, f64::INFINITY),
                (&self.substrate_law, f64::INFINITY, f64::INFINITY),
            ] {
                let s = timestep::scales(law, p.radius[i], rj, p.mass[i], mj, v_ref);
                stable = stable.min(s.stable_dt_s);
                dur = dur.min(s.duration_s);
            }
        }
        (stable, dur)
    }

    fn parallel(&self) -> bool {
        self.particles.len() >= self.config.parallel_min_balls
    }

    /// Body acceleration in the simulation frame at time t: gravity minus frame acceleration.
    pub fn body_acceleration(&self, t: f64) -> Vec3 {
        self.config.gravity - Vec3::new(0.0, 0.0, self.config.frame.acceleration(t))
    }

    /// Run the parallel path's phases on rayon's pool (work stealing) instead of a team of
    /// dedicated threads: for a caller that shares the threads with other work, such as a
    /// sweep running several conditions at once. Same results either way.
    pub fn share_threads(&mut self, shared: bool) {
        self.shared_threads = shared;
        if shared {
            self.team = None;
        }
    }

    /// Take the team for this step (created or resized to the current rayon pool; `None`
    /// on the serial path, with one thread, or with shared threads).
    fn take_team(&mut self) -> Option<Team> {
        let threads = rayon::current_num_threads();
        if !self.parallel() || self.shared_threads || threads < 2 {
            return None;
        }
        match self.team.take() {
            Some(t) if t.threads() == threads => Some(t),
            _ => Some(Team::new(threads)),
        }
    }

    /// Bring `stage_times` up to date with the team's hand-off counts (otherwise taken
    /// every 64 steps): for a caller about to read them.
    pub fn flush_stage_times(&mut self) {
        if let Some(t) = &self.team {
            t.take_handoffs(&mut self.stage_times.handoffs);
        }
    }

    /// Advance one time step; the view reads the step's results (the same reads as after
    /// [`World::step_ahead`], one code path for a recorder). Not ahead afterwards.
    pub fn step(&mut self) -> Result<StepView<'_>, StepError> {
        self.step_ahead(false)
    }

    /// Advance one time step; with `next_follows`, also take the next step's first half
    /// kick and drift, part by part inside this step's force assembly while each part's
    /// data are in cache (parallel path, one size; elsewhere the hint is ignored). The
    /// same operations on the same values: the same bits as [`World::step`]. Why: as a
    /// pass of its own, kick + drift is memory traffic and one more hand-off between the
    /// threads per step, and a second thread does not make it faster (docs/performance.md).
    ///
    /// Stepped ahead ([`World::is_ahead`]), the particles' positions and velocities hold
    /// the next step's drifted values until that step. What may be read in between is
    /// what the returned [`StepView`] exposes (time, the walls' contact state, the events,
    /// the full-step velocity and position of the balls on walls, ...); while it lives
    /// the world is borrowed. Afterwards, until the next step, the readers of the
    /// half-stepped state ([`World::particles`], [`World::snapshot`],
    /// [`World::mechanical_energy`]) panic and the setters of the dynamics and the balls
    /// return an error.
    pub fn step_ahead(&mut self, next_follows: bool) -> Result<StepView<'_>, StepError> {
        let team = self.take_team();
        let exec = match &team {
            Some(t) => Exec::Team(t),
            None if self.parallel() && self.shared_threads => Exec::Rayon,
            None => Exec::Serial,
        };
        let r = self.step_on(exec, next_follows);
        self.team = team;
        // Every 64 steps: a few atomics, not a cost per step.
        if self.step.is_multiple_of(64) || r.is_err() {
            self.flush_stage_times();
        }
        r.map(|()| StepView::new(self))
    }

    /// The last step's view without stepping (what [`World::step`] returned; also while
    /// ahead).
    pub fn last_step(&self) -> StepView<'_> {
        StepView::new(self)
    }

    fn step_on(&mut self, exec: Exec, next_follows: bool) -> Result<(), StepError> {
        if !self.initialised {
            self.compute_forces(exec, None, false);
            self.initialised = true;
        }
        let mut clock = StageClock::start(self.step + 1);
        let dt = self.config.dt_s;
        let h = 0.5 * dt;
        if self.ahead {
            // Kick + drift done in the last step's assembly (with the displacement).
            self.ahead = false;
        } else {
            // Kick + drift (dem/integrate.rs), tracking the largest displacement since the
            // last list build.
            // One size (shared 1/m, 1/I; cached at list builds): flat loops, the same bits.
            let inverse = self.uniform.and_then(|u| u.inverse);
            let refs = self.neighbors.ref_positions();
            let max_d2 = match inverse {
                Some(u) => integrate::kick_drift_uniform(&mut self.particles, refs, dt, exec, u),
                None => integrate::kick_drift(&mut self.particles, refs, dt, exec),
            };
            self.displacement2_since_build = max_d2;
        }
        self.time_s += dt;
        self.step += 1;
        self.stage_times.steps += 1;
        self.stage_times.integrate_s += clock.lap();
        let kicked = self.compute_forces(exec, Some(h), next_follows);
        clock.restart();
        let vlim2 = self.config.v_limit_m_per_s * self.config.v_limit_m_per_s;
        let inverse = self.uniform.and_then(|u| u.inverse);
        let p = &mut self.particles;
        let first_bad = match kicked {
            // Checked by the assembly, which stepped ahead (the offending ball's part was
            // left at the full step).
            Kicked::Checked(first) => first,
            k => {
                let (worst, any_bad) = match (k, inverse) {
                    (Kicked::Bound(w, b), _) => (w, b),
                    (_, Some(u)) => integrate::kick_uniform(p, h, u),
                    (_, None) => integrate::kick(p, h, exec),
                };
                // `worst` may be an upper bound: it only gates the exact check.
                let scan = any_bad || worst > vlim2;
                scan.then(|| (0..p.len()).find(|&i| bad_ball(&p.pos, &p.vel, i, vlim2)))
                    .flatten()
            }
        };
        let bad = first_bad.map(|i| {
            let v2 = p.vel[i].norm_squared();
            let what = if v2.is_finite() {
                format!(
                    "speed {:.3e} m/s exceeds the limit {} m/s (kinetic energy blow-up)",
                    v2.sqrt(),
                    self.config.v_limit_m_per_s
                )
            } else {
                "position or velocity is NaN/infinite".to_string()
            };
            (i, what)
        });
        self.stage_times.integrate_s += clock.lap();
        if let Some((ball, what)) = bad {
            // The blown-up state stays (stepped ahead: all parts but the offending ball's
            // drifted); not one to step on.
            self.ahead = false;
            return Err(StepError {
                step: self.step,
                time_s: self.time_s,
                ball,
                what,
            });
        }
        Ok(())
    }

    /// Whether the last step was taken ahead ([`World::step_ahead`]): positions and
    /// velocities are the next step's, half done, until that step.
    pub fn is_ahead(&self) -> bool {
        self.ahead
    }

    /// The time after the next step (what `time_s` will be), s: for a caller deciding
    /// whether to step ahead.
    pub fn next_time_s(&self) -> f64 {
        self.time_s + self.config.dt_s
    }

    /// Balls that may touch wall `w` until the next neighbour-list build (every ball
    /// touching it now is among them), in increasing order. Changes only when
    /// [`World::neighbor_builds`] does.
    pub fn wall_candidates(&self, w: usize) -> &[u32] {
        self.wall_balls.get(w).map_or(&[], |v| v.as_slice())
    }

    /// Number of walls (for indexing [`World::walls_state`]).
    pub fn n_walls(&self) -> usize {
        self.walls.len()
    }

    /// The pairing of the balls with wall `w`: the substrate's for the top wall.
    pub fn wall_law_of(&self, w: usize) -> &ContactLaw {
        if self.walls[w].role == super::walls::WallRole::Top {
            &self.substrate_law
        } else {
            &self.wall_law
        }
    }

    /// The pairings, the one-size coefficients' cache key.
    fn laws(&self) -> (ContactLaw, ContactLaw, ContactLaw) {
        (self.ball_law, self.wall_law, self.substrate_law)
    }

    /// Total mechanical energy in the simulation frame (kinetic + gravitational potential
    /// along -gravity + elastic energy of the normal springs), J. Used by the energy test
    /// (valid for a static frame). Plastic work is not in it (see [`World::plastic_work`]).
    ///
    /// # Panics
    /// While the world is ahead, as [`World::particles`].
    pub fn mechanical_energy(&self) -> f64 {
        let p = self.particles();
        let mut e = p.kinetic_energy();
        let nw = self.walls.len();
        for i in 0..p.len() {
            e -= p.mass[i] * self.config.gravity.dot(&p.pos[i]);
            for w in 0..nw {
                let k = i * nw + w;
                let law = self.wall_law_of(w);
                let (re, rl) = law.radii(p.radius[i], f64::INFINITY);
                let (d, dm) = (self.walls_state.overlap[k], self.walls_state.dmax[k]);
                e += law.normal_potential(d, dm, re, rl);
            }
        }
        for k in 0..self.neighbors.len() {
            let (i, j) = (
                self.neighbors.pair_i[k] as usize,
                self.neighbors.pair_j[k] as usize,
            );
            let (re, rl) = self.ball_law.radii(p.radius[i], p.radius[j]);
            let (d, dm) = (self.pairs.overlap[k], self.pairs.dmax[k]);
            e += self.ball_law.normal_potential(d, dm, re, rl);
        }
        e
    }

    /// Plastic work of the ball–wall contacts now open (J): with the kinetic and elastic
    /// energy it closes the energy balance of a yielding substrate during an impact.
    pub fn plastic_work(&self) -> f64 {
        let p = &self.particles;
        let nw = self.walls.len();
        let mut e = 0.0;
        for i in 0..p.len() {
            for w in 0..nw {
                let dm = self.walls_state.dmax[i * nw + w];
                if dm > 0.0 {
                    let law = self.wall_law_of(w);
                    e += law
                        .plastic(law.radii(p.radius[i], f64::INFINITY).0, dm)
                        .work_j;
                }
            }
        }
        e
    }
}
