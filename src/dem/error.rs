//! The engine layer's error type. The variants a caller may act on are typed (a value out
//! of its range, a time step, a ball or wall index, an edit while stepped ahead, a
//! checkpoint that does not fit, a restitution a law cannot reach, a step that blew up);
//! the text is the message the user reads, which names the field and what is allowed.

use super::law::LawKind;
use super::world::StepError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Options that do not go together; the message is the whole content.
    #[error("{0}")]
    Invalid(String),
    /// A value outside its allowed range: `field = value unit allowed`.
    #[error("{field} = {value}{} {allowed}", with_space(.unit))]
    OutOfRange {
        field: &'static str,
        value: f64,
        /// The value's unit ("" for none).
        unit: &'static str,
        /// What is allowed, e.g. "must be > 0".
        allowed: &'static str,
    },
    /// A time step that is not finite and > 0.
    #[error("dt = {dt_s} s must be > 0")]
    TimeStep { dt_s: f64 },
    /// A substrate's limiting contact pressure that is not finite and > 0.
    #[error(
        "yield-pressure = {:.4} MPa must be > 0 (the substrate's limiting contact pressure)",
        .pressure_pa * 1e-6
    )]
    YieldPressure { pressure_pa: f64 },
    /// A limiting contact pressure at or above the ball–substrate E* (never yields).
    #[error(
        "yield-pressure = {:.4} MPa must be below the ball–substrate E* = {:.1} MPa",
        .pressure_pa * 1e-6,
        .e_star_pa * 1e-6
    )]
    YieldPressureAboveModulus { pressure_pa: f64, e_star_pa: f64 },
    /// The elastic–plastic law asked for balls or chamber walls (it is the substrate's).
    #[error(
        "law = {}: the elastic–plastic law is the substrate's; choose it with \
         --substrate ti-cp2 | ti6al4v (balls and chamber walls use linear or hertz)",
        .law.name()
    )]
    SubstrateOnlyLaw { law: LawKind },
    /// A restitution below the least a law's damping reaches.
    #[error(
        "restitution = {restitution} is below what the {law} law can reach (min {min:.3}); use a larger e"
    )]
    UnreachableRestitution {
        restitution: f64,
        law: &'static str,
        min: f64,
    },
    /// A ball index past the world's balls.
    #[error("ball {index}: the world has {len} balls (0..{len})")]
    NoBall { index: usize, len: usize },
    /// A wall index past the world's walls.
    #[error("wall {index}: the world has {len} walls (0..{len})")]
    NoWall { index: usize, len: usize },
    /// An edit between a step taken ahead and the next one (`what`: "dt", "a wall", ...).
    #[error("{what} cannot change between a step taken ahead and the next one")]
    Ahead { what: &'static str },
    /// A checkpoint whose neighbour list does not rebuild to the saved pairs.
    #[error("checkpoint is inconsistent: the neighbour list does not rebuild identically")]
    SnapshotMismatch,
    /// A step that blew up (a ball too fast or not finite).
    #[error(transparent)]
    Step(#[from] StepError),
    /// An impact whose contact had not ended after the step budget.
    #[error("contact did not end within {max_steps} steps")]
    ContactNotEnded { max_steps: u64 },
}

impl Error {
    /// `Ok` when `value` is finite and `ok`, else [`Error::OutOfRange`] naming the field.
    pub fn check(
        field: &'static str,
        value: f64,
        ok: bool,
        unit: &'static str,
        allowed: &'static str,
    ) -> Result<(), Error> {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(Error::OutOfRange {
                field,
                value,
                unit,
                allowed,
            })
        }
    }
}

/// `" unit"`, or nothing for a value without a unit.
fn with_space(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// A name that is not one of a field's values (`--area`, `--target`, a law's name).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field} = {value:?}: allowed values are {allowed}")]
pub struct ParseError {
    pub field: &'static str,
    pub value: String,
    /// The allowed values, comma separated.
    pub allowed: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The texts are those of the `String` errors they replaced (users and scripts read
    /// them): each against the old `format!`.
    #[test]
    fn messages_read_as_before() {
        let nan = f64::NAN;
        let range = |field, value, unit, allowed| Error::OutOfRange {
            field,
            value,
            unit,
            allowed,
        };
        let cases = [
            (Error::TimeStep { dt_s: -2e-7 }, format!("dt = {} s must be > 0", -2e-7)),
            (range("skin", 0.0, "m", "must be > 0"), format!("skin = {} m must be > 0", 0.0)),
            (range("d", nan, "m", "must be > 0"), format!("d = {nan} m must be > 0")),
            (range("v", -1.0, "m/s", "must be > 0"), format!("v = {} m/s must be > 0", -1.0)),
            (
                range("angle-deg", 90.0, "", "must be in [0, 90)"),
                format!("angle-deg = {} must be in [0, 90)", 90.0),
            ),
            (
                range("steps-per-contact", 0.5, "", "must be >= 1"),
                format!("steps-per-contact = {} must be >= 1", 0.5),
            ),
            (range("kn", 0.0, "N/m", "must be > 0"), format!("kn = {} N/m must be > 0", 0.0)),
            (
                Error::YieldPressure { pressure_pa: 0.0 },
                format!(
                    "yield-pressure = {:.4} MPa must be > 0 (the substrate's limiting contact pressure)",
                    0.0
                ),
            ),
            (
                Error::YieldPressureAboveModulus {
                    pressure_pa: 2e11,
                    e_star_pa: 1.234e11,
                },
                format!(
                    "yield-pressure = {:.4} MPa must be below the ball–substrate E* = {:.1} MPa",
                    2e11 * 1e-6,
                    1.234e11 * 1e-6
                ),
            ),
            (
                Error::UnreachableRestitution {
                    restitution: 0.01,
                    law: "linear (clip)",
                    min: 0.012345,
                },
                format!(
                    "restitution = {} is below what the {} law can reach (min {:.3}); use a larger e",
                    0.01, "linear (clip)", 0.012345
                ),
            ),
            (
                Error::NoBall { index: 7, len: 3 },
                "ball 7: the world has 3 balls (0..3)".into(),
            ),
            (
                Error::NoWall { index: 4, len: 4 },
                "wall 4: the world has 4 walls (0..4)".into(),
            ),
            (
                Error::Ahead { what: "dt" },
                "dt cannot change between a step taken ahead and the next one".into(),
            ),
            (
                Error::SnapshotMismatch,
                "checkpoint is inconsistent: the neighbour list does not rebuild identically"
                    .into(),
            ),
            (
                Error::ContactNotEnded { max_steps: 1000 },
                "contact did not end within 1000 steps".into(),
            ),
        ];
        for (e, old) in cases {
            assert_eq!(e.to_string(), old, "{e:?}");
        }
        let e: ParseError = "x"
            .parse::<crate::dem::stress::AreaDefinition>()
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "area = \"x\": allowed values are hertz_overlap, geometric_cap, force_hertz"
        );
        // The registry's laws in order (a law registered later is appended).
        let e = "x".parse::<LawKind>().unwrap_err().to_string();
        assert!(
            e.starts_with("law = \"x\": allowed values are linear, hertz, thornton"),
            "{e}"
        );
        let e = "x".parse::<crate::dem::impact::Target>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "target = \"x\": allowed values are wall, ball"
        );
    }
}
