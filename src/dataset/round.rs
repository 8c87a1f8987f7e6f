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

/// Column order of `NN_tracks.csv` as written.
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
    /// A number outside what the field can hold: beyond ±[`MAX_MAGNITUDE`], a negative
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
    fn shift_line(mut self, offset: usize) -> Self {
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

// ---------------------------------------------------------------------------------------
// Field parsers
// ---------------------------------------------------------------------------------------

/// Outcome of parsing a numeric field, before it is turned into a located error.
enum NumErr {
    /// Not a number at all.
    Syntax,
    /// NaN or infinite.
    NonFinite,
    /// A number, but not a u32 (fractional, negative, too large).
    Fractional,
    /// Finite, but beyond ±[`MAX_MAGNITUDE`].
    Huge,
}

/// The largest magnitude a rounD number may have (UTM origins are ~6·10⁶ m; every other
/// quantity is far smaller). Larger values are refused: they would overflow to infinity in
/// the distances and squares computed downstream.
pub const MAX_MAGNITUDE: f64 = 1e9;

fn display_value(b: &[u8]) -> String {
    let s = String::from_utf8_lossy(b);
    if s.chars().count() > 64 {
        let mut t: String = s.chars().take(64).collect();
        t.push('…');
        t
    } else {
        s.into_owned()
    }
}

fn num_error(kind: NumErr, file: &str, line: usize, column: &'static str, b: &[u8]) -> RoundError {
    let file = file.to_string();
    let value = display_value(b);
    match kind {
        NumErr::Syntax => RoundError::NotANumber {
            file,
            line,
            column,
            value,
        },
        NumErr::NonFinite => RoundError::NotFinite {
            file,
            line,
            column,
            value,
        },
        NumErr::Fractional => RoundError::NotAnInteger {
            file,
            line,
            column,
            value,
        },
        NumErr::Huge => RoundError::OutOfRange {
            file,
            line,
            column,
            value,
            expected: "at most 1e9 in magnitude",
        },
    }
}

#[inline]
fn trim(mut b: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = b {
        if first.is_ascii_whitespace() {
            b = rest;
        } else {
            break;
        }
    }
    while let [rest @ .., last] = b {
        if last.is_ascii_whitespace() {
            b = rest;
        } else {
            break;
        }
    }
    b
}

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a finite f64. Plain decimals (`-12.345`, at most 15 significant digits) take an
/// exact fast path (Clinger: exact mantissa / exact power of ten, one correctly rounded
/// division); everything else goes through `str::parse`. NaN and infinities are rejected.
#[inline]
fn parse_f64(field: &[u8]) -> Result<f64, NumErr> {
    let b = trim(field);
    let (neg, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        Some(b'+') => (false, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut n_digits = 0usize;
    let mut frac = 0usize;
    let mut seen_dot = false;
    let mut fast = !digits.is_empty();
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                m = m.wrapping_mul(10).wrapping_add((c - b'0') as u64);
                n_digits += 1;
                if seen_dot {
                    frac += 1;
                }
            }
            b'.' if !seen_dot => seen_dot = true,
            _ => {
                fast = false;
                break;
            }
        }
    }
    if fast && n_digits > 0 && n_digits <= 15 && frac < POW10.len() {
        // m < 10^15 < 2^63: the signed conversion is one instruction, the unsigned one is not.
        let v = (m as i64) as f64 / POW10[frac];
        if v > MAX_MAGNITUDE {
            return Err(NumErr::Huge);
        }
        return Ok(if neg { -v } else { v });
    }
    let s = std::str::from_utf8(b).map_err(|_| NumErr::Syntax)?;
    match s.parse::<f64>() {
        Ok(v) if v.abs() > MAX_MAGNITUDE && v.is_finite() => Err(NumErr::Huge),
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(NumErr::NonFinite),
        Err(_) => Err(NumErr::Syntax),
    }
}

/// Parses a non-negative integer that fits u32; tolerates a zero fraction (`12.0`, `12.`).
#[inline]
fn parse_u32(field: &[u8]) -> Result<u32, NumErr> {
    let b = trim(field);
    let b = b.strip_prefix(b"+").unwrap_or(b);
    let mut v: u64 = 0;
    let mut i = 0;
    while i < b.len() && b[i].is_ascii_digit() {
        v = v * 10 + (b[i] - b'0') as u64;
        if v > u32::MAX as u64 {
            return Err(NumErr::Fractional);
        }
        i += 1;
    }
    let ok_int = i > 0 && (i == b.len() || (b[i] == b'.' && b[i + 1..].iter().all(|&c| c == b'0')));
    if ok_int {
        return Ok(v as u32);
    }
    // Not a plain integer: classify the failure.
    match parse_f64(b) {
        Ok(f) if f >= 0.0 && f <= u32::MAX as f64 && f.fract() == 0.0 => Ok(f as u32),
        Ok(_) => Err(NumErr::Fractional),
        Err(e) => Err(e),
    }
}

fn header_index(
    header: &[String],
    name: &'static str,
    file: &str,
    line: usize,
) -> Result<usize, RoundError> {
    header
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| RoundError::MissingColumn {
            file: file.to_string(),
            line,
            column: name,
        })
}

// ---------------------------------------------------------------------------------------
// Generic small-table reader (tracksMeta, recordingMeta, quoted tracks fallback)
// ---------------------------------------------------------------------------------------

/// A CSV file read through the `csv` crate: header names and positioned records.
struct RawTable {
    header: Vec<String>,
    header_line: usize,
    rows: Vec<(usize, csv::ByteRecord)>,
}

fn csv_error(file: &str, e: csv::Error) -> RoundError {
    let line = e.position().map(|p| p.line()).unwrap_or(0);
    RoundError::Csv {
        file: file.to_string(),
        line,
        message: e.to_string(),
    }
}

/// Iterates positioned byte records of `bytes` (BOM stripped) with the `csv` crate.
fn csv_records(
    bytes: &[u8],
    file: &str,
    mut each: impl FnMut(usize, &csv::ByteRecord) -> Result<(), RoundError>,
) -> Result<(), RoundError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(strip_bom(bytes));
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(true) => {
                let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
                // A record that is one empty field is a blank line.
                if rec.len() == 1 && trim(&rec[0]).is_empty() {
                    continue;
                }
                each(line, &rec)?;
            }
            Ok(false) => return Ok(()),
            Err(e) => return Err(csv_error(file, e)),
        }
    }
}

fn header_from_fields<'a>(fields: impl Iterator<Item = &'a [u8]>) -> Vec<String> {
    fields
        .map(|f| String::from_utf8_lossy(trim(f)).into_owned())
        .collect()
}

fn read_raw_table(bytes: &[u8], file: &str) -> Result<RawTable, RoundError> {
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows = Vec::new();
    csv_records(bytes, file, |line, rec| {
        if header.is_none() {
            header = Some((line, header_from_fields(rec.iter())));
        } else {
            rows.push((line, rec.clone()));
        }
        Ok(())
    })?;
    let (header_line, header) = header.ok_or_else(|| RoundError::Empty {
        file: file.to_string(),
    })?;
    Ok(RawTable {
        header,
        header_line,
        rows,
    })
}

impl RawTable {
    fn cols<const N: usize>(
        &self,
        names: [&'static str; N],
        file: &str,
    ) -> Result<[usize; N], RoundError> {
        let mut out = [0usize; N];
        for (o, name) in out.iter_mut().zip(names) {
            *o = header_index(&self.header, name, file, self.header_line)?;
        }
        Ok(out)
    }

    fn check_len(&self, file: &str, line: usize, rec: &csv::ByteRecord) -> Result<(), RoundError> {
        if rec.len() < self.header.len() {
            return Err(RoundError::TooFewFields {
                file: file.to_string(),
                line,
                expected: self.header.len(),
                found: rec.len(),
            });
        }
        Ok(())
    }
}

fn field_u32(
    rec: &csv::ByteRecord,
    idx: usize,
    file: &str,
    line: usize,
    column: &'static str,
) -> Result<u32, RoundError> {
    let b = rec.get(idx).unwrap_or(b"");
    parse_u32(b).map_err(|e| num_error(e, file, line, column, b))
}

fn field_f64(
    rec: &csv::ByteRecord,
    idx: usize,
    file: &str,
    line: usize,
    column: &'static str,
) -> Result<f64, RoundError> {
    let b = rec.get(idx).unwrap_or(b"");
    parse_f64(b).map_err(|e| num_error(e, file, line, column, b))
}

/// A box size: a number ≥ 0 (rounD gives pedestrians and cyclists 0).
fn field_size(
    rec: &csv::ByteRecord,
    idx: usize,
    file: &str,
    line: usize,
    column: &'static str,
) -> Result<f64, RoundError> {
    let v = field_f64(rec, idx, file, line, column)?;
    if v < 0.0 {
        return Err(RoundError::OutOfRange {
            file: file.to_string(),
            line,
            column,
            value: display_value(rec.get(idx).unwrap_or(b"")),
            expected: "a size, at least 0",
        });
    }
    Ok(v)
}

fn check_recording_id(
    expected: &mut Option<u32>,
    found: u32,
    file: &str,
    line: usize,
) -> Result<(), RoundError> {
    match *expected {
        Some(e) if e != found => Err(RoundError::RecordingIdMismatch {
            file: file.to_string(),
            line,
            expected: e,
            found,
        }),
        Some(_) => Ok(()),
        None => {
            *expected = Some(found);
            Ok(())
        }
    }
}

// ---------------------------------------------------------------------------------------
// tracksMeta / recordingMeta
// ---------------------------------------------------------------------------------------

/// One parsed tracksMeta row with the line it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackMetaRow {
    /// 1-based line number in the file.
    pub line: usize,
    /// The row.
    pub meta: TrackMeta,
}

/// Parses `NN_tracksMeta.csv` bytes; `file_name` is used in errors.
///
/// Checks numbers, classes, `numFrames == finalFrame - initialFrame + 1`, duplicate ids and
/// that every `recordingId` equals `expected_recording_id` (or, if `None`, the first row's).
/// Rows are returned sorted by track id.
pub fn parse_tracks_meta_csv(
    bytes: &[u8],
    file_name: &str,
    expected_recording_id: Option<u32>,
) -> Result<Vec<TrackMetaRow>, RoundError> {
    let file = file_name;
    let t = read_raw_table(bytes, file)?;
    let [c_rec, c_id, c_init, c_final, c_num, c_w, c_l, c_class] =
        t.cols(TRACKS_META_COLUMNS, file)?;
    let mut expected = expected_recording_id;
    let mut out = Vec::with_capacity(t.rows.len());
    for (line, rec) in &t.rows {
        let line = *line;
        t.check_len(file, line, rec)?;
        let recording_id = field_u32(rec, c_rec, file, line, "recordingId")?;
        let track_id = field_u32(rec, c_id, file, line, "trackId")?;
        let initial_frame = field_u32(rec, c_init, file, line, "initialFrame")?;
        let final_frame = field_u32(rec, c_final, file, line, "finalFrame")?;
        let num_frames = field_u32(rec, c_num, file, line, "numFrames")?;
        let width = field_size(rec, c_w, file, line, "width")?;
        let length = field_size(rec, c_l, file, line, "length")?;
        let class_b = rec.get(c_class).unwrap_or(b"");
        let class = std::str::from_utf8(class_b)
            .ok()
            .and_then(Class::parse)
            .ok_or_else(|| RoundError::UnknownClass {
                file: file.to_string(),
                line,
                value: display_value(class_b),
            })?;
        check_recording_id(&mut expected, recording_id, file, line)?;
        if final_frame < initial_frame {
            return Err(RoundError::NumFrames {
                file: file.to_string(),
                line,
                column: "finalFrame",
                track_id,
                initial_frame,
                final_frame,
                num_frames,
            });
        }
        if (final_frame - initial_frame) as u64 + 1 != num_frames as u64 {
            return Err(RoundError::NumFrames {
                file: file.to_string(),
                line,
                column: "numFrames",
                track_id,
                initial_frame,
                final_frame,
                num_frames,
            });
        }
        out.push(TrackMetaRow {
            line,
            meta: TrackMeta {
                recording_id,
                track_id,
                initial_frame,
                final_frame,
                num_frames,
                width,
                length,
                class,
            },
        });
    }
    // Stable sort keeps file order among duplicates, so the second one is reported.
    out.sort_by_key(|r| r.meta.track_id);
    for w in out.windows(2) {
        if w[0].meta.track_id == w[1].meta.track_id {
            let (first, second) = if w[0].line < w[1].line {
                (&w[0], &w[1])
            } else {
                (&w[1], &w[0])
            };
            return Err(RoundError::DuplicateTrack {
                file: file.to_string(),
                line: second.line,
                track_id: second.meta.track_id,
                first_line: first.line,
            });
        }
    }
    Ok(out)
}

/// Parses `NN_recordingMeta.csv` bytes (exactly one data row); `file_name` is used in errors.
pub fn parse_recording_meta_csv(
    bytes: &[u8],
    file_name: &str,
    expected_recording_id: Option<u32>,
) -> Result<RecordingMeta, RoundError> {
    let file = file_name;
    let t = read_raw_table(bytes, file)?;
    let c = t.cols(RECORDING_META_COLUMNS, file)?;
    if t.rows.len() != 1 {
        return Err(RoundError::RecordingMetaRows {
            file: file.to_string(),
            found: t.rows.len(),
        });
    }
    let (line, rec) = &t.rows[0];
    let line = *line;
    t.check_len(file, line, rec)?;
    let u = |i: usize| field_u32(rec, c[i], file, line, RECORDING_META_COLUMNS[i]);
    let f = |i: usize| field_f64(rec, c[i], file, line, RECORDING_META_COLUMNS[i]);
    let s = |i: usize| String::from_utf8_lossy(trim(rec.get(c[i]).unwrap_or(b""))).into_owned();
    let meta = RecordingMeta {
        recording_id: u(0)?,
        location_id: u(1)?,
        frame_rate: f(2)?,
        speed_limit: f(3)?,
        weekday: s(4),
        start_time: s(5),
        duration: f(6)?,
        num_tracks: u(7)?,
        num_vehicles: u(8)?,
        num_vrus: u(9)?,
        lat_location: f(10)?,
        lon_location: f(11)?,
        x_utm_origin: f(12)?,
        y_utm_origin: f(13)?,
        ortho_px_to_meter: f(14)?,
    };
    if meta.frame_rate <= 0.0 {
        return Err(RoundError::OutOfRange {
            file: file.to_string(),
            line,
            column: "frameRate",
            value: display_value(rec.get(c[2]).unwrap_or(b"")),
            expected: "frames per second, more than 0",
        });
    }
    let mut expected = expected_recording_id;
    check_recording_id(&mut expected, meta.recording_id, file, line)?;
    Ok(meta)
}

// ---------------------------------------------------------------------------------------
// tracks.csv
// ---------------------------------------------------------------------------------------

/// One track's frames as parsed from tracks.csv (before joining with tracksMeta).
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedTrack {
    /// Track id.
    pub track_id: u32,
    /// 1-based line of the track's first row.
    pub first_line: usize,
    /// The frames, contiguous and ascending (checked).
    pub frames: TrackFrames,
}

/// All tracks of one tracks.csv, grouped by track id and sorted by it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParsedTracks {
    /// The common `recordingId` of the rows (`None` for a file without data rows).
    pub recording_id: Option<u32>,
    /// Tracks sorted by id.
    pub tracks: Vec<ParsedTrack>,
}

/// What a tracks.csv column feeds.
#[derive(Clone, Copy)]
enum Slot {
    Ignore,
    /// Index into the 4 integer columns (recordingId, trackId, frame, trackLifetime).
    Int(u8),
    /// Index into [`FLOAT_COLS`].
    Float(u8),
}

const INT_COLS: [&str; 4] = ["recordingId", "trackId", "frame", "trackLifetime"];

/// Indices of the required tracks.csv columns in the file's header.
struct TrackCols {
    n_header: usize,
    ints: [usize; 4],
    floats: [usize; 13],
    /// Per header column, where its value goes.
    slots: Vec<Slot>,
}

impl TrackCols {
    fn from_header(header: &[String], file: &str, line: usize) -> Result<Self, RoundError> {
        let mut ints = [0usize; 4];
        let mut floats = [0usize; 13];
        let mut slots = vec![Slot::Ignore; header.len()];
        for (k, (c, name)) in ints.iter_mut().zip(INT_COLS).enumerate() {
            *c = header_index(header, name, file, line)?;
            slots[*c] = Slot::Int(k as u8);
        }
        for (k, (c, name)) in floats.iter_mut().zip(FLOAT_COLS).enumerate() {
            *c = header_index(header, name, file, line)?;
            slots[*c] = Slot::Float(k as u8);
        }
        Ok(TrackCols {
            n_header: header.len(),
            ints,
            floats,
            slots,
        })
    }
}

/// Fast path for a plain decimal starting at `pos`: returns the value (if the digits are
/// few enough for an exact result) and the index of the first byte not consumed.
#[inline(always)]
fn fast_f64(line: &[u8], pos: usize) -> (Option<f64>, usize) {
    let n = line.len();
    let mut i = pos;
    let neg = i < n && line[i] == b'-';
    if neg {
        i += 1;
    }
    let d0 = i;
    let mut m: u64 = 0;
    while i < n && line[i].is_ascii_digit() {
        m = m.wrapping_mul(10).wrapping_add((line[i] - b'0') as u64);
        i += 1;
    }
    let mut digits = i - d0;
    let mut frac = 0usize;
    if i < n && line[i] == b'.' {
        i += 1;
        let f0 = i;
        while i < n && line[i].is_ascii_digit() {
            m = m.wrapping_mul(10).wrapping_add((line[i] - b'0') as u64);
            i += 1;
        }
        frac = i - f0;
        digits += frac;
    }
    if digits == 0 || digits > 15 {
        return (None, i);
    }
    // m < 10^15 < 2^63: the signed conversion is one instruction, the unsigned one is not.
    let v = (m as i64) as f64 / POW10[frac];
    (Some(if neg { -v } else { v }), i)
}

/// Fast path for a plain integer of at most 9 digits starting at `pos`.
#[inline(always)]
fn fast_u32(line: &[u8], pos: usize) -> (Option<u32>, usize) {
    let n = line.len();
    let mut i = pos;
    let mut v: u32 = 0;
    while i < n && i - pos < 9 && line[i].is_ascii_digit() {
        v = v * 10 + (line[i] - b'0') as u32;
        i += 1;
    }
    ((i > pos).then_some(v), i)
}

#[inline]
fn field_end(line: &[u8], pos: usize) -> usize {
    memchr::memchr(b',', &line[pos..]).map_or(line.len(), |i| pos + i)
}

/// A maximal run of rows on consecutive lines belonging to the same track.
struct Run {
    track_id: u32,
    first_line: usize,
    last_line: usize,
    lifetime: Vec<u32>,
    frames: TrackFrames,
}

/// Output of parsing one chunk of tracks.csv (line numbers relative to the chunk's base).
struct ChunkOut {
    runs: Vec<Run>,
    /// Number of newline characters in the chunk.
    newlines: usize,
    /// First `(recordingId, line)` seen, when the caller gave no expected id.
    first_recording: Option<(u32, usize)>,
}

struct RowParser<'a> {
    file: &'a str,
    cols: &'a TrackCols,
    expected_recording: Option<u32>,
    runs: Vec<Run>,
    first_recording: Option<(u32, usize)>,
    frames_hint: &'a (dyn Fn(u32) -> usize + Sync),
}

impl RowParser<'_> {
    /// Parses one unquoted line (no line terminator) in a single pass over its bytes.
    #[inline]
    fn push_line(&mut self, line_no: usize, line: &[u8]) -> Result<(), RoundError> {
        let cols = self.cols;
        let file = self.file;
        let n = line.len();
        let mut ints = [0u32; 4];
        let mut v = [0f64; 13];
        let mut pos = 0usize;
        for (k, slot) in cols.slots.iter().enumerate() {
            if k > 0 {
                if pos >= n {
                    return Err(RoundError::TooFewFields {
                        file: file.to_string(),
                        line: line_no,
                        expected: cols.n_header,
                        found: k,
                    });
                }
                pos += 1; // the comma
            }
            match *slot {
                Slot::Float(i) => {
                    let (val, end) = fast_f64(line, pos);
                    match val {
                        Some(x) if end == n || line[end] == b',' => {
                            v[i as usize] = x;
                            pos = end;
                        }
                        _ => {
                            let end = field_end(line, pos);
                            let b = &line[pos..end];
                            let name = FLOAT_COLS[i as usize];
                            v[i as usize] =
                                parse_f64(b).map_err(|e| num_error(e, file, line_no, name, b))?;
                            pos = end;
                        }
                    }
                }
                Slot::Int(i) => {
                    let (val, end) = fast_u32(line, pos);
                    match val {
                        Some(x) if end == n || line[end] == b',' => {
                            ints[i as usize] = x;
                            pos = end;
                        }
                        _ => {
                            let end = field_end(line, pos);
                            let b = &line[pos..end];
                            let name = INT_COLS[i as usize];
                            ints[i as usize] =
                                parse_u32(b).map_err(|e| num_error(e, file, line_no, name, b))?;
                            pos = end;
                        }
                    }
                }
                Slot::Ignore => pos = field_end(line, pos),
            }
        }
        self.push_values(line_no, ints, &v)
    }

    /// Parses one row given as separate fields (the quoted-file fallback).
    fn push_fields(&mut self, line: usize, fields: &[&[u8]]) -> Result<(), RoundError> {
        let cols = self.cols;
        let file = self.file;
        if fields.len() < cols.n_header {
            return Err(RoundError::TooFewFields {
                file: file.to_string(),
                line,
                expected: cols.n_header,
                found: fields.len(),
            });
        }
        let mut ints = [0u32; 4];
        for k in 0..4 {
            let b = fields[cols.ints[k]];
            ints[k] = parse_u32(b).map_err(|e| num_error(e, file, line, INT_COLS[k], b))?;
        }
        let mut v = [0f64; 13];
        for k in 0..13 {
            let b = fields[cols.floats[k]];
            v[k] = parse_f64(b).map_err(|e| num_error(e, file, line, FLOAT_COLS[k], b))?;
        }
        self.push_values(line, ints, &v)
    }

    #[inline]
    fn push_values(
        &mut self,
        line: usize,
        ints: [u32; 4],
        v: &[f64; 13],
    ) -> Result<(), RoundError> {
        let file = self.file;
        let [recording_id, track_id, frame, lifetime] = ints;
        match self.expected_recording {
            Some(e) if e != recording_id => {
                return Err(RoundError::RecordingIdMismatch {
                    file: file.to_string(),
                    line,
                    expected: e,
                    found: recording_id,
                })
            }
            Some(_) => {}
            None => match self.first_recording {
                None => self.first_recording = Some((recording_id, line)),
                Some((first, _)) if first != recording_id => {
                    return Err(RoundError::RecordingIdMismatch {
                        file: file.to_string(),
                        line,
                        expected: first,
                        found: recording_id,
                    })
                }
                Some(_) => {}
            },
        }
        let continues = matches!(self.runs.last(),
            Some(r) if r.track_id == track_id && r.last_line + 1 == line);
        if !continues {
            // Capacity for the whole track (a run cut by a chunk boundary over-reserves a
            // little; it is freed with the run when the pieces are joined).
            let cap = (self.frames_hint)(track_id).min(1 << 20);
            let v = || Vec::with_capacity(cap);
            self.runs.push(Run {
                track_id,
                first_line: line,
                last_line: line,
                lifetime: Vec::with_capacity(cap),
                frames: TrackFrames {
                    frame: Vec::with_capacity(cap),
                    x: v(),
                    y: v(),
                    heading: v(),
                    width: v(),
                    length: v(),
                    x_velocity: v(),
                    y_velocity: v(),
                    x_acceleration: v(),
                    y_acceleration: v(),
                    lon_velocity: v(),
                    lat_velocity: v(),
                    lon_acceleration: v(),
                    lat_acceleration: v(),
                },
            });
        }
        let Some(run) = self.runs.last_mut() else {
            unreachable!("a run was just pushed")
        };
        run.last_line = line;
        run.lifetime.push(lifetime);
        let f = &mut run.frames;
        f.frame.push(frame);
        f.x.push(v[0]);
        f.y.push(v[1]);
        f.heading.push(v[2]);
        f.width.push(v[3]);
        f.length.push(v[4]);
        f.x_velocity.push(v[5]);
        f.y_velocity.push(v[6]);
        f.x_acceleration.push(v[7]);
        f.y_acceleration.push(v[8]);
        f.lon_velocity.push(v[9]);
        f.lat_velocity.push(v[10]);
        f.lon_acceleration.push(v[11]);
        f.lat_acceleration.push(v[12]);
        Ok(())
    }
}

/// Parses one chunk of unquoted tracks.csv body; lines are numbered from 1 within the chunk.
fn parse_chunk(
    chunk: &[u8],
    file: &str,
    cols: &TrackCols,
    expected_recording: Option<u32>,
    frames_hint: &(dyn Fn(u32) -> usize + Sync),
) -> Result<ChunkOut, RoundError> {
    let mut p = RowParser {
        file,
        cols,
        expected_recording,
        runs: Vec::new(),
        first_recording: None,
        frames_hint,
    };
    let mut pos = 0usize;
    let mut rel = 0usize;
    let mut newlines = 0usize;
    while pos < chunk.len() {
        let end = match memchr::memchr(b'\n', &chunk[pos..]) {
            Some(i) => {
                newlines += 1;
                pos + i
            }
            None => chunk.len(),
        };
        let mut line = &chunk[pos..end];
        pos = end + 1;
        rel += 1;
        if let [rest @ .., b'\r'] = line {
            line = rest;
        }
        if trim(line).is_empty() {
            continue;
        }
        p.push_line(rel, line)?;
    }
    Ok(ChunkOut {
        runs: p.runs,
        newlines,
        first_recording: p.first_recording,
    })
}

fn append_frames(dst: &mut TrackFrames, src: TrackFrames) {
    if dst.frame.is_empty() {
        *dst = src;
        return;
    }
    dst.frame.extend_from_slice(&src.frame);
    dst.x.extend_from_slice(&src.x);
    dst.y.extend_from_slice(&src.y);
    dst.heading.extend_from_slice(&src.heading);
    dst.width.extend_from_slice(&src.width);
    dst.length.extend_from_slice(&src.length);
    dst.x_velocity.extend_from_slice(&src.x_velocity);
    dst.y_velocity.extend_from_slice(&src.y_velocity);
    dst.x_acceleration.extend_from_slice(&src.x_acceleration);
    dst.y_acceleration.extend_from_slice(&src.y_acceleration);
    dst.lon_velocity.extend_from_slice(&src.lon_velocity);
    dst.lat_velocity.extend_from_slice(&src.lat_velocity);
    dst.lon_acceleration
        .extend_from_slice(&src.lon_acceleration);
    dst.lat_acceleration
        .extend_from_slice(&src.lat_acceleration);
}

/// Joins runs (in file order, lines absolute) into tracks, checking frame order, gaps and
/// trackLifetime.
fn merge_runs(runs: impl Iterator<Item = Run>, file: &str) -> Result<Vec<ParsedTrack>, RoundError> {
    let mut tracks: Vec<ParsedTrack> = Vec::new();
    let mut index: HashMap<u32, usize> = HashMap::new();
    for run in runs {
        let ti = *index.entry(run.track_id).or_insert_with(|| {
            tracks.push(ParsedTrack {
                track_id: run.track_id,
                first_line: run.first_line,
                frames: TrackFrames::default(),
            });
            tracks.len() - 1
        });
        let t = &mut tracks[ti];
        let mut prev = t.frames.frame.last().copied();
        let initial = t
            .frames
            .frame
            .first()
            .copied()
            .unwrap_or(run.frames.frame[0]);
        for (i, (&frame, &lifetime)) in run.frames.frame.iter().zip(&run.lifetime).enumerate() {
            let line = run.first_line + i;
            if let Some(p) = prev {
                if frame <= p {
                    return Err(RoundError::FrameOrder {
                        file: file.to_string(),
                        line,
                        track_id: run.track_id,
                        frame,
                        previous: p,
                    });
                }
                if frame != p + 1 {
                    return Err(RoundError::FrameGap {
                        file: file.to_string(),
                        line,
                        track_id: run.track_id,
                        frame,
                        previous: p,
                    });
                }
            }
            let expected = frame - initial;
            if lifetime != expected {
                return Err(RoundError::TrackLifetime {
                    file: file.to_string(),
                    line,
                    track_id: run.track_id,
                    frame,
                    found: lifetime,
                    expected,
                });
            }
            prev = Some(frame);
        }
        append_frames(&mut t.frames, run.frames);
    }
    tracks.sort_by_key(|t| t.track_id);
    Ok(tracks)
}

/// Minimum bytes per parallel chunk (small files are parsed in one piece).
const MIN_CHUNK: usize = 256 * 1024;

/// Parses `NN_tracks.csv` bytes; `file_name` is used in errors.
///
/// Rows are grouped by track id (tracks need not be sorted by id, but frames must ascend
/// contiguously within a track and `trackLifetime` must be `frame - initialFrame`). Every
/// `recordingId` must equal `expected_recording_id` (or, if `None`, the first row's).
pub fn parse_tracks_csv(
    bytes: &[u8],
    file_name: &str,
    expected_recording_id: Option<u32>,
) -> Result<ParsedTracks, RoundError> {
    parse_tracks_csv_sized(bytes, file_name, expected_recording_id, &|_| 0)
}

/// [`parse_tracks_csv`] with the expected number of frames per track id (from
/// tracksMeta), so each track's columns are allocated once.
fn parse_tracks_csv_sized(
    bytes: &[u8],
    file_name: &str,
    expected_recording_id: Option<u32>,
    frames_hint: &(dyn Fn(u32) -> usize + Sync),
) -> Result<ParsedTracks, RoundError> {
    let file = file_name;
    let bytes = strip_bom(bytes);
    if memchr::memchr(b'"', bytes).is_some() {
        return parse_tracks_quoted(bytes, file, expected_recording_id);
    }
    // Header: first non-blank line.
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let header_fields = loop {
        if pos >= bytes.len() {
            return Err(RoundError::Empty {
                file: file.to_string(),
            });
        }
        let end = memchr::memchr(b'\n', &bytes[pos..]).map_or(bytes.len(), |i| pos + i);
        let line = trim(&bytes[pos..end]);
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        if !line.is_empty() {
            break header_from_fields(line.split(|&c| c == b','));
        }
    };
    let header_line = line_no;
    let cols = TrackCols::from_header(&header_fields, file, header_line)?;
    let body = &bytes[pos..];

    // Chunk boundaries just after a newline.
    let n_target = (rayon::current_num_threads() * 4).max(1);
    let n_chunks = (body.len() / MIN_CHUNK).clamp(1, n_target);
    let mut bounds = Vec::with_capacity(n_chunks + 1);
    bounds.push(0usize);
    for k in 1..n_chunks {
        let at = (body.len() / n_chunks * k).max(*bounds.last().unwrap_or(&0));
        match memchr::memchr(b'\n', &body[at..]) {
            Some(i) => bounds.push(at + i + 1),
            None => break,
        }
    }
    bounds.push(body.len());
    bounds.dedup();
    let chunks: Vec<&[u8]> = bounds.windows(2).map(|w| &body[w[0]..w[1]]).collect();

    let outs: Vec<Result<ChunkOut, RoundError>> = chunks
        .par_iter()
        .map(|c| parse_chunk(c, file, &cols, expected_recording_id, frames_hint))
        .collect();

    let mut base = header_line;
    let mut ok = Vec::with_capacity(outs.len());
    for out in outs {
        match out {
            Ok(o) => {
                let b = base;
                base += o.newlines;
                ok.push((b, o));
            }
            Err(e) => return Err(e.shift_line(base)),
        }
    }
    let mut recording_id = expected_recording_id;
    if expected_recording_id.is_none() {
        for (b, o) in &ok {
            if let Some((rid, line)) = o.first_recording {
                check_recording_id(&mut recording_id, rid, file, b + line)?;
            }
        }
    } else if ok.iter().all(|(_, o)| o.runs.is_empty()) {
        recording_id = None;
    }
    let runs = ok.into_iter().flat_map(|(b, o)| {
        o.runs.into_iter().map(move |mut r| {
            r.first_line += b;
            r.last_line += b;
            r
        })
    });
    let tracks = merge_runs(runs, file)?;
    Ok(ParsedTracks {
        recording_id,
        tracks,
    })
}

/// tracks.csv with quotes: parsed through the `csv` crate, one piece.
fn parse_tracks_quoted(
    bytes: &[u8],
    file: &str,
    expected_recording_id: Option<u32>,
) -> Result<ParsedTracks, RoundError> {
    let mut cols: Option<TrackCols> = None;
    let mut runs = Vec::new();
    let mut first_recording = None;
    let mut expected = expected_recording_id;
    let mut fields: Vec<Vec<u8>> = Vec::new();
    csv_records(bytes, file, |line, rec| {
        let Some(c) = &cols else {
            let header = header_from_fields(rec.iter());
            cols = Some(TrackCols::from_header(&header, file, line)?);
            return Ok(());
        };
        fields.clear();
        fields.extend(rec.iter().map(|f| f.to_vec()));
        let refs: Vec<&[u8]> = fields.iter().map(|f| f.as_slice()).collect();
        let mut p = RowParser {
            file,
            cols: c,
            expected_recording: expected,
            runs: std::mem::take(&mut runs),
            first_recording,
            frames_hint: &|_| 0,
        };
        let r = p.push_fields(line, &refs);
        runs = p.runs;
        first_recording = p.first_recording;
        if expected.is_none() {
            expected = first_recording.map(|(id, _)| id);
        }
        r
    })?;
    if cols.is_none() {
        return Err(RoundError::Empty {
            file: file.to_string(),
        });
    }
    let recording_id = if runs.is_empty() { None } else { expected };
    let tracks = merge_runs(runs.into_iter(), file)?;
    Ok(ParsedTracks {
        recording_id,
        tracks,
    })
}

// ---------------------------------------------------------------------------------------
// Whole recordings
// ---------------------------------------------------------------------------------------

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

fn join_tracks(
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

fn read_file(path: &Path) -> Result<Vec<u8>, RoundError> {
    fs::read(path).map_err(|e| io_error(path, e))
}

/// A file's bytes, memory-mapped where the platform allows (read-only, private).
enum FileBytes {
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
fn map_file(path: &Path) -> Result<FileBytes, RoundError> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let f = fs::File::open(path).map_err(|e| io_error(path, e))?;
        let len = f.metadata().map_err(|e| io_error(path, e))?.len();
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

fn io_error(path: &Path, e: io::Error) -> RoundError {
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

/// Reads and validates recording `recording_id` from a rounD `data/` folder.
pub fn read_recording(dir: &Path, recording_id: u32) -> Result<Recording, RoundError> {
    let rec_bytes = read_file(&dir.join(recording_meta_file_name(recording_id)))?;
    let meta_bytes = read_file(&dir.join(tracks_meta_file_name(recording_id)))?;
    let tracks_bytes = map_file(&dir.join(tracks_file_name(recording_id)))?;
    let bg_path = dir.join(background_file_name(recording_id));
    let background = match fs::read(&bg_path) {
        Ok(b) => Some(b),
        Err(e) if e.kind() == io::ErrorKind::NotFound => None,
        Err(e) => return Err(io_error(&bg_path, e)),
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
    let entries = fs::read_dir(dir).map_err(|e| io_error(dir, e))?;
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| io_error(dir, e))?;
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
fn recording_ids<'a>(names: impl Iterator<Item = &'a str>) -> Vec<u32> {
    let mut ids: Vec<u32> = names
        .filter_map(|name| {
            let prefix = name.strip_suffix("_recordingMeta.csv")?;
            if prefix.is_empty() || !prefix.bytes().all(|b| b.is_ascii_digit()) {
                return None;
            }
            let id = prefix.parse::<u32>().ok()?;
            (recording_meta_file_name(id) == name).then_some(id)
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
            .map_err(|e| io_error(&mem.path_of(&name), e))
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

// ---------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------

/// Checks that `rec` can be written and read back: equal column lengths, contiguous
/// frames matching each track's meta, finite floats, unique track ids.
pub fn validate_recording(rec: &Recording) -> Result<(), RoundError> {
    let rid = rec.meta.recording_id;
    let bad = |track_id: u32, message: String| RoundError::InvalidRecording {
        recording_id: rid,
        track_id,
        message,
    };
    let m = &rec.meta;
    for (name, v) in [
        ("frameRate", m.frame_rate),
        ("speedLimit", m.speed_limit),
        ("duration", m.duration),
        ("latLocation", m.lat_location),
        ("lonLocation", m.lon_location),
        ("xUtmOrigin", m.x_utm_origin),
        ("yUtmOrigin", m.y_utm_origin),
        ("orthoPxToMeter", m.ortho_px_to_meter),
    ] {
        if !v.is_finite() {
            return Err(bad(0, format!("recordingMeta {name} is {v}")));
        }
    }
    let mut ids: Vec<u32> = rec.tracks.iter().map(|t| t.meta.track_id).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(bad(w[0], "duplicate track id".into()));
    }
    for t in &rec.tracks {
        let id = t.meta.track_id;
        let f = &t.frames;
        let n = f.frame.len();
        let cols = float_columns(f);
        for (name, c) in FLOAT_COLS.iter().zip(cols) {
            if c.len() != n {
                return Err(bad(
                    id,
                    format!("column {name} has {} values, frame has {n}", c.len()),
                ));
            }
            if let Some(v) = c.iter().find(|v| !v.is_finite()) {
                return Err(bad(id, format!("column {name} holds {v}")));
            }
        }
        for (name, v) in [("width", t.meta.width), ("length", t.meta.length)] {
            if !v.is_finite() {
                return Err(bad(id, format!("meta {name} is {v}")));
            }
        }
        if n == 0 {
            return Err(bad(id, "track has no frames".into()));
        }
        let contiguous = f
            .frame
            .iter()
            .enumerate()
            .all(|(i, &fr)| fr as u64 == t.meta.initial_frame as u64 + i as u64);
        if !contiguous || t.meta.final_frame != f.frame[n - 1] || t.meta.num_frames as usize != n {
            return Err(bad(
                id,
                format!(
                    "frames must be initialFrame..=finalFrame ({}..={}, numFrames {}) without gaps; found {n} frames {}..={}",
                    t.meta.initial_frame, t.meta.final_frame, t.meta.num_frames, f.frame[0], f.frame[n - 1]
                ),
            ));
        }
    }
    Ok(())
}

fn float_columns(f: &TrackFrames) -> [&[f64]; 13] {
    [
        &f.x,
        &f.y,
        &f.heading,
        &f.width,
        &f.length,
        &f.x_velocity,
        &f.y_velocity,
        &f.x_acceleration,
        &f.y_acceleration,
        &f.lon_velocity,
        &f.lat_velocity,
        &f.lon_acceleration,
        &f.lat_acceleration,
    ]
}

#[inline]
fn push_u32(buf: &mut Vec<u8>, mut v: u32) {
    let mut tmp = [0u8; 10];
    let mut i = tmp.len();
    loop {
        i -= 1;
        tmp[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    buf.extend_from_slice(&tmp[i..]);
}

/// Rounds to 6 decimals; -0 becomes 0. Values too large to scale are left alone.
#[inline]
fn round6(v: f64) -> f64 {
    let r = if v.abs() < 1e15 {
        (v * 1e6).round() / 1e6
    } else {
        v
    };
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

#[inline]
fn push_f64(buf: &mut Vec<u8>, ryu: &mut ryu::Buffer, v: f64) {
    let r = round6(v);
    let s = ryu.format_finite(r);
    // ryu prints integral values as "3.0": drop the ".0" for a shorter file.
    let s = s.strip_suffix(".0").unwrap_or(s);
    buf.extend_from_slice(s.as_bytes());
}

fn push_str(buf: &mut Vec<u8>, s: &str) {
    if s.bytes().any(|b| matches!(b, b',' | b'"' | b'\n' | b'\r')) {
        buf.push(b'"');
        for b in s.bytes() {
            if b == b'"' {
                buf.push(b'"');
            }
            buf.push(b);
        }
        buf.push(b'"');
    } else {
        buf.extend_from_slice(s.as_bytes());
    }
}

fn push_header(buf: &mut Vec<u8>, cols: &[&str]) {
    buf.extend_from_slice(cols.join(",").as_bytes());
    buf.push(b'\n');
}

fn format_track(buf: &mut Vec<u8>, recording_id: u32, t: &Track) {
    let mut ryu = ryu::Buffer::new();
    let f = &t.frames;
    let cols = float_columns(f);
    for i in 0..f.frame.len() {
        let frame = f.frame[i];
        push_u32(buf, recording_id);
        buf.push(b',');
        push_u32(buf, t.meta.track_id);
        buf.push(b',');
        push_u32(buf, frame);
        buf.push(b',');
        push_u32(buf, frame - t.meta.initial_frame);
        for c in &cols {
            buf.push(b',');
            push_f64(buf, &mut ryu, c[i]);
        }
        buf.push(b'\n');
    }
}

/// Writes `path` atomically (see [`crate::fsutil::write_atomic`]).
fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), RoundError> {
    crate::fsutil::write_atomic(path, write).map_err(|e| io_error(&e.path, e.source))
}

/// Writes recording `rec` into `dir` as rounD files (`NN_tracks.csv`, `NN_tracksMeta.csv`,
/// `NN_recordingMeta.csv`, and `NN_background.png` when present), each atomically.
///
/// The recording is validated first ([`validate_recording`]) so that what is written reads
/// back. Floats are rounded to 6 decimals; `recordingId` comes from `rec.meta`.
pub fn write_recording(dir: &Path, rec: &Recording) -> Result<(), RoundError> {
    validate_recording(rec)?;
    fs::create_dir_all(dir).map_err(|e| io_error(dir, e))?;
    let rid = rec.meta.recording_id;
    write_atomic(&dir.join(tracks_file_name(rid)), |w| write_tracks(w, rec))?;
    write_atomic(&dir.join(tracks_meta_file_name(rid)), |w| {
        w.write_all(&tracks_meta_bytes(rec))
    })?;
    write_atomic(&dir.join(recording_meta_file_name(rid)), |w| {
        w.write_all(&recording_meta_bytes(rec))
    })?;
    if let Some(png) = &rec.background_png {
        write_atomic(&dir.join(background_file_name(rid)), |w| w.write_all(png))?;
    }
    Ok(())
}

/// The files [`write_recording`] writes, as (file name, bytes), in memory (the browser's
/// downloads).
pub fn recording_files(rec: &Recording) -> Result<Vec<(String, Vec<u8>)>, RoundError> {
    validate_recording(rec)?;
    let rid = rec.meta.recording_id;
    let mut tracks = Vec::new();
    write_tracks(&mut tracks, rec).expect("writing to memory");
    let mut out = vec![
        (tracks_file_name(rid), tracks),
        (tracks_meta_file_name(rid), tracks_meta_bytes(rec)),
        (recording_meta_file_name(rid), recording_meta_bytes(rec)),
    ];
    if let Some(png) = &rec.background_png {
        out.push((background_file_name(rid), png.clone()));
    }
    Ok(out)
}

/// `NN_tracks.csv`, formatted in parallel batches of tracks.
fn write_tracks(w: &mut impl Write, rec: &Recording) -> io::Result<()> {
    let rid = rec.meta.recording_id;
    let mut buf = Vec::new();
    push_header(&mut buf, &TRACKS_COLUMNS);
    w.write_all(&buf)?;
    for batch in rec.tracks.chunks(64) {
        let bufs: Vec<Vec<u8>> = batch
            .par_iter()
            .map(|t| {
                let mut b = Vec::with_capacity(t.frames.len() * 110);
                format_track(&mut b, rid, t);
                b
            })
            .collect();
        for b in &bufs {
            w.write_all(b)?;
        }
    }
    Ok(())
}

fn tracks_meta_bytes(rec: &Recording) -> Vec<u8> {
    let rid = rec.meta.recording_id;
    let mut buf = Vec::with_capacity(64 * (rec.tracks.len() + 1));
    let mut ryu = ryu::Buffer::new();
    push_header(&mut buf, &TRACKS_META_COLUMNS);
    for t in &rec.tracks {
        let m = &t.meta;
        for v in [
            rid,
            m.track_id,
            m.initial_frame,
            m.final_frame,
            m.num_frames,
        ] {
            push_u32(&mut buf, v);
            buf.push(b',');
        }
        push_f64(&mut buf, &mut ryu, m.width);
        buf.push(b',');
        push_f64(&mut buf, &mut ryu, m.length);
        buf.push(b',');
        buf.extend_from_slice(m.class.as_str().as_bytes());
        buf.push(b'\n');
    }
    buf
}

fn recording_meta_bytes(rec: &Recording) -> Vec<u8> {
    let m = &rec.meta;
    let mut buf = Vec::new();
    let mut ryu = ryu::Buffer::new();
    push_header(&mut buf, &RECORDING_META_COLUMNS);
    push_u32(&mut buf, m.recording_id);
    buf.push(b',');
    push_u32(&mut buf, m.location_id);
    buf.push(b',');
    push_f64(&mut buf, &mut ryu, m.frame_rate);
    buf.push(b',');
    push_f64(&mut buf, &mut ryu, m.speed_limit);
    buf.push(b',');
    push_str(&mut buf, &m.weekday);
    buf.push(b',');
    push_str(&mut buf, &m.start_time);
    buf.push(b',');
    push_f64(&mut buf, &mut ryu, m.duration);
    for v in [m.num_tracks, m.num_vehicles, m.num_vrus] {
        buf.push(b',');
        push_u32(&mut buf, v);
    }
    for v in [
        m.lat_location,
        m.lon_location,
        m.x_utm_origin,
        m.y_utm_origin,
        m.ortho_px_to_meter,
    ] {
        buf.push(b',');
        push_f64(&mut buf, &mut ryu, v);
    }
    buf.push(b'\n');
    buf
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
