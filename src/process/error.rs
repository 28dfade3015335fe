//! The process layer's error type. The variants a caller may act on are typed (a file, a
//! checkpoint's format, the engine, a VTK frame, a condition, feasibility, the substrate
//! map); the rest
//! carry the message the user reads, which names the field or file and what is allowed.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input, or a sweep's files that disagree: the message names the field or file
    /// and what is allowed.
    #[error("{0}")]
    Invalid(String),
    /// Reading or writing a file or directory.
    #[error("{}: {err}", path.display())]
    Io { path: PathBuf, err: std::io::Error },
    /// A checkpoint written in another layout than this bic reads.
    #[error(
        "{}: checkpoint format {found}, this bic reads format {expected}: resume it with the bic that wrote it, or start the run again (remove {})",
        path.display(),
        super::sweep::CHECKPOINT_FILE
    )]
    CheckpointFormat {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    /// A file that is not a checkpoint (empty, or without the checkpoint's tag).
    #[error(
        "{}: not a bic checkpoint ({reason}): nothing was read or changed",
        path.display()
    )]
    NotCheckpoint { path: PathBuf, reason: String },
    /// A checkpoint whose length or checksum disagrees with its header.
    #[error(
        "{}: damaged checkpoint, refused ({reason}); nothing was changed: resume from a copy, or start the run again (remove {})",
        path.display(),
        super::sweep::CHECKPOINT_FILE
    )]
    CheckpointDamaged { path: PathBuf, reason: String },
    /// The engine refused: bad engine input, or a step that blew up.
    #[error(transparent)]
    Dem(#[from] crate::dem::Error),
    /// Writing a VTK frame of the run at `time_s`.
    #[error("VTK frame at t = {time_s} s: {err}")]
    Vtk { time_s: f64, err: std::io::Error },
    #[error(transparent)]
    Condition(#[from] super::condition::ConditionError),
    #[error(transparent)]
    Infeasible(#[from] super::feasibility::Infeasible),
    #[error(transparent)]
    Map(#[from] super::substrate::MapError),
}

/// A step that blew up is the engine's error.
impl From<crate::dem::world::StepError> for Error {
    fn from(e: crate::dem::world::StepError) -> Error {
        Error::Dem(e.into())
    }
}

impl Error {
    /// `path: err`, the message of a failed file operation.
    pub fn io(path: &Path, err: std::io::Error) -> Error {
        Error::Io {
            path: path.to_path_buf(),
            err,
        }
    }
}
