//! Does bic's free-fall fill settle under the lid? The room check (`feasibility::room`)
//! asks whether a bed at random close packing leaves room for flight; a DEM fill is
//! looser (frictional balls dropped from a grid), and in a narrow chamber it can bridge
//! and jam above the lid, which the run's settling check then refuses (the decision
//! design met it at 11 x 15 mm and 4 x 20 mm). This estimates the fill's height from the
//! room's bed with the model fitted to bic's own fills (`consts::FILL_BULK_FACTOR`).

use super::{largest_count, to_count, Room};
use crate::consts;
use crate::process::condition::Chamber;
use serde::{Deserialize, Serialize};

/// R/r of the densest known packings of n equal circles (radius r) in a circle (radius
/// R), n = 1..19 (Graham, Lubachevsky et al. 1998, "Dense packings of congruent circles
/// in a circle", Discrete Math. 181; tabulated by E. Friedman, "Circles in Circles"):
/// n balls can lie side by side on the floor iff D/d >= the n-th entry.
const CIRCLES_IN_CIRCLE_R_OVER_R: [f64; 19] = [
    1.0,
    2.0,
    2.154_700_538,
    2.414_213_562,
    2.701_301_617,
    3.0,
    3.0,
    3.304_764_871,
    3.613_025_945,
    3.813_026_497,
    3.923_804_400,
    4.029_602_734,
    4.236_067_977,
    4.328_008_345,
    4.521_356_237,
    4.615_425_000,
    4.792_033_526,
    4.863_703_305,
    4.863_703_305,
];

/// The estimated settled fill.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fill {
    /// Balls one layer on the floor holds (the densest known circle packing; counted up
    /// to 19, so a larger layer reads as 19).
    pub layer_capacity: usize,
    /// Top of the highest ball: d for one layer, else max(d, FILL_BULK_FACTOR h_rcp +
    /// FILL_TOP_PER_D d).
    pub height_m: f64,
    /// H - height.
    pub clearance_m: f64,
    /// consts::FILL_CLEARANCE_M, the fit's RMS error.
    pub required_clearance_m: f64,
    /// The largest count of this d whose fill keeps that clearance (0: none).
    pub max_balls: usize,
    /// ff of `max_balls`.
    pub max_ff: f64,
    /// clearance >= required clearance.
    pub ok: bool,
}

/// Balls of diameter `d_m` that one layer on the floor of the chamber can hold.
pub fn layer_capacity(d_m: f64, chamber: &Chamber) -> usize {
    let ratio = 2.0 * chamber.radius_m / d_m * (1.0 + 1e-12);
    CIRCLES_IN_CIRCLE_R_OVER_R
        .iter()
        .take_while(|&&q| q <= ratio)
        .count()
}

/// The fill of `balls` balls of diameter `d_m`, from the room check's bulk solid
/// fraction `room.phi` (input assumed valid; see `feasibility::check`).
pub fn fill(d_m: f64, balls: usize, chamber: &Chamber, room: &Room) -> Fill {
    let cap = layer_capacity(d_m, chamber);
    let h_ch = chamber.height_m;
    let need = consts::FILL_CLEARANCE_M;
    let per_ball = bulk_per_ball(d_m, chamber, room.phi);
    let height = |n: usize| {
        if n <= cap {
            d_m
        } else {
            let rcp = d_m.max(n as f64 * per_ball);
            d_m.max(consts::FILL_BULK_FACTOR * rcp + consts::FILL_TOP_PER_D * d_m)
        }
    };
    let ok = |n: usize| h_ch - height(n) >= need;
    // The multi-layer branch's closed form, at least the one layer.
    let h_rcp = (h_ch - need - consts::FILL_TOP_PER_D * d_m) / consts::FILL_BULK_FACTOR;
    let max_balls = largest_count(to_count((h_rcp / per_ball).floor()).max(cap), ok);
    let h = height(balls);
    Fill {
        layer_capacity: cap,
        height_m: h,
        clearance_m: h_ch - h,
        required_clearance_m: need,
        max_balls,
        max_ff: max_balls as f64 * std::f64::consts::PI / 6.0 * d_m.powi(3)
            / consts::FF_REFERENCE_VOLUME_M3,
        ok: ok(balls),
    }
}

/// Bed height per ball at random close packing, V_ball / (phi pi R^2).
fn bulk_per_ball(d_m: f64, chamber: &Chamber, phi: f64) -> f64 {
    let v_ball = std::f64::consts::PI / 6.0 * d_m.powi(3);
    v_ball / (phi * std::f64::consts::PI * chamber.radius_m * chamber.radius_m)
}
