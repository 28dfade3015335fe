//! `bic trim` for the design's pinned sweep binary (commit fc585014, checkpoint format 2),
//! built as an example of that commit by bench/design/carry.sh: rewrites DIR/checkpoint.bin
//! without the recorded impacts whose onset precedes the statistics window. At that
//! commit too, every summary, histogram and substrate map takes only impacts with onset >=
//! the window start (output.rs `window_impacts`); only the full impacts_*.csv would list
//! the dropped ones. The run then resumes under the pinned binary as before.
//!   usage: cargo run --release --example trim_checkpoint -- DIR
use bic::process::protocol::{Checkpoint, Phase};
use bic::process::sweep::{CHECKPOINT_FORMAT, CHECKPOINT_MAGIC};

fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).expect("usage: trim_checkpoint DIR"));
    let p = dir.join("checkpoint.bin");
    let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut head = CHECKPOINT_MAGIC.to_vec();
    head.extend_from_slice(&CHECKPOINT_FORMAT.to_le_bytes());
    assert!(bytes.starts_with(&head), "{}: not a format-{CHECKPOINT_FORMAT} checkpoint", p.display());
    let mut c: Checkpoint = bincode::deserialize(&bytes[8..]).expect("checkpoint");
    // Round trip first: the rewrite must be the same bytes when nothing is dropped.
    let mut again = head.clone();
    bincode::serialize_into(&mut again, &c).unwrap();
    assert!(again == bytes, "{}: does not round-trip; left as it is", p.display());
    let dropped = match c.phase {
        Phase::Settle => 0,
        Phase::Vibrate { start_s } | Phase::Done { start_s } => {
            let t0 = start_s + c.protocol.vibration_s - c.protocol.window_s;
            let mut n = 0;
            for rec in [&mut c.recorder.top, &mut c.recorder.bottom] {
                let before = rec.impacts.len();
                rec.impacts.retain(|i| i.onset_s >= t0);
                n += before - rec.impacts.len();
            }
            n
        }
    };
    let mut out = head;
    bincode::serialize_into(&mut out, &c).unwrap();
    bic::io::atomic_write(&p, &out).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    println!(
        "{}: dropped {dropped} impacts before the statistics window; {:.1} MB -> {:.1} MB",
        dir.display(),
        bytes.len() as f64 * 1e-6,
        out.len() as f64 * 1e-6
    );
}
