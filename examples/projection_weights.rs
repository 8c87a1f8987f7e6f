//! How the projection's smoothness weights trade displacement against feasibility: every
//! full-window vehicle track of the bundled sample, reconstructed by a bundled model,
//! projected with each setting and checked (tiers counted, displacement averaged).
//!   cargo run --release --example projection_weights [MODEL]

use std::path::Path;

use pita::check::kinematics::Tier;
use pita::check::{self, CheckOptions};
use pita::dataset::round;
use pita::edit::{self, Edit};
use pita::model::infer::Model;
use pita::projection::{Output, ProjectionSettings};

fn main() -> anyhow::Result<()> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "pita-phy".into());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let recs = round::read_dir(&root.join("assets/sample"))?;
    let m = Model::load(&root.join("models").join(&name))?;
    let space = edit::space(&m, &name)?.clone();
    let d = ProjectionSettings::default();
    println!("model {name}: cut-off (Hz), w_κ̇, w_j → tracks feasible / aggressive / infeasible, mean displacement RMSE (m), mean iterations");
    for hz in [0.5, 0.75, 1.0, 1.5, 2.0, 3.0] {
        let wj = (2.0 * std::f64::consts::PI * hz).powi(-6);
        let s = ProjectionSettings {
            w_jerk: wj,
            w_curvature_rate: wj * 8f64.powi(4),
            ..d
        };
        let (mut tiers, mut disp, mut iters, mut n) = ([0usize; 3], 0.0, 0.0, 0);
        for rec in &recs {
            for t in &rec.tracks {
                if !t.meta.class.is_vehicle() || t.frames.len() < 350 {
                    continue;
                }
                let id = t.meta.track_id;
                let e = Edit::new(&m, &name, rec, id, None, 8)?;
                let others = check::others(rec, Some(id));
                let g = e.generate(
                    &m,
                    &space,
                    rec,
                    &others,
                    &CheckOptions::default(),
                    &Output::Projected(s),
                )?;
                tiers[g.verdict.feasibility as usize] += 1;
                let p = g.verdict.projection.unwrap();
                disp += p.displacement_rmse;
                iters += p.iterations as f64;
                n += 1;
            }
        }
        println!(
            "{hz:>4} Hz  w_κ̇ {:.2e}  w_j {:.2e}: {} / {} / {}  displacement {:.3} m  iterations {:.1}",
            s.w_curvature_rate,
            s.w_jerk,
            tiers[Tier::Feasible as usize],
            tiers[Tier::Aggressive as usize],
            tiers[Tier::Infeasible as usize],
            disp / n as f64,
            iters / n as f64
        );
    }
    Ok(())
}
