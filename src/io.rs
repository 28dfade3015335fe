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

/// Atomic write of pretty JSON.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let mut s = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    s.push('\n');
    atomic_write(path, s.as_bytes())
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

#[cfg(test)]
mod tests {
    use super::*;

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
