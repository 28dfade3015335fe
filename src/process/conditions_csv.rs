//! The conditions CSV of a sweep (data/conditions/*.csv), read as strictly as the adhesion
//! CSV (`adhesion::data`): every column known (an unknown one is refused with the nearest
//! known name: a typo such as `sead` would otherwise run every row under the default
//! seed), every value in range, `balls` and `ff` in agreement under the ff convention
//! when both are given, and every error naming `file:line`, the column, the value and what
//! is allowed. `#` lines are comments; values are trimmed.

use super::condition::{check_balls_ff, FF_BALLS_TOLERANCE};
use super::error::Error;
use super::sweep::ConditionRow;
use crate::io::nearest_name;
use std::path::Path;

/// The columns of a conditions file, in their usual order. `name`, `series` and `d_mm`
/// are required; a row gives `balls` or `ff` (or both, in agreement); the rest override
/// the sweep's protocol for the row when not empty.
pub const COLUMNS: [&str; 11] = [
    "name",
    "series",
    "d_mm",
    "balls",
    "ff",
    "vibration_s",
    "window_s",
    "steps_per_contact",
    "settle_steps_per_contact",
    "seed",
    // Why the row is there (`bic suggest` writes it); free text, not used by the run.
    "reason",
];

/// The columns every conditions file must have.
pub const REQUIRED: [&str; 3] = ["name", "series", "d_mm"];

/// Read a conditions file (see [`parse_conditions`]).
pub fn read_conditions(path: &Path) -> Result<Vec<ConditionRow>, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_conditions(&bytes, &path.display().to_string())
}

/// `file:line: column `c`: message`, the one shape of this parser's errors.
fn at(file: &str, line: u64, column: &str, message: impl std::fmt::Display) -> Error {
    Error::Invalid(format!("{file}:{line}: column `{column}`: {message}"))
}

/// Parse conditions CSV bytes; `file` names the source in the errors.
pub fn parse_conditions(bytes: &[u8], file: &str) -> Result<Vec<ConditionRow>, Error> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(bytes);
    let header = rdr
        .headers()
        .map_err(|e| Error::Invalid(format!("{file}: {e}")))?
        .clone();
    // The header's line: the first that is neither blank nor a comment.
    let header_line = bytes
        .split(|&b| b == b'\n')
        .position(|l| !l.trim_ascii().is_empty() && !l.starts_with(b"#"))
        .map_or(1, |i| i as u64 + 1);
    let names: Vec<&str> = header.iter().collect();
    if names.iter().all(|n| n.is_empty()) {
        return Err(Error::Invalid(format!(
            "{file}: no header row; expected the columns {}",
            COLUMNS.join(",")
        )));
    }
    for (i, n) in names.iter().enumerate() {
        if !COLUMNS.contains(n) {
            let hint = nearest_name(n, &COLUMNS)
                .map(|c| format!("did you mean `{c}`? "))
                .unwrap_or_default();
            return Err(at(
                file,
                header_line,
                n,
                format!(
                    "unknown column (header field {}); {hint}allowed columns: {}",
                    i + 1,
                    COLUMNS.join(", ")
                ),
            ));
        }
        if names[..i].contains(n) {
            return Err(at(
                file,
                header_line,
                n,
                "column appears twice in the header",
            ));
        }
    }
    for r in REQUIRED {
        if !names.contains(&r) {
            return Err(at(
                file,
                header_line,
                r,
                format!(
                    "missing from the header (required: {}; leave optional values empty)",
                    REQUIRED.join(", ")
                ),
            ));
        }
    }
    let col = |c: &str| names.iter().position(|n| *n == c);
    let idx: Vec<Option<usize>> = COLUMNS.iter().map(|c| col(c)).collect();
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| Error::Invalid(format!("{file}: {e}")))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.iter().all(|f| f.is_empty()) {
            continue;
        }
        if rec.len() != names.len() {
            return Err(at(
                file,
                line,
                "*",
                format!(
                    "row has {} fields but the header has {}; quote fields that contain commas",
                    rec.len(),
                    names.len()
                ),
            ));
        }
        let get = |k: usize| idx[k].and_then(|i| rec.get(i)).unwrap_or("");
        out.push(parse_row(&get, file, line)?);
    }
    Ok(out)
}

fn number(file: &str, line: u64, column: &str, s: &str, allowed: &str) -> Result<f64, Error> {
    let v: f64 = s.parse().map_err(|_| {
        at(
            file,
            line,
            column,
            format!("`{s}` is not a number; allowed: {allowed}"),
        )
    })?;
    if !v.is_finite() {
        return Err(at(
            file,
            line,
            column,
            format!("`{s}` is not finite; allowed: {allowed}"),
        ));
    }
    Ok(v)
}

/// A value `>= min` (`> min` when not `inclusive`), or empty.
fn opt_at_least(
    file: &str,
    line: u64,
    column: &str,
    s: &str,
    min: f64,
    inclusive: bool,
    unit: &str,
) -> Result<Option<f64>, Error> {
    if s.is_empty() {
        return Ok(None);
    }
    let allowed = format!(
        "a number {} {min}{unit}",
        if inclusive { ">=" } else { ">" }
    );
    let v = number(file, line, column, s, &allowed)?;
    if v < min || (!inclusive && v == min) {
        return Err(at(file, line, column, format!("{v}; allowed: {allowed}")));
    }
    Ok(Some(v))
}

fn parse_row<'a>(
    get: &dyn Fn(usize) -> &'a str,
    file: &str,
    line: u64,
) -> Result<ConditionRow, Error> {
    let name = get(0).to_string();
    if name.is_empty() {
        return Err(at(
            file,
            line,
            "name",
            "empty; allowed: a folder name (non-empty, no '/', not starting with '.')",
        ));
    }
    let d_mm = opt_at_least(file, line, "d_mm", get(2), 0.0, false, " mm")?
        .ok_or_else(|| at(file, line, "d_mm", "empty; allowed: a number > 0 mm"))?;
    let balls = match get(3) {
        "" => None,
        s => match s.parse::<usize>() {
            Ok(n) if n >= 1 => Some(n),
            _ => {
                return Err(at(
                    file,
                    line,
                    "balls",
                    format!("`{s}`; allowed: an integer >= 1 (or empty, to use ff)"),
                ))
            }
        },
    };
    let ff = match get(4) {
        "" => None,
        s => {
            let allowed = "a fraction in (0, 1), e.g. 0.19 for 19 % (or empty, to use balls)";
            let v = number(file, line, "ff", s, allowed)?;
            if (1.0..100.0).contains(&v) {
                return Err(at(
                    file,
                    line,
                    "ff",
                    format!(
                        "{v} looks like a percentage; ff is a fraction: {}",
                        v / 100.0
                    ),
                ));
            }
            if v <= 0.0 || v >= 1.0 {
                return Err(at(file, line, "ff", format!("{v}; allowed: {allowed}")));
            }
            Some(v)
        }
    };
    match (balls, ff) {
        (None, None) => {
            return Err(at(
                file,
                line,
                "balls",
                format!("balls and ff are both empty in row `{name}`; give one (or both, agreeing within {:.0} %)", 100.0 * FF_BALLS_TOLERANCE),
            ))
        }
        (Some(n), Some(f)) => {
            check_balls_ff(d_mm, n, f).map_err(|m| at(file, line, "balls", m))?;
        }
        _ => {}
    }
    let vibration_s = opt_at_least(file, line, "vibration_s", get(5), 0.0, false, " s")?;
    let window_s = opt_at_least(file, line, "window_s", get(6), 0.0, false, " s")?;
    if let (Some(v), Some(w)) = (vibration_s, window_s) {
        if w > v {
            return Err(at(
                file,
                line,
                "window_s",
                format!("{w} s is longer than vibration_s = {v} s; allowed: 0 < window_s <= vibration_s"),
            ));
        }
    }
    let steps_per_contact = opt_at_least(file, line, "steps_per_contact", get(7), 1.0, true, "")?;
    let settle_steps_per_contact = opt_at_least(
        file,
        line,
        "settle_steps_per_contact",
        get(8),
        1.0,
        true,
        "",
    )?;
    let seed = match get(9) {
        "" => None,
        s => Some(s.parse::<u64>().map_err(|_| {
            at(
                file,
                line,
                "seed",
                format!(
                    "`{s}`; allowed: an integer 0..={} (or empty: the sweep's --seed)",
                    u64::MAX
                ),
            )
        })?),
    };
    Ok(ConditionRow {
        name,
        series: get(1).to_string(),
        d_mm,
        balls,
        ff,
        vibration_s,
        window_s,
        steps_per_contact,
        settle_steps_per_contact,
        seed,
        reason: Some(get(10).to_string()).filter(|r| !r.is_empty()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "name,series,d_mm,balls,ff,vibration_s,window_s,steps_per_contact,settle_steps_per_contact,seed";

    fn parse(text: &str) -> Result<Vec<ConditionRow>, Error> {
        parse_conditions(text.as_bytes(), "c.csv")
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn unknown_columns_name_the_nearest() {
        for (typo, near) in [
            ("sead", "seed"),
            ("vibraton_s", "vibration_s"),
            ("d_nm", "d_mm"),
        ] {
            let h = HEADER.replace(near, typo);
            let e = err(&format!("# c\n{h}\nr,s,5,20,,,,,,1\n"));
            assert!(e.starts_with("c.csv:2: column `"), "{e}");
            assert!(e.contains(&format!("`{typo}`: unknown column")), "{e}");
            assert!(e.contains(&format!("did you mean `{near}`?")), "{e}");
        }
        // A column unlike any known one gets the list only.
        let e = err(&format!("{HEADER},colour\nr,s,5,20,,,,,,1,red\n"));
        assert!(
            e.contains("`colour`: unknown column") && !e.contains("did you mean"),
            "{e}"
        );
        let e = err(&format!("{HEADER},seed\n"));
        assert!(e.contains("`seed`: column appears twice"), "{e}");
        let e = err("name,series,balls\nr,s,20\n");
        assert!(e.contains("`d_mm`: missing from the header"), "{e}");
    }

    #[test]
    fn values_are_checked_with_line_column_and_range() {
        for (row, column, allowed) in [
            ("r,s,-5,20,,,,,,", "d_mm", "> 0 mm"),
            ("r,s,abc,20,,,,,,", "d_mm", "not a number"),
            ("r,s,inf,20,,,,,,", "d_mm", "not finite"),
            ("r,s,5,0,,,,,,", "balls", "integer >= 1"),
            ("r,s,5,2.5,,,,,,", "balls", "integer >= 1"),
            ("r,s,5,,19,,,,,", "ff", "percentage"),
            ("r,s,5,,-0.1,,,,,", "ff", "(0, 1)"),
            ("r,s,5,,,,,,,", "balls", "both empty"),
            ("r,s,5,20,,0,,,,", "vibration_s", "> 0 s"),
            ("r,s,5,20,,0.1,0.2,,,", "window_s", "<= vibration_s"),
            ("r,s,5,20,,,,0.5,,", "steps_per_contact", ">= 1"),
            (
                "r,s,5,20,,,,,NaN,",
                "settle_steps_per_contact",
                "not finite",
            ),
            ("r,s,5,20,,,,,,-1", "seed", "0..="),
            ("r,s,5,20,,,,,", "*", "fields but the header has 10"),
            (",s,5,20,,,,,,", "name", "empty"),
        ] {
            let e = err(&format!(
                "# c\n\n{HEADER}\n# a comment\nok,s,5,20,,,,,,\n{row}\n"
            ));
            assert!(
                e.starts_with(&format!("c.csv:6: column `{column}`: ")),
                "{row}: {e}"
            );
            assert!(e.contains(allowed), "{row}: {e}");
        }
    }

    #[test]
    fn balls_and_ff_must_agree_within_the_convention() {
        // 127 balls of 5 mm are ff = 0.19 (the convention's pairing).
        let ok = parse(&format!("{HEADER}\nr,s,5,127,0.19,,,,,\n")).unwrap();
        assert_eq!((ok[0].balls, ok[0].ff), (Some(127), Some(0.19)));
        let e = err(&format!("{HEADER}\nr,s,5,127,0.30,,,,,\n"));
        assert!(e.starts_with("c.csv:2: column `balls`: "), "{e}");
        assert!(e.contains("ff = 0.3") && e.contains("10 %"), "{e}");
    }

    #[test]
    fn shipped_conditions_files_load() {
        for f in [
            "data/conditions/paper_table2.csv",
            "data/conditions/design.csv",
        ] {
            let rows = read_conditions(Path::new(f)).unwrap_or_else(|e| panic!("{e}"));
            assert!(!rows.is_empty(), "{f}");
        }
    }
}
