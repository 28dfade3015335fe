//! `bic impact`: one impact beside its closed-form theory.

use anyhow::{bail, Result};
use bic::dem::impact::{run_impact, ImpactSpec, Target};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct ImpactArgs {
    /// Ball diameter (mm).
    #[arg(long, default_value_t = 5.0)]
    d: f64,
    /// Approach speed (m/s).
    #[arg(long, default_value_t = 10.0)]
    v: f64,
    /// What the ball hits: wall | ball.
    #[arg(long, default_value = "wall")]
    target: Target,
    #[command(flatten)]
    model: super::args::ModelArgs,
    /// Restitution coefficient (default: the paper's 0.5).
    #[arg(long)]
    e: Option<f64>,
    /// Friction coefficient (default: the paper's 0.6).
    #[arg(long)]
    mu: Option<f64>,
    /// Incidence angle from the wall normal (degrees).
    #[arg(long, default_value_t = 0.0)]
    angle_deg: f64,
    /// Time step (s); default: contact duration / steps-per-contact.
    #[arg(long)]
    dt: Option<f64>,
    /// Use the paper's time step rule dt = 2 sqrt(m / Kn) (linear stiffness).
    #[arg(long)]
    paper_dt: bool,
    /// Steps across the contact (default: the impact resolution, 50 hertz, 200 linear).
    #[arg(long)]
    steps_per_contact: Option<f64>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn impact(a: ImpactArgs) -> Result<()> {
    // Milling balls are of mm to cm. Far outside, the step under- or overflows (dt = 0
    // or inf at 1e-300 or 1e300 mm), and below a micrometre surface forces, which the
    // laws leave out, dominate contact.
    if !(a.d.is_finite() && (1e-3..=1e3).contains(&a.d)) {
        bail!("--d: {} mm; allowed: 0.001 <= d <= 1000 mm", a.d);
    }
    let (law, substrate) = a.model.resolve()?;
    let mut spec = ImpactSpec::new(a.d * 1e-3, a.v, a.target, law.kind);
    spec.law = law;
    spec.substrate = substrate;
    if let Some(e) = a.e {
        spec.material.restitution = e;
    }
    if let Some(mu) = a.mu {
        spec.material.friction = mu;
    }
    spec.angle_deg = a.angle_deg;
    if let Some(n) = a.steps_per_contact {
        spec.steps_per_contact = n;
    }
    spec.dt_s = a.dt;
    if a.paper_dt {
        if a.dt.is_some() {
            bail!("give either --dt or --paper-dt, not both");
        }
        spec.dt_s = Some(spec.paper_dt_s()?);
    }
    let r = run_impact(&spec)?;
    bic::dem::impact::check_small_strain(&spec, &r)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{} impact, {} law, d = {} mm, v = {} m/s, angle = {} deg, dt = {:.3e} s ({} steps)",
        a.target_name(),
        r.law.name(),
        a.d,
        a.v,
        a.angle_deg,
        r.dt_s,
        r.steps
    );
    println!("  max overlap        {:.4e} m", r.max_overlap_m);
    println!("  max normal force   {:.4e} N", r.max_force_n);
    println!("  contact time       {:.4e} s", r.contact_time_s);
    println!("  restitution        {:.5}", r.restitution);
    if let Some(t) = r.restitution_tangential {
        println!("  tangential rest.   {t:.5}");
    }
    println!(
        "  rebound spin       {:.4e} rad/s",
        r.rebound_spin_rad_per_s
    );
    for (k, v) in &r.peak_stress_pa {
        println!("  peak stress ({k:<13}) {:.1} MPa", v / 1e6);
    }
    let t = &r.theory;
    if let Some(l) = &t.law {
        println!("  {}", l.line());
    }
    if let (Some(a), Some(b)) = (t.sliding_restitution_tangential, t.sliding_spin_rad_per_s) {
        println!("  rigid-body sliding theory: tangential rest. {a:.5}, spin {b:.4e} rad/s");
    }
    Ok(())
}

impl ImpactArgs {
    fn target_name(&self) -> &'static str {
        match self.target {
            Target::Wall => "ball-wall",
            Target::Ball => "ball-ball",
        }
    }
}
