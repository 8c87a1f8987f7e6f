//! The real app driven headlessly with egui_kittest: select a vehicle, move a slider (the
//! variant and its verdict change), undo with Ctrl+Z, redo with Ctrl+Shift+Z, export (the
//! files validate), and a snapshot of the window.

#![cfg(feature = "gui")]

use std::path::Path;

use egui::accesskit::Role;
use egui::{Key, Modifiers};
use egui_kittest::kittest::Queryable as _;
use egui_kittest::Harness;
use pita::app::{AppArgs, StudioApp};
use pita::files::Files;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn harness() -> Harness<'static, StudioApp> {
    harness_on(Path::new(ROOT).join("assets/sample"))
}

fn harness_on(data: std::path::PathBuf) -> Harness<'static, StudioApp> {
    harness_with(data, "pita-phy")
}

/// The app on `data` with `model`, `select` opened at start, in a window of `size`, its
/// background loading finished.
fn harness_sized(
    data: std::path::PathBuf,
    model: &str,
    select: Option<(u32, Option<u32>)>,
    size: egui::Vec2,
) -> Harness<'static, StudioApp> {
    let args = AppArgs {
        data: Files::dir(data),
        models: Files::dir(Path::new(ROOT).join("models")),
        catalog: Default::default(),
        default_model: model.into(),
        restore: false,
        select,
    };
    let mut h = Harness::builder()
        .with_size(size)
        .build_eframe(move |cc| StudioApp::new(cc, args));
    h.state_mut().finish_jobs();
    h
}

fn harness_with(data: std::path::PathBuf, model: &str) -> Harness<'static, StudioApp> {
    let mut h = harness_sized(data, model, None, egui::vec2(1500.0, 1300.0));
    // The component sliders are folded by default; these tests move them.
    h.state_mut().view.show_components = true;
    h.run_steps(3);
    h
}

/// The window's snapshot `name` (rendering needs a wgpu adapter: llvmpipe/lavapipe on CI;
/// PITA_SKIP_SNAPSHOT skips it). The status bar's timings (a few dozen pixels) differ from
/// run to run, hence the tolerance.
fn snapshot(h: &mut Harness<'_, StudioApp>, name: &str) {
    if std::env::var("PITA_SKIP_SNAPSHOT").is_ok() {
        eprintln!("SKIPPED: PITA_SKIP_SNAPSHOT set");
        return;
    }
    let opts = egui_kittest::SnapshotOptions::new().max_failed_pixels(600);
    h.snapshot_options(name, &opts);
}

fn ego_xy(h: &Harness<'_, StudioApp>) -> Vec<[f64; 2]> {
    h.state()
        .studio
        .as_ref()
        .unwrap()
        .generated
        .as_ref()
        .unwrap()
        .ego
        .xy
        .clone()
}

fn set_slider(h: &mut Harness<'_, StudioApp>, label: &str, value: f64) {
    h.get_by_role_and_label(Role::Slider, label)
        .set_value_accesskit(value);
    h.run_steps(3);
}

#[test]
fn select_edit_undo_redo_export() {
    let mut h = harness();
    assert!(
        h.state().studio.as_ref().unwrap().scene.is_some(),
        "{}",
        h.state().status
    );
    h.get_by_label_contains("track 14 ·").click();
    h.run_steps(3);
    let st = h.state().studio.as_ref().unwrap();
    assert_eq!(st.track, Some(14), "{}", h.state().status);
    let before = ego_xy(&h);
    let verdict_before = st.generated.as_ref().unwrap().verdict.clone();

    set_slider(&mut h, "PC 1", 3.5);
    let after = ego_xy(&h);
    assert_ne!(after, before, "moving PC 1 did not change the variant");
    let verdict_after = h
        .state()
        .studio
        .as_ref()
        .unwrap()
        .generated
        .as_ref()
        .unwrap()
        .verdict
        .clone();
    assert_ne!(verdict_after, verdict_before);
    assert!(h.state().last_edit_ms.is_some());

    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(2);
    assert!(ego_xy(&h) == before, "undo did not restore the variant");
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run_steps(2);
    assert!(ego_xy(&h) == after, "redo did not re-apply the edit");

    let dir = tempfile::tempdir().unwrap();
    h.state_mut().view.export_dir = dir.path().display().to_string();
    h.get_by_role_and_label(Role::Button, "Export").click();
    h.run_steps(2);
    assert!(
        h.state().status.starts_with("wrote"),
        "{}",
        h.state().status
    );
    for f in ["scenario.json", "scenario.cr.xml", "scenario.xosc"] {
        assert!(
            dir.path().join(f).is_file(),
            "{f} not written: {}",
            h.state().status
        );
    }
    let s = pita::scenario::Scenario::read_json(&dir.path().join("scenario.json")).unwrap();
    assert_eq!(s.ego.track_id, 14);
    // A second export refuses to overwrite and says so in the status bar.
    h.get_by_role_and_label(Role::Button, "Export").click();
    h.run_steps(2);
    assert!(h.state().status.contains("exists"), "{}", h.state().status);
}

#[test]
fn window_snapshot() {
    let mut h = harness();
    h.get_by_label_contains("track 14 ·").click();
    h.run_steps(3);
    set_slider(&mut h, "PC 2", -2.0);
    snapshot(&mut h, "studio_window");
}

/// The app shows a reader's error (file, line, field) in its status bar, as the CLI prints it.
#[test]
fn reader_errors_show_in_the_status_bar() {
    let mut h = harness_on(Path::new(ROOT).join("tests/bad-inputs/round/nan"));
    h.run_steps(2);
    let status = h.state().status.clone();
    assert!(h.state().status_is_error, "{status}");
    for part in ["00_tracks.csv", "line 5", "xCenter"] {
        assert!(status.contains(part), "status {status:?} lacks {part:?}");
    }
    h.get_by_label_contains("line 5");
}

/// The Intent panel: the speed control commands the variant's mean speed (met on what is
/// written); a drag of the path (as the scene view sends it) lands on its target; the
/// panel and the scene with the drag's target ring are snapshotted.
#[test]
fn intent_panel_commands_and_a_drag() {
    let mut h = harness_with(Path::new(ROOT).join("assets/sample"), "pita-smooth");
    h.get_by_label_contains("track 14 ·").click();
    h.run_steps(3);
    let speed0 = h
        .state()
        .studio
        .as_ref()
        .unwrap()
        .attributes()
        .unwrap()
        .speed;
    h.get_by_role_and_label(Role::Slider, "speed (m/s)")
        .set_value_accesskit(speed0 + 1.0);
    h.run_steps(3);
    let st = h.state().studio.as_ref().unwrap();
    let speed1 = st.attributes().unwrap().speed;
    assert!(
        (speed1 - speed0 - 1.0).abs() < 0.2,
        "asked {:.2}, written {speed1:.2}: {} {:?} dragging {}",
        speed0 + 1.0,
        h.state().status,
        st.generated.as_ref().unwrap().achieved,
        st.is_dragging_path()
    );
    assert!(st.generated.as_ref().unwrap().achieved[0].met);
    // Ctrl+Z takes the command back.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(2);
    assert!(h.state().studio.as_ref().unwrap().goals().is_empty());
    // A drag 8 s into the window, 1.5 m sideways, released.
    {
        let st = h.state_mut().studio.as_mut().unwrap();
        let g = st.generated.as_ref().unwrap();
        let (first, p) = (g.ego.first_frame, g.ego.xy[200]);
        st.drag_point(first + 200, [p[0] + 1.5, p[1]]).unwrap();
        st.release_drag().unwrap();
        let a = &st.generated.as_ref().unwrap().achieved;
        assert!(a[0].met, "{a:?}");
    }
    h.run_steps(3);
    snapshot(&mut h, "studio_intent");
}

/// The arrival control dragged with the pointer keeps the range it had when the drag
/// began, although every tick makes a new variant whose earliest arrival (the range's
/// lower end when the drag began) differs; released, it follows the variant again.
#[test]
fn a_dragged_attribute_control_keeps_its_range() {
    let mut h = harness_with(Path::new(ROOT).join("assets/sample"), "pita-smooth");
    h.get_by_label_contains("track 14 ·").click();
    h.run_steps(3);
    const ARRIVAL: usize = 2;
    let earliest = |h: &Harness<'_, StudioApp>| {
        let st = h.state().studio.as_ref().unwrap();
        st.earliest_arrival().unwrap()
    };
    let earliest0 = earliest(&h);
    let rail = h.get_by_role_and_label(Role::Slider, "arrival (s)").rect();
    let y = rail.center().y;
    h.drag_at(egui::pos2(rail.min.x + 0.6 * rail.width(), y));
    h.run_steps(2);
    let mut ranges = Vec::new();
    for f in [0.5, 0.35, 0.2, 0.05] {
        h.hover_at(egui::pos2(rail.min.x + f * rail.width(), y));
        h.run_steps(2);
        ranges.push(h.state().view.intent_ranges[ARRIVAL]);
    }
    let first = ranges[0].expect("a range kept while the control is dragged");
    assert!(ranges.iter().all(|r| *r == Some(first)), "{ranges:?}");
    // Its lower end was the earliest arrival, which has moved since: a range computed
    // from the variant now would start elsewhere.
    assert!((first.0 - earliest0).abs() < 1e-9, "{first:?}, {earliest0}");
    let earliest1 = earliest(&h);
    assert!(
        (earliest1 - earliest0).abs() > 1e-3,
        "the variant's earliest arrival did not change: {earliest0:.3} s"
    );
    h.drop_at(egui::pos2(rail.min.x + 0.05 * rail.width(), y));
    h.run_steps(3);
    assert_eq!(h.state().view.intent_ranges[ARRIVAL], None);
}

/// The Find panel: pick the road user in the scene's list, press Find, candidates appear
/// while the UI keeps drawing; clicking one loads it (its verdict is the listed one) as one
/// undo step; a second search cancelled stops promptly. Frame times of the UI while the
/// search runs, and the cancel's latency, are printed (docs/benchmarks.md).
#[test]
fn find_panel_searches_lists_and_loads_a_candidate() {
    let mut h = harness_with(Path::new(ROOT).join("assets/sample"), "pita-smooth");
    h.get_by_label_contains("track 14 ·").click();
    h.run_steps(3);
    h.state_mut().view.find.other = Some(56);
    h.run_steps(2);
    h.get_by_role_and_label(Role::Button, "Find").click();
    // A fixed number of frames (the snapshot's layout must not depend on how long the
    // search took), as long as the search runs.
    let t0 = std::time::Instant::now();
    let mut frames = Vec::new();
    for _ in 0..400 {
        let f0 = std::time::Instant::now();
        h.step();
        if h.state().view.find.is_running() {
            frames.push(f0.elapsed().as_secs_f64() * 1e3);
        }
        if t0.elapsed().as_secs() > 120 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let f = &h.state().view.find;
    assert!(!f.is_running(), "the search did not finish in 120 s");
    assert!(!f.candidates.is_empty(), "{:?} {:?}", f.progress, f.error);
    frames.sort_by(f64::total_cmp);
    eprintln!(
        "UI frames while searching: {} frames, median {:.1} ms, p99 {:.1} ms, max {:.1} ms; search {:.2} s",
        frames.len(),
        frames[frames.len() / 2],
        frames[(frames.len() * 99 / 100).min(frames.len() - 1)],
        frames[frames.len() - 1],
        f.elapsed
    );
    let listed = f.candidates[0].clone();
    h.get_by_label_contains("1. collides").click();
    h.run_steps(3);
    let st = h.state().studio.as_ref().unwrap();
    assert_eq!(st.generated.as_ref().unwrap().verdict, listed.verdict);
    assert!(
        h.state().status.contains("loaded candidate 1"),
        "{}",
        h.state().status
    );
    // The snapshot: fixed figures where the clocks show.
    h.state_mut().view.find.elapsed = 0.0;
    h.state_mut().last_edit_ms = None;
    h.run_steps(2);
    snapshot(&mut h, "studio_find");
    // Undo goes back to the unedited variant.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run_steps(2);
    assert_ne!(
        h.state()
            .studio
            .as_ref()
            .unwrap()
            .generated
            .as_ref()
            .unwrap()
            .verdict,
        listed.verdict
    );
    // A long search, cancelled.
    h.state_mut().view.find.seconds = 60.0;
    h.state_mut().view.find.kind = 2;
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Find").click();
    h.run_steps(1);
    std::thread::sleep(std::time::Duration::from_millis(500));
    h.run_steps(1);
    h.get_by_role_and_label(Role::Button, "Cancel").click();
    let t1 = std::time::Instant::now();
    while h.state().view.find.is_running() && t1.elapsed().as_secs() < 30 {
        h.step();
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let f = &h.state().view.find;
    assert!(!f.is_running());
    eprintln!(
        "cancel: the worker stopped {:.0} ms after Cancel",
        f.cancel_latency.unwrap() * 1e3
    );
}

/// The check panel of an infeasible, colliding variant (sample track 14, PC 1 at +3.7 σ,
/// moved in time until it collides) at 1280 px: each limit row's label, value, limit and
/// frame link side by side, no two cells over each other; one vocabulary ("recorded:
/// feasible, safe").
#[test]
fn check_panel_rows_do_not_overlap_at_1280_px() {
    let mut h = harness_sized(
        Path::new(ROOT).join("assets/sample"),
        "pita-smooth",
        Some((0, Some(14))),
        egui::vec2(1280.0, 1000.0),
    );
    h.run_steps(3);
    {
        let st = h.state_mut().studio.as_mut().unwrap();
        st.set_slider(0, 3.7, false).unwrap();
        let mut found = false;
        for shift in (0..=75).flat_map(|s| [s, -s]) {
            if st.set_time_shift(shift, false).is_err() {
                continue;
            }
            let v = &st.generated.as_ref().unwrap().verdict;
            if v.feasibility == pita::check::kinematics::Tier::Infeasible
                && v.safety == pita::check::Safety::Collides
            {
                found = true;
                break;
            }
        }
        assert!(found, "no shift makes PC 1 = +3.7 σ collide");
    }
    h.run_steps(3);
    let (rows, recorded) = {
        let st = h.state().studio.as_ref().unwrap();
        let v = &st.generated.as_ref().unwrap().verdict;
        let rows: Vec<[String; 4]> = v
            .violations
            .iter()
            .map(|s| {
                [
                    s.quantity.label().to_string(),
                    format!("{:.3}", s.worst),
                    format!("limit {}", s.limit),
                    format!("frame {}", v.first_frame + s.worst_step as u32),
                ]
            })
            .collect();
        let o = st.original.as_ref().unwrap();
        (rows, format!("recorded: {}, {}", o.feasibility, o.safety))
    };
    assert!(!rows.is_empty());
    h.get_by_label(&recorded);
    assert!(recorded == recorded.to_lowercase(), "{recorded}");
    let mut rects: Vec<(String, egui::Rect)> = Vec::new();
    for row in &rows {
        for text in row {
            for n in h.query_all_by_label(text) {
                let r = n.rect();
                // The check panel is the right-hand one.
                if r.min.x > 1280.0 * 0.6 && !rects.iter().any(|(t, q)| t == text && *q == r) {
                    rects.push((text.clone(), r));
                }
            }
        }
    }
    assert!(rects.len() >= 4 * rows.len().min(1), "{rects:?}");
    for (i, (ta, a)) in rects.iter().enumerate() {
        for (tb, b) in &rects[i + 1..] {
            let overlap = a.intersect(*b);
            assert!(
                ta == tb || overlap.width() <= 0.5 || overlap.height() <= 0.5,
                "{ta:?} at {a:?} overlaps {tb:?} at {b:?}"
            );
        }
    }
    snapshot(&mut h, "studio_check_infeasible");
}
