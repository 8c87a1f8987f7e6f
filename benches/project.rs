//! KBM projection speed: one 350-step variant (the default model's decode of sample
//! recording 00, track 14, and of random latent draws), and one whole slider edit as the
//! app runs it — decode + projection + check — with its median and p99 over many edits.
//! Goals: projection ≤ 0.5 ms, edit ≤ 4 ms p99 on the 2-core machine.
//!   cargo bench --bench project                          (pita-smooth, the default)
//!   PITA_BENCH_MODEL=pita-phy cargo bench --bench project (another bundled model)

use std::path::Path;
use std::time::Instant;

use criterion::Criterion;
use pita::check::{self, CheckOptions};
use pita::dataset::round;
use pita::edit::{self, Edit};
use pita::model::infer::Model;
use pita::projection::{project, Output, ProjectionSettings};

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let name = std::env::var("PITA_BENCH_MODEL")
        .unwrap_or_else(|_| pita::model::DEFAULT_MODEL.to_string());
    eprintln!("model: {name}");
    let model = Model::load(&root.join("models").join(&name)).expect("bundled model");
    let rec = round::read_recording(&root.join("assets/sample"), 0).expect("bundled sample");
    let space = edit::space(&model, &name).expect("latent.json").clone();
    let mut e = Edit::new(&model, &name, &rec, 14, None, 8).expect("track 14");
    let others = check::others(&rec, Some(14));
    let opts = CheckOptions::default();
    let raw = e
        .generate(&model, &space, &rec, &others, &opts, &Output::Raw)
        .expect("raw edit");
    let xy = raw.ego.xy.clone();
    let settings = ProjectionSettings::default();
    let p = project(&xy, 0, &settings).expect("projection");
    eprintln!(
        "projection of track 14's reconstruction: {} iterations, moved {:.3} m RMS ({:.3} m max)",
        p.report.iterations, p.report.displacement_rmse, p.report.displacement_max
    );

    // Random draws: iterations and time per projection (the hard cases of the latent space).
    {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut times = Vec::new();
        let mut iters = Vec::new();
        let mut disp = Vec::new();
        let mut failed = 0;
        for _ in 0..200 {
            let z = space.sample(&mut rng);
            let r = model.decode(&z).expect("decode");
            let t = Instant::now();
            let p = project(&r.xy, 0, &settings);
            times.push(t.elapsed().as_secs_f64() * 1e3);
            match p {
                Ok(p) => {
                    iters.push(p.report.iterations as f64);
                    disp.push(p.report.displacement_rmse);
                }
                Err(_) => failed += 1,
            }
        }
        let (tm, tp) = quantiles(&mut times);
        let (im, ip) = quantiles(&mut iters);
        let (dm, dp) = quantiles(&mut disp);
        eprintln!(
            "projection of 200 random draws: median {tm:.3} ms, p99 {tp:.3} ms; iterations \
             median {im}, p99 {ip}; displacement RMSE median {dm:.3} m, p99 {dp:.3} m; {failed} \
             did not converge"
        );
    }

    // Whole slider edits: converged (a click, a typed value, a drag's first frame), and on
    // the app's drag budget (the frames of a drag after its first; `Studio::settle`
    // converges the last one when the drag ends).
    let drag = Output::Projected(ProjectionSettings {
        rollout_budget: Some(pita::studio::DRAG_ROLLOUTS),
        ..settings
    });
    for (label, output) in [("converged", Output::default()), ("drag budget", drag)] {
        let base = e.sliders.values.clone();
        let mut total = Vec::new();
        let (mut dec, mut proj, mut chk) = (Vec::new(), Vec::new(), Vec::new());
        let mut refused = 0;
        for i in 0..1000 {
            let k = i % base.len();
            e.sliders
                .set(k, base[k] + 0.5 * (1 + i % 5) as f64 - 1.5)
                .unwrap();
            // An edit whose decode cannot be projected is refused (the app shows the error).
            let Ok(g) = e.generate(&model, &space, &rec, &others, &opts, &output) else {
                refused += 1;
                continue;
            };
            dec.push(g.decode_ms);
            proj.push(g.project_ms);
            chk.push(g.check_ms);
            total.push(g.decode_ms + g.project_ms + g.check_ms);
        }
        for (k, v) in base.iter().enumerate() {
            e.sliders.set(k, *v).unwrap();
        }
        let q = |v: &mut Vec<f64>| quantiles(v);
        let (dm, dp) = q(&mut dec);
        let (pm, pp) = q(&mut proj);
        let (cm, cp) = q(&mut chk);
        let (tm, tp) = q(&mut total);
        eprintln!(
            "1000 slider edits, {label} (ms, median / p99): decode {dm:.3} / {dp:.3}, \
             projection {pm:.3} / {pp:.3}, check {cm:.3} / {cp:.3}, edit {tm:.3} / {tp:.3}; \
             {refused} refused (projection did not converge)"
        );
    }

    let mut c = Criterion::default().sample_size(50).configure_from_args();
    c.bench_function("project one 350-step decode (track 14)", |b| {
        b.iter(|| project(&xy, 0, &settings).unwrap())
    });
    c.final_summary();
}

/// Median and 99th percentile (nearest rank).
fn quantiles(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() as f64 - 1.0) * q).round() as usize];
    (at(0.5), at(0.99))
}
