//! The one `summary.json` schema (`process::summary_schema`) holds every committed
//! summary to the byte: parsed and written again as the writer writes, each file comes
//! back as it is, so no key, order or number is lost or changed by the types.

use bic::process::summary_schema::Summary;
use std::path::{Path, PathBuf};

fn summaries(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            summaries(&p, out);
        } else if p.file_name().is_some_and(|n| n == "summary.json") {
            out.push(p);
        }
    }
}

#[test]
fn every_committed_summary_round_trips_to_its_bytes() {
    let mut files = vec![];
    summaries(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("data"),
        &mut files,
    );
    files.sort();
    assert!(files.len() >= 200, "{} summaries under data/", files.len());
    let mut seen = [0usize; 3];
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        let s: Summary =
            serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let again = bic::io::json_bytes(&s).unwrap();
        assert!(
            again == bytes,
            "{} is not written back to its bytes",
            f.display()
        );
        seen[0] += usize::from(s.substrate.is_some());
        seen[1] += usize::from(s.top.plastic.is_some());
        seen[2] += usize::from(s.condition.substrate.is_some());
    }
    // The optional blocks are among them, so their keys are checked too.
    assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
}
