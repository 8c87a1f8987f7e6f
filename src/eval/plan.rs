//! Planning an evaluation from the models' cards: the models in the paper's order, the
//! validation recordings they share (or those asked for), the window stride, the
//! validation windows cut from them and the training windows the draws' novelty is
//! measured against.

use std::path::{Path, PathBuf};

use super::suite::Entry;
use crate::dataset::windows::{recording_windows, Window, WindowConfig};
use crate::dataset::Recording;
use crate::model::Variant;

/// Why an evaluation cannot be planned.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("no model to evaluate")]
    NoModels,
    #[error("{}: its card names no training data; choose recordings with --recordings", .0.display())]
    NoData(PathBuf),
    #[error(
        "{} validates on recordings {found:?} but {} on {expected:?}; choose with --recordings",
        .model.display(), .first.display()
    )]
    Disagree {
        model: PathBuf,
        found: Option<Vec<u32>>,
        first: PathBuf,
        expected: Vec<u32>,
    },
    #[error("{}: recordings {missing:?} not found (the models validate on {recordings:?})", .data.display())]
    Missing {
        data: PathBuf,
        missing: Vec<u32>,
        recordings: Vec<u32>,
    },
    #[error("{}: recordings {recordings:?} have no full-length vehicle windows", .data.display())]
    NoWindows { data: PathBuf, recordings: Vec<u32> },
}

/// What an evaluation runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The recordings whose windows are evaluated.
    pub recordings: Vec<u32>,
    /// The first model's training recordings (for the draws' nearest training window).
    pub train_recordings: Vec<u32>,
    pub window_stride: usize,
}

/// Sorts models (each with its folder) in the paper's order (`ae`, `action`, `pita`),
/// then by folder.
pub fn order(entries: &mut [(PathBuf, Entry)]) {
    entries.sort_by_key(|(d, e)| {
        let v = e.model.config().variant;
        (Variant::ALL.iter().position(|&x| x == v), d.clone())
    });
}

impl Plan {
    /// The plan for `entries` (ordered, each with its folder): the validation recordings
    /// of their cards, which must agree, unless `recordings` are given; the first card's
    /// stride (50 without one) unless `stride` is given.
    pub fn new(
        entries: &[(PathBuf, Entry)],
        recordings: Option<&[u32]>,
        stride: Option<usize>,
    ) -> Result<Plan, PlanError> {
        let (first_dir, first) = entries.first().ok_or(PlanError::NoModels)?;
        let data_of = |e: &Entry| e.model.card.data.clone();
        let first_data = data_of(first);
        let recordings = match (recordings, &first_data) {
            (Some(r), _) => r.to_vec(),
            (None, None) => return Err(PlanError::NoData(first_dir.clone())),
            (None, Some(f)) => {
                for (d, e) in &entries[1..] {
                    let v = data_of(e).map(|x| x.validation_recordings);
                    if v.as_ref() != Some(&f.validation_recordings) {
                        return Err(PlanError::Disagree {
                            model: d.clone(),
                            found: v,
                            first: first_dir.clone(),
                            expected: f.validation_recordings.clone(),
                        });
                    }
                }
                f.validation_recordings.clone()
            }
        };
        Ok(Plan {
            recordings,
            train_recordings: first_data
                .as_ref()
                .map(|f| f.train_recordings.clone())
                .unwrap_or_default(),
            window_stride: stride.unwrap_or(first_data.map_or(50, |f| f.window_stride.max(1))),
        })
    }

    /// How windows are cut.
    pub fn window_config(&self) -> WindowConfig {
        WindowConfig {
            stride: self.window_stride,
            ..Default::default()
        }
    }

    /// The validation windows of `recs` (read from `data`), evenly thinned to at most
    /// `max_windows` (0 or None: all). Every planned recording must be there, and give a
    /// window.
    pub fn windows(
        &self,
        recs: &[Recording],
        data: &Path,
        max_windows: Option<usize>,
    ) -> Result<Vec<Window>, PlanError> {
        let missing: Vec<u32> = self
            .recordings
            .iter()
            .copied()
            .filter(|id| !recs.iter().any(|r| r.meta.recording_id == *id))
            .collect();
        if !missing.is_empty() {
            return Err(PlanError::Missing {
                data: data.to_path_buf(),
                missing,
                recordings: self.recordings.clone(),
            });
        }
        let wcfg = self.window_config();
        let mut windows: Vec<Window> = recs
            .iter()
            .filter(|r| self.recordings.contains(&r.meta.recording_id))
            .flat_map(|r| recording_windows(r, &wcfg))
            .collect();
        if let Some(m) = max_windows.filter(|m| *m > 0 && windows.len() > *m) {
            let n = windows.len();
            windows = (0..m).map(|i| windows[i * n / m].clone()).collect();
        }
        if windows.is_empty() {
            return Err(PlanError::NoWindows {
                data: data.to_path_buf(),
                recordings: self.recordings.clone(),
            });
        }
        Ok(windows)
    }

    /// The training windows among `pool` (empty when none of the training recordings is
    /// there).
    pub fn train_windows(&self, pool: &[Recording]) -> Vec<Window> {
        let wcfg = self.window_config();
        pool.iter()
            .filter(|r| self.train_recordings.contains(&r.meta.recording_id))
            .flat_map(|r| recording_windows(r, &wcfg))
            .collect()
    }
}
