//! Neighbour-list builds: the new list, the contact history carried over from the old
//! one, the ball–wall candidates, and the one-size coefficients cached with them.

use super::{Uniform, World};
use crate::dem::integrate;
use crate::dem::material::harmonic;
use crate::dem::state::Vec3;
use crate::dem::team::Exec;

impl World {
    pub(super) fn rebuild_keep_old(&mut self, exec: Exec) {
        self.lists_stale = false;
        let p = &self.particles;
        self.neighbors.build_with(&p.pos, &p.radius, exec);
        self.restore_pairs();
        self.after_list_build();
    }

    /// Refresh what is valid until the next list build: the one-size coefficients and the
    /// ball–wall candidates (the broad phase of the walls). A ball with gap >= skin cannot
    /// touch the wall before the next build (it moves at most skin / 2 until then).
    pub(super) fn after_list_build(&mut self) {
        self.uniform = self.uniform_coefs();
        let p = &self.particles;
        let nw = self.walls.len();
        let skin = self.config.skin_m;
        self.wall_balls.resize(nw, Vec::new());
        self.wall_balls.iter_mut().for_each(Vec::clear);
        let ws = &mut self.walls_state;
        for i in 0..p.len() {
            for (w, wall) in self.walls.iter().enumerate() {
                if wall.gap(&p.pos[i], p.radius[i]) < skin {
                    self.wall_balls[w].push(i as u32);
                } else if ws.overlap[i * nw + w] != 0.0 {
                    // Not reachable: cannot be touching (kept for safety).
                    let k = i * nw + w;
                    ws.hist[k] = Vec3::zeros();
                    ws.overlap[k] = 0.0;
                    ws.fn_n[k] = 0.0;
                    ws.vn[k] = 0.0;
                }
            }
        }
    }

    /// Size the per-pair arrays for the current list and carry the old history over.
    pub(super) fn restore_pairs(&mut self) {
        let np = self.neighbors.len();
        let ps = &mut self.pairs;
        ps.hist.clear();
        ps.hist.resize(np, Vec3::zeros());
        ps.touching.clear();
        ps.touching.resize(np, false);
        ps.dmax.clear();
        ps.dmax.resize(np, 0.0);
        // Merge old history into the new (both sorted by (i, j)).
        let (mut a, mut b) = (0usize, 0usize);
        while a < self.old_i.len() && b < np {
            let ka = (self.old_i[a], self.old_j[a]);
            let kb = (self.neighbors.pair_i[b], self.neighbors.pair_j[b]);
            match ka.cmp(&kb) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    ps.hist[b] = self.old_hist[a];
                    ps.touching[b] = self.old_touching[a];
                    ps.dmax[b] = self.old_dmax.get(a).copied().unwrap_or(0.0);
                    a += 1;
                    b += 1;
                }
            }
        }
        for v in [&mut ps.overlap, &mut ps.fn_n] {
            v.clear();
            v.resize(np, 0.0);
        }
    }

    pub(super) fn rebuild(&mut self, exec: Exec) {
        std::mem::swap(&mut self.old_i, &mut self.neighbors.pair_i);
        std::mem::swap(&mut self.old_j, &mut self.neighbors.pair_j);
        std::mem::swap(&mut self.old_hist, &mut self.pairs.hist);
        std::mem::swap(&mut self.old_touching, &mut self.pairs.touching);
        std::mem::swap(&mut self.old_dmax, &mut self.pairs.dmax);
        // neighbors.build clears pair_i/pair_j (now holding the older buffers).
        self.rebuild_keep_old(exec);
    }

    /// Coefficients shared by every contact when all balls have the same radius and mass
    /// (every run of the paper's protocol); `None` for a size mix.
    pub(super) fn uniform_coefs(&self) -> Option<Uniform> {
        let p = &self.particles;
        let (r, m) = (*p.radius.first()?, *p.mass.first()?);
        if p.radius.iter().any(|&x| x != r) || p.mass.iter().any(|&x| x != m) {
            return None;
        }
        let (im, ii) = (p.inv_mass[0], p.inv_inertia[0]);
        let inverse = (p.inv_mass.iter().all(|&x| x == im)
            && p.inv_inertia.iter().all(|&x| x == ii))
        .then_some(integrate::UniformInverse {
            inv_mass: im,
            inv_inertia: ii,
        });
        // The coefficients (damping calibration included) only change with size and mass.
        if let Some(u) = self.uniform {
            if u.radius == r && u.mass == m && u.laws == self.laws() {
                return Some(Uniform { inverse, ..u });
            }
        }
        let (re, rl) = self.ball_law.radii(r, r);
        let (we, wl) = self.wall_law.radii(r, f64::INFINITY);
        Some(Uniform {
            ball: self.ball_law.coefs(re, rl, harmonic(m, m)),
            wall: self.wall_law.coefs(we, wl, m),
            substrate: self.substrate_law.coefs(we, wl, m),
            rsum: 2.0 * r + self.ball_law.range_m,
            radius: r,
            mass: m,
            laws: self.laws(),
            inverse,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::dem::law::{LawConfig, LawKind};
    use crate::dem::material::Material;
    use crate::dem::state::{Particles, Vec3};
    use crate::dem::world::{FrameMotion, SimConfig, World};

    /// Two balls at rest 0.1 mm apart, the skin 0.05 mm. Touching (range 0, the
    /// default) they never meet. Under a law that acts at a distance (the linear spring
    /// across the gap, range 0.2 mm: an attraction) the list takes the pair and the
    /// narrow phase hands it to the law, which pulls the balls together.
    #[test]
    fn contact_range_reaches_across_the_gap() {
        let m = Material::zro2();
        let run = |range: f64| {
            let cfg = SimConfig {
                law: LawConfig::new(LawKind::Linear),
                ball_material: m,
                wall_material: m,
                substrate: None,
                gravity: Vec3::zeros(),
                frame: FrameMotion::Static,
                dt_s: 1e-10,
                skin_m: 5e-5,
                parallel_min_balls: usize::MAX,
                v_limit_m_per_s: 100.0,
            };
            let mut p = Particles::with_capacity(2);
            let rho = m.density_kg_per_m3;
            p.push(Vec3::zeros(), Vec3::zeros(), 2.5e-3, rho);
            p.push(Vec3::new(0.0, 0.0, 5.1e-3), Vec3::zeros(), 2.5e-3, rho);
            let (mut w, _) = World::new(cfg, Vec::new(), p).unwrap();
            w.ball_law.range_m = range;
            w.neighbors.range_m = range;
            w.lists_stale = true;
            for _ in 0..3 {
                w.step().unwrap();
            }
            (
                w.neighbors.len(),
                w.pairs.touching.clone(),
                w.particles().vel[0].z,
            )
        };
        assert_eq!(run(0.0), (0, vec![], 0.0));
        let (listed, touching, v) = run(2e-4);
        assert_eq!((listed, touching), (1, vec![true]));
        assert!(v > 0.0, "ball 0 pulled towards ball 1: {v}");
    }
}
