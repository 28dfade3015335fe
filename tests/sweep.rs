//! Sweeps that scale out (docs/scale-out.md): addressable rows with stable ids, run
//! folders written whole, the exit status 75 and resume after SIGUSR1 / SIGTERM, the sbatch
//! script, `bic sweep merge` and `bic sweep status`, and the bad input they refuse.
//! tests/slurm/run.sh runs the same against a real Slurm (from .ci/run).

use bic::dem::law::{LawConfig, LawKind};
use bic::process::protocol::Protocol;
use bic::process::rows::{row_id, SweepPlan, EXIT_RESUME};
use bic::process::sweep::read_conditions;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const HEADER: &str =
    "name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact,settle_steps_per_contact,seed\n";
/// Three tiny rows (two vibration cycles, under a second each) and a longer one (`long`,
/// a few seconds) to interrupt.
const ROWS: &str = "t0,test,5,20,,0.1,0.05,,,1\nlong,test,5,100,,0.6,0.3,,,1\nt2,test,5,20,,0.1,0.05,,,2\nt3,test,7,10,,0.1,0.05,,,1\n";

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_bic")
}

fn write_conditions(dir: &Path, name: &str, rows: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("# test rows\n{HEADER}{rows}")).unwrap();
    p
}

fn bic(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir`, relative path -> bytes.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) {
        let mut entries: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().display().to_string();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out
}

fn hertz() -> Protocol {
    Protocol::new(LawConfig::new(LawKind::Hertz))
}

/// A row is picked by position (0-based), inclusive range, list, id or name; an unknown
/// row is a clear error naming the allowed range.
#[test]
fn rows_are_addressed_by_position_range_id_and_name() {
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let plan = SweepPlan::load(&c, &hertz(), &dir.path().join("out")).unwrap();
    assert_eq!(plan.select("3").unwrap(), vec![3]);
    assert_eq!(plan.select("0..3").unwrap(), vec![0, 1, 2, 3]);
    assert_eq!(plan.select("1-2").unwrap(), vec![1, 2]);
    assert_eq!(plan.select("0..=1").unwrap(), vec![0, 1]);
    assert_eq!(plan.select("3,1,3").unwrap(), vec![3, 1]);
    assert_eq!(plan.select("long").unwrap(), vec![1]);
    assert_eq!(plan.select(&plan.ids[2].clone()).unwrap(), vec![2]);
    for (spec, want) in [
        ("4", "no row 4"),
        ("2..9", "no row 9"),
        ("3..1", "runs backwards"),
        ("nope", "unknown row \"nope\""),
        ("1,,2", "empty item"),
    ] {
        let e = plan.select(spec).unwrap_err().to_string();
        assert!(e.contains(want), "{spec}: {e}");
        assert!(
            e.contains("has 4 rows") && e.contains("0..3"),
            "{spec}: {e}"
        );
    }
    // The same through the command line and SLURM_ARRAY_TASK_ID.
    let out = dir.path().join("out");
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "7"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--rows = 7: rows: no row 7"),
        "{}",
        stderr(&o)
    );
    let o = Command::new(bin())
        .args(["sweep", s(&c), "--out", s(&out)])
        .env("SLURM_ARRAY_TASK_ID", "12")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("SLURM_ARRAY_TASK_ID = 12: rows: no row 12"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"));
}

/// A row's id comes from its parameters and the sweep's settings: the same after the
/// file is reordered or the row renamed, another for another seed or vibration time.
#[test]
fn row_ids_follow_parameters_not_position_or_name() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_conditions(dir.path(), "a.csv", ROWS);
    let lines: Vec<&str> = ROWS.lines().collect();
    let b = write_conditions(
        dir.path(),
        "b.csv",
        &format!("{}\n{}\n{}\n{}\n", lines[3], lines[2], lines[0], lines[1]),
    );
    let ra = read_conditions(&a).unwrap();
    let rb = read_conditions(&b).unwrap();
    let p = hertz();
    let id = |r: &bic::process::sweep::ConditionRow| row_id(r, &p);
    assert_eq!(id(&ra[0]), id(&rb[2]));
    assert_eq!(id(&ra[1]), id(&rb[3]));
    assert_eq!(id(&ra[3]), id(&rb[0]));
    assert_eq!(id(&ra[0]).len(), 16);
    let mut renamed = ra[0].clone();
    renamed.name = "other".to_string();
    renamed.series = "x".to_string();
    assert_eq!(id(&renamed), id(&ra[0]));
    let mut seed = ra[0].clone();
    seed.seed = Some(7);
    assert_ne!(id(&seed), id(&ra[0]));
    // Rows t0 and t2 differ in the seed only.
    assert_ne!(id(&ra[0]), id(&ra[2]));
    let mut longer = p.clone();
    longer.window_s = 0.4;
    let mut no_override = ra[0].clone();
    no_override.window_s = None;
    assert_ne!(row_id(&no_override, &longer), row_id(&no_override, &p));
    // Two rows of one name, or of the same parameters, are refused.
    let d = write_conditions(
        dir.path(),
        "d.csv",
        &format!("{}\n{}\n", lines[0], lines[0]),
    );
    let e = SweepPlan::load(&d, &p, dir.path()).unwrap_err().to_string();
    assert!(e.contains("both named \"t0\""), "{e}");
    let same = lines[0].replacen("t0", "t0b", 1);
    let d = write_conditions(dir.path(), "e.csv", &format!("{}\n{same}\n", lines[0]));
    let e = SweepPlan::load(&d, &p, dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("same parameters") && e.contains("duplicated"),
        "{e}"
    );
}

/// `--rows` runs only those rows; each runs in `.partial/<name>/` and appears as a whole
/// `<name>/` folder with its row.json; sweep.json records the file's hash and the ids; a
/// rerun skips complete rows and changes no byte.
#[test]
fn selected_rows_run_and_appear_whole() {
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let out = dir.path().join("out");
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "0,3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let law = out.join("hertz");
    for name in ["t0", "t3"] {
        for f in [
            "summary.json",
            "row.json",
            "impacts_top.csv",
            "snapshots.csv",
        ] {
            assert!(law.join(name).join(f).exists(), "{name}/{f}");
        }
        assert!(
            !law.join(".partial").join(name).exists(),
            "{name} left in .partial"
        );
        assert!(!law.join(name).join("checkpoint.bin").exists());
    }
    assert!(!law.join("long").exists() && !law.join("t2").exists());
    let plan = SweepPlan::load(&c, &hertz(), &out).unwrap();
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(law.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(m["conditions_sha256"], plan.sha256.as_str());
    assert_eq!(m["rows"][1]["id"], plan.ids[1].as_str());
    assert_eq!(m["rows"][1]["name"], "long");
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(law.join("t3/row.json")).unwrap()).unwrap();
    assert_eq!(r["id"], plan.ids[3].as_str());
    assert_eq!(r["index"], 3);
    let before = tree(&law);
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "t0,t3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("[t0] already complete, skipped"),
        "{}",
        stderr(&o)
    );
    assert_eq!(tree(&law), before);
    // Status: two complete, two pending.
    let o = bic(&["sweep", "status", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("2 complete, 0 running, 0 interrupted, 0 failed, 0 conflict, 2 pending"),
        "{text}"
    );
    assert!(
        text.lines()
            .any(|l| l.contains(&plan.ids[1]) && l.contains("long") && l.ends_with("pending")),
        "{text}"
    );
}

/// Run `bic sweep` on the rows `rows`, sending `signal` once stderr shows that row `long`
/// is running; returns (exit status, stderr).
fn run_and_signal(c: &Path, out: &Path, signal: &str) -> (Option<i32>, String) {
    let mut child = Command::new(bin())
        .args(["sweep", s(c), "--out", s(out), "--rows", "long"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    let mut err = String::new();
    let mut sent = false;
    for line in BufReader::new(child.stderr.take().unwrap()).lines() {
        let line = line.unwrap();
        if !sent && line.contains("[long] running") {
            std::thread::sleep(std::time::Duration::from_millis(400));
            let k = Command::new("kill").args([signal, &pid]).status().unwrap();
            assert!(k.success());
            sent = true;
        }
        err.push_str(&line);
        err.push('\n');
    }
    (child.wait().unwrap().code(), err)
}

/// SIGUSR1 and SIGTERM checkpoint the running row and exit 75 (resume me); the row stays
/// in `.partial/` with its checkpoint, `bic sweep status` says interrupted; the resumed
/// row ends with the same bytes as an uninterrupted sweep (merged without wall times).
#[test]
fn signals_checkpoint_exit_75_and_resume_to_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let out = dir.path().join("out");
    let law = out.join("hertz");
    let (code, err) = run_and_signal(&c, &out, "-USR1");
    assert_eq!(code, Some(EXIT_RESUME), "{err}");
    assert!(err.contains("SIGUSR1: writing checkpoint"), "{err}");
    assert!(err.contains("[long] interrupted at"), "{err}");
    assert!(law.join(".partial/long/checkpoint.bin").exists());
    assert!(
        !law.join("long").exists(),
        "an interrupted row must not appear complete"
    );
    let o = bic(&["sweep", "status", s(&out)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.lines()
            .any(|l| l.contains("long") && l.contains("interrupted:")),
        "{text}"
    );
    let (code, err) = run_and_signal(&c, &out, "-TERM");
    assert_eq!(code, Some(EXIT_RESUME), "{err}");
    assert!(
        err.contains("resuming from checkpoint") && err.contains("SIGTERM"),
        "{err}"
    );
    let o = bic(&["sweep", s(&c), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("[long] resuming from checkpoint"),
        "{}",
        stderr(&o)
    );
    assert!(!law.join(".partial/long").exists());
    // The same rows without interruption.
    let out2 = dir.path().join("out2");
    let o = bic(&["sweep", s(&c), "--out", s(&out2)]);
    assert!(o.status.success(), "{}", stderr(&o));
    for o in [&out, &out2] {
        let m = bic(&["sweep", "merge", s(o)]);
        assert!(m.status.success(), "{}", stderr(&m));
    }
    let law2 = out2.join("hertz");
    for f in ["merged.csv", "merged_summaries.json"] {
        assert_eq!(
            std::fs::read(law.join(f)).unwrap(),
            std::fs::read(law2.join(f)).unwrap(),
            "{f}"
        );
    }
    for name in ["t0", "long", "t2", "t3"] {
        let (a, b) = (tree(&law.join(name)), tree(&law2.join(name)));
        assert_eq!(a.len(), b.len());
        for ((fa, ba), (fb, bb)) in a.iter().zip(&b) {
            assert_eq!(fa, fb);
            if fa != "summary.json" {
                assert!(ba == bb, "{name}/{fa} differs");
            }
        }
    }
    // The wall-clock fields are what the merged summaries leave out, and only those.
    let merged: serde_json::Value =
        serde_json::from_slice(&std::fs::read(law.join("merged_summaries.json")).unwrap()).unwrap();
    let run = &merged["rows"][1]["summary"]["run"];
    assert!(run.get("wall_time_s").is_none() && run.get("stage_wall_s").is_none());
    assert!(run["steps"].as_u64().unwrap() > 0 && run["seed"] == 1);
    let csv = std::fs::read_to_string(law.join("merged.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.starts_with("index,id,name,series,"));
    assert!(!csv.lines().next().unwrap().contains("wall_time_s"));
}

/// A conditions file edited after the sweep was set up (submitted) is refused, and so is a
/// wrong --conditions-sha256; nothing computed changes.
#[test]
fn changed_conditions_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let out = dir.path().join("out");
    let o = bic(&[
        "sweep",
        "slurm",
        s(&c),
        "--out",
        s(&out),
        "--time",
        "00:10:00",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let law = out.join("hertz");
    let before = tree(&law);
    write_conditions(
        dir.path(),
        "c.csv",
        &ROWS.replace("t2,test,5,20", "t2,test,5,24"),
    );
    for args in [
        vec!["sweep", s(&c), "--out", s(&out), "--rows", "0"],
        vec!["sweep", s(&c), "--out", s(&out)],
        vec!["sweep", "slurm", s(&c), "--out", s(&out)],
    ] {
        let o = bic(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("the conditions file changed since this sweep was set up"),
            "{}",
            stderr(&o)
        );
    }
    assert_eq!(tree(&law), before);
    let o = bic(&[
        "sweep",
        s(&c),
        "--out",
        s(&dir.path().join("new")),
        "--conditions-sha256",
        "0123abcd",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("changed since submission") && stderr(&o).contains("0123abcd"),
        "{}",
        stderr(&o)
    );
    // Other settings into the same folder are refused as well, naming the setting.
    write_conditions(dir.path(), "c.csv", ROWS);
    let o = bic(&[
        "sweep",
        s(&c),
        "--out",
        s(&out),
        "--rows",
        "0",
        "--seed",
        "5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("other settings (seed: 1 vs 5)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(tree(&law), before);
}

/// A row folder holding another row (copied in, or left by other settings) is refused
/// with the ids and what differs, and nothing in it changes.
#[test]
fn run_folder_of_another_row_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let out = dir.path().join("out");
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let law = out.join("hertz");
    // t0's results where t2's belong.
    std::fs::create_dir_all(law.join("t2")).unwrap();
    for (f, b) in tree(&law.join("t0")) {
        std::fs::write(law.join("t2").join(f), b).unwrap();
    }
    let before = tree(&law);
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "2"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("this run folder belongs to another row"), "{e}");
    assert!(e.contains("seed: 1 vs 2"), "{e}");
    assert_eq!(tree(&law), before);
    // A folder of unknown content is not touched either.
    std::fs::create_dir_all(law.join("t3")).unwrap();
    std::fs::write(law.join("t3/notes.txt"), "mine").unwrap();
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "t3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is not a run folder"), "{}", stderr(&o));
    assert_eq!(std::fs::read(law.join("t3/notes.txt")).unwrap(), b"mine");
}

/// `bic sweep merge` catches rows missing, failed, duplicated, run by another version or
/// under other settings, and folders of different conditions files; it writes nothing
/// then, and the error names every row.
#[test]
fn merge_catches_missing_failed_duplicated_and_mixed_rows() {
    let dir = tempfile::tempdir().unwrap();
    // Row `big` cannot run: 400 balls of 5 mm do not leave room to move.
    let rows = "t0,test,5,20,,0.1,0.05,,,1\nbig,test,5,400,,0.1,0.05,,,1\nt2,test,5,20,,0.1,0.05,,,2\nt3,test,7,10,,0.1,0.05,,,1\n";
    let c = write_conditions(dir.path(), "c.csv", rows);
    let out = dir.path().join("out");
    let o = bic(&["sweep", s(&c), "--out", s(&out), "--rows", "0..2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let law = out.join("hertz");
    assert!(law.join(".partial/big/failed.json").exists());
    let o = bic(&["sweep", "merge", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("row 1 \"big\"") && e.contains("failed") && e.contains("balls"),
        "{e}"
    );
    assert!(e.contains("row 3 \"t3\"") && e.contains("missing"), "{e}");
    assert!(
        e.contains("2 problem(s)") && e.contains("nothing written"),
        "{e}"
    );
    assert!(!law.join("merged.csv").exists());
    let o = bic(&["sweep", "status", s(&out)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("2 complete, 0 running, 0 interrupted, 1 failed, 0 conflict, 1 pending"),
        "{text}"
    );

    // A good sweep of three rows, then broken copies of it.
    let c = write_conditions(
        dir.path(),
        "g.csv",
        &ROWS.replace("long,test,5,100,,0.6,0.3", "t1,test,5,30,,0.1,0.05"),
    );
    let good = dir.path().join("good");
    let o = bic(&["sweep", s(&c), "--out", s(&good)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bic(&["sweep", "merge", s(&good)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = good.join("hertz");
    // Duplicated: a second folder of the same sweep holding t2 again.
    let dup = dir.path().join("dup/hertz");
    std::fs::create_dir_all(dup.join("t2")).unwrap();
    std::fs::copy(g.join("sweep.json"), dup.join("sweep.json")).unwrap();
    for (f, b) in tree(&g.join("t2")) {
        std::fs::write(dup.join("t2").join(f), b).unwrap();
    }
    let o = bic(&[
        "sweep",
        "merge",
        s(&good),
        s(&dir.path().join("dup")),
        "--to",
        s(dir.path()),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("row 2 \"t2\"")
            && stderr(&o).contains("duplicated: complete in 2 folders"),
        "{}",
        stderr(&o)
    );
    // Mixed versions: a row run by another bic.
    let rj = g.join("t3/row.json");
    let orig = std::fs::read_to_string(&rj).unwrap();
    std::fs::write(
        &rj,
        orig.replace("\"bic_version\": \"0.1.0\"", "\"bic_version\": \"0.0.9\""),
    )
    .unwrap();
    let o = bic(&["sweep", "merge", s(&good)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("mixed versions") && stderr(&o).contains("bic 0.0.9"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&rj, &orig).unwrap();
    // Mixed settings: the same file swept with another substrate map into another folder.
    let other = dir.path().join("other");
    let o = bic(&[
        "sweep",
        s(&c),
        "--out",
        s(&other),
        "--rows",
        "0",
        "--map-rings",
        "4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bic(&["sweep", "merge", s(&good), s(&other)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("mixed settings") && stderr(&o).contains("map.rings: 5 vs 4"),
        "{}",
        stderr(&o)
    );
    // A row folder run with other settings copied in.
    let t0 = g.join("t0");
    let keep = tree(&t0);
    std::fs::remove_dir_all(&t0).unwrap();
    std::fs::create_dir_all(&t0).unwrap();
    for (f, b) in tree(&other.join("hertz/t0")) {
        std::fs::write(t0.join(f), b).unwrap();
    }
    let o = bic(&["sweep", "merge", s(&good)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("row 0 \"t0\"") && stderr(&o).contains("mixed settings"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&t0).unwrap();
    std::fs::create_dir_all(&t0).unwrap();
    for (f, b) in keep {
        std::fs::write(t0.join(f), b).unwrap();
    }
    // Different conditions files.
    let o = bic(&["sweep", "merge", s(&good), s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("different conditions files"),
        "{}",
        stderr(&o)
    );
    // Sound again: merges.
    let o = bic(&["sweep", "merge", s(&good)]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Not a sweep folder.
    let o = bic(&["sweep", "merge", s(dir.path())]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("several laws") || stderr(&o).contains("no sweep.json"),
        "{}",
        stderr(&o)
    );
}

/// `bic sweep slurm` writes an sbatch script with the array, the checkpoint signal, the
/// requeue and the cost model; run by bash with stand-ins for srun and scontrol, a task
/// runs the row of SLURM_ARRAY_TASK_ID, and a task interrupted by SIGUSR1 requeues itself.
/// Bad options are clear errors naming the option.
#[test]
fn slurm_script_runs_the_array_row_and_requeues_on_75() {
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let out = dir.path().join("out");
    let o = bic(&[
        "sweep",
        "slurm",
        s(&c),
        "--out",
        s(&out),
        "--partition",
        "short",
        "--cpus-per-task",
        "2",
        "--max-parallel",
        "3",
        "--vibration-time",
        "0.8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("sbatch ") && printed.contains("core-hours"),
        "{printed}"
    );
    let script = out.join("hertz/sweep.sbatch");
    let text = std::fs::read_to_string(&script).unwrap();
    for want in [
        "#SBATCH --array=0-3%3",
        "#SBATCH --signal=USR1@120",
        "#SBATCH --requeue",
        "#SBATCH --partition=short",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --time=00:10:00",
        "scontrol requeue",
        "--time=0.8",
        "--conditions-sha256",
    ] {
        assert!(text.contains(want), "{want}\n{text}");
    }
    // The cost model's line for row `long`: 100 balls.
    assert!(
        text.lines()
            .any(|l| l.starts_with("#   1") && l.contains("long") && l.contains(" 100 ")),
        "{text}"
    );
    assert!(out.join("hertz/logs").is_dir());
    // Stand-ins: srun runs its command (interrupting it with SIGUSR1 when asked), scontrol
    // records its arguments.
    let fake = dir.path().join("bin");
    std::fs::create_dir_all(&fake).unwrap();
    let log = dir.path().join("scontrol.log");
    std::fs::write(
        fake.join("srun"),
        "#!/bin/bash\nwhile [ \"${1#--}\" != \"$1\" ]; do shift; done\n\"$@\" &\np=$!\nif [ -n \"${SIGNAL_AFTER:-}\" ]; then sleep \"$SIGNAL_AFTER\"; kill -USR1 $p; fi\nwait $p\n",
    )
    .unwrap();
    std::fs::write(
        fake.join("scontrol"),
        format!("#!/bin/bash\necho \"$@\" >> {}\n", s(&log)),
    )
    .unwrap();
    for f in ["srun", "scontrol"] {
        Command::new("chmod")
            .args(["+x", s(&fake.join(f))])
            .status()
            .unwrap();
    }
    let path = format!("{}:{}", s(&fake), std::env::var("PATH").unwrap());
    let task = |k: &str, signal_after: Option<&str>| {
        let mut cmd = Command::new("bash");
        cmd.arg(&script)
            .env("PATH", &path)
            .env("SLURM_ARRAY_TASK_ID", k)
            .env("SLURM_JOB_ID", "4242")
            .env("SLURM_CPUS_PER_TASK", "2");
        if let Some(t) = signal_after {
            cmd.env("SIGNAL_AFTER", t);
        }
        cmd.output().unwrap()
    };
    let o = task("2", None);
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(o.status.success(), "{all}");
    assert!(all.contains("rows 2 (SLURM_ARRAY_TASK_ID): 2 t2"), "{all}");
    assert!(out.join("hertz/t2/summary.json").exists());
    assert!(!out.join("hertz/t0").exists());
    assert!(!log.exists(), "no requeue for a complete row");
    // Row 1 runs a few seconds: SIGUSR1 after 1.5 s.
    let o = task("1", Some("1.5"));
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(o.status.success(), "{all}");
    assert!(all.contains("bic exited with status 75"), "{all}");
    assert_eq!(std::fs::read_to_string(&log).unwrap(), "requeue 4242\n");
    assert!(out.join("hertz/.partial/long/checkpoint.bin").exists());
    let o = task("1", None);
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(
        o.status.success() && all.contains("resuming from checkpoint"),
        "{all}"
    );
    assert!(out.join("hertz/long/summary.json").exists());

    for (args, want) in [
        (
            vec!["--time", "1:00"],
            "--time = \"1:00\": give HH:MM:SS or D-HH:MM:SS",
        ),
        (vec!["--time", "00:01:00"], "at least 00:04:00"),
        (vec!["--time", "00:61:00"], "--time = \"00:61:00\""),
        (vec!["--cpus-per-task", "0"], "--cpus-per-task = 0"),
        (vec!["--max-parallel", "0"], "--max-parallel = 0"),
        (vec!["--partition", "a b"], "--partition = \"a b\""),
        (vec!["--rate", "0"], "--rate = 0"),
    ] {
        let mut a = vec!["sweep", "slurm", s(&c), "--out"];
        let o2 = dir.path().join("o2");
        a.push(s(&o2));
        a.extend(args.iter().copied());
        let o = bic(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    let spaced = dir.path().join("with space");
    let o = bic(&["sweep", "slurm", s(&c), "--out", s(&spaced)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("white space"), "{}", stderr(&o));
    assert!(!spaced.exists(), "nothing recorded for refused options");
    // An infeasible row is refused before anything is submitted.
    let bad = write_conditions(dir.path(), "bad.csv", "big,test,5,400,,0.1,0.05,,,1\n");
    let o3 = dir.path().join("o3");
    let o = bic(&["sweep", "slurm", s(&bad), "--out", s(&o3)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("row 0: big: infeasible balls"),
        "{}",
        stderr(&o)
    );
    assert!(!o3.join("hertz/sweep.sbatch").exists());
}

/// The cost model: particle-steps of a row from its steps and ball count, the time limit
/// from the longest row, the Slurm time format.
#[test]
fn cost_model_and_time_limits() {
    use bic::process::slurm::{format_time, parse_time, row_costs, speedup, suggested_time_s};
    let dir = tempfile::tempdir().unwrap();
    let c = write_conditions(dir.path(), "c.csv", ROWS);
    let plan = SweepPlan::load(&c, &hertz(), dir.path()).unwrap();
    let costs = row_costs(&plan, 1e7, 1).unwrap();
    let long = &costs[1];
    assert_eq!(long.balls, 100);
    let steps = 0.4 / long.settle_dt_s + 0.6 / long.vibration_dt_s;
    assert!((long.particle_steps - 100.0 * steps).abs() < 1e-6 * long.particle_steps);
    assert!((long.core_hours - long.particle_steps / 1e7 / 3600.0).abs() < 1e-12);
    assert_eq!(long.wall_hours, long.core_hours);
    assert_eq!(speedup(8, 100), 1.0);
    assert!((speedup(2, 15921) - 1.8).abs() < 1e-12);
    assert!((speedup(64, 4000) - 4000.0 / 1024.0).abs() < 1e-12);
    assert_eq!(suggested_time_s(0.0), 600);
    assert_eq!(suggested_time_s(1.0), 3600 * 3 / 2 + 300);
    assert_eq!(parse_time("1-02:03:04").unwrap(), 93784);
    assert_eq!(format_time(93784), "1-02:03:04");
    assert_eq!(format_time(parse_time("04:00:00").unwrap()), "04:00:00");
    assert!(parse_time("4h").is_err() && parse_time("00:00:60").is_err());
}
