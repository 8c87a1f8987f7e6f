//! The reader's and writer's errors: each names the file, the 1-based line and the column.

use super::*;

/// Everything that can go wrong reading or writing a rounD recording.
///
/// Messages name the file, the 1-based line and the column where that applies.
#[derive(thiserror::Error, Debug)]
pub enum RoundError {
    /// A required file does not exist.
    #[error("{}: file not found", .path.display())]
    MissingFile { path: PathBuf },
    /// Any other I/O failure.
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// The file has no header line.
    #[error("{file}: file is empty (no header line)")]
    Empty { file: String },
    /// The header lacks a required column.
    #[error("{file}: line {line}: header has no column '{column}'")]
    MissingColumn {
        file: String,
        line: usize,
        column: &'static str,
    },
    /// A data row has fewer fields than the header.
    #[error("{file}: line {line}: expected {expected} fields as in the header, found {found}")]
    TooFewFields {
        file: String,
        line: usize,
        expected: usize,
        found: usize,
    },
    /// A numeric field does not parse.
    #[error("{file}: line {line}, column '{column}': '{value}' is not a number")]
    NotANumber {
        file: String,
        line: usize,
        column: &'static str,
        value: String,
    },
    /// A number outside what the field can hold: beyond ±[`super::MAX_MAGNITUDE`], a negative
    /// size, a frame rate that is not positive.
    #[error("{file}: line {line}, column '{column}': '{value}' is out of range ({expected})")]
    OutOfRange {
        file: String,
        line: usize,
        column: &'static str,
        value: String,
        expected: &'static str,
    },
    /// A numeric field is NaN or infinite.
    #[error("{file}: line {line}, column '{column}': '{value}' is not a finite number")]
    NotFinite {
        file: String,
        line: usize,
        column: &'static str,
        value: String,
    },
    /// An integer field holds a fractional, negative or too large number.
    #[error(
        "{file}: line {line}, column '{column}': '{value}' is not a non-negative 32-bit integer"
    )]
    NotAnInteger {
        file: String,
        line: usize,
        column: &'static str,
        value: String,
    },
    /// Within a track, a frame is not after the previous one (out of order or duplicated).
    #[error("{file}: line {line}, column 'frame': track {track_id} has frame {frame} after frame {previous} (frames must ascend without duplicates)")]
    FrameOrder {
        file: String,
        line: usize,
        track_id: u32,
        frame: u32,
        previous: u32,
    },
    /// Within a track, frames skip one or more frame numbers.
    #[error("{file}: line {line}, column 'frame': track {track_id} jumps from frame {previous} to frame {frame} (gap in frames)")]
    FrameGap {
        file: String,
        line: usize,
        track_id: u32,
        frame: u32,
        previous: u32,
    },
    /// `trackLifetime` is not `frame - initialFrame`.
    #[error("{file}: line {line}, column 'trackLifetime': track {track_id} has trackLifetime {found} at frame {frame}, expected {expected} (frame - initialFrame)")]
    TrackLifetime {
        file: String,
        line: usize,
        track_id: u32,
        frame: u32,
        found: u32,
        expected: u32,
    },
    /// `recordingId` differs from the recording the file belongs to.
    #[error(
        "{file}: line {line}, column 'recordingId': recordingId is {found}, expected {expected}"
    )]
    RecordingIdMismatch {
        file: String,
        line: usize,
        expected: u32,
        found: u32,
    },
    /// `class` is not one of rounD's classes.
    #[error("{file}: line {line}, column 'class': unknown class '{value}'")]
    UnknownClass {
        file: String,
        line: usize,
        value: String,
    },
    /// A track id appears twice in tracksMeta.
    #[error("{file}: line {line}, column 'trackId': duplicate track id {track_id} (first on line {first_line})")]
    DuplicateTrack {
        file: String,
        line: usize,
        track_id: u32,
        first_line: usize,
    },
    /// A track id is present in one of tracks / tracksMeta but not the other.
    #[error("{file}: line {line}, column 'trackId': track {track_id} is not in {other_file}")]
    TrackNotInOtherFile {
        file: String,
        line: usize,
        track_id: u32,
        other_file: String,
    },
    /// A tracksMeta value disagrees with the frames present in tracks.csv.
    #[error("{file}: line {line}, column '{column}': track {track_id} has {column} {meta_value} but {other_file} has {actual}")]
    MetaMismatch {
        file: String,
        line: usize,
        column: &'static str,
        track_id: u32,
        meta_value: u32,
        other_file: String,
        actual: u32,
    },
    /// `numFrames != finalFrame - initialFrame + 1` (or finalFrame < initialFrame).
    #[error("{file}: line {line}, column '{column}': track {track_id} has initialFrame {initial_frame}, finalFrame {final_frame}, numFrames {num_frames} (numFrames must be finalFrame - initialFrame + 1)")]
    NumFrames {
        file: String,
        line: usize,
        column: &'static str,
        track_id: u32,
        initial_frame: u32,
        final_frame: u32,
        num_frames: u32,
    },
    /// recordingMeta must hold exactly one data row.
    #[error("{file}: expected exactly one data row, found {found}")]
    RecordingMetaRows { file: String, found: usize },
    /// Malformed CSV reported by the `csv` crate (quoted files only).
    #[error("{file}: line {line}: {message}")]
    Csv {
        file: String,
        line: u64,
        message: String,
    },
    /// The in-memory recording cannot be written consistently.
    #[error("cannot write recording {recording_id}, track {track_id}: {message}")]
    InvalidRecording {
        recording_id: u32,
        track_id: u32,
        message: String,
    },
}

impl RoundError {
    /// Adds `offset` to the line number (chunk-relative errors made absolute).
    pub(super) fn shift_line(mut self, offset: usize) -> Self {
        match &mut self {
            RoundError::MissingColumn { line, .. }
            | RoundError::TooFewFields { line, .. }
            | RoundError::NotANumber { line, .. }
            | RoundError::NotFinite { line, .. }
            | RoundError::NotAnInteger { line, .. }
            | RoundError::OutOfRange { line, .. }
            | RoundError::FrameOrder { line, .. }
            | RoundError::FrameGap { line, .. }
            | RoundError::TrackLifetime { line, .. }
            | RoundError::RecordingIdMismatch { line, .. }
            | RoundError::UnknownClass { line, .. }
            | RoundError::DuplicateTrack { line, .. }
            | RoundError::TrackNotInOtherFile { line, .. }
            | RoundError::MetaMismatch { line, .. }
            | RoundError::NumFrames { line, .. } => *line += offset,
            // No line (listed, so that a new variant with one is not forgotten here).
            RoundError::MissingFile { .. }
            | RoundError::Io { .. }
            | RoundError::Empty { .. }
            | RoundError::RecordingMetaRows { .. }
            | RoundError::Csv { .. }
            | RoundError::InvalidRecording { .. } => {}
        }
        self
    }
}
