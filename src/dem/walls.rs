//! Walls as exact analytic surfaces ("wall styles"): each reports, for a ball, the inward
//! normal, the overlap and the lever arm to the contact point.

use super::state::Vec3;
use serde::{Deserialize, Serialize};

/// Shape of one wall. Walls are at rest in the simulation frame (the chamber frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// Horizontal plane z = z0; `facing_up` = the solid lies below (a floor).
    HorizontalPlane { z_m: f64, facing_up: bool },
    /// Inside of a vertical cylinder about the z axis.
    CylinderInside { radius_m: f64 },
}

/// Role of a wall in the chamber, reported with every contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WallRole {
    Side,
    Bottom,
    /// The top inner surface: the substrate being coated.
    Top,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    pub shape: WallShape,
    pub role: WallRole,
}

/// Geometry of a ball–wall contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallProbe {
    /// Unit normal from the wall into the ball.
    pub n: Vec3,
    pub delta: f64,
}

impl Wall {
    /// Signed gap (m) between the ball's surface and the wall: > 0 apart, < 0 overlapping.
    /// Used to list the balls that could reach a wall before the next neighbour-list build.
    #[inline]
    pub fn gap(&self, x: &Vec3, r: f64) -> f64 {
        match self.shape {
            WallShape::HorizontalPlane { z_m, facing_up } => {
                if facing_up {
                    x.z - z_m - r
                } else {
                    z_m - x.z - r
                }
            }
            WallShape::CylinderInside { radius_m } => radius_m - (x.x * x.x + x.y * x.y).sqrt() - r,
        }
    }

    /// Overlap test. Cylinder curvature is not in the contact law (the wall is locally
    /// flat there: R* = R), a documented approximation (R/R_c = 0.125 at 5 mm).
    #[inline]
    pub fn probe(&self, x: &Vec3, r: f64) -> Option<WallProbe> {
        match self.shape {
            WallShape::HorizontalPlane { z_m, facing_up } => {
                let (delta, nz) = if facing_up {
                    (r - (x.z - z_m), 1.0)
                } else {
                    (x.z + r - z_m, -1.0)
                };
                (delta > 0.0).then(|| WallProbe {
                    n: Vec3::new(0.0, 0.0, nz),
                    delta,
                })
            }
            WallShape::CylinderInside { radius_m } => {
                let rho2 = x.x * x.x + x.y * x.y;
                let lim = radius_m - r;
                if lim > 0.0 && rho2 <= lim * lim {
                    return None;
                }
                let rho = rho2.sqrt();
                let delta = rho + r - radius_m;
                if delta <= 0.0 || rho == 0.0 {
                    return None;
                }
                Some(WallProbe {
                    n: Vec3::new(-x.x / rho, -x.y / rho, 0.0),
                    delta,
                })
            }
        }
    }
}

/// The closed cylinder: side, bottom disc (z = 0), top disc (z = height).
pub fn closed_cylinder(radius_m: f64, height_m: f64) -> Vec<Wall> {
    vec![
        Wall {
            shape: WallShape::CylinderInside { radius_m },
            role: WallRole::Side,
        },
        Wall {
            shape: WallShape::HorizontalPlane {
                z_m: 0.0,
                facing_up: true,
            },
            role: WallRole::Bottom,
        },
        Wall {
            shape: WallShape::HorizontalPlane {
                z_m: height_m,
                facing_up: false,
            },
            role: WallRole::Top,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_probe() {
        let w = closed_cylinder(0.02, 0.04);
        let p = w[0].probe(&Vec3::new(0.018, 0.0, 0.01), 0.0025).unwrap();
        assert!((p.delta - 0.0005).abs() < 1e-15);
        assert_eq!(p.n, Vec3::new(-1.0, 0.0, 0.0));
        assert!(w[0].probe(&Vec3::new(0.0, 0.0, 0.01), 0.0025).is_none());
        let b = w[1].probe(&Vec3::new(0.0, 0.0, 0.002), 0.0025).unwrap();
        assert!((b.delta - 0.0005).abs() < 1e-15 && b.n.z == 1.0);
        let t = w[2].probe(&Vec3::new(0.0, 0.0, 0.038), 0.0025).unwrap();
        assert!((t.delta - 0.0005).abs() < 1e-15 && t.n.z == -1.0);
    }
}
