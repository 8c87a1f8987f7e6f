//! Files in and out, the same way for every reader and writer: atomic writes (a temporary
//! file beside the target, flushed and synced, then renamed, so that a reader never sees
//! half a file and a failed write leaves no partial output), the overwrite guard, and one
//! JSON reader whose errors name the file, line and column.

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

/// A JSON file that could not be read or parsed, with where.
#[derive(Debug, thiserror::Error)]
pub enum JsonError {
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    #[error("{}: line {line}, column {column}: {message}", .path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
}

/// Reads and parses the JSON file `path` (a leading byte-order mark tolerated).
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, JsonError> {
    let bytes = fs::read(path).map_err(|source| JsonError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_json(&bytes, path)
}

/// Parses JSON `bytes` read from `path` (which names them in errors; a leading byte-order
/// mark tolerated).
pub fn parse_json<T: serde::de::DeserializeOwned>(
    bytes: &[u8],
    path: &Path,
) -> Result<T, JsonError> {
    serde_json::from_slice(strip_bom(bytes)).map_err(|e| JsonError::Parse {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

/// An output file that exists and was not to be replaced.
#[derive(Debug, thiserror::Error)]
#[error("{}: exists (use --force to overwrite)", .0.display())]
pub struct Exists(pub PathBuf);

/// Refuses to replace an existing `path` unless `force`.
pub fn guard_overwrite(path: &Path, force: bool) -> Result<(), Exists> {
    if path.exists() && !force {
        return Err(Exists(path.to_path_buf()));
    }
    Ok(())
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

    #[test]
    fn json_errors_name_file_line_and_column_and_tolerate_a_bom() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.json");
        fs::write(&p, b"\xEF\xBB\xBF{\"a\": 1}").unwrap();
        let v: serde_json::Value = read_json(&p).unwrap();
        assert_eq!(v["a"], 1);
        fs::write(&p, b"{\n  \"a\": 1,\n  \"b\": }").unwrap();
        let err = read_json::<serde_json::Value>(&p).unwrap_err().to_string();
        assert!(err.contains("x.json: line 3, column"), "{err}");
        let err = read_json::<serde_json::Value>(&dir.path().join("none.json")).unwrap_err();
        assert!(matches!(err, JsonError::Io { .. }), "{err}");
    }

    #[test]
    fn guard_refuses_an_existing_file_unless_forced() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.json");
        guard_overwrite(&p, false).unwrap();
        fs::write(&p, b"{}").unwrap();
        let err = guard_overwrite(&p, false).unwrap_err().to_string();
        assert!(err.contains("out.json: exists"), "{err}");
        guard_overwrite(&p, true).unwrap();
    }
}
