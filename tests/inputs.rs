//! Property tests of bic's inputs (issue 37): the conditions-CSV and adhesion-CSV parsers
//! and the command line's numeric flags, over arbitrary cells and values (NaN, inf,
//! negative, huge, text). Never a panic, never NaN in what is accepted, and every
//! refusal names its field. A few hundred cases in all, so that the file runs in seconds.

use bic::adhesion::data::parse_adhesion_csv;
use bic::process::condition::{Amount, Chamber, Condition, Vibration};
use bic::process::conditions_csv::{parse_conditions, COLUMNS};
use proptest::prelude::*;
use std::process::Command;

/// `cases` cases from a fixed seed: the same inputs on every run (deterministic), no
/// regression files written.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(37),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A cell: empty, a number of any kind (negative, huge, tiny, NaN, inf), a percentage,
/// text, or something with quotes or a comma.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(String::new()),
        (-1e3f64..1e3).prop_map(|v| format!("{v}")),
        (0.0f64..1.0).prop_map(|v| format!("{v}")),
        (1u32..500).prop_map(|v| v.to_string()),
        prop::sample::select(vec![
            "NaN",
            "inf",
            "-inf",
            "1e308",
            "1e-320",
            "-0",
            "0",
            "19",
            "abc",
            "1,5",
            "\"5\"",
            "\"",
            "5 mm",
            "0x10",
            "18446744073709551616",
            "-1",
        ])
        .prop_map(String::from),
    ]
}

/// The column of a conditions or adhesion CSV error: `file:line: column `X`: ...`.
fn named_column(e: &str, file: &str) -> Option<String> {
    let rest = e.strip_prefix(file)?.strip_prefix(':')?;
    let (_, rest) = rest.split_once(": column `")?;
    Some(rest.split_once('`')?.0.to_string())
}

proptest! {
    #![proptest_config(config(120))]

    /// Any row under the full header: accepted rows hold finite values in range; a
    /// refused row's error names file:line and one of the header's columns (or `*` for
    /// the row's shape).
    #[test]
    fn conditions_csv_rows(cells in prop::collection::vec(cell(), 8..12)) {
        let text = format!("# rows\n{}\nr,{}\n", COLUMNS.join(","), cells[1..].join(","));
        match parse_conditions(text.as_bytes(), "c.csv") {
            Ok(rows) => {
                for r in rows {
                    prop_assert!(r.d_mm.is_finite() && r.d_mm > 0.0, "{r:?}");
                    prop_assert!(r.balls.is_some() || r.ff.is_some(), "{r:?}");
                    for v in [r.ff, r.vibration_s, r.window_s, r.steps_per_contact, r.settle_steps_per_contact].into_iter().flatten() {
                        prop_assert!(v.is_finite() && v > 0.0, "{r:?}");
                    }
                }
            }
            Err(e) => {
                let e = e.to_string();
                let col = named_column(&e, "c.csv");
                prop_assert!(
                    col.as_deref().is_some_and(|c| c == "*" || COLUMNS.contains(&c)),
                    "{text:?}: {e}"
                );
                prop_assert!(e.starts_with("c.csv:3: "), "{e}");
            }
        }
    }

    /// Any header (a known column misspelt, dropped or doubled): refused naming the
    /// column, with the nearest known name when it is a typo of one.
    #[test]
    fn conditions_csv_headers(k in 0..COLUMNS.len(), edit in 0..4usize, at in 0..8usize) {
        let mut cols: Vec<String> = COLUMNS.iter().map(|c| c.to_string()).collect();
        let c = cols[k].clone();
        let i = at.min(c.len() - 1);
        let typo = match edit {
            0 => format!("{}{}", &c[..i], &c[i + 1..]),
            1 => format!("{}x{}", &c[..i], &c[i..]),
            2 => c.to_uppercase(),
            _ => c.clone(),
        };
        if edit == 3 {
            cols.push(c.clone());
        } else {
            cols[k] = typo.clone();
        }
        let text = format!("{}\n", cols.join(","));
        match parse_conditions(text.as_bytes(), "c.csv") {
            Ok(_) => prop_assert!(false, "accepted a bad header: {text}"),
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("c.csv:1: column `"), "{e}");
                if edit < 3 && typo != c && COLUMNS.iter().all(|k| *k != typo) && typo.len() > 2 {
                    prop_assert!(e.contains(&format!("`{typo}`: unknown column")), "{e}");
                    prop_assert!(e.contains("did you mean `"), "{e}");
                }
            }
        }
    }

    /// The adhesion CSV over the same cells: no panic; a refusal names file:line and a
    /// column of the schema (or `*`); an accepted record has finite SI values.
    #[test]
    fn adhesion_csv_rows(cells in prop::collection::vec(cell(), 15)) {
        let header = bic::adhesion::data::COLUMNS.join(",");
        let text = format!("{header}\n{}\n", cells.join(","));
        match parse_adhesion_csv(text.as_bytes(), "a.csv") {
            Ok(recs) => {
                for r in recs {
                    prop_assert!(r.d_m.is_finite() && r.value_si.is_finite() && r.amplitude_m.is_finite(), "{r:?}");
                }
            }
            Err(e) => {
                let e = e.to_string();
                let col = named_column(&e, "a.csv");
                prop_assert!(
                    col.as_deref().is_some_and(|c| c == "*" || bic::adhesion::data::COLUMNS.contains(&c)),
                    "{text:?}: {e}"
                );
            }
        }
    }
}

/// A number a user might type for any flag: in range, zero, negative, huge, tiny, NaN.
fn flag_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        0.01f64..100.0,
        -100.0f64..0.0,
        Just(0.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e300),
        Just(1e-300),
    ]
}

proptest! {
    #![proptest_config(config(150))]

    /// The condition the CLI builds (simulate's flags in their units): accepted, it has
    /// finite, positive balls, mass and ff; refused, the error names a flag.
    #[test]
    fn condition_flags(
        d in flag_value(), ff in flag_value(), balls in 0usize..5000, mass in flag_value(),
        which in 0..3u8, radius in flag_value(), amp in flag_value(), freq in flag_value(),
        young in flag_value(), e in flag_value(),
    ) {
        let amount = match which {
            0 => Amount::FillFraction(ff),
            1 => Amount::Balls(balls),
            _ => Amount::MassKg(mass * 1e-3),
        };
        let mut m = bic::dem::Material::zro2();
        m.young_pa = young * 1e9;
        m.restitution = e;
        let chamber = Chamber { radius_m: radius * 1e-3, ..Chamber::default() };
        let vib = Vibration { amplitude_m: amp * 1e-3, frequency_hz: freq };
        match Condition::new(d * 1e-3, amount, chamber, vib, m) {
            Ok(c) => {
                prop_assert!(c.balls >= 1);
                prop_assert!(c.ff.is_finite() && c.ff > 0.0 && c.mass_kg.is_finite() && c.mass_kg > 0.0);
                // Feasibility of any resolved condition: an answer, never a panic.
                let _ = bic::process::feasibility::require(&c);
            }
            Err(err) => {
                prop_assert!(err.flag().starts_with("--"), "{err:?}");
                prop_assert!(err.with_flag().contains("allowed") || err.with_flag().contains("did you mean"), "{err:?}");
                prop_assert!(!err.with_flag().contains(" m;") && !err.with_flag().contains(" kg"), "SI unit in {err:?}");
            }
        }
    }
}

fn bic(args: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_bic"))
        .args(args)
        .output()
        .unwrap()
}

/// A flag's value as a user types it.
fn typed(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else {
        format!("{v:?}")
    }
}

proptest! {
    #![proptest_config(config(40))]

    /// `bic simulate` over its numeric flags, with --max-steps 1 so that no run starts:
    /// always exit 2 with one error line naming a flag, never a panic.
    #[test]
    fn simulate_flags_binary(
        k in 0..7usize, v in flag_value(), d in 1.0f64..10.0,
    ) {
        let flags = ["--d", "--ff", "--amplitude-mm", "--frequency-hz", "--young-gpa", "--density", "--time"];
        let mut args: Vec<String> = ["simulate", "--max-steps", "1"].iter().map(|s| s.to_string()).collect();
        args.extend(["--d".into(), format!("{d}")]);
        if flags[k] != "--ff" {
            args.extend(["--balls".into(), "5".into()]);
        }
        if flags[k] == "--d" {
            args.truncate(3);
            args.extend(["--balls".into(), "5".into()]);
        }
        args.extend([flags[k].to_string(), typed(v)]);
        let out = bic(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        prop_assert_eq!(out.status.code(), Some(2), "{:?}: {}", args, err);
        prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
        // The flag's field (or, for values in range, --max-steps: the run's cost).
        let fields = ["--d", "ff", "amplitude", "frequency", "young", "density", "time"];
        prop_assert!(err.contains(fields[k]) || err.contains("--max-steps"), "no field named: {args:?}: {err}");
    }

    /// `bic impact --json` over d, v, angle, e, mu: accepted, the JSON has no NaN or
    /// null where a number belongs; refused, exit 2 naming the field, never a panic.
    #[test]
    fn impact_flags_binary(k in 0..5usize, v in flag_value()) {
        let flags = ["--d", "--v", "--angle-deg", "--e", "--mu"];
        let args: Vec<String> = vec!["impact".into(), "--json".into(), flags[k].into(), typed(v)];
        let out = bic(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
        match out.status.code() {
            Some(0) => {
                let s = String::from_utf8_lossy(&out.stdout);
                prop_assert!(!s.contains("NaN") && !s.contains("inf"), "{args:?}: {s}");
                let j: serde_json::Value = serde_json::from_str(&s).unwrap();
                for key in ["max_overlap_m", "max_force_n", "contact_time_s", "restitution"] {
                    prop_assert!(j[key].as_f64().is_some_and(f64::is_finite), "{args:?}: {key} in {s}");
                }
            }
            Some(2) => {
                let names = ["d", "v", "angle-deg", "restitution", "friction"];
                let named = err.contains(flags[k]) || err.contains(&format!("{} =", names[k]));
                prop_assert!(named, "{args:?}: {err}");
            }
            c => prop_assert!(false, "{args:?}: exit {c:?}: {err}"),
        }
    }
}

/// A closed pipe ends bic quietly: no panic, no error line (issue 37).
#[test]
fn broken_pipe_is_quiet() {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_bic"))
        .args(["impact", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader leaves before bic writes
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(13), "ended by SIGPIPE: {status:?}");
    }
}

fn run_ok(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_bic"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Outside the repository: `report` refuses a root without data/ (naming --root) and
/// writes nothing there; `report --card --run DIR` draws the card of a run folder made
/// by `simulate --out`, anywhere; `sweep status --json` reports every row's state.
#[test]
fn report_root_card_of_a_run_and_sweep_status_json() {
    let t = tempfile::tempdir().unwrap();
    let root = t.path().join("elsewhere");
    std::fs::create_dir_all(&root).unwrap();
    let r = root.to_str().unwrap();
    let out = bic(&["report".into(), "--root".into(), r.into()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("not a bic repository root") && err.contains("--root"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_dir(&root).unwrap().count(),
        0,
        "nothing written"
    );
    let e = bic(&["report".into(), "--card".into(), "--run".into(), r.into()]);
    assert!(String::from_utf8_lossy(&e.stderr).contains("no summary.json"));

    let run = t.path().join("my-run");
    let rs = run.to_str().unwrap();
    run_ok(&[
        "simulate", "--d", "2", "--balls", "40", "--time", "0.05", "--window", "0.02", "--out", rs,
    ]);
    let out = run_ok(&["report", "--card", "--run", rs]);
    let png = String::from_utf8_lossy(&out.stdout).trim().to_string();
    assert!(png.ends_with("cards/d2_n40.png"), "{png}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");

    let csv = t.path().join("c.csv");
    std::fs::write(
        &csv,
        "name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact,settle_steps_per_contact,seed\n\
         a,t,5,20,,0.05,0.02,,,1\n",
    )
    .unwrap();
    let sw = t.path().join("sw");
    run_ok(&[
        "sweep",
        csv.to_str().unwrap(),
        "--out",
        sw.to_str().unwrap(),
    ]);
    let out = run_ok(&["sweep", "status", sw.to_str().unwrap(), "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["rows"][0]["name"], "a");
    assert_eq!(j["rows"][0]["state"], "complete");
    assert_eq!(j["counts"]["complete"], 1);
    assert_eq!(j["counts"]["pending"], 0);
}
