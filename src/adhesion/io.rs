//! File helpers: SHA-256 provenance and atomic writes (temp file in the same directory,
//! then rename, so a reader never sees a half-written artifact).

use super::{Error, Result};
use sha2::{Digest, Sha256};
use std::fs;
use std::path::Path;

/// Lower-case hex SHA-256 of a byte string.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in digest.iter() {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_known_vector() {
        // FIPS 180-2 test vector "abc".
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
