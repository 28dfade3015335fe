//! Contact laws ("styles", as in LAMMPS/LIGGGHTS `pair_style`): one file per law, used
//! for ball–ball and ball–wall contacts alike, behind two traits: [`ContactForce`], its
//! normal force generic over [`Lane`] (one contact or eight in SIMD lanes), all that the
//! force passes compile in; and [`ContactModel`], its closed forms (damping calibration,
//! coefficients, time-step scales, impact theory). The history rotation and the Coulomb
//! slider are shared ([`contact_force`]). Adding a law: a new file and a line in
//! [`laws!`] below (docs/engine.md, "Adding a law"). A law may keep one number of
//! normal state per contact, its largest overlap so far
//! ([`ContactForce::STATEFUL`]: per pair and per ball–wall contact, checkpointed).
//!
//! Sign conventions: `n` is the unit normal pointing from the other body into this ball,
//! `delta > 0` the overlap, `vn = v_rel . n` the normal relative velocity of this ball
//! (negative while approaching), `vt` the tangential relative velocity at the contact point.
//! The normal force on this ball is `fn_n * n` (compressive when positive).

pub use hertz::{calibrate_hertz, hertz_dimensionless};
pub use linear::{calibrate_linear, linear_duration, linear_restitution};

use super::error::{Error, ParseError};
use super::impact::ImpactTheory;
use super::lane::{Lane, FL, LANES, V3};
use super::material::{effective_shear, effective_young, harmonic, Material, Substrate};
use super::timestep::ContactScales;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Where a registered law may serve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Ball–ball and ball–wall contacts: a run's `--law`.
    Ball,
    /// The top wall of a yielding substrate only (`--substrate`), never `--law`.
    Substrate,
}

/// The registry: `Variant => file::Type, "name", Role;` declares the law's module
/// (`law/file.rs`) and generates [`LawKind`] (its names: CLI values, file and JSON
/// names), the roles, and the dispatch from a kind to its law, dynamic
/// ([`LawKind::model`]) and static ([`LawKind::visit`], the hot path).
macro_rules! laws {
    ($($(#[$m:meta])* $variant:ident => $file:ident::$model:ident, $name:literal, $role:ident;)*) => {
        $(pub mod $file;)*

        /// Which force–overlap law.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        pub enum LawKind {
            $($(#[$m])* #[serde(rename = $name)] $variant,)*
        }

        impl LawKind {
            /// Every registered law.
            pub const ALL: &'static [LawKind] = &[$(LawKind::$variant),*];

            /// The registered name.
            pub fn name(self) -> &'static str {
                match self {
                    $(LawKind::$variant => $name,)*
                }
            }

            /// Where the law may serve.
            pub fn role(self) -> Role {
                match self {
                    $(LawKind::$variant => Role::$role,)*
                }
            }

            /// The law's object, for its closed forms and coefficients.
            pub fn model(self) -> &'static dyn ContactModel {
                match self {
                    $(LawKind::$variant => &$file::$model,)*
                }
            }

            /// Runs `v` with the law's type (the force passes are compiled per law).
            #[inline]
            pub fn visit<V: LawVisitor>(self, v: V) -> V::Out {
                match self {
                    $(LawKind::$variant => v.visit::<$file::$model>(),)*
                }
            }
        }
    };
}

laws! {
    /// The paper's Voigt model: linear spring + dashpot, normal and tangential (Cundall & Strack 1979).
    Linear => linear::Linear, "linear", Ball;
    /// Hertz–Mindlin with the damping of Tsuji et al. (1992) in the form LIGGGHTS uses.
    Hertz => hertz::Hertz, "hertz", Ball;
    /// Elastic–perfectly-plastic sphere on a yielding substrate (Thornton 1997): the top
    /// wall's law when its material has a limiting contact pressure (`--substrate`).
    Thornton => thornton::Thornton, "thornton", Substrate;
    WaltonBraun => walton_braun::WaltonBraun, "walton-braun", Ball;
}

impl LawKind {
    /// The laws of a role, in registry order.
    pub fn of_role(role: Role) -> impl Iterator<Item = LawKind> {
        LawKind::ALL
            .iter()
            .copied()
            .filter(move |k| k.role() == role)
    }

    /// The law of a yielding substrate: the registry's first of [`Role::Substrate`].
    pub fn yielding_substrate() -> LawKind {
        LawKind::of_role(Role::Substrate)
            .next()
            .expect("a substrate law is registered")
    }

    /// The `--law` parser: the ball laws' names as clap's possible values, so that a
    /// substrate's law or an unknown name fails at parse time (exit 2, the values listed).
    pub fn value_parser() -> impl clap::builder::TypedValueParser<Value = LawKind> {
        use clap::builder::TypedValueParser;
        let names: Vec<&'static str> = LawKind::of_role(Role::Ball).map(|k| k.name()).collect();
        clap::builder::PossibleValuesParser::new(names)
            .map(|s| s.parse::<LawKind>().expect("a registered name"))
    }
}

impl std::str::FromStr for LawKind {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, ParseError> {
        LawKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = LawKind::ALL.iter().map(|k| k.name()).collect();
                ParseError {
                    field: "law",
                    value: s.to_string(),
                    allowed: names.join(", "),
                }
            })
    }
}

/// Code that runs with a law's type: [`LawKind::visit`].
pub trait LawVisitor {
    type Out;
    fn visit<M: ContactForce>(self) -> Self::Out;
}

/// What the force passes need of a law, and nothing more: its normal force over the
/// lanes (the hot loop; compiled per law through [`LawKind::visit`]). Its closed forms are
/// the other trait, [`ContactModel`], which the time step, the impact check and the docs
/// use; keeping the two apart lets a law's force stay a few lines the kernels inline.
pub trait ContactForce: Default + Sync + 'static {
    /// Whether the force reads and updates a normal state per contact (`s`: the largest
    /// overlap so far, for a hysteretic or yielding law). False: the passes neither load
    /// nor store the pairs' state, so an elastic law pays nothing for it.
    const STATEFUL: bool = false;
    /// Normal force (signed, before any tensile clipping), the tangential spring and
    /// dashpot of this overlap, and the updated normal state (`s`: the largest overlap
    /// for a [`STATEFUL`](ContactForce::STATEFUL) law; passed through otherwise), over
    /// the lanes.
    fn normal<L: Lane>(c: &LawConst<L>, delta: L, vn: L, s: L) -> Normal<L>;
}

/// A contact law's closed forms (object-safe; per pairing of bodies: R*, the radius of
/// the linear stiffness rule, m*): damping calibration, coefficients, time-step scales,
/// energies and impact theory. Its force is [`ContactForce`].
pub trait ContactModel: Sync + 'static {
    /// The damping parameter the law's coefficients use, for restitution `e`.
    fn damping(&self, e: f64, rule: DampingRule, tensile: TensilePolicy) -> Result<f64, Error>;
    /// Coefficients of one pairing, computed once per pairing (not per contact).
    fn coefs(&self, law: &ContactLaw, r_eff: f64, r_lin: f64, m_eff: f64) -> LawCoefs;
    /// Elastic potential energy stored in the normal spring at overlap `delta > 0` (J),
    /// with `dmax` the contact's normal state (its largest overlap so far).
    fn potential(&self, law: &ContactLaw, delta: f64, dmax: f64, r_eff: f64, r_lin: f64) -> f64;
    /// Whether the law yields (has a limiting contact pressure): then it serves ball–wall
    /// contacts of a yielding substrate only, and the recorder keeps its plastic results.
    fn yields(&self) -> bool {
        false
    }
    /// Whether the normal force can return to zero while the bodies still overlap (a
    /// permanent indentation): the impact check then ends the contact on the force.
    fn force_ends_in_overlap(&self) -> bool {
        self.yields()
    }
    /// What an impact that reached overlap `dmax` left in the substrate: the permanent
    /// indentation and the plastic work (zero for an elastic law).
    fn plastic(&self, _law: &ContactLaw, _r_eff: f64, _dmax: f64) -> Plastic {
        Plastic::default()
    }
    /// Contact radius (m) at overlap `delta` on the branch of normal state `dmax`: the
    /// Hertz a = sqrt(R* delta) for an elastic law (Johnson 1985, eq. 4.23).
    fn contact_radius(&self, _law: &ContactLaw, delta: f64, _dmax: f64, r_eff: f64) -> f64 {
        (r_eff * delta.max(0.0)).sqrt()
    }
    /// Duration and explicit stability bound of a normal impact at `v_ref`.
    fn scales(
        &self,
        law: &ContactLaw,
        r_eff: f64,
        r_lin: f64,
        m_eff: f64,
        v_ref: f64,
    ) -> ContactScales;
    /// The law's closed-form impact results at normal speed `v`, into `t`.
    fn theory(
        &self,
        law: &ContactLaw,
        r_eff: f64,
        r_lin: f64,
        m_eff: f64,
        v: f64,
        t: &mut ImpactTheory,
    );
    /// The gap (m) up to which two bodies interact under the law's parameters: 0, the
    /// default, is touching (|d| < r_i + r_j). A law that acts at a distance returns its
    /// range and then gets overlaps down to minus it (the gap, negated); the narrow
    /// phase and the neighbour list honour it (ball pairs; walls act on contact).
    fn contact_range(&self, _params: &LawParams) -> f64 {
        0.0
    }
    /// The parameters the law owns (`--law-param NAME=VALUE`), by slot of
    /// [`LawParams`]; none by default.
    fn params(&self) -> &'static [ParamSpec] {
        &[]
    }
    /// Steps across a contact that resolve one impact (`bic impact`, verification).
    fn impact_steps_per_contact(&self) -> f64;
    /// Steps across the shortest contact of a process run (docs/accuracy.md).
    fn default_steps_per_contact(&self) -> f64;
    /// Vibration cycles per timed block of `bic bench` (a law with a much smaller step
    /// takes a share of a cycle, so that a block stays seconds long).
    fn bench_block_cycles(&self) -> f64 {
        1.0
    }
}

/// What one impact left in a yielding substrate ([`ContactModel::plastic`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Plastic {
    /// Permanent indentation depth (m).
    pub depth_m: f64,
    /// Plastic work done on the substrate (J).
    pub work_j: f64,
}

/// What a law's normal part gives the shared tangential part.
#[derive(Clone, Copy, Debug)]
pub struct Normal<L> {
    /// Normal force (N), before clipping.
    pub fn_n: L,
    /// Tangential stiffness (N/m) and damping (N s/m) at this overlap.
    pub kt: L,
    pub ct: L,
    /// The contact's normal state after this step.
    pub s: L,
}

/// What happens when the dashpot pulls harder than the spring pushes at the end of a
/// damped contact (the normal force turns tensile while the bodies still overlap).
///
/// `Allow` (default) keeps the signed force until the overlap is zero: it is the Voigt model
/// as written, the closed-form damped oscillator holds exactly, and it is LIGGGHTS' default
/// (`limitForce off`). `Clip` sets a tensile normal force to zero (non-adhesive bodies cannot
/// pull), which ends the contact earlier and raises the restitution of a given dashpot
/// (Schwager & Pöschel 2007); with [`DampingRule::Calibrated`] the dashpot is re-fitted so
/// the restitution still equals the requested value. Tensile samples are never recorded as
/// substrate stress (process::record keeps Fn > 0 only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
#[value(rename_all = "lowercase")]
pub enum TensilePolicy {
    Allow,
    Clip,
}

impl TensilePolicy {
    pub fn name(self) -> &'static str {
        match self {
            TensilePolicy::Allow => "allow",
            TensilePolicy::Clip => "clip",
        }
    }
}

/// How the dashpot coefficient is derived from the restitution coefficient.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum DampingRule {
    /// The dashpot that gives exactly the requested restitution for this law and tensile
    /// policy (closed form for linear/allow, otherwise solved once from the dimensionless
    /// contact equation). Default.
    Calibrated,
    /// beta = ln e / sqrt(ln^2 e + pi^2) used as is (LIGGGHTS, Chrono, Yade). With `Allow`
    /// this is exact for both laws (Hertz: to 1e-5, see the tests); with `Clip` it gives a
    /// higher restitution (e = 0.5 -> 0.550 Hertz, 0.551 linear).
    Formula,
}

impl DampingRule {
    pub fn name(self) -> &'static str {
        match self {
            DampingRule::Calibrated => "calibrated",
            DampingRule::Formula => "formula",
        }
    }
}

/// Contact-law settings shared by every contact of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LawConfig {
    pub kind: LawKind,
    pub tensile: TensilePolicy,
    pub damping: DampingRule,
    /// The law's own parameters (`--law-param NAME=VALUE`), by the slots of its
    /// [`ContactModel::params`]. The JSON key is schema 1's, when the linear law's kn
    /// was the only one: null when none is set, as before.
    #[serde(rename = "linear_kn_override")]
    pub params: LawParams,
}

impl LawConfig {
    pub fn new(kind: LawKind) -> Self {
        LawConfig {
            kind,
            tensile: TensilePolicy::Allow,
            damping: DampingRule::Calibrated,
            params: LawParams::default(),
        }
    }
}

/// A parameter a law owns, and its range (the law checks it, naming the field).
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub unit: &'static str,
    /// Whether a value is in range, and the range in words for the error.
    pub ok: fn(f64) -> bool,
    pub allowed: &'static str,
}

/// Values of a law's parameters by the slots of its [`ContactModel::params`] (`None`:
/// the law's default). Fixed-size, so that [`LawConfig`] stays `Copy`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LawParams(pub [Option<f64>; LawParams::SLOTS]);

impl LawParams {
    /// The most parameters a law may own.
    pub const SLOTS: usize = 4;

    /// Slot `i`'s value, if set.
    pub fn get(&self, i: usize) -> Option<f64> {
        self.0[i]
    }

    /// Sets `NAME=VALUE` for law `kind`, checked by the law: an unknown name (its
    /// parameters listed), a value that is not a number, or one out of range is refused.
    pub fn set(&mut self, kind: LawKind, arg: &str) -> Result<(), Error> {
        let specs = kind.model().params();
        let (name, value) = arg
            .split_once('=')
            .ok_or_else(|| Error::Invalid(format!("--law-param {arg}: give NAME=VALUE")))?;
        let Some(i) = specs.iter().position(|p| p.name == name) else {
            let names: Vec<&str> = specs.iter().map(|p| p.name).collect();
            let known = if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            };
            return Err(Error::Invalid(format!(
                "--law-param {name}: the {} law has no such parameter (its parameters: {known})",
                kind.name()
            )));
        };
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| Error::Invalid(format!("--law-param {name}={value}: not a number")))?;
        let p = &specs[i];
        Error::check(p.name, v, (p.ok)(v), p.unit, p.allowed)?;
        self.0[i] = Some(v);
        Ok(())
    }

    /// Every set value in range for law `kind` (a value set through the library, or
    /// read from a file).
    pub fn validate(&self, kind: LawKind) -> Result<(), Error> {
        let specs = kind.model().params();
        for (i, v) in self.0.iter().enumerate() {
            let Some(v) = *v else { continue };
            let Some(p) = specs.get(i) else {
                return Err(Error::Invalid(format!(
                    "law parameter {i} set, but the {} law has {} parameters",
                    kind.name(),
                    specs.len()
                )));
            };
            Error::check(p.name, v, (p.ok)(v), p.unit, p.allowed)?;
        }
        Ok(())
    }

    fn is_empty(&self) -> bool {
        self.0.iter().all(Option::is_none)
    }
}

/// JSON (human-readable): null when none is set (schema 1's `linear_kn_override`: null),
/// else the slots as a list. Bincode (checkpoints): the slots, always.
impl Serialize for LawParams {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() && self.is_empty() {
            return s.serialize_none();
        }
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for LawParams {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if !d.is_human_readable() {
            return <[Option<f64>; LawParams::SLOTS]>::deserialize(d).map(LawParams);
        }
        /// Schema 1 wrote a number (the linear law's kn, slot 0) or null.
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Json {
            One(Option<f64>),
            Slots([Option<f64>; LawParams::SLOTS]),
        }
        Ok(match Json::deserialize(d)? {
            Json::One(v) => LawParams([v, None, None, None]),
            Json::Slots(s) => LawParams(s),
        })
    }
}

/// The parameters of one pairing of materials (ball–ball or ball–wall) under a law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    pub kind: LawKind,
    pub tensile: TensilePolicy,
    pub e_star_pa: f64,
    pub g_star_pa: f64,
    pub friction: f64,
    pub restitution: f64,
    /// Ks / Kn of the linear law: 1 / (2 (1 + nu)) (paper: 2.1e9 / 5.5e9).
    pub linear_shear_ratio: f64,
    /// The law's damping parameter for `restitution` ([`ContactModel::damping`]): the
    /// damping ratio zeta of the linear law, |beta| of the Hertz law.
    pub damping: f64,
    /// The law's own parameters ([`LawConfig::params`]).
    pub params: LawParams,
    /// The gap (m) up to which the pairing interacts ([`ContactModel::contact_range`]).
    pub range_m: f64,
    /// True when one body is a wall: the linear stiffness then uses the paper's single
    /// stiffness for the ball (R* of two equal balls).
    pub is_wall: bool,
    /// Limiting contact pressure p_y of a law that [`yields`](ContactModel::yields)
    /// (Pa); infinite for an elastic law.
    pub yield_pressure_pa: f64,
}

/// Per-pairing coefficients of a law over lanes, see [`ContactModel::coefs`]: the normal
/// stiffness and damping and the tangential ones, in the law's own form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefs<L> {
    pub kn: L,
    pub cn: L,
    pub kt: L,
    pub ct: L,
}

/// The coefficients of one pairing.
pub type LawCoefs = Coefs<f64>;

impl LawCoefs {
    /// The same coefficients in every lane.
    #[inline(always)]
    pub fn splat<L: Lane>(&self) -> Coefs<L> {
        Coefs {
            kn: L::splat(self.kn),
            cn: L::splat(self.cn),
            kt: L::splat(self.kt),
            ct: L::splat(self.ct),
        }
    }
}

impl Coefs<FL> {
    /// Lane l := `f(l)`.
    #[inline(always)]
    pub fn from_lanes(f: impl Fn(usize) -> LawCoefs) -> Coefs<FL> {
        let mut c = Coefs {
            kn: FL::default(),
            cn: FL::default(),
            kt: FL::default(),
            ct: FL::default(),
        };
        for l in 0..LANES {
            let k = f(l);
            (c.kn.0[l], c.cn.0[l], c.kt.0[l], c.ct.0[l]) = (k.kn, k.cn, k.kt, k.ct);
        }
        c
    }
}

/// Geometry and kinematics of one contact at one instant.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    pub delta: f64,
    /// Effective radius R* (m) for the Hertz law and contact area.
    pub r_eff: f64,
    /// Radius that sets the linear law's stiffness (the paper's convention).
    pub r_linear: f64,
    pub m_eff: f64,
    pub n: Vector3<f64>,
    pub vn: f64,
    pub vt: Vector3<f64>,
    pub dt: f64,
}

/// The force on this ball: normal (signed scalar along n) and tangential vector.
#[derive(Clone, Copy, Debug)]
pub struct ContactOutput {
    pub fn_n: f64,
    pub ft: Vector3<f64>,
}

impl ContactLaw {
    pub fn new(cfg: &LawConfig, a: &Material, b: &Material, is_wall: bool) -> Result<Self, Error> {
        if cfg.kind.role() != Role::Ball {
            return Err(Error::SubstrateOnlyLaw { law: cfg.kind });
        }
        a.validate()?;
        b.validate()?;
        let e = a.restitution.min(b.restitution);
        let nu = 0.5 * (a.poisson + b.poisson);
        cfg.params.validate(cfg.kind)?;
        Ok(ContactLaw {
            kind: cfg.kind,
            tensile: cfg.tensile,
            e_star_pa: effective_young(a, b),
            g_star_pa: effective_shear(a, b),
            friction: a.friction.min(b.friction),
            restitution: e,
            linear_shear_ratio: 1.0 / (2.0 * (1.0 + nu)),
            damping: cfg.kind.model().damping(e, cfg.damping, cfg.tensile)?,
            params: cfg.params,
            range_m: cfg.kind.model().contact_range(&cfg.params),
            is_wall,
            yield_pressure_pa: f64::INFINITY,
        })
    }

    /// The ball–substrate pairing (the top wall): the run's law on the substrate's
    /// material, or the registry's substrate law (Thornton's elastic–plastic law) when
    /// the substrate has a limiting contact pressure (its restitution then follows from
    /// p_y, not from a dashpot).
    pub fn substrate(cfg: &LawConfig, ball: &Material, s: &Substrate) -> Result<Self, Error> {
        s.validate(ball)?;
        let mut law = ContactLaw::new(cfg, ball, &s.material, true)?;
        if let Some(py) = s.yield_pressure_pa {
            law.kind = LawKind::yielding_substrate();
            law.damping = 0.0;
            law.yield_pressure_pa = py;
        }
        Ok(law)
    }

    pub fn model(&self) -> &'static dyn ContactModel {
        self.kind.model()
    }

    /// Coefficients of one pairing of bodies.
    pub fn coefs(&self, r_eff: f64, r_lin: f64, m_eff: f64) -> LawCoefs {
        self.model().coefs(self, r_eff, r_lin, m_eff)
    }

    /// The kernels' constants for coefficients `k`.
    #[inline(always)]
    pub fn constants<L>(&self, k: Coefs<L>, dt: f64) -> LawConst<L> {
        LawConst {
            k,
            friction: self.friction,
            clip: self.tensile == TensilePolicy::Clip,
            dt,
            e_star_pa: self.e_star_pa,
            yield_pressure_pa: self.yield_pressure_pa,
        }
    }

    /// Hertz coefficient k in F = k delta^1.5.
    #[inline]
    pub fn hertz_k(&self, r_eff: f64) -> f64 {
        4.0 / 3.0 * self.e_star_pa * r_eff.sqrt()
    }

    /// Evaluate the contact force of one contact and update the tangential spring `hist`
    /// (elastic tangential displacement, m) in place.
    pub fn force(&self, c: &ContactInput, hist: &mut Vector3<f64>) -> ContactOutput {
        struct One<'a>(&'a ContactLaw, &'a ContactInput, &'a mut Vector3<f64>);
        impl LawVisitor for One<'_> {
            type Out = ContactOutput;
            fn visit<M: ContactForce>(self) -> ContactOutput {
                let (law, c) = (self.0, self.1);
                let k = law.coefs(c.r_eff, c.r_linear, c.m_eff);
                let lc = law.constants(k, c.dt);
                let (fn_n, ft, h, _) = contact_force::<M, f64>(
                    &lc,
                    c.delta,
                    &c.n.into(),
                    c.vn,
                    &c.vt.into(),
                    &(*self.2).into(),
                    c.delta,
                );
                *self.2 = h.into();
                ContactOutput {
                    fn_n,
                    ft: ft.into(),
                }
            }
        }
        self.kind.visit(One(self, c, hist))
    }

    /// Normal force before any tensile clipping (N) at overlap `delta` (0 when apart),
    /// on the branch of normal state `dmax` (the contact's largest overlap so far).
    pub fn normal_force_raw(
        &self,
        delta: f64,
        vn: f64,
        dmax: f64,
        r_eff: f64,
        r_linear: f64,
        m_eff: f64,
    ) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        struct Raw(LawConst<f64>, f64, f64, f64);
        impl LawVisitor for Raw {
            type Out = f64;
            fn visit<M: ContactForce>(self) -> f64 {
                M::normal::<f64>(&self.0, self.1, self.2, self.3).fn_n
            }
        }
        let c = self.constants(self.coefs(r_eff, r_linear, m_eff), 0.0);
        self.kind.visit(Raw(c, delta, vn, dmax.max(delta)))
    }

    /// Elastic potential energy stored in the normal spring (J), for energy checks; `dmax`
    /// is the contact's normal state.
    pub fn normal_potential(&self, delta: f64, dmax: f64, r_eff: f64, r_linear: f64) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        self.model()
            .potential(self, delta, dmax.max(delta), r_eff, r_linear)
    }

    /// The plastic indentation and work of an impact that reached `dmax`.
    pub fn plastic(&self, r_eff: f64, dmax: f64) -> Plastic {
        self.model().plastic(self, r_eff, dmax)
    }

    /// Effective radius pairs (R* for area/Hertz, radius for the linear stiffness rule).
    pub fn radii(&self, ri: f64, rj: f64) -> (f64, f64) {
        let r_eff = harmonic(ri, rj);
        let r_lin = if self.is_wall { 0.5 * ri } else { r_eff };
        (r_eff, r_lin)
    }
}

/// A pairing's constants as the force kernels take them.
#[derive(Clone, Copy, Debug)]
pub struct LawConst<L> {
    pub k: Coefs<L>,
    pub friction: f64,
    /// [`TensilePolicy::Clip`].
    pub clip: bool,
    pub dt: f64,
    /// The pairing's E* (Pa) and limiting contact pressure (Pa; infinite when elastic),
    /// for a law that yields.
    pub e_star_pa: f64,
    pub yield_pressure_pa: f64,
}

/// The contact force of law `M` over the lanes: returns (normal force, tangential force,
/// updated tangential spring `h`, updated normal state `s`).
///
/// The spring is kept in the current tangent plane (rotated with the contact, keeping its
/// length), then this step's tangential displacement is added. Coulomb slider (Cundall &
/// Strack 1979; Luding 2008): the slip test is on the spring. In slip the spring is cut
/// back to the Coulomb force and the dashpot is off; while sticking the dashpot acts,
/// capped so that |Ft| never exceeds mu Fn. Testing spring + dashpot instead (and storing
/// -(Ft + ct vt)/kt) lets a large dashpot force wind the spring backwards early in a
/// damped Hertz contact, which then pushes the ball forward and loses ~7 % of the friction
/// impulse (seen in the oblique tests).
#[inline(always)]
pub fn contact_force<M: ContactForce, L: Lane>(
    c: &LawConst<L>,
    delta: L,
    n: &V3<L>,
    vn: L,
    vt: &V3<L>,
    h: &V3<L>,
    s: L,
) -> (L, V3<L>, V3<L>, L) {
    let zero = L::splat(0.0);
    let h2 = h.dot(h);
    let proj = *h - n.scale(h.dot(n));
    let p2 = proj.dot(&proj);
    let rotated = V3::select(p2.gt(zero), &proj.scale((h2 / p2).sqrt()), &proj);
    let hist = V3::select(h2.gt(zero), &rotated, h) + vt.scale(L::splat(c.dt));
    let nf = M::normal(c, delta, vn, s);
    let fn_n = if c.clip {
        L::select(nf.fn_n.lt(zero), zero, nf.fn_n)
    } else {
        nf.fn_n
    };
    let limit = L::splat(c.friction) * fn_n.max(zero);
    let lim2 = limit * limit;
    let ft0 = -hist.scale(nf.kt);
    let fs2 = ft0.dot(&ft0);
    let ft1 = ft0 - vt.scale(nf.ct);
    let f2 = ft1.dot(&ft1);
    // Slip scales the spring force (and the spring) back to the limit; a sticking force
    // above it is scaled back too. One of the two is taken, so one root and one division
    // serve both (each was computed on both sides of a select: 2 of a pair contact's 10).
    let slip = fs2.gt(lim2);
    let (ft_try, f2_try) = (V3::select(slip, &ft0, &ft1), L::select(slip, fs2, f2));
    let capped = f2_try.gt(lim2);
    // f2_try > lim2 >= 0 where capped, so the root is positive there.
    let sc = limit / f2_try.sqrt();
    let ft = V3::select(capped, &ft_try.scale(sc), &ft_try);
    let hist = V3::select(slip, &hist.scale(sc), &hist);
    (fn_n, ft, hist, nf.s)
}

/// |beta| = -ln e / sqrt(ln^2 e + pi^2): the damping ratio of a linear oscillator whose
/// restitution is e (e.g. Schäfer, Dippel & Wolf 1996); LIGGGHTS uses it for Hertz too.
pub fn formula_beta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    -l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// The argument in [lo, hi] where the decreasing `f` (more damping, less restitution)
/// equals `target`, searched from `guess` (e.g. the closed-form damping of a neighbouring
/// law); `what` names the law in the error. Brackets the root by steps from the guess
/// that grow fourfold, then regula falsi, Illinois variant (Dowell & Jarratt 1971): the
/// bracket always holds the root, and an end that stays twice has its value halved. Why
/// not bisection over [lo, hi]: each `f` of the Hertz law is a whole RK4 contact
/// integration (~1.5-5 ms), and bisection to the last bit took 61 of them, 0.1 s at every
/// process start (docs/performance.md). This stops once f is within 1e-14 of the target
/// (far below the integration's own error) or the bracket is a few ulp wide.
pub(crate) fn solve_decreasing(
    target: f64,
    (lo, hi): (f64, f64),
    guess: f64,
    f: impl Fn(f64) -> f64,
    what: &'static str,
) -> Result<f64, Error> {
    let g = |x: f64| f(x) - target;
    let x0 = guess.clamp(lo, hi);
    let g0 = g(x0);
    if g0 == 0.0 {
        return Ok(x0);
    }
    // Walk away from the guess towards the root until the sign changes.
    let (mut a, mut ga, mut b, mut gb) = (x0, g0, x0, g0);
    let mut step = 1e-3 * x0.abs().max(1e-3);
    while (ga > 0.0) == (gb > 0.0) {
        if g0 > 0.0 {
            (a, ga) = (b, gb);
            if b >= hi {
                return Err(Error::UnreachableRestitution {
                    restitution: target,
                    law: what,
                    min: gb + target,
                });
            }
            b = (b + step).min(hi);
            gb = g(b);
        } else {
            (b, gb) = (a, ga);
            if a <= lo {
                return Ok(lo);
            }
            a = (a - step).max(lo);
            ga = g(a);
        }
        step *= 4.0;
    }
    // Which end moved last (+1: a, -1: b), for the Illinois halving.
    let mut side = 0i8;
    for _ in 0..200 {
        if b - a <= 4.0 * f64::EPSILON * b.abs() {
            break;
        }
        let mut m = (a * gb - b * ga) / (gb - ga);
        if !(m > a && m < b) {
            m = 0.5 * (a + b);
        }
        let gm = g(m);
        if gm.abs() <= 1e-14 {
            return Ok(m);
        }
        if gm > 0.0 {
            (a, ga) = (m, gm);
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        } else {
            (b, gb) = (m, gm);
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        }
    }
    // The end whose value lies nearer the target.
    Ok(if ga.abs() < gb.abs() { a } else { b })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--law-param`: the law parses and range-checks its own parameters, naming the
    /// field and range; the JSON keeps schema 1 (null when none is set), bincode keeps
    /// every slot; the linear law's kn sets its stiffness.
    #[test]
    fn law_params_are_the_laws_own() {
        let mut p = LawParams::default();
        p.set(LawKind::Linear, "kn=5e9").unwrap();
        assert_eq!(p.get(0), Some(5e9));
        let e = p.set(LawKind::Linear, "kn=-1").unwrap_err().to_string();
        assert_eq!(e, "kn = -1 N/m must be > 0");
        let e = p.set(LawKind::Linear, "k=1").unwrap_err().to_string();
        assert!(e.contains("no such parameter (its parameters: kn)"), "{e}");
        let e = p.set(LawKind::Hertz, "kn=1").unwrap_err().to_string();
        assert!(e.contains("(its parameters: none)"), "{e}");
        assert!(p.set(LawKind::Linear, "kn").is_err());
        let mut cfg = LawConfig::new(LawKind::Hertz);
        let json = serde_json::to_string(&cfg).unwrap();
        assert!(json.contains(r#""linear_kn_override":null"#), "{json}");
        cfg.kind = LawKind::Linear;
        cfg.params = p;
        let back: LawConfig = serde_json::from_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
        let old = json
            .replace("null", "5000000000.0")
            .replace("hertz", "linear");
        assert_eq!(serde_json::from_str::<LawConfig>(&old).unwrap(), cfg);
        let bin: LawConfig = bincode::deserialize(&bincode::serialize(&cfg).unwrap()).unwrap();
        assert_eq!(bin, cfg);
        let m = Material::zro2();
        let law = ContactLaw::new(&cfg, &m, &m, false).unwrap();
        assert_eq!(law.coefs(1e-3, 1e-3, 1e-4).kn, 5e9);
        cfg.params.0[0] = Some(0.0);
        assert!(ContactLaw::new(&cfg, &m, &m, false).is_err());
    }

    /// The root search lands within 1e-12 of a known root, in far fewer evaluations
    /// than bisection's 61 (each one a contact integration for the Hertz law), and
    /// reports a target out of reach.
    #[test]
    fn solve_decreasing_finds_the_root_in_few_evaluations() {
        for target in [0.9f64, 0.5, 0.2, 0.05] {
            let calls = std::cell::Cell::new(0);
            // Decreasing and curved, like restitution against damping.
            let f = |x: f64| {
                calls.set(calls.get() + 1);
                (-x * (1.0 + 0.3 * x)).exp()
            };
            let want = (-1.0 + (1.0 - 1.2 * target.ln()).sqrt()) / 0.6;
            // From a poor guess on either side of the root, and from the end of the range.
            for guess in [0.1, 2.0, 3.0] {
                calls.set(0);
                let x = solve_decreasing(target, (0.0, 3.0), guess, f, "test").unwrap();
                assert!((x - want).abs() <= 1e-12 * want, "{target}: {x} vs {want}");
                assert!(calls.get() <= 20, "{target}: {} evaluations", calls.get());
            }
        }
        let e = solve_decreasing(0.001, (0.0, 1.0), 0.5, |x| (-x).exp(), "test");
        assert!(e.is_err());
    }
}
