//! Particle data as structs of arrays: the hot loops touch only the arrays they need.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub type Vec3 = Vector3<f64>;

/// Sets every vector to +0.0 as one memset over the flat components (nalgebra's
/// `Vector3<f64>` is `Pod`); `fill(Vec3::zeros())` became three scalar stores a vector,
/// ~4 % of a 125-ball step in `perf` (the force and torque sums, every step).
#[inline]
pub fn zero_vecs(v: &mut [Vec3]) {
    bytemuck::cast_slice_mut::<Vec3, f64>(v).fill(0.0);
}

/// Spheres. Index i is the same ball in every array.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Particles {
    pub pos: Vec<Vec3>,
    pub vel: Vec<Vec3>,
    pub omega: Vec<Vec3>,
    pub force: Vec<Vec3>,
    pub torque: Vec<Vec3>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    /// 1 / m and 1 / I (I = 2/5 m R^2 for a solid sphere), precomputed.
    pub inv_mass: Vec<f64>,
    pub inv_inertia: Vec<f64>,
}

impl Particles {
    pub fn with_capacity(n: usize) -> Self {
        Particles {
            pos: Vec::with_capacity(n),
            vel: Vec::with_capacity(n),
            omega: Vec::with_capacity(n),
            force: Vec::with_capacity(n),
            torque: Vec::with_capacity(n),
            radius: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            inv_mass: Vec::with_capacity(n),
            inv_inertia: Vec::with_capacity(n),
        }
    }

    /// Add a solid sphere of the given radius and density.
    pub fn push(&mut self, pos: Vec3, vel: Vec3, radius: f64, density: f64) {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(Vec3::zeros());
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / (0.4 * mass * radius * radius));
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// Translational + rotational kinetic energy (J) in the frame the velocities are in.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                0.5 * self.mass[i] * self.vel[i].norm_squared()
                    + 0.5 / self.inv_inertia[i] * self.omega[i].norm_squared()
            })
            .sum()
    }
}
