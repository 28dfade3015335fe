//! File helpers: SHA-256 provenance and atomic writes (temp file in the same directory,
//! then rename, so a reader never sees a half-written artifact), with the path in errors.

use super::{Error, Result};
use crate::io::sha256_hex;
use std::fs;
use std::path::Path;

/// Read a file and return its contents with its SHA-256.
pub fn read_with_hash(path: &Path) -> Result<(Vec<u8>, String)> {
    let bytes = fs::read(path).map_err(|e| Error::io("cannot read", path, e))?;
    let h = sha256_hex(&bytes);
    Ok((bytes, h))
}

/// [`crate::io::atomic_write`] with the path in the error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::io::atomic_write(path, bytes).map_err(|e| Error::io("cannot write", path, e))
}

/// Serialise `value` as pretty JSON (with a trailing newline) and write it atomically.
pub fn write_json_atomic<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    crate::io::write_json(path, value).map_err(|e| Error::io("cannot write", path, e))
}
