//! `impact_histogram_top.csv`: compact per-impact histograms of one run's top-surface
//! (substrate) impacts in the statistics window: the per-impact peak stress of each area
//! definition (MPa) and the kinetic energy at collision in the chamber frame and the lab
//! frame (J), on fixed log bins (10 a decade, edges 10^(k/10) of the unit) that the file
//! states row by row. A few kB where `impacts_top.csv` takes MB: the charts of
//! `bic report` are drawn from these (issue 25), so they can be committed.
//!
//! `bic simulate` writes the file beside `impacts_top.csv`; `bic report --histograms DIR`
//! derives it from the `impacts_top.csv` and `summary.json` of every run under DIR. Both
//! bin the values as `impacts_top.csv` prints them (onset to 1 ns, the rest to 7
//! significant digits), so the derived file equals the written one byte for byte.

/// Why an impact histogram or its source table cannot be read, derived or written:
/// each names the file and, where a rebuild helps, the command that rebuilds it.
#[derive(Debug, thiserror::Error)]
pub enum HistogramError {
    #[error("{shown} not found: run `{cmd}` to produce it")]
    NotFound {
        shown: String,
        cmd: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot {what} {path}")]
    Io {
        what: &'static str,
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{shown}: {what}")]
    Csv {
        shown: String,
        what: &'static str,
        #[source]
        source: csv::Error,
    },
    #[error("{shown}: columns {found:?}, expected {expected:?}: rebuild it with `{cmd}`")]
    Header {
        shown: String,
        found: Vec<String>,
        expected: Vec<&'static str>,
        cmd: String,
    },
    #[error("{shown}: no column `{column}`")]
    NoColumn { shown: String, column: &'static str },
    #[error("{shown} line {line}: unknown quantity `{name}`; rebuild it with `{cmd}`")]
    UnknownQuantity {
        shown: String,
        line: u64,
        name: String,
        cmd: String,
    },
    #[error("{shown}{}: `{column}` = {value:?} is not a {kind}", line.map_or(String::new(), |l| format!(" line {l}")))]
    NotANumber {
        shown: String,
        line: Option<u64>,
        column: &'static str,
        value: String,
        /// "number" or "whole number".
        kind: &'static str,
    },
    #[error(transparent)]
    Bin(Box<BinMismatch>),
    #[error(
        "{shown} line {line}: bins of {name} out of order or repeated: rebuild it with `{cmd}`"
    )]
    Order {
        shown: String,
        line: u64,
        name: String,
        cmd: String,
    },
    #[error(
        "{shown}: {name} counts {counted} impacts, the file says {said}: rebuild it with `{cmd}`"
    )]
    Total {
        shown: String,
        name: &'static str,
        counted: u64,
        said: u64,
        cmd: String,
    },
    #[error("{path}: no run.settle_s / vibration_s / window_s")]
    Window {
        path: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path} is not a directory")]
    NotADirectory { path: String },
}

/// A row whose bin is not one of the grid's (boxed: the largest variant).
#[derive(Debug, thiserror::Error)]
#[error("{shown} line {line}: bin [{lo:e}, {hi:e}) {unit} of {name} does not match the chart's bins ({grid}): rebuild it with `{cmd}`")]
pub struct BinMismatch {
    pub shown: String,
    pub line: u64,
    pub lo: f64,
    pub hi: f64,
    pub unit: String,
    pub name: String,
    pub grid: String,
    pub cmd: String,
}

type Result<T, E = HistogramError> = std::result::Result<T, E>;

fn io_err(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> HistogramError {
    let path = path.display().to_string();
    move |source| HistogramError::Io { what, path, source }
}
use std::path::{Path, PathBuf};

/// The file a run writes.
pub const FILE: &str = "impact_histogram_top.csv";
/// Bins per decade.
pub const BINS_PER_DECADE: i32 = 10;
/// The columns.
pub const HEADER: [&str; 5] = ["quantity", "unit", "bin_lo", "bin_hi", "count"];

/// One histogrammed quantity: its name, unit and range in decades of the unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Quantity {
    pub name: &'static str,
    pub unit: &'static str,
    /// The range is [10^lo_decade, 10^hi_decade); below it counts in the "under" row
    /// (bin_lo 0), at or above it in the "over" row (bin_hi inf).
    pub lo_decade: i32,
    pub hi_decade: i32,
}

/// The quantities, in file order: peak stress per area definition (in
/// `AreaDefinition::ALL` order), then KE at collision relative to the wall and in the lab.
pub const QUANTITIES: [Quantity; 5] = [
    Quantity {
        name: "peak_stress_hertz_overlap",
        unit: "MPa",
        lo_decade: -2,
        hi_decade: 8,
    },
    Quantity {
        name: "peak_stress_geometric_cap",
        unit: "MPa",
        lo_decade: -2,
        hi_decade: 8,
    },
    Quantity {
        name: "peak_stress_force_hertz",
        unit: "MPa",
        lo_decade: -2,
        hi_decade: 8,
    },
    Quantity {
        name: "ke_rel",
        unit: "J",
        lo_decade: -16,
        hi_decade: 2,
    },
    Quantity {
        name: "ke_lab",
        unit: "J",
        lo_decade: -16,
        hi_decade: 2,
    },
];

/// Edge k of the grid, 10^(k / BINS_PER_DECADE).
pub fn edge(k: i32) -> f64 {
    10f64.powf(k as f64 / BINS_PER_DECADE as f64)
}

/// The bin of x > 0: the k with edge(k) <= x < edge(k + 1).
pub fn bin_of(x: f64) -> i32 {
    let mut k = (x.log10() * BINS_PER_DECADE as f64).floor() as i32;
    while x < edge(k) {
        k -= 1;
    }
    while x >= edge(k + 1) {
        k += 1;
    }
    k
}

/// Where a value falls in a quantity's histogram.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Slot {
    Under,
    Bin(i32),
    Over,
}

impl Quantity {
    pub fn slot(&self, x: f64) -> Slot {
        if x.is_nan() || x <= 0.0 || x < edge(self.lo_decade * BINS_PER_DECADE) {
            return Slot::Under;
        }
        if x >= edge(self.hi_decade * BINS_PER_DECADE) {
            return Slot::Over;
        }
        Slot::Bin(bin_of(x))
    }

    /// (bin_lo, bin_hi) of a slot (0 and inf for the open ends).
    pub fn edges(&self, s: Slot) -> (f64, f64) {
        match s {
            Slot::Under => (0.0, edge(self.lo_decade * BINS_PER_DECADE)),
            Slot::Bin(k) => (edge(k), edge(k + 1)),
            Slot::Over => (edge(self.hi_decade * BINS_PER_DECADE), f64::INFINITY),
        }
    }

    /// The grid in words, for errors.
    pub fn grid_words(&self) -> String {
        format!(
            "{BINS_PER_DECADE} bins a decade, edges 10^(k/{BINS_PER_DECADE}) {} from 1e{} to 1e{}",
            self.unit, self.lo_decade, self.hi_decade
        )
    }
}

/// A quantity by name.
pub fn quantity(name: &str) -> Option<&'static Quantity> {
    QUANTITIES.iter().find(|q| q.name == name)
}

/// The quantity of an area definition's peak stress.
pub fn stress_quantity(area: &str) -> Option<&'static Quantity> {
    quantity(&format!("peak_stress_{area}"))
}

/// One impact's values as `impacts_top.csv` prints them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactValues {
    pub onset_s: f64,
    /// In [`QUANTITIES`] order: peak stress per area definition (MPa), KE rel, KE lab (J).
    pub values: [f64; 5],
}

/// Round as `{:.9}` prints it (the onset column of `impacts_top.csv`).
pub fn as_printed_fixed9(x: f64) -> f64 {
    format!("{x:.9}").parse().unwrap_or(x)
}

/// Round as `{:.6e}` prints it (the value columns of `impacts_top.csv`).
pub fn as_printed_sci6(x: f64) -> f64 {
    format!("{x:.6e}").parse().unwrap_or(x)
}

/// Counts per slot of each quantity, over the impacts of one window.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpactHistogram {
    pub window_start_s: f64,
    pub window_s: f64,
    pub impacts: u64,
    /// Per quantity (in [`QUANTITIES`] order): (slot, count), slots ascending, no zeros.
    pub counts: Vec<Vec<(Slot, u64)>>,
}

impl ImpactHistogram {
    /// The histogram of the impacts with onset >= `window_start_s`.
    pub fn of_impacts(
        impacts: impl IntoIterator<Item = ImpactValues>,
        window_start_s: f64,
        window_s: f64,
    ) -> ImpactHistogram {
        let mut maps: Vec<std::collections::BTreeMap<Slot, u64>> =
            vec![Default::default(); QUANTITIES.len()];
        let mut n = 0;
        for i in impacts {
            if i.onset_s < window_start_s {
                continue;
            }
            n += 1;
            for (q, (m, &v)) in QUANTITIES.iter().zip(maps.iter_mut().zip(&i.values)) {
                *m.entry(q.slot(v)).or_insert(0) += 1;
            }
        }
        ImpactHistogram {
            window_start_s,
            window_s,
            impacts: n,
            counts: maps.into_iter().map(|m| m.into_iter().collect()).collect(),
        }
    }

    /// The CSV text: two comment lines (window, grid) and one row per non-empty slot.
    pub fn to_csv(&self) -> std::io::Result<Vec<u8>> {
        let mut out = format!(
            "# bic {}: per-impact histograms of the top surface (substrate), the {} impacts with onset in the statistics window (t >= {:.6} s, {} s); peak stress per area definition, KE at collision relative to the wall (ke_rel) and in the lab (ke_lab)\n\
             # bins: {BINS_PER_DECADE} a decade, [bin_lo, bin_hi) with edges 10^(k/{BINS_PER_DECADE}) of the unit; empty bins omitted; bin_lo 0: below the range, bin_hi inf: at or above it\n",
            env!("CARGO_PKG_VERSION"),
            self.impacts,
            self.window_start_s,
            self.window_s
        )
        .into_bytes();
        {
            let mut w = csv::Writer::from_writer(&mut out);
            w.write_record(HEADER).map_err(std::io::Error::other)?;
            for (q, rows) in QUANTITIES.iter().zip(&self.counts) {
                for &(s, c) in rows {
                    let (lo, hi) = q.edges(s);
                    w.write_record([
                        q.name.to_string(),
                        q.unit.to_string(),
                        format!("{lo:.6e}"),
                        format!("{hi:.6e}"),
                        c.to_string(),
                    ])
                    .map_err(std::io::Error::other)?;
                }
            }
            w.flush()?;
        }
        Ok(out)
    }

    /// The (slot, count) rows of one quantity.
    pub fn of(&self, name: &str) -> &[(Slot, u64)] {
        QUANTITIES
            .iter()
            .position(|q| q.name == name)
            .map_or(&[], |k| &self.counts[k])
    }

    /// Impacts counted in one quantity (each quantity counts every impact once).
    pub fn total(&self, name: &str) -> u64 {
        self.of(name).iter().map(|r| r.1).sum()
    }
}

/// Parse an edge as written (`{:.6e}`, `0`, `inf`).
fn same_edge(written: f64, want: f64) -> bool {
    if want == 0.0 || want.is_infinite() {
        return written == want;
    }
    (written - want).abs() <= 1e-6 * want
}

/// Read an `impact_histogram_top.csv`; `shown` names it in errors, `cmd` is the command
/// that rebuilds it. Every row's bin must be one of the grid's (else: a clear error).
pub fn read(path: &Path, shown: &str, cmd: &str) -> Result<ImpactHistogram> {
    let text = std::fs::read_to_string(path).map_err(|source| HistogramError::NotFound {
        shown: shown.into(),
        cmd: cmd.into(),
        source,
    })?;
    let (start, window, impacts) = comment_numbers(&text);
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let csv_err = |what| {
        move |source| HistogramError::Csv {
            shown: shown.into(),
            what,
            source,
        }
    };
    let h = rdr
        .headers()
        .map_err(csv_err("cannot read the header row"))?
        .clone();
    if h.iter().collect::<Vec<_>>() != HEADER {
        return Err(HistogramError::Header {
            shown: shown.into(),
            found: h.iter().map(String::from).collect(),
            expected: HEADER.to_vec(),
            cmd: cmd.into(),
        });
    }
    let mut counts: Vec<Vec<(Slot, u64)>> = vec![vec![]; QUANTITIES.len()];
    for rec in rdr.records() {
        let rec = rec.map_err(csv_err("malformed row"))?;
        let (k, slot, count) = parse_row(&rec, shown, cmd)?;
        if counts[k].last().is_some_and(|(s, _)| *s >= slot) {
            return Err(HistogramError::Order {
                shown: shown.into(),
                line: rec.position().map_or(0, |p| p.line()),
                name: rec[0].into(),
                cmd: cmd.into(),
            });
        }
        counts[k].push((slot, count));
    }
    let hist = ImpactHistogram {
        window_start_s: start,
        window_s: window,
        impacts: impacts.unwrap_or_else(|| counts[0].iter().map(|r| r.1).sum()),
        counts,
    };
    check_totals(&hist, shown, cmd)?;
    Ok(hist)
}

/// The window start, window length and impact count the first comment line states
/// ("... the N impacts with onset in the statistics window (t >= T s, W s)"); NaN / None
/// where it does not.
fn comment_numbers(text: &str) -> (f64, f64, Option<u64>) {
    let Some(first) = text.lines().next().filter(|l| l.starts_with('#')) else {
        return (f64::NAN, f64::NAN, None);
    };
    let num_after = |key: &str| -> Option<f64> {
        let i = first.find(key)? + key.len();
        let rest = &first[i..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
            .unwrap_or(rest.len());
        rest[..end].parse().ok()
    };
    (
        num_after("(t >= ").unwrap_or(f64::NAN),
        num_after(" s, ").unwrap_or(f64::NAN),
        num_after(": per-impact histograms of the top surface (substrate), the ").map(|x| x as u64),
    )
}

/// One row: (quantity index, slot, count), its bin checked against the grid's.
fn parse_row(rec: &csv::StringRecord, shown: &str, cmd: &str) -> Result<(usize, Slot, u64)> {
    let line = rec.position().map_or(0, |p| p.line());
    let (name, unit) = (&rec[0], &rec[1]);
    let k = QUANTITIES
        .iter()
        .position(|q| q.name == name)
        .ok_or_else(|| HistogramError::UnknownQuantity {
            shown: shown.into(),
            line,
            name: name.into(),
            cmd: cmd.into(),
        })?;
    let q = &QUANTITIES[k];
    let not_a = |i: usize, column, kind| HistogramError::NotANumber {
        shown: shown.into(),
        line: Some(line),
        column,
        value: rec[i].to_string(),
        kind,
    };
    let num = |i: usize, what| -> Result<f64> {
        rec[i]
            .trim()
            .parse::<f64>()
            .map_err(|_| not_a(i, what, "number"))
    };
    let (lo, hi) = (num(2, "bin_lo")?, num(3, "bin_hi")?);
    let count: u64 = rec[4]
        .trim()
        .parse()
        .map_err(|_| not_a(4, "count", "whole number"))?;
    let slot = if lo == 0.0 {
        Slot::Under
    } else if hi.is_infinite() {
        Slot::Over
    } else {
        Slot::Bin((lo.log10() * BINS_PER_DECADE as f64).round() as i32)
    };
    let (wlo, whi) = q.edges(slot);
    let in_range = match slot {
        Slot::Bin(b) => b >= q.lo_decade * BINS_PER_DECADE && b < q.hi_decade * BINS_PER_DECADE,
        _ => true,
    };
    if unit != q.unit || !in_range || !same_edge(lo, wlo) || !same_edge(hi, whi) {
        return Err(HistogramError::Bin(Box::new(BinMismatch {
            shown: shown.into(),
            line,
            lo,
            hi,
            unit: unit.into(),
            name: name.into(),
            grid: q.grid_words(),
            cmd: cmd.into(),
        })));
    }
    Ok((k, slot, count))
}

/// Every quantity counts the impacts the file states.
fn check_totals(hist: &ImpactHistogram, shown: &str, cmd: &str) -> Result<()> {
    for q in &QUANTITIES {
        let t = hist.total(q.name);
        if t != hist.impacts {
            return Err(HistogramError::Total {
                shown: shown.into(),
                name: q.name,
                counted: t,
                said: hist.impacts,
                cmd: cmd.into(),
            });
        }
    }
    Ok(())
}

/// The impacts of an `impacts_top.csv`, as printed.
pub fn read_impacts_table(path: &Path) -> Result<Vec<ImpactValues>> {
    let cols = [
        "onset_s",
        "peak_stress_hertz_overlap_mpa",
        "peak_stress_geometric_cap_mpa",
        "peak_stress_force_hertz_mpa",
        "ke_rel_j",
        "ke_lab_j",
    ];
    let shown = path.display().to_string();
    let csv_err = |what| {
        let shown = shown.clone();
        move |source| HistogramError::Csv {
            shown,
            what,
            source,
        }
    };
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_path(path)
        .map_err(csv_err("cannot read it"))?;
    let h = rdr
        .headers()
        .map_err(csv_err("cannot read the header row"))?
        .clone();
    let idx: Vec<usize> = cols
        .iter()
        .map(|c| {
            h.iter()
                .position(|x| x.trim() == *c)
                .ok_or_else(|| HistogramError::NoColumn {
                    shown: shown.clone(),
                    column: c,
                })
        })
        .collect::<Result<_>>()?;
    let mut out = vec![];
    for rec in rdr.records() {
        let rec = rec.map_err(csv_err("malformed row"))?;
        let v: Vec<f64> = idx
            .iter()
            .zip(cols)
            .map(|(&i, column)| {
                rec[i]
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| HistogramError::NotANumber {
                        shown: shown.clone(),
                        line: rec.position().map(|p| p.line()),
                        column,
                        value: rec[i].to_string(),
                        kind: "number",
                    })
            })
            .collect::<Result<_>>()?;
        out.push(ImpactValues {
            onset_s: v[0],
            values: [v[1], v[2], v[3], v[4], v[5]],
        });
    }
    Ok(out)
}

#[derive(serde::Deserialize)]
struct WindowRun {
    settle_s: f64,
    vibration_s: f64,
    window_s: f64,
}

#[derive(serde::Deserialize)]
struct WindowSummary {
    run: WindowRun,
}

/// Write `dir/impact_histogram_top.csv` from `dir/impacts_top.csv` and the window of
/// `dir/summary.json` (the same cut as the summary's statistics).
pub fn derive_in(dir: &Path) -> Result<PathBuf> {
    let sp = dir.join("summary.json");
    let s: WindowSummary = serde_json::from_slice(
        &std::fs::read(&sp).map_err(io_err("read", &sp))?,
    )
    .map_err(|source| HistogramError::Window {
        path: sp.display().to_string(),
        source,
    })?;
    let r = s.run;
    let impacts = read_impacts_table(&dir.join("impacts_top.csv"))?;
    let h =
        ImpactHistogram::of_impacts(impacts, r.settle_s + r.vibration_s - r.window_s, r.window_s);
    let out = dir.join(FILE);
    let bytes = h.to_csv().map_err(io_err("write", &out))?;
    crate::io::atomic_write(&out, &bytes).map_err(io_err("write", &out))?;
    Ok(out)
}

/// [`derive_in`] for every directory under `root` (itself included) that holds both
/// `summary.json` and `impacts_top.csv`, in sorted order; returns the files written.
pub fn derive_tree(root: &Path) -> Result<Vec<PathBuf>> {
    if !root.is_dir() {
        return Err(HistogramError::NotADirectory {
            path: root.display().to_string(),
        });
    }
    let mut dirs = vec![];
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        if d.join("summary.json").is_file() && d.join("impacts_top.csv").is_file() {
            dirs.push(d.clone());
        }
        for e in std::fs::read_dir(&d).map_err(io_err("list", &d))? {
            let p = e.map_err(io_err("list", &d))?.path();
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    dirs.sort();
    dirs.iter().map(|d| derive_in(d)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_follow_the_grid_and_the_edges() {
        for k in -160..20 {
            assert_eq!(bin_of(edge(k)), k, "edge {k}");
            assert_eq!(bin_of(edge(k) * (1.0 - 1e-12)), k - 1, "below edge {k}");
            assert_eq!(bin_of(edge(k) * 1.1), k);
            // An edge as the file prints it is read back as that edge.
            let printed: f64 = format!("{:.6e}", edge(k)).parse().unwrap();
            assert_eq!((printed.log10() * BINS_PER_DECADE as f64).round() as i32, k);
            assert!(same_edge(printed, edge(k)), "edge {k}: {printed}");
        }
        let q = stress_quantity("force_hertz").unwrap();
        assert_eq!(q.slot(0.0), Slot::Under);
        assert_eq!(q.slot(f64::NAN), Slot::Under);
        assert_eq!(q.slot(0.009), Slot::Under);
        assert_eq!(q.slot(0.01), Slot::Bin(-20));
        assert_eq!(q.slot(4300.0), Slot::Bin(36));
        assert_eq!(q.slot(1e8), Slot::Over);
    }

    fn sample() -> Vec<ImpactValues> {
        (0..500)
            .map(|i| {
                let f = i as f64;
                ImpactValues {
                    onset_s: f / 1000.0,
                    values: [
                        1e3 * (1.0 + f),
                        5e2 * (1.0 + f),
                        10.0 + f * 7.0,
                        1.1e-9 * f,
                        1e-4 * f,
                    ],
                }
            })
            .collect()
    }

    #[test]
    fn histogram_round_trips_and_counts_the_window() {
        let h = ImpactHistogram::of_impacts(sample(), 0.1, 0.4);
        assert_eq!(h.impacts, 400);
        for q in &QUANTITIES {
            assert_eq!(h.total(q.name), 400, "{}", q.name);
        }
        // ke_rel = 1.1e-9 f J: f = 100..=114 (1.10e-7 .. 1.254e-7 J) in bin -70,
        // [1e-7, 1.2589e-7); f = 115 in the next.
        assert_eq!(h.of("ke_rel")[0], (Slot::Bin(-70), 15));
        assert_eq!(h.of("ke_rel")[1].0, Slot::Bin(-69));
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(FILE);
        std::fs::write(&p, h.to_csv().unwrap()).unwrap();
        let back = read(&p, "x.csv", "cmd").unwrap();
        assert_eq!(back.impacts, 400);
        assert_eq!(back.counts, h.counts);
        assert_eq!(back.window_start_s, 0.1);
        assert_eq!(back.window_s, 0.4);
    }

    #[test]
    fn bins_off_the_grid_are_refused_with_the_command() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(FILE);
        let bad = "quantity,unit,bin_lo,bin_hi,count\npeak_stress_force_hertz,MPa,1.000000e3,1.200000e3,4\n";
        std::fs::write(&p, bad).unwrap();
        let e = format!(
            "{:#}",
            read(&p, "run/x.csv", "bic report --histograms D").unwrap_err()
        );
        assert!(
            e.contains("run/x.csv line 2") && e.contains("does not match the chart's bins"),
            "{e}"
        );
        assert!(
            e.contains("bic report --histograms D") && e.contains("10 bins a decade"),
            "{e}"
        );
        // The right edges in the wrong unit are refused too.
        let bad = "quantity,unit,bin_lo,bin_hi,count\nke_lab,MPa,1.000000e-3,1.258925e-3,4\n";
        std::fs::write(&p, bad).unwrap();
        assert!(format!("{:#}", read(&p, "x", "c").unwrap_err()).contains("does not match"));
        let e = format!(
            "{:#}",
            read(&dir.path().join("none.csv"), "none.csv", "c").unwrap_err()
        );
        assert!(e.contains("none.csv not found") && e.contains("`c`"), "{e}");
    }

    #[test]
    fn derived_from_the_table_equals_the_direct_histogram() {
        // Values as the table prints them bin as the run's own histogram does.
        let imp = sample();
        let dir = tempfile::tempdir().unwrap();
        let mut t = String::from("ball,onset_s,vn_onset_m_per_s,ke_rel_j,ke_lab_j,peak_force_n,peak_stress_hertz_overlap_mpa,peak_stress_geometric_cap_mpa,peak_stress_force_hertz_mpa,duration_s\n");
        for i in &imp {
            let v = i.values;
            t += &format!(
                "0,{:.9},1.0,{:.6e},{:.6e},1.0,{:.6e},{:.6e},{:.6e},1e-5\n",
                i.onset_s, v[3], v[4], v[0], v[1], v[2]
            );
        }
        std::fs::write(dir.path().join("impacts_top.csv"), t).unwrap();
        std::fs::write(
            dir.path().join("summary.json"),
            r#"{"run": {"settle_s": 0.05, "vibration_s": 0.45, "window_s": 0.4}}"#,
        )
        .unwrap();
        let files = derive_tree(dir.path()).unwrap();
        assert_eq!(files, vec![dir.path().join(FILE)]);
        let rounded = imp.iter().map(|i| ImpactValues {
            onset_s: as_printed_fixed9(i.onset_s),
            values: i.values.map(as_printed_sci6),
        });
        let direct = ImpactHistogram::of_impacts(rounded, 0.05 + 0.45 - 0.4, 0.4);
        assert_eq!(std::fs::read(&files[0]).unwrap(), direct.to_csv().unwrap());
    }
}
