//! The slow tail of converged slider-edit projections: runs the project bench's 1 000
//! slider edits of sample track 14 with the default model and writes the decodes of the
//! slowest ones (positions), with their iterations and times, for solver work:
//!   cargo run --release --example projection_tail -- tail.json [N]

use std::path::Path;
use std::time::Instant;

use pita::check::{self, CheckOptions};
use pita::dataset::round;
use pita::edit::{self, Edit};
use pita::model::infer::Model;
use pita::projection::{project, Output, ProjectionSettings};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| "tail.json".into());
    let keep: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(20);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let name = pita::model::DEFAULT_MODEL;
    let model = Model::load(&root.join("models").join(name))?;
    let rec = round::read_recording(&root.join("assets/sample"), 0)?;
    let space = edit::space(&model, name)?.clone();
    let mut e = Edit::new(&model, name, &rec, 14, None, 8)?;
    let others = check::others(&rec, Some(14));
    let opts = CheckOptions::default();
    let settings = ProjectionSettings::default();
    let base = e.sliders.values.clone();
    let mut cases = Vec::new();
    for i in 0..1000 {
        let k = i % base.len();
        e.sliders.set(k, base[k] + 0.5 * (1 + i % 5) as f64 - 1.5)?;
        let raw = e.generate(&model, &space, &rec, &others, &opts, &Output::Raw)?;
        let xy = raw.ego.xy.clone();
        let t = Instant::now();
        let p = project(&xy, 0, &settings);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let (iters, disp, ok) = match &p {
            Ok(p) => (p.report.iterations, p.report.displacement_rmse, true),
            Err(_) => (0, f64::NAN, false),
        };
        cases.push((ms, i, iters, disp, ok, xy));
    }
    cases.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut times: Vec<f64> = cases.iter().map(|c| c.0).collect();
    times.sort_by(f64::total_cmp);
    let q = |p: f64| times[((times.len() as f64 - 1.0) * p).round() as usize];
    eprintln!(
        "projection ms: median {:.3}, p90 {:.3}, p99 {:.3}, max {:.3}",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
    let json: Vec<_> = cases
        .iter()
        .take(keep)
        .map(|(ms, i, it, d, ok, xy)| {
            eprintln!("edit {i:4}: {ms:7.2} ms, {it:3} iterations, RMSE {d:.3} m, ok {ok}");
            serde_json::json!({"edit": i, "ms": ms, "iterations": it, "ok": ok, "xy": xy})
        })
        .collect();
    std::fs::write(&out, serde_json::to_string(&json)?)?;
    Ok(())
}
