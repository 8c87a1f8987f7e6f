//! Writes the decoded windows behind the projection fixture: the raw decodes of recording
//! 00's track 14 by the bundled models (reconstructions and slider moves), with the
//! prior's reference state, as the input of `tests/reference/projection.py`:
//!   cargo run --release --example projection_cases -- cases.json
//!   python3 tests/reference/projection.py cases.json tests/reference/projection.json

use std::path::Path;

use pita::check::{self, CheckOptions};
use pita::dataset::round;
use pita::edit::{self, Edit};
use pita::model::infer::Model;
use pita::projection::{reference_state, Output, ProjectionSettings};

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "cases.json".into());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let rec = round::read_recording(&root.join("assets/sample"), 0)?;
    let others = check::others(&rec, Some(14));
    let mut cases = Vec::new();
    for (name, moves) in [
        ("pita-phy", vec![]),
        ("pita-phy", vec![(0usize, 2.0)]),
        ("pita-rec", vec![]),
        ("action", vec![(1, -1.5)]),
        ("ae", vec![]),
    ] {
        let m = Model::load(&root.join("models").join(name))?;
        let space = edit::space(&m, name)?.clone();
        let mut e = Edit::new(&m, name, &rec, 14, None, 8)?;
        for &(k, d) in &moves {
            let v = e.sliders.values[k] + d;
            e.sliders.set(k, v)?;
        }
        let g = e.generate(
            &m,
            &space,
            &rec,
            &others,
            &CheckOptions::default(),
            &Output::Raw,
        )?;
        let label = match moves.first() {
            None => format!("{name} track 14"),
            Some((k, d)) => format!("{name} track 14, slider {} {d:+}σ", k + 1),
        };
        cases.push(serde_json::json!({
            "name": label,
            "xy": g.ego.xy,
            "ref": reference_state(&g.ego.xy),
        }));
    }
    let s = ProjectionSettings::default();
    let doc = serde_json::json!({
        "dt": pita::kbm::DT,
        "settings": {
            "w_q": s.w_curvature_rate,
            "w_j": s.w_jerk,
            "w_v": s.w_speed_floor,
            "v_floor": s.v_floor,
            "prior": s.prior,
        },
        "cases": cases,
    });
    std::fs::write(&out, serde_json::to_vec(&doc)?)?;
    eprintln!(
        "wrote {} cases to {out}",
        doc["cases"].as_array().map_or(0, |c| c.len())
    );
    Ok(())
}
