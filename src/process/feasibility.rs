//! Feasibility of a condition: can N balls of diameter d be placed in the chamber without
//! overlap at all (FIT), and does their bed at rest leave them room to fly (ROOM)?
//!
//! One entry point, [`check`] (never panics, also for NaN, 0 or infinite input), and the
//! convenience [`require`] for a resolved [`Condition`]. Everything inside is SI (metres);
//! millimetres appear only in the messages.
//!
//! FIT. A ball's centre must lie in the *centre region*, the cylinder of radius
//! rho = R - d/2 and height h = H - d (z from d/2 to H - d/2). The verdict is
//! [`FitVerdict::Fits`] when a placement of at least N centres was *constructed* (actual
//! positions, see [`placement`]), [`FitVerdict::DoesNotFit`] when a *proven* upper bound
//! ([`upper_bound`]) is below N, and [`FitVerdict::Unknown`] otherwise; an unknown does not
//! pass. Touching counts as non-overlapping: two centres at distance >= d (1 - [`TOUCH_TOL`])
//! are accepted, and so is a centre up to `TOUCH_TOL * d` outside the centre region. The
//! constructions keep within half that tolerance, and the bounds are proven for the
//! tolerant problem, so a construction can never contradict a bound.
//!
//! ROOM. The balls at rest form a bed at random packing whose bulk solid fraction `phi`
//! depends on d/D through the wall effect ([`packing_fraction_dixon`]); the bed stands
//! h_bed = max(d, N (pi/6) d^3 / (phi pi R^2)) high and must leave at least
//! max(d/2, [`consts::MIN_FREE_HEIGHT_FRACTION`] H) free above it.
//!
//! At least as strict as a cap of 0.60 on the solid fraction of the chamber volume (the
//! bound `Condition::new` applied before this check existed), for every d: a feasible
//! condition has h_bed <= (1 - 0.25) H, so N V_ball <= 0.75 phi V_chamber; phi <= 0.60
//! for d/D <= 0.94 and never exceeds 2/3 (a sphere in its circumscribed cylinder, at
//! d/D = 1), so N V_ball <= 0.5 V_chamber (0.45 V_chamber for d/D <= 0.94).

use crate::consts;
use crate::process::condition::{Chamber, Condition};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

mod construct;
mod fill;
use construct::{best_construction, Geo};
pub use fill::{layer_capacity, Fill};

/// Relative tolerance of "touching": centres at distance >= d (1 - TOUCH_TOL) do not
/// overlap, and a centre up to TOUCH_TOL d outside the centre region counts as inside.
pub const TOUCH_TOL: f64 = 1e-9;

/// The constructions keep within half the tolerance, so that rounding never takes a
/// constructed placement past [`TOUCH_TOL`].
const BUILD_TOL: f64 = 0.5 * TOUCH_TOL;

/// The ring construction (few balls per layer, each ball dropped onto those below) is
/// tried only while rho <= RINGS_MAX_RHO_OVER_D d; its cost grows as the square of the
/// number of balls placed, and for smaller balls the lattices do better anyway.
const RINGS_MAX_RHO_OVER_D: f64 = 4.0;

/// The ring construction stops at this many balls (cost ~ its square per variant); it
/// matters only in chambers much taller than wide (the default chamber holds fewer than
/// 900 balls of the >= 4.44 mm that the ring construction is tried for). Stopping early
/// can only turn a Fits into an Unknown, never the reverse.
const RINGS_MAX_BALLS: usize = 2000;

/// Lattice sites are counted row by row; beyond this many rows per layer (balls below
/// ~1/100,000 of the chamber) only the O(1) inscribed-square count is used.
const MAX_LATTICE_ROWS: f64 = 2.0e5;

// ---------------------------------------------------------------------------------------
// Result types
// ---------------------------------------------------------------------------------------

/// The region a ball's centre may occupy: radius R - d/2, z from d/2 to H - d/2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CentreRegion {
    pub radius_m: f64,
    pub z_min_m: f64,
    pub z_max_m: f64,
}

impl CentreRegion {
    pub fn new(d_m: f64, chamber: &Chamber) -> CentreRegion {
        CentreRegion {
            radius_m: chamber.radius_m - 0.5 * d_m,
            z_min_m: 0.5 * d_m,
            z_max_m: chamber.height_m - 0.5 * d_m,
        }
    }

    pub fn height_m(&self) -> f64 {
        self.z_max_m - self.z_min_m
    }
}

/// How a placement was constructed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Square layers d apart; in each, the sites of a square grid of pitch d that lie in
    /// the square inscribed in the centre disc (an O(1) count: the fast path for small
    /// balls).
    InscribedSquare,
    /// Square layers d apart; all sites of a square grid of pitch d in the centre disc.
    SquareLayers,
    /// Square layers d/sqrt(2) apart, every other one shifted by (d/2, d/2) (fcc seen on
    /// its (100) face).
    SquareStaggered,
    /// Hexagonal layers d sqrt(2/3) apart stacked ABAB (the two best of the three stacking
    /// positions).
    HexHcp,
    /// Hexagonal layers d sqrt(2/3) apart stacked ABCABC.
    HexFcc,
    /// Layers of concentric rings (k balls on a circle of radius rho, the most that fit,
    /// then rho - d, ...; optionally one on the axis), each layer rotated against the one
    /// below and every ball dropped to the lowest height that clears the balls already
    /// placed.
    Rings,
}

impl Method {
    /// The name as in JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::InscribedSquare => "inscribed_square",
            Method::SquareLayers => "square_layers",
            Method::SquareStaggered => "square_staggered",
            Method::HexHcp => "hex_hcp",
            Method::HexFcc => "hex_fcc",
            Method::Rings => "rings",
        }
    }
}

/// A constructed placement: centre positions (x, y, z) in metres, z from the floor and
/// (x, y) from the chamber axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub method: Method,
    /// Which origin offset, stacking or ring layout of the method.
    pub variant: String,
    pub positions: Vec<[f64; 3]>,
}

/// A proven upper bound on the number of balls; each variant's doc carries its proof.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "bound", rename_all = "snake_case")]
pub enum Bound {
    /// (a) One ball fits iff rho >= 0 and h >= 0. Proof: its centre must lie in the
    /// centre region, which is empty otherwise (and any point of it will do).
    SingleBall,
    /// (b) If d > 2 rho, N <= 1 + floor(h / s_z) with s_z = sqrt(d^2 - (2 rho)^2). Proof:
    /// two centres are at most 2 rho apart horizontally, so they need |dz| >= s_z; sorted
    /// by z, the N centres then span at least (N - 1) s_z <= h.
    VerticalSeparation { s_z_m: f64 },
    /// (c) If d > h, N <= floor(((rho + s/2) / (s/2))^2) with s = sqrt(d^2 - h^2). Proof:
    /// |dz| <= h, so two centres are >= s apart horizontally; the discs of radius s/2
    /// round their projections are disjoint and lie in the disc of radius rho + s/2.
    HorizontalSeparation { s_xy_m: f64 },
    /// (d) N (pi/6) d^3 <= pi R^2 H. Proof: the balls are disjoint and lie inside the
    /// chamber (the centre region enlarged by d/2).
    Volume,
}

impl Bound {
    fn name(&self) -> &'static str {
        match self {
            Bound::SingleBall => "a single ball's centre",
            Bound::VerticalSeparation { .. } => "vertical separation",
            Bound::HorizontalSeparation { .. } => "horizontal separation",
            Bound::Volume => "volume",
        }
    }
}

/// The tightest proven bound that applies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProvenBound {
    #[serde(flatten)]
    pub bound: Bound,
    pub max_balls: usize,
}

/// Can N balls be placed without overlap?
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum FitVerdict {
    /// A placement of `constructed` >= N balls was built (lattices count all their sites;
    /// the ring construction stops at N).
    Fits {
        method: Method,
        variant: String,
        constructed: usize,
    },
    /// A proven bound allows at most `max_balls` < N.
    DoesNotFit {
        #[serde(flatten)]
        bound: Bound,
        max_balls: usize,
    },
    /// Neither: the constructions placed only `constructed` < N and the tightest bound
    /// allows `upper_bound` >= N. Does not pass.
    Unknown {
        constructed: usize,
        upper_bound: usize,
        #[serde(flatten)]
        bound: Bound,
    },
}

/// Does the bed at rest leave the balls room to fly?
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Room {
    /// Bulk solid fraction of the bed at random packing (Dixon 1988, d/D).
    pub phi: f64,
    /// max(d, N V_ball / (phi pi R^2)).
    pub bed_height_m: f64,
    /// H - bed height (negative when the bed does not fit).
    pub free_height_m: f64,
    /// max(d/2, MIN_FREE_HEIGHT_FRACTION H).
    pub required_free_height_m: f64,
    /// The bed at random packing fits under the lid (bed height <= H).
    pub fits_at_random_packing: bool,
    /// The largest ball count of this d that leaves the required room (0: none does).
    pub max_balls: usize,
    /// ff of `max_balls` (ff = N V_ball / consts::FF_REFERENCE_VOLUME_M3).
    pub max_ff: f64,
    /// free height >= required free height.
    pub ok: bool,
}

/// The input an [`InputError`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Field {
    #[serde(rename = "d")]
    D,
    #[serde(rename = "balls")]
    Balls,
    #[serde(rename = "chamber radius")]
    ChamberRadius,
    #[serde(rename = "chamber height")]
    ChamberHeight,
}

impl Field {
    pub fn as_str(&self) -> &'static str {
        match self {
            Field::D => "d",
            Field::Balls => "balls",
            Field::ChamberRadius => "chamber radius",
            Field::ChamberHeight => "chamber height",
        }
    }
}

/// An input that cannot be checked at all.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputError {
    pub field: Field,
    pub reason: String,
}

/// The outcome of [`check`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feasibility {
    pub d_m: f64,
    pub balls: usize,
    pub chamber: Chamber,
    /// Some when an input is invalid; `fit` and `room` are then None.
    pub input_error: Option<InputError>,
    pub fit: Option<FitVerdict>,
    pub room: Option<Room>,
    /// Whether bic's free-fall fill settles under the lid (None with `input_error`).
    #[serde(default)]
    pub fill: Option<Fill>,
}

impl Feasibility {
    /// Valid input, shown to fit, room to move, and a fill that settles under the lid.
    pub fn is_feasible(&self) -> bool {
        self.input_error.is_none()
            && matches!(self.fit, Some(FitVerdict::Fits { .. }))
            && self.room.is_some_and(|r| r.ok)
            && self.fill.is_some_and(|f| f.ok)
    }

    /// The field to blame when infeasible: the input's, else "d" when no count of this d
    /// is feasible (not even one ball fits, or one ball leaves no room), else "balls".
    pub fn field(&self) -> Option<&'static str> {
        if self.is_feasible() {
            return None;
        }
        if let Some(e) = &self.input_error {
            return Some(e.field.as_str());
        }
        let fit_none = matches!(self.fit, Some(FitVerdict::DoesNotFit { max_balls: 0, .. }));
        let room_none = self.room.is_some_and(|r| !r.ok && r.max_balls == 0);
        let fill_none = self.fill.is_some_and(|f| !f.ok && f.max_balls == 0);
        Some(if fit_none || room_none || fill_none {
            "d"
        } else {
            "balls"
        })
    }

    /// Why the condition is refused (numbers in mm), None when feasible.
    pub fn refusal(&self) -> Option<String> {
        if self.is_feasible() {
            return None;
        }
        if let Some(e) = &self.input_error {
            return Some(format!("invalid {}: {}", e.field.as_str(), e.reason));
        }
        let mut parts = Vec::new();
        if let Some(f) = &self.fit {
            if let Some(s) = fit_refusal(self.d_m, self.balls, &self.chamber, f) {
                parts.push(s);
            }
        }
        // When not even one ball fits, the room adds nothing.
        let no_ball = matches!(
            self.fit,
            Some(FitVerdict::DoesNotFit {
                bound: Bound::SingleBall,
                ..
            })
        );
        if let Some(r) = self.room.as_ref().filter(|_| !no_ball) {
            if !r.ok {
                parts.push(room_refusal(self.d_m, self.balls, &self.chamber, r));
            } else if let Some(f) = self.fill.as_ref().filter(|f| !f.ok) {
                // Only when the room passes: a bed without room says enough.
                parts.push(fill_refusal(self.d_m, self.balls, &self.chamber, f));
            }
        }
        Some(parts.join("; also, "))
    }
}

/// One line: "feasible: ..." with the construction and the room, or "infeasible: " and
/// the refusal.
impl fmt::Display for Feasibility {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.is_feasible() {
            return write!(f, "infeasible: {}", self.refusal().unwrap_or_default());
        }
        let (Some(FitVerdict::Fits { method, .. }), Some(r), Some(fl)) =
            (&self.fit, &self.room, &self.fill)
        else {
            return write!(f, "feasible");
        };
        let (max, max_ff) = if fl.max_balls < r.max_balls {
            (fl.max_balls, fl.max_ff)
        } else {
            (r.max_balls, r.max_ff)
        };
        write!(
            f,
            "feasible: {} placed by construction ({}); the bed at random packing (phi = {:.3}, \
             Dixon 1988) stands {:.1} mm and leaves {:.1} mm of {:.1} mm free (needs >= {:.1} mm); \
             a free-fall fill stands about {:.1} mm (at most {}, ff <= {:.3})",
            balls_of(self.balls, self.d_m),
            method.as_str(),
            r.phi,
            r.bed_height_m * 1e3,
            r.free_height_m * 1e3,
            self.chamber.height_m * 1e3,
            r.required_free_height_m * 1e3,
            fl.height_m * 1e3,
            balls_of(max, self.d_m),
            max_ff
        )
    }
}

/// A refused condition, naming the field ("d", "balls", or an invalid input's) and the
/// reason in millimetres; the whole check rides along.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Infeasible {
    pub field: &'static str,
    pub reason: String,
    pub feasibility: Box<Feasibility>,
}

impl fmt::Display for Infeasible {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "infeasible {}: {}", self.field, self.reason)
    }
}

impl std::error::Error for Infeasible {}

// ---------------------------------------------------------------------------------------
// Entry points
// ---------------------------------------------------------------------------------------

/// Do `balls` balls of diameter `d_m` fit the chamber, and can they still move? Never
/// panics; NaN, infinite, zero or negative input gives an `input_error`.
pub fn check(d_m: f64, balls: usize, chamber: &Chamber) -> Feasibility {
    let mut out = Feasibility {
        d_m,
        balls,
        chamber: *chamber,
        input_error: None,
        fit: None,
        room: None,
        fill: None,
    };
    if let Some(e) = input_error(d_m, balls, chamber) {
        out.input_error = Some(e);
        return out;
    }
    out.fit = Some(fit(d_m, balls, chamber));
    let r = room(d_m, balls, chamber);
    out.fill = Some(fill::fill(d_m, balls, chamber, &r));
    out.room = Some(r);
    out
}

/// [`check`] for a resolved condition: Ok(the check) when feasible, else [`Infeasible`].
pub fn require(c: &Condition) -> Result<Feasibility, Infeasible> {
    let f = check(c.diameter_m, c.balls, &c.chamber);
    if f.is_feasible() {
        return Ok(f);
    }
    Err(Infeasible {
        field: f.field().unwrap_or("balls"),
        reason: f.refusal().unwrap_or_default(),
        feasibility: Box::new(f),
    })
}

/// The largest feasible ball count of diameter `d_m` (0 when none is, or the input is
/// invalid): the smallest of the room's limit, the fill's and the largest constructed
/// placement. Feasibility is monotone in N, so every count up to it is feasible.
pub fn max_feasible_balls(d_m: f64, chamber: &Chamber) -> usize {
    if input_error(d_m, 1, chamber).is_some() {
        return 0;
    }
    let r = room(d_m, 1, chamber);
    let k = r.max_balls.min(fill::fill(d_m, 1, chamber, &r).max_balls);
    if k == 0 {
        return 0;
    }
    let built = best_construction(d_m, chamber, k).map_or(0, |c| c.count);
    k.min(built)
}

/// The fit verdict alone (input assumed valid; see [`check`]).
pub fn fit(d_m: f64, balls: usize, chamber: &Chamber) -> FitVerdict {
    let ub = upper_bound(d_m, chamber);
    if balls > ub.max_balls {
        return FitVerdict::DoesNotFit {
            bound: ub.bound,
            max_balls: ub.max_balls,
        };
    }
    match best_construction(d_m, chamber, balls) {
        Some(c) if c.count >= balls => FitVerdict::Fits {
            method: c.method,
            variant: c.variant,
            constructed: c.count,
        },
        c => FitVerdict::Unknown {
            constructed: c.map_or(0, |c| c.count),
            upper_bound: ub.max_balls,
            bound: ub.bound,
        },
    }
}

/// The construction [`fit`] uses, with its positions: the first method that places at
/// least `cap` balls (positions truncated to `cap`), else the best of all methods in full.
/// None when the centre region is empty. `cap = usize::MAX` gives the largest placement
/// the constructions find.
pub fn placement(d_m: f64, chamber: &Chamber, cap: usize) -> Option<Placement> {
    if input_error(d_m, 1, chamber).is_some() {
        return None;
    }
    let c = best_construction(d_m, chamber, cap)?;
    let g = Geo::new(d_m, chamber);
    let positions = c.plan.positions(&g, cap);
    Some(Placement {
        method: c.method,
        variant: c.variant,
        positions,
    })
}

/// The tightest of the proven bounds (a)-(d) (see [`Bound`]) for the tolerant problem
/// (distances >= d (1 - TOUCH_TOL), centres within TOUCH_TOL d of the region).
pub fn upper_bound(d_m: f64, chamber: &Chamber) -> ProvenBound {
    let d = d_m * (1.0 - TOUCH_TOL);
    let r = CentreRegion::new(d_m, chamber);
    let rho = r.radius_m + TOUCH_TOL * d_m;
    let h = r.height_m() + 2.0 * TOUCH_TOL * d_m;
    if !(rho >= 0.0 && h >= 0.0) {
        return ProvenBound {
            bound: Bound::SingleBall,
            max_balls: 0,
        };
    }
    // (d) volume: balls of radius d/2 round centres within rho, h.
    let vol = 6.0 * (rho + 0.5 * d).powi(2) * (h + d) / d.powi(3);
    let mut best = ProvenBound {
        bound: Bound::Volume,
        max_balls: to_count(vol.floor()),
    };
    let mut consider = |b: Bound, n: f64| {
        let n = to_count(n.floor());
        if n < best.max_balls {
            best = ProvenBound {
                bound: b,
                max_balls: n,
            };
        }
    };
    if d > 2.0 * rho {
        let s_z = (d * d - 4.0 * rho * rho).sqrt();
        consider(Bound::VerticalSeparation { s_z_m: s_z }, 1.0 + h / s_z);
    }
    if d > h {
        let s = (d * d - h * h).sqrt();
        consider(
            Bound::HorizontalSeparation { s_xy_m: s },
            ((rho + 0.5 * s) / (0.5 * s)).powi(2),
        );
    }
    best
}

/// Bulk solid fraction phi = 1 - epsilon of a randomly packed bed of equal spheres in a
/// cylinder, from the ratio x = d/D of sphere to cylinder diameter: the wall-effect
/// voidage correlation of A. G. Dixon, "Correlations for wall and particle shape effects
/// on fixed bed bulk voidage", Can. J. Chem. Eng. 66 (1988) 705-708, *as quoted in
/// secondary sources* (the coefficients were not checked against the original here):
///
/// - epsilon = 0.4 + 0.05 x + 0.412 x^2 for x <= 0.5,
/// - epsilon = 0.528 + 2.464 (x - 0.5) for 0.5 <= x <= 0.536,
/// - epsilon = 1 - 0.667 x^3 (2x - 1)^(-1/2) for x >= 0.536.
///
/// The three branches meet at 0.5 and 0.536 to within 1e-3 (a check the quoted numbers
/// pass), phi is 0.6 at x = 0, falls to 0.32 near x = 0.65 and rises to 0.667 at x = 1
/// (one sphere per height d in a cylinder of its own diameter: 2/3). Beyond x = 1 (a ball wider than the cylinder; the fit check refuses it anyway)
/// the value at x = 1 is used; x <= 0 or NaN gives the large-container value 0.6.
pub fn packing_fraction_dixon(x: f64) -> f64 {
    let x = if x.is_finite() && x > 0.0 {
        x.min(1.0)
    } else {
        0.0
    };
    let eps = if x <= 0.5 {
        0.4 + 0.05 * x + 0.412 * x * x
    } else if x <= 0.536 {
        0.528 + 2.464 * (x - 0.5)
    } else {
        1.0 - 0.667 * x.powi(3) / (2.0 * x - 1.0).sqrt()
    };
    (1.0 - eps).clamp(0.0, 1.0)
}

/// The room verdict alone (input assumed valid; see [`check`]).
pub fn room(d_m: f64, balls: usize, chamber: &Chamber) -> Room {
    let h_ch = chamber.height_m;
    let area = PI * chamber.radius_m * chamber.radius_m;
    let v_ball = PI / 6.0 * d_m.powi(3);
    let phi = packing_fraction_dixon(d_m / (2.0 * chamber.radius_m));
    let required = (0.5 * d_m).max(consts::MIN_FREE_HEIGHT_FRACTION * h_ch);
    let bed = |n: usize| d_m.max(n as f64 * v_ball / (phi * area));
    let ok = |n: usize| h_ch - bed(n) >= required;
    let guess = to_count(((h_ch - required) * phi * area / v_ball).floor());
    let max_balls = largest_count(guess, ok);
    let bed_height_m = bed(balls);
    Room {
        phi,
        bed_height_m,
        free_height_m: h_ch - bed_height_m,
        required_free_height_m: required,
        fits_at_random_packing: bed_height_m <= h_ch,
        max_balls,
        max_ff: max_balls as f64 * v_ball / consts::FF_REFERENCE_VOLUME_M3,
        ok: ok(balls),
    }
}

/// The largest count N with `ok(N)` for a predicate monotone in N (0 when `ok(1)` is
/// false), from a closed-form `guess`: a few steps each way to agree with the predicate
/// at its edge (a bounded number: beyond 2^53 balls consecutive counts are the same
/// float, and the closed forms are exact to within a few counts below that).
fn largest_count(guess: usize, ok: impl Fn(usize) -> bool) -> usize {
    if !ok(1) {
        return 0;
    }
    let mut k = guess.max(1);
    for _ in 0..16 {
        if k > 1 && !ok(k) {
            k -= 1;
        }
    }
    for _ in 0..16 {
        if k < usize::MAX && ok(k + 1) {
            k += 1;
        }
    }
    k
}

// ---------------------------------------------------------------------------------------
// Messages
// ---------------------------------------------------------------------------------------

/// Millimetres with up to 3 decimals, trailing zeros dropped ("25", "7.5", "12.649").
fn mm(x_m: f64) -> String {
    let s = format!("{:.3}", x_m * 1e3);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn balls_of(n: usize, d_m: f64) -> String {
    format!(
        "{n} {} of {} mm",
        if n == 1 { "ball" } else { "balls" },
        mm(d_m)
    )
}

fn chamber_mm(c: &Chamber) -> String {
    format!(
        "the {:.1} mm x {:.1} mm chamber (diameter x height)",
        c.radius_m * 2e3,
        c.height_m * 1e3
    )
}

fn fit_refusal(d_m: f64, n: usize, c: &Chamber, v: &FitVerdict) -> Option<String> {
    let r = CentreRegion::new(d_m, c);
    let what = balls_of(n, d_m);
    match v {
        FitVerdict::Fits { .. } => None,
        FitVerdict::DoesNotFit { bound, max_balls } => Some(match bound {
            Bound::SingleBall => format!(
                "a ball of {} mm does not fit {}: d must be <= {} mm",
                mm(d_m),
                chamber_mm(c),
                mm((2.0 * c.radius_m).min(c.height_m))
            ),
            Bound::VerticalSeparation { s_z_m } => format!(
                "{what} do not fit {}: the ball is wider than twice the {} mm radius its \
                 centre can take, so any two centres must be >= {} mm apart in height, and \
                 the {} mm of height the centres can take holds at most {max_balls} (proven \
                 bound)",
                chamber_mm(c),
                mm(r.radius_m),
                mm(*s_z_m),
                mm(r.height_m())
            ),
            Bound::HorizontalSeparation { s_xy_m } => format!(
                "{what} do not fit {}: the ball is taller than the {} mm of height its \
                 centre can take, so any two centres must be >= {} mm apart horizontally, \
                 and the {} mm radius the centres can take holds at most {max_balls} \
                 (proven bound)",
                chamber_mm(c),
                mm(r.height_m()),
                mm(*s_xy_m),
                mm(r.radius_m)
            ),
            Bound::Volume => format!(
                "{what} do not fit {}: their volume ({:.2} cm^3) exceeds the chamber's \
                 ({:.2} cm^3), which holds at most {max_balls} (proven bound)",
                chamber_mm(c),
                n as f64 * PI / 6.0 * d_m.powi(3) * 1e6,
                c.volume_m3() * 1e6
            ),
        }),
        FitVerdict::Unknown {
            constructed,
            upper_bound,
            bound,
        } => Some(format!(
            "could not show that {what} fit {}: a constructive placement found only \
             {constructed}; no proof either way (the tightest proven bound, {}, allows \
             {upper_bound}; centres within {} mm of the axis and {} mm of height)",
            chamber_mm(c),
            bound.name(),
            mm(r.radius_m),
            mm(r.height_m())
        )),
    }
}

fn room_refusal(d_m: f64, n: usize, c: &Chamber, r: &Room) -> String {
    let head = format!(
        "a bed of {} at random packing (phi = {:.3}, Dixon 1988)",
        balls_of(n, d_m),
        r.phi
    );
    let body = if r.fits_at_random_packing {
        format!(
            "{head} stands {:.1} mm high and leaves {:.1} mm of the {:.1} mm chamber for \
             flight; needs >= {:.1} mm",
            r.bed_height_m * 1e3,
            r.free_height_m * 1e3,
            c.height_m * 1e3,
            r.required_free_height_m * 1e3
        )
    } else {
        format!(
            "{head} would stand {:.1} mm high: does not fit at random packing in the \
             {:.1} mm chamber, which must leave >= {:.1} mm for flight",
            r.bed_height_m * 1e3,
            c.height_m * 1e3,
            r.required_free_height_m * 1e3
        )
    };
    let limit = if r.max_balls == 0 {
        // One layer stands d high and needs max(d/2, f H) above it.
        let f = consts::MIN_FREE_HEIGHT_FRACTION;
        let d_max = (c.height_m * (1.0 - f)).min(c.height_m * 2.0 / 3.0);
        format!(
            "no count of {} mm balls leaves that room: d must be <= {} mm",
            mm(d_m),
            mm(d_max)
        )
    } else {
        at_most(r.max_balls, r.max_ff)
    };
    format!("{body} ({limit})")
}

/// "at most 9 balls, ff <= 0.363": a check's largest count.
fn at_most(n: usize, ff: f64) -> String {
    format!(
        "at most {n} ball{}, ff <= {ff:.3}",
        if n == 1 { "" } else { "s" }
    )
}

fn fill_refusal(d_m: f64, n: usize, c: &Chamber, f: &Fill) -> String {
    let limit = if f.max_balls == 0 {
        format!("no count of {} mm balls settles low enough", mm(d_m))
    } else {
        at_most(f.max_balls, f.max_ff)
    };
    let place = if f.clearance_m < 0.0 {
        format!("{:.1} mm above", -f.clearance_m * 1e3)
    } else {
        format!("only {:.1} mm under", f.clearance_m * 1e3)
    };
    format!(
        "a free-fall fill of {} (bic's settling, as fitted to 148 of its DEM fills; \
         docs/process.md) would stand about {:.1} mm high, {place} the {:.1} mm lid; it must \
         stay >= {:.1} mm under it, or it jams above the lid in a share of seeds ({limit})",
        balls_of(n, d_m),
        f.height_m * 1e3,
        c.height_m * 1e3,
        f.required_clearance_m * 1e3
    )
}

fn input_error(d_m: f64, balls: usize, c: &Chamber) -> Option<InputError> {
    let bad = |v: f64| !v.is_finite() || v <= 0.0;
    let e = |field: Field, reason: String| Some(InputError { field, reason });
    if bad(c.radius_m) {
        return e(
            Field::ChamberRadius,
            format!("{} mm; allowed: a finite number > 0 mm", c.radius_m * 1e3),
        );
    }
    if bad(c.height_m) {
        return e(
            Field::ChamberHeight,
            format!("{} mm; allowed: a finite number > 0 mm", c.height_m * 1e3),
        );
    }
    if bad(d_m) {
        return e(
            Field::D,
            format!("{} mm; allowed: a finite number > 0 mm", d_m * 1e3),
        );
    }
    if balls == 0 {
        return e(Field::Balls, "0; allowed: an integer >= 1".into());
    }
    None
}

fn to_count(x: f64) -> usize {
    if x.is_nan() || x <= 0.0 {
        0
    } else {
        // Float to int casts saturate.
        x as usize
    }
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

#[cfg(test)]
mod tests;
