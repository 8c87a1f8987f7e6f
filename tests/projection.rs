//! The KBM projection against an independent solver: scipy's `least_squares` on the same
//! objective (`tests/reference/projection.py`, its output committed as
//! `tests/reference/projection.json`), on decoded windows of the bundled models and on
//! synthetic cases (zigzag, standstill). The Gauss–Newton/Riccati solver must reach the same
//! cost to 1e-4 relative, and our objective evaluated on scipy's solution must equal
//! scipy's own value (the two codes define the same problem).

use pita::kbm::{self, Control, State};
use pita::projection::{cost_of, project_with, ProjectionSettings};
use serde_json::Value;

fn fixture() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/projection.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture")).expect("json")
}

fn settings(v: &Value) -> ProjectionSettings {
    let s = &v["settings"];
    let prior: Vec<f64> = s["prior"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    ProjectionSettings {
        w_curvature_rate: s["w_q"].as_f64().unwrap(),
        w_jerk: s["w_j"].as_f64().unwrap(),
        w_speed_floor: s["w_v"].as_f64().unwrap(),
        v_floor: s["v_floor"].as_f64().unwrap(),
        prior: prior.try_into().unwrap(),
        ..ProjectionSettings::default()
    }
}

fn points(v: &Value) -> Vec<[f64; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

#[test]
fn same_cost_as_scipy_least_squares() {
    let f = fixture();
    let s = settings(&f);
    assert_eq!(
        s.w_curvature_rate,
        ProjectionSettings::default().w_curvature_rate,
        "the fixture is made with the default weights"
    );
    let cases = f["cases"].as_array().unwrap();
    assert!(cases.len() >= 8);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let xy = points(&c["xy"]);
        let scipy = c["cost"].as_f64().unwrap();
        // Our objective on scipy's solution is scipy's value.
        let states: Vec<State> = c["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|z| State {
                x: z[0].as_f64().unwrap(),
                y: z[1].as_f64().unwrap(),
                theta: z[2].as_f64().unwrap(),
                v: z[3].as_f64().unwrap(),
            })
            .collect();
        let controls: Vec<Control> = c["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|z| Control {
                kappa: z[4].as_f64().unwrap(),
                a: z[5].as_f64().unwrap(),
            })
            .collect();
        let again = kbm::rollout(states[0], &controls[..controls.len() - 1], kbm::DT);
        let drift = again
            .iter()
            .zip(&states)
            .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
            .fold(0.0, f64::max);
        assert!(
            drift < 1e-6,
            "{name}: scipy's states are no rollout ({drift} m)"
        );
        let reference: [f64; 6] = c["ref"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect::<Vec<_>>()
            .try_into()
            .unwrap();
        let ours_on_theirs = cost_of(&xy, &states, &controls, &s, reference);
        assert!(
            (ours_on_theirs - scipy).abs() <= 1e-6 * scipy.abs().max(1e-9),
            "{name}: our J on scipy's solution {ours_on_theirs} vs scipy's {scipy}"
        );
        // And our solver reaches the same minimum.
        let p = project_with(&xy, 0, &s, Some(reference)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let rel = (p.report.cost - scipy) / scipy;
        assert!(
            rel.abs() <= 1e-4,
            "{name}: cost {} vs scipy {scipy} (relative {rel:.2e}, {} iterations)",
            p.report.cost,
            p.report.iterations
        );
    }
}

/// A vehicle that stands at a yield line while its decoded positions creep backwards
/// (pita-smooth, slider edit 31 of `benches/project.rs`, also in the scipy fixture): the
/// speed floor's weight rises in stages, so the solve is not trapped at the floor (a stiff
/// floor from the first iteration took 65 iterations and 35 ms here).
#[test]
fn standing_decode_converges_in_few_iterations() {
    let f = fixture();
    let c = f["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"].as_str().unwrap().contains("creeping back"))
        .expect("the standing case is in the fixture");
    let p = project_with(&points(&c["xy"]), 0, &ProjectionSettings::default(), None).unwrap();
    assert!(p.report.converged);
    assert!(p.states.iter().all(|s| s.v >= 0.0));
    assert!(p.report.iterations <= 25, "{:?}", p.report);
}

#[test]
fn a_slow_decode_is_not_closed_by_a_loop() {
    // A decode where the cold start's local minimum drives a loop the decode never drove
    // (tests/reference/projection_loop.json says how it was found): the projection must
    // reach the best known cost and follow the decode's heading.
    let f: Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/reference/projection_loop.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let xy = points(&f["xy"]);
    let best = f["best_known_cost"].as_f64().unwrap();
    let p = project_with(&xy, 0, &ProjectionSettings::default(), None).unwrap();
    assert!(p.report.converged);
    assert!(
        p.report.cost <= best * 1.001,
        "J = {} against the best known {best} ({:?})",
        p.report.cost,
        p.report
    );
    assert!(p.report.displacement_rmse < 0.25, "{:?}", p.report);
    let turn = p.states.last().unwrap().theta - p.states[0].theta;
    assert!(turn.abs() < 1.0, "the heading turns by {turn} rad");
}
