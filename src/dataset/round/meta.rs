//! `NN_tracksMeta.csv` and `NN_recordingMeta.csv`.

use super::*;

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
    if (meta.frame_rate - FRAME_RATE).abs() > 1e-9 {
        // Windows, models, projection and checks all step at kbm::DT.
        return Err(RoundError::OutOfRange {
            file: file.to_string(),
            line,
            column: "frameRate",
            value: display_value(rec.get(c[2]).unwrap_or(b"")),
            expected: "25 frames per second, rounD's rate, at which every model and check steps",
        });
    }
    let mut expected = expected_recording_id;
    check_recording_id(&mut expected, meta.recording_id, file, line)?;
    Ok(meta)
}
