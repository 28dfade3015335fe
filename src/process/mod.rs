//! The ball impact process on top of the DEM engine: operating conditions, protocol,
//! recording of substrate contacts, sweeps.

pub mod condition;
