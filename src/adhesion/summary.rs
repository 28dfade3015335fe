//! DEM `summary.json` files (design.md, `bic simulate --json`) read through the one
//! schema, [`crate::process::summary_schema`], and a loader that walks a directory tree,
//! sorted by path, with the SHA-256 of each file for provenance.

use super::{Error, Result};
use crate::process::substrate::CoverageTime;
use crate::process::summary_schema::Summary;
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// The thresholds a coverage time is defined by: k impacts above sigma* on a share of the
/// reachable disc.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageDef {
    pub k_impacts: u32,
    pub stress_threshold_mpa: f64,
    pub area_share: f64,
}

impl CoverageDef {
    /// The thresholds `c` was computed with.
    pub fn of(c: &CoverageTime) -> CoverageDef {
        CoverageDef {
            k_impacts: c.k_impacts,
            stress_threshold_mpa: c.stress_threshold_mpa,
            area_share: c.area_share,
        }
    }
}

/// A summary with where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedSummary {
    pub path: PathBuf,
    pub sha256: String,
    pub summary: Summary,
}

/// Provenance of one summary file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryRef {
    pub path: String,
    pub sha256: String,
}

impl LoadedSummary {
    pub fn reference(&self) -> SummaryRef {
        SummaryRef {
            path: self.path.display().to_string(),
            sha256: self.sha256.clone(),
        }
    }
}

/// Parse one summary from JSON bytes; `file` names it in errors.
pub fn parse_summary(bytes: &[u8], file: &str) -> Result<Summary> {
    let s: Summary = serde_json::from_slice(bytes).map_err(|source| Error::Json {
        message: format!("{file}: not a valid DEM summary.json (design.md keys)"),
        source,
    })?;
    check_condition(s, file)
}

/// A finished run's summary as the adhesion layer reads it, in memory. It goes through
/// JSON, so a fresh run is read as its saved file would be (a non-finite number, null in
/// the file, is refused alike).
pub fn from_run(summary: &Summary) -> Result<Summary> {
    let file = "fresh simulation";
    let s: Summary = serde_json::to_value(summary)
        .and_then(serde_json::from_value)
        .map_err(|source| Error::Json {
            message: format!("{file}: not a valid DEM summary (design.md keys)"),
            source,
        })?;
    check_condition(s, file)
}

fn check_condition(s: Summary, file: &str) -> Result<Summary> {
    let c = &s.condition;
    if !(c.d_mm.is_finite() && c.d_mm > 0.0) || c.balls == 0 || !(c.ff.is_finite() && c.ff > 0.0) {
        return Err(Error::Summary(format!(
            "{file}: condition has d_mm = {}, balls = {}, ff = {}: each must be > 0",
            c.d_mm, c.balls, c.ff
        )));
    }
    Ok(s)
}

/// Load one summary file.
pub fn load_summary(path: &Path) -> Result<LoadedSummary> {
    let (bytes, sha256) = super::io::read_with_hash(path)?;
    let summary = parse_summary(&bytes, &path.display().to_string())?;
    Ok(LoadedSummary {
        path: path.to_path_buf(),
        sha256,
        summary,
    })
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let rd = fs::read_dir(dir).map_err(|e| Error::io("cannot read directory", dir, e))?;
    for entry in rd {
        let entry = entry.map_err(|e| Error::io("cannot read directory", dir, e))?;
        let p = entry.path();
        // symlink_metadata: do not follow directory links (no cycles).
        let ft = fs::symlink_metadata(&p)
            .map_err(|e| Error::io("cannot stat", &p, e))?
            .file_type();
        if ft.is_dir() {
            collect(&p, out)?;
        } else if p.file_name().is_some_and(|n| n == "summary.json") {
            out.push(p);
        }
    }
    Ok(())
}

/// Load every `summary.json` under `dir` (recursively), sorted by path.
/// Errors when there are none, or when any fails to parse (naming the file).
pub fn load_summaries(dir: &Path) -> Result<Vec<LoadedSummary>> {
    let mut paths = Vec::new();
    collect(dir, &mut paths)?;
    paths.sort();
    if paths.is_empty() {
        return Err(Error::Missing(format!(
            "no summary.json under {}: run the DEM sweep first (bic simulate writes one summary.json per condition)",
            dir.display()
        )));
    }
    paths.iter().map(|p| load_summary(p)).collect()
}

/// Check that all summaries share one contact law and one area definition (mixing them
/// in one regression or surface would mix stress scales). Returns (law, area_definition).
pub fn common_law(summaries: &[LoadedSummary]) -> Result<(String, String)> {
    let first = summaries
        .first()
        .ok_or_else(|| Error::Missing("no DEM summaries given".into()))?;
    let key = |s: &LoadedSummary| {
        (
            s.summary.condition.law.name().to_string(),
            s.summary.condition.area_definition.name().to_string(),
        )
    };
    let k0 = key(first);
    for s in summaries {
        let k = key(s);
        if k != k0 {
            return Err(Error::Incompatible(format!(
                "DEM summaries mix contact laws / area definitions: {} has law {} area {}, {} has law {} area {}; \
                 point the command at one law's directory (e.g. data/dem/paper-cross/hertz)",
                first.path.display(),
                k0.0,
                k0.1,
                s.path.display(),
                k.0,
                k.1
            )));
        }
    }
    Ok(k0)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A fixture summary with stresses proportional to `scale`: the schema's template
    /// with these keys set, plus extra keys that must be ignored.
    pub fn fixture_json(d_mm: f64, balls: usize, ff: f64, stress_mean_mpa: f64) -> String {
        let s = stress_mean_mpa;
        let patch = format!(
            r#"{{
  "condition": {{"d_mm": {d_mm}, "balls": {balls}, "mass_g": 50.0, "ff": {ff},
    "ff_convention": "test", "amplitude_m": 0.04, "frequency_hz": 20.0,
    "law": "hertz", "area_definition": "force_hertz", "extra_key": 1}},
  "run": {{"dt_s": 1e-8, "steps": 100, "simulated_s": 6.0, "window_s": 5.0, "wall_time_s": 3.0,
    "particle_steps_per_s": 1e7, "threads": 2, "seed": 1, "version": "0.1.0"}},
  "top": {{"impacts": 1000, "top_impacts_per_s": {tips},
    "stress_peak_mpa": {{"mean": {s}, "p50": {p50}, "p90": {p90}, "p99": {p99}, "max": {mx}}},
    "stress_sample_mpa": {{"mean": 1.0, "p50": 1.0, "p90": 1.0, "p99": 1.0, "max": 1.0}},
    "ke_at_collision_rel_j_per_s": {ker}, "ke_at_collision_lab_j_per_s": {kel},
    "fraction_peak_above_mpa": {{"1000": 0.9, "3000": {f3}, "6000": {f6}}}}},
  "bottom": {{"impacts": 900, "bottom_impacts_per_s": 180.0,
    "stress_peak_mpa": {{"mean": 1.0, "p50": 1.0, "p90": 1.0, "p99": 1.0, "max": 1.0}},
    "ke_at_collision_rel_j_per_s": 1.0, "ke_at_collision_lab_j_per_s": 1.0}},
  "ball_ball": {{"impacts_per_s": 5000.0, "something_new": [1, 2]}},
  "histograms": {{"ignored": true}}
}}"#,
            tips = 200.0 + balls as f64,
            p50 = 0.9 * s,
            p90 = 1.5 * s,
            p99 = 2.0 * s,
            mx = 3.0 * s,
            ker = 0.02 * s,
            kel = 0.015 * s,
            f3 = (s / 10000.0).min(1.0),
            f6 = (s / 20000.0).min(1.0),
        );
        let patch: serde_json::Value = serde_json::from_str(&patch).expect("fixture patch");
        let mut v = crate::process::summary_schema::fixture::patched(patch.clone());
        // The thresholds are these three only (the features offered depend on them).
        v["top"]["fraction_peak_above_mpa"] = patch["top"]["fraction_peak_above_mpa"].clone();
        v.to_string()
    }

    #[test]
    fn parses_design_keys_and_ignores_extras() {
        let s = parse_summary(fixture_json(5.0, 127, 0.1895, 4300.0).as_bytes(), "f").unwrap();
        assert_eq!(s.condition.balls, 127);
        assert_eq!(s.top.impacts_per_s(), 327.0);
        assert_eq!(s.bottom.impacts_per_s(), 180.0);
        assert_eq!(s.top.stress_peak_mpa.max, 12900.0);
        assert_eq!(s.top.fraction_peak_above_mpa["3000"], 0.43);
        assert_eq!(s.run.seed, 1);
    }

    #[test]
    fn loads_recursively_sorted_with_hashes() {
        let dir = tempfile::tempdir().unwrap();
        for (sub, d, n) in [
            ("d5_ff0.19", 5.0, 127),
            ("d1_ff0.19", 1.0, 15921),
            ("x/d2", 2.0, 1990),
        ] {
            let p = dir.path().join(sub);
            fs::create_dir_all(&p).unwrap();
            fs::write(p.join("summary.json"), fixture_json(d, n, 0.19, 4000.0)).unwrap();
        }
        fs::write(dir.path().join("notes.json"), "{}").unwrap();
        let all = load_summaries(dir.path()).unwrap();
        let names: Vec<String> = all
            .iter()
            .map(|s| {
                s.path
                    .strip_prefix(dir.path())
                    .unwrap()
                    .display()
                    .to_string()
            })
            .collect();
        assert_eq!(
            names,
            [
                "d1_ff0.19/summary.json",
                "d5_ff0.19/summary.json",
                "x/d2/summary.json"
            ]
        );
        let bytes = fs::read(&all[0].path).unwrap();
        assert_eq!(all[0].sha256, crate::io::sha256_hex(&bytes));
        assert_eq!(
            common_law(&all).unwrap(),
            ("hertz".to_string(), "force_hertz".to_string())
        );

        fs::write(dir.path().join("x/summary.json"), "{\"condition\": 3}").unwrap();
        let e = format!("{:#}", load_summaries(dir.path()).unwrap_err());
        assert!(e.contains("x/summary.json"), "{e}");
        let empty = tempfile::tempdir().unwrap();
        assert!(load_summaries(empty.path())
            .unwrap_err()
            .to_string()
            .contains("no summary.json"));
    }
}
