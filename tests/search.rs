//! The pair search on the bundled sample and product model: every listed candidate meets
//! its target against the chosen road user (one that also touches someone else says whom,
//! and is ranked after the clean ones), is checked exactly
//! as the edit that loads it, and the list repeats for a seed; cancel, time-slicing and
//! refusals; the Studio's load as one undo step; `pita search` on the command line.

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use pita::edit::{self, Edit};
use pita::files::Files;
use pita::model::infer::Model;
use pita::search::{Candidate, PairSearch, PairTarget, SearchError, SearchOptions, Zone};
use pita::studio::{Scene, Studio};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const MODEL: &str = pita::model::DEFAULT_MODEL;
/// Mining finds this ego hitting road user 56 of the sample's recording 0.
const EGO: u32 = 14;
const OTHER: u32 = 56;

fn sample() -> Files {
    Files::dir(Path::new(ROOT).join("assets/sample"))
}

fn model() -> Arc<Model> {
    static M: OnceLock<Arc<Model>> = OnceLock::new();
    M.get_or_init(|| Arc::new(Model::load(&Path::new(ROOT).join("models").join(MODEL)).unwrap()))
        .clone()
}

fn scene() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| Scene::load(&sample(), 0, &Default::default()).unwrap())
}

fn edit() -> Edit {
    Edit::new(&model(), MODEL, &scene().recording, EGO, None, 8).unwrap()
}

fn search(target: PairTarget, other: u32, codes: usize, seed: u64) -> PairSearch {
    search_for(target, other, codes, seed, 4)
}

/// [`search`] ending at `candidates` found (or its code budget).
fn search_for(
    target: PairTarget,
    other: u32,
    codes: usize,
    seed: u64,
    candidates: usize,
) -> PairSearch {
    let opts = SearchOptions {
        target,
        seed,
        candidates,
        // The code budget decides, not the machine's speed.
        seconds: 1e6,
        max_codes: Some(codes),
        ..SearchOptions::default()
    };
    let p = scene().search_problem(&edit(), model(), MODEL, other);
    PairSearch::new(p, opts).unwrap()
}

fn run(s: &mut PairSearch) -> Vec<Candidate> {
    s.run(&AtomicBool::new(false), &mut |_, _| {}).unwrap();
    s.candidates().to_vec()
}

/// The candidate as the edit that loads it: decoded, placed, projected and checked again.
fn as_edit(c: &Candidate) -> edit::Generated {
    let m = model();
    let space = edit::space(&m, MODEL).unwrap();
    let mut e = edit();
    e.sliders.values.clone_from(&c.slider_values);
    e.extra.clone_from(&c.extra);
    e.time_shift = c.time_shift;
    let opts = SearchOptions::default();
    e.generate(
        &m,
        space,
        &scene().recording,
        &scene().actors,
        &opts.check,
        &opts.output,
    )
    .unwrap()
}

#[test]
fn collisions_with_the_chosen_one_checked_as_the_edit_that_loads_them() {
    let mut s = search(PairTarget::Collision { zone: None }, OTHER, 700, 1);
    let found = run(&mut s);
    assert!(
        !found.is_empty(),
        "no collision with {OTHER}: {:?}",
        s.progress()
    );
    for (i, c) in found.iter().enumerate() {
        let v = &c.verdict;
        assert!(
            v.contacts.iter().any(|k| k.other_track_id == OTHER),
            "candidate {i} does not touch {OTHER}: {:?}",
            v.contacts
        );
        // A third road user touched is named, and only then.
        let mut third: Vec<u32> = v
            .contacts
            .iter()
            .map(|k| k.other_track_id)
            .filter(|&id| id != OTHER)
            .collect();
        third.sort_unstable();
        third.dedup();
        assert_eq!(c.also_touches, third, "candidate {i}");
        assert_ne!(v.feasibility, pita::check::kinematics::Tier::Infeasible);
        assert!(v.projection.unwrap().displacement_rmse <= pita::mine::MAX_DISPLACEMENT);
        assert!(c.figures.contact.is_some());
        // The verdict listed is the one the loaded edit gets (and so the one it exports).
        let g = as_edit(c);
        assert_eq!(g.verdict, c.verdict, "candidate {i}");
        assert_eq!(g.ego, c.ego, "candidate {i}");
    }
    // Ranked clean first, then by edit size; distinct events.
    for w in found.windows(2) {
        assert!(w[0].rank_key() <= w[1].rank_key());
    }
    for (i, a) in found.iter().enumerate() {
        for b in &found[i + 1..] {
            let apart = (a.event_frame as i64 - b.event_frame as i64).abs() >= 12;
            assert!(
                apart || a.figures.zone != b.figures.zone,
                "{} and {} are one event",
                a.event_frame,
                b.event_frame
            );
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_list() {
    let key = |cs: &[Candidate]| -> Vec<(Vec<f64>, i64, u32)> {
        cs.iter()
            .map(|c| (c.delta.clone(), c.time_shift, c.event_frame))
            .collect()
    };
    let t = PairTarget::Collision {
        zone: Some(Zone::Front),
    };
    let a = run(&mut search(t, OTHER, 400, 7));
    let b = run(&mut search(t, OTHER, 400, 7));
    assert!(!a.is_empty());
    assert_eq!(key(&a), key(&b));
    for c in &a {
        assert_eq!(c.figures.zone, Some(Zone::Front));
    }
}

#[test]
fn near_misses_and_ttc_land_on_the_asked_value() {
    let mut s = search(PairTarget::NearMiss { distance: 0.8 }, OTHER, 700, 1);
    let found = run(&mut s);
    assert!(!found.is_empty(), "{:?}", s.progress());
    for c in &found {
        assert!(c.verdict.contacts.is_empty(), "{:?}", c.verdict.contacts);
        assert!(
            (c.figures.distance - 0.8).abs() <= 0.2,
            "closest {:.3} m",
            c.figures.distance
        );
    }
    let mut s = search(PairTarget::Ttc { seconds: 1.0 }, OTHER, 700, 1);
    let found = run(&mut s);
    assert!(!found.is_empty(), "{:?}", s.progress());
    for c in &found {
        assert!(c.verdict.contacts.is_empty());
        let ttc = c.figures.ttc.unwrap();
        assert!((ttc - 1.0).abs() <= 0.1, "TTC {ttc:.3} s");
    }
}

#[test]
fn steps_are_bounded_and_a_cancel_stops_the_run() {
    // Only the code budget or the cancel can end it (4 candidates are found within 300 ms
    // on a fast machine).
    let mut s = search_for(
        PairTarget::Collision { zone: None },
        OTHER,
        100_000,
        3,
        usize::MAX,
    );
    // Time-sliced: progress moves with every step.
    let mut codes = 0;
    for _ in 0..5 {
        s.step().unwrap();
        let p = s.progress();
        assert!(p.codes > codes, "{p:?}");
        codes = p.codes;
    }
    // From another thread: a cancel ends `run` after the step in flight.
    let cancel = Arc::new(AtomicBool::new(false));
    let stop = cancel.clone();
    let worker = std::thread::spawn(move || {
        s.run(&stop, &mut |_, _| {}).unwrap();
        s
    });
    std::thread::sleep(std::time::Duration::from_millis(300));
    cancel.store(true, Ordering::Relaxed);
    let s = worker.join().unwrap();
    assert!(!s.is_done(), "the budget cannot be spent in 300 ms");
    assert!(s.progress().codes < 100_000, "{:?}", s.progress());
}

#[test]
fn refuses_itself_a_missing_road_user_and_a_bad_target() {
    let p = scene().search_problem(&edit(), model(), MODEL, EGO);
    let e = PairSearch::new(p, SearchOptions::default()).err().unwrap();
    assert!(matches!(e, SearchError::SelfTarget(EGO)), "{e}");
    let p = scene().search_problem(&edit(), model(), MODEL, 9999);
    let e = PairSearch::new(p, SearchOptions::default()).err().unwrap();
    assert!(e.to_string().contains("no road user 9999"), "{e}");
    assert!("near-miss".parse::<PairTarget>().is_err());
}

#[test]
fn the_studio_loads_a_candidate_as_one_undo_step() {
    let mut st = Studio::new(sample(), Files::dir(Path::new(ROOT).join("models"))).unwrap();
    st.select_model(MODEL).unwrap();
    st.open_recording(0).unwrap();
    st.select_track(EGO).unwrap();
    let before = st.generated.as_ref().unwrap().verdict.clone();
    let mut s = st
        .pair_search(
            OTHER,
            SearchOptions {
                candidates: 1,
                seconds: 1e6,
                max_codes: Some(700),
                ..SearchOptions::default()
            },
        )
        .unwrap();
    s.run(&AtomicBool::new(false), &mut |_, _| {}).unwrap();
    let c = s.candidates()[0].clone();
    st.load_candidate(s.problem(), &c).unwrap();
    let g = st.generated.as_ref().unwrap();
    assert_eq!(g.verdict, c.verdict);
    assert_eq!(g.ego.xy, c.ego.xy);
    st.undo().unwrap();
    assert_eq!(st.generated.as_ref().unwrap().verdict, before);
    // Another vehicle's edit refuses it.
    st.select_track(1).unwrap();
    assert!(st.load_candidate(s.problem(), &c).is_err());
}

#[test]
fn pita_search_writes_a_case_per_candidate_and_a_manifest() {
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_pita"))
        .args(["search", "--data"])
        .arg(Path::new(ROOT).join("assets/sample"))
        .args(["--recording", "0", "--track", "14", "--against", "56"])
        .args([
            "--target",
            "collision",
            "--candidates",
            "2",
            "--max-codes",
            "700",
        ])
        .args([
            "--seconds",
            "1000",
            "--format",
            "json,openscenario",
            "--out",
        ])
        .arg(out.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("candidate after"), "{stdout}");
    assert!(stdout.contains("first after"), "{stdout}");
    let m = pita::mine::Manifest::read(out.path()).unwrap();
    assert!(!m.entries.is_empty());
    assert!(m.search.as_deref().unwrap().contains("against 56"));
    for e in &m.entries {
        assert_eq!(e.other_track_id, Some(56));
        assert_eq!(e.contacts, vec![56]);
        assert!(out.path().join(&e.dir).join("scenario.json").is_file());
        assert!(out.path().join(&e.dir).join("scenario.xosc").is_file());
    }
    // A bad target names the choices.
    let o = Command::new(env!("CARGO_BIN_EXE_pita"))
        .args(["search", "--data", "x", "--recording", "0", "--track", "1"])
        .args(["--against", "2", "--target", "crash", "--out", "y"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("near-miss:METRES"));
}
