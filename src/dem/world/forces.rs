//! The force computation of a step, in stages (docs/engine.md): the lists when stale
//! (broad phase, `lists.rs`) → the pair pass (narrow phase and law, `pair_pass.rs`) →
//! the assembly (pair sums, the wall pass of `wall_pass.rs`, the body force;
//! `assembly.rs`), compiled per law and per kind of sizes (`sizes.rs`).

use super::assembly::PartKick;
use super::sizes::{Mixed, OneSize, Sizes};
use super::{Kicked, StageClock, World};
use crate::dem::law::{ContactForce, LawVisitor};
use crate::dem::team::Exec;

impl World {
    /// Forces and torques of the current positions. With `kick_h` (the half step), the
    /// parallel path of a one-size system also does the second half kick part by part
    /// inside its assembly (one pass over the balls and one fork–join fewer per step) and
    /// returns what [`integrate::kick_uniform`](crate::dem::integrate::kick_uniform) would
    /// have; with `drift_next` too, each part then takes the exact velocity check and the
    /// next step's first half kick and drift (`World::step_ahead`). [`Kicked::No`]: not
    /// done, the caller kicks.
    pub(super) fn compute_forces(
        &mut self,
        exec: Exec,
        kick_h: Option<f64>,
        drift_next: bool,
    ) -> Kicked {
        struct Forces<'w, 'e>(&'w mut World, Exec<'e>, Option<f64>, bool);
        impl LawVisitor for Forces<'_, '_> {
            type Out = Kicked;
            fn visit<M: ContactForce>(self) -> Kicked {
                self.0.forces_with::<M>(self.1, self.2, self.3)
            }
        }
        let kind = self.ball_law.kind;
        kind.visit(Forces(self, exec, kick_h, drift_next))
    }

    fn forces_with<M: ContactForce>(
        &mut self,
        exec: Exec,
        kick_h: Option<f64>,
        drift_next: bool,
    ) -> Kicked {
        let mut clock = StageClock::start(self.step);
        let lim = 0.5 * self.config.skin_m;
        if self.lists_stale
            || self.displacement2_since_build > lim * lim
            || self.neighbors.ref_positions().len() != self.particles.len()
        {
            // (`after_list_build` refreshes the one-size coefficients.)
            let build = std::time::Instant::now();
            self.rebuild(exec);
            self.stage_times.list_builds += 1;
            self.stage_times.lists_s += build.elapsed().as_secs_f64();
            clock.restart();
        }
        let dt = self.config.dt_s;
        let (ball, wall, substrate) = (self.ball_law, self.wall_law, self.substrate_law);
        // The second half kick (parallel path, one size with shared 1/m and 1/I), formed
        // as `integrate::kick_uniform` forms it.
        let kick = match (kick_h, self.uniform.and_then(|u| u.inverse)) {
            (Some(h), Some(u)) if self.parallel() => {
                let (cv, cw) = (h * u.inv_mass, h * u.inv_inertia);
                if drift_next {
                    PartKick::KickDrift(cv, cw)
                } else {
                    PartKick::Kick(cv, cw)
                }
            }
            _ => PartKick::None,
        };
        match self.uniform {
            Some(u) => {
                let z = OneSize {
                    ball: ball.constants(u.ball.splat(), dt),
                    wall: wall.constants(u.wall.splat(), dt),
                    substrate: substrate.constants(u.substrate.splat(), dt),
                    radius: u.radius,
                    rsum: u.rsum,
                };
                self.forces_sized::<M, OneSize>(exec, &z, kick, clock)
            }
            None => {
                let z = Mixed {
                    ball: &ball,
                    wall: &wall,
                    substrate: &substrate,
                    dt,
                };
                self.forces_sized::<M, Mixed>(exec, &z, kick, clock)
            }
        }
    }

    fn forces_sized<M: ContactForce, Z: Sizes>(
        &mut self,
        exec: Exec,
        z: &Z,
        kick: PartKick,
        mut clock: StageClock,
    ) -> Kicked {
        let par = self.parallel();
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let mut sc = std::mem::take(&mut self.pair_scratch);
        self.events = self.pair_pass::<M, Z>(exec, z, par, &mut sc, &mut force, &mut torque);
        self.stage_times.pairs_s += clock.lap();
        let kicked = if par {
            self.assemble_parts::<Z>(exec, z, &sc, &mut force, &mut torque, kick)
        } else {
            self.assemble_serial::<Z>(z, &mut force, &mut torque);
            Kicked::No
        };
        self.particles.force = force;
        self.particles.torque = torque;
        self.pair_scratch = sc;
        self.stage_times.assembly_s += clock.lap();
        kicked
    }
}
