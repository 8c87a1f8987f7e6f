//! Golden test: the Rust losses, schedule and RK4 rollout against the independent numpy
//! float64 reference in `tests/reference/golden.py` (its output is the committed fixture
//! `tests/reference/golden.json`), to 1e-5 relative.

use burn::prelude::*;
use serde_json::Value;

use pita::model::loss::{decode_outputs, loss};
use pita::model::net::cubic_bspline_basis;
use pita::model::{schedule_alpha, ModelConfig, OutputBasis, OutputHead, PhysDiff, Variant};

fn fixture() -> Value {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/golden.json");
    serde_json::from_str(&std::fs::read_to_string(p).expect("fixture exists"))
        .expect("fixture parses")
}

fn tensor(v: &Value) -> Tensor<2> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    let (n, m) = (rows.len(), rows[0].len());
    let flat: Vec<f32> = rows.iter().flatten().map(|x| *x as f32).collect();
    Tensor::from_data(TensorData::new(flat, [n, m]), &Device::flex())
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

fn assert_rel(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-5 * want.abs().max(1e-6),
        "{what}: {got} vs reference {want} (rel {:.2e})",
        (got - want).abs() / want.abs().max(1e-12)
    );
}

#[test]
fn losses_schedule_and_rk4_match_the_numpy_reference() {
    let g = fixture();
    let t = g["t"].as_u64().unwrap() as usize;
    let mut cfg = ModelConfig::tiny(Variant::PitaRec, t);
    cfg.phys.w = serde_json::from_value(g["w"].clone()).unwrap();
    let p = cfg.preset.unwrap();
    let alpha = p.alpha(
        g["step"].as_u64().unwrap(),
        g["max_steps"].as_u64().unwrap(),
    );
    assert_rel(alpha, num(&g["alpha"]), "α(τ)");
    assert_rel(
        schedule_alpha(100, 1000, 0.595, 5.0),
        num(&g["alpha"]),
        "schedule_alpha",
    );

    let l = loss(&cfg, &tensor(&g["pita_out"]), &tensor(&g["input"]), alpha);
    assert_rel(scalar(l.rec.clone()), num(&g["rec"]), "L_rec");
    for (i, term) in l.phy.clone().unwrap().into_iter().enumerate() {
        assert_rel(
            scalar(term),
            num(&g["terms"][i]),
            &format!("L_phy term {}", i + 1),
        );
    }
    assert_rel(scalar(l.total), num(&g["total"]), "PITA total");

    let acfg = ModelConfig::tiny(Variant::Action, t);
    let (_, _, tr) = decode_outputs(&acfg, &tensor(&g["action_out"]));
    let tr = tr.unwrap();
    let vals = |x: Tensor<2>| x.into_data().try_into_vec::<f32>().unwrap();
    let got = [vals(tr.x), vals(tr.y), vals(tr.theta), vals(tr.v)];
    let names = ["x", "y", "θ", "v"];
    for b in 0..2 {
        for (c, name) in names.iter().enumerate() {
            for k in 0..t {
                let want = num(&g["rollout"][b][c][k]);
                let v = got[c][b * t + k] as f64;
                assert!(
                    (v - want).abs() <= 1e-5 * want.abs().max(1.0),
                    "rollout {name} batch {b} step {k}: {v} vs {want}"
                );
            }
        }
    }
}

#[test]
fn staggered_physics_terms_match_the_numpy_reference() {
    let g = fixture();
    let t = g["t"].as_u64().unwrap() as usize;
    let mut cfg = ModelConfig::tiny(Variant::PitaRec, t);
    cfg.phys.w = serde_json::from_value(g["w"].clone()).unwrap();
    cfg.phys_diff = PhysDiff::Staggered;
    let alpha = num(&g["alpha"]);
    let l = loss(&cfg, &tensor(&g["pita_out"]), &tensor(&g["input"]), alpha);
    for (i, term) in l.phy.unwrap().into_iter().enumerate() {
        assert_rel(
            scalar(term),
            num(&g["terms_staggered"][i]),
            &format!("staggered L_phy term {}", i + 1),
        );
    }
    assert_rel(
        scalar(l.total),
        num(&g["total_staggered"]),
        "PITA total, staggered",
    );
    // The two schemes differ on this input: the test could not pass by ignoring the flag.
    assert!((num(&g["terms_staggered"][0]) / num(&g["terms"][0]) - 1.0).abs() > 0.1);
}

#[test]
fn spline_head_matches_the_numpy_basis() {
    let g = &fixture()["spline"];
    let (t, h) = (
        g["t"].as_u64().unwrap() as usize,
        g["h"].as_u64().unwrap() as usize,
    );
    let coef: Vec<f32> = serde_json::from_value::<Vec<f64>>(g["coefficients"].clone())
        .unwrap()
        .into_iter()
        .map(|c| c as f32)
        .collect();
    let want: Vec<f64> = serde_json::from_value(g["values"].clone()).unwrap();
    let basis = cubic_bspline_basis(t, h);
    assert_eq!(
        basis.len(),
        coef.len() * t,
        "K = ceil((T-1)/h) + 3 functions"
    );
    // The head of an `ae` model (two series) of this length, applied to the same
    // coefficients twice, plain and as a tensor.
    let mut cfg = ModelConfig::tiny(Variant::Ae, t);
    cfg.basis = OutputBasis::Spline { knot_spacing: h };
    assert_eq!(cfg.head_dim(), 2 * coef.len());
    let head = OutputHead::of(&cfg).unwrap();
    let raw: Vec<f32> = coef.iter().chain(&coef).copied().collect();
    let plain = head.expand(&raw);
    let tens = head
        .expand_tensor(Tensor::from_data(
            TensorData::new(raw.clone(), [1, raw.len()]),
            &Device::flex(),
        ))
        .into_data()
        .try_into_vec::<f32>()
        .unwrap();
    assert_eq!(plain.len(), 2 * t);
    for series in [&plain, &tens] {
        for c in 0..2 {
            for (k, w) in want.iter().enumerate() {
                let v = series[c * t + k] as f64;
                assert!(
                    (v - w).abs() <= 1e-5 * w.abs().max(1.0),
                    "step {k}: {v} vs {w}"
                );
            }
        }
    }
}
