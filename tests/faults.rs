//! Fault injection on `bic simulate`'s output folder and checkpoint (docs/process.md,
//! "Outputs and robustness"): damaged, truncated and foreign checkpoints are refused,
//! a resume with flags that disagree is refused, one folder has one writer, a finished
//! run is replaced only by `--force` and only once the new run is complete, and a kill -9
//! at a random moment costs nothing but time. Tiny runs (20 balls of 10 mm, under a
//! second each) keep the whole file to seconds.

use bic::process::condition::{Amount, Condition};
use bic::process::merge::deterministic_summary;
use bic::process::protocol::{ProcessRun, Protocol};
use bic::process::run_dir::lock_path;
use bic::process::sweep::{read_checkpoint, write_checkpoint, CHECKPOINT_FILE};
use bic::process::Error;
use rand::{Rng, SeedableRng};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

const EXIT_RESUME: i32 = bic::process::rows::EXIT_RESUME;

fn bic(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bic"))
        .args(args)
        .output()
        .unwrap()
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_bic"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A tiny condition: 20 balls of 10 mm, settled and vibrated for `time` s.
fn run_args<'a>(out: &'a Path, time: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "simulate",
        "--d",
        "10",
        "--balls",
        "20",
        "--time",
        time,
        "--window",
        "0.05",
        "--out",
        s(out),
    ];
    a.extend_from_slice(extra);
    a
}

/// Poll `ok` every 10 ms; a hang guard of 6,000 polls (about a minute), not a timing.
fn wait_for(what: &str, mut ok: impl FnMut() -> bool) {
    for _ in 0..6000 {
        if ok() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("never happened: {what}");
}

/// The modification time of `p` (None while it is absent).
fn modified(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// Start a long run into `out` checkpointing after every chunk of steps, SIGINT it once
/// its first checkpoint is there; checks the exit status 75 and the exact resume line.
fn interrupted_run(out: &Path, extra: &[&str]) {
    let mut a = run_args(out, "5", &["--checkpoint-every-s", "0"]);
    a.extend_from_slice(extra);
    let mut child = spawn(&a);
    wait_for("first checkpoint", || out.join(CHECKPOINT_FILE).exists());
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let mut err = String::new();
    for line in BufReader::new(child.stderr.take().unwrap()).lines() {
        err.push_str(&line.unwrap());
        err.push('\n');
    }
    assert_eq!(child.wait().unwrap().code(), Some(EXIT_RESUME), "{err}");
    let line = format!("\n  bic simulate --resume {}\n", s(out));
    assert!(err.contains(&line), "no exact resume line {line:?}: {err}");
    assert!(
        !err.contains("run the same command again"),
        "the sweep's hint does not fit simulate: {err}"
    );
}

fn small_checkpoint(dir: &Path) -> Vec<u8> {
    let c = Condition::paper(0.005, Amount::Balls(5)).unwrap();
    let mut p = Protocol::new(bic::dem::LawConfig::new(bic::dem::LawKind::Hertz));
    p.vibration_s = 0.05;
    p.window_s = 0.025;
    let mut run = ProcessRun::new(c, p).unwrap();
    run.advance(30_000, &AtomicBool::new(false)).unwrap();
    let path = write_checkpoint(&run, dir).unwrap();
    std::fs::read(path).unwrap()
}

fn is_refusal(e: &Error) -> bool {
    matches!(
        e,
        Error::NotCheckpoint { .. }
            | Error::CheckpointDamaged { .. }
            | Error::CheckpointFormat { .. }
    )
}

/// A flipped bit anywhere in a checkpoint, header or payload (40 seeded offsets, and the
/// first and last byte), is refused before the payload is decoded; so is an empty or a
/// random file ("not a bic checkpoint"). Through the CLI: exit 2, no panic.
#[test]
fn bit_flips_at_random_offsets_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = small_checkpoint(dir.path());
    let p = dir.path().join(CHECKPOINT_FILE);
    assert!(read_checkpoint(dir.path()).is_ok());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(37);
    let mut offsets: Vec<usize> = (0..40).map(|_| rng.gen_range(0..good.len())).collect();
    offsets.extend([0, 4, 8, 16, 47, 48, good.len() - 1]);
    for (k, &at) in offsets.iter().enumerate() {
        let mut bad = good.clone();
        bad[at] ^= 1 << rng.gen_range(0..8);
        std::fs::write(&p, &bad).unwrap();
        let e = read_checkpoint(dir.path())
            .err()
            .unwrap_or_else(|| panic!("bit flip at byte {at} of {} read as valid", good.len()));
        assert!(is_refusal(&e), "byte {at}: {e}");
        if k < 3 {
            let d = s(dir.path());
            for args in [vec!["simulate", "--resume", d], vec!["status", d]] {
                let o = bic(&args);
                assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
                assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
            }
        }
    }
    for (bytes, what) in [
        (Vec::new(), "the file is empty"),
        (
            (0..4096).map(|_| rng.gen::<u8>()).collect::<Vec<u8>>(),
            "no BICK tag",
        ),
    ] {
        std::fs::write(&p, &bytes).unwrap();
        let o = bic(&["simulate", "--resume", s(dir.path())]);
        assert_eq!(o.status.code(), Some(2));
        let e = stderr(&o);
        assert!(
            e.contains("not a bic checkpoint") && e.contains(what),
            "{e}"
        );
        assert!(!e.contains("format 1,"), "{e}");
    }
}

/// A checkpoint cut short anywhere (inside the tag, the header or the payload) is
/// refused, and says it is truncated past the tag.
#[test]
fn truncated_checkpoint_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = small_checkpoint(dir.path());
    let p = dir.path().join(CHECKPOINT_FILE);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut cuts = vec![2, 6, 12, 40, 48, good.len() / 2, good.len() - 1];
    cuts.extend((0..10).map(|_| rng.gen_range(49..good.len())));
    for n in cuts {
        std::fs::write(&p, &good[..n]).unwrap();
        let e = read_checkpoint(dir.path())
            .err()
            .unwrap_or_else(|| panic!("checkpoint cut to {n} bytes read as valid"));
        assert!(is_refusal(&e), "{n}: {e}");
        if n >= 8 {
            assert!(e.to_string().contains("truncated"), "{n}: {e}");
        }
    }
    // Bytes appended are refused too.
    let mut longer = good.clone();
    longer.extend_from_slice(b"more");
    std::fs::write(&p, &longer).unwrap();
    let e = read_checkpoint(dir.path())
        .err()
        .expect("appended bytes refused");
    assert!(e.to_string().contains("bytes appended"), "{e}");
}

/// A new run into a folder holding another condition's checkpoint is refused, with or
/// without --force, printing the exact resume command; the checkpoint is untouched.
/// A resume whose flags disagree with the checkpoint is refused, each flag named with
/// both values; flags that agree are accepted.
#[test]
fn foreign_checkpoint_and_disagreeing_resume_flags_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    interrupted_run(&out, &[]);
    let ck = std::fs::read(out.join(CHECKPOINT_FILE)).unwrap();
    for extra in [vec!["--seed", "2"], vec!["--seed", "2", "--force"]] {
        let o = bic(&run_args(&out, "5", &extra));
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let e = stderr(&o);
        assert!(
            e.contains("the interrupted run of another condition")
                && e.contains("protocol.seed: 1 vs 2")
                && e.contains(&format!("\n  bic simulate --resume {}\n", s(&out))),
            "{extra:?}: {e}"
        );
    }
    let time = ["--time", "5"];
    for (flags, says) in [
        (vec!["--seed", "9"], "--seed 9: the checkpoint's run has 1"),
        (vec!["--d", "7"], "--d 7 mm: the checkpoint's run has 10 mm"),
        (
            vec!["--time", "0.3"],
            "--time 0.3 s: the checkpoint's run has 5 s",
        ),
        (
            vec!["--law", "linear"],
            "--law linear: the checkpoint's run has hertz",
        ),
        (
            vec!["--balls", "30"],
            "--balls 30 (30 balls): the checkpoint's run has 20 balls",
        ),
        (
            vec!["--ff", "0.3"],
            "--ff 0.3 (25 balls): the checkpoint's run has 20 balls",
        ),
        (
            vec!["--window", "0.1"],
            "--window 0.1 s: the checkpoint's run has 0.05 s",
        ),
        (
            vec!["--substrate", "ti-cp2"],
            "--substrate ti-cp2: the checkpoint's run has the chamber's",
        ),
    ] {
        let mut a = vec!["simulate", "--resume", s(&out)];
        a.extend_from_slice(&flags);
        // An agreeing flag beside a disagreeing one is not named.
        if flags[0] != "--time" {
            a.extend_from_slice(&time);
        }
        let o = bic(&a);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(says), "{flags:?}: {e}");
        assert!(!e.contains("--time 5 s"), "{e}");
    }
    assert_eq!(std::fs::read(out.join(CHECKPOINT_FILE)).unwrap(), ck);
    assert!(!lock_path(&out).unwrap().exists(), "lock file left behind");
}

/// Two runs into one folder: the second is refused while the first holds the lock, and
/// `bic status` (also --json) says the first is running before its first checkpoint;
/// the lock file goes when the first ends.
#[test]
fn two_concurrent_runs_on_one_folder_one_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let a = run_args(&out, "5", &[]);
    let mut first = spawn(&a);
    wait_for("run.json", || out.join("run.json").exists());
    let st = bic(&["status", s(&out)]);
    let text = String::from_utf8_lossy(&st.stdout);
    assert!(
        text.contains(": running (pid ") && text.contains("first checkpoint in ~"),
        "{text}{}",
        stderr(&st)
    );
    let st = bic(&["status", "--json", s(&out)]);
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["state"], "starting", "{v}");
    assert_eq!(v["pid"], first.id());
    assert!(v["first_checkpoint_in_s"].as_f64().unwrap() > 0.0, "{v}");
    let second = bic(&a);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(
        stderr(&second).contains("is being written by another bic process")
            && stderr(&second).contains(&format!("(pid {})", first.id())),
        "{}",
        stderr(&second)
    );
    Command::new("kill")
        .args(["-INT", &first.id().to_string()])
        .status()
        .unwrap();
    assert_eq!(first.wait().unwrap().code(), Some(EXIT_RESUME));
    assert!(!lock_path(&out).unwrap().exists(), "lock file left behind");
    let st = bic(&["status", "--json", s(&out)]);
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["state"], "interrupted", "{v}");
}

/// All files of a run folder (and of its subfolders), by path.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let name = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.push((name, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

fn summary(dir: &Path) -> serde_json::Value {
    let mut v = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    deterministic_summary(&mut v);
    v
}

/// Siblings of `out` other than itself (a staging or a moved-aside folder, a lock).
fn siblings(out: &Path) -> Vec<String> {
    std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != out.file_name().unwrap().to_str().unwrap())
        .collect()
}

/// A re-run into a finished run's folder is refused, naming it; `--resume` into it too;
/// `--force` replaces it only once the new run is complete: while the new run runs (and
/// when it is interrupted) the old results stay whole, and at the end the folder holds
/// the new run's files alone, with nothing left beside it.
#[test]
fn rerun_into_finished_folder_refuses_and_force_replaces_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = bic(&run_args(&out, "0.1", &["--vtk"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let before = files(&out);
    for args in [
        run_args(&out, "0.1", &[]),
        run_args(&out, "0.1", &["--seed", "3"]),
        vec!["simulate", "--resume", s(&out)],
    ] {
        let o = bic(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&o).contains("a finished run (d = 10 mm, 20 balls"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert_eq!(files(&out), before, "{args:?} changed the folder");
    }
    // --force, interrupted: the old run stays, the new one waits beside it to resume.
    let stg = dir.path().join(".run.new");
    let mut a = run_args(
        &out,
        "5",
        &["--seed", "2", "--force", "--checkpoint-every-s", "0"],
    );
    let mut child = spawn(&a);
    wait_for("staged checkpoint", || stg.join(CHECKPOINT_FILE).exists());
    assert_eq!(files(&out), before, "replaced before the new run completed");
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let mut err = String::new();
    for line in BufReader::new(child.stderr.take().unwrap()).lines() {
        err.push_str(&line.unwrap());
        err.push('\n');
    }
    assert_eq!(child.wait().unwrap().code(), Some(EXIT_RESUME), "{err}");
    assert!(
        err.contains(&format!("bic simulate --resume {}\n", s(&stg))),
        "{err}"
    );
    assert_eq!(files(&out), before);
    // The same --force command of another condition is refused by the staged checkpoint.
    a[6] = "0.2";
    let o = bic(&a);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("another condition"), "{}", stderr(&o));
    // A checkpoint copied into the finished folder: no resume over it, no --force.
    std::fs::copy(stg.join(CHECKPOINT_FILE), out.join(CHECKPOINT_FILE)).unwrap();
    for args in [
        vec!["simulate", "--resume", s(&out)],
        run_args(&out, "0.1", &["--seed", "2", "--force"]),
    ] {
        let o = bic(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&o).contains("a finished run (d = 10 mm, 20 balls"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    std::fs::remove_file(out.join(CHECKPOINT_FILE)).unwrap();
    assert_eq!(files(&out), before);
    // A short --force run completes and replaces the folder whole.
    std::fs::remove_dir_all(&stg).unwrap();
    let o = bic(&run_args(&out, "0.1", &["--seed", "2", "--force"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&out)["run"]["seed"], 2);
    assert!(
        !out.join("vtk").exists(),
        "the old run's VTK frames were left behind"
    );
    assert!(
        siblings(&out).is_empty(),
        "left beside it: {:?}",
        siblings(&out)
    );
}

/// kill -9 at a seeded random moment, then the same command again (it resumes from the
/// last checkpoint): the same summary and the same bytes of every output as an
/// uninterrupted run; no temporary file, lock or checkpoint is left.
#[test]
fn kill_9_at_a_random_moment_then_resume_gives_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let o = bic(&run_args(&whole, "0.4", &[]));
    assert!(o.status.success(), "{}", stderr(&o));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let cut = dir.path().join("cut");
    let a = run_args(&cut, "0.4", &["--checkpoint-every-s", "0"]);
    let mut child = spawn(&a);
    // The first checkpoint is there, then a seeded random number of its rewrites (one
    // per chunk of steps): a random moment of the run, counted in the run's own steps.
    let ck = cut.join(CHECKPOINT_FILE);
    wait_for("first checkpoint", || ck.exists());
    for k in 0..rng.gen_range(1..4) {
        let before = modified(&ck);
        wait_for(&format!("checkpoint rewrite {k}"), || {
            let now = modified(&ck);
            now.is_some() && now != before
        });
    }
    Command::new("kill")
        .args(["-9", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        None,
        "not killed: the run ended first ({status})"
    );
    let o = bic(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("resuming the interrupted run"),
        "{}",
        stderr(&o)
    );
    assert_eq!(summary(&cut), summary(&whole));
    let (fa, fb) = (files(&cut), files(&whole));
    assert_eq!(
        fa.iter().map(|f| &f.0).collect::<Vec<_>>(),
        fb.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, a), (_, b)) in fa.iter().zip(&fb) {
        if name != "summary.json" && name != "run.json" {
            assert!(a == b, "{name} differs");
        }
    }
    assert!(
        siblings(&cut).iter().all(|n| n == "whole"),
        "{:?}",
        siblings(&cut)
    );
}

/// `bic trim` and `bic status` read and write the checksummed format.
#[test]
fn trim_and_status_keep_the_checksummed_format() {
    let dir = tempfile::tempdir().unwrap();
    let before = small_checkpoint(dir.path());
    let o = bic(&["trim", s(dir.path())]);
    assert!(o.status.success(), "{}", stderr(&o));
    let after = std::fs::read(dir.path().join(CHECKPOINT_FILE)).unwrap();
    assert_eq!(after[..8], before[..8]);
    assert!(read_checkpoint(dir.path()).is_ok());
    let o = bic(&["status", s(dir.path())]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("interrupted") && text.contains("5 balls of 5 mm"),
        "{text}"
    );
}

/// `predict --simulate --out` writes only into a new or empty folder: a folder holding
/// anything is refused, naming what is there, and left as it was.
#[test]
fn predict_simulate_refuses_a_folder_that_holds_something() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("p");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), b"{\"someone\": \"else\"}").unwrap();
    let o = bic(&[
        "predict",
        "--d",
        "20",
        "--balls",
        "1",
        "--simulate",
        "--time",
        "0.05",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("not empty") && e.contains("summary.json"), "{e}");
    assert_eq!(
        std::fs::read(out.join("summary.json")).unwrap(),
        b"{\"someone\": \"else\"}"
    );
    assert!(
        !t.path().join("p.lock").exists(),
        "the lock file is left behind"
    );
}

/// `bic suggest --out FILE` never replaces a file the user did not ask to replace: an
/// existing file is refused and kept; `--force` replaces it with a conditions CSV.
#[test]
fn suggest_out_refuses_an_existing_file_without_force() {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("next.csv");
    std::fs::write(&f, b"mine").unwrap();
    let args = [
        "suggest",
        "--for",
        "dem",
        "--k",
        "2",
        "--sizes",
        "5,7",
        "--out",
        s(&f),
    ];
    let o = bic(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&f).unwrap(), b"mine");
    let mut forced = args.to_vec();
    forced.push("--force");
    let o = bic(&forced);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("name,series,d_mm,balls,ff"), "{text}");
    assert!(text.contains(",reason"), "{text}");
}
