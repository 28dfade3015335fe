//! Coating adhesion: measured-data schema, DEM summaries, regression of adhesion on DEM
//! contact-stress statistics, the DEM response surface over (d, ff), and predictions.
//!
//! Data flow (one way): `data` (CSV of measured adhesion) + `summary` (DEM `summary.json`
//! files) -> `model` (features, linfa fit, LOO CV, intervals, `models/adhesion.json`) and
//! `surface` (`models/dem_surface.json`) -> `predict` (predict / recommend).
//! `illustrative` makes a clearly labelled, NOT measured dataset from DEM summaries.
//! See `docs/adhesion.md`.
//!
//! Units: SI inside (m, Pa, N, s, J); `_mm` / `_mpa` only in CSV columns, JSON keys and
//! human output.

pub mod coverage;
pub mod data;
pub mod error;
pub mod features;
pub mod gp;
pub mod illustrative;
pub mod io;
pub mod model;
pub mod predict;
pub mod stats;
pub mod suggest;
pub mod summary;
pub mod surface;
pub mod surrogate;

pub use data::{
    load_adhesion_csv, write_adhesion_csv, AdhesionData, AdhesionRecord, AdhesionUnit, TestMethod,
};
pub use error::{Error, Result};
pub use features::Feature;
pub use illustrative::{illustrative_dataset, write_illustrative_csv, IllustrativeLaw};
pub use model::{fit, fit_to_file, AdhesionModel, FitOptions};
pub use predict::{
    load_model, load_models, load_surface, predict, predict_from_summary, predict_simulated,
    recommend, Prediction, RecommendOptions, Recommendation,
};
pub use summary::{load_summaries, parse_summary, LoadedSummary};
pub use surface::{build_surface, surface_to_file, DemSurface, SurfaceIndex};

/// Default location of the fitted adhesion model artifact.
pub const DEFAULT_MODEL_PATH: &str = "models/adhesion.json";
/// Default location of the DEM response-surface artifact.
pub const DEFAULT_SURFACE_PATH: &str = "models/dem_surface.json";
/// The DEM runs `bic fit` builds the shipped surface from (comma-separated): the decision
/// design (hertz, default protocol, 3 seeds a node, one of 1 mm) and the first round
/// `bic suggest --for dem` chose (4 conditions x 3 seeds); data/dem/PROVENANCE.md.
pub const DEFAULT_DEM_DIRS: &str = "data/dem/design/hertz,data/dem/suggest-round1/hertz";

/// [`DEFAULT_DEM_DIRS`] as paths.
pub fn default_dem_dirs() -> Vec<std::path::PathBuf> {
    DEFAULT_DEM_DIRS.split(',').map(Into::into).collect()
}

/// The summaries under each of `dirs`, a relative one taken under `root`.
pub fn load_summaries_in(
    root: &std::path::Path,
    dirs: &[std::path::PathBuf],
) -> Result<Vec<LoadedSummary>> {
    let mut all = Vec::new();
    for d in dirs {
        all.extend(load_summaries(&root.join(d))?);
    }
    Ok(all)
}

/// Banner every human output that uses non-measured data must carry.
pub const ILLUSTRATIVE_BANNER: &str = "ILLUSTRATIVE DATA — not measured";
