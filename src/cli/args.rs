//! Flag groups shared by several commands: the amount of balls, the contact model, the
//! run protocol.

use anyhow::{bail, Result};
use bic::dem::law::{DampingRule, LawConfig, LawKind, TensilePolicy};
use bic::dem::material::{Substrate, SubstrateKind};
use bic::dem::preset::Preset;

/// `--max-steps N`: a number of time steps >= 1.
pub fn check_max_steps(n: Option<f64>) -> Result<()> {
    match n {
        Some(n) if !(n.is_finite() && n >= 1.0) => {
            bail!("--max-steps = {n}: allowed: a number of time steps >= 1 (e.g. 1e9)")
        }
        _ => Ok(()),
    }
}

/// The amount of balls: exactly one of --ff, --balls, --mass-g.
#[derive(clap::Args)]
pub struct AmountArgs {
    /// Filling fraction as a fraction (0.19 = 19 %).
    #[arg(long, conflicts_with_all = ["balls", "mass_g"])]
    ff: Option<f64>,
    /// Number of balls.
    #[arg(long, conflicts_with = "mass_g")]
    balls: Option<usize>,
    /// Total ball mass (g).
    #[arg(long)]
    mass_g: Option<f64>,
}

impl AmountArgs {
    /// Whether any of the three flags is given.
    pub fn given(&self) -> bool {
        self.ff.is_some() || self.balls.is_some() || self.mass_g.is_some()
    }

    pub fn amount(&self) -> Result<bic::process::condition::Amount> {
        bic::process::condition::Amount::from_flags(self.ff, self.balls, self.mass_g)
            .map_err(|e| anyhow::anyhow!(e.with_flag()))
    }
}

/// The contact model: a preset, or the law, its settings and the substrate.
#[derive(clap::Args, Clone, Default)]
pub struct ModelArgs {
    /// Named model: paper (the paper's Voigt model on ZrO2) | physical (Hertz–Mindlin
    /// without tension, on a yielding CP-Ti substrate). Fixes --law, --tensile,
    /// --damping, --substrate and the yield flags (docs/reproduction.md).
    #[arg(long)]
    preset: Option<Preset>,
    /// Contact law of the balls and the chamber: hertz (default) | linear (the paper's
    /// Voigt model) | the other ball laws of the registry (`bic::dem::law`).
    #[arg(long, value_parser = LawKind::value_parser())]
    law: Option<LawKind>,
    /// Tensile normal force at the end of a damped contact: allow (default) | clip.
    #[arg(long)]
    tensile: Option<TensilePolicy>,
    /// Damping rule: calibrated (exact e, default) | formula (LIGGGHTS beta as is).
    #[arg(long)]
    damping: Option<DampingRule>,
    /// Material of the top inner surface (the substrate): zro2 (the chamber's, default) |
    /// ti-cp2 | ti6al4v; titanium yields under Thornton's elastic–plastic law.
    #[arg(long)]
    substrate: Option<SubstrateKind>,
    /// The substrate's yield stress, MPa (default: the preset material's; p_y = 2.8 x it).
    #[arg(long, allow_hyphen_values = true)]
    yield_stress_mpa: Option<f64>,
    /// Thornton's limiting contact pressure p_y, MPa (default: 2.8 x the yield stress,
    /// Tabor's hardness; must be below the ball–substrate E*).
    #[arg(long, allow_hyphen_values = true)]
    yield_pressure_mpa: Option<f64>,
    /// A parameter the law owns, NAME=VALUE (repeatable; checked by the law), e.g.
    /// `--law linear --law-param kn=5e9` (N/m, instead of the paper's rule).
    #[arg(
        long = "law-param",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    law_param: Vec<String>,
}

impl ModelArgs {
    /// The law settings and the substrate these flags give.
    pub fn resolve(&self) -> Result<(LawConfig, Option<Substrate>)> {
        let given = [
            self.law.is_some(),
            self.tensile.is_some(),
            self.damping.is_some(),
            self.substrate.is_some(),
            self.yield_stress_mpa.is_some(),
            self.yield_pressure_mpa.is_some(),
            !self.law_param.is_empty(),
        ];
        if let Some(p) = self.preset {
            if let Some(k) = given.iter().position(|&g| g) {
                bail!(
                    "--{} is fixed by --preset {}: give one or the other",
                    bic::dem::preset::PRESET_FIXES[k],
                    p.name()
                );
            }
            return Ok(p.model());
        }
        let mut law = LawConfig::new(self.law.unwrap_or(LawKind::Hertz));
        law.tensile = self.tensile.unwrap_or(TensilePolicy::Allow);
        law.damping = self.damping.unwrap_or(DampingRule::Calibrated);
        for a in &self.law_param {
            law.params.set(law.kind, a)?;
        }
        let Some(kind) = self.substrate else {
            if self.yield_stress_mpa.is_some() || self.yield_pressure_mpa.is_some() {
                bail!("--yield-stress-mpa and --yield-pressure-mpa need --substrate (ti-cp2, ti6al4v)");
            }
            return Ok((law, None));
        };
        let mut s = Substrate::preset(kind);
        if s.yield_pressure_pa.is_none()
            && (self.yield_stress_mpa.is_some() || self.yield_pressure_mpa.is_some())
        {
            let flag = if self.yield_stress_mpa.is_some() {
                "--yield-stress-mpa"
            } else {
                "--yield-pressure-mpa"
            };
            bail!(
                "{flag}: the {} substrate is elastic (it does not yield under this model); the yield flags go with a yielding substrate: --substrate ti-cp2 or ti6al4v",
                kind.name()
            );
        }
        if let Some(y) = self.yield_stress_mpa {
            if !y.is_finite() || y <= 0.0 {
                bail!("--yield-stress-mpa = {y}: the yield stress must be > 0 MPa");
            }
            s.material.yield_stress_pa = Some(y * 1e6);
            s.yield_pressure_pa = Some(bic::consts::YIELD_PRESSURE_OVER_YIELD_STRESS * y * 1e6);
        }
        if let Some(p) = self.yield_pressure_mpa {
            if !p.is_finite() || p <= 0.0 {
                bail!("--yield-pressure-mpa = {p}: the limiting contact pressure must be > 0 MPa (and below the ball-substrate E*)");
            }
            s.yield_pressure_pa = Some(p * 1e6);
        }
        Ok((law, Some(s)))
    }

    /// The flags that give this model again.
    pub fn to_flags(&self) -> Vec<String> {
        let mut f = Vec::new();
        if let Some(p) = self.preset {
            f.push(format!("--preset={}", p.name()));
        }
        if let Some(l) = self.law {
            f.push(format!("--law={}", l.name()));
        }
        if let Some(t) = self.tensile {
            f.push(format!("--tensile={}", t.name()));
        }
        if let Some(d) = self.damping {
            f.push(format!("--damping={}", d.name()));
        }
        if let Some(s) = self.substrate {
            f.push(format!("--substrate={}", s.name()));
        }
        if let Some(y) = self.yield_stress_mpa {
            f.push(format!("--yield-stress-mpa={y}"));
        }
        if let Some(p) = self.yield_pressure_mpa {
            f.push(format!("--yield-pressure-mpa={p}"));
        }
        for a in &self.law_param {
            f.push(format!("--law-param={a}"));
        }
        f
    }
}

#[derive(clap::Args, Clone)]
pub struct ProtocolArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Vibration time (s) (paper: 5).
    #[arg(long, default_value_t = 1.0)]
    time: f64,
    /// Statistics window at the end of the vibration (s).
    #[arg(long, default_value_t = 0.5)]
    window: f64,
    /// Time step (s); default: shortest contact / steps-per-contact.
    #[arg(long)]
    dt: Option<f64>,
    /// Steps across the shortest contact (default: 20 hertz, 15 linear; docs/accuracy.md).
    #[arg(long)]
    steps_per_contact: Option<f64>,
    /// Steps across the fastest settling contact (free fall over the column; default 10).
    #[arg(long)]
    settle_steps_per_contact: Option<f64>,
    /// Settle at the vibration step instead (e.g. to time settling against another code
    /// at one dt).
    #[arg(long, conflicts_with = "settle_steps_per_contact")]
    settle_at_vibration_dt: bool,
    /// Area definition of the headline stress: force_hertz | hertz_overlap | geometric_cap.
    #[arg(long, default_value = "force_hertz")]
    area: bic::dem::stress::AreaDefinition,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Equal-area rings of the substrate map (substrate_map.csv).
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().rings)]
    map_rings: usize,
    /// Equal-angle sectors per ring of the substrate map.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().sectors)]
    map_sectors: usize,
    /// Coverage time: impacts above --coverage-stress-mpa a point needs to count as covered.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().coverage_k)]
    coverage_k: u32,
    /// Coverage time: the peak-stress threshold, MPa.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().coverage_stress_pa * 1e-6)]
    coverage_stress_mpa: f64,
    /// Coverage time: the share of the reachable disc to cover, 0..1.
    #[arg(long, default_value_t = bic::process::substrate::MapOptions::default().coverage_share)]
    coverage_share: f64,
}

impl ProtocolArgs {
    pub fn protocol(&self) -> Result<bic::process::protocol::Protocol> {
        let (law, substrate) = self.model.resolve()?;
        let mut p = bic::process::protocol::Protocol::new(law);
        p.substrate = substrate;
        p.vibration_s = self.time;
        p.window_s = self.window;
        p.dt_s = self.dt;
        if let Some(n) = self.steps_per_contact {
            p.steps_per_contact = n;
        }
        if let Some(n) = self.settle_steps_per_contact {
            p.settle_steps_per_contact = Some(n);
        }
        if self.settle_at_vibration_dt {
            p.settle_steps_per_contact = None;
        }
        p.area = self.area;
        p.seed = self.seed;
        p.map = bic::process::substrate::MapOptions {
            rings: self.map_rings,
            sectors: self.map_sectors,
            coverage_k: self.coverage_k,
            coverage_stress_pa: self.coverage_stress_mpa * 1e6,
            coverage_share: self.coverage_share,
        };
        Ok(p)
    }

    /// The flags that give these settings again (for the Slurm script's `bic sweep`).
    pub fn to_flags(&self) -> Vec<String> {
        let mut f = self.model.to_flags();
        f.extend([
            format!("--time={}", self.time),
            format!("--window={}", self.window),
        ]);
        if let Some(dt) = self.dt {
            f.push(format!("--dt={dt}"));
        }
        if let Some(n) = self.steps_per_contact {
            f.push(format!("--steps-per-contact={n}"));
        }
        if let Some(n) = self.settle_steps_per_contact {
            f.push(format!("--settle-steps-per-contact={n}"));
        }
        if self.settle_at_vibration_dt {
            f.push("--settle-at-vibration-dt".to_string());
        }
        f.extend([
            format!("--area={}", self.area.name()),
            format!("--seed={}", self.seed),
            format!("--map-rings={}", self.map_rings),
            format!("--map-sectors={}", self.map_sectors),
            format!("--coverage-k={}", self.coverage_k),
            format!("--coverage-stress-mpa={}", self.coverage_stress_mpa),
            format!("--coverage-share={}", self.coverage_share),
        ]);
        f
    }
}
