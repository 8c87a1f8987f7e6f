//! UKF + RTS smoother on the filterpy fixture (tests/reference/ukf.json, 60 steps, 6-state
//! KBM). Compare with `python3 benches/ukf_filterpy.py` (the same filter in filterpy).

use criterion::Criterion;
use nalgebra::{SMatrix, SVector};
use serde_json::Value;

use pita::eval::ukf::{kbm_process, position_measurement, MerwePoints, Ukf};

fn vec6(v: &Value) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_iterator(v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
}

fn mat<const R: usize>(v: &Value) -> SMatrix<f64, R, R> {
    let rows = v.as_array().unwrap();
    SMatrix::<f64, R, R>::from_fn(|i, j| rows[i][j].as_f64().unwrap())
}

fn main() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/ukf.json"
    ))
    .expect("tests/reference/ukf.json");
    let r: Value = serde_json::from_str(&text).expect("fixture JSON");
    let points = MerwePoints {
        alpha: r["alpha"].as_f64().unwrap(),
        beta: r["beta"].as_f64().unwrap(),
        kappa: r["kappa"].as_f64().unwrap(),
    };
    let zs: Vec<SVector<f64, 2>> = r["zs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| SVector::<f64, 2>::new(z[0].as_f64().unwrap(), z[1].as_f64().unwrap()))
        .collect();
    let dt = r["dt"].as_f64().unwrap();
    let mut c = Criterion::default().configure_from_args();
    c.bench_function("ukf filter + rts smoother, 60 steps", |b| {
        b.iter(|| {
            let mut ukf = Ukf::new(
                vec6(&r["x0"]),
                mat::<6>(&r["P0"]),
                mat::<6>(&r["Q"]),
                mat::<2>(&r["R"]),
                points,
                kbm_process,
                position_measurement,
            );
            let (xs, ps) = ukf.batch_filter(&zs, dt).unwrap();
            ukf.rts_smoother(&xs, &ps, dt).unwrap()
        })
    });
    c.final_summary();
}
