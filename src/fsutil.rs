//! Atomic file writes: a temporary file beside the target, flushed and synced, then renamed,
//! so that a reader never sees half a file and a failed write leaves no partial output.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A write that failed, with the file it was writing.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", .path.display())]
pub struct WriteError {
    pub path: PathBuf,
    #[source]
    pub source: io::Error,
}

/// `bytes` without a leading UTF-8 byte-order mark (Windows editors write one; the JSON and
/// CSV readers tolerate it).
pub fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// The temporary file [`write_atomic`] writes before renaming: `<name>.tmp` beside `path`.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{name}.tmp"))
}

/// Writes `path` atomically through `write`; on failure the temporary file is removed.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), WriteError> {
    let tmp = temp_path(path);
    let at = |p: &Path| {
        let p = p.to_path_buf();
        move |source| WriteError { path: p, source }
    };
    let result = (|| -> Result<(), WriteError> {
        let file = File::create(&tmp).map_err(at(&tmp))?;
        let mut w = BufWriter::with_capacity(1 << 20, file);
        write(&mut w).map_err(at(&tmp))?;
        {
            // Closed before the rename.
            let file = w.into_inner().map_err(|e| at(&tmp)(e.into_error()))?;
            file.sync_all().map_err(at(&tmp))?;
        }
        fs::rename(&tmp, path).map_err(at(path))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.csv");
        let err = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("out.csv.tmp"), "{err}");
        assert!(!p.exists() && !temp_path(&p).exists());
        write_bytes_atomic(&p, b"whole").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"whole");
        assert!(!temp_path(&p).exists());
    }
}
