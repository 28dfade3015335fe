//! `bic status`: a run's progress from its checkpoint; `bic trim`: shrink that checkpoint.

use anyhow::Result;

pub fn status(dir: &std::path::Path) -> Result<()> {
    use bic::process::protocol::Phase;
    if dir.join("summary.json").exists() {
        println!("{}: complete (summary.json)", dir.display());
        return Ok(());
    }
    let run = bic::process::sweep::read_checkpoint(dir)?;
    let t = run.world.time_s();
    let phase = match run.phase {
        Phase::Settle => format!(
            "settling (ends by the KE criterion, at most {} s)",
            run.protocol.settle_max_s
        ),
        Phase::Vibrate { start_s } => format!(
            "vibrating since {start_s:.4} s, {:.4} of {} s done",
            t - start_s,
            run.protocol.vibration_s
        ),
        Phase::Done { .. } => "done (outputs not yet written)".to_string(),
    };
    println!(
        "{}: {} balls of {} mm, {phase}; simulated {t:.4} s of ~{:.4} s ({:.0} %), {} steps, dt = {:.3e} s, {:.0} s wall so far",
        dir.display(),
        run.condition.balls,
        run.condition.diameter_m * 1e3,
        run.planned_end_s(),
        100.0 * (t / run.planned_end_s()).min(1.0),
        run.world.step_count(),
        run.world.config().dt_s,
        run.wall_time_s
    );
    Ok(())
}

pub fn trim(dir: &std::path::Path) -> Result<()> {
    let t = bic::process::sweep::trim_checkpoint(dir)?;
    println!(
        "{}: dropped {} impacts before the statistics window; checkpoint {:.1} MB -> {:.1} MB",
        dir.display(),
        t.impacts_dropped,
        t.bytes_before as f64 * 1e-6,
        t.bytes_after as f64 * 1e-6
    );
    Ok(())
}
