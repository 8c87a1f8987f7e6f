//! The UKF and RTS smoother against filterpy on a fixed noisy KBM trajectory
//! (tests/reference/ukf.py → ukf.json), to 1e-8.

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

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-8 * (1.0 + b.abs())
}

#[test]
fn ukf_and_rts_smoother_match_filterpy() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/ukf.json"
    ))
    .unwrap();
    let r: Value = serde_json::from_str(&text).unwrap();
    let points = MerwePoints {
        alpha: r["alpha"].as_f64().unwrap(),
        beta: r["beta"].as_f64().unwrap(),
        kappa: r["kappa"].as_f64().unwrap(),
    };
    let mut ukf = Ukf::new(
        vec6(&r["x0"]),
        mat::<6>(&r["P0"]),
        mat::<6>(&r["Q"]),
        mat::<2>(&r["R"]),
        points,
        kbm_process,
        position_measurement,
    );
    let zs: Vec<SVector<f64, 2>> = r["zs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| SVector::<f64, 2>::new(z[0].as_f64().unwrap(), z[1].as_f64().unwrap()))
        .collect();
    let dt = r["dt"].as_f64().unwrap();
    let (xs, ps) = ukf.batch_filter(&zs, dt).unwrap();
    let (sx, sp) = ukf.rts_smoother(&xs, &ps, dt).unwrap();
    for (name, got_x, got_p) in [("filtered", &xs, &ps), ("smoothed", &sx, &sp)] {
        let want_x = r[format!("{name}_x")].as_array().unwrap();
        let want_p = r[format!("{name}_P")].as_array().unwrap();
        assert_eq!(got_x.len(), want_x.len());
        for (k, (gx, gp)) in got_x.iter().zip(got_p.iter()).enumerate() {
            let wx = vec6(&want_x[k]);
            let wp = mat::<6>(&want_p[k]);
            for i in 0..6 {
                assert!(
                    close(gx[i], wx[i]),
                    "{name} x[{k}][{i}]: {} vs {}",
                    gx[i],
                    wx[i]
                );
                for j in 0..6 {
                    assert!(
                        close(gp[(i, j)], wp[(i, j)]),
                        "{name} P[{k}][{i},{j}]: {} vs {}",
                        gp[(i, j)],
                        wp[(i, j)]
                    );
                }
            }
        }
    }
    // Smoothing uses the later measurements: the first position is better known.
    assert!(sp[0][(0, 0)] < ps[0][(0, 0)]);
}
