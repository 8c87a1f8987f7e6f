//! Why a model's raw decodes fail the check, and how far its draws can match the data:
//! the two diagnostics behind models/README.md ("Why the last goals are missed").
//!
//! 1. The states-against-positions defect of the raw reconstructions of `VALIDATION`
//!    (recordings of `DATA`): which part fails (position, heading, speed), how large the
//!    worst step is, along or across the direction of motion, where in the window.
//! 2. The KS distance of mean |κ| (the eval's diversity feature) against the windows of
//!    `UNSEEN`, for 1 000 training windows themselves, their decodes from full codes, from
//!    codes cut to the 32 stored components (what the anchors keep) and from anchored
//!    draws (0.1 and 0.2 σ kernels) around either.
//! 3. How novel recorded windows are by the eval's novelty test: the share of the `UNSEEN`
//!    windows (every fourth) and of `VALIDATION`'s that lie ≥ 0.5 m RMSE from every
//!    training window, the bar every random draw is asked to clear.
//!
//! ```sh
//! cargo run --release --example generation_diagnostics -- models/pita-smooth \
//!     data/train 1,13,23 2,3,4,5,7,8,12,14,15,16,17,18,21,22,24,25,26,28 data/unseen 91,92,93
//! ```
//! (MODEL DATA VALIDATION TRAINING UNSEEN-DATA UNSEEN; data from `bash models/train.sh
//! --data-only` and models/README.md's "Measured on recordings no model saw".)

use std::path::Path;

use anyhow::{bail, Context, Result};
use pita::check::{self, CheckOptions};
use pita::dataset::round;
use pita::dataset::windows::{recording_windows, Window, WindowConfig};
use pita::eval::generation::{features, ks_distance, nearest_rmse};
use pita::kbm::{self, DT};
use pita::model::infer::Model;
use pita::trajectory::EgoTrajectory;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rayon::prelude::*;

fn windows(data: &Path, recordings: &str) -> Result<Vec<Window>> {
    let cfg = WindowConfig {
        stride: 50,
        ..Default::default()
    };
    let mut out = Vec::new();
    for r in recordings.split(',') {
        let id: u32 = r
            .trim()
            .parse()
            .with_context(|| format!("recording {r:?}"))?;
        out.extend(recording_windows(&round::read_recording(data, id)?, &cfg));
    }
    Ok(out)
}

/// Quantiles 10, 50, 90, 99 %.
fn q(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    format!(
        "{:.4} / {:.4} / {:.4} / {:.4}",
        at(0.1),
        at(0.5),
        at(0.9),
        at(0.99)
    )
}

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 7 {
        bail!("usage: MODEL DATA VALIDATION TRAINING UNSEEN-DATA UNSEEN (see the file's header)");
    }
    let model = Model::load(Path::new(&a[1]))?;
    let data = Path::new(&a[2]);

    // 1. The raw decode's defect.
    let val = windows(data, &a[3])?;
    let (mut n, mut failed, mut by_part) = (0, 0, [0usize; 3]);
    let (mut worst, mut along, mut across) = (Vec::new(), Vec::new(), Vec::new());
    let (mut bins, mut slow) = ([0usize; 7], 0);
    let refs: Vec<&Window> = val.iter().collect();
    for chunk in refs.chunks(256) {
        let recs = model.decode_batch(&model.encode_batch(chunk)?)?;
        for (w, r) in chunk.iter().zip(&recs) {
            let ego = EgoTrajectory::from_decode(w, r, w.class);
            let c = check::check(&ego, &[], &CheckOptions::default())?
                .consistency
                .context("a decode carries states")?;
            n += 1;
            worst.push(c.position.value);
            let limits = pita::check::kinematics::DefectLimits::default();
            let over = [
                c.position.value > limits.position.infeasible,
                c.heading.value > limits.heading.infeasible,
                c.speed.value > limits.speed.infeasible,
            ];
            if !over.iter().any(|o| *o) {
                continue;
            }
            failed += 1;
            for (b, o) in by_part.iter_mut().zip(over) {
                *b += o as usize;
            }
            // The worst position step, split along and across the direction of motion.
            let k = (c.position.frame - w.start_frame) as usize;
            let (s, u) = ego.states_controls.as_ref().context("states")?;
            let h = ego.headings();
            let start = kbm::State {
                x: ego.xy[k - 1][0],
                y: ego.xy[k - 1][1],
                theta: h[k - 1],
                v: s[k - 1].v,
            };
            let p = kbm::rk4_step(start, u[k - 1], DT);
            let (dx, dy) = (ego.xy[k][0] - p.x, ego.xy[k][1] - p.y);
            along.push((dx * p.theta.cos() + dy * p.theta.sin()).abs());
            across.push((dy * p.theta.cos() - dx * p.theta.sin()).abs());
            bins[(k * 7 / ego.xy.len()).min(6)] += 1;
            slow += (s[k - 1].v < 2.0) as usize;
        }
    }
    println!("raw reconstructions of {} ({n} windows):", a[3]);
    println!(
        "  infeasible by the defect: {failed} ({:.1} %); beyond the position tier {}, heading {}, speed {}",
        100.0 * failed as f64 / n as f64,
        by_part[0],
        by_part[1],
        by_part[2]
    );
    println!(
        "  worst position step (m), p10 / 50 / 90 / 99: {}",
        q(worst)
    );
    println!("  of the failing: along the motion {}", q(along));
    println!("                  across it        {}", q(across));
    println!("  where (sevenths of the window): {bins:?}; below 2 m/s: {slow}");

    // 2. KS of mean |κ| against unseen windows.
    let space = pita::edit::space(&model, "model")?.clone();
    let train = windows(data, &a[4])?;
    let unseen = windows(Path::new(&a[5]), &a[6])?;
    let ks = |xy: &[Vec<[f64; 2]>]| -> [f64; 3] {
        let f: Vec<[f64; 3]> = xy.iter().map(|p| features(p)).collect();
        let g: Vec<[f64; 3]> = unseen.iter().map(|w| features(&w.xy)).collect();
        std::array::from_fn(|i| {
            let x: Vec<f64> = f.iter().map(|v| v[i]).collect();
            let y: Vec<f64> = g.iter().map(|v| v[i]).collect();
            ks_distance(&x, &y)
        })
    };
    let pick: Vec<&Window> = (0..1000).map(|i| &train[i * train.len() / 1000]).collect();
    let mut codes = Vec::new();
    for c in pick.chunks(256) {
        codes.extend(model.encode_batch(c)?);
    }
    let decode = |zs: &[Vec<f32>]| -> Result<Vec<Vec<[f64; 2]>>> {
        Ok(model.decode_batch(zs)?.into_iter().map(|r| r.xy).collect())
    };
    let mean: Vec<f32> = space.mean.iter().map(|v| *v as f32).collect();
    let k = space.k();
    let cut = |z: &[f32], e: &[f64]| {
        let mut c = space.coords(z, k);
        c.iter_mut().zip(e).for_each(|(a, b)| *a += b);
        space.shift(&mean, &c)
    };
    let show = |label: &str, xy: &[Vec<[f64; 2]>]| {
        let d = ks(xy);
        println!(
            "  {label:<34} KS mean speed {:.3}, mean |κ| {:.3}, net turn {:.3}",
            d[0], d[1], d[2]
        );
    };
    println!("KS distances to the {} windows of {}:", unseen.len(), a[6]);
    let own: Vec<Vec<[f64; 2]>> = pick.iter().map(|w| w.xy.clone()).collect();
    show("1000 training windows themselves", &own);
    show("their decodes, full codes", &decode(&codes)?);
    let truncated: Vec<Vec<f32>> = codes.iter().map(|z| cut(z, &[])).collect();
    show(
        &format!("decodes of codes cut to {k} comps"),
        &decode(&truncated)?,
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for bw in [0.1, 0.2] {
        let (mut full, mut cut_draws) = (Vec::new(), Vec::new());
        for _ in 0..1000 {
            let i = rng.gen_range(0..codes.len());
            let e: Vec<f64> = (0..k)
                .map(|_| bw * rng.sample::<f64, _>(StandardNormal))
                .collect();
            full.push(space.shift(&codes[i], &e));
            cut_draws.push(cut(&codes[i], &e));
        }
        show(&format!("draws {bw} σ around full codes"), &decode(&full)?);
        show(
            &format!("draws {bw} σ around cut codes"),
            &decode(&cut_draws)?,
        );
    }

    // 3. Novelty of recorded windows against every training window.
    let pool: Vec<&Window> = train.iter().collect();
    println!(
        "nearest training window ({} windows), RMSE (m):",
        pool.len()
    );
    for (label, set) in [
        (a[6].as_str(), unseen.iter().step_by(4).collect::<Vec<_>>()),
        (a[3].as_str(), val.iter().step_by(4).collect::<Vec<_>>()),
    ] {
        let d: Vec<f64> = set.par_iter().map(|w| nearest_rmse(&w.xy, &pool)).collect();
        let novel = d.iter().filter(|&&x| x >= 0.5).count();
        println!(
            "  windows of {label} ({}): p10 / 50 / 90 / 99 {}; ≥ 0.5 m from every one: {:.1} %",
            d.len(),
            q(d.clone()),
            100.0 * novel as f64 / d.len() as f64
        );
    }
    Ok(())
}
