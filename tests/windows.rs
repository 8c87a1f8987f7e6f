//! Learning windows on the bundled sample: shape, normalisation, undoing it, the split.

use std::path::Path;

use pita::dataset::windows::{count_windows, recording_windows, split_by_recording, WindowConfig};
use pita::dataset::{round, Recording};

fn sample() -> Vec<Recording> {
    round::read_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample")).unwrap()
}

#[test]
fn windows_start_at_the_origin_heading_along_x_and_undo_exactly() {
    let cfg = WindowConfig::default();
    let mut total = 0;
    for rec in sample() {
        let ws = recording_windows(&rec, &cfg);
        assert_eq!(ws.len(), count_windows(&rec, &cfg));
        total += ws.len();
        for w in &ws {
            assert_eq!(w.xy.len(), 350);
            assert!(w.xy[0][0].abs() < 1e-9 && w.xy[0][1].abs() < 1e-9);
            // The first steps go along +x (heading column = direction of travel).
            let t = rec.track(w.track_id).unwrap();
            let i0 = t.index_of_frame(w.start_frame).unwrap();
            let later = w.xy[10];
            if t.frames.lon_velocity[i0] > 3.0 {
                assert!(
                    later[0] > 0.0 && later[1].abs() < 0.3 * later[0],
                    "{later:?}"
                );
            }
            // Undoing the start pose gives back the track's positions.
            for (k, p) in w.scene_xy().iter().enumerate() {
                assert!(
                    (p[0] - t.frames.x[i0 + k]).abs() < 1e-9
                        && (p[1] - t.frames.y[i0 + k]).abs() < 1e-9
                );
            }
        }
    }
    assert!(total > 50, "sample yields {total} windows");
}

#[test]
fn stride_and_length_are_configurable() {
    let rec = &sample()[0];
    let a = count_windows(
        rec,
        &WindowConfig {
            length: 100,
            stride: 50,
            ..Default::default()
        },
    );
    let b = count_windows(
        rec,
        &WindowConfig {
            length: 100,
            stride: 25,
            ..Default::default()
        },
    );
    let c = count_windows(
        rec,
        &WindowConfig {
            length: 400,
            stride: 25,
            ..Default::default()
        },
    );
    assert!(b > a && a > c, "{a} {b} {c}");
    let ws = recording_windows(
        rec,
        &WindowConfig {
            length: 100,
            stride: 50,
            ..Default::default()
        },
    );
    assert!(ws.iter().all(|w| w.xy.len() == 100));
    // Windows of one track start a multiple of `stride` frames apart (standstill skipped).
    for p in ws.windows(2) {
        if p[0].track_id == p[1].track_id {
            assert_eq!((p[1].start_frame - p[0].start_frame) % 50, 0);
        }
    }
}

#[test]
fn split_keeps_whole_recordings_together() {
    let ids: Vec<u32> = sample().iter().map(|r| r.meta.recording_id).collect();
    let s = split_by_recording(&ids, 0.34, 0);
    assert_eq!(s.train.len() + s.validation.len(), ids.len());
    assert_eq!(s.validation.len(), 1);
    assert_eq!(s, split_by_recording(&ids, 0.34, 0));
    for id in &ids {
        assert_ne!(s.is_validation(*id), s.train.contains(id));
    }
}

#[test]
fn split_by_location_puts_every_location_in_both_sets() {
    let recs: Vec<(u32, u32)> = (0..3)
        .flat_map(|loc| (1..=4).map(move |s| (loc * 10 + s, loc)))
        .collect();
    let s = pita::dataset::windows::split_by_location(&recs, 0.2, 2024);
    assert_eq!(s.validation.len(), 3, "{s:?}");
    assert_eq!(s.train.len(), 9);
    for loc in 0..3 {
        let n_val = s.validation.iter().filter(|id| *id / 10 == loc).count();
        assert_eq!(n_val, 1, "location {loc}: {s:?}");
    }
    // One recording in a location: it trains.
    let s = pita::dataset::windows::split_by_location(&[(1, 0), (2, 1), (3, 1)], 0.5, 1);
    assert!(s.train.contains(&1) && s.validation.len() == 1);
    // No location with two recordings: split across them all.
    let s = pita::dataset::windows::split_by_location(&[(1, 0), (2, 1), (3, 2)], 0.34, 1);
    assert_eq!((s.train.len(), s.validation.len()), (2, 1));
}
