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

/// The ff convention, recorded in every output.
pub const FF_CONVENTION: &str =
    "ff = N * (pi/6) d^3 / V_ref, V_ref = 50 g / (0.19 * rho_ZrO2) = 43.86 cm^3 \
(the paper's 19 % <-> 50 g pairing); balls = round(ff * V_ref / V_ball)";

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

fn err(field: &'static str, message: String) -> ConditionError {
    ConditionError { field, message }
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

fn positive(field: &'static str, v: f64, unit: &str) -> Result<(), ConditionError> {
    if !v.is_finite() || v <= 0.0 {
        return Err(err(
            field,
            format!("{v} {unit}: must be a finite number > 0"),
        ));
    }
    Ok(())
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
        positive("chamber radius", chamber.radius_m, "m")?;
        positive("chamber height", chamber.height_m, "m")?;
        positive("d", diameter_m, "m")?;
        let max_d = (2.0 * chamber.radius_m).min(chamber.height_m);
        if diameter_m >= max_d {
            return Err(err(
                "d",
                format!(
                    "{:.3} mm does not fit the chamber ({:.1} mm diameter, {:.1} mm tall): d must be < {:.3} mm",
                    diameter_m * 1e3,
                    chamber.radius_m * 2e3,
                    chamber.height_m * 1e3,
                    max_d * 1e3
                ),
            ));
        }
        if !vibration.amplitude_m.is_finite() || vibration.amplitude_m < 0.0 {
            return Err(err(
                "amplitude",
                format!("{} m: must be >= 0", vibration.amplitude_m),
            ));
        }
        positive("frequency", vibration.frequency_hz, "Hz")?;
        material
            .validate()
            .map_err(|m| err("material", m.to_string()))?;
        let v_ball = std::f64::consts::PI / 6.0 * diameter_m.powi(3);
        let m_ball = sphere_mass(diameter_m, material.density_kg_per_m3);
        let v_ref = consts::FF_REFERENCE_VOLUME_M3;
        let balls = match amount {
            Amount::FillFraction(ff) => {
                if !ff.is_finite() || ff <= 0.0 {
                    return Err(err(
                        "ff",
                        format!("{ff}: must be a fraction > 0 (0.19 = 19 %)"),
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
                n as usize
            }
            Amount::Balls(n) => {
                if n == 0 {
                    return Err(err("balls", "0: must be >= 1".into()));
                }
                n
            }
            Amount::MassKg(m) => {
                positive("mass", m, "kg")?;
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
                n as usize
            }
        };
        Ok(Condition {
            diameter_m,
            balls,
            mass_kg: balls as f64 * m_ball,
            ff: balls as f64 * v_ball / v_ref,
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
