//! Small file helpers shared by every command that writes results.

use std::fs;
use std::io::Write;
use std::path::Path;

/// Write a file atomically: a temp file in the same directory, fsync, then rename, so a
/// reader never sees a half-written file and an interrupted write leaves the old one
/// (the one writer of the crate: results, checkpoints, artifacts, charts' tables).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    fs::create_dir_all(dir)?;
    let name = path.file_name().and_then(|s| s.to_str()).unwrap_or("out");
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Atomic write of pretty JSON ([`json_bytes`]).
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    atomic_write(path, &json_bytes(value)?)
}

/// The bytes [`write_json`] writes: pretty JSON and a newline (one definition, so the
/// schema's round-trip test checks the writer's own format).
pub fn json_bytes<T: serde::Serialize>(value: &T) -> std::io::Result<Vec<u8>> {
    let mut s = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    s.push('\n');
    Ok(s.into_bytes())
}

/// Lower-case hex SHA-256 of a byte string (row ids, file provenance).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// An exclusive advisory lock on a `.lock` file (`flock`, released by the kernel when the
/// process ends, also on kill -9), held while a run writes its folder: the sweep's rows and
/// `simulate`'s output folders. Dropping it removes the file, then releases the lock; a
/// process that locked a file since removed from its path sees it was replaced and tries
/// again, so two holders never coexist.
#[derive(Debug)]
pub struct FileLock {
    file: fs::File,
    path: std::path::PathBuf,
}

impl FileLock {
    /// Take the lock at `path` (created with its folder), `tries` times 100 ms apart
    /// (another process may probe it for an instant); `Ok(None)`: another process holds it.
    pub fn try_acquire(path: &Path, tries: usize) -> std::io::Result<Option<FileLock>> {
        if let Some(d) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(d)?;
        }
        for k in 0..tries.max(1) {
            let file = fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(path)?;
            match file.try_lock() {
                Ok(()) if same_file(&file, path) => {
                    return Ok(Some(FileLock {
                        file,
                        path: path.to_path_buf(),
                    }))
                }
                // Removed (or replaced) by its last holder meanwhile: lock the new one.
                Ok(()) => continue,
                Err(fs::TryLockError::WouldBlock) => {
                    if k + 1 < tries {
                        std::thread::sleep(std::time::Duration::from_millis(100));
                    }
                }
                Err(fs::TryLockError::Error(e)) => return Err(e),
            }
        }
        Ok(None)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FileLock {
    fn drop(&mut self) {
        // Removed while still held: a waiter that locks the removed file sees it is no
        // longer at the path (`same_file`) and tries again.
        let _ = fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

/// Whether the open `file` is the one now at `path`.
fn same_file(file: &fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// The name of `known` nearest to `word` (a typo of it: at most a third of its letters
/// edited, inserted, dropped or swapped), for "unknown column `sead`; did you mean
/// `seed`?". Case counts as no edit (`Seed` -> `seed`); `None` when nothing is that close.
pub fn nearest_name<'a>(word: &str, known: &[&'a str]) -> Option<&'a str> {
    let w: Vec<char> = word.to_lowercase().chars().collect();
    known
        .iter()
        .map(|k| {
            let c: Vec<char> = k.to_lowercase().chars().collect();
            (edit_distance(&w, &c), *k, c.len())
        })
        .filter(|&(d, k, len)| k != word && 3 * d <= len.max(w.len()))
        .min_by_key(|&(d, _, _)| d)
        .map(|(_, k, _)| k)
}

/// Optimal-string-alignment distance: edits, insertions, deletions and swaps of two
/// neighbours each count 1.
fn edit_distance(a: &[char], b: &[char]) -> usize {
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[a.len()][b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_name_finds_typos_only() {
        let known = ["seed", "vibration_s", "window_s", "d_mm", "ff"];
        assert_eq!(nearest_name("sead", &known), Some("seed"));
        assert_eq!(nearest_name("vibraton_s", &known), Some("vibration_s"));
        assert_eq!(nearest_name("windwo_s", &known), Some("window_s"));
        assert_eq!(nearest_name("SEED", &known), Some("seed"));
        assert_eq!(
            nearest_name("seed", &known),
            None,
            "a known name is no typo"
        );
        assert_eq!(nearest_name("colour", &known), None);
        assert_eq!(nearest_name("", &known), None);
    }

    #[test]
    fn sha256_known_vector() {
        // FIPS 180-2 test vector "abc".
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub").join("a.json");
        atomic_write(&p, b"one").unwrap();
        atomic_write(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let n = fs::read_dir(p.parent().unwrap()).unwrap().count();
        assert_eq!(n, 1, "temp file left behind");
        // A failed rename (onto a directory) leaves no temp file either.
        let d = dir.path().join("sub").join("d");
        fs::create_dir_all(d.join("x")).unwrap();
        assert!(atomic_write(&d, b"three").is_err());
        assert_eq!(fs::read_dir(p.parent().unwrap()).unwrap().count(), 2);
    }

    #[test]
    fn file_lock_excludes_a_second_holder_and_is_removed() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub").join(".run.lock");
        let a = FileLock::try_acquire(&p, 1)
            .unwrap()
            .expect("free lock taken");
        assert!(p.exists());
        // Another open file description of the same file: flock excludes it.
        assert!(FileLock::try_acquire(&p, 2).unwrap().is_none());
        drop(a);
        assert!(!p.exists(), "lock file left behind");
        let b = FileLock::try_acquire(&p, 1).unwrap();
        assert!(b.is_some());
    }
}
