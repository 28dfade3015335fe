//! Operating condition: ball diameter and amount (ff, ball count or mass), chamber and
//! vibration, with the filling-fraction convention made explicit and every input checked.

use crate::consts;
use crate::dem::material::{sphere_mass, Material};
use serde::{Deserialize, Serialize};
use std::fmt;

/// How much ball material goes into the chamber: exactly one of these.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Amount {
    /// Filling fraction as a fraction (0.19 = 19 %), see [`FF_CONVENTION`].
    FillFraction(f64),
    Balls(usize),
    MassKg(f64),
}

impl Amount {
    /// The amount from the CLI's three flags (`--ff`, `--balls`, `--mass-g`, mass in
    /// grams): exactly one must be given.
    pub fn from_flags(
        ff: Option<f64>,
        balls: Option<usize>,
        mass_g: Option<f64>,
    ) -> Result<Amount, ConditionError> {
        match (ff, balls, mass_g) {
            (Some(f), None, None) => Ok(Amount::FillFraction(f)),
            (None, Some(b), None) => Ok(Amount::Balls(b)),
            (None, None, Some(m)) => Ok(Amount::MassKg(m * 1e-3)),
            (None, None, None) => Err(err(
                "amount",
                "give the amount of balls: one of --ff, --balls, --mass-g".into(),
            )),
            _ => Err(err(
                "amount",
                "give only one of --ff, --balls, --mass-g".into(),
            )),
        }
    }
}

/// The smallest ball diameter (1 um). Balls of 1 nm (`--d 1e-6`) had the run's set-up
/// scan 1e15 grid sites before it printed anything.
pub const MIN_DIAMETER_M: f64 = 1e-6;

/// The fastest the chamber may move (2 pi f A): half the engine's ball speed limit
/// (`SimConfig::v_limit_m_per_s`, 100 m/s), which balls thrown by the lid reach at about
/// twice its speed; the paper's vibration moves it at 5 m/s.
pub const MAX_CHAMBER_SPEED_M_PER_S: f64 = 50.0;

/// The most balls a condition may hold: a run keeps ~4 kB of state per ball (59.8 MB peak
/// for the 15,921 balls of 1 mm, docs/performance.md), so 2 million balls are ~8 GB; the
/// paper's largest condition has 15,921. Without it, ff = 0.19 of 1 nm balls would ask
/// for 1.6e22 balls (more than a `usize` counts).
pub const MAX_BALLS: usize = 2_000_000;

/// `v` to 10 significant digits, shortest form: `1e-6`, not `0.0000010000000000000002`
/// (a value in mm made from metres).
pub fn short_num(v: f64) -> String {
    format!("{v:.9e}")
        .parse::<f64>()
        .map_or_else(|_| v.to_string(), |x| x.to_string())
}

fn amount_field(a: Amount) -> &'static str {
    match a {
        Amount::FillFraction(_) => "ff",
        Amount::Balls(_) => "balls",
        Amount::MassKg(_) => "mass",
    }
}

/// The ff convention, recorded in every output.
pub const FF_CONVENTION: &str =
    "ff = N * (pi/6) d^3 / V_ref, V_ref = 50 g / (0.19 * rho_ZrO2) = 43.86 cm^3 \
(the paper's 19 % <-> 50 g pairing); balls = round(ff * V_ref / V_ball)";

/// How far a ball count and a filling fraction given together may disagree, relative to
/// the given ff, under [`FF_CONVENTION`] (the adhesion CSV and the conditions CSV): 10 %
/// covers rounding to whole balls and the paper's own counts (125 balls of 5 mm for its
/// 19 %, which the convention gives as 127).
pub const FF_BALLS_TOLERANCE: f64 = 0.10;

/// Check that `balls` balls of `d_mm` mm (paper chamber, ZrO2) are the filling fraction
/// `ff` within [`FF_BALLS_TOLERANCE`]; the message says what each gives.
pub fn check_balls_ff(d_mm: f64, balls: usize, ff: f64) -> Result<(), String> {
    let c = Condition::paper(d_mm * 1e-3, Amount::Balls(balls)).map_err(|e| e.to_string())?;
    if (c.ff - ff).abs() > FF_BALLS_TOLERANCE * ff {
        return Err(format!(
            "{balls} balls of {d_mm} mm are ff = {:.4} under the bic convention, but ff = {ff} is given; \
             they must agree within {:.0} % (or leave one empty)",
            c.ff,
            100.0 * FF_BALLS_TOLERANCE
        ));
    }
    Ok(())
}

/// A bad input, naming the field and the allowed range.
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionError {
    pub field: &'static str,
    pub message: String,
}

impl fmt::Display for ConditionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid {}: {}", self.field, self.message)
    }
}

impl std::error::Error for ConditionError {}

impl ConditionError {
    /// The command-line flag that gives the field (`d` is `--d`, `mass` is `--mass-g`),
    /// for `bic simulate` and `bic predict`, whose values the messages give in the flags'
    /// units (mm, g, Hz, GPa).
    pub fn flag(&self) -> &'static str {
        match self.field {
            "d" => "--d",
            "ff" => "--ff",
            "balls" => "--balls",
            "mass" => "--mass-g",
            "amount" => "--ff/--balls/--mass-g",
            "chamber radius" => "--chamber-radius-mm",
            "chamber height" => "--chamber-height-mm",
            "amplitude" => "--amplitude-mm",
            "frequency" => "--frequency-hz",
            "young" => "--young-gpa",
            "poisson" => "--poisson",
            "density" => "--density",
            "restitution" => "--e",
            "friction" => "--mu",
            _ => "material",
        }
    }

    /// `--flag: message`, the error as the command line reports it.
    pub fn with_flag(&self) -> String {
        format!("{}: {}", self.flag(), self.message)
    }
}

fn err(field: &'static str, message: String) -> ConditionError {
    ConditionError { field, message }
}

/// A material out of range, in the units of the flags that give it (GPa for Young's
/// modulus, kg/m^3 for density).
fn material_error(e: crate::dem::Error) -> ConditionError {
    use crate::dem::Error as E;
    match e {
        E::OutOfRange {
            field,
            value,
            allowed,
            ..
        } => {
            let (name, v, unit) = match field {
                "young_pa" => ("young", value * 1e-9, " GPa"),
                "poisson" => ("poisson", value, ""),
                "density_kg_per_m3" => ("density", value, " kg/m^3"),
                "restitution" => ("restitution", value, ""),
                "friction" => ("friction", value, ""),
                _ => ("material", value, ""),
            };
            let allowed = allowed.trim_start_matches("must be ");
            err(name, format!("{}{unit}; allowed: {allowed}", short_num(v)))
        }
        e => err("material", e.to_string()),
    }
}

/// Closed-cylinder chamber geometry.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chamber {
    pub radius_m: f64,
    pub height_m: f64,
}

impl Default for Chamber {
    fn default() -> Self {
        Chamber {
            radius_m: consts::CHAMBER_RADIUS_M,
            height_m: consts::CHAMBER_HEIGHT_M,
        }
    }
}

impl Chamber {
    pub fn volume_m3(&self) -> f64 {
        std::f64::consts::PI * self.radius_m * self.radius_m * self.height_m
    }
}

/// Vertical sinusoidal vibration z(t) = A sin(2 pi f t).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vibration {
    pub amplitude_m: f64,
    pub frequency_hz: f64,
}

impl Default for Vibration {
    fn default() -> Self {
        Vibration {
            amplitude_m: consts::VIBRATION_AMPLITUDE_M,
            frequency_hz: consts::VIBRATION_FREQUENCY_HZ,
        }
    }
}

/// A fully resolved operating condition. Whether its balls fit the chamber and can move
/// is `process::feasibility`'s to decide.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    pub diameter_m: f64,
    pub balls: usize,
    pub mass_kg: f64,
    /// Filling fraction under [`FF_CONVENTION`], as a fraction.
    pub ff: f64,
    pub chamber: Chamber,
    pub vibration: Vibration,
    pub material: Material,
}

/// `v` (in the user's unit `unit`: mm, g, Hz) finite and > 0.
fn positive(field: &'static str, v: f64, unit: &str) -> Result<(), ConditionError> {
    if !v.is_finite() || v <= 0.0 {
        return Err(err(
            field,
            format!(
                "{} {unit}; allowed: a finite number > 0 {unit}",
                short_num(v)
            ),
        ));
    }
    Ok(())
}

/// The chamber's size and the ball diameter: positive, above [`MIN_DIAMETER_M`], and a
/// ball that fits the chamber.
fn check_diameter(diameter_m: f64, chamber: &Chamber) -> Result<(), ConditionError> {
    positive("chamber radius", chamber.radius_m * 1e3, "mm")?;
    positive("chamber height", chamber.height_m * 1e3, "mm")?;
    positive("d", diameter_m * 1e3, "mm")?;
    if diameter_m < MIN_DIAMETER_M {
        return Err(err(
            "d",
            format!(
                "{} mm; allowed: d >= {} mm (below a micrometre surface forces, which the contact laws leave out, \
                 dominate, and the time step underflows)",
                short_num(diameter_m * 1e3),
                MIN_DIAMETER_M * 1e3
            ),
        ));
    }
    let max_d = (2.0 * chamber.radius_m).min(chamber.height_m);
    if diameter_m >= max_d {
        return Err(err(
            "d",
            format!(
                "{:.3} mm does not fit the chamber ({:.1} mm diameter, {:.1} mm tall); allowed: 0 < d < {:.3} mm",
                diameter_m * 1e3,
                chamber.radius_m * 2e3,
                chamber.height_m * 1e3,
                max_d * 1e3
            ),
        ));
    }
    Ok(())
}

/// A vibration that lifts balls, at a chamber speed the model covers.
fn check_vibration(vibration: &Vibration) -> Result<(), ConditionError> {
    // A zero amplitude never lifts a ball: a run of 0 impacts.
    positive("amplitude", vibration.amplitude_m * 1e3, "mm")?;
    positive("frequency", vibration.frequency_hz, "Hz")?;
    let peak = 2.0 * std::f64::consts::PI * vibration.frequency_hz * vibration.amplitude_m;
    if peak > MAX_CHAMBER_SPEED_M_PER_S {
        return Err(err(
            "amplitude",
            format!(
                "{} mm at {} Hz moves the chamber at up to 2 pi f A = {:.3e} m/s; allowed: 2 pi f A <= {MAX_CHAMBER_SPEED_M_PER_S} m/s \
                 (the paper's 40 mm at 20 Hz: 5.0 m/s), i.e. amplitude <= {} mm at this frequency",
                short_num(vibration.amplitude_m * 1e3),
                short_num(vibration.frequency_hz),
                peak,
                short_num(MAX_CHAMBER_SPEED_M_PER_S / (2.0 * std::f64::consts::PI * vibration.frequency_hz) * 1e3)
            ),
        ));
    }
    Ok(())
}

/// The whole ball count of `amount` (ff, balls or mass) for balls of volume `v_ball` and
/// mass `m_ball`: at least one, at most [`MAX_BALLS`].
fn ball_count(
    diameter_m: f64,
    amount: Amount,
    v_ball: f64,
    m_ball: f64,
) -> Result<usize, ConditionError> {
    let v_ref = consts::FF_REFERENCE_VOLUME_M3;
    let balls = match amount {
        Amount::FillFraction(ff) => {
            if !ff.is_finite() || ff <= 0.0 {
                return Err(err(
                    "ff",
                    format!("{ff}; allowed: a fraction in (0, 1) (0.19 = 19 %)"),
                ));
            }
            if ff >= 1.0 {
                return Err(err(
                    "ff",
                    format!(
                        "{ff}: ff is a fraction, not a percentage; did you mean --ff {}?",
                        ff / 100.0
                    ),
                ));
            }
            let n = (ff * v_ref / v_ball).round();
            if n < 1.0 {
                return Err(err(
                    "ff",
                    format!(
                        "{ff} gives less than one ball of {:.3} mm; the smallest ff for this d is {:.2e}",
                        diameter_m * 1e3,
                        0.5 * v_ball / v_ref
                    ),
                ));
            }
            n
        }
        Amount::Balls(n) => {
            if n == 0 {
                return Err(err("balls", "0; allowed: an integer >= 1".into()));
            }
            n as f64
        }
        Amount::MassKg(m) => {
            positive("mass", m * 1e3, "g")?;
            let n = (m / m_ball).round();
            if n < 1.0 {
                return Err(err(
                    "mass",
                    format!(
                        "{} g is less than one ball ({:.4} g)",
                        m * 1e3,
                        m_ball * 1e3
                    ),
                ));
            }
            n
        }
    };
    if balls > MAX_BALLS as f64 {
        return Err(err(
            amount_field(amount),
            format!(
                "{balls:.3e} balls of {} mm; allowed: at most {MAX_BALLS} balls (a run holds ~4 kB of state per ball){}",
                short_num(diameter_m * 1e3),
                match amount {
                    Amount::Balls(_) => String::new(),
                    _ => format!(
                        "; for this amount, d >= {:.3} mm",
                        diameter_m * 1e3 * (balls / MAX_BALLS as f64).cbrt()
                    ),
                }
            ),
        ));
    }
    Ok(balls as usize)
}

impl Condition {
    /// Resolve diameter + amount into ball count, mass and ff; check everything.
    pub fn new(
        diameter_m: f64,
        amount: Amount,
        chamber: Chamber,
        vibration: Vibration,
        material: Material,
    ) -> Result<Condition, ConditionError> {
        // Messages in the units of the flags and columns (mm, g), not SI.
        check_diameter(diameter_m, &chamber)?;
        check_vibration(&vibration)?;
        material.validate().map_err(material_error)?;
        let v_ball = std::f64::consts::PI / 6.0 * diameter_m.powi(3);
        let m_ball = sphere_mass(diameter_m, material.density_kg_per_m3);
        let balls = ball_count(diameter_m, amount, v_ball, m_ball)?;
        Ok(Condition {
            diameter_m,
            balls,
            mass_kg: balls as f64 * m_ball,
            ff: balls as f64 * v_ball / consts::FF_REFERENCE_VOLUME_M3,
            chamber,
            vibration,
            material,
        })
    }

    /// Shorthand with the paper's chamber, vibration and ZrO2.
    pub fn paper(diameter_m: f64, amount: Amount) -> Result<Condition, ConditionError> {
        Condition::new(
            diameter_m,
            amount,
            Chamber::default(),
            Vibration::default(),
            Material::zro2(),
        )
    }

    pub fn ball_mass_kg(&self) -> f64 {
        sphere_mass(self.diameter_m, self.material.density_kg_per_m3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_pairs() {
        // 19 % at 1 mm: paper 15,921 balls; 5 mm: paper 125 (we give 127, 1.6 %).
        let c1 = Condition::paper(1e-3, Amount::FillFraction(0.19)).unwrap();
        assert!(
            (c1.balls as f64 - 15921.0).abs() / 15921.0 < 0.001,
            "{}",
            c1.balls
        );
        assert!((c1.mass_kg - 0.050).abs() < 0.0002);
        let c5 = Condition::paper(5e-3, Amount::FillFraction(0.19)).unwrap();
        assert_eq!(c5.balls, 127);
        let m = Condition::paper(5e-3, Amount::MassKg(0.050)).unwrap();
        assert_eq!(m.balls, 127);
        let b = Condition::paper(5e-3, Amount::Balls(125)).unwrap();
        assert!((b.ff - 0.1865).abs() < 0.001, "{}", b.ff);
        assert!((b.mass_kg * 1e3 - 49.09).abs() < 0.01);
    }

    #[test]
    fn errors_name_field() {
        let e = Condition::paper(5e-3, Amount::FillFraction(19.0)).unwrap_err();
        assert_eq!(e.field, "ff");
        assert!(e.message.contains("0.19"), "{}", e.message);
        // Too many balls for the chamber is the feasibility check's to refuse.
        let c = Condition::paper(5e-3, Amount::FillFraction(0.9)).unwrap();
        let e = crate::process::feasibility::require(&c)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most"), "{e}");
        assert_eq!(
            Condition::paper(0.05, Amount::Balls(1)).unwrap_err().field,
            "d"
        );
        assert_eq!(
            Condition::paper(-1.0, Amount::Balls(1)).unwrap_err().field,
            "d"
        );
        assert_eq!(
            Condition::paper(f64::NAN, Amount::Balls(1))
                .unwrap_err()
                .field,
            "d"
        );
        assert_eq!(
            Condition::paper(5e-3, Amount::Balls(0)).unwrap_err().field,
            "balls"
        );
        assert_eq!(
            Condition::paper(5e-3, Amount::MassKg(-2.0))
                .unwrap_err()
                .field,
            "mass"
        );
    }
}
