//! The traffic synthesizer: determinism, no overlaps, on the road, dynamically
//! consistent columns, class mix and volume. Short recordings keep the debug run fast.

use std::sync::OnceLock;

use pita::dataset::stats::{find_overlaps, motion_stats};
use pita::dataset::{round, Class, Recording};
use pita::geometry::wrap_pi;
use pita::kbm::{gradient, DT};
use pita::map::{self, LaneletMap, MapCatalog};
use pita::synth::{synthesize, SynthConfig};

fn cfg(location: u32, minutes: f64, seed: u64) -> SynthConfig {
    SynthConfig {
        minutes,
        seed,
        flow_per_hour: map::site(location).unwrap().default_flow,
        ..Default::default()
    }
}

fn run(location: u32, c: &SynthConfig) -> (LaneletMap, Recording) {
    let m = MapCatalog::default().load(location).unwrap();
    let (rec, _) = synthesize(&m, map::site(location).unwrap(), c, &mut |_| {}).unwrap();
    (m, rec)
}

/// Three-minute recordings of every location, shared by the tests.
fn recordings() -> &'static Vec<(LaneletMap, Recording)> {
    static R: OnceLock<Vec<(LaneletMap, Recording)>> = OnceLock::new();
    R.get_or_init(|| (0..3).map(|l| run(l, &cfg(l, 3.0, 11))).collect())
}

#[test]
fn same_seed_same_recording_other_seed_other_recording() {
    let c = cfg(0, 1.5, 5);
    let (_, a) = run(0, &c);
    let (_, b) = run(0, &c);
    assert_eq!(a, b);
    let (_, d) = run(0, &SynthConfig { seed: 6, ..c });
    assert_ne!(a.tracks, d.tracks);
}

#[test]
fn boxes_never_overlap_and_vehicles_stay_on_the_road() {
    for (m, rec) in recordings() {
        assert_eq!(
            find_overlaps(rec, 0.0),
            vec![],
            "location {}",
            rec.meta.location_id
        );
        for t in &rec.tracks {
            for i in (0..t.frames.len()).step_by(10) {
                let p = [t.frames.x[i], t.frames.y[i]];
                assert!(
                    m.on_drivable(p, 0.5),
                    "track {} frame {} off road at {p:?}",
                    t.meta.track_id,
                    t.frames.frame[i]
                );
            }
        }
    }
}

#[test]
fn velocity_and_acceleration_columns_are_the_derivatives_of_the_positions() {
    for (_, rec) in recordings() {
        for t in &rec.tracks {
            let f = &t.frames;
            let vx = gradient(&f.x, DT);
            let vy = gradient(&f.y, DT);
            let ax = gradient(&f.x_velocity, DT);
            for i in 0..f.len() {
                assert!(
                    (vx[i] - f.x_velocity[i]).abs() < 1e-3,
                    "xVelocity track {}",
                    t.meta.track_id
                );
                assert!(
                    (vy[i] - f.y_velocity[i]).abs() < 1e-3,
                    "yVelocity track {}",
                    t.meta.track_id
                );
                assert!(
                    (ax[i] - f.x_acceleration[i]).abs() < 2e-2,
                    "xAcceleration track {}",
                    t.meta.track_id
                );
                // lon/lat are the same vector in the heading frame.
                let h = f.heading[i].to_radians();
                let lon = f.x_velocity[i] * h.cos() + f.y_velocity[i] * h.sin();
                let lat = -f.x_velocity[i] * h.sin() + f.y_velocity[i] * h.cos();
                assert!(
                    (lon - f.lon_velocity[i]).abs() < 1e-4
                        && (lat - f.lat_velocity[i]).abs() < 1e-4
                );
                assert!((0.0..360.0).contains(&f.heading[i]));
            }
            // Heading follows the direction of travel when moving.
            for i in 0..f.len() {
                let v = f.x_velocity[i].hypot(f.y_velocity[i]);
                if v > 3.0 {
                    let d =
                        wrap_pi(f.y_velocity[i].atan2(f.x_velocity[i]) - f.heading[i].to_radians());
                    assert!(
                        d.abs() < 0.25,
                        "track {} heading off travel by {d} rad",
                        t.meta.track_id
                    );
                }
            }
        }
    }
}

#[test]
fn motion_is_plausible() {
    for (_, rec) in recordings() {
        let s = motion_stats([rec]);
        let loc = rec.meta.location_id;
        assert!(
            s.max_lat_accel < 3.5,
            "location {loc}: lateral accel {}",
            s.max_lat_accel
        );
        assert!(
            s.p999_abs_accel < 6.0,
            "location {loc}: p99.9 |a| {}",
            s.p999_abs_accel
        );
        assert!(
            s.max_abs_accel < 10.0,
            "location {loc}: |a| {}",
            s.max_abs_accel
        );
        assert!(
            s.speed.max < 50.0 / 3.6 * 1.2,
            "location {loc}: speed {}",
            s.speed.max
        );
        assert!(
            s.speed.p95 > 6.0,
            "location {loc}: p95 speed {} (gridlock?)",
            s.speed.p95
        );
        assert!(
            s.share_at_least_350 > 0.2,
            "location {loc}: {}",
            s.share_at_least_350
        );
    }
}

#[test]
fn volume_and_class_mix_are_like_round() {
    for (_, rec) in recordings() {
        let n = rec.tracks.len() as f64;
        let per_10_min = n * 10.0 / 3.0;
        assert!(
            (100.0..500.0).contains(&per_10_min),
            "location {}: {per_10_min}",
            rec.meta.location_id
        );
        let cars = rec
            .tracks
            .iter()
            .filter(|t| t.meta.class == Class::Car)
            .count() as f64;
        assert!(cars / n > 0.7, "cars {}", cars / n);
        for t in &rec.tracks {
            let m = &t.meta;
            assert!(
                m.length > 1.5 && m.length < 13.0 && m.width > 0.6 && m.width < 2.7,
                "{m:?}"
            );
            assert_eq!(m.num_frames, m.final_frame - m.initial_frame + 1);
        }
        assert_eq!(rec.meta.num_tracks as usize, rec.tracks.len());
        assert!(rec
            .background_png
            .as_ref()
            .is_some_and(|p| p.starts_with(b"\x89PNG")));
    }
}

#[test]
fn synthesized_recording_round_trips_through_the_files() {
    let (_, rec) = &recordings()[1];
    let dir = tempfile::tempdir().unwrap();
    round::write_recording(dir.path(), rec).unwrap();
    let back = round::read_recording(dir.path(), rec.meta.recording_id).unwrap();
    assert_eq!(back.tracks.len(), rec.tracks.len());
    for (a, b) in back.tracks.iter().zip(&rec.tracks) {
        assert_eq!(
            (
                a.meta.track_id,
                a.meta.initial_frame,
                a.meta.final_frame,
                a.meta.class
            ),
            (
                b.meta.track_id,
                b.meta.initial_frame,
                b.meta.final_frame,
                b.meta.class
            )
        );
        assert!(
            (a.meta.length - b.meta.length).abs() <= 1e-6
                && (a.meta.width - b.meta.width).abs() <= 1e-6
        );
        for (x, y) in a.frames.x.iter().zip(&b.frames.x) {
            assert!((x - y).abs() <= 1e-6);
        }
    }
}

#[test]
fn bad_settings_are_errors() {
    let m = MapCatalog::default().load(0).unwrap();
    let site = map::site(0).unwrap();
    for c in [
        SynthConfig {
            minutes: 0.0,
            ..Default::default()
        },
        SynthConfig {
            minutes: f64::NAN,
            ..Default::default()
        },
        SynthConfig {
            flow_per_hour: -1.0,
            ..Default::default()
        },
    ] {
        assert!(synthesize(&m, site, &c, &mut |_| {}).is_err());
    }
}
