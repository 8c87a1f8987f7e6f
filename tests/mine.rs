//! Edge-case mining on the bundled sample and model: what it keeps is within the limits, on
//! the road and meets the target; shards merge to the unsharded run; finds of one track are
//! never near-duplicates; the seed decides the run.

use std::path::Path;
use std::sync::OnceLock;

use pita::check::kinematics::Tier;
use pita::check::Safety;
use pita::dataset::{round, Class, Recording};
use pita::map::MapCatalog;
use pita::mine::{self, MineOptions, MineReport, Shard, Target};
use pita::model::infer::Model;
use pita::render::DrivableMask;

mod common {
    pub mod commonroad;
    pub mod openscenario;
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(|| {
        Model::load(
            &Path::new(ROOT)
                .join("models")
                .join(pita::model::DEFAULT_MODEL),
        )
        .unwrap()
    })
}

fn data() -> &'static (Vec<Recording>, Vec<DrivableMask>) {
    static D: OnceLock<(Vec<Recording>, Vec<DrivableMask>)> = OnceLock::new();
    D.get_or_init(|| {
        let rec = round::read_recording(&Path::new(ROOT).join("assets/sample"), 0).unwrap();
        let map = MapCatalog::default().load(rec.meta.location_id).unwrap();
        let mask = DrivableMask::new(&map, 0.25, mine::DRIVABLE_TOLERANCE);
        (vec![rec], vec![mask])
    })
}

fn run(target: Target, shard: Shard, seed: u64) -> MineReport {
    let (recs, masks) = data();
    let m = model();
    let opts = MineOptions {
        target,
        budget: 144,
        tracks: vec![12, 13, 28, 29],
        shard,
        seed,
        ..Default::default()
    };
    mine::mine(m, m.latent.as_ref().unwrap(), recs, masks, &opts, &|_| {}).unwrap()
}

fn key(r: &MineReport) -> Vec<(u32, i64, u64)> {
    let mut k: Vec<_> = r
        .found
        .iter()
        .map(|f| (f.track_id, f.time_shift, f.loss.to_bits()))
        .collect();
    k.sort();
    k
}

#[test]
fn collisions_found_are_feasible_on_road_and_distinct() {
    let r = run(Target::Collision, Shard::default(), 1);
    assert_eq!(r.tasks, 4);
    assert_eq!(r.candidates, 144);
    assert!(
        !r.found.is_empty(),
        "no collision in 144 candidates on four dense tracks"
    );
    let (recs, _) = data();
    for f in &r.found {
        assert_eq!(f.verdict.safety, Safety::Collides);
        assert_ne!(f.verdict.feasibility, Tier::Infeasible);
        assert!(
            f.criticality > 0.0
                && f.criticality
                    == f.verdict
                        .contacts
                        .iter()
                        .map(|c| c.impact_speed)
                        .fold(0.0, f64::max)
        );
        assert!(f.offsets.iter().all(|o| o.abs() <= 3.0 + 1e-9));
        assert!(f.time_shift.abs() <= 50);
        // The kept variant re-checks to the same verdict.
        let others = pita::check::others(&recs[0], None);
        let again = pita::check::check(&f.ego, &others, &Default::default()).unwrap();
        assert_eq!(again, f.verdict);
    }
    // Finds of one track are at least the de-duplication radius apart.
    for (i, a) in r.found.iter().enumerate() {
        for b in &r.found[i + 1..] {
            if a.track_id != b.track_id {
                continue;
            }
            let d: f64 = a
                .offsets
                .iter()
                .zip(&b.offsets)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                + ((a.time_shift - b.time_shift) as f64 * 0.04).powi(2);
            assert!(
                d.sqrt() >= 0.5,
                "near-duplicate finds of track {}",
                a.track_id
            );
        }
    }
    // Ranked most critical first.
    assert!(r.found.windows(2).all(|w| w[0].loss <= w[1].loss));
    // Every find is a projected, exactly consistent series within the displacement bound.
    for f in &r.found {
        let p = f.ego.projection.expect("projected");
        assert!(p.displacement_rmse <= mine::MAX_DISPLACEMENT, "{p:?}");
        assert_eq!(p.settings, Some(mine::MINING_PROJECTION), "{p:?}");
        assert!(f.verdict.consistency.unwrap().position.value < 1e-9);
    }
    let rej = r.rejected;
    assert_eq!(
        r.infeasible,
        rej.limits + rej.off_road + rej.projection + rej.displacement
    );

    // commonroad-io and the Drivability Checker see pita's contacts on every ego–other pair
    // of the mined scenarios (planner and replay files).
    let dir = tempfile::tempdir().unwrap();
    let xml = MapCatalog::default().xml(recs[0].meta.location_id).unwrap();
    for (i, f) in r.found.iter().enumerate() {
        let s = pita::scenario::Scenario::build(
            &recs[0],
            &f.ego,
            f.time_shift,
            f.verdict.clone(),
            pita::scenario::Provenance {
                tool: "test".into(),
                model: pita::model::DEFAULT_MODEL.into(),
                variant: "pita-phy".into(),
                latent: f.latent.clone(),
                sliders: Some(f.sliders.clone()),
                seed: Some(1),
                method: "mine collision".into(),
                output: pita::projection::OutputKind::Projected,
                projection: f.ego.projection,
                intent: None,
            },
        );
        let p = dir.path().join(format!("{i}.cr.xml"));
        let ctx = pita::export::Context {
            recording: &recs[0],
            map_xml: &xml,
            force: false,
        };
        pita::export::write(pita::export::Format::CommonRoad, &p, &s, &ctx).unwrap();
        common::commonroad::check(&s, &[&p, &pita::export::replay_path(&p)]);
    }
}

#[test]
fn shards_merge_to_the_unsharded_run_and_the_seed_decides() {
    let whole = run(Target::NearMiss, Shard::default(), 7);
    let a = run(Target::NearMiss, Shard { index: 0, count: 2 }, 7);
    let b = run(Target::NearMiss, Shard { index: 1, count: 2 }, 7);
    assert_eq!(a.tasks + b.tasks, whole.tasks);
    assert_eq!(a.candidates + b.candidates, whole.candidates);
    let mut merged = key(&a);
    merged.extend(key(&b));
    merged.sort();
    assert_eq!(merged, key(&whole));
    for f in &whole.found {
        assert_eq!(f.verdict.safety, Safety::NearMiss);
        assert!(f.verdict.min_distance.unwrap().1.value >= 0.1);
    }
    let again = run(Target::NearMiss, Shard::default(), 7);
    assert_eq!(key(&again), key(&whole));
    let other = run(Target::NearMiss, Shard::default(), 8);
    assert_ne!(key(&other), key(&whole));
}

#[test]
fn vru_near_misses_are_found_at_every_site() {
    // Aimed at pedestrians and cyclists, on two tracks per recording of the bundled sample
    // (one recording per rounD site). Each case is a variant within the hard limits and on
    // the road, touching nobody, that comes closer to a pedestrian or cyclist than the VRU
    // near-miss thresholds (1 m, TTC 1.5 s or PET 1.5 s).
    let m = model();
    let sample = Path::new(ROOT).join("assets/sample");
    for (rec_id, tracks) in [(0, vec![12, 29]), (1, vec![18, 19]), (2, vec![18, 19])] {
        let rec = round::read_recording(&sample, rec_id).unwrap();
        let map = MapCatalog::default().load(rec.meta.location_id).unwrap();
        let mask = DrivableMask::new(&map, 0.25, mine::DRIVABLE_TOLERANCE);
        let opts = MineOptions {
            target: Target::NearMiss,
            budget: 400,
            tracks,
            against: vec![Class::Pedestrian, Class::Bicycle],
            ..Default::default()
        };
        let r = mine::mine(
            m,
            m.latent.as_ref().unwrap(),
            std::slice::from_ref(&rec),
            std::slice::from_ref(&mask),
            &opts,
            &|_| {},
        )
        .unwrap();
        assert!(!r.found.is_empty(), "recording {rec_id}: no VRU near miss");
        let others = pita::check::others(&rec, None);
        for f in &r.found {
            assert_ne!(f.verdict.feasibility, Tier::Infeasible);
            assert!(f.verdict.contacts.is_empty(), "{:?}", f.verdict.contacts);
            let focus = f.focus.as_ref().expect("aimed at VRUs");
            assert_eq!(focus.safety, Safety::NearMiss);
            let th = f.verdict.thresholds;
            let vru_pairs: Vec<_> = focus
                .pairs
                .iter()
                .filter(|p| th.is_near_miss(rec.track(p.other_track_id).unwrap().meta.class, p))
                .collect();
            assert!(!vru_pairs.is_empty());
            for p in &focus.pairs {
                assert!(rec.track(p.other_track_id).unwrap().meta.class.is_vru());
            }
            // On the road as often as the unedited reconstruction, and it re-checks the same.
            let again = pita::check::check(&f.ego, &others, &Default::default()).unwrap();
            assert_eq!(again, f.verdict);
            assert!(mask.count_off(&f.ego.xy) <= 350);
        }
        // The best case in every format with its VRUs: commonroad-io and the Drivability
        // Checker (pedestrians as circles), ASAM's OpenSCENARIO checker (Pedestrian entities,
        // bicycles as vehicles).
        let f = &r.found[0];
        let s = pita::scenario::Scenario::build(
            &rec,
            &f.ego,
            f.time_shift,
            f.verdict.clone(),
            pita::scenario::Provenance {
                tool: "test".into(),
                model: pita::model::DEFAULT_MODEL.into(),
                variant: "pita-phy".into(),
                latent: f.latent.clone(),
                sliders: Some(f.sliders.clone()),
                seed: Some(1),
                method: "mine near-miss".into(),
                output: pita::projection::OutputKind::Projected,
                projection: f.ego.projection,
                intent: None,
            },
        );
        assert!(
            s.others.iter().any(|o| o.class == Class::Pedestrian)
                || s.others.iter().any(|o| o.class == Class::Bicycle)
        );
        let dir = tempfile::tempdir().unwrap();
        let xml = MapCatalog::default().xml(rec.meta.location_id).unwrap();
        let ctx = pita::export::Context {
            recording: &rec,
            map_xml: &xml,
            force: false,
        };
        let cr = dir.path().join("case.cr.xml");
        let xosc = dir.path().join("case.xosc");
        pita::export::write(pita::export::Format::CommonRoad, &cr, &s, &ctx).unwrap();
        pita::export::write(pita::export::Format::OpenScenario, &xosc, &s, &ctx).unwrap();
        common::commonroad::check(&s, &[&cr, &pita::export::replay_path(&cr)]);
        common::openscenario::check(&[&xosc]);
    }
}
