//! What starting the projection from a nearby answer would save: a slider drag of the
//! default model on sample recording 00, track 14 (slider 1 moved 0.02 σ per frame over
//! 150 frames), each frame projected cold (`project`) and from the previous frame's answer
//! (`project_from`), converged and on the app's drag budget; and how far the two answers
//! are apart (they solve the same problem).
//!   cargo run --release --example projection_warm_start

use std::path::Path;
use std::time::Instant;

use pita::dataset::round;
use pita::edit::{self, Edit};
use pita::model::infer::Model;
use pita::projection::{project, project_from, Projection, ProjectionSettings};
use pita::trajectory::EgoTrajectory;

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let name = pita::model::DEFAULT_MODEL;
    let model = Model::load(&root.join("models").join(name))?;
    let space = edit::space(&model, name)?.clone();
    let rec = round::read_recording(&root.join("assets/sample"), 0)?;
    let track = rec.track(14).expect("track 14").clone();
    let mut e = Edit::new(&model, name, &rec, 14, None, 8)?;
    let start = e.sliders.values[0];
    let mut frames = Vec::new();
    for i in 0..150 {
        e.sliders.set(0, start + 0.02 * i as f64)?;
        let r = model.decode(&e.latent(&space))?;
        frames.push(EgoTrajectory::from_reconstruction(&e.window, &r, &track).xy);
    }
    for (label, budget) in [
        ("converged", None),
        ("drag budget", Some(pita::studio::DRAG_ROLLOUTS)),
    ] {
        let s = ProjectionSettings {
            rollout_budget: budget,
            ..Default::default()
        };
        let (mut cold_it, mut warm_it, mut cold_t, mut warm_t, mut apart) =
            (0, 0, 0.0, 0.0, 0.0f64);
        let mut prev: Option<Projection> = None;
        for xy in &frames {
            let t = Instant::now();
            let c = project(xy, 0, &s)?;
            cold_t += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let w = match &prev {
                Some(p) => project_from(xy, 0, &s, (&p.states, &p.controls))?,
                None => project(xy, 0, &s)?,
            };
            warm_t += t.elapsed().as_secs_f64();
            cold_it += c.report.iterations;
            warm_it += w.report.iterations;
            if budget.is_none() {
                let d = c
                    .states
                    .iter()
                    .zip(&w.states)
                    .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
                    .fold(0.0, f64::max);
                apart = apart.max(d);
            }
            prev = Some(w);
        }
        println!(
            "{label}: cold {cold_it} iterations, {:.1} ms; from the previous frame {warm_it} \
             iterations, {:.1} ms{}",
            cold_t * 1e3,
            warm_t * 1e3,
            if budget.is_none() {
                format!("; answers at most {apart:.1e} m apart")
            } else {
                String::new()
            }
        );
    }
    Ok(())
}
