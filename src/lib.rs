//! `bic`: the ball-impact coating toolkit. DEM of balls in a vibrated closed cylinder
//! (`dem`), the coating process built on it (`process`), the adhesion regression
//! (`adhesion`) and charts (`report`).
//!
//! `unsafe` lives in three files: the thread team (`dem::team`), the lane passes'
//! dispatch (`dem::lane`) and the intrinsics kernels (`dem::simd`); every operation in
//! an `unsafe fn` sits in a block of its own with its SAFETY argument.
#![deny(unsafe_op_in_unsafe_fn)]

pub mod adhesion;
#[cfg(feature = "bench")]
pub mod bench;
pub mod consts;
pub mod dem;
pub mod io;
pub mod process;
pub mod report;
