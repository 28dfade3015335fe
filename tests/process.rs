//! Process simulation: protocol reaches rest, vibration gives impacts at the 0.05 s period,
//! checkpoint/resume equals an uninterrupted run, summary schema, CLI errors.

use bic::dem::{LawConfig, LawKind, Vec3};
use bic::process::condition::{Amount, Condition};
use bic::process::protocol::{Checkpoint, Phase, ProcessRun, Protocol};
use std::sync::atomic::AtomicBool;

fn small_run(balls: usize, vib_s: f64) -> ProcessRun {
    let c = Condition::paper(0.005, Amount::Balls(balls)).unwrap();
    let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
    p.vibration_s = vib_s;
    p.window_s = vib_s / 2.0;
    ProcessRun::new(c, p).unwrap()
}

fn finish(run: &mut ProcessRun) {
    let stop = AtomicBool::new(false);
    while !run.is_done() {
        run.advance(100_000, &stop).unwrap();
    }
}

/// Settling ends on the kinetic-energy criterion (before the 1 s cap) with the balls at rest
/// on the floor; then 4 cycles of vibration give top and bottom impacts locked to the
/// 20 Hz period (0.05 s): the impact phases cluster (mean resultant length > 0.7) and every
/// cycle has top impacts.
#[test]
fn settles_then_impacts_at_vibration_period() {
    let mut run = small_run(20, 0.2);
    let stop = AtomicBool::new(false);
    while run.phase == Phase::Settle {
        run.advance(1000, &stop).unwrap();
    }
    let p = run.world.particles();
    let mean_speed = (p.kinetic_energy() * 2.0 / p.mass.iter().sum::<f64>()).sqrt();
    assert!(
        run.settle_end_s < 0.99,
        "settle hit the cap: {}",
        run.settle_end_s
    );
    assert!(mean_speed < 1.5e-3, "not at rest: {mean_speed} m/s");
    assert!(
        p.pos.iter().all(|x| x.z < 0.02),
        "packing should lie in the lower half"
    );
    finish(&mut run);
    let t0 = run.settle_end_s;
    for rec in [&run.recorder.top, &run.recorder.bottom] {
        let onsets: Vec<f64> = rec.impacts.iter().map(|i| i.onset_s - t0).collect();
        assert!(
            onsets.len() > 20,
            "{:?}: {} impacts",
            rec.role,
            onsets.len()
        );
        let (mut c, mut s) = (0.0, 0.0);
        for t in &onsets {
            let ph = 2.0 * std::f64::consts::PI * t / 0.05;
            c += ph.cos();
            s += ph.sin();
        }
        let r = (c * c + s * s).sqrt() / onsets.len() as f64;
        println!(
            "{:?}: {} impacts, phase concentration {r:.3}",
            rec.role,
            onsets.len()
        );
        assert!(r > 0.7, "{:?}: impacts not periodic (R = {r})", rec.role);
    }
    let top: Vec<f64> = run
        .recorder
        .top
        .impacts
        .iter()
        .map(|i| i.onset_s - t0)
        .collect();
    for k in 0..4 {
        let (a, b) = (k as f64 * 0.05, (k + 1) as f64 * 0.05);
        assert!(
            top.iter().any(|&t| t >= a && t < b),
            "no top impact in cycle {k}"
        );
    }
    assert_eq!(run.recorder.snapshots.len(), 8);
}

fn summary_json(run: &ProcessRun) -> serde_json::Value {
    let mut v = serde_json::to_value(run.summary()).unwrap();
    let r = v["run"].as_object_mut().unwrap();
    r.remove("wall_time_s");
    r.remove("particle_steps_per_s");
    r.remove("stage_wall_s");
    v
}

/// Interrupting (checkpoint to bytes, restore) and resuming gives the same summary as an
/// uninterrupted run: before the first step, in the settle and in the vibration phase.
#[test]
fn checkpoint_resume_equals_uninterrupted() {
    let mut a = small_run(12, 0.08);
    finish(&mut a);
    // Cut 0: a checkpoint of a run never stepped (its forces not yet computed).
    for cut in [0u64, 300_000, 1_900_000] {
        let mut b = small_run(12, 0.08);
        let stop = AtomicBool::new(false);
        b.advance(cut, &stop).unwrap();
        let bytes = bincode::serialize(&b.checkpoint()).unwrap();
        drop(b);
        let c: Checkpoint = bincode::deserialize(&bytes).unwrap();
        let mut b = ProcessRun::from_checkpoint(c).unwrap();
        finish(&mut b);
        assert_eq!(summary_json(&a), summary_json(&b), "cut at {cut}");
        assert_eq!(a.recorder, b.recorder);
    }
}

/// A checkpoint trimmed of the impacts before the statistics window (`bic trim`, cut
/// mid-vibration, one cycle before the window opens) resumes to the same summary as an
/// uninterrupted run, and to the same recorder but those impacts; the file is smaller.
#[test]
fn trimmed_checkpoint_resumes_to_the_same_summary() {
    use bic::process::sweep::{read_checkpoint, trim_checkpoint, write_checkpoint};
    let mut a = small_run(12, 0.16);
    finish(&mut a);
    let mut b = small_run(12, 0.16);
    let stop = AtomicBool::new(false);
    while b.phase == Phase::Settle {
        b.advance(10_000, &stop).unwrap();
    }
    // 0.06 s of the 0.16 s vibration: the window opens at 0.08 s.
    b.advance((0.06 / b.world.config().dt_s) as u64, &stop)
        .unwrap();
    assert!(b.world.time_s() < b.window_start_s());
    let dir = tempfile::tempdir().unwrap();
    write_checkpoint(&b, dir.path()).unwrap();
    let t = trim_checkpoint(dir.path()).unwrap();
    assert!(t.impacts_dropped > 0, "{t:?}");
    assert!(t.bytes_after < t.bytes_before, "{t:?}");
    // Trimming again finds nothing more to drop.
    assert_eq!(trim_checkpoint(dir.path()).unwrap().impacts_dropped, 0);
    let mut b = read_checkpoint(dir.path()).unwrap();
    finish(&mut b);
    assert_eq!(summary_json(&a), summary_json(&b));
    let (t0, mut dropped) = (a.window_start_s(), 0);
    for (ra, rb) in [
        (&a.recorder.top, &b.recorder.top),
        (&a.recorder.bottom, &b.recorder.bottom),
    ] {
        // The impacts recorded after the cut stay, those of the window among them.
        let window = |r: &bic::process::record::WallRecorder| -> Vec<_> {
            r.impacts
                .iter()
                .filter(|i| i.onset_s >= t0)
                .cloned()
                .collect()
        };
        assert_eq!(window(ra), window(rb));
        assert_eq!(ra.samples, rb.samples);
        dropped += ra.impacts.len() - rb.impacts.len();
    }
    assert_eq!(dropped, t.impacts_dropped);
}

/// The same on a yielding substrate: the contacts' largest overlaps, the recorder's
/// plastic fields and the substrate travel through the checkpoint (cut mid-vibration).
#[test]
fn checkpoint_resume_with_a_yielding_substrate() {
    use bic::dem::material::{Substrate, SubstrateKind};
    let run = || {
        let c = Condition::paper(0.005, Amount::Balls(12)).unwrap();
        let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
        p.vibration_s = 0.08;
        p.window_s = 0.04;
        p.substrate = Some(Substrate::preset(SubstrateKind::TiCp2));
        ProcessRun::new(c, p).unwrap()
    };
    let mut a = run();
    finish(&mut a);
    assert!(a.summary().top.plastic.unwrap().impacts_above_yield > 0);
    let mut b = run();
    let stop = AtomicBool::new(false);
    while b.phase == Phase::Settle {
        b.advance(10_000, &stop).unwrap();
    }
    b.advance(60_000, &stop).unwrap();
    assert!(matches!(b.phase, Phase::Vibrate { .. }));
    assert!(
        b.world.walls_state().dmax.iter().any(|&d| d > 0.0) || b.recorder.top.impacts.len() > 2
    );
    let bytes = bincode::serialize(&b.checkpoint()).unwrap();
    let c: Checkpoint = bincode::deserialize(&bytes).unwrap();
    let mut b = ProcessRun::from_checkpoint(c).unwrap();
    finish(&mut b);
    assert_eq!(summary_json(&a), summary_json(&b));
    assert_eq!(a.recorder, b.recorder);
}

/// A coarser settling step (`settle_steps_per_contact`): the packing still comes to rest
/// on the KE criterion in the lower half, the vibration then runs at the vibration step
/// (summary `dt_s`), the settling step is reported and is larger by the contact-duration
/// ratio; a resumed run in the coarse settling phase equals the uninterrupted one; too few
/// steps for stability is refused with the field's name.
#[test]
fn coarse_settling_step() {
    let mk = |n: Option<f64>| {
        let c = Condition::paper(0.005, Amount::Balls(20)).unwrap();
        let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
        p.vibration_s = 0.06;
        p.window_s = 0.03;
        p.settle_steps_per_contact = n;
        ProcessRun::new(c, p)
    };
    let fine = mk(None).unwrap();
    let mut a = mk(Some(10.0)).unwrap();
    let vib_dt = fine.world.config().dt_s;
    assert_eq!(a.settle_dt_s, a.world.config().dt_s);
    // spc -> 10 steps, and the free-fall speed (~0.9 m/s) instead of 10.9 m/s lengthens the
    // Hertz contact by (10.9 / 0.9)^(1/5) ~ 1.65 (within 20 %).
    let ratio = a.settle_dt_s / vib_dt;
    let expect = a.protocol.steps_per_contact / 10.0 * 1.65;
    assert!(
        (ratio / expect - 1.0).abs() < 0.2,
        "settle/vibration step {ratio}, expected ~{expect}"
    );
    let stop = AtomicBool::new(false);
    while a.phase == Phase::Settle {
        a.advance(1000, &stop).unwrap();
    }
    assert_eq!(a.world.config().dt_s, vib_dt);
    let p = a.world.particles();
    let mean_speed = (p.kinetic_energy() * 2.0 / p.mass.iter().sum::<f64>()).sqrt();
    assert!(a.settle_end_s < 0.99, "settle hit the cap");
    assert!(mean_speed < 1.5e-3, "not at rest: {mean_speed} m/s");
    assert!(p.pos.iter().all(|x| x.z < 0.02));
    finish(&mut a);
    let s = summary_json(&a);
    assert_eq!(s["run"]["dt_s"].as_f64().unwrap(), vib_dt);
    assert_eq!(s["run"]["settle_dt_s"].as_f64().unwrap(), a.settle_dt_s);
    assert!(a.recorder.top.impacts.len() > 5);
    // Resume from a checkpoint taken while settling at the coarse step.
    let mut b = mk(Some(10.0)).unwrap();
    b.advance(20_000, &stop).unwrap();
    assert_eq!(b.phase, Phase::Settle);
    let bytes = bincode::serialize(&b.checkpoint()).unwrap();
    let c: Checkpoint = bincode::deserialize(&bytes).unwrap();
    let mut b = ProcessRun::from_checkpoint(c).unwrap();
    finish(&mut b);
    assert_eq!(summary_json(&a), summary_json(&b));
    let e = mk(Some(2.0)).err().unwrap().to_string();
    assert!(e.contains("settle-steps-per-contact"), "{e}");
}

/// summary.json carries the keys that scripts rely on (shared/design.md).
#[test]
fn summary_schema() {
    let mut run = small_run(10, 0.06);
    finish(&mut run);
    let dir = tempfile::tempdir().unwrap();
    run.write_outputs(dir.path()).unwrap();
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    for k in [
        "d_mm",
        "balls",
        "mass_g",
        "ff",
        "ff_convention",
        "amplitude_m",
        "frequency_hz",
        "law",
        "area_definition",
    ] {
        assert!(!v["condition"][k].is_null(), "condition.{k}");
    }
    for k in [
        "dt_s",
        "steps",
        "simulated_s",
        "window_s",
        "wall_time_s",
        "particle_steps_per_s",
        "threads",
        "seed",
        "version",
    ] {
        assert!(!v["run"][k].is_null(), "run.{k}");
    }
    for k in [
        "impacts",
        "top_impacts_per_s",
        "ke_at_collision_rel_j_per_s",
        "ke_at_collision_lab_j_per_s",
    ] {
        assert!(!v["top"][k].is_null(), "top.{k}");
    }
    assert!(!v["bottom"]["bottom_impacts_per_s"].is_null());
    assert!(!v["ball_ball"]["impacts_per_s"].is_null());
    for q in ["mean", "p50", "p90", "p99", "max"] {
        assert!(v["top"]["stress_peak_mpa"][q].as_f64().unwrap().is_finite());
        assert!(v["top"]["stress_sample_mpa"][q]
            .as_f64()
            .unwrap()
            .is_finite());
    }
    for f in [
        "impacts_top.csv",
        "histogram_top.csv",
        "snapshots.csv",
        "impacts_bottom.csv",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let sub = &v["substrate"];
    for k in [
        "uniformity_cv",
        "uniformity_cv_rings",
        "radial_profile",
        "coverage_time_s",
    ] {
        assert!(!sub[k].is_null(), "substrate.{k}");
    }
    for k in ["k_impacts", "stress_threshold_mpa", "area_share"] {
        assert!(!sub["coverage_time_s"][k].is_null(), "coverage_time_s.{k}");
    }
    let csv = std::fs::read_to_string(dir.path().join("substrate_map.csv")).unwrap();
    assert!(csv.starts_with("r_inner_m,r_outer_m,theta_lo_rad,theta_hi_rad,area_m2,impacts_per_s,fast_impacts_per_s,stress_peak_mean_mpa,stress_peak_p90_mpa,stress_peak_max_mpa,energy_j_per_m2_per_s"));
    let head = std::fs::read_to_string(dir.path().join("impacts_top.csv")).unwrap();
    assert!(head
        .lines()
        .next()
        .unwrap()
        .ends_with(",x_m,y_m,contact_radius_m"));
    // Per-impact stress never below per-sample stress max, and both in MPa range.
    let top = &v["top"];
    assert!(top["stress_peak_mpa"]["max"].as_f64() >= top["stress_sample_mpa"]["p99"].as_f64());
}

/// Bad input on the command line: a clear error naming the field, exit code 2, no panic.
#[test]
fn cli_bad_input_errors() {
    let bin = env!("CARGO_BIN_EXE_bic");
    let cases: &[(&[&str], &str)] = &[
        (
            &["simulate", "--d", "5", "--ff", "19"],
            "did you mean --ff 0.19",
        ),
        (&["simulate", "--d", "5", "--ff", "0.9"], "at most"),
        (&["simulate", "--d", "45", "--ff", "0.19"], "--d: 45.000 mm"),
        (
            &["simulate", "--d=-1", "--balls", "3"],
            "--d: -1 mm; allowed",
        ),
        (
            &["simulate", "--d", "-1", "--balls", "3"],
            "--d: -1 mm; allowed",
        ),
        (&["simulate", "--d", "NaN", "--balls", "3"], "--d: NaN mm"),
        (
            &["simulate", "--d", "5", "--balls", "0"],
            "--balls: 0; allowed",
        ),
        (&["simulate", "--d", "5"], "one of --ff, --balls, --mass-g"),
        (
            &[
                "simulate", "--d", "5", "--balls", "10", "--time", "0.1", "--window", "0.5",
            ],
            "window",
        ),
        (
            &["simulate", "--d", "5", "--balls", "10", "--map-rings", "0"],
            "--map-rings",
        ),
        (
            &[
                "simulate",
                "--d",
                "5",
                "--balls",
                "10",
                "--coverage-share",
                "1.5",
            ],
            "--coverage-share",
        ),
        (
            &["simulate", "--d", "5", "--balls", "10", "--vtk-every", "0"],
            "--vtk-every",
        ),
        (&["impact", "--d", "5", "--v=-3"], "v = -3"),
        (
            &["impact", "--preset", "physical", "--law", "linear"],
            "--law is fixed by --preset physical",
        ),
        (
            &[
                "simulate",
                "--d",
                "5",
                "--balls",
                "10",
                "--preset",
                "paper",
                "--substrate",
                "ti6al4v",
            ],
            "--substrate is fixed by --preset paper",
        ),
        (&["impact", "--substrate", "steel"], "--substrate"),
        (
            &["impact", "--substrate", "ti-cp2", "--yield-stress-mpa", "0"],
            "yield stress must be > 0",
        ),
        (
            &[
                "impact",
                "--substrate",
                "ti6al4v",
                "--yield-pressure-mpa",
                "1e6",
            ],
            "yield-pressure = 1000000.0000 MPa must be below the ball–substrate E*",
        ),
        // A substrate's law is no ball law: refused by the parser, the ball laws listed.
        (
            &["impact", "--law", "thornton"],
            "invalid value 'thornton' for '--law <LAW>'\n  [possible values: linear, hertz",
        ),
        (
            &["simulate", "--d", "5", "--balls", "10", "--law", "thornton"],
            "invalid value 'thornton' for '--law <LAW>'",
        ),
        (
            &["impact", "--law", "linear", "--law-param", "kn=-1"],
            "kn = -1 N/m must be > 0",
        ),
        (
            &["impact", "--law", "hertz", "--law-param", "kn=1"],
            "the hertz law has no such parameter (its parameters: none)",
        ),
        // Issue 37: impossible settings and runaway runs, refused with the reason.
        (&["impact", "--v", "1e6"], "small-strain range"),
        (
            &["impact", "--substrate", "zro2", "--yield-stress-mpa", "100"],
            "--yield-stress-mpa: the zro2 substrate is elastic",
        ),
        (
            &[
                "simulate",
                "--d",
                "5",
                "--balls",
                "10",
                "--substrate",
                "zro2",
                "--yield-pressure-mpa",
                "300",
            ],
            "--yield-pressure-mpa: the zro2 substrate is elastic",
        ),
        (
            &[
                "simulate",
                "--d",
                "5",
                "--balls",
                "10",
                "--amplitude-mm",
                "0",
            ],
            "--amplitude-mm: 0 mm; allowed",
        ),
        (
            &["simulate", "--d", "5", "--balls", "10", "--time", "1e12"],
            "beyond the limit of 1e12 particle-steps",
        ),
        (
            &[
                "simulate",
                "--d",
                "5",
                "--balls",
                "10",
                "--young-gpa",
                "1e30",
            ],
            "--max-steps N",
        ),
        (
            &["simulate", "--d", "1e-6", "--balls", "100"],
            "--d: 0.000001 mm; allowed: d >= 0.001 mm",
        ),
        (
            &["simulate", "--d", "5", "--mass-g", "0"],
            "--mass-g: 0 g; allowed",
        ),
        (&["impact", "--d", "5", "--e", "1.5"], "restitution"),
    ];
    for (args, want) in cases {
        let out = std::process::Command::new(bin)
            .args(*args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// `bic status DIR` reads a run's checkpoint: phase, simulated time, steps; a folder
/// without one is a clear error (exit 2), a finished run says so.
#[test]
fn status_reports_checkpoint_progress() {
    let bin = env!("CARGO_BIN_EXE_bic");
    let dir = tempfile::tempdir().unwrap();
    let mut run = small_run(8, 0.1);
    let stop = AtomicBool::new(false);
    while run.phase == Phase::Settle {
        run.advance(20_000, &stop).unwrap();
    }
    run.advance(50_000, &stop).unwrap();
    bic::process::sweep::write_checkpoint(&run, dir.path()).unwrap();
    let out = std::process::Command::new(bin)
        .args(["status", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{msg}");
    assert!(msg.contains("8 balls of 5 mm, vibrating since"), "{msg}");
    assert!(
        msg.contains(&format!("{} steps", run.world.step_count())),
        "{msg}"
    );
    let empty = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(bin)
        .args(["status", empty.path().to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing to resume"), "{err}");
}

/// Stepping ahead (the default: each step takes the next one's kick and drift where only
/// the recorder looks in between) changes no result: the same summary and recorder as
/// plain steps on the parallel path, also when the run is cut into odd-sized advances
/// (the last step of each is never taken ahead).
#[test]
fn step_ahead_changes_no_result() {
    let run = |ahead: bool, cut: u64| {
        let mut r = small_run(20, 0.1);
        r.world.set_parallel_min_balls(0);
        r.step_ahead = ahead;
        let stop = AtomicBool::new(false);
        while !r.is_done() {
            r.advance(cut, &stop).unwrap();
            assert!(!r.world.is_ahead(), "an advance ended ahead");
        }
        r
    };
    let a = run(false, 100_000);
    assert!(
        !a.recorder.top.impacts.is_empty() && !a.recorder.bottom.impacts.is_empty(),
        "no impacts to compare"
    );
    for cut in [100_000, 777] {
        let b = run(true, cut);
        assert_eq!(summary_json(&a), summary_json(&b), "cut {cut}");
        assert_eq!(a.recorder, b.recorder, "cut {cut}");
    }
}

fn run_in(dir: &std::path::Path, bin: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(bin)
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

/// The binary alone predicts from any directory (the shipped models are built in), as
/// after `cargo install --path . --root R`; `--models DIR` overrides; the same condition
/// given as ff, count or mass gives the same prediction.
#[test]
fn installed_binary_predicts_from_any_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = tmp.path().join("root/bin/bic");
    std::fs::create_dir_all(bin.parent().unwrap()).unwrap();
    std::fs::copy(env!("CARGO_BIN_EXE_bic"), &bin).unwrap();
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let args = ["predict", "--d", "5", "--ff", "0.19", "--json"];
    let a = run_in(&elsewhere, &bin, &args);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let b = run_in(repo, &bin, &args);
    assert_eq!(a.stdout, b.stdout);
    let v: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    assert_eq!(v["condition"]["balls"], 127);
    assert_eq!(v["data_is_illustrative"], true);
    let n = run_in(
        &elsewhere,
        &bin,
        &["predict", "--d", "5", "--balls", "127", "--json"],
    );
    assert_eq!(n.stdout, a.stdout);
    let g = format!("{}", v["condition"]["mass_g"].as_f64().unwrap());
    let m = run_in(
        &elsewhere,
        &bin,
        &["predict", "--d", "5", "--mass-g", &g, "--json"],
    );
    assert_eq!(m.stdout, a.stdout);
    // --models DIR: the repository's files give the same answer; a folder without them
    // is a clear error naming the file.
    let models = repo.join("models");
    let o = run_in(
        &elsewhere,
        &bin,
        &[
            "predict",
            "--d",
            "5",
            "--ff",
            "0.19",
            "--json",
            "--models",
            models.to_str().unwrap(),
        ],
    );
    assert_eq!(o.stdout, a.stdout);
    let e = run_in(
        &elsewhere,
        &bin,
        &["predict", "--d", "5", "--ff", "0.19", "--models", "nowhere"],
    );
    let err = String::from_utf8_lossy(&e.stderr);
    assert_eq!(e.status.code(), Some(2), "{err}");
    assert!(
        err.contains("nowhere/adhesion.json") && err.contains("bic fit"),
        "{err}"
    );
}

/// Infeasible and unsimulated conditions are refused by predict and recommend with the
/// reason; recommend's human output carries the warnings.
#[test]
fn cli_predict_and_recommend_refusals() {
    let bin = std::path::PathBuf::from(env!("CARGO_BIN_EXE_bic"));
    let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let cases: &[(&[&str], &str)] = &[
        (&["predict", "--d", "25", "--balls", "2"], "mm"),
        (&["predict", "--d", "5", "--ff", "0.7"], "random packing"),
        (
            &["predict", "--d", "0.5", "--ff", "0.19"],
            "outside the simulated design",
        ),
        (&["predict", "--d", "5"], "one of --ff, --balls, --mass-g"),
        (
            &["predict", "--d", "5", "--ff", "0.19", "--balls", "3"],
            "cannot be used with",
        ),
        (&["simulate", "--d", "25", "--balls", "2"], "mm"),
        (&["recommend", "--sizes", "0"], "sizes"),
        (
            &["recommend", "--min-balls", "9", "--max-balls", "3"],
            "balls range",
        ),
    ];
    for (args, want) in cases {
        let out = run_in(here, &bin, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("NaN"),
            "{args:?}: {err}"
        );
    }
    let out = run_in(here, &bin, &["recommend", "--top", "3"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The top 3's warnings, each with the ranks it concerns.
    assert!(
        text.contains("warning (rank") && text.contains("ILLUSTRATIVE"),
        "{text}"
    );
    assert!(!text.contains("NaN"), "{text}");
}

fn map_rows(dir: &std::path::Path) -> Vec<std::collections::HashMap<String, f64>> {
    let mut rdr = csv::Reader::from_path(dir.join("substrate_map.csv")).unwrap();
    let hdr: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    rdr.records()
        .map(|r| {
            let r = r.unwrap();
            hdr.iter()
                .cloned()
                .zip(r.iter().map(|x| x.parse::<f64>().unwrap()))
                .collect()
        })
        .collect()
}

/// The substrate map adds up to the run's totals: impacts per second and the energy
/// delivered (chamber frame), bin by bin, equal the summary's top-wall figures.
#[test]
fn substrate_map_adds_up_to_the_run_totals() {
    let mut run = small_run(30, 0.1);
    finish(&mut run);
    let dir = tempfile::tempdir().unwrap();
    let s = run.write_outputs(dir.path()).unwrap();
    let rows = map_rows(dir.path());
    assert_eq!(rows.len(), 40);
    let per_s: f64 = rows.iter().map(|r| r["impacts_per_s"]).sum();
    let top = s.top.top_impacts_per_s.unwrap();
    assert!(top > 0.0);
    assert!((per_s - top).abs() <= 1e-9 * top, "{per_s} vs {top}");
    let fast: f64 = rows.iter().map(|r| r["fast_impacts_per_s"]).sum();
    assert!((fast - s.top.fast_impacts.impacts_per_s).abs() <= 1e-9 * fast.max(1.0));
    let e: f64 = rows
        .iter()
        .map(|r| r["energy_j_per_m2_per_s"] * r["area_m2"])
        .sum();
    let ke = s.top.ke_at_collision_rel_j_per_s;
    assert!((e - ke).abs() <= 1e-9 * ke, "{e} vs {ke}");
    let sub = s.substrate.as_ref().unwrap();
    assert_eq!(sub.map.impacts, s.top.impacts);
    // The contact points lie within reach of a ball centre (plus its wall overlap).
    assert!(sub.map.impact_radius_max_m <= 0.02 - 0.0025 + 1e-4);
}

/// A yielding substrate (CP Ti, Thornton's law): the summary's plastic block is valid
/// (fractions in [0, 1], the mean contact pressure capped at p_y, work and dents >= 0),
/// the map's plastic work adds up to the summary's, and the per-impact table has the
/// plastic columns; an elastic run has none of them.
#[test]
fn yielding_substrate_records_plastic_work() {
    use bic::dem::material::{Substrate, SubstrateKind};
    let c = Condition::paper(0.005, Amount::Balls(30)).unwrap();
    let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
    p.vibration_s = 0.1;
    p.window_s = 0.05;
    p.substrate = Some(Substrate::preset(SubstrateKind::TiCp2));
    let mut run = ProcessRun::new(c, p).unwrap();
    finish(&mut run);
    let dir = tempfile::tempdir().unwrap();
    let s = run.write_outputs(dir.path()).unwrap();
    let pl = s.top.plastic.as_ref().expect("plastic block");
    let sub = s.condition.substrate.as_ref().unwrap();
    assert_eq!(
        (sub.material.name(), sub.law.name()),
        ("ti-cp2", "thornton")
    );
    let py = sub.yield_pressure_pa.unwrap() * 1e-6;
    assert_eq!(pl.yield_pressure_mpa, py);
    assert!(s.top.impacts > 20 && pl.impacts_above_yield > 0);
    for f in [pl.fraction_above_yield, pl.fast_fraction_above_yield] {
        assert!((0.0..=1.0).contains(&f), "{f}");
    }
    let q = &pl.peak_mean_pressure_mpa;
    assert!(
        q.max <= py * (1.0 + 1e-9) && q.max > 0.5 * py,
        "{q:?} vs p_y {py}"
    );
    assert!(pl.plastic_work_j.p50 >= 0.0 && pl.plastic_depth_um.max > 0.0);
    let rows = map_rows(dir.path());
    let w: f64 = rows
        .iter()
        .map(|r| r["plastic_work_j_per_m2_per_s"] * r["area_m2"])
        .sum();
    assert!(
        (w - pl.plastic_work_j_per_s).abs() <= 1e-9 * pl.plastic_work_j_per_s,
        "{w} vs {}",
        pl.plastic_work_j_per_s
    );
    let head = std::fs::read_to_string(dir.path().join("impacts_top.csv")).unwrap();
    assert!(head
        .lines()
        .next()
        .unwrap()
        .ends_with("peak_mean_pressure_mpa,plastic_depth_m,plastic_work_j"));
    let bottom = std::fs::read_to_string(dir.path().join("impacts_bottom.csv")).unwrap();
    assert!(!bottom.contains("plastic_work_j"));
    // Elastic: no plastic block, no column.
    let mut run = small_run(10, 0.05);
    finish(&mut run);
    let dir = tempfile::tempdir().unwrap();
    let s = run.write_outputs(dir.path()).unwrap();
    assert!(s.top.plastic.is_none() && s.condition.substrate.is_none());
    assert!(!map_rows(dir.path())[0].contains_key("plastic_work_j_per_m2_per_s"));
}

/// One ball bouncing vertically (no friction, placed off the axis at rest) puts every top
/// impact into the one bin that holds its (x, y).
#[test]
fn single_ball_bouncing_hits_one_bin() {
    let mut c = Condition::paper(0.005, Amount::Balls(1)).unwrap();
    c.material.friction = 0.0;
    let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
    p.vibration_s = 0.2;
    p.window_s = 0.15;
    p.jitter = 0.0;
    let mut run = ProcessRun::new(c, p).unwrap();
    let (x, y) = (6.0e-3, -4.0e-3);
    let z = run.world.particles().pos[0].z;
    run.world.set_position(0, Vec3::new(x, y, z)).unwrap();
    finish(&mut run);
    let dir = tempfile::tempdir().unwrap();
    let s = run.write_outputs(dir.path()).unwrap();
    assert!(s.top.impacts >= 4, "{} top impacts", s.top.impacts);
    let (r, th) = ((x * x + y * y).sqrt(), y.atan2(x));
    let rows = map_rows(dir.path());
    for row in &rows {
        let inside = (row["r_inner_m"]..row["r_outer_m"]).contains(&r)
            && (row["theta_lo_rad"]..row["theta_hi_rad"]).contains(&th);
        if inside {
            assert_eq!(row["impacts"] as usize, s.top.impacts, "{row:?}");
        } else {
            assert_eq!(row["impacts"], 0.0, "{row:?}");
        }
    }
}

/// `--vtk` frames at the snapshot phases, read back with an independent reader (vtkio):
/// one point per ball at the snapshot's chamber-frame position plus the chamber's lab
/// displacement, and a substrate disc of one cell per map bin; the .pvd lists them all.
#[test]
fn vtk_frames_match_the_run_snapshots() {
    use vtkio::model::{DataSet, Piece};
    let mut run = small_run(12, 0.06);
    let dir = tempfile::tempdir().unwrap();
    let vdir = dir.path().join("vtk");
    run.vtk = Some(bic::process::protocol::VtkOutput {
        series: bic::process::vtk::VtkSeries::new(&vdir, "frames").unwrap(),
        at_snapshots: true,
        every_steps: None,
    });
    finish(&mut run);
    let snaps = &run.recorder.snapshots;
    assert!(snaps.len() >= 7, "{} snapshots", snaps.len());
    let piece = |f: &str| {
        let v = vtkio::Vtk::import(vdir.join(f)).unwrap();
        let DataSet::PolyData { mut pieces, .. } = v.data else {
            panic!("{f}: not polydata")
        };
        match pieces.remove(0) {
            Piece::Inline(p) => *p,
            _ => panic!("{f}: piece not inline"),
        }
    };
    for (k, sn) in snaps.iter().enumerate() {
        let balls = piece(&format!("frames_balls_{k:06}.vtp"));
        let pts = balls.points.cast_into::<f64>().unwrap();
        assert_eq!(pts.len(), 3 * 12, "frame {k}");
        for b in 0..12 {
            let want = [sn.x_m[b], sn.y_m[b], sn.z_m[b] + sn.chamber_z_m];
            for c in 0..3 {
                let got = pts[3 * b + c];
                assert!(
                    (got - want[c]).abs() <= 1e-8 * want[c].abs().max(1e-3),
                    "frame {k} ball {b}: {got} vs {}",
                    want[c]
                );
            }
        }
        let disc = piece(&format!("frames_substrate_{k:06}.vtp"));
        let strips = disc.strips.as_ref().expect("substrate strips");
        assert_eq!(strips.num_cells(), 40, "frame {k}: one cell per map bin");
    }
    let pvd = std::fs::read_to_string(vdir.join("frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), snaps.len());
}

/// A checkpoint carries its format: one in an older format (format 1: bare bincode, no
/// header) is "not a bic checkpoint" (it has no tag), naming format 1 as a possibility;
/// the current one resumes.
#[test]
fn checkpoint_of_another_format_is_refused() {
    use bic::process::sweep::{read_checkpoint, write_checkpoint};
    let mut run = small_run(5, 0.05);
    run.advance(500, &AtomicBool::new(false)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = write_checkpoint(&run, dir.path()).unwrap();
    let back = read_checkpoint(dir.path()).unwrap();
    assert_eq!(back.world.step_count(), run.world.step_count());
    std::fs::write(&p, bincode::serialize(&run.checkpoint()).unwrap()).unwrap();
    let e = read_checkpoint(dir.path())
        .err()
        .expect("old format refused");
    assert!(
        matches!(e, bic::process::Error::NotCheckpoint { .. }),
        "{e}"
    );
    let e = e.to_string();
    assert!(
        e.contains("not a bic checkpoint") && e.contains("format-1"),
        "{e}"
    );
}

/// The checkpoint format, not the crate version, decides: a checkpoint whose header
/// names another format is refused by `bic simulate --resume` and `bic status`, naming
/// the found and the expected format and what to do; one written by another crate
/// version in this format resumes.
#[test]
fn checkpoint_format_decides_not_the_crate_version() {
    use bic::process::sweep::{
        checkpoint_bytes, read_checkpoint, write_checkpoint, CHECKPOINT_FORMAT,
    };
    let bin = env!("CARGO_BIN_EXE_bic");
    let mut run = small_run(5, 0.05);
    run.advance(500, &AtomicBool::new(false)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = write_checkpoint(&run, dir.path()).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    let newer = CHECKPOINT_FORMAT + 1;
    bytes[4..8].copy_from_slice(&newer.to_le_bytes());
    std::fs::write(&p, &bytes).unwrap();
    let d = dir.path().to_str().unwrap();
    for args in [vec!["simulate", "--resume", d], vec!["status", d]] {
        let out = std::process::Command::new(bin)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(
            e.contains(&format!("checkpoint format {newer}"))
                && e.contains(&format!("reads format {CHECKPOINT_FORMAT}"))
                && e.contains("start the run again"),
            "{args:?}: {e}"
        );
    }
    let mut c = run.checkpoint();
    c.version = "0.0.1".into();
    std::fs::write(&p, checkpoint_bytes(&c).unwrap()).unwrap();
    assert_eq!(
        read_checkpoint(dir.path()).unwrap().world.step_count(),
        run.world.step_count()
    );
}

/// Every row of the decision design (`data/conditions/design.csv`) is feasible and starts
/// under the default protocol: the settling step (10 steps per settling contact) is within
/// its stability bound and the vibration step is the converged default, for every size.
#[test]
fn design_rows_start_under_the_default_protocol() {
    use bic::process::sweep::{read_conditions, row_condition};
    let rows = read_conditions(std::path::Path::new("data/conditions/design.csv")).unwrap();
    // 35 conditions less the two whose fill jams (design.csv header), plus 1 x 25 mm,
    // 3 seeds each but one seed of 1 mm.
    assert_eq!(rows.len(), 100);
    for row in &rows {
        let c = row_condition(row).unwrap();
        let p = Protocol::new(LawConfig::new(LawKind::Hertz));
        let run = ProcessRun::new(c, p).unwrap_or_else(|e| panic!("{}: {e}", row.name));
        assert!(run.settle_dt_s > run.vibration_dt_s(), "{}", row.name);
    }
}

/// The compact impact histogram a run writes counts the summary's window impacts in each
/// quantity, agrees with the summary's share above 1,000 MPa, and equals byte for byte
/// the one `bic report --histograms` derives from the run's impacts_top.csv.
#[test]
fn impact_histogram_matches_the_summary_and_the_table() {
    use bic::process::impact_histogram::{self as ih, Slot};
    let mut run = small_run(30, 0.1);
    finish(&mut run);
    let dir = tempfile::tempdir().unwrap();
    let s = run.write_outputs(dir.path()).unwrap();
    let p = dir.path().join(ih::FILE);
    let written = std::fs::read(&p).unwrap();
    let h = ih::read(&p, "h", "c").unwrap();
    assert!(s.top.impacts > 20, "{} impacts", s.top.impacts);
    assert_eq!(h.impacts, s.top.impacts as u64);
    for q in &ih::QUANTITIES {
        assert_eq!(h.total(q.name), s.top.impacts as u64, "{}", q.name);
    }
    let above: u64 = h
        .of("peak_stress_force_hertz")
        .iter()
        .filter(|(k, _)| matches!(k, Slot::Bin(b) if *b >= 30) || *k == Slot::Over)
        .map(|r| r.1)
        .sum();
    let frac = above as f64 / h.impacts as f64;
    let want = s.top.fraction_peak_above_mpa["1000"];
    assert!(
        (frac - want).abs() <= 1.0 / h.impacts as f64,
        "{frac} vs {want}"
    );
    std::fs::remove_file(&p).unwrap();
    let files = ih::derive_tree(dir.path()).unwrap();
    assert_eq!(files, vec![p.clone()]);
    assert_eq!(std::fs::read(&p).unwrap(), written);
}
