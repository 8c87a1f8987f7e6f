//! Edits by intent on the bundled product model and sample: attribute commands, drags of a
//! path point, pins and exits, solved by the goal solver, then projected and checked as
//! every variant; what is asked is measured on what is written.

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

use pita::attributes::{self, Attribute, Roundabout};
use pita::check::limits::Limits;
use pita::check::{self, CheckOptions};
use pita::dataset::{round, Recording};
use pita::edit::{self, Edit, Generated};
use pita::goal::{self, Goal};
use pita::map::MapCatalog;
use pita::model::infer::Model;
use pita::projection::Output;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const TRACK: u32 = 14;

fn recording() -> &'static Recording {
    static R: OnceLock<Recording> = OnceLock::new();
    R.get_or_init(|| round::read_recording(&Path::new(ROOT).join("assets/sample"), 0).unwrap())
}

fn road() -> &'static Roundabout {
    static R: OnceLock<Roundabout> = OnceLock::new();
    R.get_or_init(|| {
        let map = MapCatalog::default()
            .load(recording().meta.location_id)
            .unwrap();
        Roundabout::new(&map)
    })
}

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

fn edit() -> Edit {
    Edit::new(model(), "pita-smooth", recording(), TRACK, None, 8).unwrap()
}

fn generate(e: &Edit) -> Generated {
    generate_track(e, TRACK)
}

fn solve(e: &mut Edit, goals: &[Goal]) -> goal::Solution {
    let m = model();
    let space = edit::space(m, "pita-smooth").unwrap();
    e.solve(
        m,
        space,
        road(),
        &Limits::default(),
        goals,
        goal::Settings::default(),
    )
    .unwrap()
}

fn rms(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let n = a.len().max(1) as f64;
    (a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum::<f64>()
        / n)
        .sqrt()
}

#[test]
fn the_bundled_model_ships_its_attribute_directions() {
    let d = model()
        .directions
        .as_ref()
        .expect("models/pita-smooth/attributes.json");
    let space = model().latent.as_ref().unwrap();
    assert_eq!(d.components, space.k());
    for a in attributes::CONTINUOUS {
        let f = d.get(a).unwrap_or_else(|| panic!("{a} fitted"));
        assert!(f.sigma > 0.0 && f.windows > 1000, "{a}: {f:?}");
        assert_eq!(
            f.linear,
            f.probe.r2_cv >= pita::model::directions::LINEAR_R2
        );
    }
    // Mean speed is what the first components mostly are: its probe is a line.
    assert!(d.get(Attribute::Speed).unwrap().linear);
}

#[test]
fn a_speed_command_is_met_on_the_written_variant_and_holds_the_rest() {
    let base = edit();
    let g0 = generate(&base);
    let own = attributes::measure(road(), &g0.ego.xy);
    for dv in [-1.0, 1.5] {
        let mut e = base.clone();
        let target = own.speed + dv;
        let sol = solve(
            &mut e,
            &[Goal::Attribute {
                attribute: Attribute::Speed,
                value: target,
            }],
        );
        assert!(sol.cost < sol.initial_cost, "{sol:?}");
        let g = generate(&e);
        let got = attributes::measure(road(), &g.ego.xy);
        assert!(
            (got.speed - target).abs() < 0.15,
            "asked {target:.3} m/s, written {:.3}",
            got.speed
        );
        let a = &g.achieved[0];
        assert_eq!(
            a.value,
            Some(got.speed),
            "achieved is measured on what is written"
        );
        assert!(g.verdict.feasibility != pita::check::kinematics::Tier::Infeasible);
        // The scenario records the command and what was achieved.
        let space = edit::space(model(), "pita-smooth").unwrap();
        let s = e.scenario(model(), "pita-smooth", space, recording(), &g);
        let intent = s
            .provenance
            .intent
            .as_ref()
            .expect("intent in the provenance");
        assert_eq!(intent.goals, g.achieved);
        assert_eq!(intent.delta.len(), space.k());
    }
}

/// RMS distance (m) of `xy`'s every 5th point from the polyline `path`, over the points
/// whose foot lies before its end (a faster car drives on past it).
fn off_path(xy: &[[f64; 2]], path: &[[f64; 2]]) -> f64 {
    let p = pita::geometry::Path::from_samples(pita::geometry::resample(path, 0.5).unwrap());
    let d: Vec<f64> = xy
        .iter()
        .step_by(5)
        .map(|q| p.project(*q, 0.0, f64::INFINITY))
        .filter(|f| f.s < p.length() - 0.5)
        .map(|f| f.lateral * f.lateral)
        .collect();
    (d.iter().sum::<f64>() / d.len().max(1) as f64).sqrt()
}

#[test]
fn a_speed_command_retimes_the_same_path() {
    let base = edit();
    let g0 = generate(&base);
    let own = attributes::measure(road(), &g0.ego.xy);
    let m = model();
    let space = edit::space(m, "pita-smooth").unwrap();
    for dv in [-1.5, 1.5] {
        let goals = [Goal::Attribute {
            attribute: Attribute::Speed,
            value: own.speed + dv,
        }];
        let mut kept = base.clone();
        solve(&mut kept, &goals);
        let mut free = base.clone();
        let settings = goal::Settings {
            path_rms: 0.0,
            ..goal::Settings::default()
        };
        free.solve(m, space, road(), &Limits::default(), &goals, settings)
            .unwrap();
        let (gk, gf) = (generate(&kept), generate(&free));
        assert!(gk.achieved[0].met, "{dv:+} m/s: {:?}", gk.achieved[0]);
        let (dk, df) = (
            off_path(&gk.ego.xy, &g0.ego.xy),
            off_path(&gf.ego.xy, &g0.ego.xy),
        );
        eprintln!("{dv:+} m/s: off the path {dk:.3} m kept, {df:.3} m free");
        // Within its lane: a 1.8 m wide car in a 3.5–4 m lane has ≈ 0.9 m either side.
        assert!(
            dk <= 0.5,
            "{dv:+} m/s: {dk:.3} m RMS off the path driven before"
        );
        assert!(dk < df, "{dv:+} m/s: kept {dk:.3} m, free {df:.3} m");
    }
}

#[test]
fn a_braking_command_is_met_on_what_is_written_not_on_the_raw_decode() {
    // Peak braking is where the raw decode and what is written part most: the raw
    // decode's sub-decimetre wiggles carry 1 s-averaged accelerations the projection
    // takes out. The solver measures on the projection, so the command holds there.
    let base = edit();
    let own = attributes::measure(road(), &generate(&base).ego.xy);
    let sigma = model()
        .directions
        .as_ref()
        .unwrap()
        .get(Attribute::Decel)
        .unwrap()
        .sigma;
    let target = own.decel + sigma;
    let goals = [Goal::Attribute {
        attribute: Attribute::Decel,
        value: target,
    }];
    let mut e = base.clone();
    let sol = solve(&mut e, &goals);
    let g = generate(&e);
    let written = attributes::measure(road(), &g.ego.xy).decel;
    assert!(
        (written - target).abs() <= goal::MET_SIGMA * sigma,
        "asked {target:.3} m/s², written {written:.3} ({sol:?})"
    );
    assert_eq!(
        sol.achieved[0].value,
        Some(written),
        "the solver saw what is written"
    );
    // Solved on the raw decode alone (no correction), the same command is met there and
    // missed in what is written: the correction is what meets it.
    let mut raw = base.clone();
    let settings = goal::Settings {
        corrections: 0,
        ..goal::Settings::default()
    };
    let space = edit::space(model(), "pita-smooth").unwrap();
    raw.solve(model(), space, road(), &Limits::default(), &goals, settings)
        .unwrap();
    let missed = attributes::measure(road(), &generate(&raw).ego.xy).decel;
    assert!(
        (missed - target).abs() > (written - target).abs(),
        "uncorrected {missed:.3} m/s², corrected {written:.3}, asked {target:.3}"
    );
}

#[test]
fn commands_outside_what_an_attribute_can_be_are_refused() {
    let m = model();
    let space = edit::space(m, "pita-smooth").unwrap();
    for (attribute, value, says) in [
        (Attribute::Decel, -0.5, "decel is a magnitude"),
        (Attribute::Speed, -1.0, "speed is a magnitude"),
        (
            Attribute::Arrival,
            20.0,
            "within the window, 0.00..=13.96 s",
        ),
        // Beyond what the car can reach: in the entry before its class's limits allow, its
        // centre off the ring's lanes.
        (Attribute::Arrival, 0.05, "s at the earliest"),
        (Attribute::Offset, 6.0, "puts its centre off them"),
    ] {
        let err = edit()
            .solve(
                m,
                space,
                road(),
                &Limits::default(),
                &[Goal::Attribute { attribute, value }],
                goal::Settings::default(),
            )
            .unwrap_err()
            .to_string();
        assert!(err.contains(says), "{err}");
    }
}

/// The reach refusal uses the check's limits, not the defaults: a user whose `--limits`
/// file caps a car at 8 m/s has an arrival refused that the default limits let through.
#[test]
fn the_reach_refusal_follows_the_checks_limits() {
    let m = model();
    let space = edit::space(m, "pita-smooth").unwrap();
    let defaults = Limits::default();
    let mut slow = defaults.clone();
    let car = slow.profiles.get_mut("car").unwrap();
    car.speed.infeasible = 8.0;
    car.speed.aggressive = 6.0;
    let xy = generate(&edit()).ego.xy;
    let earliest = |l: &Limits| {
        goal::earliest_arrival(road(), &xy, l.profile(pita::dataset::Class::Car).unwrap())
            .unwrap()
            .0
    };
    let (fast, capped) = (earliest(&defaults), earliest(&slow));
    assert!(
        capped > fast + 1.0,
        "capped {capped:.2} s, default {fast:.2} s"
    );
    let value = 0.5 * (fast + capped);
    let ask = [Goal::Attribute {
        attribute: Attribute::Arrival,
        value,
    }];
    let err = edit()
        .solve(m, space, road(), &slow, &ask, goal::Settings::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("at the earliest"), "{err}");
    edit()
        .solve(m, space, road(), &defaults, &ask, goal::Settings::default())
        .unwrap();
}

/// The sample vehicle before and after its point at window frame `j` is dragged `along`
/// and `left` of its heading (m), and the target.
fn drag(j: usize, along: f64, left: f64) -> (Generated, Generated, [f64; 2]) {
    let base = edit();
    let g0 = generate(&base);
    let h = g0.ego.headings()[j];
    let p = g0.ego.xy[j];
    let at = [
        p[0] + along * h.cos() - left * h.sin(),
        p[1] + along * h.sin() + left * h.cos(),
    ];
    let frame = (g0.ego.first_frame as i64 + j as i64) as u32;
    let mut e = base.clone();
    solve(&mut e, &[Goal::Through { frame, at }]);
    let g = generate(&e);
    (g0, g, at)
}

/// Frames of an `n`-frame window more than 3 s from frame `j`.
fn outside(n: usize, j: usize) -> Vec<usize> {
    (0..n)
        .filter(|k| (*k as i64 - j as i64).abs() > 75)
        .collect()
}

#[test]
fn a_drag_moves_the_point_and_keeps_the_rest() {
    // Frame 6 s into the window, 2 m to the left of the path.
    let j = 150usize;
    let (g0, g, at) = drag(j, 0.0, 2.0);
    let base = edit();
    let (h, p) = (g0.ego.headings()[j], g0.ego.xy[j]);
    let frame = (g0.ego.first_frame as i64 + j as i64) as u32;
    let q = g.ego.xy[j];
    let miss = (q[0] - at[0]).hypot(q[1] - at[1]);
    assert!(miss < 0.5, "written {miss:.3} m from the target");
    assert!(g.achieved[0].met && (g.achieved[0].residual.unwrap() - miss).abs() < 1e-12);
    let outside = outside(g.ego.xy.len(), j);
    let a: Vec<_> = outside.iter().map(|&k| g.ego.xy[k]).collect();
    let b: Vec<_> = outside.iter().map(|&k| g0.ego.xy[k]).collect();
    let moved = rms(&a, &b);
    assert!(moved < 0.3, "outside ±3 s the path moved {moved:.3} m RMS");
    let head = rms(&g.ego.xy[..25], &g0.ego.xy[..25]);
    assert!(head < 0.1, "the first second moved {head:.3} m RMS");

    // A target 60 m off cannot be met: reported, not hidden.
    let far = [p[0] - 60.0 * h.sin(), p[1] + 60.0 * h.cos()];
    let mut e = base.clone();
    solve(&mut e, &[Goal::Through { frame, at: far }]);
    let g = generate(&e);
    assert!(!g.achieved[0].met && g.achieved[0].residual.unwrap() > 5.0);
    // A frame outside the window is refused with the window's frames named.
    let mut e = base.clone();
    let space = edit::space(model(), "pita-smooth").unwrap();
    let err = e
        .solve(
            model(),
            space,
            road(),
            &Limits::default(),
            &[Goal::Through { frame: 1, at }],
            goal::Settings::default(),
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("frame 1 is outside"), "{err}");
}

#[test]
fn a_drag_along_the_path_retimes_the_rest_on_the_same_path() {
    // Frame 7 s into the window, 5 m back along the path: be there later.
    let j = 175usize;
    let (g0, g, at) = drag(j, -5.0, 0.0);
    let q = g.ego.xy[j];
    let miss = (q[0] - at[0]).hypot(q[1] - at[1]);
    assert!(miss < 0.5, "written {miss:.3} m from the target");
    let outside = outside(g.ego.xy.len(), j);
    let off = (outside
        .iter()
        .map(|&k| pita::geometry::distance_to_polyline(g.ego.xy[k], &g0.ego.xy).powi(2))
        .sum::<f64>()
        / outside.len() as f64)
        .sqrt();
    let (a, b): (Vec<_>, Vec<_>) = outside.iter().map(|&k| (g.ego.xy[k], g0.ego.xy[k])).unzip();
    let moved = rms(&a, &b);
    assert!(
        off < 0.3,
        "outside ±3 s the car left the path by {off:.3} m RMS"
    );
    // Retimed, not reshaped: along the path the rest moved by far more than off it
    // (kept where it was instead, it moves 0.65 m RMS, 0.25 m of it off the path).
    assert!(
        moved > 3.0 * off,
        "moved {moved:.3} m RMS, {off:.3} m off the path"
    );
    let head = rms(&g.ego.xy[..25], &g0.ego.xy[..25]);
    assert!(head < 0.1, "the first second moved {head:.3} m RMS");
}

#[test]
fn a_drag_that_turns_along_the_path_previews_what_it_converges_to() {
    // The first mouse move nudges the point across the path, the next ones carry it 5 m
    // back along it. Each move shows the variant from the drag's start that the release
    // converges from: linearised for a retiming, exactly as a drag along from the first
    // move, not for the reshaping its first move looked like.
    let mut a = studio();
    let g0 = a.generated.as_ref().unwrap().ego.clone();
    let j = 175usize;
    let frame = g0.first_frame + j as u32;
    let h = g0.headings()[j];
    let p = g0.xy[j];
    let along = [p[0] - 5.0 * h.cos(), p[1] - 5.0 * h.sin()];
    let nudge = [p[0] - 0.3 * h.sin(), p[1] + 0.3 * h.cos()];
    a.drag_point(frame, along).unwrap();
    let direct = a.generated.as_ref().unwrap().ego.xy.clone();
    let mut b = studio();
    b.drag_point(frame, nudge).unwrap();
    b.drag_point(frame, along).unwrap();
    let turned = b.generated.as_ref().unwrap().ego.xy.clone();
    assert_eq!(turned, direct);
    // One undo step for the whole drag, as for any other.
    b.release_drag().unwrap();
    b.undo().unwrap();
    assert_eq!(b.generated.as_ref().unwrap().ego.xy, g0.xy);
}

#[test]
fn a_pin_holds_while_a_nearby_point_is_dragged() {
    let base = edit();
    let g0 = generate(&base);
    let first = g0.ego.first_frame as i64;
    let (jp, jd) = (140usize, 200usize);
    let pin = Goal::Pin {
        frame: (first + jp as i64) as u32,
        at: g0.ego.xy[jp],
    };
    let h = g0.ego.headings()[jd];
    let p = g0.ego.xy[jd];
    let drag = Goal::Through {
        frame: (first + jd as i64) as u32,
        at: [p[0] + 1.5 * h.sin(), p[1] - 1.5 * h.cos()],
    };
    let mut e = base.clone();
    solve(&mut e, &[pin, drag]);
    let g = generate(&e);
    assert!(g.achieved.iter().all(|a| a.met), "{:?}", g.achieved);
    let held = g.achieved[0].residual.unwrap();
    assert!(held < 0.25, "the pin moved {held:.3} m");
}

/// An arrival control dragged past what the car can reach: each tick's linearised step
/// stays inside the solver's wall (before, the linear model stepped 60 σ out, into codes
/// that decode a car spinning off the road), and the release, refused, takes the whole
/// drag back. The control's lower end is the earliest arrival the solver refuses below.
#[test]
fn an_attribute_drag_beyond_reach_stays_in_the_wall_and_is_taken_back() {
    let mut s = studio();
    let space = edit::space(model(), "pita-smooth").unwrap();
    let coords = |s: &pita::studio::Studio| {
        let e = s.edit.as_ref().unwrap();
        space.coords(&e.latent(space), space.k())
    };
    let before = coords(&s);
    let edge = before
        .iter()
        .fold(goal::Settings::default().range, |m, c| m.max(c.abs()));
    let earliest = s.earliest_arrival().unwrap();
    let own = s.attributes().unwrap().arrival.unwrap();
    s.dragging = true;
    let mut v = own;
    while v > earliest - 0.2 {
        s.set_attribute(Attribute::Arrival, v, true).unwrap();
        let worst = coords(&s).iter().fold(0.0f64, |m, c| m.max(c.abs()));
        assert!(
            worst <= edge + 1e-9,
            "a tick at {v:.2} s stepped to {worst:.1} σ"
        );
        v -= 0.5;
    }
    s.set_attribute(Attribute::Arrival, earliest - 0.2, true)
        .unwrap();
    s.dragging = false;
    let err = s.settle().unwrap_err().to_string();
    assert!(
        err.contains(&format!("{earliest:.2} s at the earliest")),
        "{err}"
    );
    assert_eq!(coords(&s), before, "the refused drag is taken back");
    assert!(!s.can_undo() && s.goals().is_empty());
}

/// The editor on the bundled sample, recording 00, track [`TRACK`] selected with pita-smooth.
fn studio() -> pita::studio::Studio {
    let root = Path::new(ROOT);
    let mut s = pita::studio::Studio::new(
        pita::files::Files::dir(root.join("assets/sample")),
        pita::files::Files::dir(root.join("models")),
    )
    .unwrap();
    s.select_model("pita-smooth").unwrap();
    s.open_recording(0).unwrap();
    s.select_track(TRACK).unwrap();
    s
}

#[test]
fn the_studio_drags_pins_and_commands_as_undo_steps_and_restores_them() {
    let mut s = studio();
    let start = s.generated.as_ref().unwrap().ego.xy.clone();
    let first = s.generated.as_ref().unwrap().ego.first_frame;
    let own = s.attributes().unwrap();
    // The variant as encoded keeps to the road, as the recorded vehicle does.
    let on = s.off_road().unwrap();
    assert_eq!((on.frames, on.recorded), (0, 0), "{on:?}");
    // A speed command: one undo step, met on what is shown.
    s.set_attribute(Attribute::Speed, own.speed + 1.0, false)
        .unwrap();
    let now = s.attributes().unwrap();
    assert!((now.speed - own.speed - 1.0).abs() < 0.15, "{now:?}");
    s.undo().unwrap();
    assert_eq!(s.generated.as_ref().unwrap().ego.xy, start);
    assert!(s.goals().is_empty());
    // Pin at 4 s, drag the point at 8 s in three moves, release: one undo step.
    s.pin(first + 100).unwrap();
    let j = 200usize;
    let p = start[j];
    for k in 1..=3 {
        s.drag_point(first + j as u32, [p[0] + 0.5 * k as f64, p[1]])
            .unwrap();
        assert!(s.is_dragging_path());
    }
    let sol = s.release_drag().unwrap().expect("a converged solve");
    assert!(!s.is_dragging_path() && !s.is_unsettled());
    assert_eq!(
        s.off_road().unwrap().frames,
        0,
        "a 1.5 m drag stays on the road"
    );
    let g = s.generated.as_ref().unwrap();
    assert_eq!(g.achieved.len(), 2, "{:?}", g.achieved);
    assert!(g.achieved.iter().all(|a| a.met), "{:?} {sol:?}", g.achieved);
    let solved = g.ego.xy.clone();
    let session = s.session();
    s.undo().unwrap();
    assert_eq!(s.goals().len(), 1, "undo takes back the drag, not the pin");
    s.undo().unwrap();
    assert!(s.goals().is_empty());
    // The session restores goals and the solved code.
    s.restore(&session).unwrap();
    assert_eq!(s.goals().len(), 2);
    assert_eq!(s.generated.as_ref().unwrap().ego.xy, solved);
}

#[test]
fn a_drag_onto_the_verge_is_shown_off_the_road() {
    // The check's verdict is about the road users; the studio's off-road count is what
    // tells a designer the variant left the road. A drag asked onto the verge beside the
    // path at 4 s (on the approach: 6 m to its right is the pavement) must show up
    // there.
    let mut s = studio();
    let g = s.generated.as_ref().unwrap();
    let (first, xy) = (g.ego.first_frame, g.ego.xy.clone());
    let road = s.scene.as_ref().unwrap().road.clone();
    let j = 100usize;
    let (a, b) = (xy[j - 2], xy[j + 2]);
    let h = (b[1] - a[1]).atan2(b[0] - a[0]);
    let target = (2..=20)
        .map(|k| 0.5 * k as f64)
        .flat_map(|d| [d, -d])
        .map(|d| [xy[j][0] + d * h.sin(), xy[j][1] - d * h.cos()])
        .find(|p| road.off_road(*p) > 1.5);
    let target = target.expect("a verge within 10 m of the path");
    s.drag_point(first + j as u32, target).unwrap();
    s.release_drag().unwrap();
    let o = s.off_road().unwrap();
    assert!(o.frames > 0 && o.worst > 0.8, "{o:?}");
    assert_eq!(o.recorded, 0);
    // Among the frames counted is the dragged one, where the written variant went.
    let written = s.generated.as_ref().unwrap().ego.xy[j];
    assert!(road.off_road(written) > 0.5, "{written:?}");
    // 7 m across in 4 s is more than the code gives while keeping the rest: the miss is
    // reported, with its residual (1.01 m; 0.82 m before the drag's steps stopped at the
    // solver's wall; 0.59 m without the road term, whose frames
    // outside the drag's free span it keeps on the road).
    let g = s.generated.as_ref().unwrap();
    let miss = g.achieved[0].residual.unwrap();
    assert!(
        miss < 1.5 && g.achieved[0].met == (miss <= 0.5),
        "{:?}",
        g.achieved
    );
}

#[test]
fn may_leave_the_road_trades_the_road_for_the_command() {
    // Sample track 14 asked 4 m/s faster: kept to the road, the solver meets it with 11
    // frames over the verge; allowed to leave the road, it meets it with more (17). The
    // verdict's road report (the Check panel's row) tells the two apart, and the session
    // keeps the choice.
    use pita::attributes::Attribute;
    let mut s = studio();
    let own = s.attributes().unwrap().get(Attribute::Speed).unwrap();
    s.set_attribute(Attribute::Speed, own + 4.0, false).unwrap();
    let kept = s.off_road().unwrap();
    let met = |s: &pita::studio::Studio| s.generated.as_ref().unwrap().achieved[0].met;
    assert!(met(&s));
    let leaves = |s: &pita::studio::Studio| {
        let p = s.scenario().unwrap().provenance;
        p.intent.expect("intent recorded").may_leave_road
    };
    assert!(!leaves(&s));
    s.may_leave_road = true;
    s.solve_goals(s.goals().to_vec(), false).unwrap();
    let free = s.off_road().unwrap();
    assert!(met(&s));
    assert!(free.frames > kept.frames, "kept {kept:?}, free {free:?}");
    let v = s.generated.as_ref().unwrap().verdict.road.unwrap();
    assert_eq!((v.frames_off, v.worst.value), (free.frames, free.worst));
    assert!(s.session().may_leave_road);
    // The scenario says the solve was free to leave the road, and undo takes that back
    // with the edit.
    assert!(leaves(&s));
    s.undo().unwrap();
    assert!(!leaves(&s));
}

#[test]
fn the_latency_script_times_every_kind_of_intent_edit_and_undoes_each() {
    // `benches/intent.rs` and the browser's `?bench-intent` run this script: each round
    // must time what it says and leave the studio as it found it, or later rounds (and
    // the browser's figures) would time other edits.
    use pita::editing::latency::intent_latency;
    let mut s = studio();
    let start = s.generated.as_ref().unwrap().ego.xy.clone();
    let l = intent_latency(&mut s, 1).unwrap();
    let counts = |v: &[f64]| (v.len(), v.iter().all(|ms| ms.is_finite() && *ms > 0.0));
    assert_eq!(counts(&l.tick), (29, true));
    assert_eq!(counts(&l.first_tick), (1, true));
    assert_eq!(counts(&l.drag), (29, true));
    assert_eq!(counts(&l.first_drag), (1, true));
    assert_eq!(counts(&l.release), (2, true));
    assert_eq!(l.summary().len(), 5);
    assert!(s.goals().is_empty() && !s.is_dragging_path() && !s.is_unsettled());
    assert_eq!(s.generated.as_ref().unwrap().ego.xy, start);
}

#[test]
fn another_exit_is_reached_and_unreachable_ones_are_named() {
    let m = model();
    let space = edit::space(m, "pita-smooth").unwrap();
    // Track 18 enters from the north and leaves north within its window; the south-west
    // exit lies along the ring from there.
    let base = Edit::new(m, "pita-smooth", recording(), 18, None, 8).unwrap();
    let own = attributes::measure(road(), &generate_track(&base, 18).ego.xy);
    assert_ne!(own.exit.as_deref(), Some("south-west"), "{own:?}");
    let mut e = base.clone();
    let goals = [Goal::Exit {
        arm: "south-west".into(),
    }];
    solve(&mut e, &goals);
    let g = generate_track(&e, 18);
    let written = attributes::measure(road(), &g.ego.xy).exit;
    assert_eq!(g.achieved[0].exit, written, "achieved is what is written");
    assert_eq!(written.as_deref(), Some("south-west"), "{:?}", g.achieved);
    assert!(g.achieved[0].met);
    // On the road: the route's lanes, not a cut across the island or kerb; off it only
    // in one run to the window's end, driving on past where the map's lanes end.
    let map = MapCatalog::default()
        .load(recording().meta.location_id)
        .unwrap();
    let mask = pita::render::DrivableMask::standard(&map);
    let n = g.ego.xy.len();
    let off: Vec<usize> = (0..n).filter(|&k| !mask.contains(g.ego.xy[k])).collect();
    let past_the_map = off.first().is_none_or(|&k0| off.len() == n - k0);
    assert!(past_the_map, "frames {off:?} off the drivable area");
    // Track 14 enters late: the east exit is beyond what it drives in its window, and
    // the ring's lanelets do not lead back north: both refused, saying why.
    let mut e = edit();
    for (arm, says) in [("east", "beyond the"), ("north", "cannot be reached")] {
        let err = e
            .solve(
                m,
                space,
                road(),
                &Limits::default(),
                &[Goal::Exit { arm: arm.into() }],
                goal::Settings::default(),
            )
            .unwrap_err()
            .to_string();
        assert!(err.contains(arm) && err.contains(says), "{err}");
    }
}

/// [`generate`] for another track.
fn generate_track(e: &Edit, track: u32) -> Generated {
    let m = model();
    let space = edit::space(m, "pita-smooth").unwrap();
    let others = check::others(recording(), Some(track));
    let mut g = e
        .generate(
            m,
            space,
            recording(),
            &others,
            &CheckOptions::default(),
            &Output::default(),
        )
        .unwrap();
    e.measure_goals(m, road(), &mut g);
    g
}

/// `pita generate` on sample track 14 with `args`, writing `out`.
fn generate_cli(args: &[&str], out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pita"))
        .args(["generate", "--data"])
        .arg(Path::new(ROOT).join("assets/sample"))
        .args(["--recording", "0", "--track", "14"])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn generate_takes_intent_flags_and_records_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v.json");
    let o = generate_cli(&["--attribute-offset", "speed=1"], &out);
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("speed: asked") && text.contains(": met"),
        "{text}"
    );
    let s = pita::scenario::Scenario::read_json(&out).unwrap();
    let intent = s.provenance.intent.expect("intent recorded");
    assert!(matches!(
        intent.goals[0].goal,
        Goal::Attribute {
            attribute: Attribute::Speed,
            ..
        }
    ));
    assert!(!intent.may_leave_road);
    // Solved free to leave the road, the file says so.
    let free = dir.path().join("free.json");
    let o = generate_cli(
        &["--attribute-offset", "speed=1", "--may-leave-road"],
        &free,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = pita::scenario::Scenario::read_json(&free).unwrap();
    assert!(s.provenance.intent.expect("intent recorded").may_leave_road);
    // Bad flags are refused before anything is written, naming the flag.
    for (flag, value, says) in [
        ("--attribute", "sped=3", "unknown attribute"),
        ("--attribute", "speed=fast", "is not a number"),
        ("--attribute", "exit=nowhere", "no exit arm"),
        ("--through", "12:3", "expected FRAME:X,Y"),
        ("--pin", "1", "outside the variant's frames"),
    ] {
        let bad = dir.path().join("bad.json");
        let o = generate_cli(&[flag, value], &bad);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{flag} {value}");
        assert!(
            err.contains(says) && err.contains(flag),
            "{flag} {value}: {err}"
        );
        assert!(!bad.exists());
    }
}
