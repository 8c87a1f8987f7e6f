//! Where the studio reads its inputs from: a folder on disk, or named files held in memory.
//!
//! The browser build has no file system: its bundled sample and model are compiled in, and
//! the files a user opens with the browser's picker arrive as bytes. Readers that the app
//! uses (rounD recordings, models, latent spaces) take a [`Files`] so that one code path
//! serves both; file names in errors are `<folder or label>/<name>`.

use std::collections::BTreeMap;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub mod packed;

/// A file's bytes: compiled in (`'static`) or shared.
#[derive(Debug, Clone)]
pub enum Bytes {
    Static(&'static [u8]),
    Shared(Arc<[u8]>),
}

impl std::ops::Deref for Bytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            Bytes::Static(b) => b,
            Bytes::Shared(b) => b,
        }
    }
}

impl From<Vec<u8>> for Bytes {
    fn from(v: Vec<u8>) -> Bytes {
        Bytes::Shared(v.into())
    }
}

impl From<&'static [u8]> for Bytes {
    fn from(v: &'static [u8]) -> Bytes {
        Bytes::Static(v)
    }
}

/// Files in memory under a label (shown where a folder's path would be).
#[derive(Debug, Default)]
pub struct MemFiles {
    pub label: String,
    /// By relative name; `a/b` is file `b` of sub-folder `a`.
    pub files: BTreeMap<String, Bytes>,
}

/// A folder of input files, on disk or in memory. Cheap to clone.
#[derive(Debug, Clone)]
pub enum Files {
    Dir(PathBuf),
    Memory(Arc<MemFiles>),
}

impl Files {
    /// The folder `dir` on disk.
    pub fn dir(dir: impl Into<PathBuf>) -> Files {
        Files::Dir(dir.into())
    }

    /// Files held in memory, by relative name.
    pub fn memory(
        label: impl Into<String>,
        files: impl IntoIterator<Item = (String, Bytes)>,
    ) -> Files {
        Files::Memory(Arc::new(MemFiles {
            label: label.into(),
            files: files.into_iter().collect(),
        }))
    }

    /// The folder on disk, if this is one.
    pub fn as_dir(&self) -> Option<&Path> {
        match self {
            Files::Dir(d) => Some(d),
            Files::Memory(_) => None,
        }
    }

    /// The folder's path or the memory label, for display.
    pub fn label(&self) -> String {
        match self {
            Files::Dir(d) => d.display().to_string(),
            Files::Memory(m) => m.label.clone(),
        }
    }

    /// The short name shown in the app (the folder's last component, or the label).
    pub fn short_label(&self) -> String {
        match self {
            Files::Dir(d) => d
                .file_name()
                .map_or_else(|| d.display().to_string(), |n| n.to_string_lossy().into()),
            Files::Memory(m) => m.label.clone(),
        }
    }

    /// Where file `name` is, for error messages.
    pub fn path_of(&self, name: &str) -> PathBuf {
        match self {
            Files::Dir(d) => d.join(name),
            Files::Memory(m) => Path::new(&m.label).join(name),
        }
    }

    /// The names directly inside (files and sub-folders), sorted.
    pub fn names(&self) -> io::Result<Vec<String>> {
        let mut out: Vec<String> = match self {
            Files::Dir(d) => std::fs::read_dir(d)?
                .filter_map(Result::ok)
                .filter_map(|e| e.file_name().to_str().map(str::to_string))
                .collect(),
            Files::Memory(m) => m
                .files
                .keys()
                .map(|k| k.split('/').next().unwrap_or(k).to_string())
                .collect(),
        };
        out.sort();
        out.dedup();
        Ok(out)
    }

    /// Whether file `name` exists (a file, not a folder).
    pub fn is_file(&self, name: &str) -> bool {
        match self {
            Files::Dir(d) => d.join(name).is_file(),
            Files::Memory(m) => m.files.contains_key(name),
        }
    }

    /// The bytes of file `name`.
    pub fn read(&self, name: &str) -> io::Result<Bytes> {
        match self {
            Files::Dir(d) => std::fs::read(d.join(name)).map(Bytes::from),
            Files::Memory(m) => m.files.get(name).cloned().ok_or_else(|| {
                io::Error::new(io::ErrorKind::NotFound, format!("no file {name:?}"))
            }),
        }
    }

    /// [`Files::read`], with `Ok(None)` when there is no such file (an optional part of a
    /// folder: a model's latent PCA, its attribute directions).
    pub fn read_if_present(&self, name: &str) -> io::Result<Option<Bytes>> {
        match self.read(name) {
            Ok(b) => Ok(Some(b)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// The sub-folder `name`.
    pub fn sub(&self, name: &str) -> Files {
        match self {
            Files::Dir(d) => Files::Dir(d.join(name)),
            Files::Memory(m) => {
                let prefix = format!("{name}/");
                Files::memory(
                    format!("{}/{name}", m.label),
                    m.files.iter().filter_map(|(k, v)| {
                        k.strip_prefix(&prefix).map(|r| (r.to_string(), v.clone()))
                    }),
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_files_list_read_and_nest() {
        let f = Files::memory(
            "bundle",
            [
                ("a.csv".to_string(), Bytes::from(b"x".to_vec())),
                ("m/card.json".to_string(), Bytes::Static(b"{}")),
                ("m/w.bin".to_string(), Bytes::Static(b"1")),
            ],
        );
        assert_eq!(f.names().unwrap(), ["a.csv", "m"]);
        assert!(f.is_file("a.csv") && !f.is_file("m"));
        assert_eq!(&*f.read("a.csv").unwrap(), b"x");
        assert_eq!(f.read("b.csv").unwrap_err().kind(), io::ErrorKind::NotFound);
        let m = f.sub("m");
        assert_eq!(m.names().unwrap(), ["card.json", "w.bin"]);
        assert_eq!(m.path_of("card.json"), Path::new("bundle/m/card.json"));
        assert_eq!(m.short_label(), "bundle/m");
    }

    #[test]
    fn dir_files_read_the_folder() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("x.txt"), b"hi").unwrap();
        std::fs::create_dir(d.path().join("sub")).unwrap();
        let f = Files::dir(d.path());
        assert_eq!(f.names().unwrap(), ["sub", "x.txt"]);
        assert!(f.is_file("x.txt") && !f.is_file("sub"));
        assert_eq!(&*f.read("x.txt").unwrap(), b"hi");
        assert_eq!(f.as_dir(), Some(d.path()));
    }
}
