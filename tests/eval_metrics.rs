//! The evaluation metrics on trajectories whose answers are known.

use pita::eval::metrics::{
    control_effort, mean_distance_to_path, rmse, smoothness, SmootherSettings,
};
use pita::kbm::{rollout, Control, State, DT};

/// A KBM trajectory on a circle of radius 25 m at 8 m/s, 350 steps.
fn arc() -> Vec<[f64; 2]> {
    let s0 = State {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
        v: 8.0,
    };
    let u = vec![
        Control {
            kappa: 0.04,
            a: 0.0
        };
        349
    ];
    rollout(s0, &u, DT).iter().map(|s| [s.x, s.y]).collect()
}

#[test]
fn rmse_and_control_effort_of_known_trajectories() {
    let a = arc();
    assert_eq!(rmse(&a, &a), 0.0);
    let shifted: Vec<_> = a.iter().map(|p| [p[0] + 0.3, p[1] - 0.4]).collect();
    assert!((rmse(&shifted, &a) - 0.5).abs() < 1e-12);
    let (acc, kap) = control_effort(&a, DT);
    let mid = kap.len() / 2;
    assert!((kap[mid] - 0.04).abs() < 1e-4, "κ {}", kap[mid]);
    assert!(acc[mid] < 1e-3, "a {}", acc[mid]);
}

#[test]
fn smoothness_separates_a_clean_arc_from_a_jittery_one() {
    let set = SmootherSettings::default();
    let clean = arc();
    let d_clean = smoothness(&clean, DT, &set).unwrap();
    // Deterministic ±0.3 m zig-zag jitter.
    let jitter: Vec<_> = clean
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let e = if k % 2 == 0 { 0.3 } else { -0.3 };
            [p[0] + e * 0.6, p[1] + e * 0.8]
        })
        .collect();
    let d_jitter = smoothness(&jitter, DT, &set).unwrap();
    assert!(
        d_clean < 0.02,
        "clean arc: {d_clean} m from its smoothed path"
    );
    assert!(
        d_jitter > 0.15,
        "jittery arc: {d_jitter} m from its smoothed path"
    );
    // Distance to a path is zero on it and the offset beside a straight one.
    let line: Vec<[f64; 2]> = (0..10).map(|k| [k as f64, 0.0]).collect();
    let beside: Vec<[f64; 2]> = (0..10).map(|k| [k as f64, 0.25]).collect();
    assert_eq!(mean_distance_to_path(&line, &line, 3), 0.0);
    assert!((mean_distance_to_path(&beside, &line, 3) - 0.25).abs() < 1e-12);
}
