//! The physics check: KBM limits on hand-made trajectories with known violations, collision
//! scenarios with known first contact frames, and box distance against an independent
//! separating-axis implementation (proptest); car–pedestrian (circle) and car–bicycle
//! (box) contacts and distances against an independent circle / SAT test.

use pita::check::criticality::box_distance;
use pita::check::kinematics::{Quantity, Tier};
use pita::check::{check, Actor, CheckOptions, EgoTrajectory, Safety};
use pita::dataset::Class;
use pita::kbm::{rollout, Control, State, DT};
use proptest::prelude::*;

const L: f64 = 4.5;
const W: f64 = 1.8;

fn ego(xy: Vec<[f64; 2]>, heading: Option<Vec<f64>>) -> EgoTrajectory {
    EgoTrajectory {
        track_id: 1,
        class: Class::Car,
        length: L,
        width: W,
        first_frame: 0,
        xy,
        heading,
        states_controls: None,
        replaces: Some(1),
        raw_xy: None,
        projection: None,
    }
}

/// Straight line along heading `h` from `p0` at constant speed `v`, `n` frames.
fn line(p0: [f64; 2], h: f64, v: f64, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|k| {
            let s = v * k as f64 * DT;
            [p0[0] + s * h.cos(), p0[1] + s * h.sin(), h]
        })
        .collect()
}

fn actor(id: u32, poses: Vec<[f64; 3]>) -> Actor {
    Actor::new(id, Class::Car, L, W, 0, poses)
}

fn ego_from(poses: &[[f64; 3]]) -> EgoTrajectory {
    ego(
        poses.iter().map(|p| [p[0], p[1]]).collect(),
        Some(poses.iter().map(|p| p[2]).collect()),
    )
}

fn kbm_positions(v0: f64, controls: &[Control]) -> Vec<[f64; 2]> {
    let s0 = State {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
        v: v0,
    };
    rollout(s0, controls, DT)
        .iter()
        .map(|s| [s.x, s.y])
        .collect()
}

#[test]
fn gentle_driving_is_feasible() {
    let u: Vec<Control> = (0..349)
        .map(|k| Control {
            kappa: 0.02 * (k as f64 / 60.0).sin(),
            a: 0.5 * (k as f64 / 90.0).cos(),
        })
        .collect();
    let v = check(
        &ego(kbm_positions(8.0, &u), None),
        &[],
        &CheckOptions::default(),
    )
    .unwrap();
    assert_eq!(v.feasibility, Tier::Feasible, "{:#?}", v.violations);
    assert_eq!(v.safety, Safety::Safe);
}

#[test]
fn a_25_mps2_acceleration_step_is_infeasible_at_its_onset() {
    // 10 m/s, then +25 m/s² from step 100 for 0.4 s: one 25 Hz frame after another.
    let u: Vec<Control> = (0..200)
        .map(|k| Control {
            kappa: 0.0,
            a: if (100..110).contains(&k) { 25.0 } else { 0.0 },
        })
        .collect();
    let v = check(
        &ego(kbm_positions(10.0, &u), None),
        &[],
        &CheckOptions::default(),
    )
    .unwrap();
    assert_eq!(v.feasibility, Tier::Infeasible);
    let acc = v
        .violations
        .iter()
        .find(|s| s.quantity == Quantity::Acceleration && s.tier == Tier::Infeasible)
        .expect("acceleration flagged infeasible");
    assert!((100..=101).contains(&acc.first_step), "{acc:?}");
    assert!((acc.worst - 25.0).abs() < 0.5, "{acc:?}");
    // The release is a braking-like jerk, not a braking manoeuvre.
    assert!(v.violations.iter().all(|s| s.quantity != Quantity::Braking));
}

#[test]
fn a_3_m_radius_at_10_mps_is_infeasible() {
    let u = vec![
        Control {
            kappa: 1.0 / 3.0,
            a: 0.0
        };
        100
    ];
    let v = check(
        &ego(kbm_positions(10.0, &u), None),
        &[],
        &CheckOptions::default(),
    )
    .unwrap();
    for q in [Quantity::Curvature, Quantity::LateralAcceleration] {
        let s = v
            .violations
            .iter()
            .find(|s| s.quantity == q && s.tier == Tier::Infeasible)
            .unwrap_or_else(|| panic!("{q:?} not flagged: {:#?}", v.violations));
        assert!(s.steps >= 95, "{s:?}");
    }
}

/// Smooth tracking noise like the synthesizer's (and a drone tracker's): white noise of a
/// fixed-seed LCG smoothed by a Gaussian of 0.4 s, scaled to `sd` metres.
fn smooth_noise(n: usize, sd: f64, seed: u64) -> Vec<f64> {
    let mut state = seed;
    let mut uniform = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let sigma = 0.4 / DT;
    let r = (3.0 * sigma) as usize;
    let white: Vec<f64> = (0..n + 2 * r)
        .map(|_| (0..12).map(|_| uniform()).sum::<f64>() - 6.0)
        .collect();
    let k: Vec<f64> = (0..=2 * r)
        .map(|i| (-0.5 * ((i as f64 - r as f64) / sigma).powi(2)).exp())
        .collect();
    let norm = k.iter().map(|x| x * x).sum::<f64>().sqrt();
    (0..n)
        .map(|i| sd * k.iter().zip(&white[i..]).map(|(a, b)| a * b).sum::<f64>() / norm)
        .collect()
}

#[test]
fn tracking_noise_on_a_slow_queue_is_not_steering() {
    // A car creeping through a roundabout entry at 2–3 m/s on a gentle curve, with 3 cm of
    // smooth tracking noise: κ = θ̇ / v from time derivatives made this an aggressive
    // steering rate (noise ∝ 1/v²); the path's curvature over 3 m does not.
    let n = 500;
    let u: Vec<Control> = (0..n - 1)
        .map(|k| Control {
            kappa: 0.03,
            a: 0.1 * (k as f64 * DT * 0.5).sin(),
        })
        .collect();
    let clean = kbm_positions(2.5, &u);
    for seed in 1..=8 {
        let (nx, ny) = (
            smooth_noise(n, 0.03, seed),
            smooth_noise(n, 0.03, seed + 100),
        );
        let xy: Vec<[f64; 2]> = clean
            .iter()
            .zip(nx.iter().zip(&ny))
            .map(|(p, (ex, ey))| [p[0] + ex, p[1] + ey])
            .collect();
        let v = check(&ego(xy, None), &[], &CheckOptions::default()).unwrap();
        assert_eq!(
            v.feasibility,
            Tier::Feasible,
            "seed {seed}: {:#?}",
            v.violations
        );
    }
}

#[test]
fn a_fast_turn_of_the_wheel_is_still_seen() {
    // 12 m/s, the curvature ramped from 0 to 0.12 1/m at 0.6 1/(m·s) (a wheel turned at
    // emergency speed) and held: the path's curvature over ±3 m and its rate over ±0.2 s
    // read ≈ 0.26, above the car's aggressive 0.2. (Over 3 m of path the reading falls
    // with speed: ≈ 0.18 at 6 m/s, where the turn spans a few cm of lateral offset.)
    let u: Vec<Control> = (0..300)
        .map(|k| Control {
            kappa: ((k as f64 * DT - 4.0) * 0.6).clamp(0.0, 0.12),
            a: 0.0,
        })
        .collect();
    let v = check(
        &ego(kbm_positions(12.0, &u), None),
        &[],
        &CheckOptions::default(),
    )
    .unwrap();
    let s = v
        .violations
        .iter()
        .find(|s| s.quantity == Quantity::CurvatureRate)
        .unwrap_or_else(|| panic!("curvature rate not flagged: {:#?}", v.violations));
    assert!(s.worst > 0.22 && s.worst < 0.31, "{s:?}");
}

#[test]
fn path_curvature_of_a_circle_is_its_radius_at_any_speed() {
    use pita::check::kinematics::{path_curvature, CURVATURE_CHORD};
    for (r, v) in [(3.0, 10.0), (12.0, 1.0), (40.0, 15.0)] {
        let xy: Vec<[f64; 2]> = (0..300)
            .map(|k| {
                let a = v * k as f64 * DT / r;
                [r * a.sin(), r * (1.0 - a.cos())]
            })
            .collect();
        let kappa = path_curvature(&xy, CURVATURE_CHORD);
        for (k, q) in kappa.iter().enumerate() {
            assert!((q - 1.0 / r).abs() < 1e-9, "r {r} v {v} step {k}: {q}");
        }
    }
    // A track too short to resolve any curvature has none.
    let short: Vec<[f64; 2]> = (0..50).map(|k| [0.05 * k as f64, 0.0]).collect();
    assert!(path_curvature(&short, CURVATURE_CHORD)
        .iter()
        .all(|q| *q == 0.0));
}

#[test]
fn states_are_checked_against_positions_by_the_one_step_defect() {
    let u = vec![
        Control {
            kappa: 0.05,
            a: 1.0
        };
        100
    ];
    let s0 = State {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
        v: 5.0,
    };
    let states = rollout(s0, &u[..99], DT);
    let mut e = ego(states.iter().map(|s| [s.x, s.y]).collect(), None);
    e.states_controls = Some((states.clone(), u.clone()));
    let v = check(&e, &[], &CheckOptions::default()).unwrap();
    // An exact rollout has zero defect (to rounding), unlike a central-difference residual.
    let c = v.consistency.unwrap();
    assert!(c.position.value < 1e-12, "{c:?}");
    assert!(c.heading.value < 1e-12 && c.speed.value < 1e-12, "{c:?}");
    assert_eq!(c.tier, Tier::Feasible);
    assert_eq!(v.feasibility, Tier::Feasible, "{:#?}", v.violations);
    // Claimed speeds that the positions do not follow: infeasible, with where.
    let mut bad = states.clone();
    for s in bad.iter_mut().skip(50) {
        s.v += 3.0;
    }
    e.states_controls = Some((bad, u));
    let v = check(&e, &[], &CheckOptions::default()).unwrap();
    let c = v.consistency.unwrap();
    assert_eq!(c.tier, Tier::Infeasible);
    assert_eq!(v.feasibility, Tier::Infeasible);
    assert!((c.speed.value - 3.0).abs() < 1e-9, "{c:?}");
    assert_eq!(c.speed.frame, 50);
    let s = v
        .violations
        .iter()
        .find(|s| s.quantity == Quantity::PositionDefect && s.tier == Tier::Infeasible)
        .expect("position defect flagged");
    assert!((s.worst - 0.12).abs() < 0.01, "{s:?}");
    assert!(Quantity::PositionDefect
        .label()
        .contains("states do not match positions"));
}

#[test]
fn reversing_states_are_flagged_though_consistent() {
    // Backwards at 1 m/s, exactly integrated: zero defect, but no forward-driving vehicle.
    let u = vec![Control { kappa: 0.0, a: 0.0 }; 100];
    let states = rollout(
        State {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: -1.0,
        },
        &u[..99],
        DT,
    );
    let mut e = ego(states.iter().map(|s| [s.x, s.y]).collect(), None);
    e.states_controls = Some((states, u));
    let v = check(&e, &[], &CheckOptions::default()).unwrap();
    assert!(v.consistency.unwrap().position.value < 1e-12);
    assert_eq!(v.feasibility, Tier::Infeasible);
    assert!(v
        .violations
        .iter()
        .any(|s| s.quantity == Quantity::Reversing && s.steps == 100));
}

#[test]
fn frame_to_frame_zigzag_is_infeasible_whatever_the_states_say() {
    // 1 cm alternating across a straight line at 8 m/s: the central difference of a central
    // difference does not see it, the three-point stencil does (4 cm / Δt² = 25 m/s²).
    let u = vec![Control { kappa: 0.0, a: 0.0 }; 200];
    let states = rollout(
        State {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            v: 8.0,
        },
        &u[..199],
        DT,
    );
    let xy: Vec<[f64; 2]> = states
        .iter()
        .enumerate()
        .map(|(k, s)| [s.x, s.y + if k % 2 == 0 { 0.01 } else { -0.01 }])
        .collect();
    let mut e = ego(xy, None);
    e.states_controls = Some((states, u));
    let v = check(&e, &[], &CheckOptions::default()).unwrap();
    assert_eq!(v.feasibility, Tier::Infeasible, "{:#?}", v.violations);
    assert!(v
        .violations
        .iter()
        .any(|s| s.tier == Tier::Infeasible && s.quantity == Quantity::CombinedAcceleration));
}

#[test]
fn head_on_collision_starts_at_the_known_frame() {
    let me = line([0.0, 0.0], 0.0, 10.0, 120);
    let other = line([50.0, 0.0], std::f64::consts::PI, 10.0, 120);
    let v = check(&ego_from(&me), &[actor(2, other)], &CheckOptions::default()).unwrap();
    assert_eq!(v.safety, Safety::Collides);
    // Centres 50 − 20 t apart touch at 4.5 m: t = 2.275 s, frame 56.9; 1 cm deep a frame later.
    assert_eq!(v.contacts.len(), 1);
    let c = v.contacts[0];
    assert_eq!((c.other_track_id, c.first_frame), (2, 57));
    assert_eq!(v.min_distance.unwrap().1.value, 0.0);
    let ttc = v.pairs[0].min_ttc.unwrap();
    assert_eq!(ttc.value, 0.0);
    // At frame 0 the time to collision is exactly 2.275 s: check it from a shorter window.
    let me0 = line([0.0, 0.0], 0.0, 10.0, 3);
    let other0 = line([50.0, 0.0], std::f64::consts::PI, 10.0, 3);
    let v = check(
        &ego_from(&me0),
        &[actor(2, other0)],
        &CheckOptions::default(),
    )
    .unwrap();
    let t = v.min_ttc.unwrap().1;
    assert!(
        (t.value - (2.275 - t.frame as f64 * DT)).abs() < 1e-3,
        "{t:?}"
    );
}

#[test]
fn rear_end_collision_starts_at_the_known_frame() {
    // Ego at 15 m/s, 20 m gap (bumper to bumper) to a car at 5 m/s: contact at t = 2 s.
    let me = line([0.0, 0.0], 0.0, 15.0, 100);
    let other = line([24.5, 0.0], 0.0, 5.0, 100);
    let v = check(&ego_from(&me), &[actor(7, other)], &CheckOptions::default()).unwrap();
    assert_eq!(v.safety, Safety::Collides);
    assert_eq!(v.contacts[0].other_track_id, 7);
    // Frame 50 touches (depth 0), 1 cm deep at frame 51; the ego drives through the other
    // box until its rear passes the other's front, 2 L = 9 m later at 10 m/s (t = 2.9 s).
    let c = v.contacts[0];
    assert_eq!((c.first_frame, c.last_frame), (51, 72), "{c:?}");
    // The deepest overlap is the width: pushing the boxes apart sideways.
    assert!((c.max_depth - W).abs() < 1e-6, "{c:?}");
}

#[test]
fn right_angle_crossing_starts_at_the_known_frame() {
    // Ego along +x from (−30, 0), other along +y from (0, −32), both 10 m/s: the other's
    // front reaches the ego's side (y = −0.9) at t = 2.885 s; frame 73 is the first after.
    let me = line([-30.0, 0.0], 0.0, 10.0, 120);
    let other = line([0.0, -32.0], std::f64::consts::FRAC_PI_2, 10.0, 120);
    let v = check(&ego_from(&me), &[actor(3, other)], &CheckOptions::default()).unwrap();
    assert_eq!(v.contacts.len(), 1, "{:#?}", v.contacts);
    assert_eq!(v.contacts[0].first_frame, 73);
    // The paths cross: PET 0 (both centres at the origin region at once).
    assert!(v.min_pet.unwrap().1.value < 0.3, "{:?}", v.min_pet);
}

#[test]
fn parallel_lanes_half_a_metre_apart_are_safe() {
    let me = line([0.0, 0.0], 0.0, 10.0, 100);
    let other = line([0.0, W + 0.5], 0.0, 10.0, 100);
    let v = check(&ego_from(&me), &[actor(4, other)], &CheckOptions::default()).unwrap();
    assert!(v.contacts.is_empty());
    assert!((v.min_distance.unwrap().1.value - 0.5).abs() < 1e-9);
    assert_eq!(v.min_ttc, None);
    assert_eq!(v.min_pet, None);
    // 0.6 m apart is safe.
    let other = line([0.0, W + 0.6], 0.0, 10.0, 100);
    let v = check(&ego_from(&me), &[actor(4, other)], &CheckOptions::default()).unwrap();
    assert_eq!(v.safety, Safety::Safe);
    // 0.4 m apart is a near miss.
    let other = line([0.0, W + 0.4], 0.0, 10.0, 100);
    let v = check(&ego_from(&me), &[actor(4, other)], &CheckOptions::default()).unwrap();
    assert_eq!(v.safety, Safety::NearMiss);
}

#[test]
fn a_pedestrian_crossing_in_front_is_hit_at_the_known_frame() {
    // Ego along +x from (−30, 0) at 10 m/s; a pedestrian (a 0.35 m circle) walks along +y
    // from (5, −6) at 1.5 m/s into its path. The first contact frame is the first frame an
    // independent circle–polygon test finds them overlapping.
    let me = line([-30.0, 0.0], 0.0, 10.0, 120);
    let ped = Actor::new(
        9,
        Class::Pedestrian,
        0.0,
        0.0,
        0,
        line([5.0, -6.0], std::f64::consts::FRAC_PI_2, 1.5, 120),
    );
    let mut opts = CheckOptions::default();
    opts.thresholds.min_contact_depth = 0.0;
    let v = check(&ego_from(&me), std::slice::from_ref(&ped), &opts).unwrap();
    assert_eq!(v.safety, Safety::Collides);
    assert_eq!(v.contacts.len(), 1, "{:#?}", v.contacts);
    // Independent: the first frame where the circle reaches the ego's box.
    let first = (0..120u32)
        .find(|&k| {
            let t = k as f64 * DT;
            let car = corners([-30.0 + 10.0 * t, 0.0, 0.0], [L, W]);
            circle_polygon_distance([5.0, -6.0 + 1.5 * t], 0.35, &car) == 0.0
        })
        .unwrap();
    assert_eq!(v.contacts[0].first_frame, first);
    // Passing 0.8 m behind the pedestrian is a near miss against a VRU (1 m), not against a
    // car (0.5 m).
    let late = line([-30.0, 0.0], 0.0, 10.0, 120);
    let ahead = Actor::new(
        9,
        Class::Pedestrian,
        0.0,
        0.0,
        0,
        line(
            [5.0, -0.9 - 0.35 - 0.8 - 3.0 * 1.5],
            std::f64::consts::FRAC_PI_2,
            1.5,
            120,
        )
        .into_iter()
        .map(|p| [p[0], p[1].min(-0.9 - 0.35 - 0.8), p[2]])
        .collect(),
    );
    let v = check(&ego_from(&late), &[ahead], &CheckOptions::default()).unwrap();
    let d = v.min_distance.unwrap().1.value;
    assert!((d - 0.8).abs() < 1e-6, "{d}");
    assert_eq!(v.safety, Safety::NearMiss);
    let car_there = Actor::new(
        9,
        Class::Car,
        L,
        W,
        0,
        line([5.0, -0.9 - 0.8 - W / 2.0], 0.0, 0.0, 120),
    );
    let v = check(&ego_from(&late), &[car_there], &CheckOptions::default()).unwrap();
    assert!((v.min_distance.unwrap().1.value - 0.8).abs() < 1e-6);
    assert_eq!(v.safety, Safety::Safe, "{:?}", v.min_pet);
}

#[test]
fn the_replaced_track_is_not_an_obstacle() {
    let me = line([0.0, 0.0], 0.0, 10.0, 50);
    // The recorded track 1 sits where the new trajectory drives; track 5 is far away.
    let recorded = Actor::new(1, Class::Car, L, W, 0, me.clone());
    let far = actor(5, line([0.0, 40.0], 0.0, 10.0, 50));
    let v = check(&ego_from(&me), &[recorded, far], &CheckOptions::default()).unwrap();
    assert!(v.contacts.is_empty());
    assert_eq!(v.pairs.len(), 1);
    assert_eq!(v.pairs[0].other_track_id, 5);
}

#[test]
fn bad_input_is_refused() {
    let e = ego(vec![[0.0, 0.0], [f64::NAN, 1.0]], None);
    let err = check(&e, &[], &CheckOptions::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "trajectory of track 1: non-finite position at frame 1"
    );
    let mut e = ego(vec![[0.0, 0.0]; 3], None);
    e.class = Class::Pedestrian;
    assert!(check(&e, &[], &CheckOptions::default()).is_err());
}

// ---- an independent separating-axis implementation, for the property tests ----

fn corners(p: [f64; 3], s: [f64; 2]) -> [[f64; 2]; 4] {
    let (sn, cs) = p[2].sin_cos();
    let (hl, hw) = (s[0] / 2.0, s[1] / 2.0);
    let mut out = [[0.0; 2]; 4];
    for (i, (a, b)) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .into_iter()
        .enumerate()
    {
        out[i] = [
            p[0] + a * hl * cs - b * hw * sn,
            p[1] + a * hl * sn + b * hw * cs,
        ];
    }
    out
}

fn sat_overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> bool {
    for poly in [a, b] {
        for i in 0..4 {
            let (p, q) = (poly[i], poly[(i + 1) % 4]);
            let axis = [q[1] - p[1], p[0] - q[0]];
            let proj = |c: &[[f64; 2]; 4]| {
                c.iter()
                    .map(|v| v[0] * axis[0] + v[1] * axis[1])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                        (lo.min(x), hi.max(x))
                    })
            };
            let ((a0, a1), (b0, b1)) = (proj(a), proj(b));
            if a1 < b0 || b1 < a0 {
                return false;
            }
        }
    }
    true
}

fn seg_point(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// Distance of two disjoint convex polygons: the smallest vertex-to-edge distance.
fn sat_distance(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> f64 {
    if sat_overlap(a, b) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for (x, y) in [(a, b), (b, a)] {
        for &p in x.iter() {
            for i in 0..4 {
                d = d.min(seg_point(p, y[i], y[(i + 1) % 4]));
            }
        }
    }
    d
}

/// Distance from a circle (centre `c`, radius `r`) to a convex polygon, 0 when they
/// overlap: the centre inside, or nearer to an edge than `r`.
fn circle_polygon_distance(c: [f64; 2], r: f64, poly: &[[f64; 2]; 4]) -> f64 {
    let inside = (0..4).all(|i| {
        let (p, q) = (poly[i], poly[(i + 1) % 4]);
        (q[0] - p[0]) * (c[1] - p[1]) - (q[1] - p[1]) * (c[0] - p[0]) >= 0.0
    });
    if inside {
        return 0.0;
    }
    let edge = (0..4)
        .map(|i| seg_point(c, poly[i], poly[(i + 1) % 4]))
        .fold(f64::INFINITY, f64::min);
    (edge - r).max(0.0)
}

/// One frame of a VRU of `class` at `p` against the ego car at the origin (heading 0.3):
/// the check's contact count and closest distance.
fn check_one_frame(class: Class, p: [f64; 3]) -> (usize, f64) {
    let e = ego_from(&[[0.0, 0.0, 0.3]]);
    // rounD's VRUs have no size: the body comes from the shared table.
    let o = Actor::new(2, class, 0.0, 0.0, 0, vec![p]);
    let mut opts = CheckOptions::default();
    opts.thresholds.min_contact_depth = 0.0;
    let v = check(&e, &[o], &opts).unwrap();
    (
        v.contacts.len(),
        v.min_distance.map_or(f64::INFINITY, |(_, a)| a.value),
    )
}

proptest! {
    #[test]
    fn car_pedestrian_contacts_agree_with_a_circle_test(
        x in -4.0f64..4.0, y in -2.5f64..2.5,
    ) {
        let car = corners([0.0, 0.0, 0.3], [L, W]);
        let d = circle_polygon_distance([x, y], 0.35, &car);
        let (contacts, dist) = check_one_frame(Class::Pedestrian, [x, y, 1.0]);
        prop_assert!((dist - d).abs() < 1e-6, "check {} circle test {}", dist, d);
        if d > 1e-3 {
            prop_assert_eq!(contacts, 0, "distance {}", d);
        } else if circle_polygon_distance([x, y], 0.349, &car) == 0.0 {
            prop_assert_eq!(contacts, 1, "distance {}", d);
        }
    }

    #[test]
    fn car_bicycle_contacts_agree_with_separating_axes(
        x in -5.0f64..5.0, y in -3.0f64..3.0, h in -3.2f64..3.2,
    ) {
        let car = corners([0.0, 0.0, 0.3], [L, W]);
        let bike = corners([x, y, h], [1.8, 0.6]);
        let d = sat_distance(&car, &bike);
        let (contacts, dist) = check_one_frame(Class::Bicycle, [x, y, h]);
        prop_assert!((dist - d).abs() < 1e-6, "check {} SAT {}", dist, d);
        if d > 1e-3 || !sat_overlap(&car, &bike) {
            prop_assert_eq!(contacts, 0, "SAT distance {}", d);
        } else if sat_overlap(&car, &corners([x, y, h], [1.798, 0.598])) {
            prop_assert_eq!(contacts, 1);
        }
    }

    #[test]
    fn box_distance_matches_separating_axes(
        xa in -10.0f64..10.0, ya in -10.0f64..10.0, ha in -3.2f64..3.2,
        xb in -10.0f64..10.0, yb in -10.0f64..10.0, hb in -3.2f64..3.2,
        la in 0.5f64..12.0, wa in 0.5f64..3.0, lb in 0.5f64..12.0, wb in 0.5f64..3.0,
    ) {
        let (pa, sa, pb, sb) = ([xa, ya, ha], [la, wa], [xb, yb, hb], [lb, wb]);
        let want = sat_distance(&corners(pa, sa), &corners(pb, sb));
        let got = box_distance(pa, sa, pb, sb);
        prop_assert!((got - want).abs() < 1e-6, "parry {} SAT {}", got, want);
        prop_assert_eq!(got == 0.0, sat_overlap(&corners(pa, sa), &corners(pb, sb)));
    }

    #[test]
    fn contacts_agree_with_separating_axes(
        xb in -6.0f64..6.0, yb in -4.0f64..4.0, hb in -3.2f64..3.2,
    ) {
        // One frame: the ego at the origin, another box somewhere near it.
        let e = ego_from(&[[0.0, 0.0, 0.3]]);
        let o = Actor::new(2, Class::Car, L, W, 0, vec![[xb, yb, hb]]);
        let mut opts = CheckOptions::default();
        opts.thresholds.min_contact_depth = 0.0;
        let v = check(&e, &[o], &opts).unwrap();
        let a = corners([0.0, 0.0, 0.3], [L, W]);
        let b = corners([xb, yb, hb], [L, W]);
        let d = sat_distance(&a, &b);
        // Grazing contact (within 1 mm) may go either way.
        if d > 1e-3 || !sat_overlap(&a, &b) {
            prop_assert!(v.contacts.is_empty(), "SAT distance {}", d);
        } else if d == 0.0 {
            let b_small = corners([xb, yb, hb], [L - 0.002, W - 0.002]);
            if sat_overlap(&a, &b_small) {
                prop_assert_eq!(v.contacts.len(), 1);
            }
        }
    }
}

#[test]
fn a_bundled_model_reconstruction_checks_in_the_scene_frame() {
    use pita::dataset::round::read_recording;
    use pita::dataset::windows::{recording_windows, WindowConfig};
    use pita::model::infer::Model;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let rec = read_recording(&root.join("assets/sample"), 2).unwrap();
    let w = recording_windows(&rec, &WindowConfig::default()).remove(0);
    let track = rec.track(w.track_id).unwrap();
    let model = Model::load(&root.join("models/pita-phy")).unwrap();
    let r = model.reconstruct(&[&w], 1).unwrap().remove(0);
    let ego = EgoTrajectory::from_reconstruction(&w, &r, track);
    assert_eq!(ego.first_frame, w.start_frame);
    // Within a few metres of the recorded track, in the recording's coordinates.
    let i0 = track.index_of_frame(w.start_frame).unwrap();
    for (k, p) in ego.xy.iter().enumerate().step_by(50) {
        let (x, y) = (track.frames.x[i0 + k], track.frames.y[i0 + k]);
        assert!((p[0] - x).hypot(p[1] - y) < 5.0, "step {k}");
    }
    let v = check(
        &ego,
        &pita::check::others(&rec, ego.replaces),
        &CheckOptions::default(),
    )
    .unwrap();
    assert!(v.consistency.is_some());
    assert_eq!(
        (v.first_frame, v.last_frame),
        (w.start_frame, w.start_frame + 349)
    );
}
