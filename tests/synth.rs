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

// ---- pedestrians and cyclists ----

/// Four-minute recordings of every location with raised VRU flows (300 pedestrians and
/// 150 cyclists per hour), shared by the VRU tests.
fn vru_recordings() -> &'static Vec<(LaneletMap, Recording)> {
    static R: OnceLock<Vec<(LaneletMap, Recording)>> = OnceLock::new();
    R.get_or_init(|| {
        (0..3)
            .map(|l| {
                let c = SynthConfig {
                    ped_flow_per_hour: 300.0,
                    bike_flow_per_hour: 150.0,
                    ..cfg(l, 4.0, 11)
                };
                run(l, &c)
            })
            .collect()
    })
}

fn count(rec: &Recording, c: Class) -> usize {
    rec.tracks.iter().filter(|t| t.meta.class == c).count()
}

/// FNV-1a, 64 bit: a stable digest of a written file.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn without_vrus_the_output_is_byte_identical_to_the_vehicle_only_synthesizer() {
    // The bundled sample's recording 00 before VRUs existed (Neuweiler, 90 s, seed 1),
    // digest of its tracks.csv as committed then; both flows 0 must reproduce it.
    let c = SynthConfig {
        minutes: 1.5,
        seed: 1,
        flow_per_hour: map::site(0).unwrap().default_flow,
        ped_flow_per_hour: 0.0,
        bike_flow_per_hour: 0.0,
        ..Default::default()
    };
    let (_, rec) = run(0, &c);
    let dir = tempfile::tempdir().unwrap();
    round::write_recording(dir.path(), &rec).unwrap();
    let csv = std::fs::read(dir.path().join("00_tracks.csv")).unwrap();
    assert_eq!((csv.len(), fnv(&csv)), (1_527_323, 0xb388_dbba_991c_b6ea));
}

#[test]
fn vrus_arrive_are_numbered_after_the_vehicles_and_never_overlap() {
    for (_, rec) in vru_recordings() {
        let loc = rec.meta.location_id;
        let (peds, bikes) = (count(rec, Class::Pedestrian), count(rec, Class::Bicycle));
        // 300/h and 150/h over 4 minutes (plus the warm-up): about 20 and 10 recorded.
        assert!(peds >= 8, "location {loc}: {peds} pedestrians");
        assert!(bikes >= 3, "location {loc}: {bikes} cyclists");
        assert_eq!(rec.meta.num_vrus as usize, peds + bikes);
        assert_eq!(find_overlaps(rec, 0.0), vec![], "location {loc}");
        // Vehicles first, then VRUs: track ids of vehicles do not depend on the VRUs.
        let first_vru = rec
            .tracks
            .iter()
            .position(|t| t.meta.class.is_vru())
            .unwrap();
        assert!(rec.tracks[first_vru..]
            .iter()
            .all(|t| t.meta.class.is_vru()));
        for t in rec.tracks.iter().filter(|t| t.meta.class.is_vru()) {
            // rounD writes VRUs without a size.
            assert_eq!((t.meta.width, t.meta.length), (0.0, 0.0), "{:?}", t.meta);
            assert!(t.frames.width.iter().all(|w| *w == 0.0));
            let f = &t.frames;
            let speeds: Vec<f64> = (0..f.len())
                .map(|i| f.x_velocity[i].hypot(f.y_velocity[i]))
                .collect();
            let max = speeds.iter().copied().fold(0.0, f64::max);
            match t.meta.class {
                // Walking speeds 1.0–1.6 m/s, plus the noise's share.
                Class::Pedestrian => assert!(max < 2.6, "pedestrian {} at {max}", t.meta.track_id),
                _ => assert!(max < 8.5, "cyclist {} at {max}", t.meta.track_id),
            }
        }
    }
}

#[test]
fn vehicle_track_ids_do_not_shift_when_vrus_are_added() {
    // rounD-like VRU flows (the CLI's defaults): the same vehicles under the same ids. The
    // VRUs are numbered after every vehicle; with heavy VRU traffic a cyclist can delay a
    // vehicle enough to change which vehicles the recording holds, and so the numbering
    // from there on (see vrus_arrive_are_numbered_after_the_vehicles_and_never_overlap).
    let mut with_vrus = 0;
    for l in 0..3 {
        let base = cfg(l, 3.0, 3);
        let (_, plain) = run(l, &base);
        let (_, with) = run(
            l,
            &SynthConfig {
                ped_flow_per_hour: base.flow_per_hour * pita::synth::PED_PER_VEHICLE,
                bike_flow_per_hour: base.flow_per_hour * pita::synth::BIKE_PER_VEHICLE,
                ..base
            },
        );
        with_vrus += with.meta.num_vrus;
        let vehicles = |r: &Recording| -> Vec<(u32, Class, u64)> {
            r.tracks
                .iter()
                .filter(|t| t.meta.class.is_vehicle())
                .map(|t| (t.meta.track_id, t.meta.class, (t.meta.length * 1e6) as u64))
                .collect()
        };
        assert_eq!(vehicles(&plain), vehicles(&with), "location {l}");
    }
    assert!(with_vrus > 0, "no VRU in three 3-minute recordings");
}

#[test]
fn pedestrians_wait_for_gaps_and_vehicles_stop_for_them() {
    let mut waited = 0;
    let mut close = 0;
    for (_, rec) in vru_recordings() {
        let n = rec.num_frames() as usize;
        let peds: Vec<_> = rec
            .tracks
            .iter()
            .filter(|t| t.meta.class == Class::Pedestrian)
            .collect();
        for p in &peds {
            // Standing (speed < 0.2 m/s) for at least a second somewhere on the walk.
            let f = &p.frames;
            let mut run = 0;
            let mut best = 0;
            for i in 0..f.len() {
                let v = f.x_velocity[i].hypot(f.y_velocity[i]);
                run = if v < 0.2 { run + 1 } else { 0 };
                best = best.max(run);
            }
            if best >= 25 {
                waited += 1;
            }
        }
        // Vehicles and pedestrians meet: centres within 4 m at some frame, never touching
        // (find_overlaps is empty, checked above).
        for frame in (0..n as u32).step_by(5) {
            for p in &peds {
                let Some(i) = p.index_of_frame(frame) else {
                    continue;
                };
                let q = [p.frames.x[i], p.frames.y[i]];
                close += rec
                    .tracks
                    .iter()
                    .filter(|t| t.meta.class.is_vehicle())
                    .filter_map(|t| t.index_of_frame(frame).map(|k| (t, k)))
                    .filter(|(t, k)| (t.frames.x[*k] - q[0]).hypot(t.frames.y[*k] - q[1]) < 4.0)
                    .count();
            }
        }
    }
    assert!(waited >= 3, "{waited} pedestrians waited at a kerb");
    assert!(
        close >= 5,
        "{close} vehicle–pedestrian encounters within 4 m"
    );
    // Vehicles stop for pedestrians: a vehicle standing (< 0.3 m/s) while a walking
    // pedestrian passes 1–8 m ahead of its centre, across its lane.
    let mut yielded = 0;
    for (_, rec) in vru_recordings() {
        for frame in (0..rec.num_frames()).step_by(5) {
            for p in rec
                .tracks
                .iter()
                .filter(|t| t.meta.class == Class::Pedestrian)
            {
                let Some(i) = p.index_of_frame(frame) else {
                    continue;
                };
                let pv = p.frames.x_velocity[i].hypot(p.frames.y_velocity[i]);
                if pv < 0.8 {
                    continue;
                }
                yielded += rec
                    .tracks
                    .iter()
                    .filter(|t| t.meta.class.is_vehicle())
                    .filter_map(|t| t.index_of_frame(frame).map(|k| (t, k)))
                    .filter(|(t, k)| {
                        let f = &t.frames;
                        let h = f.heading[*k].to_radians();
                        let (dx, dy) = (p.frames.x[i] - f.x[*k], p.frames.y[i] - f.y[*k]);
                        let ahead = dx * h.cos() + dy * h.sin();
                        let side = -dx * h.sin() + dy * h.cos();
                        f.x_velocity[*k].hypot(f.y_velocity[*k]) < 0.3
                            && (1.0..8.0).contains(&ahead)
                            && side.abs() < 2.0
                    })
                    .count();
            }
        }
    }
    assert!(
        yielded >= 3,
        "{yielded} frames of a vehicle standing for a pedestrian"
    );
}
