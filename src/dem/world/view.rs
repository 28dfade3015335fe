//! What may be read of a world between a step and the next: [`StepView`].

use super::{ContactLaw, StepEvents, Vec3, WallState, World};

/// The results of the last step, as far as they may be read before the next one: the
/// view a step returns ([`World::step`], [`World::step_ahead`]).
///
/// A step taken ahead leaves the particles' positions and velocities at the next step's
/// drifted values; everything this view exposes is the last step's all the same: the
/// time, the walls' contact state, the step's events, the wall candidates and the list
/// builds, the full-step velocity and position of the balls on walls, and the constants
/// (the balls' radii and masses, the walls' laws). It borrows the world, so nothing else
/// of it can be read while it lives; afterwards the world's accessors of the half-stepped
/// state refuse ([`World::particles`]) until the next step. After a plain step the view
/// reads the same values, so a recorder has one code path.
#[derive(Clone, Copy)]
pub struct StepView<'a> {
    w: &'a World,
}

impl<'a> StepView<'a> {
    pub(super) fn new(w: &'a World) -> Self {
        StepView { w }
    }

    /// Whether the step was taken ahead (the next step's kick and drift done already).
    #[inline]
    pub fn is_ahead(&self) -> bool {
        self.w.ahead
    }

    /// Simulated time at the end of the step, s.
    #[inline]
    pub fn time_s(&self) -> f64 {
        self.w.time_s
    }

    /// Steps taken, this one included.
    #[inline]
    pub fn step_count(&self) -> u64 {
        self.w.step
    }

    /// Number of balls.
    #[inline]
    pub fn n_balls(&self) -> usize {
        self.w.particles.len()
    }

    /// Number of walls (the wall state's slots per ball).
    #[inline]
    pub fn n_walls(&self) -> usize {
        self.w.walls.len()
    }

    /// Ball `i`'s radius, m (constant).
    #[inline]
    pub fn radius(&self, i: usize) -> f64 {
        self.w.particles.radius[i]
    }

    /// Ball `i`'s mass, kg (constant).
    #[inline]
    pub fn mass(&self, i: usize) -> f64 {
        self.w.particles.mass[i]
    }

    /// The ball–wall contacts' state at the end of the step ([`World::walls_state`]).
    #[inline]
    pub fn walls_state(&self) -> &'a WallState {
        &self.w.walls_state
    }

    /// What happened in the step.
    #[inline]
    pub fn events(&self) -> &'a StepEvents {
        &self.w.events
    }

    /// Balls that may touch wall `w` until the next list build ([`World::wall_candidates`]).
    #[inline]
    pub fn wall_candidates(&self, w: usize) -> &'a [u32] {
        self.w.wall_candidates(w)
    }

    /// Neighbour-list builds so far ([`World::neighbor_builds`]).
    #[inline]
    pub fn neighbor_builds(&self) -> u64 {
        self.w.neighbors.builds
    }

    /// The pairing of the balls with wall `w` ([`World::wall_law_of`]).
    #[inline]
    pub fn wall_law_of(&self, w: usize) -> &'a ContactLaw {
        self.w.wall_law_of(w)
    }

    /// Ball `i`'s velocity at the end of the step (a recorder's impact energy).
    ///
    /// # Panics
    /// Ahead, for a ball that touches no wall: only those balls' full-step values are
    /// kept.
    #[inline]
    pub fn step_velocity(&self, i: usize) -> Vec3 {
        self.at_step(i, &self.w.step_vel, &self.w.particles.vel)
    }

    /// Ball `i`'s position at the end of the step (a recorder's impact point).
    ///
    /// # Panics
    /// Ahead, for a ball that touches no wall, as [`StepView::step_velocity`].
    #[inline]
    pub fn step_position(&self, i: usize) -> Vec3 {
        self.at_step(i, &self.w.step_pos, &self.w.particles.pos)
    }

    /// `kept[i]` (kept by the assembly for the balls on walls) while ahead, else `now[i]`.
    #[inline]
    fn at_step(&self, i: usize, kept: &[Vec3], now: &[Vec3]) -> Vec3 {
        if self.w.ahead {
            let nw = self.n_walls();
            let slots = &self.w.walls_state.overlap[i * nw..(i + 1) * nw];
            assert!(
                slots.iter().any(|&d| d > 0.0),
                "ball {i}'s full-step state read ahead: the ball touches no wall"
            );
            kept[i]
        } else {
            now[i]
        }
    }
}
