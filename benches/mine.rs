//! Edge-case mining throughput: candidates decoded (batched) and checked per second by
//! `pita mine`'s search on the bundled sample with the bundled pita-phy model, for each
//! target, with and without the drivable-area pre-filter. Target: ≥ 2 000/s on 2 cores.
//!   cargo bench --bench mine

use std::path::Path;

use criterion::Criterion;
use pita::dataset::round;
use pita::map::MapCatalog;
use pita::mine::{self, MineOptions, Target};
use pita::model::infer::Model;
use pita::render::DrivableMask;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = Model::load(&root.join("models/pita-phy")).expect("bundled model");
    let space = model.latent.clone().expect("bundled latent.json");
    let recs = round::read_dir(&root.join("assets/sample")).expect("bundled sample");
    let cat = MapCatalog::default();
    let masks: Vec<DrivableMask> = recs
        .iter()
        .map(|r| {
            DrivableMask::new(
                &cat.load(r.meta.location_id).unwrap(),
                0.25,
                mine::DRIVABLE_TOLERANCE,
            )
        })
        .collect();
    let budget = 2_000;
    let mut c = Criterion::default().sample_size(10).configure_from_args();
    for (name, target, on_road) in [
        ("collision", Target::Collision, true),
        ("near-miss", Target::NearMiss, true),
        ("ttc:1.0", Target::Ttc(1.0), true),
        ("collision, no road filter", Target::Collision, false),
    ] {
        let opts = MineOptions {
            target,
            budget,
            stay_on_road: on_road,
            ..Default::default()
        };
        let r = mine::mine(&model, &space, &recs, &masks, &opts, &|_| {}).unwrap();
        println!(
            "{name}: {} candidates in {:.2} s = {:.0}/s (decode {:.2} s, check {:.2} s), {} edge cases",
            r.candidates,
            r.seconds,
            r.candidates as f64 / r.seconds,
            r.decode_seconds,
            r.check_seconds,
            r.found.len()
        );
        c.bench_function(&format!("mine {budget} candidates, {name}"), |b| {
            b.iter(|| mine::mine(&model, &space, &recs, &masks, &opts, &|_| {}).unwrap())
        });
    }
    c.final_summary();
}
