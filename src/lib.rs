//! `bic`: the ball-impact coating toolkit. DEM of balls in a vibrated closed cylinder
//! (`dem`), the coating process built on it (`process`), the adhesion regression
//! (`adhesion`) and charts (`report`).

pub mod adhesion;
#[cfg(feature = "bench")]
pub mod bench;
pub mod consts;
pub mod dem;
pub mod io;
pub mod process;
pub mod report;
