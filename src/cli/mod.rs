//! The commands of `bic`, one module each: flags (clap), the call into the library,
//! printing. Shared here: the signal flag and the interrupted-run error.

pub mod adhesion;
pub mod args;
pub mod bench;
pub mod impact;
pub mod report;
pub mod simulate;
pub mod status;
pub mod sweep;

/// A run stopped by a signal after writing its checkpoint: exit status 75; `resume` says
/// how to continue it.
#[derive(Debug, thiserror::Error)]
#[error(
    "interrupted: checkpoint written; {resume} (exit status {})",
    bic::process::rows::EXIT_RESUME
)]
pub struct Interrupted {
    pub resume: String,
}

impl Interrupted {
    /// A sweep: the same command resumes its interrupted rows.
    pub fn rerun() -> Interrupted {
        Interrupted {
            resume: "run the same command again to resume".to_string(),
        }
    }
}

/// The ids of the flags given on the command line of the subcommand in `m` (not those
/// left at their defaults): `simulate --resume` refuses the ones that disagree with
/// the checkpoint.
pub fn given_flags(m: &clap::ArgMatches) -> Vec<String> {
    let Some((_, sub)) = m.subcommand() else {
        return Vec::new();
    };
    sub.ids()
        .map(|id| id.as_str())
        .filter(|id| sub.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
        .map(str::to_string)
        .collect()
}

/// A flag set by SIGINT (Ctrl-C), SIGTERM (Slurm's preemption, scancel, the time limit)
/// and SIGUSR1 (Slurm's --signal=USR1@120): the run writes its checkpoint and stops.
pub fn stop_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    match signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGUSR1]) {
        Ok(mut signals) => {
            let s = stop.clone();
            std::thread::spawn(move || {
                for sig in signals.forever() {
                    let name = match sig {
                        SIGUSR1 => "SIGUSR1",
                        SIGTERM => "SIGTERM",
                        _ => "interrupt",
                    };
                    eprintln!("\n{name}: writing checkpoint...");
                    s.store(true, std::sync::atomic::Ordering::SeqCst);
                }
            });
        }
        Err(e) => eprintln!(
            "warning: cannot catch signals ({e}): a signal will stop the run without a checkpoint"
        ),
    }
    stop
}
