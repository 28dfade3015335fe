//! Measured coating adhesion: CSV schema, loader with line-numbered errors, writer.
//!
//! The schema is documented in `docs/adhesion.md` and in [`SCHEMA_COMMENT`], which the
//! writer puts at the top of every file it writes. Every malformed row is an error that
//! names the file, the line and the column, and says what is allowed: nothing is dropped.

use super::{Error, Result};
use crate::io::nearest_name;
use crate::process::condition::{check_balls_ff, Amount, Condition};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// Columns, in the order the writer uses (the loader accepts any order).
pub const COLUMNS: [&str; 15] = [
    "d_mm",
    "ff",
    "balls",
    "amplitude_mm",
    "frequency_hz",
    "treatment_time_min",
    "powder",
    "substrate",
    "adhesion_value",
    "adhesion_unit",
    "test_method",
    "replicates",
    "spread_sd",
    "source",
    "is_illustrative",
];

/// The schema as comment lines (without the leading `# `).
pub const SCHEMA_COMMENT: &str = "\
bic adhesion data, schema 1 (docs/adhesion.md). Lines starting with # are comments.
Columns (header row required, any order, no extra columns):
  d_mm               ball diameter, mm (> 0)
  ff                 filling fraction as a fraction (0.19 = 19 %), bic convention; may be empty if balls is given
  balls              number of balls (integer >= 1); may be empty if ff is given; if both, they must agree within 10 %
  amplitude_mm       vibration amplitude, mm (> 0; the paper: 40)
  frequency_hz       vibration frequency, Hz (> 0; the paper: 20)
  treatment_time_min ball impact treatment time, min (> 0), empty if not reported
  powder             coating powder (e.g. HAp), non-empty
  substrate          substrate (e.g. Ti), non-empty
  adhesion_value     measured adhesion (mean over replicates), > 0, in adhesion_unit
  adhesion_unit      MPa (tensile methods) or N (scratch_critical_load)
  test_method        tensile_pull_off_iso13779_4 | tensile_astm_f1147 | scratch_critical_load
  replicates         number of specimens behind adhesion_value (integer >= 1), empty if not reported
  spread_sd          standard deviation across replicates in adhesion_unit (>= 0), empty if not reported
  source             where the value comes from (paper, table, lab notebook), non-empty
  is_illustrative    true if the row is NOT a measurement (generated or assumed), else false";

/// Unit of `adhesion_value` in the CSV.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum AdhesionUnit {
    /// Stress, converted to Pa on load.
    MPa,
    /// Force (scratch critical load), kept in N.
    N,
}

impl AdhesionUnit {
    /// SI unit of the loaded value.
    pub fn si_unit(self) -> &'static str {
        match self {
            AdhesionUnit::MPa => "Pa",
            AdhesionUnit::N => "N",
        }
    }
    /// Factor from the CSV unit to SI.
    pub fn to_si(self) -> f64 {
        match self {
            AdhesionUnit::MPa => 1e6,
            AdhesionUnit::N => 1.0,
        }
    }
    pub fn as_str(self) -> &'static str {
        match self {
            AdhesionUnit::MPa => "MPa",
            AdhesionUnit::N => "N",
        }
    }
}

impl fmt::Display for AdhesionUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Adhesion test method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TestMethod {
    /// Tensile pull-off per ISO 13779-4 (MPa).
    TensilePullOffIso13779_4,
    /// Tensile adhesion per ASTM F1147 (MPa).
    TensileAstmF1147,
    /// Scratch test critical load (N).
    ScratchCriticalLoad,
}

impl TestMethod {
    pub const ALL: [TestMethod; 3] = [
        TestMethod::TensilePullOffIso13779_4,
        TestMethod::TensileAstmF1147,
        TestMethod::ScratchCriticalLoad,
    ];
    pub fn as_str(self) -> &'static str {
        match self {
            TestMethod::TensilePullOffIso13779_4 => "tensile_pull_off_iso13779_4",
            TestMethod::TensileAstmF1147 => "tensile_astm_f1147",
            TestMethod::ScratchCriticalLoad => "scratch_critical_load",
        }
    }
    /// The unit this method reports in.
    pub fn unit(self) -> AdhesionUnit {
        match self {
            TestMethod::ScratchCriticalLoad => AdhesionUnit::N,
            _ => AdhesionUnit::MPa,
        }
    }
    pub fn parse(s: &str) -> Option<TestMethod> {
        TestMethod::ALL.into_iter().find(|m| m.as_str() == s)
    }
}

impl fmt::Display for TestMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One measured (or illustrative) adhesion value at one operating condition. SI inside.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdhesionRecord {
    /// 1-based line in the source file (0 when generated in memory).
    pub line: usize,
    pub d_m: f64,
    pub ff: Option<f64>,
    pub balls: Option<usize>,
    pub amplitude_m: f64,
    pub frequency_hz: f64,
    pub treatment_time_s: Option<f64>,
    pub powder: String,
    pub substrate: String,
    /// Adhesion in SI: Pa when `unit` is MPa (converted), N when `unit` is N.
    pub value_si: f64,
    /// Unit the file gave (and the method's unit).
    pub unit: AdhesionUnit,
    pub test_method: TestMethod,
    pub replicates: Option<u32>,
    /// Spread across replicates, same SI unit as `value_si`.
    pub spread_sd_si: Option<f64>,
    pub source: String,
    pub is_illustrative: bool,
}

/// A loaded adhesion file with its provenance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdhesionData {
    pub path: PathBuf,
    pub sha256: String,
    pub records: Vec<AdhesionRecord>,
}

/// A malformed row or header: file, line, column and what is allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}:{line}: column `{field}`: {message}")]
pub struct DataError {
    pub file: String,
    pub line: usize,
    pub field: String,
    pub message: String,
}

struct RowCtx<'a> {
    file: &'a str,
    line: usize,
}

impl RowCtx<'_> {
    fn err(&self, field: &str, message: impl Into<String>) -> DataError {
        DataError {
            file: self.file.to_string(),
            line: self.line,
            field: field.to_string(),
            message: message.into(),
        }
    }
    fn number(&self, field: &str, s: &str, allowed: &str) -> Result<f64, DataError> {
        let v: f64 = s
            .parse()
            .map_err(|_| self.err(field, format!("`{s}` is not a number; allowed: {allowed}")))?;
        if !v.is_finite() {
            return Err(self.err(field, format!("`{s}` is not finite; allowed: {allowed}")));
        }
        Ok(v)
    }
    fn positive(&self, field: &str, s: &str, unit: &str) -> Result<f64, DataError> {
        let allowed = format!("a number > 0 ({unit})");
        let v = self.number(field, s, &allowed)?;
        if v <= 0.0 {
            return Err(self.err(field, format!("{v} is not > 0; allowed: {allowed}")));
        }
        Ok(v)
    }
    fn opt<T>(
        &self,
        s: &str,
        f: impl FnOnce(&str) -> Result<T, DataError>,
    ) -> Result<Option<T>, DataError> {
        if s.is_empty() {
            Ok(None)
        } else {
            f(s).map(Some)
        }
    }
    fn integer(&self, field: &str, s: &str) -> Result<u64, DataError> {
        let v: u64 = s.parse().map_err(|_| {
            self.err(
                field,
                format!("`{s}` is not an integer; allowed: an integer >= 1"),
            )
        })?;
        if v == 0 {
            return Err(self.err(field, "0; allowed: an integer >= 1"));
        }
        Ok(v)
    }
    fn text(&self, field: &str, s: &str) -> Result<String, DataError> {
        if s.is_empty() {
            return Err(self.err(field, "empty; allowed: any non-empty text"));
        }
        Ok(s.to_string())
    }
}

/// Load an adhesion CSV. Errors name file, line and column; nothing is skipped except
/// `#` comment lines and blank lines.
pub fn load_adhesion_csv(path: &Path) -> Result<AdhesionData> {
    let (bytes, sha256) = super::io::read_with_hash(path)?;
    let records = parse_adhesion_csv(&bytes, &path.display().to_string())?;
    Ok(AdhesionData {
        path: path.to_path_buf(),
        sha256,
        records,
    })
}

/// Parse CSV bytes; `file` names the source in error messages.
pub fn parse_adhesion_csv(bytes: &[u8], file: &str) -> Result<Vec<AdhesionRecord>> {
    // Line by line, so that line numbers are exact; a record must fit on one line.
    let text = std::str::from_utf8(bytes).map_err(|source| Error::NotUtf8 {
        file: file.to_string(),
        source,
    })?;
    let mut header: Option<(Vec<usize>, usize)> = None;
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let ctx = RowCtx { file, line };
        if raw.trim().is_empty() || raw.starts_with('#') {
            continue;
        }
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(raw.as_bytes());
        let mut recs = rdr.records();
        let rec = match (recs.next(), recs.next()) {
            (Some(Ok(r)), None) => r,
            _ => {
                return Err(ctx
                    .err(
                        "*",
                        "malformed CSV line (unbalanced quotes? a record must fit on one line)",
                    )
                    .into())
            }
        };
        match &header {
            None => header = Some((parse_header(&rec, &ctx)?, rec.len())),
            Some((idx, width)) => {
                if rec.len() != *width {
                    return Err(ctx
                        .err(
                            "*",
                            format!(
                                "row has {} fields but the header has {width}; quote fields that contain commas",
                                rec.len()
                            ),
                        )
                        .into());
                }
                let get = |c: usize| rec.get(idx[c]).unwrap_or("");
                out.push(parse_row(&get, &ctx)?);
            }
        }
    }
    if header.is_none() {
        return Err(Error::Invalid(format!(
            "{file}: no header row; expected the columns {}",
            COLUMNS.join(",")
        )));
    }
    Ok(out)
}

fn parse_header(rec: &csv::StringRecord, ctx: &RowCtx) -> Result<Vec<usize>, DataError> {
    let names: Vec<&str> = rec.iter().collect();
    for (i, n) in names.iter().enumerate() {
        if !COLUMNS.contains(n) {
            let hint = nearest_name(n, &COLUMNS)
                .map(|c| format!("did you mean `{c}`? "))
                .unwrap_or_default();
            return Err(ctx.err(
                n,
                format!(
                    "unknown column (header field {}); {hint}allowed columns: {}",
                    i + 1,
                    COLUMNS.join(", ")
                ),
            ));
        }
        if names[..i].contains(n) {
            return Err(ctx.err(n, "column appears twice in the header"));
        }
    }
    COLUMNS
        .iter()
        .map(|c| {
            names
                .iter()
                .position(|n| n == c)
                .ok_or_else(|| ctx.err(c, "missing from the header (all 15 columns are required; leave optional values empty)"))
        })
        .collect()
}

fn parse_row<'a>(
    get: &dyn Fn(usize) -> &'a str,
    ctx: &RowCtx,
) -> Result<AdhesionRecord, DataError> {
    let d_mm = ctx.positive("d_mm", get(0), "mm")?;
    let ff = ctx.opt(get(1), |s| {
        let allowed = "a fraction in (0, 1), e.g. 0.19 for 19 %";
        let v = ctx.number("ff", s, allowed)?;
        if (1.0..100.0).contains(&v) {
            return Err(ctx.err(
                "ff",
                format!(
                    "{v} looks like a percentage; ff is a fraction: {}",
                    v / 100.0
                ),
            ));
        }
        if v <= 0.0 || v >= 1.0 {
            return Err(ctx.err("ff", format!("{v}; allowed: {allowed}")));
        }
        Ok(v)
    })?;
    let balls = ctx.opt(get(2), |s| ctx.integer("balls", s).map(|v| v as usize))?;
    let d_m = d_mm * 1e-3;
    match (ff, balls) {
        (None, None) => return Err(ctx.err("ff", "ff and balls are both empty; give at least one")),
        (Some(f), None) => {
            Condition::paper(d_m, Amount::FillFraction(f)).map_err(|e| ctx.err("ff", e.message))?;
        }
        (_, Some(n)) => {
            Condition::paper(d_m, Amount::Balls(n)).map_err(|e| ctx.err("balls", e.message))?;
            if let Some(f) = ff {
                check_balls_ff(d_mm, n, f).map_err(|m| ctx.err("balls", m))?;
            }
        }
    }
    let amplitude_m = ctx.positive("amplitude_mm", get(3), "mm")? * 1e-3;
    let frequency_hz = ctx.positive("frequency_hz", get(4), "Hz")?;
    let treatment_time_s = ctx
        .opt(get(5), |s| ctx.positive("treatment_time_min", s, "min"))?
        .map(|m| m * 60.0);
    let powder = ctx.text("powder", get(6))?;
    let substrate = ctx.text("substrate", get(7))?;
    let value = ctx.positive("adhesion_value", get(8), "in adhesion_unit")?;
    let unit = match get(9) {
        "MPa" => AdhesionUnit::MPa,
        "N" => AdhesionUnit::N,
        s => {
            return Err(ctx.err(
                "adhesion_unit",
                format!("`{s}`; allowed: MPa, N (case as shown)"),
            ))
        }
    };
    let test_method = TestMethod::parse(get(10)).ok_or_else(|| {
        let all: Vec<&str> = TestMethod::ALL.iter().map(|m| m.as_str()).collect();
        ctx.err(
            "test_method",
            format!("`{}`; allowed: {}", get(10), all.join(", ")),
        )
    })?;
    if test_method.unit() != unit {
        return Err(ctx.err(
            "adhesion_unit",
            format!(
                "{unit} does not fit test_method {test_method}, which reports in {}",
                test_method.unit()
            ),
        ));
    }
    let replicates = ctx.opt(get(11), |s| ctx.integer("replicates", s).map(|v| v as u32))?;
    let spread_sd_si = ctx.opt(get(12), |s| {
        let v = ctx.number("spread_sd", s, "a number >= 0 in adhesion_unit")?;
        if v < 0.0 {
            return Err(ctx.err(
                "spread_sd",
                format!("{v}; allowed: a number >= 0 in adhesion_unit"),
            ));
        }
        Ok(v * unit.to_si())
    })?;
    let source = ctx.text("source", get(13))?;
    let is_illustrative = match get(14) {
        "true" => true,
        "false" => false,
        s => return Err(ctx.err("is_illustrative", format!("`{s}`; allowed: true, false"))),
    };
    Ok(AdhesionRecord {
        line: ctx.line,
        d_m,
        ff,
        balls,
        amplitude_m,
        frequency_hz,
        treatment_time_s,
        powder,
        substrate,
        value_si: value * unit.to_si(),
        unit,
        test_method,
        replicates,
        spread_sd_si,
        source,
        is_illustrative,
    })
}

/// Check that all records can go into one fit: one test method (hence one unit).
/// Returns the method; the message lists the lines of each method found.
pub fn single_method(data: &[AdhesionData]) -> Result<TestMethod> {
    let mut by: BTreeMap<TestMethod, Vec<String>> = BTreeMap::new();
    for d in data {
        for r in &d.records {
            by.entry(r.test_method)
                .or_default()
                .push(format!("{}:{}", d.path.display(), r.line));
        }
    }
    match by.len() {
        0 => Err(Error::Missing(
            "no adhesion rows to fit (the file(s) hold only a header and comments)".into(),
        )),
        1 => Ok(*by.keys().next().unwrap()),
        _ => {
            let parts: Vec<String> = by
                .iter()
                .map(|(m, lines)| {
                    let shown: Vec<&str> = lines.iter().take(5).map(|s| s.as_str()).collect();
                    let more = if lines.len() > 5 {
                        format!(" and {} more", lines.len() - 5)
                    } else {
                        String::new()
                    };
                    format!("{m} ({}) at {}{more}", m.unit(), shown.join(", "))
                })
                .collect();
            Err(Error::Incompatible(format!(
                "cannot mix test methods/units in one fit: found {}; split the data and fit one method at a time",
                parts.join("; ")
            )))
        }
    }
}

fn fmt_num(v: f64) -> String {
    // Shortest representation after rounding off conversion noise (12 significant digits).
    let r: f64 = format!("{v:.12e}").parse().unwrap_or(v);
    format!("{r}")
}

/// Render records as CSV with `comment` (may be multi-line) and the schema as `#` lines.
pub fn to_csv_string(records: &[AdhesionRecord], comment: &str) -> Result<String> {
    let mut s = String::new();
    for l in comment
        .lines()
        .chain(std::iter::once(""))
        .chain(SCHEMA_COMMENT.lines())
    {
        s.push('#');
        if !l.is_empty() {
            s.push(' ');
            s.push_str(l);
        }
        s.push('\n');
    }
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.write_record(COLUMNS)?;
    for r in records {
        let to = r.unit.to_si();
        let opt = |v: Option<String>| v.unwrap_or_default();
        w.write_record([
            fmt_num(r.d_m * 1e3),
            opt(r.ff.map(fmt_num)),
            opt(r.balls.map(|b| b.to_string())),
            fmt_num(r.amplitude_m * 1e3),
            fmt_num(r.frequency_hz),
            opt(r.treatment_time_s.map(|t| fmt_num(t / 60.0))),
            r.powder.clone(),
            r.substrate.clone(),
            fmt_num(r.value_si / to),
            r.unit.as_str().to_string(),
            r.test_method.as_str().to_string(),
            opt(r.replicates.map(|n| n.to_string())),
            opt(r.spread_sd_si.map(|v| fmt_num(v / to))),
            r.source.clone(),
            r.is_illustrative.to_string(),
        ])?;
    }
    // A failed flush is the writer's I/O error (same text); the bytes are the text
    // fields, so UTF-8.
    let bytes = w
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))?;
    s.push_str(std::str::from_utf8(&bytes).map_err(Error::CsvText)?);
    Ok(s)
}

/// Write records as CSV atomically (see [`to_csv_string`]).
pub fn write_adhesion_csv(path: &Path, records: &[AdhesionRecord], comment: &str) -> Result<()> {
    let s = to_csv_string(records, comment)?;
    super::io::write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "d_mm,ff,balls,amplitude_mm,frequency_hz,treatment_time_min,powder,substrate,adhesion_value,adhesion_unit,test_method,replicates,spread_sd,source,is_illustrative";

    fn csv_with(rows: &[&str]) -> String {
        let mut s = format!("# comment line 1\n# comment line 2\n{HEADER}\n");
        for r in rows {
            s.push_str(r);
            s.push('\n');
        }
        s
    }

    const GOOD: &str =
        "5,0.19,,40,20,10,HAp,Ti,18.5,MPa,tensile_pull_off_iso13779_4,5,1.2,\"lab A, 2024\",false";

    #[test]
    fn loads_and_converts_to_si() {
        let s = csv_with(&[
            GOOD,
            "",
            "# a comment between rows",
            "1,,15921,40,20,,HAp,Ti,22,MPa,tensile_pull_off_iso13779_4,,,lab A,false",
        ]);
        let r = parse_adhesion_csv(s.as_bytes(), "t.csv").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].line, 4);
        assert_eq!(r[0].value_si, 18.5e6);
        assert_eq!(r[0].spread_sd_si, Some(1.2e6));
        assert_eq!(r[0].treatment_time_s, Some(600.0));
        assert_eq!(r[0].source, "lab A, 2024");
        assert!((r[0].d_m - 5e-3).abs() < 1e-15);
        assert_eq!(r[1].line, 7);
        assert_eq!(r[1].balls, Some(15921));
        assert_eq!(r[1].ff, None);
    }

    /// The malformed-row error of a failed parse (a panic for any other error).
    fn data_err(r: Result<Vec<AdhesionRecord>>) -> DataError {
        match r.unwrap_err() {
            Error::Data(d) => d,
            e => panic!("not a DataError: {e}"),
        }
    }

    fn err_of(row: &str) -> DataError {
        let s = csv_with(&[GOOD, row]);
        data_err(parse_adhesion_csv(s.as_bytes(), "data/x.csv"))
    }

    #[test]
    fn errors_name_file_line_field_and_allowed() {
        let e = err_of("5,19,,40,20,10,HAp,Ti,18.5,MPa,tensile_pull_off_iso13779_4,5,1.2,x,false");
        assert_eq!(
            (e.file.as_str(), e.line, e.field.as_str()),
            ("data/x.csv", 5, "ff")
        );
        assert!(e.message.contains("0.19"), "{e}");
        let e =
            err_of("5,0.19,,40,20,10,HAp,Ti,18.5,GPa,tensile_pull_off_iso13779_4,5,1.2,x,false");
        assert_eq!(e.field, "adhesion_unit");
        assert!(e.message.contains("MPa, N"), "{e}");
        let e = err_of("5,0.19,,40,20,10,HAp,Ti,18.5,MPa,pull,5,1.2,x,false");
        assert_eq!(e.field, "test_method");
        assert!(e.message.contains("tensile_astm_f1147"), "{e}");
        let e = err_of("5,0.19,,40,20,10,HAp,Ti,18.5,N,tensile_astm_f1147,5,1.2,x,false");
        assert_eq!(e.field, "adhesion_unit");
        let e = err_of("5,,,40,20,10,HAp,Ti,18.5,MPa,tensile_astm_f1147,5,1.2,x,false");
        assert_eq!(e.field, "ff");
        let e = err_of("5,0.19,300,40,20,10,HAp,Ti,18.5,MPa,tensile_astm_f1147,5,1.2,x,false");
        assert_eq!(e.field, "balls");
        let e = err_of("abc,0.19,,40,20,10,HAp,Ti,18.5,MPa,tensile_astm_f1147,5,1.2,x,false");
        assert_eq!(e.field, "d_mm");
        let e = err_of("5,0.19,,40,20,10,HAp,Ti,18.5,MPa,tensile_astm_f1147,5,1.2,x,yes");
        assert_eq!(e.field, "is_illustrative");
        assert!(e.message.contains("true, false"));
        let e = err_of("5,0.19,,40,20,10,HAp,Ti,18.5,MPa,tensile_astm_f1147,5,1.2,,false");
        assert_eq!(e.field, "source");
        let e = err_of("5,0.19,,40,20,10,HAp,Ti,-3,MPa,tensile_astm_f1147,5,1.2,x,false");
        assert_eq!(e.field, "adhesion_value");
        let e = err_of("5,0.19,,40,20");
        assert_eq!((e.line, e.field.as_str()), (5, "*"));
        assert!(e.to_string().starts_with("data/x.csv:5: column `*`"), "{e}");
    }

    #[test]
    fn header_errors() {
        let s = "d_mm,ff\n5,0.19\n";
        let e = data_err(parse_adhesion_csv(s.as_bytes(), "h.csv"));
        assert_eq!((e.line, e.field.as_str()), (1, "balls"));
        let s = format!("{HEADER},colour\n");
        let e = data_err(parse_adhesion_csv(s.as_bytes(), "h.csv"));
        assert_eq!(e.field, "colour");
        assert!(parse_adhesion_csv(b"# only comments\n", "h.csv").is_err());
    }

    #[test]
    fn refuses_mixed_methods() {
        let s = csv_with(&[
            GOOD,
            "5,0.19,,40,20,10,HAp,Ti,12,N,scratch_critical_load,5,1.2,x,false",
        ]);
        let records = parse_adhesion_csv(s.as_bytes(), "m.csv").unwrap();
        let d = AdhesionData {
            path: "m.csv".into(),
            sha256: String::new(),
            records,
        };
        let e = single_method(std::slice::from_ref(&d))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cannot mix") && e.contains("m.csv:4") && e.contains("m.csv:5"),
            "{e}"
        );
        let one = AdhesionData {
            records: d.records[..1].to_vec(),
            ..d
        };
        assert_eq!(
            single_method(&[one]).unwrap(),
            TestMethod::TensilePullOffIso13779_4
        );
    }

    #[test]
    fn writer_round_trips() {
        let s = csv_with(&[GOOD]);
        let r = parse_adhesion_csv(s.as_bytes(), "t.csv").unwrap();
        let out = to_csv_string(&r, "written by a test\nsecond line").unwrap();
        assert!(out.starts_with("# written by a test\n# second line\n#\n# bic adhesion data"));
        let mut back = parse_adhesion_csv(out.as_bytes(), "o.csv").unwrap();
        back[0].line = r[0].line;
        assert_eq!(back, r);
    }

    #[test]
    fn shipped_template_parses_and_carries_the_schema() {
        let t = include_str!("../../data/adhesion/template.csv");
        let r = parse_adhesion_csv(t.as_bytes(), "data/adhesion/template.csv").unwrap();
        assert!(r.is_empty());
        for l in SCHEMA_COMMENT.lines() {
            assert!(t.contains(l), "template lacks schema line {l:?}");
        }
    }
}
