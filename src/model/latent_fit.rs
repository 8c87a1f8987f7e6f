//! Fitting a model's latent PCA on the codes of its training windows (`pita latent`, and
//! the end of `pita train`), and the attribute directions beside it ([`super::directions`]).
//! Apart from [`super::latent`] so that the PCA itself knows nothing of [`Model`].

use std::collections::HashMap;

use super::directions::{Directions, Sample};
use super::infer::{InferError, Model};
use super::latent::{FitInfo, LatentError, LatentSpace, STORED_COMPONENTS};
use crate::attributes::{self, Roundabout};
use crate::dataset::windows::{recording_windows, Window, WindowConfig};
use crate::dataset::Recording;

/// Fits the PCA of `model`'s codes of its training windows: the training recordings and
/// stride named in its card (all of `recordings` at the default stride when the card has
/// none). `progress` gets the number of windows encoded per batch.
pub fn fit_model(
    model: &Model,
    recordings: &[Recording],
    progress: &dyn Fn(usize),
) -> Result<LatentSpace, FitError> {
    Ok(fit_with_attributes(model, recordings, &HashMap::new(), progress)?.0)
}

/// [`fit_model`], and the attribute directions on the same codes: the attributes of each
/// training window measured on its recorded positions with the roundabout of its location
/// (`roads`, by locationId; windows of other locations are left out of the directions).
/// None when no window has a roundabout.
pub fn fit_with_attributes(
    model: &Model,
    recordings: &[Recording],
    roads: &HashMap<u32, Roundabout>,
    progress: &dyn Fn(usize),
) -> Result<(LatentSpace, Option<Directions>), FitError> {
    let (windows, codes, fit) = training_codes(model, recordings, progress)?;
    let space = LatentSpace::fit(&codes, STORED_COMPONENTS, fit)?;
    let directions = directions_on(&space, &windows, &codes, roads);
    Ok((space, directions))
}

/// The attribute directions of `space` (the model's stored PCA, kept as it is) on the
/// codes of the model's training windows.
pub fn fit_directions(
    model: &Model,
    space: &LatentSpace,
    recordings: &[Recording],
    roads: &HashMap<u32, Roundabout>,
    progress: &dyn Fn(usize),
) -> Result<Option<Directions>, FitError> {
    let (windows, codes, _) = training_codes(model, recordings, progress)?;
    Ok(directions_on(space, &windows, &codes, roads))
}

fn directions_on(
    space: &LatentSpace,
    windows: &[Window],
    codes: &[Vec<f32>],
    roads: &HashMap<u32, Roundabout>,
) -> Option<Directions> {
    let k = space.k();
    let samples: Vec<Sample> = windows
        .iter()
        .zip(codes)
        .filter_map(|(w, z)| {
            let road = roads.get(&w.location_id)?;
            Some(Sample {
                coords: space.coords(z, k),
                values: attributes::measure(road, &w.scene_xy()).continuous(),
                recording_id: w.recording_id,
            })
        })
        .collect();
    (!samples.is_empty()).then(|| Directions::fit(&samples))
}

/// Training windows, their codes, and what that is for the record.
type TrainingCodes = (Vec<Window>, Vec<Vec<f32>>, FitInfo);

/// The model's training windows (the recordings and stride of its card; all of
/// `recordings` at the default stride when the card has none), their codes, and what that
/// is for the record.
fn training_codes(
    model: &Model,
    recordings: &[Recording],
    progress: &dyn Fn(usize),
) -> Result<TrainingCodes, FitError> {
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
    let windows: Vec<Window> = used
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
    Ok((windows, codes, fit))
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
