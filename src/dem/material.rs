//! Material parameters and the effective (pair) quantities that contact laws use.

use super::error::Error;
use crate::consts;
use serde::{Deserialize, Serialize};

/// Elastic and collision parameters of one material.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub young_pa: f64,
    pub poisson: f64,
    pub density_kg_per_m3: f64,
    /// Normal coefficient of restitution (same for every pairing of this material).
    pub restitution: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
    /// Uniaxial yield stress (Pa) of a material that yields under the balls (the
    /// substrate); `None`: elastic.
    #[serde(default)]
    pub yield_stress_pa: Option<f64>,
}

impl Material {
    /// ZrO2 as the paper sets it (section 2.1); density derived in `consts`.
    pub fn zro2() -> Self {
        Material {
            young_pa: consts::ZRO2_YOUNG_PA,
            poisson: consts::ZRO2_POISSON,
            density_kg_per_m3: consts::ZRO2_DENSITY_KG_PER_M3,
            restitution: consts::ZRO2_RESTITUTION,
            friction: consts::ZRO2_FRICTION,
            yield_stress_pa: None,
        }
    }

    /// Shear modulus G = E / (2 (1 + nu)).
    pub fn shear_pa(&self) -> f64 {
        self.young_pa / (2.0 * (1.0 + self.poisson))
    }

    /// Check every field; the message names the field and its allowed range.
    pub fn validate(&self) -> Result<(), Error> {
        let check = |field, value, ok, allowed| Error::check(field, value, ok, "", allowed);
        let (e, nu, rho) = (self.young_pa, self.poisson, self.density_kg_per_m3);
        check("young_pa", e, e > 0.0, "must be > 0")?;
        check("poisson", nu, nu > -1.0 && nu < 0.5, "must be in (-1, 0.5)")?;
        check("density_kg_per_m3", rho, rho > 0.0, "must be > 0")?;
        let (r, mu) = (self.restitution, self.friction);
        check("restitution", r, r > 0.0 && r <= 1.0, "must be in (0, 1]")?;
        check("friction", mu, mu >= 0.0, "must be >= 0")?;
        if let Some(y) = self.yield_stress_pa {
            check(
                "yield_stress_pa",
                y,
                y > 0.0,
                "must be > 0 (a finite yield stress, Pa)",
            )?;
        }
        Ok(())
    }
}

/// The named materials of the top inner surface (the substrate): `--substrate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
#[value(rename_all = "kebab-case")]
pub enum SubstrateKind {
    /// The paper's: the chamber's ZrO2, elastic.
    Zro2,
    /// Commercially pure titanium, Grade 2.
    TiCp2,
    /// Ti-6Al-4V, annealed.
    Ti6al4v,
}

impl SubstrateKind {
    pub fn name(self) -> &'static str {
        match self {
            SubstrateKind::Zro2 => "zro2",
            SubstrateKind::TiCp2 => "ti-cp2",
            SubstrateKind::Ti6al4v => "ti6al4v",
        }
    }

    /// The preset's material (consts.rs gives each value's source). Restitution and
    /// friction of a titanium substrate against ZrO2 are not measured for this process:
    /// the paper's ball–wall values are kept (the elastic–plastic law derives its own
    /// restitution and ignores the first).
    pub fn material(self) -> Material {
        let z = Material::zro2();
        let ti = |e: f64, nu: f64, rho: f64, y: f64| Material {
            young_pa: e,
            poisson: nu,
            density_kg_per_m3: rho,
            yield_stress_pa: Some(y),
            ..z
        };
        match self {
            SubstrateKind::Zro2 => z,
            SubstrateKind::TiCp2 => ti(
                consts::TI_CP2_YOUNG_PA,
                consts::TI_CP2_POISSON,
                consts::TI_CP2_DENSITY_KG_PER_M3,
                consts::TI_CP2_YIELD_PA,
            ),
            SubstrateKind::Ti6al4v => ti(
                consts::TI6AL4V_YOUNG_PA,
                consts::TI6AL4V_POISSON,
                consts::TI6AL4V_DENSITY_KG_PER_M3,
                consts::TI6AL4V_YIELD_PA,
            ),
        }
    }
}

/// The top inner surface's own material: elastic under the run's law, or elastic–
/// perfectly plastic (Thornton 1997) when it has a limiting contact pressure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Substrate {
    pub kind: SubstrateKind,
    pub material: Material,
    /// Thornton's limiting contact pressure p_y (Pa); `None`: elastic.
    pub yield_pressure_pa: Option<f64>,
}

impl Substrate {
    /// A named substrate, with p_y = 2.8 Y from its yield stress
    /// (`consts::YIELD_PRESSURE_OVER_YIELD_STRESS`).
    pub fn preset(kind: SubstrateKind) -> Substrate {
        let material = kind.material();
        Substrate {
            kind,
            material,
            yield_pressure_pa: material
                .yield_stress_pa
                .map(|y| consts::YIELD_PRESSURE_OVER_YIELD_STRESS * y),
        }
    }

    /// Check the material and p_y against the pairing with `ball`: 0 < p_y < E* (above
    /// E* the contact would never yield before the overlap exceeds the radius).
    pub fn validate(&self, ball: &Material) -> Result<(), Error> {
        self.material.validate()?;
        if let Some(p) = self.yield_pressure_pa {
            let e_star = effective_young(ball, &self.material);
            if !p.is_finite() || p <= 0.0 {
                return Err(Error::YieldPressure { pressure_pa: p });
            }
            if p >= e_star {
                return Err(Error::YieldPressureAboveModulus {
                    pressure_pa: p,
                    e_star_pa: e_star,
                });
            }
        }
        Ok(())
    }
}

/// Effective Young's modulus of a pairing, 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2 (Johnson 1985, eq. 4.22).
pub fn effective_young(a: &Material, b: &Material) -> f64 {
    1.0 / ((1.0 - a.poisson * a.poisson) / a.young_pa + (1.0 - b.poisson * b.poisson) / b.young_pa)
}

/// Effective shear modulus, 1/G* = (2-nu1)/G1 + (2-nu2)/G2 (Mindlin 1949; LIGGGHTS hertz).
pub fn effective_shear(a: &Material, b: &Material) -> f64 {
    1.0 / ((2.0 - a.poisson) / a.shear_pa() + (2.0 - b.poisson) / b.shear_pa())
}

/// Harmonic combination used for effective radius and mass: x1 x2 / (x1 + x2);
/// `f64::INFINITY` for a wall gives the other value.
pub fn harmonic(a: f64, b: f64) -> f64 {
    if a.is_infinite() {
        b
    } else if b.is_infinite() {
        a
    } else {
        a * b / (a + b)
    }
}

/// Sphere mass from diameter and density.
pub fn sphere_mass(diameter_m: f64, density: f64) -> f64 {
    density * std::f64::consts::PI / 6.0 * diameter_m.powi(3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_stiffness_is_hertz_coefficient_as_linear_constant() {
        // reference.md: Kn = (4/3) E* sqrt(R*) with R* = d/4 gives 5.48e9 N/m at d = 5 mm.
        let m = Material::zro2();
        let e_star = effective_young(&m, &m);
        assert!((e_star - 1.16e11).abs() / 1.16e11 < 0.01, "E* = {e_star}");
        let kn = 4.0 / 3.0 * e_star * (0.005f64 / 4.0).sqrt();
        assert!((kn - 5.48e9).abs() / 5.48e9 < 0.005, "Kn = {kn}");
        let ks = kn / (2.0 * (1.0 + m.poisson));
        assert!((ks - 2.09e9).abs() / 2.09e9 < 0.005, "Ks = {ks}");
    }

    #[test]
    fn validate_names_field() {
        let mut m = Material::zro2();
        m.restitution = 1.5;
        let e = m.validate().unwrap_err().to_string();
        assert_eq!(e, "restitution = 1.5 must be in (0, 1]");
        m = Material::zro2();
        m.poisson = f64::NAN;
        let e = m.validate().unwrap_err().to_string();
        assert_eq!(e, "poisson = NaN must be in (-1, 0.5)");
    }
}
