//! The ball impact process on top of the DEM engine: operating conditions, protocol,
//! recording of substrate contacts, summaries, sweeps (one machine or a Slurm job array).

pub mod cbrt;
pub mod condition;
pub mod conditions_csv;
pub mod error;
pub mod feasibility;
pub mod impact_histogram;
pub mod merge;
pub mod output;
pub mod protocol;
pub mod record;
pub mod rows;
pub mod run_dir;
pub mod slurm;
pub mod stats;
pub mod stopping;
pub mod substrate;
pub mod summary_schema;
pub mod sweep;
pub mod vtk;

pub use error::Error;
