//! The road-distance field (`map::road::RoadDistance`): building it for each rounD site's
//! map (the studio does when a scene loads, the browser included; the goal solver and the
//! intent eval on first use), and reading it (the solver reads it 70 times per decode, the
//! Check panel 350 times per frame).
//!   cargo bench --bench road

use criterion::Criterion;
use pita::map::road::RoadDistance;
use pita::map::MapCatalog;

fn main() {
    let mut c = Criterion::default().configure_from_args();
    for loc in 0..3 {
        let map = MapCatalog::default().load(loc).expect("built-in map");
        c.bench_function(&format!("road field of location {loc}: build"), |b| {
            b.iter(|| RoadDistance::new(std::hint::black_box(&map)))
        });
        let road = RoadDistance::new(&map);
        // 350 points on a line across the map, as a window's frames are read.
        let (lo, hi) = map.bounds();
        let pts: Vec<[f64; 2]> = (0..350)
            .map(|i| {
                let t = i as f64 / 349.0;
                [lo[0] + t * (hi[0] - lo[0]), lo[1] + t * (hi[1] - lo[1])]
            })
            .collect();
        c.bench_function(&format!("road field of location {loc}: 350 reads"), |b| {
            b.iter(|| pts.iter().map(|p| road.at(*p)).sum::<f64>())
        });
    }
    c.final_summary();
}
