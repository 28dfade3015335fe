//! What the pair and wall passes need to know about the balls' sizes: one size (the
//! coefficients are constants, computed at list builds) or several (per contact, from the
//! two bodies). Both give the kernels lanes of [`FL`]; the passes are compiled for each.

use crate::dem::lane::{Lane, FL, LANES};
use crate::dem::law::{Coefs, ContactLaw, LawConst};
use crate::dem::material::harmonic;
use crate::dem::narrow;
use crate::dem::state::{Particles, Vec3};

/// The balls' sizes as the passes see them.
pub(crate) trait Sizes: Sync {
    /// Every pair has the same lever arms, so its torques on i and j are one value (the
    /// parallel buckets then take one record for both).
    const ONE_SIZE: bool;
    /// Narrow phase: writes the list offsets of the touching pairs to `touch[..count]`
    /// (increasing), returns the count, and calls `separated(k)` for each pair that was
    /// touching (`was[k]`) and no longer is, after clearing `was[k]`.
    fn touching(
        &self,
        p: &Particles,
        pair_i: &[u32],
        pair_j: &[u32],
        was: &mut [bool],
        touch: &mut [u32],
        separated: impl FnMut(usize),
    ) -> usize;
    /// Ball–ball constants and radii of the pairs (i[l], j[l]).
    fn pairs(
        &self,
        p: &Particles,
        i: &[usize; LANES],
        j: &[usize; LANES],
    ) -> (LawConst<FL>, FL, FL);
    /// Ball–wall constants and radii of the balls b[l], on a chamber wall or on the
    /// substrate (`top`).
    fn walls(&self, p: &Particles, b: &[usize; LANES], top: bool) -> (LawConst<FL>, FL);
    /// Radius of ball i.
    fn radius(&self, p: &Particles, i: usize) -> f64;
}

/// Balls of one size and mass.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OneSize {
    pub ball: LawConst<FL>,
    pub wall: LawConst<FL>,
    pub substrate: LawConst<FL>,
    pub radius: f64,
    /// r_i + r_j of every pair, plus the law's contact range (0: touching).
    pub rsum: f64,
}

impl Sizes for OneSize {
    const ONE_SIZE: bool = true;

    #[inline(always)]
    fn touching(
        &self,
        p: &Particles,
        pair_i: &[u32],
        pair_j: &[u32],
        was: &mut [bool],
        touch: &mut [u32],
        separated: impl FnMut(usize),
    ) -> usize {
        let rsum2 = self.rsum * self.rsum;
        narrow::touching_pairs(&p.pos, pair_i, pair_j, rsum2, was, touch, separated)
    }

    #[inline(always)]
    fn pairs(
        &self,
        _: &Particles,
        _: &[usize; LANES],
        _: &[usize; LANES],
    ) -> (LawConst<FL>, FL, FL) {
        let r = FL::splat(self.radius);
        (self.ball, r, r)
    }

    #[inline(always)]
    fn walls(&self, _: &Particles, _: &[usize; LANES], top: bool) -> (LawConst<FL>, FL) {
        let c = if top { self.substrate } else { self.wall };
        (c, FL::splat(self.radius))
    }

    #[inline(always)]
    fn radius(&self, _: &Particles, _: usize) -> f64 {
        self.radius
    }
}

/// Balls of several sizes: the coefficients of each contact from its two bodies.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Mixed<'a> {
    pub ball: &'a ContactLaw,
    pub wall: &'a ContactLaw,
    pub substrate: &'a ContactLaw,
    pub dt: f64,
}

impl Sizes for Mixed<'_> {
    const ONE_SIZE: bool = false;

    #[inline(always)]
    fn touching(
        &self,
        p: &Particles,
        pair_i: &[u32],
        pair_j: &[u32],
        was: &mut [bool],
        touch: &mut [u32],
        mut separated: impl FnMut(usize),
    ) -> usize {
        let mut m = 0usize;
        for (k, (&i, &j)) in pair_i.iter().zip(pair_j).enumerate() {
            let (i, j) = (i as usize, j as usize);
            let d: Vec3 = p.pos[i] - p.pos[j];
            let rsum = p.radius[i] + p.radius[j] + self.ball.range_m;
            let now = d.norm_squared() < rsum * rsum;
            touch[m] = k as u32;
            m += now as usize;
            if !now && was[k] {
                was[k] = false;
                separated(k);
            }
        }
        m
    }

    #[inline(always)]
    fn pairs(
        &self,
        p: &Particles,
        i: &[usize; LANES],
        j: &[usize; LANES],
    ) -> (LawConst<FL>, FL, FL) {
        let law = self.ball;
        let k = Coefs::from_lanes(|l| {
            let (r_eff, r_lin) = law.radii(p.radius[i[l]], p.radius[j[l]]);
            law.coefs(r_eff, r_lin, harmonic(p.mass[i[l]], p.mass[j[l]]))
        });
        let ri = FL(std::array::from_fn(|l| p.radius[i[l]]));
        let rj = FL(std::array::from_fn(|l| p.radius[j[l]]));
        (law.constants(k, self.dt), ri, rj)
    }

    #[inline(always)]
    fn walls(&self, p: &Particles, b: &[usize; LANES], top: bool) -> (LawConst<FL>, FL) {
        let law = if top { self.substrate } else { self.wall };
        let k = Coefs::from_lanes(|l| {
            let (r_eff, r_lin) = law.radii(p.radius[b[l]], f64::INFINITY);
            law.coefs(r_eff, r_lin, p.mass[b[l]])
        });
        let r = FL(std::array::from_fn(|l| p.radius[b[l]]));
        (law.constants(k, self.dt), r)
    }

    #[inline(always)]
    fn radius(&self, p: &Particles, i: usize) -> f64 {
        p.radius[i]
    }
}
