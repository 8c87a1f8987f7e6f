//! rounD reader and writer: `NN_tracks.csv`, `NN_tracksMeta.csv`, `NN_recordingMeta.csv`
//! and the optional `NN_background.png` of one recording.
//!
//! Reading is validated (every error names the file, the 1-based line and the column) and
//! fast: `tracks.csv` is parsed from memory in parallel chunks split at line boundaries,
//! with a hand-written field splitter and number parsers. Files containing a `"` fall back
//! to the `csv` crate. Writing is atomic per file (`<name>.tmp` then rename) and prints
//! floats rounded to 6 decimals in their shortest form.

use std::collections::HashMap;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::types::{Class, Recording, RecordingMeta, Track, TrackFrames, TrackMeta};
use crate::files::Files;
use crate::fsutil::strip_bom;

/// The frame rate of rounD recordings, and the only one read: windows, models, the
/// projection and the checks all step at [`crate::kbm::DT`] = 1 / 25 s.
pub const FRAME_RATE: f64 = 1.0 / crate::kbm::DT;

/// Column order of `NN_tracks.csv` as written.
mod error;
mod fields;
mod meta;
mod tracks;
mod write;

pub use error::*;
pub use fields::MAX_MAGNITUDE;
use fields::*;
pub use meta::*;
pub use tracks::*;
pub use write::*;

pub const TRACKS_COLUMNS: [&str; 17] = [
    "recordingId",
    "trackId",
    "frame",
    "trackLifetime",
    "xCenter",
    "yCenter",
    "heading",
    "width",
    "length",
    "xVelocity",
    "yVelocity",
    "xAcceleration",
    "yAcceleration",
    "lonVelocity",
    "latVelocity",
    "lonAcceleration",
    "latAcceleration",
];

/// Column order of `NN_tracksMeta.csv` as written.
pub const TRACKS_META_COLUMNS: [&str; 8] = [
    "recordingId",
    "trackId",
    "initialFrame",
    "finalFrame",
    "numFrames",
    "width",
    "length",
    "class",
];

/// Column order of `NN_recordingMeta.csv` as written.
pub const RECORDING_META_COLUMNS: [&str; 15] = [
    "recordingId",
    "locationId",
    "frameRate",
    "speedLimit",
    "weekday",
    "startTime",
    "duration",
    "numTracks",
    "numVehicles",
    "numVRUs",
    "latLocation",
    "lonLocation",
    "xUtmOrigin",
    "yUtmOrigin",
    "orthoPxToMeter",
];

/// The 13 float columns of tracks.csv, in [`TRACKS_COLUMNS`] order.
const FLOAT_COLS: [&str; 13] = [
    "xCenter",
    "yCenter",
    "heading",
    "width",
    "length",
    "xVelocity",
    "yVelocity",
    "xAcceleration",
    "yAcceleration",
    "lonVelocity",
    "latVelocity",
    "lonAcceleration",
    "latAcceleration",
];

/// The four files of a rounD recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    RecordingMeta,
    TracksMeta,
    Tracks,
    Background,
}

impl FileKind {
    /// The small files, read at once to list recordings (the tracks and the background are
    /// read when a recording is opened).
    pub fn is_meta(self) -> bool {
        matches!(self, FileKind::RecordingMeta | FileKind::TracksMeta)
    }

    /// The file's name for recording `recording_id`.
    pub fn file_name(self, recording_id: u32) -> String {
        match self {
            FileKind::RecordingMeta => recording_meta_file_name(recording_id),
            FileKind::TracksMeta => tracks_meta_file_name(recording_id),
            FileKind::Tracks => tracks_file_name(recording_id),
            FileKind::Background => background_file_name(recording_id),
        }
    }
}

/// The recording and kind of a rounD file name (`NN_tracks.csv`, …); None for any other
/// name. The one place that knows how rounD names its files, with the `*_file_name`
/// functions that write them.
pub fn parse_file_name(name: &str) -> Option<(u32, FileKind)> {
    let (prefix, kind) = name.split_once('_')?;
    if prefix.is_empty() || !prefix.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let kind = match kind {
        "recordingMeta.csv" => FileKind::RecordingMeta,
        "tracksMeta.csv" => FileKind::TracksMeta,
        "tracks.csv" => FileKind::Tracks,
        "background.png" => FileKind::Background,
        _ => return None,
    };
    let id = prefix.parse::<u32>().ok()?;
    (kind.file_name(id) == name).then_some((id, kind))
}

/// File name of `NN_tracks.csv`.
pub fn tracks_file_name(recording_id: u32) -> String {
    format!("{recording_id:02}_tracks.csv")
}

/// File name of `NN_tracksMeta.csv`.
pub fn tracks_meta_file_name(recording_id: u32) -> String {
    format!("{recording_id:02}_tracksMeta.csv")
}

/// File name of `NN_recordingMeta.csv`.
pub fn recording_meta_file_name(recording_id: u32) -> String {
    format!("{recording_id:02}_recordingMeta.csv")
}

/// File name of `NN_background.png`.
pub fn background_file_name(recording_id: u32) -> String {
    format!("{recording_id:02}_background.png")
}

/// Builds a validated [`Recording`] from the bytes of its three CSV files.
///
/// Checks everything [`read_recording`] checks, including that tracks and tracksMeta
/// describe the same tracks with matching frame ranges; file names in errors are the
/// standard `NN_*.csv` names.
pub fn parse_recording(
    recording_id: u32,
    tracks_csv: &[u8],
    tracks_meta_csv: &[u8],
    recording_meta_csv: &[u8],
    background_png: Option<Vec<u8>>,
) -> Result<Recording, RoundError> {
    let tracks_name = tracks_file_name(recording_id);
    let meta_name = tracks_meta_file_name(recording_id);
    let rec_name = recording_meta_file_name(recording_id);
    let meta = parse_recording_meta_csv(recording_meta_csv, &rec_name, Some(recording_id))?;
    let metas = parse_tracks_meta_csv(tracks_meta_csv, &meta_name, Some(recording_id))?;
    let sizes: std::collections::HashMap<u32, usize> = metas
        .iter()
        .map(|m| (m.meta.track_id, m.meta.num_frames as usize))
        .collect();
    let hint = |id: u32| sizes.get(&id).copied().unwrap_or(0);
    let parsed = parse_tracks_csv_sized(tracks_csv, &tracks_name, Some(recording_id), &hint)?;
    join_tracks(
        meta,
        metas,
        parsed,
        &tracks_name,
        &meta_name,
        background_png,
    )
}

pub(super) fn join_tracks(
    meta: RecordingMeta,
    metas: Vec<TrackMetaRow>,
    parsed: ParsedTracks,
    tracks_name: &str,
    meta_name: &str,
    background_png: Option<Vec<u8>>,
) -> Result<Recording, RoundError> {
    // Both lists are sorted by id: walk them together.
    let mut out = Vec::with_capacity(metas.len());
    let mut frames_it = parsed.tracks.into_iter().peekable();
    let mut metas_it = metas.into_iter().peekable();
    loop {
        match (metas_it.peek(), frames_it.peek()) {
            (None, None) => break,
            (Some(m), f) if f.is_none_or(|f| m.meta.track_id < f.track_id) => {
                return Err(RoundError::TrackNotInOtherFile {
                    file: meta_name.to_string(),
                    line: m.line,
                    track_id: m.meta.track_id,
                    other_file: tracks_name.to_string(),
                });
            }
            (m, Some(f)) if m.is_none_or(|m| f.track_id < m.meta.track_id) => {
                return Err(RoundError::TrackNotInOtherFile {
                    file: tracks_name.to_string(),
                    line: f.first_line,
                    track_id: f.track_id,
                    other_file: meta_name.to_string(),
                });
            }
            _ => {}
        }
        let (Some(m), Some(f)) = (metas_it.next(), frames_it.next()) else {
            unreachable!("both present with equal ids")
        };
        let first = f.frames.frame.first().copied().unwrap_or(0);
        let last = f.frames.frame.last().copied().unwrap_or(0);
        let n = f.frames.len() as u32;
        let mismatch =
            |column: &'static str, meta_value: u32, actual: u32| RoundError::MetaMismatch {
                file: meta_name.to_string(),
                line: m.line,
                column,
                track_id: m.meta.track_id,
                meta_value,
                other_file: tracks_name.to_string(),
                actual,
            };
        if m.meta.initial_frame != first {
            return Err(mismatch("initialFrame", m.meta.initial_frame, first));
        }
        if m.meta.final_frame != last {
            return Err(mismatch("finalFrame", m.meta.final_frame, last));
        }
        if m.meta.num_frames != n {
            return Err(mismatch("numFrames", m.meta.num_frames, n));
        }
        out.push(Track {
            meta: m.meta,
            frames: f.frames,
        });
    }
    Ok(Recording {
        meta,
        tracks: out,
        background_png,
    })
}

pub(super) fn read_file(path: &Path) -> Result<Vec<u8>, RoundError> {
    fs::read(path).map_err(|e| RoundError::io(path, e))
}

/// A file's bytes, memory-mapped where the platform allows (read-only, private).
pub(super) enum FileBytes {
    #[cfg(not(target_arch = "wasm32"))]
    Mapped(memmap2::Mmap),
    Owned(Vec<u8>),
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            #[cfg(not(target_arch = "wasm32"))]
            FileBytes::Mapped(m) => m,
            FileBytes::Owned(v) => v,
        }
    }
}

/// Maps the ~150 MB tracks.csv instead of copying it; small or unmappable files are read.
pub(super) fn map_file(path: &Path) -> Result<FileBytes, RoundError> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let f = fs::File::open(path).map_err(|e| RoundError::io(path, e))?;
        let len = f.metadata().map_err(|e| RoundError::io(path, e))?.len();
        if len > 1 << 20 {
            // SAFETY: the map is read-only and dropped before `read_recording` returns;
            // a file truncated by another process meanwhile could fault, the trade-off
            // ripgrep makes for large files too.
            if let Ok(m) = unsafe { memmap2::Mmap::map(&f) } {
                return Ok(FileBytes::Mapped(m));
            }
        }
    }
    read_file(path).map(FileBytes::Owned)
}

impl RoundError {
    /// A read of `path` that failed ([`RoundError::MissingFile`] where it does not exist).
    pub fn io(path: &Path, e: io::Error) -> RoundError {
        if e.kind() == io::ErrorKind::NotFound {
            RoundError::MissingFile {
                path: path.to_path_buf(),
            }
        } else {
            RoundError::Io {
                path: path.to_path_buf(),
                source: e,
            }
        }
    }
}

/// Reads and validates recording `recording_id` from a rounD `data/` folder.
pub fn read_recording(dir: &Path, recording_id: u32) -> Result<Recording, RoundError> {
    let rec_bytes = read_file(&dir.join(recording_meta_file_name(recording_id)))?;
    let meta_bytes = read_file(&dir.join(tracks_meta_file_name(recording_id)))?;
    let tracks_bytes = map_file(&dir.join(tracks_file_name(recording_id)))?;
    let bg_path = dir.join(background_file_name(recording_id));
    let background = match fs::read(&bg_path) {
        Ok(b) => Some(b),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(RoundError::io(&bg_path, e)),
    };
    parse_recording(
        recording_id,
        &tracks_bytes,
        &meta_bytes,
        &rec_bytes,
        background,
    )
}

/// Recording ids in `dir` that have an `NN_recordingMeta.csv`, sorted; other files are ignored.
pub fn list_recordings(dir: &Path) -> Result<Vec<u32>, RoundError> {
    let entries = fs::read_dir(dir).map_err(|e| RoundError::io(dir, e))?;
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| RoundError::io(dir, e))?;
        if let Some(name) = entry.file_name().to_str() {
            names.push(name.to_string());
        }
    }
    Ok(recording_ids(names.iter().map(String::as_str)))
}

/// [`list_recordings`] of a folder on disk or in memory.
pub fn list_recordings_in(files: &Files) -> Result<Vec<u32>, RoundError> {
    match files {
        Files::Dir(d) => list_recordings(d),
        Files::Memory(m) => Ok(recording_ids(m.files.keys().map(String::as_str))),
    }
}

/// The ids of the `NN_recordingMeta.csv` names among `names`, sorted and unique.
pub(super) fn recording_ids<'a>(names: impl Iterator<Item = &'a str>) -> Vec<u32> {
    let mut ids: Vec<u32> = names
        .filter_map(|name| match parse_file_name(name)? {
            (id, FileKind::RecordingMeta) => Some(id),
            _ => None,
        })
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// [`read_recording`] of a folder on disk or in memory.
pub fn read_recording_from(files: &Files, recording_id: u32) -> Result<Recording, RoundError> {
    let mem = match files {
        Files::Dir(d) => return read_recording(d, recording_id),
        Files::Memory(_) => files,
    };
    let read = |name: String| {
        mem.read(&name)
            .map_err(|e| RoundError::io(&mem.path_of(&name), e))
    };
    let rec_bytes = read(recording_meta_file_name(recording_id))?;
    let meta_bytes = read(tracks_meta_file_name(recording_id))?;
    let tracks_bytes = read(tracks_file_name(recording_id))?;
    let bg = background_file_name(recording_id);
    let background = mem.is_file(&bg).then(|| read(bg)).transpose()?;
    parse_recording(
        recording_id,
        &tracks_bytes,
        &meta_bytes,
        &rec_bytes,
        background.map(|b| b.to_vec()),
    )
}

/// Reads every recording of `dir` (see [`list_recordings`]), in id order, in parallel.
pub fn read_dir(dir: &Path) -> Result<Vec<Recording>, RoundError> {
    list_recordings(dir)?
        .into_par_iter()
        .map(|id| read_recording(dir, id))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_fast_path_matches_std() {
        for s in [
            "0",
            "-0",
            "1",
            "12.5",
            "-81.33291",
            "0.000001",
            "123456.789012",
            "1e-5",
            "-1.5E3",
            ".5",
            "5.",
            "999999999.999999",
            "-123456789.1234567",
            "1e9",
        ] {
            let want: f64 = s.parse().unwrap();
            assert_eq!(parse_f64(s.as_bytes()).ok(), Some(want), "{s}");
        }
        for s in [
            "999999999999999",
            "1234567890.1234567",
            "-1e300",
            "1000000000.5",
        ] {
            assert!(matches!(parse_f64(s.as_bytes()), Err(NumErr::Huge)), "{s}");
        }
        for s in ["nan", "NaN", "inf", "-inf", "infinity", "1e400"] {
            assert!(
                matches!(parse_f64(s.as_bytes()), Err(NumErr::NonFinite)),
                "{s}"
            );
        }
        for s in ["", "-", ".", "abc", "1.2.3", "1,2"] {
            assert!(
                matches!(parse_f64(s.as_bytes()), Err(NumErr::Syntax)),
                "{s}"
            );
        }
    }

    #[test]
    fn integers() {
        assert_eq!(parse_u32(b"12").ok(), Some(12));
        assert_eq!(parse_u32(b"12.0").ok(), Some(12));
        assert_eq!(parse_u32(b"1.2e1").ok(), Some(12));
        assert!(matches!(parse_u32(b"12.5"), Err(NumErr::Fractional)));
        assert!(matches!(parse_u32(b"-1"), Err(NumErr::Fractional)));
        assert!(matches!(parse_u32(b"4294967296"), Err(NumErr::Fractional)));
        assert!(matches!(parse_u32(b"x"), Err(NumErr::Syntax)));
        assert!(matches!(parse_u32(b"nan"), Err(NumErr::NonFinite)));
    }

    #[test]
    fn rounding() {
        let mut b = Vec::new();
        let mut r = ryu::Buffer::new();
        for (v, s) in [
            (-0.0, "0"),
            (-1e-9, "0"),
            (0.1 + 0.2, "0.3"),
            (3.0, "3"),
            (1.2345678, "1.234568"),
        ] {
            b.clear();
            push_f64(&mut b, &mut r, v);
            assert_eq!(std::str::from_utf8(&b).unwrap(), s);
        }
    }
}
