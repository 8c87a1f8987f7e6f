//! Finding models: a model is a folder with `card.json`, named by its folder. The bundled
//! ones live in `models/` (under the working directory, else beside the crate); a
//! folder of models (disk or the browser's bundle) lists them by name. The CLI and the app
//! both find, order and load models here.

use std::path::{Path, PathBuf};

use super::infer::Model;
use super::io::{ModelIoError, CARD_FILE};
use crate::files::Files;

/// Why a model could not be found.
#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    #[error(
        "no model {name:?}: not a folder with card.json, nor under models/ (bundled: {})",
        BUNDLED.join(", ")
    )]
    NotFound { name: String },
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: no card.json in it or in its subfolders (expected a model folder)", .0.display())]
    Empty(PathBuf),
    #[error("loading model {}: {source}", .path.display())]
    Load {
        path: PathBuf,
        #[source]
        source: ModelIoError,
    },
}

/// The bundled models, the product's first.
pub const BUNDLED: [&str; 5] = [super::DEFAULT_MODEL, "ae", "action", "pita-rec", "pita-phy"];

/// The folder of the bundled models: `models/` under the working directory, else the
/// crate's.
pub fn bundled_dir() -> PathBuf {
    let local = PathBuf::from("models");
    if local.is_dir() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
    }
}

/// A model given by name (a folder under `models/`, here or beside the crate) or by path:
/// its folder and its name (the folder's name).
pub fn resolve(name: &str) -> Result<(PathBuf, String), CatalogError> {
    let p = PathBuf::from(name);
    let candidates = [
        p.clone(),
        PathBuf::from("models").join(name),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(name),
    ];
    for c in &candidates {
        if c.join(CARD_FILE).is_file() {
            let label = c
                .file_name()
                .map_or_else(|| name.to_string(), |n| n.to_string_lossy().into_owned());
            return Ok((c.clone(), label));
        }
    }
    Err(CatalogError::NotFound {
        name: name.to_string(),
    })
}

/// [`resolve`]s and loads model `name`: the model and its name.
pub fn load(name: &str) -> Result<(Model, String), CatalogError> {
    let (dir, label) = resolve(name)?;
    let m = Model::load(&dir).map_err(|source| CatalogError::Load {
        path: dir.clone(),
        source,
    })?;
    Ok((m, label))
}

/// The model folders named by `paths`: each path is a model folder or holds model
/// folders (those in sorted by name).
pub fn model_dirs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, CatalogError> {
    let mut dirs = Vec::new();
    for p in paths {
        if p.join(CARD_FILE).is_file() {
            dirs.push(p.clone());
            continue;
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .map_err(|source| CatalogError::Io {
                path: p.clone(),
                source,
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|d| d.join(CARD_FILE).is_file())
            .collect();
        if found.is_empty() {
            return Err(CatalogError::Empty(p.clone()));
        }
        found.sort();
        dirs.extend(found);
    }
    Ok(dirs)
}

/// The models in a folder of models (on disk or in memory), by name, sorted.
pub fn names(models: &Files) -> Vec<String> {
    let mut names: Vec<String> = models
        .names()
        .unwrap_or_default()
        .into_iter()
        .filter(|n| models.sub(n).is_file(CARD_FILE))
        .collect();
    names.sort();
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_bundled_models_by_name_and_lists_them() {
        let (dir, name) = resolve(super::super::DEFAULT_MODEL).unwrap();
        assert_eq!(name, super::super::DEFAULT_MODEL);
        assert!(dir.join(CARD_FILE).is_file());
        let err = resolve("no-such-model").unwrap_err().to_string();
        assert!(
            err.contains("no-such-model") && err.contains("pita-smooth"),
            "{err}"
        );
        let listed = names(&Files::dir(bundled_dir()));
        for b in BUNDLED {
            assert!(listed.iter().any(|n| n == b), "{b} not in {listed:?}");
        }
        let dirs = model_dirs(&[bundled_dir()]).unwrap();
        assert_eq!(dirs.len(), listed.len());
        assert!(matches!(
            model_dirs(&[PathBuf::from("src")]),
            Err(CatalogError::Empty(_))
        ));
    }
}
