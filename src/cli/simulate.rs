//! `bic simulate`: one condition, settled, vibrated and recorded into a run directory.

use super::args::{AmountArgs, ProtocolArgs};
use super::{stop_flag, Interrupted};
use anyhow::{bail, Result};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct SimulateArgs {
    /// Ball diameter (mm).
    #[arg(long, default_value_t = 5.0)]
    d: f64,
    #[command(flatten)]
    amount: AmountArgs,
    /// Chamber inner radius (mm).
    #[arg(long, default_value_t = bic::consts::CHAMBER_RADIUS_M * 1e3)]
    chamber_radius_mm: f64,
    /// Chamber inner height (mm).
    #[arg(long, default_value_t = bic::consts::CHAMBER_HEIGHT_M * 1e3)]
    chamber_height_mm: f64,
    /// Vibration amplitude (mm).
    #[arg(long, default_value_t = bic::consts::VIBRATION_AMPLITUDE_M * 1e3)]
    amplitude_mm: f64,
    /// Vibration frequency (Hz).
    #[arg(long, default_value_t = bic::consts::VIBRATION_FREQUENCY_HZ)]
    frequency_hz: f64,
    /// Ball and wall material: Young's modulus (GPa), default ZrO2 210.
    #[arg(long, default_value_t = bic::consts::ZRO2_YOUNG_PA * 1e-9)]
    young_gpa: f64,
    /// Poisson's ratio, default ZrO2 0.31.
    #[arg(long, default_value_t = bic::consts::ZRO2_POISSON)]
    poisson: f64,
    /// Density (kg/m^3), default 6000.
    #[arg(long, default_value_t = bic::consts::ZRO2_DENSITY_KG_PER_M3)]
    density: f64,
    /// Restitution coefficient, default 0.5.
    #[arg(long, default_value_t = bic::consts::ZRO2_RESTITUTION)]
    e: f64,
    /// Friction coefficient, default 0.6.
    #[arg(long, default_value_t = bic::consts::ZRO2_FRICTION)]
    mu: f64,
    #[command(flatten)]
    protocol: ProtocolArgs,
    /// Output directory (default runs/d<d>_<amount>). A folder that is not this run's own
    /// is refused, naming what is there; one holding this condition's checkpoint resumes.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Replace the finished run (or other files) in --out, once this run completes: it
    /// runs in the sibling .NAME.new/ and is renamed into place. Never replaces an
    /// interrupted run's checkpoint.
    #[arg(long)]
    force: bool,
    /// Continue the interrupted run in this directory, as it was set up: a flag that
    /// disagrees with its checkpoint (--seed, --d, --time, --law, ...) is refused.
    #[arg(long, conflicts_with_all = ["out", "force"])]
    resume: Option<std::path::PathBuf>,
    /// Wall-clock seconds between checkpoints (for the fault-injection tests).
    #[arg(long, hide = true, default_value_t = bic::process::sweep::CHECKPOINT_INTERVAL_S)]
    checkpoint_every_s: f64,
    /// Print summary.json to stdout.
    #[arg(long)]
    json: bool,
    /// Time the whole run under each of these thread counts, paired: every block runs from
    /// the same state under each count in turn (e.g. 1,2: the run's parallel speed-up on
    /// a noisy machine); writes paired_threads.json; no periodic checkpoints.
    #[arg(long, value_delimiter = ',')]
    compare_threads: Vec<usize>,
    /// Steps per block of --compare-threads.
    #[arg(long, default_value_t = 20_000)]
    block_steps: u64,
    /// Write ParaView files (OUT/vtk/frames.pvd: balls, chamber, substrate map) at the
    /// snapshot phases of the last cycle.
    #[arg(long)]
    vtk: bool,
    /// Also write a VTK frame every N vibration steps (N >= 1).
    #[arg(long)]
    vtk_every: Option<u64>,
    /// Allow a run estimated at up to N time steps (the cost printed before the first
    /// step); default limit: 1e12 particle-steps (steps x balls).
    #[arg(long, value_name = "N")]
    max_steps: Option<f64>,
    /// Start the run whatever its estimated cost.
    #[arg(long)]
    yes: bool,
}

pub fn simulate(a: SimulateArgs, given: &[String]) -> Result<()> {
    use bic::process::run_dir::{resume_command, RunDir};
    use bic::process::sweep::{run_to_dir, Outcome};
    if a.vtk_every == Some(0) {
        bail!("invalid --vtk-every = 0: give a number of vibration steps >= 1");
    }
    if a.checkpoint_every_s.is_nan() || a.checkpoint_every_s < 0.0 {
        bail!(
            "--checkpoint-every-s = {}: give seconds >= 0",
            a.checkpoint_every_s
        );
    }
    let (mut run, rd) = match &a.resume {
        Some(dir) => {
            let (run, rd) = RunDir::open_resume(dir)?;
            refuse_disagreeing_flags(&a, given, &run, dir)?;
            (run, rd)
        }
        None => {
            let (run, dir) = new_run(&a)?;
            RunDir::open_new(&dir, run, a.force)?
        }
    };
    let cost = bic::process::slurm::CostEstimate::of(&run, rayon::current_num_threads());
    if a.resume.is_none() {
        super::args::check_max_steps(a.max_steps)?;
        cost.check(a.max_steps, a.yes)?;
    }
    let dir = rd.work.clone();
    if rd.resumed {
        eprintln!(
            "resuming the interrupted run in {} from its checkpoint (t = {:.4} s)",
            dir.display(),
            run.world.time_s()
        );
    }
    if dir != rd.target {
        eprintln!(
            "--force: running in {}; it replaces {} when complete",
            dir.display(),
            rd.target.display()
        );
    }
    rd.start(&run, a.checkpoint_every_s)?;
    attach_vtk(&mut run, &a, &dir)?;
    print_header(&run);
    eprintln!("cost estimate: {cost}");
    let stop = stop_flag();
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{percent:>3}}% sim {{msg}} elapsed {{elapsed}} eta {{eta}} (estimate {})",
            bic::process::slurm::format_duration(cost.wall_s)
        ))
        .expect("valid template"),
    );
    let mut show = |f: f64, t: f64| {
        bar.set_position((f * 1000.0) as u64);
        bar.set_message(format!("{t:.3} s"));
    };
    let outcome = if a.compare_threads.is_empty() {
        run_to_dir(&mut run, &dir, &stop, a.checkpoint_every_s, &mut show)
    } else {
        bic::bench::paired_run_to_dir(
            &mut run,
            &dir,
            &a.compare_threads,
            a.block_steps,
            &stop,
            &mut show,
        )
        .map(|(o, p)| {
            print_paired(&p);
            o
        })
    }?;
    bar.finish_and_clear();
    match outcome {
        Outcome::Interrupted {
            checkpoint,
            simulated_s,
        } => {
            let resume = resume_command(&dir);
            eprintln!(
                "stopped at t = {simulated_s:.4} s; checkpoint {}; continue with:\n  {resume}",
                checkpoint.display(),
            );
            Err(Interrupted {
                resume: format!("continue with: {resume}"),
            }
            .into())
        }
        Outcome::Completed(s) => {
            let dir = rd.finish()?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&s)?);
            } else {
                println!("results in {}", dir.display());
                print_summary(&s, &run.warnings);
            }
            Ok(())
        }
    }
}

/// The condition from the flags (refused when infeasible), its run and output folder.
fn new_run(a: &SimulateArgs) -> Result<(bic::process::protocol::ProcessRun, std::path::PathBuf)> {
    use bic::process::condition::{Chamber, Condition, Vibration};
    let amount = a.amount.amount()?;
    let chamber = Chamber {
        radius_m: a.chamber_radius_mm * 1e-3,
        height_m: a.chamber_height_mm * 1e-3,
    };
    let vibration = Vibration {
        amplitude_m: a.amplitude_mm * 1e-3,
        frequency_hz: a.frequency_hz,
    };
    let c = Condition::new(a.d * 1e-3, amount, chamber, vibration, material(a))
        .map_err(|e| anyhow::anyhow!(e.with_flag()))?;
    bic::process::feasibility::require(&c)?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| format!("runs/d{}_n{}", a.d, c.balls).into());
    let run = bic::process::protocol::ProcessRun::new(c, a.protocol.protocol()?)?;
    Ok((run, dir))
}

/// The balls' and walls' material from the flags.
fn material(a: &SimulateArgs) -> bic::dem::Material {
    bic::dem::Material {
        young_pa: a.young_gpa * 1e9,
        poisson: a.poisson,
        density_kg_per_m3: a.density,
        restitution: a.e,
        friction: a.mu,
        yield_stress_pa: None,
    }
}

/// `--resume DIR` with flags that set up a run: each one given must agree with the
/// checkpoint's run (a resume continues the run as it was set up; `--time` does not
/// extend it: a longer run is a new run); refused naming both values.
fn refuse_disagreeing_flags(
    a: &SimulateArgs,
    given: &[String],
    run: &bic::process::protocol::ProcessRun,
    dir: &std::path::Path,
) -> Result<()> {
    use bic::process::condition::{Amount, Condition};
    use bic::process::run_dir::Disagreement;
    let (c, p) = (&run.condition, &run.protocol);
    let f = a.protocol.protocol()?;
    let num = |flag: &str, g: f64, k: f64, unit: &str| Disagreement::number(flag, g, k, unit);
    let text = |flag: &str, g: String, k: String| Disagreement::text(flag, g, k);
    let opt =
        |v: Option<f64>, scale: f64| v.map_or("none".to_string(), |v| format!("{}", v * scale));
    let sub = |p: &bic::process::protocol::Protocol| {
        p.substrate
            .map_or("the chamber's (no --substrate)", |s| s.kind.name())
            .to_string()
    };
    let model = |p: &bic::process::protocol::Protocol| {
        format!(
            "law {}, tensile {}, damping {}, substrate {}",
            p.law.kind.name(),
            p.law.tensile.name(),
            p.law.damping.name(),
            sub(p)
        )
    };
    // The balls an amount flag gives at the checkpoint's d and chamber.
    let balls_of = |amount: Amount| {
        Condition::new(c.diameter_m, amount, c.chamber, c.vibration, c.material)
            .map(|x| x.balls.to_string())
            .unwrap_or_else(|e| e.to_string())
    };
    let m = material(a);
    let mut out = Vec::new();
    for id in given {
        let d = match id.as_str() {
            "d" => num("d", a.d, c.diameter_m * 1e3, "mm"),
            "ff" | "balls" | "mass_g" => {
                let (raw, amount) = match a.amount.amount()? {
                    Amount::FillFraction(f) => (format!("{f}"), Amount::FillFraction(f)),
                    Amount::Balls(b) => (format!("{b}"), Amount::Balls(b)),
                    Amount::MassKg(m) => (format!("{} g", m * 1e3), Amount::MassKg(m)),
                };
                let balls = balls_of(amount);
                Disagreement {
                    flag: id.clone(),
                    agrees: balls == c.balls.to_string(),
                    given: format!("{raw} ({balls} balls)"),
                    checkpoint: format!("{} balls (ff {:.4})", c.balls, c.ff),
                }
            }
            "chamber_radius_mm" => num(id, a.chamber_radius_mm, c.chamber.radius_m * 1e3, "mm"),
            "chamber_height_mm" => num(id, a.chamber_height_mm, c.chamber.height_m * 1e3, "mm"),
            "amplitude_mm" => num(id, a.amplitude_mm, c.vibration.amplitude_m * 1e3, "mm"),
            "frequency_hz" => num(id, a.frequency_hz, c.vibration.frequency_hz, "Hz"),
            "young_gpa" => num(id, m.young_pa * 1e-9, c.material.young_pa * 1e-9, "GPa"),
            "poisson" => num(id, m.poisson, c.material.poisson, ""),
            "density" => num(
                id,
                m.density_kg_per_m3,
                c.material.density_kg_per_m3,
                "kg/m^3",
            ),
            "e" => num(id, m.restitution, c.material.restitution, ""),
            "mu" => num(id, m.friction, c.material.friction, ""),
            "time" => num(id, f.vibration_s, p.vibration_s, "s"),
            "window" => num(id, f.window_s, p.window_s, "s"),
            "dt" => text(id, opt(f.dt_s, 1.0), opt(p.dt_s, 1.0)),
            "steps_per_contact" => num(id, f.steps_per_contact, p.steps_per_contact, ""),
            "settle_steps_per_contact" | "settle_at_vibration_dt" => text(
                "settle_steps_per_contact",
                opt(f.settle_steps_per_contact, 1.0),
                opt(p.settle_steps_per_contact, 1.0),
            ),
            "area" => text(id, f.area.name().into(), p.area.name().into()),
            "seed" => text(id, f.seed.to_string(), p.seed.to_string()),
            "map_rings" => text(id, f.map.rings.to_string(), p.map.rings.to_string()),
            "map_sectors" => text(id, f.map.sectors.to_string(), p.map.sectors.to_string()),
            "coverage_k" => text(
                id,
                f.map.coverage_k.to_string(),
                p.map.coverage_k.to_string(),
            ),
            "coverage_stress_mpa" => num(
                id,
                f.map.coverage_stress_pa * 1e-6,
                p.map.coverage_stress_pa * 1e-6,
                "MPa",
            ),
            "coverage_share" => num(id, f.map.coverage_share, p.map.coverage_share, ""),
            "law" => text(id, f.law.kind.name().into(), p.law.kind.name().into()),
            "tensile" => text(id, f.law.tensile.name().into(), p.law.tensile.name().into()),
            "damping" => text(id, f.law.damping.name().into(), p.law.damping.name().into()),
            "substrate" => text(id, sub(&f), sub(p)),
            "yield_stress_mpa" => text(
                id,
                opt(f.substrate.and_then(|s| s.material.yield_stress_pa), 1e-6),
                opt(p.substrate.and_then(|s| s.material.yield_stress_pa), 1e-6),
            ),
            "yield_pressure_mpa" => text(
                id,
                opt(f.substrate.and_then(|s| s.yield_pressure_pa), 1e-6),
                opt(p.substrate.and_then(|s| s.yield_pressure_pa), 1e-6),
            ),
            "preset" => Disagreement {
                flag: "preset".into(),
                given: format!("({})", model(&f)),
                checkpoint: model(p),
                agrees: f.law == p.law && f.substrate == p.substrate,
            },
            // Output and run-control flags: allowed with --resume.
            _ => continue,
        };
        out.push(d);
    }
    Ok(bic::process::run_dir::refuse_disagreements(dir, &out)?)
}

/// `--vtk` / `--vtk-every`: the frame series under DIR/vtk (continued on resume).
fn attach_vtk(
    run: &mut bic::process::protocol::ProcessRun,
    a: &SimulateArgs,
    dir: &std::path::Path,
) -> Result<()> {
    if !(a.vtk || a.vtk_every.is_some()) {
        return Ok(());
    }
    let vdir = dir.join("vtk");
    let series = if run.world.time_s() > 0.0 && vdir.join("frames.pvd").exists() {
        bic::process::vtk::VtkSeries::resume(&vdir, "frames", run.world.time_s())?
    } else {
        bic::process::vtk::VtkSeries::new(&vdir, "frames")?
    };
    run.vtk = Some(bic::process::protocol::VtkOutput {
        series,
        at_snapshots: a.vtk,
        every_steps: a.vtk_every,
    });
    Ok(())
}

/// The condition, law, steps and the run's warnings, on stderr.
fn print_header(run: &bic::process::protocol::ProcessRun) {
    let c = &run.condition;
    eprintln!(
        "condition: d = {} mm, {} balls, {:.2} g, ff = {:.4} ({}); law {}, dt = {:.3e} s (settling {:.3e} s), area {}",
        c.diameter_m * 1e3,
        c.balls,
        c.mass_kg * 1e3,
        c.ff,
        bic::process::condition::FF_CONVENTION,
        run.protocol.law.kind.name(),
        run.vibration_dt_s(),
        run.settle_dt_s,
        run.protocol.area.name()
    );
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
}

/// The finished run's headline statistics and stage times; warnings not shown before.
fn print_summary(s: &bic::process::summary_schema::Summary, shown: &[String]) {
    println!(
        "  top surface: {} impacts ({:.0}/s), peak stress mean {:.0} MPa, p99 {:.0} MPa, max {:.0} MPa ({})",
        s.top.impacts,
        s.top.top_impacts_per_s.unwrap_or(0.0),
        s.top.stress_peak_mpa.mean,
        s.top.stress_peak_mpa.p99,
        s.top.stress_peak_mpa.max,
        s.condition.area_definition.name()
    );
    println!(
        "  KE at collision with the top: {:.2} J/s (chamber frame), {:.2} J/s (lab frame)",
        s.top.ke_at_collision_rel_j_per_s, s.top.ke_at_collision_lab_j_per_s
    );
    println!(
        "  bottom: {:.0} impacts/s; ball-ball: {:.0} impacts/s",
        s.bottom.bottom_impacts_per_s.unwrap_or(0.0),
        s.ball_ball.impacts_per_s
    );
    if let Some(p) = &s.top.plastic {
        println!(
            "  substrate yields (p_y {:.0} MPa, v_y {:.3} m/s): {:.0} % of impacts, {:.0} % of fast ones; \
             mean contact pressure max {:.0} MPa; plastic work {:.3} J/s ({:.3e} J/m^2/s)",
            p.yield_pressure_mpa,
            p.yield_speed_m_per_s,
            100.0 * p.fraction_above_yield,
            100.0 * p.fast_fraction_above_yield,
            p.peak_mean_pressure_mpa.max,
            p.plastic_work_j_per_s,
            p.plastic_work_density_j_per_m2_s
        );
    }
    for w in s.run.warnings.iter().filter(|w| !shown.contains(w)) {
        eprintln!("warning: {w}");
    }
    println!(
        "  {} steps, {:.1} s wall, {:.3e} particle-steps/s",
        s.run.steps, s.run.wall_time_s, s.run.particle_steps_per_s
    );
    if let Some(st) = &s.run.stage_wall_s {
        for (name, t) in [("settle", &st.settle), ("vibration", &st.vibration)] {
            println!("  {name}: {}", stage_line(t));
        }
        println!("  recorder: {:.1} s wall", st.record_s);
    }
}

fn print_paired(p: &bic::bench::PairedRun) {
    eprintln!(
        "paired timing: {} blocks of {} steps ({} steps, {} balls), each block under every thread count from the same state",
        p.blocks, p.block_steps, p.steps, p.balls
    );
    for t in &p.by_threads {
        eprintln!(
            "  {} threads: {:.1} s wall (settle {:.1}, vibration {:.1}); speed-up {:.3} (block median {:.3})",
            t.threads,
            t.total_wall_s,
            t.settle_wall_s,
            t.vibration_wall_s,
            t.speedup_vs_first,
            t.median_block_speedup_vs_first
        );
        for (name, s) in [
            ("settle", &t.settle_stages),
            ("vibration", &t.vibration_stages),
        ] {
            eprintln!("    {name}: {}", stage_line(s));
        }
    }
}

/// One phase's stage times, as `simulate` prints them (with the team's median phase
/// hand-off when one ran: how far apart the host placed the cores).
fn stage_line(t: &bic::dem::world::StageTimes) -> String {
    let handoff = t
        .handoffs
        .median_ns()
        .map(|ns| format!("; phase hand-off median ~{ns:.0} ns"))
        .unwrap_or_default();
    format!(
        "{} steps; wall s: integrate {:.1}, lists {:.1} ({} builds), pairs {:.1}, walls+assembly {:.1}{handoff}",
        t.steps, t.integrate_s, t.lists_s, t.list_builds, t.pairs_s, t.assembly_s
    )
}
