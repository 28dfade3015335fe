//! Verification of the elastic–perfectly-plastic substrate (Thornton 1997, law/thornton.rs)
//! against its closed forms, with the tolerances stated per test: restitution, peak force
//! and contact time vs impact speed, the elastic limit, and the energy balance.

use bic::dem;
use bic::dem::impact::{run_impact, ImpactResult, ImpactSpec, Target};
use bic::dem::law::thornton::{thornton_restitution, ThorntonPair};
use bic::dem::law::{ContactLaw, LawConfig, LawKind};
use bic::dem::material::{sphere_mass, Material, Substrate, SubstrateKind};
use bic::dem::walls::{Wall, WallRole, WallShape};
use bic::dem::{FrameMotion, Particles, SimConfig, Vec3, World};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The yield speed of a ball of diameter `d` on `kind` (closed form).
fn yield_speed(d: f64, kind: SubstrateKind) -> f64 {
    let ball = Material::zro2();
    let law = ContactLaw::substrate(
        &LawConfig::new(LawKind::Hertz),
        &ball,
        &Substrate::preset(kind),
    )
    .unwrap();
    ThorntonPair::of(&law, 0.5 * d).yield_speed(sphere_mass(d, ball.density_kg_per_m3))
}

fn impact(d: f64, v: f64, kind: SubstrateKind, steps: Option<f64>) -> ImpactResult {
    let mut s = ImpactSpec::new(d, v, Target::Wall, LawKind::Hertz);
    s.substrate = Some(Substrate::preset(kind));
    if let Some(n) = steps {
        s.steps_per_contact = n;
    }
    run_impact(&s).unwrap()
}

/// Restitution vs v / v_y from 0.5 to 100 against Thornton's closed form, within 1 %
/// (the tolerance; measured: 2e-4 at the default 50 steps), both titanium
/// substrates and two ball sizes; below v_y the impact is elastic (e = 1 within 0.1 %).
#[test]
fn restitution_follows_thorntons_closed_form() {
    for kind in [SubstrateKind::TiCp2, SubstrateKind::Ti6al4v] {
        for d in [0.002, 0.005] {
            let vy = yield_speed(d, kind);
            for q in [0.5, 1.5, 3.0, 10.0, 30.0, 100.0] {
                let r = impact(d, q * vy, kind, None);
                let e_th = thornton_restitution(1.0 / q);
                let t = &r.theory;
                assert!(rel(t.get("thornton_restitution").unwrap(), e_th) < 1e-9);
                assert!(rel(t.get("thornton_yield_speed_m_per_s").unwrap(), vy) < 1e-12);
                let err = rel(r.restitution, e_th);
                println!(
                    "{kind:?} d={d} v/vy={q}: e={:.5} theory {e_th:.5} err {err:.1e}",
                    r.restitution
                );
                assert!(
                    err < 0.01,
                    "{kind:?} d={d} v/vy={q}: {} vs {e_th}",
                    r.restitution
                );
                if q < 1.0 {
                    assert!(rel(r.restitution, 1.0) < 1e-3);
                }
            }
        }
    }
}

/// Peak force within 0.5 % at the default resolution (measured: 4e-4); contact time
/// (until the force returns to zero at the permanent indentation) within 0.5 % at 200
/// steps per unloading-equivalent duration (measured: 1.7e-3; at 50 steps the force-end
/// interpolation of one step costs up to 1.1 %).
#[test]
fn peak_force_and_contact_time_follow_closed_form() {
    let kind = SubstrateKind::TiCp2;
    let vy = yield_speed(0.005, kind);
    let mut last_tc = f64::INFINITY;
    for q in [0.5, 3.0, 10.0, 30.0, 100.0] {
        let r = impact(0.005, q * vy, kind, None);
        let t = &r.theory;
        let ef = rel(r.max_force_n, t.get("thornton_max_force_n").unwrap());
        assert!(ef < 0.005, "v/vy={q}: force {ef}");
        let r2 = impact(0.005, q * vy, kind, Some(200.0));
        let tc = t.get("thornton_contact_time_s").unwrap();
        let et = rel(r2.contact_time_s, tc);
        println!("v/vy={q}: force err {ef:.1e}, contact time {tc:.4e} s err {et:.1e}");
        assert!(et < 0.005, "v/vy={q}: contact time {et}");
        // The loading line is softer than Hertz, the unloading stiffer: the contact still
        // shortens with speed.
        assert!(tc < last_tc);
        last_tc = tc;
    }
}

/// With p_y so high that no impact yields (delta_y = 2 R* at p_y = 0.9 E*), the law is
/// the undamped Hertz law to the last bit: the same impact, normal and oblique, gives the
/// same numbers as the Hertz law on the same (elastic) substrate with e = 1.
#[test]
fn elastic_limit_is_exactly_hertz() {
    let ball = Material {
        restitution: 1.0,
        ..Material::zro2()
    };
    let mut ti = Substrate::preset(SubstrateKind::TiCp2);
    ti.material.restitution = 1.0;
    let e_star = bic::dem::material::effective_young(&ball, &ti.material);
    let plastic = Substrate {
        yield_pressure_pa: Some(0.9 * e_star),
        ..ti
    };
    let elastic = Substrate {
        yield_pressure_pa: None,
        ..ti
    };
    for (v, angle) in [(0.3, 0.0), (5.0, 0.0), (3.0, 30.0), (3.0, 70.0)] {
        let run = |s: Substrate| {
            let mut spec = ImpactSpec::new(0.005, v, Target::Wall, LawKind::Hertz);
            spec.material = ball;
            spec.angle_deg = angle;
            spec.substrate = Some(s);
            // The same step for both: the Hertz law's.
            spec.dt_s = Some(2e-8);
            run_impact(&spec).unwrap()
        };
        let (a, b) = (run(plastic), run(elastic));
        assert_eq!(a.steps, b.steps);
        for (x, y) in [
            (a.max_overlap_m, b.max_overlap_m),
            (a.max_force_n, b.max_force_n),
            (a.contact_time_s, b.contact_time_s),
            (a.restitution, b.restitution),
            (a.rebound_spin_rad_per_s, b.rebound_spin_rad_per_s),
            (
                a.restitution_tangential.unwrap_or(0.0),
                b.restitution_tangential.unwrap_or(0.0),
            ),
        ] {
            assert_eq!(x.to_bits(), y.to_bits(), "v={v} angle={angle}: {x} vs {y}");
        }
        assert_eq!(a.peak_stress_pa, b.peak_stress_pa);
        assert_eq!(a.theory.get("thornton_plastic_work_j"), Some(0.0));
    }
}

/// Energy balance through a plastic impact (v / v_y = 50, normal, no gravity): at every
/// step kinetic + elastic + plastic work equals the initial kinetic energy within 1e-3,
/// and after the impact the plastic work is the closed form's.
#[test]
fn energy_balance_kinetic_is_elastic_plus_plastic() {
    let d = 0.005;
    let r = 0.5 * d;
    let ball = Material::zro2();
    let sub = Substrate::preset(SubstrateKind::TiCp2);
    let v = 50.0 * yield_speed(d, SubstrateKind::TiCp2);
    let mut particles = Particles::with_capacity(1);
    particles.push(
        Vec3::new(0.0, 0.0, -r),
        Vec3::new(0.0, 0.0, v),
        r,
        ball.density_kg_per_m3,
    );
    let top = Wall {
        shape: WallShape::HorizontalPlane {
            z_m: 0.0,
            facing_up: false,
        },
        role: WallRole::Top,
    };
    let cfg = SimConfig {
        law: LawConfig::new(LawKind::Hertz),
        ball_material: ball,
        wall_material: ball,
        substrate: Some(sub),
        gravity: Vec3::zeros(),
        frame: FrameMotion::Static,
        dt_s: 2e-8,
        skin_m: 0.1 * d,
        parallel_min_balls: usize::MAX,
        v_limit_m_per_s: 100.0,
    };
    let (mut w, _) = World::new(cfg, vec![top], particles).unwrap();
    let e0 = w.mechanical_energy();
    let (mut worst, mut wp_last, mut touched) = (0.0f64, 0.0f64, false);
    for _ in 0..5000 {
        w.step().unwrap();
        let wp = w.plastic_work();
        if wp > 0.0 {
            touched = true;
            wp_last = wp;
            worst = worst.max(rel(w.mechanical_energy() + wp, e0));
        }
        if touched && w.walls_state().dmax[0] == 0.0 {
            break;
        }
    }
    assert!(
        touched && w.walls_state().dmax[0] == 0.0,
        "the impact did not end"
    );
    println!("worst energy error {worst:.2e}");
    assert!(worst < 1e-3, "{worst}");
    let law = *w.substrate_law();
    let th = ThorntonPair::of(&law, r).impact(w.particles().mass[0], v);
    assert!(rel(wp_last, th.plastic.work_j) < 1e-3);
    let ke = 0.5 * w.particles().mass[0] * w.particles().vel[0].norm_squared();
    assert!(rel(ke + wp_last, e0) < 1e-3);
}

/// Bad substrate input is refused with the field named.
#[test]
fn bad_substrate_input_names_the_field() {
    let ball = Material::zro2();
    let cfg = LawConfig::new(LawKind::Hertz);
    let mut s = Substrate::preset(SubstrateKind::Ti6al4v);
    s.yield_pressure_pa = Some(0.0);
    let e = ContactLaw::substrate(&cfg, &ball, &s).unwrap_err();
    assert!(matches!(e, dem::Error::YieldPressure { .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "yield-pressure = 0.0000 MPa must be > 0 (the substrate's limiting contact pressure)"
    );
    s.yield_pressure_pa = Some(2e11);
    let e = ContactLaw::substrate(&cfg, &ball, &s).unwrap_err();
    assert!(matches!(e, dem::Error::YieldPressureAboveModulus { .. }));
    let e = e.to_string();
    assert!(
        e.starts_with("yield-pressure = 200000.0000 MPa must be below the ball–substrate E* = ")
    );
    s = Substrate::preset(SubstrateKind::TiCp2);
    s.material.yield_stress_pa = Some(-1.0);
    let e = ContactLaw::substrate(&cfg, &ball, &s)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "yield_stress_pa = -1 must be > 0 (a finite yield stress, Pa)"
    );
    let e = ContactLaw::new(&LawConfig::new(LawKind::Thornton), &ball, &ball, false).unwrap_err();
    assert!(matches!(
        e,
        dem::Error::SubstrateOnlyLaw {
            law: LawKind::Thornton
        }
    ));
    assert_eq!(
        e.to_string(),
        "law = thornton: the elastic–plastic law is the substrate's; choose it with \
         --substrate ti-cp2 | ti6al4v (balls and chamber walls use linear or hertz)"
    );
    let mut spec = ImpactSpec::new(0.005, 1.0, Target::Ball, LawKind::Hertz);
    spec.substrate = Some(Substrate::preset(SubstrateKind::TiCp2));
    assert_eq!(
        run_impact(&spec).unwrap_err().to_string(),
        "substrate applies to --target wall only (the wall is the substrate)"
    );
}

/// From the command line: `bic impact --substrate` reports the elastic–plastic impact
/// beside its theory, and `bic simulate --preset physical` runs on the yielding CP Ti.
#[test]
fn cli_takes_a_substrate_and_presets() {
    let bin = env!("CARGO_BIN_EXE_bic");
    let out = std::process::Command::new(bin)
        .args(["impact", "--substrate", "ti6al4v", "--v", "3", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = r["restitution"].as_f64().unwrap();
    let th = r["theory"]["thornton_restitution"].as_f64().unwrap();
    assert!(rel(e, th) < 0.01 && th < 0.9, "{e} vs {th}");
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(bin)
        .args([
            "simulate", "--preset", "physical", "--d", "5", "--balls", "20",
        ])
        .args(["--time", "0.06", "--window", "0.03", "--json", "--out"])
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["condition"]["substrate"]["material"], "ti-cp2");
    assert_eq!(s["condition"]["substrate"]["law"], "thornton");
    assert_eq!(s["condition"]["tensile"], "clip");
    assert!(s["top"]["plastic"]["yield_pressure_mpa"].as_f64().unwrap() == 770.0);
}
