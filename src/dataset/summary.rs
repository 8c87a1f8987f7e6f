//! What a recording holds, in one line of a table: `pita info` prints it from the whole
//! recording, the app lists recordings by it from their meta files alone (the browser
//! does not read a 150 MB tracks file to list it).

use serde::{Deserialize, Serialize};

use super::round::{self, RoundError};
use super::windows::{count_windows, WindowConfig};
use super::{Class, Recording, RecordingMeta, TrackMeta};
use crate::files::Files;

/// One recording: where, how long, how many road users of each class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingSummary {
    pub recording_id: u32,
    pub location_id: u32,
    /// The location's map (`location N` where the location is not a rounD site).
    pub map: String,
    pub duration_s: f64,
    pub tracks: usize,
    /// Tracks per class, in rounD's class order, classes present only.
    pub per_class: Vec<(Class, usize)>,
    /// Rows of `tracks.csv` (None: summarised from the meta files).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<usize>,
    /// Learning windows it cuts into (None: summarised from the meta files).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub windows: Option<usize>,
}

impl RecordingSummary {
    /// The summary from the meta files.
    pub fn of_meta<'a>(
        meta: &RecordingMeta,
        tracks: impl IntoIterator<Item = &'a TrackMeta>,
    ) -> RecordingSummary {
        let mut counts = [0usize; Class::ALL.len()];
        let mut n = 0;
        for t in tracks {
            n += 1;
            if let Some(i) = Class::ALL.iter().position(|c| *c == t.class) {
                counts[i] += 1;
            }
        }
        RecordingSummary {
            recording_id: meta.recording_id,
            location_id: meta.location_id,
            map: crate::map::site(meta.location_id).map_or_else(
                || format!("location {}", meta.location_id),
                |s| s.map_name.to_string(),
            ),
            duration_s: meta.duration,
            tracks: n,
            per_class: Class::ALL
                .iter()
                .zip(counts)
                .filter(|(_, n)| *n > 0)
                .map(|(c, n)| (*c, n))
                .collect(),
            rows: None,
            windows: None,
        }
    }

    /// The summary of a loaded recording, with its rows and the windows `wcfg` cuts.
    pub fn of(rec: &Recording, wcfg: &WindowConfig) -> RecordingSummary {
        RecordingSummary {
            rows: Some(rec.num_rows()),
            windows: Some(count_windows(rec, wcfg)),
            ..RecordingSummary::of_meta(&rec.meta, rec.tracks.iter().map(|t| &t.meta))
        }
    }

    /// Every recording of a rounD folder (disk or memory), from its meta files only.
    pub fn scan(files: &Files) -> Result<Vec<RecordingSummary>, RoundError> {
        let mut out = Vec::new();
        for id in round::list_recordings_in(files)? {
            let read = |name: &str| {
                files
                    .read(name)
                    .map_err(|e| RoundError::io(&files.path_of(name), e))
            };
            let label = |name: &str| files.path_of(name).display().to_string();
            let (rn, tn) = (
                round::recording_meta_file_name(id),
                round::tracks_meta_file_name(id),
            );
            let meta = round::parse_recording_meta_csv(&read(&rn)?, &label(&rn), Some(id))?;
            let rows = round::parse_tracks_meta_csv(&read(&tn)?, &label(&tn), Some(id))?;
            out.push(RecordingSummary::of_meta(
                &meta,
                rows.iter().map(|r| &r.meta),
            ));
        }
        Ok(out)
    }
}
