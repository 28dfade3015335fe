//! Named model choices (`--preset`): the paper's model as closely as `bic` reproduces it,
//! and the project's best physical model. A preset fixes the contact law, its tensile
//! policy and damping rule, and the substrate; everything else (steps, protocol) stays
//! a flag. docs/reproduction.md compares the two.

use super::law::{DampingRule, LawConfig, LawKind, TensilePolicy};
use super::material::{Substrate, SubstrateKind};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
#[value(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's Voigt model (linear spring–dashpot, section 2.1) with the tensile
    /// force kept (its equations as written) and the exact restitution 0.5, on an
    /// elastic ZrO2 substrate: the closest reading of the paper (docs/reproduction.md).
    Paper,
    /// Hertz–Mindlin between the balls and on the chamber, no tensile normal force
    /// (non-adhesive bodies cannot pull; the dashpot recalibrated so e stays 0.5), and the
    /// titanium substrate of the paper's application (CP Ti Grade 2: "a Ti substrate",
    /// not an alloy) yielding under Thornton's elastic–plastic law.
    Physical,
}

/// The flags a preset fixes (a preset with any of them is refused).
pub const PRESET_FIXES: &[&str] = &[
    "law",
    "tensile",
    "damping",
    "substrate",
    "yield-stress-mpa",
    "yield-pressure-mpa",
    "law-param",
];

impl Preset {
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Physical => "physical",
        }
    }

    /// The law settings and the substrate (`None`: the chamber's ZrO2).
    pub fn model(self) -> (LawConfig, Option<Substrate>) {
        match self {
            Preset::Paper => {
                let mut law = LawConfig::new(LawKind::Linear);
                law.tensile = TensilePolicy::Allow;
                law.damping = DampingRule::Calibrated;
                (law, None)
            }
            Preset::Physical => {
                let mut law = LawConfig::new(LawKind::Hertz);
                law.tensile = TensilePolicy::Clip;
                law.damping = DampingRule::Calibrated;
                (law, Some(Substrate::preset(SubstrateKind::TiCp2)))
            }
        }
    }
}
