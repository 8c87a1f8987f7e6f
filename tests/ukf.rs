//! The UKF and RTS smoother against filterpy on a fixed noisy KBM trajectory
//! (tests/reference/ukf.py → ukf.json), to 1e-8.

#[path = "common/ukf_fixture.rs"]
mod fixture;

use fixture::{mat, vec6};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-8 * (1.0 + b.abs())
}

#[test]
fn ukf_and_rts_smoother_match_filterpy() {
    let r = fixture::load();
    let mut ukf = fixture::filter(&r);
    let (zs, dt) = fixture::measurements(&r);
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
