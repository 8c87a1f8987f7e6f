//! The four models shipped in `models/`: they load, match their folder, were trained on
//! enough windows, reconstruct the bundled sample, and (action, PITA) give states and
//! controls that obey the KBM. Fails when a model file is missing, corrupt or degraded.

use std::path::Path;

use pita::dataset::round;
use pita::dataset::windows::{recording_windows, WindowConfig};
use pita::kbm::{ode_residual, DT};
use pita::model::infer::{position_rmse, Model};

/// Limits: about 1.5 × what the shipped models measure here (RMSE 1.29 / 1.49 / 0.98 /
/// 1.32 m, residual 4.0e-3 / 2.7e-3 / 1.2e-3 (rad/s)² for action / pita-rec / pita-phy).
/// (folder, largest acceptable RMSE on the sample in m, largest mean squared residual
/// of θ̇ − vκ in (rad/s)², None where the states come from finite differences).
const MODELS: [(&str, f64, Option<f64>); 4] = [
    ("ae", RMSE_AE, None),
    ("action", RMSE_ACTION, Some(RES_ACTION)),
    ("pita-rec", RMSE_PITA_REC, Some(RES_PITA_REC)),
    ("pita-phy", RMSE_PITA_PHY, Some(RES_PITA_PHY)),
];
const RMSE_AE: f64 = 2.0;
const RMSE_ACTION: f64 = 2.2;
const RMSE_PITA_REC: f64 = 1.6;
const RMSE_PITA_PHY: f64 = 2.0;
const RES_ACTION: f64 = 8e-3;
const RES_PITA_REC: f64 = 5e-3;
const RES_PITA_PHY: f64 = 2.5e-3;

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
