//! The filterpy fixture (tests/reference/ukf.json) as Rust values, shared by tests/ukf.rs
//! and benches/ukf.rs.

use nalgebra::{SMatrix, SVector};
use serde_json::Value;

use pita::eval::ukf::{kbm_process, position_measurement, KbmUkf, MerwePoints, Ukf};

pub fn vec6(v: &Value) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_iterator(v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
}

pub fn mat<const R: usize>(v: &Value) -> SMatrix<f64, R, R> {
    let rows = v.as_array().unwrap();
    SMatrix::<f64, R, R>::from_fn(|i, j| rows[i][j].as_f64().unwrap())
}

/// The parsed fixture file.
pub fn load() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/ukf.json"
    ))
    .expect("tests/reference/ukf.json");
    serde_json::from_str(&text).expect("fixture JSON")
}

/// The fixture's measurements and step.
pub fn measurements(r: &Value) -> (Vec<SVector<f64, 2>>, f64) {
    let zs = r["zs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| SVector::<f64, 2>::new(z[0].as_f64().unwrap(), z[1].as_f64().unwrap()))
        .collect();
    (zs, r["dt"].as_f64().unwrap())
}

/// A filter with the fixture's settings and initial state.
pub fn filter(r: &Value) -> KbmUkf {
    let points = MerwePoints {
        alpha: r["alpha"].as_f64().unwrap(),
        beta: r["beta"].as_f64().unwrap(),
        kappa: r["kappa"].as_f64().unwrap(),
    };
    Ukf::new(
        vec6(&r["x0"]),
        mat::<6>(&r["P0"]),
        mat::<6>(&r["Q"]),
        mat::<2>(&r["R"]),
        points,
        kbm_process,
        position_measurement,
    )
}
