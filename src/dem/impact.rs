//! Single-impact calculator: one ball against the flat top wall or an identical ball at
//! rest. It is both a quick tool (`bic impact`) and the verification driver of the tests.

use super::error::{Error, ParseError};
use super::law::{LawConfig, LawKind, TensilePolicy};
use super::material::{harmonic, Material, Substrate};
use super::state::{Particles, Vec3};
use super::stress::AreaDefinition;
use super::timestep;
use super::walls::{Wall, WallRole, WallShape};
use super::world::{FrameMotion, SimConfig, World};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    Wall,
    Ball,
}

impl std::str::FromStr for Target {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        match s {
            "wall" => Ok(Target::Wall),
            "ball" => Ok(Target::Ball),
            _ => Err(ParseError {
                field: "target",
                value: s.to_string(),
                allowed: "wall, ball".to_string(),
            }),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactSpec {
    pub diameter_m: f64,
    pub speed_m_per_s: f64,
    pub target: Target,
    pub law: LawConfig,
    pub material: Material,
    /// Incidence angle from the wall normal (degrees, wall target only).
    pub angle_deg: f64,
    /// Time step; `None` = shortest contact / `steps_per_contact`.
    pub dt_s: Option<f64>,
    pub steps_per_contact: f64,
    /// The wall's own material (wall target): `None`, the ball's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substrate: Option<Substrate>,
}

impl ImpactSpec {
    pub fn new(diameter_m: f64, speed_m_per_s: f64, target: Target, law: LawKind) -> Self {
        ImpactSpec {
            diameter_m,
            speed_m_per_s,
            target,
            law: LawConfig::new(law),
            material: Material::zro2(),
            angle_deg: 0.0,
            dt_s: None,
            steps_per_contact: timestep::impact_steps_per_contact(law),
            substrate: None,
        }
    }
}

/// Closed-form expectations for the same impact.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImpactTheory {
    /// Elastic Hertz (Johnson 1985): only for the hertz law.
    pub hertz_max_overlap_m: Option<f64>,
    pub hertz_max_force_n: Option<f64>,
    pub hertz_contact_time_s: Option<f64>,
    /// Damped linear oscillator: only for the linear law.
    pub linear_contact_time_s: Option<f64>,
    pub linear_restitution: Option<f64>,
    /// Rigid-body oblique impact in gross sliding (wall target; valid when
    /// tan(angle) > 3.5 mu (1 + e)): v_t' / v_t = 1 - mu (1 + e) / tan(angle).
    pub sliding_restitution_tangential: Option<f64>,
    /// omega' = 5 mu (1 + e) v_n / (2 R).
    pub sliding_spin_rad_per_s: Option<f64>,
    /// Elastic–perfectly-plastic impact (Thornton 1997): only for a yielding substrate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_yield_speed_m_per_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_max_overlap_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_max_force_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_restitution: Option<f64>,
    /// Until the force returns to zero at the permanent indentation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_contact_time_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_plastic_work_j: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thornton_plastic_depth_m: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactResult {
    pub law: LawKind,
    pub target: Target,
    pub diameter_m: f64,
    pub speed_m_per_s: f64,
    pub angle_deg: f64,
    pub dt_s: f64,
    pub steps: u64,
    pub max_overlap_m: f64,
    pub max_force_n: f64,
    pub contact_time_s: f64,
    /// Normal restitution: separation / approach speed of the centres.
    pub restitution: f64,
    /// Tangential restitution of the centre velocity (wall target), v_t' / v_t.
    pub restitution_tangential: Option<f64>,
    /// Rebound angular speed (rad/s), positive in the sense friction drives.
    pub rebound_spin_rad_per_s: f64,
    /// Peak contact stress (Pa), one entry per area definition.
    pub peak_stress_pa: BTreeMap<String, f64>,
    pub warnings: Vec<String>,
    pub theory: ImpactTheory,
}

/// Quadratic interpolation of a sampled maximum from its neighbours.
fn refine_peak(a: f64, b: f64, c: f64) -> f64 {
    let den = a - 2.0 * b + c;
    if den >= 0.0 {
        return b.max(a).max(c);
    }
    let x = 0.5 * (a - c) / den;
    b - 0.25 * (a - c) * x
}

pub fn run_impact(spec: &ImpactSpec) -> Result<ImpactResult, Error> {
    let check = |field, value: f64, ok: bool, unit, allowed| {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(Error::OutOfRange {
                field,
                value,
                unit,
                allowed,
            })
        }
    };
    let d = spec.diameter_m;
    check("d", d, d > 0.0, "m", "must be > 0")?;
    let v = spec.speed_m_per_s;
    check("v", v, v > 0.0, "m/s", "must be > 0")?;
    let ang = spec.angle_deg;
    let in_range = (0.0..90.0).contains(&ang);
    check("angle-deg", ang, in_range, "", "must be in [0, 90)")?;
    if spec.target == Target::Ball && spec.substrate.is_some() {
        return Err(Error::Invalid(
            "substrate applies to --target wall only (the wall is the substrate)".into(),
        ));
    }
    if spec.target == Target::Ball && ang != 0.0 {
        return Err(Error::Invalid(
            "angle-deg applies to --target wall only (ball–ball impacts are head-on)".into(),
        ));
    }
    let n = spec.steps_per_contact;
    check("steps-per-contact", n, n >= 1.0, "", "must be >= 1")?;
    spec.material.validate()?;
    let r = 0.5 * d;
    let th = ang.to_radians();
    let (vn_in, vt_in) = (v * th.cos(), v * th.sin());
    let mut particles = Particles::with_capacity(2);
    let mut walls = Vec::new();
    match spec.target {
        Target::Wall => {
            // Top wall at z = 0 (solid above), ball just touching it from below.
            walls.push(Wall {
                shape: WallShape::HorizontalPlane {
                    z_m: 0.0,
                    facing_up: false,
                },
                role: WallRole::Top,
            });
            particles.push(
                Vec3::new(0.0, 0.0, -r),
                Vec3::new(vt_in, 0.0, vn_in),
                r,
                spec.material.density_kg_per_m3,
            );
        }
        Target::Ball => {
            particles.push(
                Vec3::zeros(),
                Vec3::new(0.0, 0.0, v),
                r,
                spec.material.density_kg_per_m3,
            );
            particles.push(
                Vec3::new(0.0, 0.0, d),
                Vec3::zeros(),
                r,
                spec.material.density_kg_per_m3,
            );
        }
    }
    let config = SimConfig {
        law: spec.law,
        ball_material: spec.material,
        wall_material: spec.material,
        substrate: spec.substrate,
        gravity: Vec3::zeros(),
        frame: FrameMotion::Static,
        dt_s: 1.0,
        skin_m: 0.1 * d,
        parallel_min_balls: usize::MAX,
        v_limit_m_per_s: 100.0 * v,
    };
    // Build once with a placeholder step, then set the step from its contact scales.
    let (mut world, _) = World::new(config, walls, particles)?;
    let (_, duration) = world.contact_limits(vn_in);
    let warnings = world.set_dt(spec.dt_s.unwrap_or(duration / spec.steps_per_contact))?;
    let law = match spec.target {
        Target::Wall => *world.substrate_law(),
        Target::Ball => *world.ball_law(),
    };
    let (r_eff, r_lin, m_eff, share) = match spec.target {
        Target::Wall => {
            let (a, b) = law.radii(r, f64::INFINITY);
            (a, b, world.particles().mass[0], 1.0)
        }
        Target::Ball => {
            let (a, b) = law.radii(r, r);
            (
                a,
                b,
                harmonic(world.particles().mass[0], world.particles().mass[1]),
                0.5,
            )
        }
    };
    let dt = world.config().dt_s;
    let max_steps = (200.0 * duration / dt).max(1000.0) as u64;
    let mut ov_hist = [0.0f64; 3];
    let mut f_hist = [0.0f64; 3];
    let (mut max_ov, mut max_f) = (0.0f64, 0.0f64);
    let mut peak: BTreeMap<String, f64> = AreaDefinition::ALL
        .iter()
        .map(|a| (a.name().to_string(), 0.0))
        .collect();
    let mut prev = (0.0f64, 0.0f64); // (overlap, raw force) at the previous step
    let mut t_end = None;
    let mut steps_after = 0;
    while world.step_count() < max_steps {
        world.step()?;
        let (delta, fn_n, vn, dmax) = match spec.target {
            Target::Wall => {
                // Signed overlap from the geometry (the wall state is 0 when apart).
                let p = world.particles();
                let vn = -(p.vel[0].z + p.omega[0].cross(&Vec3::new(0.0, 0.0, r)).z);
                let ws = world.walls_state();
                (p.pos[0].z + r, ws.fn_n[0], vn, ws.dmax[0])
            }
            Target::Ball => {
                let p = world.particles();
                let dvec = p.pos[1] - p.pos[0];
                let dist = dvec.norm();
                let n = -dvec / dist;
                let vn = (p.vel[0] - p.vel[1]).dot(&n);
                let k = world.pairs().overlap.first().copied().unwrap_or(0.0);
                let f = world.pairs().fn_n.first().copied().unwrap_or(0.0);
                let _ = k;
                (2.0 * r - dist, f, vn, 0.0)
            }
        };
        let raw = law.normal_force_raw(delta.max(0.0), vn, dmax, r_eff, r_lin, m_eff);
        let signed = delta;
        if t_end.is_none() {
            ov_hist = [ov_hist[1], ov_hist[2], delta.max(0.0)];
            f_hist = [f_hist[1], f_hist[2], fn_n];
            if ov_hist[1] >= ov_hist[0] && ov_hist[1] > ov_hist[2] {
                max_ov = max_ov.max(refine_peak(ov_hist[0], ov_hist[1], ov_hist[2]));
            }
            if f_hist[1] >= f_hist[0] && f_hist[1] > f_hist[2] {
                max_f = max_f.max(refine_peak(f_hist[0], f_hist[1], f_hist[2]));
            }
            let delta = delta.max(0.0);
            if delta > 0.0 && fn_n > 0.0 {
                for a in AreaDefinition::ALL {
                    let s = a.stress(delta, fn_n, r, r_eff, share * delta, law.e_star_pa);
                    let e = peak.get_mut(a.name()).expect("all definitions present");
                    *e = e.max(s);
                }
            }
            let ended_geom = delta <= 0.0;
            let delta = signed;
            // The force can vanish before the overlap: clipped tension, or a yielding
            // substrate's permanent indentation.
            let force_ends = spec.law.tensile == TensilePolicy::Clip || law.model().yields();
            let ended_force = force_ends && raw <= 0.0 && world.step_count() > 1;
            if ended_geom || ended_force {
                let t0 = world.time_s() - dt;
                let frac = if ended_geom {
                    prev.0 / (prev.0 - delta)
                } else {
                    prev.1 / (prev.1 - raw)
                };
                t_end = Some(t0 + frac.clamp(0.0, 1.0) * dt);
            }
        } else {
            steps_after += 1;
            if steps_after >= 2 {
                break;
            }
        }
        prev = (delta, raw);
    }
    let contact_time_s = t_end.ok_or(Error::ContactNotEnded { max_steps })?;
    let p = world.particles();
    let (restitution, e_t, spin) = match spec.target {
        Target::Wall => (
            -p.vel[0].z / vn_in,
            (vt_in > 0.0).then(|| p.vel[0].x / vt_in),
            -p.omega[0].y,
        ),
        Target::Ball => ((p.vel[1].z - p.vel[0].z) / v, None, p.omega[0].norm()),
    };
    let mut theory = ImpactTheory::default();
    law.model()
        .theory(&law, r_eff, r_lin, m_eff, vn_in, &mut theory);
    let e_in = theory
        .thornton_restitution
        .unwrap_or(spec.material.restitution);
    if spec.target == Target::Wall && th > 0.0 {
        let mu = law.friction;
        theory.sliding_restitution_tangential = Some(1.0 - mu * (1.0 + e_in) / th.tan());
        theory.sliding_spin_rad_per_s = Some(5.0 * mu * (1.0 + e_in) * vn_in / (2.0 * r));
    }
    Ok(ImpactResult {
        law: spec.law.kind,
        target: spec.target,
        diameter_m: d,
        speed_m_per_s: v,
        angle_deg: ang,
        dt_s: dt,
        steps: world.step_count(),
        max_overlap_m: max_ov,
        max_force_n: max_f,
        contact_time_s,
        restitution,
        restitution_tangential: e_t,
        rebound_spin_rad_per_s: spin,
        peak_stress_pa: peak,
        warnings,
        theory,
    })
}
