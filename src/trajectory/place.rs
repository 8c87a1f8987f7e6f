//! Placing a decode in its recording: back in the scene frame at the window's start pose,
//! moved in time, standing in for the window's track, projected onto the KBM or raw.

use super::projection::{Output, ProjectionError};
use super::{EgoTrajectory, Reconstruction};
use crate::dataset::windows::Window;
use crate::dataset::Track;

/// Why a decode could not be placed.
#[derive(Debug, thiserror::Error)]
pub enum PlaceError {
    #[error(
        "time shift {shift} puts the ego at frames {first}..={last}, outside the recording's \
         0..={max}"
    )]
    ShiftOutOfRange {
        shift: i64,
        first: i64,
        last: i64,
        max: u32,
    },
    #[error("track {track_id}: {error}")]
    Projection {
        track_id: u32,
        error: ProjectionError,
    },
}

/// A model's (edited) reconstruction of `window`, back in the scene and moved by
/// `time_shift` frames, standing in for `track`, as `output` says: projected onto the KBM
/// or raw. Refused when the shift leaves the recording or the projection fails.
pub fn place_as(
    window: &Window,
    rec: &Reconstruction,
    track: &Track,
    time_shift: i64,
    num_frames: u32,
    output: &Output,
) -> Result<EgoTrajectory, PlaceError> {
    let raw = place(window, rec, track, time_shift, num_frames)?;
    match output {
        Output::Raw => Ok(raw),
        Output::Projected(settings) => {
            raw.projected(settings)
                .map_err(|error| PlaceError::Projection {
                    track_id: track.meta.track_id,
                    error,
                })
        }
    }
}

/// A model's (edited) reconstruction of `window` as decoded (raw), back in the scene and
/// moved by `time_shift` frames, standing in for `track`. Refused when the shift leaves
/// the recording.
pub fn place(
    window: &Window,
    rec: &Reconstruction,
    track: &Track,
    time_shift: i64,
    num_frames: u32,
) -> Result<EgoTrajectory, PlaceError> {
    let first = window.start_frame as i64 + time_shift;
    let last = first + rec.xy.len() as i64 - 1;
    if first < 0 || last >= num_frames as i64 {
        return Err(PlaceError::ShiftOutOfRange {
            shift: time_shift,
            first,
            last,
            max: num_frames.saturating_sub(1),
        });
    }
    let mut ego = EgoTrajectory::from_reconstruction(window, rec, track);
    ego.first_frame = first as u32;
    Ok(ego)
}
