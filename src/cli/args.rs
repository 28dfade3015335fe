//! Flag groups shared by several commands: the amount of balls, the run protocol.

use anyhow::Result;
use bic::dem::law::{LawKind, TensilePolicy};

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
        Ok(bic::process::condition::Amount::from_flags(
            self.ff,
            self.balls,
            self.mass_g,
        )?)
    }
}

#[derive(clap::Args, Clone)]
pub struct ProtocolArgs {
    /// Contact law: hertz (default) | linear (the paper's Voigt model).
    #[arg(long, default_value = "hertz")]
    law: LawKind,
    /// Tensile normal force at the end of a damped contact: allow | clip.
    #[arg(long, default_value = "allow")]
    tensile: TensilePolicy,
    /// Vibration time (s) (paper: 5).
    #[arg(long, default_value_t = 1.0)]
    time: f64,
    /// Statistics window at the end of the vibration (s).
    #[arg(long, default_value_t = 0.5)]
    window: f64,
    /// Time step (s); default: shortest contact / steps-per-contact.
    #[arg(long)]
    dt: Option<f64>,
    /// Steps across the shortest contact (default: 20 hertz, 200 linear; docs/accuracy.md).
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
    pub fn protocol(&self) -> bic::process::protocol::Protocol {
        let mut law = bic::dem::LawConfig::new(self.law);
        law.tensile = self.tensile;
        let mut p = bic::process::protocol::Protocol::new(law);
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
        p
    }

    /// The flags that give these settings again (for the Slurm script's `bic sweep`).
    pub fn to_flags(&self) -> Vec<String> {
        let mut f = vec![
            format!("--law={}", self.law.name()),
            format!("--tensile={}", self.tensile.name()),
            format!("--time={}", self.time),
            format!("--window={}", self.window),
        ];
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
