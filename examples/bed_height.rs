//! The settled height of bic's free-fall fill (`bench/fill/run.sh`): settle N balls of
//! d mm with the default protocol (hertz, seeds 1..=S) and print one CSV row per seed:
//! the top of the highest ball when settling ended, and whether the settling check
//! refused it (the fill jammed above the lid).
//!
//!     cargo run --release --example bed_height -- D_MM N SEEDS [--header]
use bic::dem::law::{LawConfig, LawKind};
use bic::process::condition::{Amount, Condition};
use bic::process::protocol::{Phase, ProcessRun, Protocol};
use std::sync::atomic::AtomicBool;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        eprintln!("usage: bed_height D_MM N SEEDS [--header]");
        std::process::exit(2);
    }
    let parse = |i: usize| -> f64 {
        a[i].parse().unwrap_or_else(|_| {
            eprintln!("not a number: {}", a[i]);
            std::process::exit(2)
        })
    };
    let (d_mm, n, seeds) = (parse(1), parse(2) as usize, parse(3) as u64);
    if a.get(4).is_some_and(|s| s == "--header") {
        println!("d_mm,balls,seed,top_mm,jammed");
    }
    for seed in 1..=seeds {
        let c = Condition::paper(d_mm * 1e-3, Amount::Balls(n)).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        });
        let mut p = Protocol::new(LawConfig::new(LawKind::Hertz));
        p.seed = seed;
        let mut run = ProcessRun::new(c, p).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2)
        });
        let stop = AtomicBool::new(false);
        let (mut top, mut jammed) = (f64::NAN, false);
        while matches!(run.phase, Phase::Settle) {
            let pp = run.world.particles();
            top = (0..pp.len())
                .map(|i| pp.pos[i].z + pp.radius[i])
                .fold(0.0, f64::max);
            if run.advance(200, &stop).is_err() {
                // The settling check refused the fill: its top is above the lid.
                jammed = true;
                break;
            }
        }
        println!("{d_mm},{n},{seed},{:.2},{}", top * 1e3, jammed as u8);
    }
}
