//! Contact state kept between steps (per listed pair, per ball–wall candidate) and the
//! step's event counters.

use super::material::harmonic;
use super::state::Vec3;
use serde::{Deserialize, Serialize};

/// Per-pair state, parallel to the Verlet list.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PairState {
    pub hist: Vec<Vec3>,
    pub touching: Vec<bool>,
    /// The law's normal state: the pair's largest overlap so far (m) under a stateful law
    /// ([`ContactForce::STATEFUL`](super::law::ContactForce::STATEFUL)), 0 otherwise and
    /// once apart. Checkpointed (`WorldSnapshot::pair_dmax`).
    pub dmax: Vec<f64>,
    #[serde(skip)]
    pub overlap: Vec<f64>,
    #[serde(skip)]
    pub fn_n: Vec<f64>,
}

/// Per ball–wall state, index `ball * n_walls + wall`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WallState {
    pub hist: Vec<Vec3>,
    pub overlap: Vec<f64>,
    pub fn_n: Vec<f64>,
    /// Normal velocity of the ball's contact point relative to the wall (m/s, negative = approaching).
    pub vn: Vec<f64>,
    /// The law's normal state: the contact's largest overlap so far (m) for a law that
    /// yields, 0 otherwise and once apart. Absent from checkpoints written before it
    /// (elastic walls only): restored as zeros.
    #[serde(default)]
    pub dmax: Vec<f64>,
}

/// Counters of this step's events.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEvents {
    pub ball_ball_onsets: u32,
    /// Sum over new ball–ball contacts of 0.5 m* vn^2 (J).
    pub ball_ball_onset_ke_j: f64,
}

impl StepEvents {
    /// A new ball–ball contact of balls of masses `mi`, `mj` at normal speed `vn`.
    #[inline(always)]
    pub fn onset(&mut self, mi: f64, mj: f64, vn: f64) {
        self.ball_ball_onsets += 1;
        self.ball_ball_onset_ke_j += 0.5 * harmonic(mi, mj) * vn * vn;
    }
}
