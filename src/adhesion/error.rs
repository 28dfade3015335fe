//! The adhesion layer's error type. Each variant says what kind of failure it is (bad
//! input, a malformed CSV row, a DEM summary that lacks a statistic, inputs that do not
//! go together, a fit that cannot be made, a condition outside the design, a file that
//! cannot be read or parsed, ...); the text is the message the user reads, which names
//! the field or file and what is allowed. Errors with a cause (I/O, JSON) keep it as
//! their `source`, so `{:#}` through `anyhow` prints `message: cause` as before.

use super::data::DataError;
use super::features::Feature;
use super::surface::OutsideDesign;
use crate::process::condition::ConditionError;
use crate::process::feasibility::Infeasible;
use std::path::{Path, PathBuf};

/// `Result` with the adhesion [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: an option, argument or file content outside what is allowed; the
    /// message names the field or file and what is allowed.
    #[error("{0}")]
    Invalid(String),
    /// Nothing to work on: no data file, no adhesion rows, no DEM summaries.
    #[error("{0}")]
    Missing(String),
    /// A malformed row or header of an adhesion CSV (file, line, column).
    #[error(transparent)]
    Data(#[from] DataError),
    /// A feature name that is not one of [`Feature::BASE`] or `fraction_above_<MPa>`.
    #[error(
        "unknown feature `{0}`; known: {}, fraction_above_<MPa>",
        base_feature_names()
    )]
    UnknownFeature(String),
    /// A DEM summary (or a node or statistics made from summaries) that lacks a
    /// statistic or holds an unusable one: the message names the file and the key.
    #[error("{0}")]
    Summary(String),
    /// Inputs that cannot go into one fit, surface or prediction: mixed test methods,
    /// contact laws / area definitions or vibrations.
    #[error("{0}")]
    Incompatible(String),
    /// Adhesion rows with no DEM summary at their condition (each listed).
    #[error("{0}")]
    Unmatched(String),
    /// A regression that cannot be fitted (constant or collinear features, a singular
    /// system, no evaluable candidate) or that gives no finite answer.
    #[error("{0}")]
    Fit(String),
    /// DEM nodes that do not span an area in (ln d, ff).
    #[error("{0}")]
    Degenerate(String),
    /// A query outside the simulated design.
    #[error(transparent)]
    OutsideDesign(#[from] OutsideDesign),
    /// A condition that is not valid (d, amount).
    #[error(transparent)]
    Condition(#[from] ConditionError),
    /// A condition that does not fit the chamber.
    #[error(transparent)]
    Infeasible(#[from] Infeasible),
    /// A fresh simulation's process layer failed (`bic predict --simulate`).
    #[error(transparent)]
    Process(#[from] crate::process::Error),
    /// A fresh simulation stopped before its end; with its checkpoint directory when it
    /// kept one.
    #[error("{}", interrupted_message(checkpoint_dir.as_deref()))]
    Interrupted { checkpoint_dir: Option<PathBuf> },
    /// Reading or writing a file or directory: `action path hint`, e.g. "cannot read
    /// models/adhesion.json".
    #[error("{action} {}{hint}", path.display())]
    Io {
        action: String,
        path: PathBuf,
        hint: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// JSON that is not the document it should be (an artifact, a DEM summary); the
    /// message names it.
    #[error("{message}")]
    Json {
        message: String,
        #[source]
        source: serde_json::Error,
    },
    /// An artifact written under another schema than this bic reads.
    #[error("{origin} has schema {found}, this bic reads {expected}: rerun `bic fit`")]
    Schema {
        origin: String,
        found: String,
        expected: String,
    },
    /// A file that is not UTF-8 text.
    #[error("{file}: not UTF-8 text")]
    NotUtf8 {
        file: String,
        #[source]
        source: std::str::Utf8Error,
    },
    /// Writing CSV in memory.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// The CSV writer's output is not UTF-8 (it writes text fields only: not expected).
    #[error(transparent)]
    CsvText(std::str::Utf8Error),
}

impl Error {
    /// `action path`, the message of a failed file operation.
    pub fn io(action: impl Into<String>, path: &Path, source: std::io::Error) -> Error {
        Error::Io {
            action: action.into(),
            path: path.to_path_buf(),
            hint: "",
            source,
        }
    }
}

fn base_feature_names() -> String {
    let names: Vec<String> = Feature::BASE.iter().map(|f| f.name()).collect();
    names.join(", ")
}

fn interrupted_message(checkpoint_dir: Option<&Path>) -> String {
    match checkpoint_dir {
        Some(dir) => format!(
            "interrupted; resume with bic simulate --resume {}",
            dir.display()
        ),
        None => {
            "interrupted: no checkpoint without an output directory (--out DIR keeps one)".into()
        }
    }
}
