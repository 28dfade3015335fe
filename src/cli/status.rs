//! `bic status`: a run folder's state and its checkpoint's progress; `bic trim`: shrink that checkpoint.

use anyhow::Result;

pub fn status(dir: &std::path::Path, json: bool) -> Result<()> {
    use bic::process::run_dir::{resume_command, RUN_FILE};
    let st = bic::process::run_dir::status(dir)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&st)?);
        return Ok(());
    }
    let d = dir.display();
    let pid = st.pid.map(|p| format!("pid {p}, ")).unwrap_or_default();
    let every = st.checkpoint_interval_s;
    let condition = match (st.balls, st.d_mm) {
        (Some(n), Some(d)) => format!("{n} balls of {d} mm"),
        _ => String::new(),
    };
    let Some(c) = &st.checkpoint else {
        match st.state {
            "complete" => println!("{d}: complete (summary.json)"),
            "starting" => println!(
                "{d}: running ({pid}started {:.0} s ago), first checkpoint in ~{:.0} s (one every {every} s of wall time); {condition}",
                st.running_for_s.unwrap_or(0.0),
                st.first_checkpoint_in_s.unwrap_or(0.0),
            ),
            _ => println!(
                "{d}: stopped before its first checkpoint (no process holds its lock): nothing to resume; run the same bic simulate command again to start it anew; {condition}"
            ),
        }
        return Ok(());
    };
    let state = match st.state {
        "running" => format!(
            "running ({pid}last checkpoint {:.0} s ago, one every {every} s of wall time)",
            c.age_s.unwrap_or(0.0)
        ),
        _ if dir.join(RUN_FILE).exists() => {
            format!("interrupted (resume with: {})", resume_command(dir))
        }
        _ => "interrupted (no process holds its lock)".to_string(),
    };
    let phase = match c.vibration_start_s {
        None => format!(
            "settling (ends by the KE criterion, at most {} s)",
            c.settle_max_s
        ),
        Some(start_s) if c.phase == "vibrate" => format!(
            "vibrating since {start_s:.4} s, {:.4} of {} s done",
            c.simulated_s - start_s,
            c.vibration_s
        ),
        Some(_) => "done (outputs not yet written)".to_string(),
    };
    println!(
        "{d}: {state}: {condition}, {phase}; simulated {:.4} s of ~{:.4} s ({:.0} %), {} steps, dt = {:.3e} s, {:.0} s wall so far",
        c.simulated_s,
        c.planned_end_s,
        100.0 * c.fraction,
        c.steps,
        c.dt_s,
        c.wall_time_s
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
