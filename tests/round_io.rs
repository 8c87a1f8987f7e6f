//! Integration tests of the rounD reader/writer through the public API only.

use std::fs;
use std::path::Path;

use pita::dataset::round::*;
use pita::dataset::*;

const REC: u32 = 7;
const TRACKS: &str = "07_tracks.csv";
const TMETA: &str = "07_tracksMeta.csv";
const RMETA: &str = "07_recordingMeta.csv";

/// (track id, class, initial frame, number of frames). Lines in tracks.csv:
/// track 0 → lines 2..=51, track 1 → lines 52..=81, track 2 → lines 82..=101.
const SPEC: [(u32, Class, u32, u32); 3] = [
    (0, Class::Car, 0, 50),
    (1, Class::Pedestrian, 10, 30),
    (2, Class::Truck, 5, 20),
];

fn make_track(recording_id: u32, id: u32, class: Class, initial: u32, n: u32) -> Track {
    let mut f = TrackFrames::default();
    let (w, l) = if class.is_vru() {
        (0.0, 0.0)
    } else {
        (1.8 + id as f64 * 0.1234567, 4.5)
    };
    for i in 0..n {
        let t = i as f64 * 0.04;
        let s = id as f64 + 1.0;
        f.frame.push(initial + i);
        f.x.push(10.0 * s + 3.123456789 * t);
        f.y.push(-20.0 * s - 1.987654321 * t);
        f.heading.push((35.7 * s + 2.5 * t) % 360.0);
        f.width.push(w);
        f.length.push(l);
        f.x_velocity.push(3.123456789 - 0.001 * i as f64);
        f.y_velocity.push(-1.987654321);
        f.x_acceleration.push(-0.0000004 * i as f64);
        f.y_acceleration.push(1e-7);
        f.lon_velocity.push(3.7 + 1e-3 * t);
        f.lat_velocity.push(-0.0);
        f.lon_acceleration.push(0.25 * s);
        f.lat_acceleration.push(-12345.6789012);
    }
    Track {
        meta: TrackMeta {
            recording_id,
            track_id: id,
            initial_frame: initial,
            final_frame: initial + n - 1,
            num_frames: n,
            width: w,
            length: l,
            class,
        },
        frames: f,
    }
}

fn make_recording(recording_id: u32) -> Recording {
    let tracks: Vec<Track> = SPEC
        .iter()
        .map(|&(id, c, i, n)| make_track(recording_id, id, c, i, n))
        .collect();
    Recording {
        meta: RecordingMeta {
            recording_id,
            location_id: 0,
            frame_rate: 25.0,
            speed_limit: 13.8889,
            weekday: "monday".into(),
            start_time: "8".into(),
            duration: 2.0,
            num_tracks: 3,
            num_vehicles: 2,
            num_vrus: 1,
            lat_location: 50.7896,
            lon_location: 6.0436789,
            x_utm_origin: 294000.123456,
            y_utm_origin: 5628000.654321,
            ortho_px_to_meter: 0.0126999352667008,
        },
        tracks,
        background_png: None,
    }
}

fn written() -> (tempfile::TempDir, Recording) {
    let dir = tempfile::tempdir().unwrap();
    let rec = make_recording(REC);
    write_recording(dir.path(), &rec).unwrap();
    (dir, rec)
}

fn lines(dir: &Path, name: &str) -> Vec<String> {
    fs::read_to_string(dir.join(name))
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

fn put_lines(dir: &Path, name: &str, lines: &[String]) {
    fs::write(dir.join(name), lines.join("\n") + "\n").unwrap();
}

/// Applies `edit` to the lines of `name` (index 0 = line 1 = header).
fn edit(dir: &Path, name: &str, edit: impl FnOnce(&mut Vec<String>)) {
    let mut l = lines(dir, name);
    edit(&mut l);
    put_lines(dir, name, &l);
}

/// Replaces field `col` (by header name) on line `line` (1-based) of `name`.
fn set_field(dir: &Path, name: &str, line: usize, col: &str, value: &str) {
    edit(dir, name, |l| {
        let ci = l[0].split(',').position(|h| h == col).unwrap();
        let mut f: Vec<String> = l[line - 1].split(',').map(str::to_string).collect();
        f[ci] = value.to_string();
        l[line - 1] = f.join(",");
    });
}

fn read_err(dir: &Path) -> String {
    match read_recording(dir, REC) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

#[track_caller]
fn assert_contains(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error {msg:?} does not contain {p:?}");
    }
}

fn assert_close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: length");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= 1e-6, "{what}[{i}]: {x} vs {y}");
    }
}

fn assert_recordings_close(a: &Recording, b: &Recording) {
    let (m, n) = (&a.meta, &b.meta);
    assert_eq!(m.recording_id, n.recording_id);
    assert_eq!(m.location_id, n.location_id);
    assert_eq!(m.weekday, n.weekday);
    assert_eq!(m.start_time, n.start_time);
    assert_eq!(
        (m.num_tracks, m.num_vehicles, m.num_vrus),
        (n.num_tracks, n.num_vehicles, n.num_vrus)
    );
    assert_close(
        &[
            m.frame_rate,
            m.speed_limit,
            m.duration,
            m.lat_location,
            m.lon_location,
            m.x_utm_origin,
            m.y_utm_origin,
            m.ortho_px_to_meter,
        ],
        &[
            n.frame_rate,
            n.speed_limit,
            n.duration,
            n.lat_location,
            n.lon_location,
            n.x_utm_origin,
            n.y_utm_origin,
            n.ortho_px_to_meter,
        ],
        "recordingMeta",
    );
    assert_eq!(a.background_png, b.background_png);
    assert_eq!(a.tracks.len(), b.tracks.len());
    for (s, t) in a.tracks.iter().zip(&b.tracks) {
        let (p, q) = (&s.meta, &t.meta);
        assert_eq!(
            (
                p.recording_id,
                p.track_id,
                p.initial_frame,
                p.final_frame,
                p.num_frames,
                p.class
            ),
            (
                q.recording_id,
                q.track_id,
                q.initial_frame,
                q.final_frame,
                q.num_frames,
                q.class
            )
        );
        assert_close(&[p.width, p.length], &[q.width, q.length], "meta size");
        let (f, g) = (&s.frames, &t.frames);
        assert_eq!(f.frame, g.frame);
        for (name, x, y) in [
            ("x", &f.x, &g.x),
            ("y", &f.y, &g.y),
            ("heading", &f.heading, &g.heading),
            ("width", &f.width, &g.width),
            ("length", &f.length, &g.length),
            ("x_velocity", &f.x_velocity, &g.x_velocity),
            ("y_velocity", &f.y_velocity, &g.y_velocity),
            ("x_acceleration", &f.x_acceleration, &g.x_acceleration),
            ("y_acceleration", &f.y_acceleration, &g.y_acceleration),
            ("lon_velocity", &f.lon_velocity, &g.lon_velocity),
            ("lat_velocity", &f.lat_velocity, &g.lat_velocity),
            ("lon_acceleration", &f.lon_acceleration, &g.lon_acceleration),
            ("lat_acceleration", &f.lat_acceleration, &g.lat_acceleration),
        ] {
            assert_close(x, y, name);
        }
    }
}

// ----------------------------------------------------------------------------------------
// Round trips and tolerated variations
// ----------------------------------------------------------------------------------------

#[test]
fn write_then_read_is_lossless_to_1e6() {
    let (dir, rec) = written();
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
    let ids: Vec<u32> = back.tracks.iter().map(|t| t.meta.track_id).collect();
    assert_eq!(ids, vec![0, 1, 2]);
    assert_eq!(back.num_rows(), 100);
}

#[test]
fn write_read_write_is_byte_identical() {
    let (dir, _) = written();
    let back = read_recording(dir.path(), REC).unwrap();
    let dir2 = tempfile::tempdir().unwrap();
    write_recording(dir2.path(), &back).unwrap();
    for name in [TRACKS, TMETA, RMETA] {
        assert_eq!(
            fs::read(dir.path().join(name)).unwrap(),
            fs::read(dir2.path().join(name)).unwrap(),
            "{name}"
        );
    }
}

#[test]
fn background_png_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = make_recording(REC);
    rec.background_png = Some(b"\x89PNG\r\n\x1a\nnot really".to_vec());
    write_recording(dir.path(), &rec).unwrap();
    assert!(dir.path().join("07_background.png").exists());
    let back = read_recording(dir.path(), REC).unwrap();
    assert_eq!(back.background_png, rec.background_png);
}

#[test]
fn headers_are_in_exact_order() {
    let (dir, _) = written();
    assert_eq!(
        lines(dir.path(), TRACKS)[0],
        "recordingId,trackId,frame,trackLifetime,xCenter,yCenter,heading,width,length,\
         xVelocity,yVelocity,xAcceleration,yAcceleration,lonVelocity,latVelocity,\
         lonAcceleration,latAcceleration"
    );
    assert_eq!(
        lines(dir.path(), TMETA)[0],
        "recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class"
    );
    assert_eq!(
        lines(dir.path(), RMETA)[0],
        "recordingId,locationId,frameRate,speedLimit,weekday,startTime,duration,numTracks,\
         numVehicles,numVRUs,latLocation,lonLocation,xUtmOrigin,yUtmOrigin,orthoPxToMeter"
    );
}

#[test]
fn written_values_are_rounded_integers_plain_and_no_negative_zero() {
    let (dir, _) = written();
    let l = lines(dir.path(), TRACKS);
    // Track 1 (pedestrian) starts at frame 10: trackLifetime 0.
    assert!(l[51].starts_with("7,1,10,0,"), "{}", l[51]);
    for line in &l[1..] {
        for f in line.split(',') {
            assert!(
                !f.starts_with("-0") || f.starts_with("-0."),
                "{f} in {line}"
            );
            assert_ne!(f, "-0");
            let dec = f.split('.').nth(1).unwrap_or("");
            assert!(dec.len() <= 6 || f.contains('e'), "{f} has > 6 decimals");
        }
    }
}

#[test]
fn no_tmp_files_left_after_write() {
    let (dir, rec) = written();
    // Writing again over existing files too.
    write_recording(dir.path(), &rec).unwrap();
    for e in fs::read_dir(dir.path()).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "left over {name}");
    }
}

#[test]
fn write_rejects_non_finite_values() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = make_recording(REC);
    rec.tracks[1].frames.x[3] = f64::NAN;
    let e = write_recording(dir.path(), &rec).unwrap_err().to_string();
    assert_contains(&e, &["track 1", "xCenter"]);
    assert!(!dir.path().join(TRACKS).exists());
}

#[test]
fn write_rejects_inconsistent_track() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = make_recording(REC);
    rec.tracks[2].meta.num_frames += 1;
    let e = write_recording(dir.path(), &rec).unwrap_err().to_string();
    assert_contains(&e, &["track 2"]);
}

#[test]
fn list_recordings_ignores_unrelated_files_and_read_dir_reads_all() {
    let dir = tempfile::tempdir().unwrap();
    for id in [3, 0, 12] {
        write_recording(dir.path(), &make_recording(id)).unwrap();
    }
    for junk in [
        "notes.txt",
        "7_recordingMeta.csv",
        "ab_recordingMeta.csv",
        "03_extra.csv",
    ] {
        fs::write(dir.path().join(junk), "x").unwrap();
    }
    fs::create_dir(dir.path().join("maps")).unwrap();
    assert_eq!(list_recordings(dir.path()).unwrap(), vec![0, 3, 12]);
    let all = read_dir(dir.path()).unwrap();
    let ids: Vec<u32> = all.iter().map(|r| r.meta.recording_id).collect();
    assert_eq!(ids, vec![0, 3, 12]);
    for r in &all {
        assert_recordings_close(r, &make_recording(r.meta.recording_id));
    }
}

#[test]
fn extra_columns_are_tolerated() {
    let (dir, rec) = written();
    for name in [TRACKS, TMETA, RMETA] {
        edit(dir.path(), name, |l| {
            for (i, line) in l.iter_mut().enumerate() {
                let mut f: Vec<&str> = line.split(',').collect();
                let v = if i == 0 { "extraColumn" } else { "whatever" };
                f.insert(2, v);
                f.push(if i == 0 { "trailingExtra" } else { "1.5" });
                *line = f.join(",");
            }
        });
    }
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
}

#[test]
fn bom_and_crlf_are_tolerated() {
    let (dir, rec) = written();
    for name in [TRACKS, TMETA, RMETA] {
        let l = lines(dir.path(), name);
        let text = format!("\u{feff}{}\r\n", l.join("\r\n"));
        fs::write(dir.path().join(name), text).unwrap();
    }
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
}

#[test]
fn integers_written_as_floats_are_tolerated() {
    let (dir, rec) = written();
    set_field(dir.path(), TRACKS, 2, "frame", "0.0");
    set_field(dir.path(), TRACKS, 3, "trackLifetime", "1.0");
    set_field(dir.path(), TMETA, 2, "numFrames", "50.0");
    set_field(dir.path(), RMETA, 2, "numTracks", "3.0");
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
}

#[test]
fn quoted_fields_use_the_fallback_parser() {
    let (dir, rec) = written();
    set_field(
        dir.path(),
        TRACKS,
        5,
        "xCenter",
        &format!("\"{}\"", rec.tracks[0].frames.x[3]),
    );
    edit(dir.path(), TRACKS, |l| {
        l[0] = l[0].replace("heading", "\"heading\"")
    });
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
    // Errors from the fallback still carry the line number.
    set_field(dir.path(), TRACKS, 9, "yCenter", "\"oops\"");
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, "line 9", "'yCenter'", "oops"],
    );
}

#[test]
fn tracks_need_not_be_sorted_by_id() {
    let (dir, rec) = written();
    edit(dir.path(), TRACKS, |l| {
        // Track 2 first, then tracks 0 and 1 interleaved row by row.
        let t0: Vec<String> = l[1..51].to_vec();
        let t1: Vec<String> = l[51..81].to_vec();
        let t2: Vec<String> = l[81..101].to_vec();
        let mut body = t2;
        for i in 0..50 {
            body.push(t0[i].clone());
            if i < 30 {
                body.push(t1[i].clone());
            }
        }
        l.truncate(1);
        l.extend(body);
    });
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
}

#[test]
fn blank_lines_are_skipped() {
    let (dir, rec) = written();
    edit(dir.path(), TRACKS, |l| {
        l.insert(20, String::new());
        l.push(String::new());
    });
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
}

#[test]
fn large_file_parsed_in_parallel_chunks_reports_exact_lines() {
    // ~20k rows: several chunks. An error deep in the file must name its exact line.
    let dir = tempfile::tempdir().unwrap();
    let mut rec = make_recording(REC);
    rec.tracks = (0..40)
        .map(|id| make_track(REC, id, Class::Car, id * 3, 500))
        .collect();
    write_recording(dir.path(), &rec).unwrap();
    let back = read_recording(dir.path(), REC).unwrap();
    assert_recordings_close(&rec, &back);
    let line = 1 + 37 * 500 + 123;
    set_field(dir.path(), TRACKS, line, "latVelocity", "1.2.3");
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, &format!("line {line},"), "'latVelocity'", "'1.2.3'"],
    );
}

#[test]
fn parse_entry_points_accept_bytes() {
    let (dir, rec) = written();
    let t = fs::read(dir.path().join(TRACKS)).unwrap();
    let parsed = parse_tracks_csv(&t, "x.csv", None).unwrap();
    assert_eq!(parsed.recording_id, Some(REC));
    assert_eq!(parsed.tracks.len(), 3);
    assert_eq!(parsed.tracks[1].first_line, 52);
    let m =
        parse_tracks_meta_csv(&fs::read(dir.path().join(TMETA)).unwrap(), "m.csv", None).unwrap();
    assert_eq!(m[2].meta.final_frame, rec.tracks[2].meta.final_frame);
    assert_eq!(m[2].meta.class, Class::Truck);
    assert_eq!(m[2].line, 4);
    let r = parse_recording_meta_csv(&fs::read(dir.path().join(RMETA)).unwrap(), "r.csv", None)
        .unwrap();
    assert_eq!(r.weekday, "monday");
    // Garbage never panics.
    for junk in [
        &b""[..],
        b"\xEF\xBB\xBF",
        b"\n\n",
        b"a,b\n1,2",
        b"\"unterminated",
        b"\xff\xfe,\x00\n\x80",
        b"recordingId,trackId\n",
    ] {
        assert!(parse_tracks_csv(junk, "j", None).is_err());
        assert!(parse_tracks_meta_csv(junk, "j", None).is_err());
        assert!(parse_recording_meta_csv(junk, "j", None).is_err());
    }
}

// ----------------------------------------------------------------------------------------
// Bad input: one test per case
// ----------------------------------------------------------------------------------------

#[test]
fn error_missing_file() {
    let (dir, _) = written();
    fs::remove_file(dir.path().join(TMETA)).unwrap();
    let e = read_err(dir.path());
    assert_contains(&e, &[TMETA, "not found"]);
    assert!(e.contains(&dir.path().display().to_string()), "{e}");
}

#[test]
fn error_missing_recording() {
    let (dir, _) = written();
    let e = read_recording(dir.path(), 8).unwrap_err().to_string();
    assert_contains(&e, &["08_recordingMeta.csv", "not found"]);
}

#[test]
fn error_empty_tracks_file() {
    let (dir, _) = written();
    fs::write(dir.path().join(TRACKS), "").unwrap();
    assert_contains(&read_err(dir.path()), &[TRACKS, "empty"]);
}

#[test]
fn error_empty_tracks_meta_file() {
    let (dir, _) = written();
    fs::write(dir.path().join(TMETA), "\u{feff}\r\n").unwrap();
    assert_contains(&read_err(dir.path()), &[TMETA, "empty"]);
}

#[test]
fn error_missing_column_in_tracks() {
    let (dir, _) = written();
    edit(dir.path(), TRACKS, |l| {
        l[0] = l[0].replace("xCenter", "xCentre")
    });
    assert_contains(&read_err(dir.path()), &[TRACKS, "line 1", "'xCenter'"]);
}

#[test]
fn error_missing_column_in_tracks_meta() {
    let (dir, _) = written();
    edit(dir.path(), TMETA, |l| l[0] = l[0].replace("class", "kind"));
    assert_contains(&read_err(dir.path()), &[TMETA, "line 1", "'class'"]);
}

#[test]
fn error_missing_column_in_recording_meta() {
    let (dir, _) = written();
    edit(dir.path(), RMETA, |l| {
        l[0] = l[0].replace("frameRate", "fps")
    });
    assert_contains(&read_err(dir.path()), &[RMETA, "line 1", "'frameRate'"]);
}

#[test]
fn error_too_few_fields() {
    let (dir, _) = written();
    edit(dir.path(), TRACKS, |l| {
        let f: Vec<&str> = l[29].split(',').collect();
        l[29] = f[..10].join(",");
    });
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, "line 30", "17", "found 10"],
    );
}

#[test]
fn error_non_numeric_float() {
    let (dir, _) = written();
    set_field(dir.path(), TRACKS, 57, "xCenter", "abc");
    assert_contains(
        &read_err(dir.path()),
        &[
            TRACKS,
            "line 57,",
            "column 'xCenter'",
            "'abc' is not a number",
        ],
    );
}

#[test]
fn error_non_numeric_integer() {
    let (dir, _) = written();
    set_field(dir.path(), TRACKS, 12, "frame", "twelve");
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, "line 12,", "'frame'", "twelve"],
    );
}

#[test]
fn error_fractional_integer() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 3, "initialFrame", "10.5");
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 3,", "'initialFrame'", "10.5"],
    );
}

#[test]
fn error_nan() {
    for nan in ["nan", "NaN", "NAN"] {
        let (dir, _) = written();
        set_field(dir.path(), TRACKS, 40, "heading", nan);
        assert_contains(
            &read_err(dir.path()),
            &[TRACKS, "line 40,", "'heading'", nan, "not a finite number"],
        );
    }
}

#[test]
fn error_infinity() {
    for inf in ["inf", "-inf", "infinity", "+Infinity", "1e999"] {
        let (dir, _) = written();
        set_field(dir.path(), TRACKS, 90, "yAcceleration", inf);
        assert_contains(
            &read_err(dir.path()),
            &[
                TRACKS,
                "line 90,",
                "'yAcceleration'",
                inf,
                "not a finite number",
            ],
        );
    }
}

#[test]
fn error_nan_in_meta_files() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 2, "width", "NaN");
    assert_contains(&read_err(dir.path()), &[TMETA, "line 2,", "'width'"]);
    let (dir, _) = written();
    set_field(dir.path(), RMETA, 2, "orthoPxToMeter", "inf");
    assert_contains(
        &read_err(dir.path()),
        &[RMETA, "line 2,", "'orthoPxToMeter'"],
    );
}

#[test]
fn error_frames_out_of_order() {
    let (dir, _) = written();
    // Line 11 holds frame 9 of track 0; replace it by frame 3's row.
    edit(dir.path(), TRACKS, |l| l[10] = l[4].clone());
    assert_contains(
        &read_err(dir.path()),
        &[
            TRACKS,
            "line 11,",
            "'frame'",
            "track 0",
            "frame 3 after frame 8",
        ],
    );
}

#[test]
fn error_duplicated_frame() {
    let (dir, _) = written();
    // Duplicate line 60 (track 1) right after itself.
    edit(dir.path(), TRACKS, |l| {
        let dup = l[59].clone();
        l.insert(60, dup);
    });
    assert_contains(
        &read_err(dir.path()),
        &[
            TRACKS,
            "line 61,",
            "'frame'",
            "track 1",
            "frame 18 after frame 18",
        ],
    );
}

#[test]
fn error_gap_in_frames() {
    let (dir, _) = written();
    edit(dir.path(), TRACKS, |l| {
        l.remove(85);
    });
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, "line 86,", "'frame'", "track 2", "gap"],
    );
}

#[test]
fn error_track_lifetime() {
    let (dir, _) = written();
    set_field(dir.path(), TRACKS, 70, "trackLifetime", "3");
    assert_contains(
        &read_err(dir.path()),
        &[
            TRACKS,
            "line 70,",
            "'trackLifetime'",
            "track 1",
            "expected 18",
        ],
    );
}

#[test]
fn error_track_missing_from_tracks_meta() {
    let (dir, _) = written();
    edit(dir.path(), TMETA, |l| {
        l.remove(2);
    });
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, "line 52,", "track 1", "not in 07_tracksMeta.csv"],
    );
}

#[test]
fn error_track_missing_from_tracks() {
    let (dir, _) = written();
    edit(dir.path(), TRACKS, |l| {
        l.drain(81..101);
    });
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 4,", "track 2", "not in 07_tracks.csv"],
    );
}

#[test]
fn error_initial_frame_mismatch() {
    let (dir, _) = written();
    // Track 1 really spans 10..=39; claim 11..=39 (numFrames adjusted to stay consistent).
    set_field(dir.path(), TMETA, 3, "initialFrame", "11");
    set_field(dir.path(), TMETA, 3, "numFrames", "29");
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 3,", "'initialFrame'", "track 1", "11", "10"],
    );
}

#[test]
fn error_final_frame_mismatch() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 4, "finalFrame", "30");
    set_field(dir.path(), TMETA, 4, "numFrames", "26");
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 4,", "'finalFrame'", "track 2", "30", "24"],
    );
}

#[test]
fn error_num_frames_inconsistent() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 2, "numFrames", "49");
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 2,", "'numFrames'", "track 0", "49"],
    );
}

#[test]
fn error_final_before_initial() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 2, "finalFrame", "0");
    set_field(dir.path(), TMETA, 2, "initialFrame", "5");
    assert_contains(&read_err(dir.path()), &[TMETA, "line 2,", "'finalFrame'"]);
}

#[test]
fn error_unknown_class() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 3, "class", "hovercraft");
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 3,", "'class'", "hovercraft"],
    );
}

#[test]
fn error_duplicate_track_in_tracks_meta() {
    let (dir, _) = written();
    edit(dir.path(), TMETA, |l| {
        let dup = l[1].clone();
        l.push(dup);
    });
    assert_contains(
        &read_err(dir.path()),
        &[
            TMETA,
            "line 5,",
            "'trackId'",
            "duplicate track id 0",
            "line 2",
        ],
    );
}

#[test]
fn error_recording_id_in_tracks() {
    let (dir, _) = written();
    set_field(dir.path(), TRACKS, 33, "recordingId", "8");
    assert_contains(
        &read_err(dir.path()),
        &[TRACKS, "line 33,", "'recordingId'", "8", "expected 7"],
    );
}

#[test]
fn error_recording_id_in_tracks_meta() {
    let (dir, _) = written();
    set_field(dir.path(), TMETA, 2, "recordingId", "0");
    assert_contains(
        &read_err(dir.path()),
        &[TMETA, "line 2,", "'recordingId'", "expected 7"],
    );
}

#[test]
fn error_recording_id_in_recording_meta() {
    let (dir, _) = written();
    set_field(dir.path(), RMETA, 2, "recordingId", "17");
    assert_contains(
        &read_err(dir.path()),
        &[RMETA, "line 2,", "'recordingId'", "17", "expected 7"],
    );
}

#[test]
fn error_recording_meta_without_rows() {
    let (dir, _) = written();
    edit(dir.path(), RMETA, |l| l.truncate(1));
    assert_contains(
        &read_err(dir.path()),
        &[RMETA, "exactly one data row", "found 0"],
    );
}

#[test]
fn error_recording_meta_with_two_rows() {
    let (dir, _) = written();
    edit(dir.path(), RMETA, |l| {
        let dup = l[1].clone();
        l.push(dup);
    });
    assert_contains(
        &read_err(dir.path()),
        &[RMETA, "exactly one data row", "found 2"],
    );
}
