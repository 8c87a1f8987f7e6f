//! rounD export: the scenario's recording as a complete rounD folder (recordingMeta,
//! tracksMeta, tracks and the background when there is one) with the ego's track replaced
//! by the generated trajectory. Every column of the ego is recomputed from its positions
//! and headings the way the synthesizer writes them ([`TrackFrames::from_poses`]), so the
//! folder reads back in this project's reader and in the dataset's own tools and can be
//! added to a dataset under a new recording id.

use std::path::{Path, PathBuf};

use super::ExportError;
use crate::dataset::round::{self, write_recording};
use crate::dataset::{Recording, Track, TrackFrames};
use crate::fsutil::guard_overwrite;
use crate::scenario::Scenario;

/// `recording` with the ego's track (`s.ego.track_id`) replaced by the scenario's ego,
/// renumbered as `recording_id`.
pub fn replaced(recording: &Recording, s: &Scenario, recording_id: u32) -> Recording {
    let mut rec = recording.clone();
    let xs = s.ego.states.iter().map(|e| e.x).collect();
    let ys = s.ego.states.iter().map(|e| e.y).collect();
    let theta: Vec<f64> = s.ego.states.iter().map(|e| e.theta).collect();
    let frames = TrackFrames::from_poses(s.window.first, xs, ys, &theta, s.ego.width, s.ego.length);
    let meta = crate::dataset::TrackMeta {
        recording_id,
        track_id: s.ego.track_id,
        initial_frame: s.window.first,
        final_frame: s.window.last,
        num_frames: s.window.len() as u32,
        width: s.ego.width,
        length: s.ego.length,
        class: s.ego.class,
    };
    let ego = Track { meta, frames };
    match rec
        .tracks
        .iter_mut()
        .find(|t| t.meta.track_id == s.ego.track_id)
    {
        Some(t) => *t = ego,
        None => {
            rec.tracks.push(ego);
            rec.tracks.sort_by_key(|t| t.meta.track_id);
        }
    }
    rec.meta.recording_id = recording_id;
    for t in &mut rec.tracks {
        t.meta.recording_id = recording_id;
    }
    rec.meta.num_tracks = rec.tracks.len() as u32;
    rec
}

/// Writes the replaced recording into folder `dir` as recording `recording_id`. Refuses
/// when any of its files exists there, unless `force`; other recordings in `dir` are left
/// alone, so a dataset folder can be augmented in place.
pub fn write(
    dir: &Path,
    recording: &Recording,
    s: &Scenario,
    recording_id: u32,
    force: bool,
) -> Result<PathBuf, ExportError> {
    let rec = replaced(recording, s, recording_id);
    for name in [
        round::tracks_file_name(recording_id),
        round::tracks_meta_file_name(recording_id),
        round::recording_meta_file_name(recording_id),
        round::background_file_name(recording_id),
    ] {
        guard_overwrite(&dir.join(name), force)?;
    }
    write_recording(dir, &rec)?;
    Ok(dir.to_path_buf())
}
