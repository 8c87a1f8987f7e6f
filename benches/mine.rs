//! Edge-case mining throughput: candidates decoded (batched), projected onto the KBM and
//! checked per second by `pita mine`'s search on the bundled sample with the default
//! model (pita-smooth; `PITA_BENCH_MODEL=pita-phy` for another), for each target, with and without the drivable-area pre-filter, and the
//! same searches on the raw decoder output (no projection) side by side: the projection's
//! goal is ≥ 75 % of the raw throughput.
//!   cargo bench --bench mine

use std::path::Path;

use criterion::Criterion;
use pita::dataset::round;
use pita::map::MapCatalog;
use pita::mine::{self, MineOptions, Target};
use pita::model::infer::Model;
use pita::projection::Output;
use pita::render::DrivableMask;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let name = std::env::var("PITA_BENCH_MODEL")
        .unwrap_or_else(|_| pita::model::DEFAULT_MODEL.to_string());
    eprintln!("model: {name}");
    let model = Model::load(&root.join("models").join(&name)).expect("bundled model");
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
    for (name, target, on_road, output) in [
        (
            "collision",
            Target::Collision,
            true,
            Output::Projected(mine::MINING_PROJECTION),
        ),
        ("collision, raw", Target::Collision, true, Output::Raw),
        (
            "near-miss",
            Target::NearMiss,
            true,
            Output::Projected(mine::MINING_PROJECTION),
        ),
        ("near-miss, raw", Target::NearMiss, true, Output::Raw),
        (
            "ttc:1.0",
            Target::Ttc(1.0),
            true,
            Output::Projected(mine::MINING_PROJECTION),
        ),
        ("ttc:1.0, raw", Target::Ttc(1.0), true, Output::Raw),
        (
            "collision, no road filter",
            Target::Collision,
            false,
            Output::Projected(mine::MINING_PROJECTION),
        ),
        (
            "collision, no road filter, raw",
            Target::Collision,
            false,
            Output::Raw,
        ),
    ] {
        let opts = MineOptions {
            target,
            budget,
            stay_on_road: on_road,
            output,
            ..Default::default()
        };
        let r = mine::mine(&model, &space, &recs, &masks, &opts, &|_| {}).unwrap();
        println!(
            "{name}: {} candidates in {:.2} s = {:.0}/s (decode {:.2} s, projection {:.2} core-s, \
             place + project + check {:.2} s), {} edge cases; rejected {:?}",
            r.candidates,
            r.seconds,
            r.candidates as f64 / r.seconds,
            r.decode_seconds,
            r.project_seconds,
            r.check_seconds,
            r.found.len(),
            r.rejected
        );
        c.bench_function(&format!("mine {budget} candidates, {name}"), |b| {
            b.iter(|| mine::mine(&model, &space, &recs, &masks, &opts, &|_| {}).unwrap())
        });
    }
    c.final_summary();
}
