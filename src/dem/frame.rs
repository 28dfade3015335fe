//! Motion of the simulation frame (the vibrated chamber) relative to the lab.

use serde::{Deserialize, Serialize};

/// Motion of the simulation frame relative to the lab. The walls are at rest in the
/// simulation frame; a moving frame adds the pseudo-force -m a_frame(t) (exact for a
/// translating frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum FrameMotion {
    Static,
    /// z_frame(t) = A sin(2 pi f (t - t0)) for t >= t0, at rest before.
    VerticalSine {
        amplitude_m: f64,
        frequency_hz: f64,
        start_s: f64,
    },
}

impl FrameMotion {
    fn phase(&self, t: f64) -> Option<(f64, f64, f64)> {
        match *self {
            FrameMotion::Static => None,
            FrameMotion::VerticalSine {
                amplitude_m,
                frequency_hz,
                start_s,
            } => {
                if t < start_s {
                    return None;
                }
                let w = 2.0 * std::f64::consts::PI * frequency_hz;
                Some((amplitude_m, w, w * (t - start_s)))
            }
        }
    }
    /// Frame position z (m) in the lab.
    pub fn displacement(&self, t: f64) -> f64 {
        self.phase(t).map_or(0.0, |(a, _, p)| a * p.sin())
    }
    /// Frame velocity dz/dt (m/s) in the lab.
    pub fn velocity(&self, t: f64) -> f64 {
        self.phase(t).map_or(0.0, |(a, w, p)| a * w * p.cos())
    }
    /// Frame acceleration (m/s^2) in the lab.
    pub fn acceleration(&self, t: f64) -> f64 {
        self.phase(t).map_or(0.0, |(a, w, p)| -a * w * w * p.sin())
    }
}
