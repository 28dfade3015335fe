//! Instant contact area and contact stress (normal force / area) of a sphere contact.
//! The paper divides the normal force on the top surface by "the instant contact area"
//! without saying which (section 2.2); the three usual definitions are offered.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaDefinition {
    /// Hertz contact radius from the overlap: a^2 = R* delta (Johnson 1985, eq. 4.23).
    HertzOverlap,
    /// Geometric cut of the undeformed sphere by the plane: a^2 = 2 R h - h^2, with
    /// h = delta for a sphere on a wall (each sphere's share of delta for two spheres).
    GeometricCap,
    /// Hertz radius from the force: a = (3 F R* / (4 E*))^(1/3) (Johnson 1985, eq. 4.22).
    ForceHertz,
}

impl AreaDefinition {
    pub const ALL: [AreaDefinition; 3] = [
        AreaDefinition::HertzOverlap,
        AreaDefinition::GeometricCap,
        AreaDefinition::ForceHertz,
    ];

    pub fn name(self) -> &'static str {
        match self {
            AreaDefinition::HertzOverlap => "hertz_overlap",
            AreaDefinition::GeometricCap => "geometric_cap",
            AreaDefinition::ForceHertz => "force_hertz",
        }
    }

    /// Whether the stress depends on the normal force alone and never decreases with it
    /// (force-based Hertz area: F / A grows as F^(1/3) at fixed R*, E*), so that a force
    /// below an impact's peak force cannot raise its peak stress (process/record.rs).
    pub fn rises_with_force_only(self) -> bool {
        matches!(self, AreaDefinition::ForceHertz)
    }

    /// Contact area (m^2). `radius` is the ball radius, `r_eff` the pair's R*,
    /// `sphere_share` the part of the overlap that belongs to this sphere (delta for a wall,
    /// delta/2 for two equal spheres).
    #[inline]
    pub fn area(
        self,
        delta: f64,
        force_n: f64,
        radius: f64,
        r_eff: f64,
        sphere_share: f64,
        e_star: f64,
    ) -> f64 {
        let a2 = match self {
            AreaDefinition::HertzOverlap => r_eff * delta,
            AreaDefinition::GeometricCap => {
                let h = sphere_share;
                2.0 * radius * h - h * h
            }
            AreaDefinition::ForceHertz => {
                let a = Self::force_hertz_radius_cubed(force_n, r_eff, e_star).cbrt();
                a * a
            }
        };
        std::f64::consts::PI * a2
    }

    /// a^3 of the force-based Hertz radius, 3 F R* / (4 E*) (Johnson 1985, eq. 4.22): what
    /// [`AreaDefinition::ForceHertz`] takes the cube root of (a caller may take many at
    /// once).
    #[inline]
    pub fn force_hertz_radius_cubed(force_n: f64, r_eff: f64, e_star: f64) -> f64 {
        3.0 * force_n.max(0.0) * r_eff / (4.0 * e_star)
    }

    /// [`AreaDefinition::stress`] of [`AreaDefinition::ForceHertz`] from its radius `a`
    /// (the cube root of [`AreaDefinition::force_hertz_radius_cubed`]), for a compressive
    /// force on a positive overlap: the same operations, so the same bits.
    #[inline]
    pub fn force_hertz_stress_of_radius(force_n: f64, a: f64) -> f64 {
        let area = std::f64::consts::PI * (a * a);
        if area > 0.0 {
            force_n / area
        } else {
            0.0
        }
    }

    /// Contact stress F / A (Pa); zero for a non-compressive force or zero area.
    #[inline]
    pub fn stress(
        self,
        delta: f64,
        force_n: f64,
        radius: f64,
        r_eff: f64,
        sphere_share: f64,
        e_star: f64,
    ) -> f64 {
        if force_n <= 0.0 || delta <= 0.0 {
            return 0.0;
        }
        let a = self.area(delta, force_n, radius, r_eff, sphere_share, e_star);
        if a > 0.0 {
            force_n / a
        } else {
            0.0
        }
    }
}

impl std::str::FromStr for AreaDefinition {
    type Err = super::error::ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        AreaDefinition::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| super::error::ParseError {
                field: "area",
                value: s.to_string(),
                allowed: "hertz_overlap, geometric_cap, force_hertz".to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The recorder skips the force-based stress outside the statistics window when the
    /// force is below the impact's peak force by more than 1e-9 (process/record.rs): that
    /// is only exact if such a force can never give a larger computed stress.
    #[test]
    fn force_hertz_stress_below_the_peak_margin_stays_below() {
        let (e_star, r) = (1.16e11, 0.0025);
        let s = |f: f64| AreaDefinition::ForceHertz.stress(1e-6, f, r, r, 1e-6, e_star);
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..200_000 {
            // xorshift: peak forces over 1e-3 .. 1e5 N, forces just under the margin.
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            let peak = 10f64.powf(-3.0 + 8.0 * u);
            let f = peak * (1.0 - 1e-9);
            let f = if f < peak * (1.0 - 1e-9) {
                f
            } else {
                f.next_down()
            };
            assert!(s(f) <= s(peak), "F = {f} N, peak {peak} N");
            let f2 = f * (1.0 - u * 1e-6);
            assert!(s(f2) <= s(peak), "F = {f2} N, peak {peak} N");
        }
    }

    #[test]
    fn hertz_definitions_agree_for_hertz_force() {
        // For a Hertz force the overlap- and force-based radii coincide.
        let (e_star, r, d): (f64, f64, f64) = (1.16e11, 0.0025, 1e-6);
        let f = 4.0 / 3.0 * e_star * r.sqrt() * d.powf(1.5);
        let s1 = AreaDefinition::HertzOverlap.stress(d, f, r, r, d, e_star);
        let s2 = AreaDefinition::ForceHertz.stress(d, f, r, r, d, e_star);
        assert!((s1 - s2).abs() / s1 < 1e-12);
        // Mean Hertz pressure is 2/3 of p0 = 2 E* a / (pi R).
        let p0 = 2.0 * e_star * (r * d).sqrt() / (std::f64::consts::PI * r);
        assert!((s1 - 2.0 / 3.0 * p0).abs() / s1 < 1e-12);
        assert_eq!(
            AreaDefinition::GeometricCap.stress(d, -1.0, r, r, d, e_star),
            0.0
        );
    }
}
