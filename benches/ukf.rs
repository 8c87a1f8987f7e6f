//! UKF + RTS smoother on the filterpy fixture (tests/reference/ukf.json, 60 steps, 6-state
//! KBM). Compare with `python3 benches/ukf_filterpy.py` (the same filter in filterpy).

use criterion::Criterion;

#[path = "../tests/common/ukf_fixture.rs"]
mod fixture;

fn main() {
    let r = fixture::load();
    let (zs, dt) = fixture::measurements(&r);
    let mut c = Criterion::default().configure_from_args();
    c.bench_function("ukf filter + rts smoother, 60 steps", |b| {
        b.iter(|| {
            let mut ukf = fixture::filter(&r);
            let (xs, ps) = ukf.batch_filter(&zs, dt).unwrap();
            ukf.rts_smoother(&xs, &ps, dt).unwrap()
        })
    });
    c.final_summary();
}
