//! The report's error type for the inputs every chart shares (the bundled font, the DEM
//! results, the model artifacts). They are loaded once and cached, so the error is
//! `Clone`: causes are shared behind an `Arc` and kept as the `source`, so `{:#}`
//! through `anyhow` prints `message: cause` as before.

use super::inputs::{FIT_CMD, SWEEP_CMD};
use std::sync::Arc;

/// `Result` with the report [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Clone, Debug, thiserror::Error)]
pub enum Error {
    /// The bundled font does not parse.
    #[error("the bundled font assets/fonts/DejaVuSans.ttf is not a valid TTF")]
    Font,
    /// The DEM results under `data/dem` could not be loaded (the message names the
    /// folder or file and the command that writes it).
    #[error(transparent)]
    Dem(Arc<dyn std::error::Error + Send + Sync>),
    /// A model artifact (`models/*.json`) that is not there: the commands that make it.
    #[error("{rel} ({what}) not found: run `{FIT_CMD}` to produce it (after `{SWEEP_CMD}`)")]
    MissingArtifact {
        rel: &'static str,
        what: &'static str,
    },
    /// A model artifact that cannot be read or parsed.
    #[error("{rel}")]
    Artifact {
        rel: &'static str,
        #[source]
        source: Arc<crate::adhesion::Error>,
    },
}

impl Error {
    /// The DEM results' load error, its context chain kept.
    pub fn dem(e: anyhow::Error) -> Error {
        let boxed: Box<dyn std::error::Error + Send + Sync> = e.into();
        Error::Dem(Arc::from(boxed))
    }
}
