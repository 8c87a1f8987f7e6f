//! Writing a recording: validated first, each file atomically, floats rounded to 6
//! decimals in their shortest form (`ryu`).

use super::*;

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

pub(super) fn float_columns(f: &TrackFrames) -> [&[f64]; 13] {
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
pub(super) fn push_u32(buf: &mut Vec<u8>, mut v: u32) {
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
pub(super) fn round6(v: f64) -> f64 {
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
pub(super) fn push_f64(buf: &mut Vec<u8>, ryu: &mut ryu::Buffer, v: f64) {
    let r = round6(v);
    let s = ryu.format_finite(r);
    // ryu prints integral values as "3.0": drop the ".0" for a shorter file.
    let s = s.strip_suffix(".0").unwrap_or(s);
    buf.extend_from_slice(s.as_bytes());
}

pub(super) fn push_str(buf: &mut Vec<u8>, s: &str) {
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

pub(super) fn push_header(buf: &mut Vec<u8>, cols: &[&str]) {
    buf.extend_from_slice(cols.join(",").as_bytes());
    buf.push(b'\n');
}

pub(super) fn format_track(buf: &mut Vec<u8>, recording_id: u32, t: &Track) {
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
pub(super) fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), RoundError> {
    crate::fsutil::write_atomic(path, write).map_err(|e| RoundError::io(&e.path, e.source))
}

/// Writes recording `rec` into `dir` as rounD files (`NN_tracks.csv`, `NN_tracksMeta.csv`,
/// `NN_recordingMeta.csv`, and `NN_background.png` when present), each atomically.
///
/// The recording is validated first ([`validate_recording`]) so that what is written reads
/// back. Floats are rounded to 6 decimals; `recordingId` comes from `rec.meta`.
pub fn write_recording(dir: &Path, rec: &Recording) -> Result<(), RoundError> {
    validate_recording(rec)?;
    fs::create_dir_all(dir).map_err(|e| RoundError::io(dir, e))?;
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
pub(super) fn write_tracks(w: &mut impl Write, rec: &Recording) -> io::Result<()> {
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

pub(super) fn tracks_meta_bytes(rec: &Recording) -> Vec<u8> {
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

pub(super) fn recording_meta_bytes(rec: &Recording) -> Vec<u8> {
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
