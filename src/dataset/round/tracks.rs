//! `NN_tracks.csv`: parsed from memory in parallel chunks split at line boundaries, with
//! a hand-written field splitter; files containing a `"` take the `csv` crate.

use super::*;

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
pub(super) enum Slot {
    Ignore,
    /// Index into the 4 integer columns (recordingId, trackId, frame, trackLifetime).
    Int(u8),
    /// Index into [`FLOAT_COLS`].
    Float(u8),
}

pub(super) const INT_COLS: [&str; 4] = ["recordingId", "trackId", "frame", "trackLifetime"];

/// Indices of the required tracks.csv columns in the file's header.
pub(super) struct TrackCols {
    pub(super) n_header: usize,
    pub(super) ints: [usize; 4],
    pub(super) floats: [usize; 13],
    /// Per header column, where its value goes.
    pub(super) slots: Vec<Slot>,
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
pub(super) fn fast_f64(line: &[u8], pos: usize) -> (Option<f64>, usize) {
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
pub(super) fn fast_u32(line: &[u8], pos: usize) -> (Option<u32>, usize) {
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
pub(super) fn field_end(line: &[u8], pos: usize) -> usize {
    memchr::memchr(b',', &line[pos..]).map_or(line.len(), |i| pos + i)
}

/// A maximal run of rows on consecutive lines belonging to the same track.
pub(super) struct Run {
    pub(super) track_id: u32,
    pub(super) first_line: usize,
    pub(super) last_line: usize,
    pub(super) lifetime: Vec<u32>,
    pub(super) frames: TrackFrames,
}

/// Output of parsing one chunk of tracks.csv (line numbers relative to the chunk's base).
pub(super) struct ChunkOut {
    pub(super) runs: Vec<Run>,
    /// Number of newline characters in the chunk.
    pub(super) newlines: usize,
    /// First `(recordingId, line)` seen, when the caller gave no expected id.
    pub(super) first_recording: Option<(u32, usize)>,
}

pub(super) struct RowParser<'a> {
    pub(super) file: &'a str,
    pub(super) cols: &'a TrackCols,
    pub(super) expected_recording: Option<u32>,
    pub(super) runs: Vec<Run>,
    pub(super) first_recording: Option<(u32, usize)>,
    pub(super) frames_hint: &'a (dyn Fn(u32) -> usize + Sync),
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
pub(super) fn parse_chunk(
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

pub(super) fn append_frames(dst: &mut TrackFrames, src: TrackFrames) {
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
pub(super) fn merge_runs(
    runs: impl Iterator<Item = Run>,
    file: &str,
) -> Result<Vec<ParsedTrack>, RoundError> {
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
pub(super) const MIN_CHUNK: usize = 256 * 1024;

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
pub(super) fn parse_tracks_csv_sized(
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
pub(super) fn parse_tracks_quoted(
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
