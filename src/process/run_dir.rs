//! `bic simulate`'s output folder (docs/process.md, "Outputs and robustness"): what a run
//! may write into, locked while it does, and what `bic status` reads of it.
//!
//! A folder is this run's own when it is new or empty, when it holds this condition's
//! checkpoint (the run resumes), or when it holds only this condition's `run.json` (a run
//! killed before its first checkpoint: nothing to resume, it starts again). Anything else
//! is refused, naming what is there: another condition's checkpoint (never deleted: the
//! error gives its `--resume` command), a finished run, other files. `--force` replaces a
//! finished run or other files, but only after the new run completes: it runs in the
//! sibling `.NAME.new/` and is moved into place by renames. The lock is the sweep's
//! (`NAME.lock` beside the folder, [`FileLock`]), held from before the folder is looked
//! at until the run ends; the lock file goes with it.

use super::condition::Condition;
use super::error::Error;
use super::protocol::{Phase, ProcessRun, Protocol};
use super::rows::{json_diff, lock_held, protocol_diff, read_json};
use super::sweep::{read_checkpoint, CHECKPOINT_FILE, CHECKPOINT_INTERVAL_S};
use crate::io::{write_json, FileLock};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The record of a `simulate` run in its folder, written when it starts.
pub const RUN_FILE: &str = "run.json";
/// Layout of `run.json`.
pub const RUN_FORMAT: u32 = 1;

/// `run.json`: which run a folder is for and when the process now writing it started
/// (for `bic status` before the first checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub format: u32,
    pub bic_version: String,
    pub condition: Condition,
    pub protocol: Protocol,
    /// The writing process (its last start: a resume writes its own).
    pub pid: u32,
    pub started_unix_s: f64,
    pub checkpoint_interval_s: f64,
    /// A `--force` run's folder: the folder its results replace when complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replaces: Option<PathBuf>,
}

fn unix_now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// The lock file of run folder `dir`: `NAME.lock` beside it, as the sweep's rows have.
pub fn lock_path(dir: &Path) -> Result<PathBuf, Error> {
    let (parent, name) = split(dir)?;
    Ok(parent.join(format!("{name}.lock")))
}

/// Where a `--force` run into `dir` runs until it is complete: `.NAME.new` beside it.
pub fn staging_path(dir: &Path) -> Result<PathBuf, Error> {
    let (parent, name) = split(dir)?;
    Ok(parent.join(format!(".{name}.new")))
}

fn split(dir: &Path) -> Result<(PathBuf, String), Error> {
    let name = dir.file_name().and_then(|n| n.to_str()).ok_or_else(|| {
        Error::Invalid(format!(
            "--out {}: give a folder by its name (not '.', '..' or a root)",
            dir.display()
        ))
    })?;
    let parent = dir.parent().unwrap_or(Path::new(""));
    Ok((parent.to_path_buf(), name.to_string()))
}

/// The `bic simulate --resume DIR` line for `dir`, quoted for a POSIX shell when needed.
pub fn resume_command(dir: &Path) -> String {
    let d = dir.display().to_string();
    let plain = !d.is_empty()
        && d.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+:=@%,".contains(c));
    if plain {
        format!("bic simulate --resume {d}")
    } else {
        format!("bic simulate --resume '{}'", d.replace('\'', r"'\''"))
    }
}

/// What differs between two runs' condition and protocol (empty: the same run).
pub fn run_diff(a: (&Condition, &Protocol), b: (&Condition, &Protocol)) -> Vec<String> {
    let mut out = Vec::new();
    json_diff(
        &serde_json::to_value(a.0).expect("condition serializes"),
        &serde_json::to_value(b.0).expect("condition serializes"),
        "condition",
        &mut out,
    );
    out.extend(
        protocol_diff(a.1, b.1)
            .into_iter()
            .map(|d| format!("protocol.{d}")),
    );
    out
}

/// A flag given with `simulate --resume`, beside the checkpoint's value of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Disagreement {
    /// The flag's name, as `--flag` without the dashes (underscores allowed).
    pub flag: String,
    pub given: String,
    pub checkpoint: String,
    pub agrees: bool,
}

impl Disagreement {
    /// A number in the flag's units: agrees within 1e-9 relative.
    pub fn number(flag: &str, given: f64, checkpoint: f64, unit: &str) -> Disagreement {
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Disagreement {
            flag: flag.to_string(),
            given: format!("{given}{u}"),
            checkpoint: format!("{checkpoint}{u}"),
            agrees: (given - checkpoint).abs() <= 1e-9 * given.abs().max(checkpoint.abs()),
        }
    }

    /// A value compared as text (names, integers).
    pub fn text(flag: &str, given: String, checkpoint: String) -> Disagreement {
        Disagreement {
            flag: flag.to_string(),
            agrees: given == checkpoint,
            given,
            checkpoint,
        }
    }
}

/// Refuse a resume of `dir` whose flags disagree with its checkpoint, naming each flag
/// with the given value beside the checkpoint's.
pub fn refuse_disagreements(dir: &Path, d: &[Disagreement]) -> Result<(), Error> {
    let bad: Vec<String> = d
        .iter()
        .filter(|d| !d.agrees)
        .map(|d| {
            format!(
                "  --{} {}: the checkpoint's run has {}",
                d.flag.replace('_', "-"),
                d.given,
                d.checkpoint
            )
        })
        .collect();
    if bad.is_empty() {
        return Ok(());
    }
    Err(Error::Invalid(format!(
        "--resume {}: {} disagree{} with the run it continues (a resume continues the run as it was set up; --time does not extend it). Nothing was changed: drop {}, or start a new run into another --out:\n{}",
        dir.display(),
        if bad.len() == 1 { "a flag" } else { "flags" },
        if bad.len() == 1 { "s" } else { "" },
        if bad.len() == 1 { "it" } else { "them" },
        bad.join("\n")
    )))
}

/// A run folder opened for writing: where this run writes, where its results end, and
/// the lock held meanwhile (released, its file removed, when this is dropped).
#[derive(Debug)]
pub struct RunDir {
    /// Where the run writes: the target, or a `--force` run's staging folder.
    pub work: PathBuf,
    /// The folder the results end in.
    pub target: PathBuf,
    /// The run continues a checkpoint found there.
    pub resumed: bool,
    lock: FileLock,
}

fn read_record(dir: &Path) -> Result<Option<RunRecord>, Error> {
    let p = dir.join(RUN_FILE);
    if !p.exists() {
        return Ok(None);
    }
    read_json(&p).map(Some)
}

fn is_temp(name: &str) -> bool {
    // `crate::io::atomic_write`'s temporaries: `.NAME.PID.tmp`.
    name.starts_with('.')
        && name.strip_suffix(".tmp").is_some_and(|s| {
            s.rsplit_once('.')
                .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
        })
}

/// The entries of `dir` (sorted), without the temporaries of an interrupted atomic write;
/// `None` when it does not exist.
fn entries(dir: &Path) -> Result<Option<Vec<String>>, Error> {
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(_) if dir.is_file() => {
            return Err(Error::Invalid(format!(
                "{} is a file, not a run folder: nothing was changed; choose another --out",
                dir.display()
            )))
        }
        Err(e) => return Err(Error::io(dir, e)),
    };
    let mut names = Vec::new();
    for e in rd {
        let e = e.map_err(|e| Error::io(dir, e))?;
        let n = e.file_name().to_string_lossy().into_owned();
        if !is_temp(&n) {
            names.push(n);
        }
    }
    names.sort();
    Ok(Some(names))
}

/// Remove the temporaries an interrupted atomic write left in `dir` (the lock is held:
/// nobody else writes there).
fn remove_temps(dir: &Path) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        if is_temp(&e.file_name().to_string_lossy()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// "a, b, c and 4 more": what a folder holds, for the refusals.
fn listing(names: &[String]) -> String {
    const SHOWN: usize = 6;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(" and {} more", names.len() - SHOWN));
    }
    s
}

/// A finished run's headline condition from its summary.json, e.g. "d = 5 mm, 12 balls,
/// law hertz, seed 1".
fn finished_run(dir: &Path) -> String {
    let s = read_json::<serde_json::Value>(&dir.join("summary.json")).ok();
    let c = s.as_ref().map(|s| (&s["condition"], &s["run"]));
    match c.and_then(|(c, r)| {
        Some(format!(
            "d = {} mm, {} balls, law {}, seed {}, {} s",
            c["d_mm"].as_f64()?,
            c["balls"].as_u64()?,
            c["law"].as_str()?,
            r["seed"].as_u64()?,
            r["vibration_s"].as_f64()?
        ))
    }) {
        Some(d) => d,
        None => "a summary.json not of this bic's layout".to_string(),
    }
}

fn take_lock(target: &Path) -> Result<FileLock, Error> {
    let p = lock_path(target)?;
    // A few tries: `bic status` probes the lock for an instant.
    FileLock::try_acquire(&p, 5)
        .map_err(|e| Error::io(&p, e))?
        .ok_or_else(|| {
            let pid = read_record(target)
                .ok()
                .flatten()
                .map(|r| format!(" (pid {})", r.pid))
                .unwrap_or_default();
            Error::Invalid(format!(
                "{} is being written by another bic process{pid}: its lock {} is held; nothing was changed",
                target.display(),
                p.display()
            ))
        })
}

/// What a folder holds, as far as a new run into it is concerned.
enum Found {
    /// Missing or empty.
    Free,
    /// Only this run's `run.json` (and maybe VTK frames): killed before a checkpoint.
    Own,
    /// This run's checkpoint: resume it.
    Resume(Box<ProcessRun>),
    /// A refusal unless `--force` (what is there, for the message).
    Replaceable(String),
}

/// Look at `dir` for a new run of `run`; refuses another condition's checkpoint and a
/// checkpoint that cannot be read (`hint`: how to get past it).
fn inspect(dir: &Path, run: &ProcessRun) -> Result<Found, Error> {
    let Some(names) = entries(dir)? else {
        return Ok(Found::Free);
    };
    if names.is_empty() {
        return Ok(Found::Free);
    }
    let this = (&run.condition, &run.protocol);
    let finished = names.iter().any(|n| n == "summary.json");
    if finished && names.iter().any(|n| n == CHECKPOINT_FILE) {
        return Err(Error::Invalid(format!(
            "{} holds a finished run ({}) and a {CHECKPOINT_FILE} beside it (left by a run killed as it finished, or copied in); nothing was changed, --force or not: remove the {CHECKPOINT_FILE} if the finished run is what you want, or choose another --out",
            dir.display(),
            finished_run(dir)
        )));
    }
    if names.iter().any(|n| n == CHECKPOINT_FILE) {
        let found = read_checkpoint(dir).map_err(|e| {
            Error::Invalid(format!(
                "{} holds a checkpoint that cannot be resumed, so nothing was changed: {e}",
                dir.display()
            ))
        })?;
        let diff = run_diff((&found.condition, &found.protocol), this);
        if diff.is_empty() {
            return Ok(Found::Resume(Box::new(found)));
        }
        return Err(Error::Invalid(format!(
            "{} holds the interrupted run of another condition (its checkpoint differs in {}, the checkpoint's value first); nothing was changed (--force never removes a checkpoint). Continue it with:\n  {}\nor choose another --out",
            dir.display(),
            diff.join(", "),
            resume_command(dir)
        )));
    }
    if finished {
        return Ok(Found::Replaceable(format!(
            "a finished run ({}; {})",
            finished_run(dir),
            listing(&names)
        )));
    }
    if let Some(rec) = read_record(dir).ok().flatten() {
        let own = run_diff((&rec.condition, &rec.protocol), this).is_empty();
        if own && names.iter().all(|n| n == RUN_FILE || n == "vtk") {
            return Ok(Found::Own);
        }
    }
    Ok(Found::Replaceable(format!(
        "files of another run or program: {}",
        listing(&names)
    )))
}

impl RunDir {
    /// Open `target` for a new run of `run` (`simulate --out`): the run to step (`run`,
    /// or the checkpoint's when `target` holds this run's) and the folder, locked. A
    /// folder that is not this run's own is refused, naming what is there; with `force`
    /// a finished run or other files are replaced once this run completes ([`finish`]);
    /// another condition's checkpoint never is.
    ///
    /// [`finish`]: RunDir::finish
    pub fn open_new(
        target: &Path,
        run: ProcessRun,
        force: bool,
    ) -> Result<(ProcessRun, RunDir), Error> {
        let lock = take_lock(target)?;
        let open = |work: &Path, found: Found, run: ProcessRun, lock| {
            let (run, resumed) = match found {
                Found::Resume(r) => (*r, true),
                _ => (run, false),
            };
            Ok((
                run,
                RunDir {
                    work: work.to_path_buf(),
                    target: target.to_path_buf(),
                    resumed,
                    lock,
                },
            ))
        };
        let what = match inspect(target, &run)? {
            Found::Replaceable(what) => what,
            found => return open(target, found, run, lock),
        };
        if !force {
            return Err(Error::Invalid(format!(
                "{} is not empty and not this run's folder: it holds {what}. Nothing was changed: choose another --out, or give --force to replace it once this run completes",
                target.display()
            )));
        }
        let stg = staging_path(target)?;
        match inspect(&stg, &run).map_err(|e| {
            Error::Invalid(format!(
                "{} (an earlier --force run into {}): {e}",
                stg.display(),
                target.display()
            ))
        })? {
            Found::Replaceable(what) => Err(Error::Invalid(format!(
                "{}, where a --force run into {} runs, holds {what}; nothing was changed: move it away",
                stg.display(),
                target.display()
            ))),
            found => open(&stg, found, run, lock),
        }
    }

    /// Open `dir` to continue its interrupted run (`simulate --resume`). Refused: a
    /// finished run's folder (summary.json), a checkpoint that is not the run the folder
    /// was started for (its `run.json`), a checkpoint that cannot be read.
    pub fn open_resume(dir: &Path) -> Result<(ProcessRun, RunDir), Error> {
        if !dir.is_dir() {
            return Err(Error::Invalid(format!(
                "--resume {}: no such folder (nothing to resume)",
                dir.display()
            )));
        }
        let rec = read_record(dir)?;
        let target = rec
            .as_ref()
            .and_then(|r| r.replaces.clone())
            .unwrap_or_else(|| dir.to_path_buf());
        let lock = take_lock(&target)?;
        if dir.join("summary.json").exists() {
            return Err(Error::Invalid(format!(
                "{} holds a finished run ({}): nothing to resume, and a resume would overwrite its results; nothing was changed{}",
                dir.display(),
                finished_run(dir),
                if dir.join(CHECKPOINT_FILE).exists() {
                    format!(" (remove the stray {CHECKPOINT_FILE} there if this is your own run)")
                } else {
                    String::new()
                }
            )));
        }
        let run = read_checkpoint(dir)?;
        if let Some(rec) = &rec {
            let diff = run_diff(
                (&rec.condition, &rec.protocol),
                (&run.condition, &run.protocol),
            );
            if !diff.is_empty() {
                return Err(Error::Invalid(format!(
                    "{}: its checkpoint is not the run this folder was started for ({RUN_FILE} differs in {}); nothing was changed",
                    dir.display(),
                    diff.join(", ")
                )));
            }
        }
        let rd = RunDir {
            work: dir.to_path_buf(),
            target,
            resumed: true,
            lock,
        };
        Ok((run, rd))
    }

    /// Write `run.json` (this process, its start, its checkpoint interval: normally
    /// [`CHECKPOINT_INTERVAL_S`]) into the working folder.
    pub fn start(&self, run: &ProcessRun, checkpoint_interval_s: f64) -> Result<(), Error> {
        std::fs::create_dir_all(&self.work).map_err(|e| Error::io(&self.work, e))?;
        remove_temps(&self.work);
        let rec = RunRecord {
            format: RUN_FORMAT,
            bic_version: env!("CARGO_PKG_VERSION").to_string(),
            condition: run.condition,
            protocol: run.protocol.clone(),
            pid: std::process::id(),
            started_unix_s: unix_now_s(),
            checkpoint_interval_s,
            replaces: (self.work != self.target).then(|| self.target.clone()),
        };
        let p = self.work.join(RUN_FILE);
        write_json(&p, &rec).map_err(|e| Error::io(&p, e))
    }

    /// The complete run's results into place: a `--force` run's folder replaces the
    /// target (the old one moved aside, this one renamed in, the old one removed).
    /// Returns the folder that holds them; the lock goes when `self` does.
    pub fn finish(self) -> Result<PathBuf, Error> {
        if self.work == self.target {
            return Ok(self.target.clone());
        }
        let p = self.work.join(RUN_FILE);
        if let Some(mut rec) = read_record(&self.work)? {
            rec.replaces = None;
            write_json(&p, &rec).map_err(|e| Error::io(&p, e))?;
        }
        let rename = |a: &Path, b: &Path| {
            std::fs::rename(a, b)
                .map_err(|e| Error::Invalid(format!("{} -> {}: {e}", a.display(), b.display())))
        };
        if self.target.exists() {
            let (parent, name) = split(&self.target)?;
            let old = parent.join(format!(".{name}.old.{}", std::process::id()));
            rename(&self.target, &old)?;
            rename(&self.work, &self.target)?;
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        } else {
            rename(&self.work, &self.target)?;
        }
        Ok(self.target.clone())
    }

    /// The lock file held (for messages and tests).
    pub fn lock_file(&self) -> &Path {
        self.lock.path()
    }
}

/// `bic status DIR`: what a run folder holds and whether a process is writing it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunStatus {
    pub dir: PathBuf,
    /// complete | running | interrupted | starting (running, no checkpoint yet) |
    /// stopped (ended before its first checkpoint: nothing to resume).
    pub state: &'static str,
    /// Whether a process holds the folder's lock now.
    pub locked: bool,
    /// From `run.json`: the writing process and how long ago it started (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pid: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub running_for_s: Option<f64>,
    /// Seconds until the first checkpoint is due (a run before its first checkpoint).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_checkpoint_in_s: Option<f64>,
    pub checkpoint_interval_s: f64,
    /// The condition (from the checkpoint, else from `run.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balls: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub d_mm: Option<f64>,
    /// Progress at the last checkpoint.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub checkpoint: Option<CheckpointProgress>,
}

/// A checkpoint's progress, as `bic status` shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckpointProgress {
    /// settle | vibrate | done
    pub phase: &'static str,
    pub settle_max_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vibration_start_s: Option<f64>,
    pub vibration_s: f64,
    pub simulated_s: f64,
    pub planned_end_s: f64,
    pub fraction: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub wall_time_s: f64,
    /// Seconds since the checkpoint was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub age_s: Option<f64>,
}

impl CheckpointProgress {
    pub fn of(run: &ProcessRun) -> CheckpointProgress {
        let t = run.world.time_s();
        let (phase, start) = match run.phase {
            Phase::Settle => ("settle", None),
            Phase::Vibrate { start_s } => ("vibrate", Some(start_s)),
            Phase::Done { start_s } => ("done", Some(start_s)),
        };
        CheckpointProgress {
            phase,
            settle_max_s: run.protocol.settle_max_s,
            vibration_start_s: start,
            vibration_s: run.protocol.vibration_s,
            simulated_s: t,
            planned_end_s: run.planned_end_s(),
            fraction: (t / run.planned_end_s()).min(1.0),
            steps: run.world.step_count(),
            dt_s: run.world.config().dt_s,
            wall_time_s: run.wall_time_s,
            age_s: None,
        }
    }
}

/// The status of run folder `dir` (a `simulate` folder, or a sweep row's). Errors: a
/// folder with neither a summary, a checkpoint nor a `run.json` ("nothing to resume"),
/// a checkpoint that cannot be read.
pub fn status(dir: &Path) -> Result<RunStatus, Error> {
    let rec = read_record(dir).ok().flatten();
    let target = rec
        .as_ref()
        .and_then(|r| r.replaces.clone())
        .unwrap_or_else(|| dir.to_path_buf());
    let locked = lock_path(&target).is_ok_and(|p| lock_held(&p));
    let now = unix_now_s();
    let mut st = RunStatus {
        dir: dir.to_path_buf(),
        state: "complete",
        locked,
        pid: rec.as_ref().map(|r| r.pid),
        running_for_s: rec
            .as_ref()
            .filter(|_| locked)
            .map(|r| (now - r.started_unix_s).max(0.0)),
        first_checkpoint_in_s: None,
        checkpoint_interval_s: rec
            .as_ref()
            .map_or(CHECKPOINT_INTERVAL_S, |r| r.checkpoint_interval_s),
        balls: rec.as_ref().map(|r| r.condition.balls),
        d_mm: rec.as_ref().map(|r| r.condition.diameter_m * 1e3),
        checkpoint: None,
    };
    if dir.join("summary.json").exists() {
        return Ok(st);
    }
    let ck = dir.join(CHECKPOINT_FILE);
    if ck.exists() {
        let run = read_checkpoint(dir)?;
        let mut p = CheckpointProgress::of(&run);
        p.age_s = std::fs::metadata(&ck)
            .and_then(|m| m.modified())
            .ok()
            .and_then(|m| m.elapsed().ok())
            .map(|d| d.as_secs_f64());
        st.state = if locked { "running" } else { "interrupted" };
        st.balls = Some(run.condition.balls);
        st.d_mm = Some(run.condition.diameter_m * 1e3);
        st.checkpoint = Some(p);
        return Ok(st);
    }
    let Some(r) = &rec else {
        return Err(Error::Invalid(format!(
            "{}: no summary.json, {CHECKPOINT_FILE} or {RUN_FILE} (nothing to resume, no run started here)",
            dir.display()
        )));
    };
    if locked {
        st.state = "starting";
        st.first_checkpoint_in_s =
            Some((r.started_unix_s + r.checkpoint_interval_s - now).max(0.0));
    } else {
        st.state = "stopped";
    }
    Ok(st)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_and_resume_lines() {
        assert!(is_temp(".checkpoint.bin.1234.tmp"));
        assert!(is_temp(".summary.json.7.tmp"));
        assert!(!is_temp("checkpoint.bin.1234.tmp"));
        assert!(!is_temp(".notes.tmp"));
        assert!(!is_temp(".a.12x.tmp"));
        assert_eq!(
            resume_command(Path::new("runs/d5_n127")),
            "bic simulate --resume runs/d5_n127"
        );
        assert_eq!(
            resume_command(Path::new("my runs/it's")),
            r"bic simulate --resume 'my runs/it'\''s'"
        );
        let (l, s) = (
            lock_path(Path::new("a/b")).unwrap(),
            staging_path(Path::new("b")).unwrap(),
        );
        assert_eq!(
            (l.as_path(), s.as_path()),
            (Path::new("a/b.lock"), Path::new(".b.new"))
        );
        assert!(lock_path(Path::new("a/..")).is_err());
    }

    #[test]
    fn disagreements_name_both_values() {
        let d = [
            Disagreement::number("d", 7.0, 5.0, "mm"),
            Disagreement::number("time", 1.0, 1.0 + 1e-12, "s"),
            Disagreement::text("seed", "9".into(), "1".into()),
        ];
        assert!(!d[0].agrees && d[1].agrees && !d[2].agrees);
        let e = refuse_disagreements(Path::new("r"), &d)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--d 7 mm: the checkpoint's run has 5 mm"), "{e}");
        assert!(e.contains("--seed 9: the checkpoint's run has 1"), "{e}");
        assert!(!e.contains("\n  --time"), "{e}");
        assert!(refuse_disagreements(Path::new("r"), &d[1..2]).is_ok());
    }
}
