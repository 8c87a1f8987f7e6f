//! A first look at the paper's metrics for the bundled models (issue 4 will turn this into
//! `pita eval`): median RMSE, control effort and UKF distance on the validation windows.
//!   bash models/train.sh   (or only its synth loop, for data/train)
//!   cargo run --release --example eval_explore -- data/train 1,13,23

use std::path::{Path, PathBuf};

use pita::dataset::round;
use pita::dataset::stats::Percentiles;
use pita::dataset::windows::{recording_windows, WindowConfig};
use pita::eval::metrics::{control_effort, rmse, smoothness, SmootherSettings};
use pita::kbm::DT;
use pita::model::infer::Model;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let data = PathBuf::from(args.get(1).map_or("data/train", String::as_str));
    let ids: Vec<u32> = args
        .get(2)
        .map_or("1,13,23", String::as_str)
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let recs: Vec<_> = round::read_dir(&data)?
        .into_iter()
        .filter(|r| ids.contains(&r.meta.recording_id))
        .collect();
    let wcfg = WindowConfig {
        stride: 200,
        ..Default::default()
    };
    let windows: Vec<_> = recs
        .iter()
        .flat_map(|r| recording_windows(r, &wcfg))
        .collect();
    anyhow::ensure!(!windows.is_empty(), "no windows in {}", data.display());
    let refs: Vec<_> = windows.iter().collect();
    let set = SmootherSettings::default();
    let truth: Vec<Vec<[f64; 2]>> = refs.iter().map(|w| w.xy.clone()).collect();
    println!("{} windows; medians (p95) per model", refs.len());
    let summary = |name: &str, preds: &[Vec<[f64; 2]>]| -> anyhow::Result<()> {
        let r: Vec<f64> = preds.iter().zip(&truth).map(|(p, g)| rmse(p, g)).collect();
        let (mut a, mut k, mut sm) = (Vec::new(), Vec::new(), Vec::new());
        for p in preds {
            let (x, y) = control_effort(p, DT);
            a.extend(x);
            k.extend(y);
            sm.push(smoothness(p, DT, &set)?);
        }
        let (r, a, k, sm) = (
            Percentiles::of(r),
            Percentiles::of(a),
            Percentiles::of(k),
            Percentiles::of(sm),
        );
        println!(
            "{name:<9} RMSE {:.3} m | |a| {:.3} ({:.3}) m/s² | |κ| {:.4} ({:.4}) 1/m | UKF distance {:.4} m",
            r.median, a.median, a.p95, k.median, k.p95, sm.median
        );
        Ok(())
    };
    summary("truth", &truth)?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    for name in ["ae", "action", "pita-rec", "pita-phy"] {
        let m = Model::load(&root.join(name))?;
        let out = m.reconstruct(&refs, 128)?;
        let preds: Vec<_> = out.into_iter().map(|r| r.xy).collect();
        summary(name, &preds)?;
    }
    Ok(())
}
