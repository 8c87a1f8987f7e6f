//! Fitting a model's latent PCA on the codes of its training windows (`pita latent`).
//! Apart from [`super::latent`] so that the PCA itself knows nothing of [`Model`].

use super::infer::{InferError, Model};
use super::latent::{FitInfo, LatentError, LatentSpace, STORED_COMPONENTS};
use crate::dataset::windows::{recording_windows, WindowConfig};
use crate::dataset::Recording;

/// Fits the PCA of `model`'s codes of its training windows: the training recordings and
/// stride named in its card (all of `recordings` at the default stride when the card has
/// none). `progress` gets the number of windows encoded per batch.
pub fn fit_model(
    model: &Model,
    recordings: &[Recording],
    progress: &dyn Fn(usize),
) -> Result<LatentSpace, FitError> {
    let data = model.card.data.as_ref();
    let stride = data.map_or(WindowConfig::default().stride, |d| d.window_stride);
    let cfg = WindowConfig {
        length: model.config().t,
        stride,
        ..Default::default()
    };
    let used: Vec<&Recording> = recordings
        .iter()
        .filter(|r| data.is_none_or(|d| d.train_recordings.contains(&r.meta.recording_id)))
        .collect();
    if used.is_empty() {
        return Err(FitError::NoRecordings(
            data.map(|d| d.train_recordings.clone()).unwrap_or_default(),
        ));
    }
    let windows: Vec<_> = used
        .iter()
        .flat_map(|r| recording_windows(r, &cfg))
        .collect();
    let refs: Vec<_> = windows.iter().collect();
    let mut codes = Vec::with_capacity(refs.len());
    for chunk in refs.chunks(256) {
        codes.extend(model.encode_batch(chunk)?);
        progress(chunk.len());
    }
    let fit = FitInfo {
        codes: codes.len(),
        recordings: used.iter().map(|r| r.meta.recording_id).collect(),
        stride,
    };
    Ok(LatentSpace::fit(&codes, STORED_COMPONENTS, fit)?)
}

/// Why [`fit_model`] failed.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("none of the model's training recordings {0:?} is in the data folder")]
    NoRecordings(Vec<u32>),
    #[error(transparent)]
    Infer(#[from] InferError),
    #[error(transparent)]
    Latent(#[from] LatentError),
}
