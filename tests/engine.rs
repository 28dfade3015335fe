//! Engine properties: energy conservation, neighbour search = brute force, determinism
//! across thread counts, checkpoint round trip, blow-up detection.

use bic::dem::law::{LawConfig, LawKind};
use bic::dem::material::Material;
use bic::dem::neighbors::brute_force_contacts;
use bic::dem::walls::{closed_cylinder, Wall, WallRole, WallShape};
use bic::dem::{FrameMotion, Particles, SimConfig, Vec3, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn config(law: LawKind, dt: f64) -> SimConfig {
    SimConfig {
        law: LawConfig::new(law),
        ball_material: Material::zro2(),
        wall_material: Material::zro2(),
        substrate: None,
        gravity: Vec3::new(0.0, 0.0, -9.80665),
        frame: FrameMotion::Static,
        dt_s: dt,
        skin_m: 0.3e-3,
        parallel_min_balls: usize::MAX,
        v_limit_m_per_s: 200.0,
    }
}

/// Random polydisperse balls (radii r_lo..r_hi) in the 20 x 40 mm cylinder, some
/// overlapping each other and the walls, with random velocities.
fn random_packing(n: usize, r_lo: f64, r_hi: f64, seed: u64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Particles::with_capacity(n);
    while p.len() < n {
        let r = if r_lo < r_hi {
            rng.gen_range(r_lo..r_hi)
        } else {
            r_lo
        };
        // Overlaps of at most 0.1 % of the radius, so that contacts exist but forces stay sane.
        let inset = r * (1.0 - 1e-3);
        let mut rho = rng.gen_range(0.0..(0.02 - inset));
        if rng.gen_bool(0.1) {
            rho = 0.02 - inset; // touching the side wall
        }
        let phi = rng.gen_range(0.0..std::f64::consts::TAU);
        let mut z = rng.gen_range(inset..(0.04 - inset));
        if rng.gen_bool(0.05) {
            z = inset; // touching the floor
        } else if rng.gen_bool(0.05) {
            z = 0.04 - inset; // touching the top
        }
        let mut x = Vec3::new(rho * phi.cos(), rho * phi.sin(), z);
        if !p.is_empty() && rng.gen_bool(0.4) {
            // Touching a random earlier ball.
            let j = rng.gen_range(0..p.len());
            let dir = Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            )
            .normalize();
            x = p.pos[j] + dir * (r + p.radius[j]) * (1.0 - 5e-4);
            let rr = (x.x * x.x + x.y * x.y).sqrt();
            if rr > 0.02 - inset || x.z < inset || x.z > 0.04 - inset {
                continue;
            }
        }
        let ok = (0..p.len()).all(|j| (p.pos[j] - x).norm() > (1.0 - 1e-3) * (r + p.radius[j]));
        if ok {
            let v = Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
            );
            p.push(x, v, r, 6000.0);
        }
    }
    p
}

/// Neighbour search gives exactly the brute-force contact set, also after many steps of
/// motion (list reuse with skin, rebuilds), and wall contacts match direct probing.
#[test]
fn neighbour_search_equals_brute_force() {
    for (seed, (lo, hi)) in [
        (1u64, (0.5e-3, 2.5e-3)),
        (2, (1.0e-3, 1.1e-3)),
        (3, (0.3e-3, 4.0e-3)),
    ] {
        let p = random_packing(300, lo, hi, seed);
        let (mut w, _) =
            World::new(config(LawKind::Hertz, 2e-7), closed_cylinder(0.02, 0.04), p).unwrap();
        let mut checked = 0;
        let mut pair_contacts = 0;
        let mut total_wall = 0;
        for step in 0..2000 {
            w.step().unwrap();
            if step % 50 != 0 {
                continue;
            }
            // The engine's touching set was computed at the current positions.
            let mut engine: Vec<(u32, u32)> = (0..w.neighbors().len())
                .filter(|&k| w.pairs().touching[k])
                .map(|k| (w.neighbors().pair_i[k], w.neighbors().pair_j[k]))
                .collect();
            engine.sort_unstable();
            let brute = brute_force_contacts(&w.particles().pos, &w.particles().radius);
            assert_eq!(engine, brute, "seed {seed} step {step}");
            pair_contacts += brute.len();
            let nw = w.n_walls();
            let mut wall_contacts = 0;
            for i in 0..w.particles().len() {
                for k in 0..nw {
                    let probe = w.walls()[k].probe(&w.particles().pos[i], w.particles().radius[i]);
                    assert_eq!(
                        probe.is_some(),
                        w.walls_state().overlap[i * nw + k] > 0.0,
                        "ball {i} wall {k}"
                    );
                    wall_contacts += probe.is_some() as usize;
                }
            }
            total_wall += wall_contacts;
            checked += 1;
        }
        assert!(pair_contacts > 100, "{pair_contacts}");
        assert!(total_wall > 20, "packing should touch walls: {total_wall}");
        assert!(w.neighbor_builds() > 1, "list must have been rebuilt");
        assert!(checked >= 40);
    }
}

/// The parallel list build (fixed blocks of balls, joined in order) gives the serial
/// build's list exactly, on polydisperse packings of several blocks.
#[test]
fn parallel_list_build_equals_serial() {
    use bic::dem::team::{Exec, Team};
    let team = Team::new(2);
    for (n, seed) in [(2100, 11u64), (3500, 12)] {
        let p = random_packing(n, 0.5e-3, 0.8e-3, seed);
        let mut a = bic::dem::neighbors::VerletList::new(0.3e-3);
        a.build(&p.pos, &p.radius);
        assert!(
            a.pair_i.len() > n / 4,
            "{n} balls: {} pairs",
            a.pair_i.len()
        );
        for exec in [Exec::Rayon, Exec::Team(&team)] {
            let mut b = bic::dem::neighbors::VerletList::new(0.3e-3);
            b.build_with(&p.pos, &p.radius, exec);
            assert_eq!((&a.pair_i, &a.pair_j), (&b.pair_i, &b.pair_j), "{n} balls");
        }
    }
}

/// Energy: e = 1, mu = 0, a ball bouncing on a floor under gravity conserves mechanical
/// energy over 1000 bounces' worth of steps (~7e7 steps). Bound: 2e-5 of the bounce
/// energy at 200 steps per contact. Justification: velocity Verlet integrates the flight
/// exactly and is symplectic inside a contact, but the contact force is not smooth at
/// first touch (Hertz: delta^1.5; linear: a kink), so each bounce leaves an error that
/// falls as ~(steps per contact)^-2.5 (measured, Hertz: 3.2e-4 at 50 steps, 9.9e-6 at
/// 200); 1e-6 would need ~500 steps per contact.
#[test]
fn bouncing_ball_conserves_energy() {
    // Hertz only: the linear law's 0.86 us contact against a 9 ms flight would need 3e9
    // steps for 1000 bounces.
    {
        let law = LawKind::Hertz;
        let mut m = Material::zro2();
        m.restitution = 1.0;
        m.friction = 0.0;
        let r = 0.0025;
        let h = 1e-4; // drop height above contact
        let mut p = Particles::with_capacity(1);
        p.push(Vec3::new(0.0, 0.0, r + h), Vec3::zeros(), r, 6000.0);
        let floor = vec![Wall {
            shape: WallShape::HorizontalPlane {
                z_m: 0.0,
                facing_up: true,
            },
            role: WallRole::Bottom,
        }];
        let mut cfg = config(law, 1.0);
        cfg.ball_material = m;
        cfg.wall_material = m;
        let v_imp = (2.0 * 9.80665 * h).sqrt();
        let (probe, _) = World::new(cfg.clone(), floor.clone(), p.clone()).unwrap();
        let (_, dur) = probe.contact_limits(v_imp);
        cfg.dt_s = dur / 200.0;
        let period = 2.0 * (2.0 * h / 9.80665).sqrt() + dur;
        let steps = (1000.0 * period / cfg.dt_s) as u64;
        let (mut w, _) = World::new(cfg, floor, p).unwrap();
        w.step().unwrap();
        // Energy measured from the contact level: E = m g h at the start.
        let e_ref = w.particles().mass[0] * 9.80665 * r;
        let e0 = w.mechanical_energy() - e_ref;
        let mut bounces = 0;
        let mut was = false;
        let mut worst: f64 = 0.0;
        for _ in 0..steps {
            w.step().unwrap();
            let touching = w.walls_state().overlap[0] > 0.0;
            if touching && !was {
                bounces += 1;
            }
            if !touching {
                worst = worst.max((w.mechanical_energy() - e_ref - e0).abs() / e0);
            }
            was = touching;
        }
        println!(
            "{law:?}: {bounces} bounces, {steps} steps, worst relative energy error {worst:.2e}"
        );
        assert!(bounces >= 990, "{bounces}");
        assert!(worst < 2e-5, "{law:?}: {worst}");
    }
}

fn state_bits(w: &World) -> Vec<u64> {
    let p = w.particles();
    let mut out = Vec::new();
    for i in 0..p.len() {
        for v in [p.pos[i], p.vel[i], p.omega[i], p.force[i]] {
            out.extend(v.iter().map(|x| x.to_bits()));
        }
    }
    out
}

fn vibrating_world(parallel_min: usize, (r_lo, r_hi): (f64, f64)) -> World {
    let p = random_packing(1500, r_lo, r_hi, 7);
    let mut cfg = config(LawKind::Hertz, 5e-8);
    cfg.parallel_min_balls = parallel_min;
    cfg.frame = FrameMotion::VerticalSine {
        amplitude_m: 0.04,
        frequency_hz: 20.0,
        start_s: 0.0,
    };
    World::new(cfg, closed_cylinder(0.02, 0.04), p).unwrap().0
}

/// Determinism: the same input gives identical state bits and contact events on 1, 2 and
/// 3 threads, on the parallel code path (forced on; on a team of dedicated threads and on
/// rayon's shared pool, as a sweep runs it) and on the serial one; and the two
/// paths give the same state bits (they add the forces on a ball in the same order; only
/// the onset energy sums are associated differently, per chunk of pairs in parallel).
/// Mixed sizes and one size (where the parallel assembly also takes the second half
/// kick, and the pair buckets take one record for both balls of a pair).
#[test]
fn deterministic_across_thread_counts() {
    for sizes in [(0.8e-3, 1.2e-3), (1.0e-3, 1.0e-3)] {
        deterministic_across_thread_counts_for(sizes);
    }
}

fn deterministic_across_thread_counts_for(sizes: (f64, f64)) {
    let run_on = |threads: usize, parallel_min: usize, shared: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut w = vibrating_world(parallel_min, sizes);
            w.share_threads(shared);
            // Contact events of every step too (summed per fixed pair chunk in parallel).
            let mut events = Vec::new();
            for _ in 0..3000 {
                w.step().unwrap();
                events.push(w.events().ball_ball_onsets as u64);
                events.push(w.events().ball_ball_onset_ke_j.to_bits());
            }
            assert!(
                events.iter().step_by(2).sum::<u64>() > 0,
                "no ball–ball onsets"
            );
            let np = w.neighbors().pair_i.len();
            assert!(np > 512, "{np} listed pairs: fewer than three chunks");
            (state_bits(&w), events)
        })
    };
    let run = |threads: usize, parallel_min: usize| run_on(threads, parallel_min, false);
    let par = run(1, 0);
    assert_eq!(par, run(2, 0), "parallel path, 1 vs 2 threads");
    assert_eq!(
        par,
        run_on(2, 0, true),
        "parallel path, 1 vs 2 shared threads"
    );
    assert_eq!(par, run(3, 0), "parallel path, 1 vs 3 threads");
    let ser = run(1, usize::MAX);
    assert_eq!(ser, run(2, usize::MAX), "serial path, 1 vs 2 threads");
    assert!(
        par.0 == ser.0,
        "{sizes:?}: parallel and serial paths: state bits differ"
    );
    let onsets = |e: &[u64]| e.iter().step_by(2).copied().collect::<Vec<_>>();
    assert_eq!(onsets(&par.1), onsets(&ser.1), "onset counts");
}

/// Stepping ahead (each step takes the next one's kick and drift inside its force
/// assembly) gives plain stepping's bits: one size, parallel path, on 1 and 2 threads.
/// The view a step ahead returns reads what the plain step's view reads: the time, the
/// walls' contact state, the events, and `step_velocity` / `step_position` of every ball
/// touching a wall; the world refuses a new dt and takes the drift it did ahead at the
/// next step.
#[test]
fn step_ahead_gives_plain_stepping_bits() {
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let world = || {
                let p = random_packing(1500, 1.0e-3, 1.0e-3, 11);
                let mut cfg = config(LawKind::Hertz, 5e-8);
                cfg.parallel_min_balls = 0;
                // A thin skin: list builds every few hundred steps, also ahead.
                cfg.skin_m = 0.03e-3;
                cfg.frame = FrameMotion::VerticalSine {
                    amplitude_m: 0.04,
                    frequency_hz: 20.0,
                    start_s: 0.0,
                };
                World::new(cfg, closed_cylinder(0.02, 0.04), p).unwrap().0
            };
            let (mut a, mut b) = (world(), world());
            let (steps, nw) = (3000, a.n_walls());
            let (mut ahead, mut on_walls) = (0, 0);
            for k in 0..steps {
                let va = a.step().unwrap();
                let vb = b.step_ahead(k + 1 < steps).unwrap();
                assert!(!va.is_ahead());
                ahead += vb.is_ahead() as usize;
                assert_eq!(va.time_s().to_bits(), vb.time_s().to_bits());
                assert_eq!(va.step_count(), vb.step_count());
                let (wa, wb) = (va.walls_state(), vb.walls_state());
                assert_eq!(wa.overlap, wb.overlap, "step {k}");
                assert_eq!(wa.fn_n, wb.fn_n, "step {k}");
                assert_eq!(wa.dmax, wb.dmax, "step {k}");
                assert_eq!(va.events().ball_ball_onsets, vb.events().ball_ball_onsets);
                assert_eq!(va.neighbor_builds(), vb.neighbor_builds());
                for i in 0..va.n_balls() {
                    if (0..nw).any(|w| wa.overlap[i * nw + w] > 0.0) {
                        on_walls += 1;
                        // Not ahead, the view reads the particles' values.
                        let (ua, ub) = (va.step_velocity(i), vb.step_velocity(i));
                        assert_eq!(ua.map(f64::to_bits), ub.map(f64::to_bits), "step {k}");
                        let (xa, xb) = (va.step_position(i), vb.step_position(i));
                        assert_eq!(xa.map(f64::to_bits), xb.map(f64::to_bits), "step {k}");
                    }
                }
                if k == steps / 2 {
                    assert_eq!(a.last_step().step_velocity(0), a.particles().vel[0]);
                    assert!(b.set_dt(4e-8).is_err(), "dt changed while ahead");
                }
            }
            assert_eq!(ahead, steps - 1, "{threads} threads: steps taken ahead");
            assert!(on_walls > 10_000, "{on_walls} ball-steps on walls");
            assert!(
                a.neighbor_builds() > 2,
                "{} list builds",
                a.neighbor_builds()
            );
            assert!(!b.is_ahead());
            assert_eq!(
                state_bits(&a),
                state_bits(&b),
                "{threads} threads: state bits"
            );
        });
    }
}

/// A world stepped ahead (a parallel step of one size) until its next step.
fn world_ahead() -> World {
    let mut cfg = config(LawKind::Hertz, 5e-8);
    cfg.parallel_min_balls = 0;
    let p = random_packing(200, 1.0e-3, 1.0e-3, 5);
    let mut w = World::new(cfg, closed_cylinder(0.02, 0.04), p).unwrap().0;
    w.step().unwrap();
    assert!(w.step_ahead(true).unwrap().is_ahead());
    w
}

/// Ahead, the half-stepped state cannot be read outside the step's view.
#[test]
#[should_panic(expected = "stepped ahead")]
fn particles_refused_while_ahead() {
    world_ahead().particles();
}

#[test]
#[should_panic(expected = "stepped ahead")]
fn snapshot_refused_while_ahead() {
    world_ahead().snapshot();
}

#[test]
#[should_panic(expected = "stepped ahead")]
fn energy_refused_while_ahead() {
    world_ahead().mechanical_energy();
}

/// Ahead, the view refuses the full-step state of a ball on no wall (not kept).
#[test]
#[should_panic(expected = "touches no wall")]
fn step_velocity_of_a_ball_off_the_walls_refused_ahead() {
    let w = world_ahead();
    let v = w.last_step();
    let nw = v.n_walls();
    let free = (0..v.n_balls())
        .find(|&i| (0..nw).all(|k| v.walls_state().overlap[i * nw + k] == 0.0))
        .expect("a ball on no wall");
    v.step_velocity(free);
}

/// Ahead, the setters refuse; the next step brings the world back, and they work again.
#[test]
fn setters_refuse_while_ahead() {
    let mut w = world_ahead();
    let ahead = |r: Result<_, bic::dem::Error>, what: &str| {
        let e = r.unwrap_err();
        assert!(matches!(e, bic::dem::Error::Ahead { .. }), "{e:?}");
        let msg = format!("{what} cannot change between a step taken ahead and the next one");
        assert_eq!(e.to_string(), msg);
    };
    ahead(w.set_velocity(0, Vec3::zeros()), "a ball's velocity");
    ahead(w.set_position(0, Vec3::zeros()), "a ball's position");
    ahead(w.set_frame(FrameMotion::Static), "the frame motion");
    ahead(w.set_skin(1e-4), "the skin");
    ahead(w.set_wall_shape(0, w.walls()[0].shape), "a wall");
    ahead(w.set_dt(1e-7).map(|_| ()), "dt");
    // Refused ahead, allowed (no half-stepped state) in between.
    assert!(w.time_s() > 0.0 && w.walls_state().overlap.len() == 200 * w.n_walls());
    w.set_parallel_min_balls(0);
    assert!(!w.step().unwrap().is_ahead());
    let v = w.particles().vel[0];
    w.set_velocity(0, v).unwrap();
    let e = w.set_velocity(200, v).unwrap_err();
    assert!(matches!(
        e,
        bic::dem::Error::NoBall {
            index: 200,
            len: 200
        }
    ));
    assert_eq!(e.to_string(), "ball 200: the world has 200 balls (0..200)");
    w.set_frame(FrameMotion::Static).unwrap();
    w.snapshot();
}

/// Checkpoint: snapshot -> bytes -> restore -> continue equals never stopping, bit for bit.
#[test]
fn checkpoint_round_trip_is_exact() {
    let mut a = vibrating_world(usize::MAX, (0.8e-3, 1.2e-3));
    for _ in 0..1500 {
        a.step().unwrap();
    }
    let bytes = bincode::serialize(&a.snapshot()).unwrap();
    let mut b = World::from_snapshot(bincode::deserialize(&bytes).unwrap()).unwrap();
    for _ in 0..1500 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(state_bits(&a), state_bits(&b));
    assert_eq!(a.time_s().to_bits(), b.time_s().to_bits());
}

/// The paper's time step with the linear law is past the stability bound for ball–ball
/// contacts: the world warns, naming the bound, and a blow-up stops with the step and ball.
#[test]
fn unstable_dt_warns_and_blow_up_is_reported() {
    let mut p = Particles::with_capacity(2);
    p.push(
        Vec3::new(0.0, 0.0, 0.01),
        Vec3::new(0.0, 0.0, 5.0),
        0.0025,
        6000.0,
    );
    p.push(
        Vec3::new(0.0, 0.0, 0.01 + 0.005),
        Vec3::new(0.0, 0.0, -5.0),
        0.0025,
        6000.0,
    );
    let p0 = p.clone();
    let m = bic::dem::material::sphere_mass(0.005, 6000.0);
    let kn = 5.48e9;
    let dt = bic::dem::timestep::paper_dt(m, kn) * 1.5;
    let mut cfg = config(LawKind::Linear, dt);
    cfg.v_limit_m_per_s = 50.0;
    let (mut w, warnings) = World::new(cfg, closed_cylinder(0.02, 0.04), p).unwrap();
    assert!(
        warnings.iter().any(|s| s.contains("stability bound")),
        "{warnings:?}"
    );
    let mut err = None;
    for _ in 0..10_000 {
        if let Err(e) = w.step() {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("must blow up");
    let msg = e.to_string();
    assert!(msg.contains("step") && msg.contains("ball"), "{msg}");
    assert!(e.ball < 2);
    // The parallel path stepping ahead checks in its assembly: the same error (step,
    // ball, speed) as the plain step's check.
    let mut cfg = w.config().clone();
    cfg.parallel_min_balls = 0;
    let ahead_err = |ahead: bool| {
        let (mut w, _) = World::new(cfg.clone(), closed_cylinder(0.02, 0.04), p0.clone()).unwrap();
        (0..10_000)
            .find_map(|_| w.step_ahead(ahead).err())
            .expect("must blow up")
            .to_string()
    };
    assert_eq!(ahead_err(false), ahead_err(true));
}

/// A wall moved with `World::set_wall_shape` (the lid closing after settling) is seen at
/// once: a ball rising towards a lid moved to within a quarter skin of it touches the lid
/// in the first step its overlap is positive, although it moves less than skin / 2 (so no
/// list build would otherwise refresh its wall candidates; before the method, editing
/// the wall directly let the ball pass into the lid unseen until the next build).
#[test]
fn moved_lid_is_seen_at_once() {
    let mut cfg = config(LawKind::Hertz, 1e-7);
    cfg.gravity = Vec3::zeros();
    let r = 2.5e-3;
    let mut p = Particles::with_capacity(1);
    p.push(Vec3::new(0.0, 0.0, 0.010), Vec3::zeros(), r, 6000.0);
    let mut w = World::new(cfg, closed_cylinder(0.020, 0.040), p).unwrap().0;
    w.step().unwrap();
    let lid = (0..w.walls().len())
        .find(|&k| w.walls()[k].role == WallRole::Top)
        .unwrap();
    let lid_z = 0.010 + r + 0.25 * w.config().skin_m;
    w.set_wall_shape(
        lid,
        WallShape::HorizontalPlane {
            z_m: lid_z,
            facing_up: false,
        },
    )
    .unwrap();
    w.set_velocity(0, Vec3::new(0.0, 0.0, 1.0)).unwrap();
    for _ in 0..2_000 {
        w.step().unwrap();
        let gap = lid_z - (w.particles().pos[0].z + r);
        if gap < 0.0 {
            assert!(
                w.walls_state().overlap[lid] > 0.0, // ball 0: column `lid` of the wall state
                "the ball overlaps the moved lid by {:.3e} m and no contact is seen",
                -gap
            );
            // Seen in the first overlapping step: the overlap is at most one step's travel.
            assert!(
                -gap <= 1.0 * w.config().dt_s * 1.001,
                "first overlap {:.3e} m",
                -gap
            );
            return;
        }
    }
    panic!("the ball never reached the lid");
}

/// `World::set_skin` rebuilds the lists before the next force computation (the skin
/// grows from settling to vibration, and a list built with the smaller skin would miss
/// pairs the larger displacement allowance lets close), and only then.
#[test]
fn set_skin_rebuilds_the_lists_at_once() {
    let mut w = World::new(
        config(LawKind::Hertz, 1e-7),
        closed_cylinder(0.020, 0.040),
        random_packing(40, 1e-3, 1e-3, 3),
    )
    .unwrap()
    .0;
    w.step().unwrap();
    let b = w.neighbor_builds();
    w.step().unwrap();
    assert_eq!(w.neighbor_builds(), b, "no displacement, no build");
    w.set_skin(2.0 * w.config().skin_m).unwrap();
    w.step().unwrap();
    assert_eq!(w.neighbor_builds(), b + 1);
    w.step().unwrap();
    assert_eq!(w.neighbor_builds(), b + 1);
}
