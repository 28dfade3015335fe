//! Single-impact calculator: one ball against the flat top wall or an identical ball at
//! rest. It is both a quick tool (`bic impact`) and the verification driver of the tests.

use super::error::{Error, ParseError};
use super::law::{ContactLaw, LawConfig, LawKind, TensilePolicy};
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
    /// The paper's time step rule dt = 2 sqrt(m / Kn) on its linear stiffness of two
    /// equal balls (R* = d / 4), for this spec's ball and material (`timestep::paper_dt`).
    pub fn paper_dt_s(&self) -> Result<f64, Error> {
        let linear = ContactLaw::new(
            &LawConfig::new(LawKind::Linear),
            &self.material,
            &self.material,
            false,
        )?;
        let kn = super::law::linear::kn(&linear, self.diameter_m / 4.0);
        let m = super::material::sphere_mass(self.diameter_m, self.material.density_kg_per_m3);
        Ok(timestep::paper_dt(m, kn))
    }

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

/// Closed-form expectations for the same impact: the law's own ([`LawTheory`], from
/// [`ContactModel::theory`](super::law::ContactModel::theory)) and the rigid-body
/// sliding of an oblique wall impact.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImpactTheory {
    pub law: Option<LawTheory>,
    /// Rigid-body oblique impact in gross sliding (wall target; valid when
    /// tan(angle) > 3.5 mu (1 + e)): v_t' / v_t = 1 - mu (1 + e) / tan(angle).
    pub sliding_restitution_tangential: Option<f64>,
    /// omega' = 5 mu (1 + e) v_n / (2 R).
    pub sliding_spin_rad_per_s: Option<f64>,
}

/// A law's closed forms for one impact: named quantities, in the order of `--json`, and
/// the line `bic impact` prints. The law owns them, so no caller matches on the law.
#[derive(Clone, Debug, PartialEq)]
pub struct LawTheory {
    /// The printed line's head, e.g. "elastic Hertz theory".
    pub title: &'static str,
    pub quantities: Vec<Quantity>,
    /// Indices into `quantities` of the printed ones, in printed order.
    pub printed: Vec<usize>,
    /// The restitution the law predicts where it does not follow the material's
    /// (a yielding substrate's): the sliding theory's e then.
    pub restitution: Option<f64>,
}

/// One closed-form result: `key` in `--json`, `label`, `unit` and `shown` on the line.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    pub key: &'static str,
    pub label: &'static str,
    pub value: f64,
    pub unit: &'static str,
    pub shown: Shown,
}

/// How a printed quantity is written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shown {
    /// `{:.N$e}`.
    Sci(usize),
    /// `{:.N$}`.
    Fixed(usize),
}

impl LawTheory {
    pub fn new(title: &'static str) -> LawTheory {
        LawTheory {
            title,
            quantities: Vec::new(),
            printed: Vec::new(),
            restitution: None,
        }
    }

    /// Adds a printed quantity (printed in the order added unless [`Self::print`]).
    pub fn with(
        mut self,
        key: &'static str,
        label: &'static str,
        value: f64,
        unit: &'static str,
        shown: Shown,
    ) -> LawTheory {
        self.printed.push(self.quantities.len());
        self.quantities.push(Quantity {
            key,
            label,
            value,
            unit,
            shown,
        });
        self
    }

    /// Prints the quantities `order` (indices in the order added) only, in that order.
    pub fn print(mut self, order: &[usize]) -> LawTheory {
        self.printed = order.to_vec();
        self
    }

    /// The printed line, e.g. "elastic Hertz theory: overlap 1.2e-5 m, force ...".
    pub fn line(&self) -> String {
        let parts: Vec<String> = self
            .printed
            .iter()
            .map(|&i| {
                let q = &self.quantities[i];
                let v = match q.shown {
                    Shown::Sci(n) => format!("{:.n$e}", q.value),
                    Shown::Fixed(n) => format!("{:.n$}", q.value),
                };
                match q.unit {
                    "" => format!("{} {v}", q.label),
                    u => format!("{} {v} {u}", q.label),
                }
            })
            .collect();
        format!("{}: {}", self.title, parts.join(", "))
    }
}

impl ImpactTheory {
    /// The law's quantity `key`, if it gave one.
    pub fn get(&self, key: &str) -> Option<f64> {
        let q = self
            .law
            .as_ref()?
            .quantities
            .iter()
            .find(|q| q.key == key)?;
        Some(q.value)
    }
}

/// Keys that `bic impact --json` has always written, null where the law gives none
/// (its first schema had one field per law); every other law's keys follow the sliding
/// theory's and appear only with a value.
const ALWAYS_WRITTEN: [&str; 5] = [
    "hertz_max_overlap_m",
    "hertz_max_force_n",
    "hertz_contact_time_s",
    "linear_contact_time_s",
    "linear_restitution",
];

impl Serialize for ImpactTheory {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        for k in ALWAYS_WRITTEN {
            m.serialize_entry(k, &self.get(k))?;
        }
        m.serialize_entry(
            "sliding_restitution_tangential",
            &self.sliding_restitution_tangential,
        )?;
        m.serialize_entry("sliding_spin_rad_per_s", &self.sliding_spin_rad_per_s)?;
        let law = self.law.iter().flat_map(|l| &l.quantities);
        for q in law.filter(|q| !ALWAYS_WRITTEN.contains(&q.key)) {
            m.serialize_entry(q.key, &q.value)?;
        }
        m.end()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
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

/// One impact, stepped to two steps past the end of contact, and its closed forms.
pub fn run_impact(spec: &ImpactSpec) -> Result<ImpactResult, Error> {
    validate(spec)?;
    let (d, v, ang) = (spec.diameter_m, spec.speed_m_per_s, spec.angle_deg);
    let r = 0.5 * d;
    let th = ang.to_radians();
    let (vn_in, vt_in) = (v * th.cos(), v * th.sin());
    let (particles, walls) = impact_bodies(spec, r, vn_in, vt_in);
    // Build once with a placeholder step, then set the step from its contact scales.
    let (mut world, _) = World::new(impact_config(spec), walls, particles)?;
    let (_, duration) = world.contact_limits(vn_in);
    let warnings = world.set_dt(spec.dt_s.unwrap_or(duration / spec.steps_per_contact))?;
    let c = Contact::of(&world, spec.target, r);
    let dt = world.config().dt_s;
    let max_steps = (200.0 * duration / dt).max(1000.0) as u64;
    // The force can vanish before the overlap: clipped tension, or a permanent
    // indentation (a yielding substrate, a plastic law).
    let force_ends =
        spec.law.tensile == TensilePolicy::Clip || c.law.model().force_ends_in_overlap();
    let mut track = Track::new();
    while world.step_count() < max_steps {
        world.step()?;
        let s = Sample::of(&world, spec.target, r);
        let raw = c.raw_force(&s);
        if track.t_end.is_none() {
            let delta = s.delta.max(0.0);
            track.peaks(delta, s.fn_n);
            track.stresses(&c, delta, s.fn_n);
            let ended_geom = delta <= 0.0;
            let ended_force = force_ends && raw <= 0.0 && world.step_count() > 1;
            if ended_geom || ended_force {
                track.end(ended_geom, s.delta, raw, world.time_s() - dt, dt);
            }
        } else {
            track.steps_after += 1;
            if track.steps_after >= 2 {
                break;
            }
        }
        track.prev = (s.delta, raw);
    }
    let contact_time_s = track.t_end.ok_or(Error::ContactNotEnded { max_steps })?;
    let p = world.particles();
    let (restitution, e_t, spin) = match spec.target {
        Target::Wall => (
            -p.vel[0].z / vn_in,
            (vt_in > 0.0).then(|| p.vel[0].x / vt_in),
            -p.omega[0].y,
        ),
        Target::Ball => ((p.vel[1].z - p.vel[0].z) / v, None, p.omega[0].norm()),
    };
    Ok(ImpactResult {
        law: spec.law.kind,
        target: spec.target,
        diameter_m: d,
        speed_m_per_s: v,
        angle_deg: ang,
        dt_s: dt,
        steps: world.step_count(),
        max_overlap_m: track.max_ov,
        max_force_n: track.max_f,
        contact_time_s,
        restitution,
        restitution_tangential: e_t,
        rebound_spin_rad_per_s: spin,
        peak_stress_pa: track.peak,
        warnings,
        theory: impact_theory(spec, &c, vn_in, th),
    })
}

/// The largest overlap an impact may reach, as a share of the ball radius: the contact
/// laws (Hertz, Thornton, the linear spring) are small-strain theories, and their closed
/// forms are compared against runs of a few per cent.
pub const MAX_OVERLAP_OVER_RADIUS: f64 = 0.10;

/// Refuse an impact whose largest overlap leaves the laws' small-strain range (`bic
/// impact` does; [`run_impact`] itself does not, so that the tests can check a law's
/// closed forms beyond it, e.g. Thornton's at 100 v_y: 16 % of the radius).
pub fn check_small_strain(spec: &ImpactSpec, r: &ImpactResult) -> Result<(), Error> {
    let max_overlap_m = r.max_overlap_m;
    let r = 0.5 * spec.diameter_m;
    if max_overlap_m <= MAX_OVERLAP_OVER_RADIUS * r {
        return Ok(());
    }
    Err(Error::Invalid(format!(
        "v = {} m/s: the largest overlap is {} mm, {} % of the ball radius {} mm, beyond {:.0} %: \
         outside the contact law's small-strain range (its force and stress assume overlap << radius); \
         give a lower --v (or a larger --d)",
        fmt_g(spec.speed_m_per_s),
        fmt_g(max_overlap_m * 1e3),
        fmt_g(100.0 * max_overlap_m / r),
        fmt_g(r * 1e3),
        100.0 * MAX_OVERLAP_OVER_RADIUS
    )))
}

/// `0.2606`, `1.035e4`: four significant digits, exponent form outside 1e-3..1e5.
fn fmt_g(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// The speed of light: no impact is faster (a bound for the inputs only; the small-strain
/// check refuses impacts far slower).
const SPEED_OF_LIGHT_M_PER_S: f64 = 299_792_458.0;

/// The spec's values in range, and its options only where they apply.
fn validate(spec: &ImpactSpec) -> Result<(), Error> {
    let check = Error::check;
    let d = spec.diameter_m;
    check("d", d, d > 0.0, "m", "must be > 0")?;
    let v = spec.speed_m_per_s;
    check(
        "v",
        v,
        v >= 1e-6,
        "m/s",
        "must be >= 1e-6 m/s (slower, the contact time overflows the step)",
    )?;
    check(
        "v",
        v,
        v < SPEED_OF_LIGHT_M_PER_S,
        "m/s",
        "must be below the speed of light (and its overlap within 10 % of the radius)",
    )?;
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
    Ok(())
}

/// The ball (radius `r`) just touching its target: the top wall at z = 0, approached at
/// `vn_in` along its normal and `vt_in` along it, or an identical ball at rest, head-on.
fn impact_bodies(spec: &ImpactSpec, r: f64, vn_in: f64, vt_in: f64) -> (Particles, Vec<Wall>) {
    let rho = spec.material.density_kg_per_m3;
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
                rho,
            );
        }
        Target::Ball => {
            let v = spec.speed_m_per_s;
            particles.push(Vec3::zeros(), Vec3::new(0.0, 0.0, v), r, rho);
            particles.push(Vec3::new(0.0, 0.0, spec.diameter_m), Vec3::zeros(), r, rho);
        }
    }
    (particles, walls)
}

/// No gravity, a static frame, the serial path; the step is set once the world is built.
fn impact_config(spec: &ImpactSpec) -> SimConfig {
    SimConfig {
        law: spec.law,
        ball_material: spec.material,
        wall_material: spec.material,
        substrate: spec.substrate,
        gravity: Vec3::zeros(),
        frame: FrameMotion::Static,
        dt_s: 1.0,
        skin_m: 0.1 * spec.diameter_m,
        parallel_min_balls: usize::MAX,
        v_limit_m_per_s: 100.0 * spec.speed_m_per_s,
    }
}

/// The impact's contact: its law, the effective radii (Hertz, linear) and mass, and the
/// ball's share of the overlap (the stress areas).
struct Contact {
    law: ContactLaw,
    r: f64,
    r_eff: f64,
    r_lin: f64,
    m_eff: f64,
    share: f64,
}

impl Contact {
    fn of(world: &World, target: Target, r: f64) -> Contact {
        let mass = &world.particles().mass;
        let (law, (r_eff, r_lin), m_eff, share) = match target {
            Target::Wall => {
                let law = *world.substrate_law();
                (law, law.radii(r, f64::INFINITY), mass[0], 1.0)
            }
            Target::Ball => {
                let law = *world.ball_law();
                (law, law.radii(r, r), harmonic(mass[0], mass[1]), 0.5)
            }
        };
        Contact {
            law,
            r,
            r_eff,
            r_lin,
            m_eff,
            share,
        }
    }

    /// The law's normal force before any tensile clipping, at the sample.
    fn raw_force(&self, s: &Sample) -> f64 {
        let (law, d) = (&self.law, s.delta.max(0.0));
        law.normal_force_raw(d, s.vn, s.dmax, self.r_eff, self.r_lin, self.m_eff)
    }
}

/// The contact after a step: signed overlap from the geometry, the engine's normal force,
/// the normal approach speed and the law's normal state.
struct Sample {
    delta: f64,
    fn_n: f64,
    vn: f64,
    dmax: f64,
}

impl Sample {
    fn of(world: &World, target: Target, r: f64) -> Sample {
        let p = world.particles();
        match target {
            Target::Wall => {
                // Signed overlap from the geometry (the wall state is 0 when apart).
                let vn = -(p.vel[0].z + p.omega[0].cross(&Vec3::new(0.0, 0.0, r)).z);
                let ws = world.walls_state();
                Sample {
                    delta: p.pos[0].z + r,
                    fn_n: ws.fn_n[0],
                    vn,
                    dmax: ws.dmax[0],
                }
            }
            Target::Ball => {
                let dvec = p.pos[1] - p.pos[0];
                let dist = dvec.norm();
                let n = -dvec / dist;
                Sample {
                    delta: 2.0 * r - dist,
                    fn_n: world.pairs().fn_n.first().copied().unwrap_or(0.0),
                    vn: (p.vel[0] - p.vel[1]).dot(&n),
                    dmax: world.pairs().dmax.first().copied().unwrap_or(0.0),
                }
            }
        }
    }
}

/// The contact followed step by step: the last three overlaps and forces, their refined
/// peaks, the peak stresses, the previous step's (signed overlap, raw force), the end.
struct Track {
    ov_hist: [f64; 3],
    f_hist: [f64; 3],
    max_ov: f64,
    max_f: f64,
    peak: BTreeMap<String, f64>,
    prev: (f64, f64),
    t_end: Option<f64>,
    steps_after: u32,
}

impl Track {
    fn new() -> Track {
        Track {
            ov_hist: [0.0; 3],
            f_hist: [0.0; 3],
            max_ov: 0.0,
            max_f: 0.0,
            peak: AreaDefinition::ALL
                .iter()
                .map(|a| (a.name().to_string(), 0.0))
                .collect(),
            prev: (0.0, 0.0),
            t_end: None,
            steps_after: 0,
        }
    }

    /// Takes the step's overlap `delta` (>= 0) and force; a local maximum of either
    /// (the middle of the last three) raises its peak, refined between the three.
    fn peaks(&mut self, delta: f64, fn_n: f64) {
        let (o, f) = (self.ov_hist, self.f_hist);
        self.ov_hist = [o[1], o[2], delta];
        self.f_hist = [f[1], f[2], fn_n];
        let (o, f) = (self.ov_hist, self.f_hist);
        if o[1] >= o[0] && o[1] > o[2] {
            self.max_ov = self.max_ov.max(refine_peak(o[0], o[1], o[2]));
        }
        if f[1] >= f[0] && f[1] > f[2] {
            self.max_f = self.max_f.max(refine_peak(f[0], f[1], f[2]));
        }
    }

    /// Raises each area definition's peak stress with the step's (overlap `delta` >= 0).
    fn stresses(&mut self, c: &Contact, delta: f64, fn_n: f64) {
        if delta > 0.0 && fn_n > 0.0 {
            for a in AreaDefinition::ALL {
                let s = a.stress(delta, fn_n, c.r, c.r_eff, c.share * delta, c.law.e_star_pa);
                let e = self
                    .peak
                    .get_mut(a.name())
                    .expect("all definitions present");
                *e = e.max(s);
            }
        }
    }

    /// The end of contact in the step from `t0` (interpolated where the overlap, or with
    /// `!geom` the raw force, crossed zero).
    fn end(&mut self, geom: bool, delta: f64, raw: f64, t0: f64, dt: f64) {
        let frac = if geom {
            self.prev.0 / (self.prev.0 - delta)
        } else {
            self.prev.1 / (self.prev.1 - raw)
        };
        self.t_end = Some(t0 + frac.clamp(0.0, 1.0) * dt);
    }
}

/// The closed forms for the impact (the law's; rigid-body sliding on an oblique wall).
fn impact_theory(spec: &ImpactSpec, c: &Contact, vn_in: f64, th: f64) -> ImpactTheory {
    let law = &c.law;
    let mut theory = ImpactTheory::default();
    law.model()
        .theory(law, c.r_eff, c.r_lin, c.m_eff, vn_in, &mut theory);
    let e_in = theory
        .law
        .as_ref()
        .and_then(|l| l.restitution)
        .unwrap_or(spec.material.restitution);
    if spec.target == Target::Wall && th > 0.0 {
        let mu = law.friction;
        theory.sliding_restitution_tangential = Some(1.0 - mu * (1.0 + e_in) / th.tan());
        theory.sliding_spin_rad_per_s = Some(5.0 * mu * (1.0 + e_in) * vn_in / (2.0 * c.r));
    }
    theory
}
