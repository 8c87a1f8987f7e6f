//! The four models shipped in `models/`: they load, match their folder, were trained on
//! enough windows, reconstruct the bundled sample, and (action, PITA) give states and
//! controls that obey the KBM. Fails when a model file is missing, corrupt or degraded.

use std::path::Path;

use pita::dataset::round;
use pita::dataset::windows::{recording_windows, WindowConfig};
use pita::kbm::{ode_residual, DT};
use pita::model::infer::{position_rmse, Model};

/// Limits: about 1.5 × what the shipped models measure here (RMSE 0.605 / 1.03 / 0.659 /
/// 0.860 m for ae / action / pita-rec / pita-phy, residual 5.5e-3 / 1.42e-3 / 3.1e-4
/// (rad/s)² for action / pita-rec / pita-phy).
/// (folder, largest acceptable RMSE on the sample in m, largest mean squared residual
/// of θ̇ − vκ in (rad/s)², None where the states come from finite differences).
const MODELS: [(&str, f64, Option<f64>); 4] = [
    ("ae", RMSE_AE, None),
    ("action", RMSE_ACTION, Some(RES_ACTION)),
    ("pita-rec", RMSE_PITA_REC, Some(RES_PITA_REC)),
    ("pita-phy", RMSE_PITA_PHY, Some(RES_PITA_PHY)),
];
const RMSE_AE: f64 = 0.9;
const RMSE_ACTION: f64 = 1.55;
const RMSE_PITA_REC: f64 = 0.98;
const RMSE_PITA_PHY: f64 = 1.25;
const RES_ACTION: f64 = 8.2e-3;
const RES_PITA_REC: f64 = 2.1e-3;
const RES_PITA_PHY: f64 = 4.7e-4;

#[test]
fn bundled_models_load_and_reconstruct_the_sample() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let recs = round::read_dir(&root.join("assets/sample")).unwrap();
    let wcfg = WindowConfig {
        stride: 100,
        ..Default::default()
    };
    let windows: Vec<_> = recs
        .iter()
        .flat_map(|r| recording_windows(r, &wcfg))
        .collect();
    let refs: Vec<_> = windows.iter().collect();
    assert!(refs.len() > 50, "{} sample windows", refs.len());
    let mut residuals: Vec<f64> = Vec::new();
    for (name, max_rmse, max_res) in MODELS {
        let m = Model::load(&root.join("models").join(name))
            .unwrap_or_else(|e| panic!("models/{name}: {e}"));
        assert_eq!(m.card.config.variant.as_str(), name);
        let data = m.card.data.as_ref().expect("card names its data");
        assert!(data.train_windows >= 10_000, "{name}: {data:?}");
        assert!(m.card.losses.is_some(), "{name}: card without losses");
        let out = m.reconstruct(&refs, 128).unwrap();
        let rmse = position_rmse(&refs, &out);
        eprintln!("{name}: sample RMSE {rmse:.3} m");
        assert!(
            rmse < max_rmse,
            "{name}: sample RMSE {rmse:.3} m ≥ {max_rmse}"
        );
        if let Some(max_res) = max_res {
            let (mut sum, mut n) = (0.0, 0usize);
            for r in &out {
                let res = ode_residual(&r.states, &r.controls, DT);
                // Interior steps (central differences there).
                for q in &res[1..res.len() - 1] {
                    sum += q[2] * q[2];
                    n += 1;
                }
            }
            let mean = sum / n as f64;
            eprintln!("{name}: mean (θ̇ − vκ)² {mean:.3e} (rad/s)²");
            assert!(
                mean < max_res,
                "{name}: mean (θ̇ − vκ)² {mean:.3e} ≥ {max_res:.1e}"
            );
            residuals.push(mean);
        }
    }
    // The paper's ordering: the physics-weighted preset follows the KBM more closely.
    assert!(
        residuals[2] < residuals[1],
        "pita-phy residual {:.3e} not below pita-rec's {:.3e}",
        residuals[2],
        residuals[1]
    );
}

/// The product's model (`pita-smooth`: spline head, staggered differences): on the sample,
/// none of whose recordings it saw, it reconstructs well, its positions need about what the
/// recorded ones need (three-point |a|, which sees step-to-step jitter), and the check
/// passes the positions it decodes as it passes recorded tracks. Measured: RMSE 0.385 m,
/// three-point |a| 1.19 m/s² (recorded 0.90), 184 of 198 raw decodes not infeasible (the
/// previous model, without mixed codes: 0.344 m, 1.21 m/s², 184).
#[test]
fn the_product_model_decodes_smooth_trajectories_the_check_accepts() {
    use pita::check::kinematics::Tier;
    use pita::check::{self, CheckOptions, EgoTrajectory};
    use pita::eval::metrics::three_point_accel;
    use pita::model::{OutputBasis, PhysDiff, DEFAULT_MODEL};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let recs = round::read_dir(&root.join("assets/sample")).unwrap();
    let wcfg = WindowConfig {
        stride: 100,
        ..Default::default()
    };
    let m = Model::load(&root.join("models").join(DEFAULT_MODEL)).unwrap();
    assert_eq!(m.config().basis, OutputBasis::Spline { knot_spacing: 10 });
    assert_eq!(m.config().phys_diff, PhysDiff::Staggered);
    assert!(m.latent.is_some(), "the sliders need latent.json");
    let (mut all, mut recons) = (Vec::new(), Vec::new());
    let (mut a3_model, mut a3_truth) = (Vec::new(), Vec::new());
    let (mut judged, mut not_infeasible) = (0usize, 0usize);
    for r in &recs {
        let windows = recording_windows(r, &wcfg);
        let refs: Vec<_> = windows.iter().collect();
        let out = m.reconstruct(&refs, 64).unwrap();
        for (w, rec) in windows.iter().zip(&out) {
            a3_model.extend(three_point_accel(&rec.xy, DT));
            a3_truth.extend(three_point_accel(&w.xy, DT));
            let track = r.track(w.track_id).unwrap();
            // Its positions, as recorded tracks are checked (the decoded states do not
            // yet agree with them to the check's 2 cm per step: that is what the
            // projection is for, and models/README.md measures it).
            let ego = EgoTrajectory {
                heading: None,
                states_controls: None,
                ..EgoTrajectory::from_reconstruction(w, rec, track)
            };
            let v = check::check(&ego, &[], &CheckOptions::default()).unwrap();
            judged += 1;
            not_infeasible += usize::from(v.feasibility != Tier::Infeasible);
        }
        all.extend(windows);
        recons.extend(out);
    }
    let refs: Vec<_> = all.iter().collect();
    let rmse = position_rmse(&refs, &recons);
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a3m, a3t) = (med(a3_model), med(a3_truth));
    let share = not_infeasible as f64 / judged as f64;
    eprintln!(
        "{DEFAULT_MODEL}: sample RMSE {rmse:.3} m, three-point |a| {a3m:.2} m/s² (recorded \
         {a3t:.2}), {not_infeasible}/{judged} raw decodes not infeasible"
    );
    assert!(
        rmse < RMSE_SMOOTH,
        "sample RMSE {rmse:.3} m ≥ {RMSE_SMOOTH}"
    );
    assert!(
        a3m < 2.0 * a3t,
        "three-point |a| {a3m:.2} ≥ 2 × recorded {a3t:.2}"
    );
    assert!(
        share >= 0.9,
        "only {not_infeasible}/{judged} not infeasible (measured 184/198)"
    );
}
const RMSE_SMOOTH: f64 = 0.6;
