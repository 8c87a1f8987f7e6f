//! Latent editing and scenario export on the bundled sample and model: sliders, time
//! shift, scenario JSON round trip, and every exporter read back by an independent reader
//! (xmllint against the official XSDs, the rounD reader and a pandas reader written like the
//! dataset's own tools).
//!
//! xmllint and python3 + pandas are needed; where they are missing the checks that use them
//! say so and pass, unless `PITA_REQUIRE_TOOLS=1` (set by `.ci/run`, which installs them).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use pita::check::{self, CheckOptions};
use pita::dataset::{round, Class, Recording};
use pita::edit::{self, Edit};
use pita::export::{self, Format};
use pita::model::infer::Model;
use pita::scenario::Scenario;

mod common {
    pub mod commonroad;
    pub mod opendrive;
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
        .expect("bundled model")
    })
}

fn recording() -> &'static Recording {
    static R: OnceLock<Recording> = OnceLock::new();
    R.get_or_init(|| round::read_recording(&Path::new(ROOT).join("assets/sample"), 0).unwrap())
}

/// A car of the sample's recording 0 that drives through without a long stop (27 s, with
/// pedestrians and cyclists around it). The longest, track 22, stands 16 s waiting for a
/// pedestrian: the bundled model decodes its stop-and-go poorly, and a moved variant of it
/// is refused as not projectable.
fn track_id() -> u32 {
    let id = 15;
    let t = recording().track(id).unwrap();
    assert!(t.meta.class.is_vehicle() && t.frames.len() >= 600);
    id
}

fn require_tools() -> bool {
    std::env::var("PITA_REQUIRE_TOOLS").is_ok_and(|v| v == "1")
}

fn tool_available(cmd: &str, arg: &str) -> bool {
    let ok = Command::new(cmd)
        .arg(arg)
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            !require_tools(),
            "{cmd} is required (PITA_REQUIRE_TOOLS=1) but not runnable"
        );
        eprintln!("SKIPPED: {cmd} is not installed");
    }
    ok
}

fn xmllint(file: &Path, xsd: &str) {
    if !tool_available("xmllint", "--version") {
        return;
    }
    let schema = Path::new(ROOT).join("tests/schemas").join(xsd);
    let out = Command::new("xmllint")
        .arg("--noout")
        .arg("--schema")
        .arg(&schema)
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{} does not validate against {xsd}:\n{}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[derive(Debug)]
struct Generated {
    edit: Edit,
    scenario: Scenario,
    /// The decoder's positions the exported (projected) ego was fitted to.
    raw: Vec<[f64; 2]>,
}

fn generate(offsets: &[(usize, f64)], time_shift: i64) -> Result<Generated, edit::EditError> {
    let m = model();
    let rec = recording();
    let mut e = Edit::new(m, pita::model::DEFAULT_MODEL, rec, track_id(), None, 8)?;
    let space = edit::space(m, pita::model::DEFAULT_MODEL)?;
    for &(k, d) in offsets {
        let v = e.sliders.values[k] + d;
        e.sliders.set(k, v).unwrap();
    }
    e.time_shift = time_shift;
    let others = check::others(rec, Some(e.track_id));
    let g = e.generate(
        m,
        space,
        rec,
        &others,
        &CheckOptions::default(),
        &pita::projection::Output::default(),
    )?;
    let scenario = e.scenario(m, pita::model::DEFAULT_MODEL, space, rec, &g);
    let raw = g.ego.raw_xy.clone().expect("projected by default");
    Ok(Generated {
        edit: e,
        scenario,
        raw,
    })
}

#[test]
fn sliders_start_at_the_encoding_and_move_the_trajectory() {
    let m = model();
    let space = m.latent.as_ref().expect("bundled models ship latent.json");
    assert_eq!(space.dim, m.config().latent);
    assert!(space.k() >= 8);
    let base = generate(&[], 0).unwrap();
    // Unmoved sliders decode exactly the model's reconstruction of the window; the
    // exported ego is its projection, within the reported displacement of it.
    let rec = m.decode(&base.edit.encoded).unwrap();
    let pose = base.edit.window.pose;
    let shown = base.scenario.provenance.projection.unwrap();
    for ((r, p), s) in base.raw.iter().zip(&rec.xy).zip(&base.scenario.ego.states) {
        let q = pose.denormalize(*p);
        assert!((r[0] - q[0]).abs() < 1e-9 && (r[1] - q[1]).abs() < 1e-9);
        assert!((s.x - r[0]).hypot(s.y - r[1]) <= shown.displacement_max + 1e-9);
    }
    // Two σ along the first component moves the trajectory by metres, not millimetres.
    let moved = generate(&[(0, 2.0)], 0).unwrap();
    let max_shift = base
        .scenario
        .ego
        .states
        .iter()
        .zip(&moved.scenario.ego.states)
        .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
        .fold(0.0, f64::max);
    assert!(
        max_shift > 1.0,
        "2σ on component 1 moved the ego by only {max_shift} m"
    );
    assert_ne!(base.scenario.verdict, moved.scenario.verdict);
    // The time shift moves the frames and keeps the path.
    let later = generate(&[], 25).unwrap();
    assert_eq!(later.scenario.window.first, base.scenario.window.first + 25);
    assert_eq!(later.scenario.ego.source, base.scenario.ego.source);
    assert_eq!(
        later.scenario.ego.states[0].x,
        base.scenario.ego.states[0].x
    );
    let err = generate(&[], 1_000_000).unwrap_err().to_string();
    assert!(err.contains("outside the recording"), "{err}");
}

#[test]
fn scenario_json_round_trips_and_rejects_bad_files() {
    let g = generate(&[(1, -1.5)], -10).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.json");
    g.scenario.write_json(&p).unwrap();
    let back = Scenario::read_json(&p).unwrap();
    // serde_json parses decimal floats to within one unit in the last place (its exact
    // `float_roundtrip` mode would rebuild the burn stack), so numbers compare to 1e-15.
    same_json(
        &serde_json::to_value(&back).unwrap(),
        &serde_json::to_value(&g.scenario).unwrap(),
        "scenario",
    );
    assert!(back
        .others
        .iter()
        .all(|o| o.track_id != g.scenario.ego.track_id));
    assert!(!back.others.is_empty());

    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("\"format\": \"pita-scenario/2\""));
    assert!(text.contains("\"output\": \"projected\""));
    // A file of the first version (no projection fields, tag /1) still reads: its ego is
    // the decoder's raw output.
    let v1: serde_json::Value = {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["format"] = "pita-scenario/1".into();
        let prov = v["provenance"].as_object_mut().unwrap();
        prov.remove("output");
        prov.remove("projection");
        let verdict = v["verdict"].as_object_mut().unwrap();
        verdict.remove("consistency");
        verdict.remove("projection");
        verdict.insert("max_residual".into(), 0.5.into());
        v
    };
    std::fs::write(&p, serde_json::to_vec(&v1).unwrap()).unwrap();
    let old = Scenario::read_json(&p).unwrap();
    assert_eq!(old.provenance.output, pita::projection::OutputKind::Raw);
    assert!(old.provenance.projection.is_none() && old.verdict.consistency.is_none());
    std::fs::write(&p, text.replace("pita-scenario/2", "pita-scenario/9")).unwrap();
    let e = Scenario::read_json(&p).unwrap_err().to_string();
    assert!(e.contains("s.json") && e.contains("pita-scenario/9"), "{e}");
    std::fs::write(&p, &text[..text.len() / 2]).unwrap();
    let e = Scenario::read_json(&p).unwrap_err().to_string();
    assert!(e.contains("s.json") && e.contains("line"), "{e}");
}

#[test]
fn a_scenario_checked_again_is_the_same_scenario() {
    // `Scenario::rechecked` (what `pita export` writes) rebuilds the scenario from its own
    // ego and the recording: in memory, exactly the scenario that was generated.
    let g = generate(&[(0, 1.0)], 5).unwrap();
    let rec = recording();
    let p = Path::new("s.json");
    let again = g
        .scenario
        .rechecked(rec, &CheckOptions::default(), p)
        .unwrap();
    assert_eq!(again, g.scenario);
    // Another recording, or an ego past the recording's end, is refused by name.
    let mut other = g.scenario.clone();
    other.recording.num_frames += 1;
    let e = other
        .rechecked(rec, &CheckOptions::default(), p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.json") && e.contains("frames"), "{e}");
    let mut late = g.scenario.clone();
    let n = rec.num_frames();
    let len = late.window.len() as u32;
    late.window = pita::scenario::FrameSpan {
        first: n - len / 2,
        last: n - len / 2 + len - 1,
    };
    let e = late
        .rechecked(rec, &CheckOptions::default(), p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("run past the recording"), "{e}");
}

/// Equal JSON trees, numbers to a relative 1e-15.
fn same_json(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-15 * x.abs().max(y.abs()),
                "{at}: {x} vs {y}"
            );
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}: lengths");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                same_json(p, q, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{at}: keys"
            );
            for (k, p) in x {
                same_json(p, &y[k], &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

fn write(
    format: Format,
    path: &Path,
    s: &Scenario,
    force: bool,
) -> Result<PathBuf, pita::export::ExportError> {
    let xml = pita::map::MapCatalog::default()
        .xml(s.recording.location_id)
        .unwrap();
    let ctx = export::Context {
        recording: recording(),
        map_xml: &xml,
        force,
    };
    export::write(format, path, s, &ctx)
}

#[test]
fn commonroad_export_validates_and_reads_back() {
    let g = generate(&[(0, 1.0)], 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.cr.xml");
    let replay = export::replay_path(&p);
    assert_eq!(replay, dir.path().join("s.replay.cr.xml"));
    write(Format::CommonRoad, &p, &g.scenario, false).unwrap();
    // Road users entering after step 0 start at their entry step (the layout of
    // commonroad-io and the dataset converters, outside the 2020a XSD): where the window
    // has none, the planner's file validates.
    if export::commonroad::fits_2020a(&g.scenario) {
        xmllint(&p, "CommonRoad_2020a.xsd");
    }
    let mut present = g.scenario.clone();
    let first = present.window.first;
    present
        .others
        .retain(|o| o.states.len() >= 2 && o.states[0].frame == first);
    assert!(export::commonroad::fits_2020a(&present));
    let pp = dir.path().join("present.cr.xml");
    write(Format::CommonRoad, &pp, &present, false).unwrap();
    xmllint(&pp, "CommonRoad_2020a.xsd");

    let text = std::fs::read_to_string(&p).unwrap();
    // The lanelet network reads back with the map parser: the location's lanelets, unchanged.
    let back = pita::map::parse_lanelet_xml(&text, "s.cr.xml").unwrap();
    let map = pita::map::MapCatalog::default().load(0).unwrap();
    assert_eq!(back.lanelets.len(), map.lanelets.len());
    // The planner's file: one obstacle per other road user, the ego only as the planning
    // problem (a planner must not meet itself at t = 0).
    let ego_id = format!(
        "<dynamicObstacle id=\"{}\">",
        100_000 + g.scenario.ego.track_id
    );
    assert_eq!(
        text.matches("<dynamicObstacle ").count(),
        g.scenario.others.len()
    );
    assert!(!text.contains(&ego_id));
    assert_eq!(text.matches("<planningProblem ").count(), 1);
    assert!(text.contains("timeStepSize=\"0.04\""));
    // The replay beside it holds the ego's every generated step: initial state + 349
    // trajectory states.
    let rt = std::fs::read_to_string(&replay).unwrap();
    assert_eq!(
        rt.matches("<dynamicObstacle ").count(),
        g.scenario.others.len() + 1
    );
    let start = rt.find(&ego_id).expect("ego obstacle in the replay");
    let end = start + rt[start..].find("</dynamicObstacle>").unwrap();
    assert_eq!(
        rt[start..end].matches("<state>").count(),
        g.scenario.window.len() - 1
    );
    let e = &g.scenario.ego.states[100];
    assert!(rt[start..end].contains(&format!("<x>{:.4}</x>", e.x)));

    // No overwrite without force; with force, whole new files and no temporary left.
    let err = write(Format::CommonRoad, &p, &g.scenario, false).unwrap_err();
    assert!(matches!(err, pita::export::ExportError::Exists(_)), "{err}");
    write(Format::CommonRoad, &p, &g.scenario, true).unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);

    // commonroad-io reads both files; every obstacle exists exactly at pita's frames with
    // pita's pose, and the Drivability Checker sees pita's contacts.
    common::commonroad::check(&g.scenario, &[&p, &replay]);
}

#[test]
fn openscenario_export_validates_and_reads_back() {
    let g = generate(&[(2, 1.0)], 5).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.xosc");
    write(Format::OpenScenario, &p, &g.scenario, false).unwrap();
    xmllint(&p, "OpenSCENARIO_1_2.xsd");
    // The roads beside it, named by the .xosc as its road network (a relative path).
    let roads = dir.path().join("s.xodr");
    assert!(roads.is_file());
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(
        text.contains("<RoadNetwork>\n    <LogicFile filepath=\"s.xodr\"/>"),
        "{}",
        &text[..2000]
    );
    // Refused as a whole when the .xodr exists, unless forced.
    let err = write(Format::OpenScenario, &p, &g.scenario, false).unwrap_err();
    assert!(err.to_string().contains("s.xosc: exists"), "{err}");
    std::fs::remove_file(&p).unwrap();
    let err = write(Format::OpenScenario, &p, &g.scenario, false).unwrap_err();
    assert!(err.to_string().contains("s.xodr: exists"), "{err}");
    assert!(!p.exists());
    write(Format::OpenScenario, &p, &g.scenario, true).unwrap();
    common::opendrive::check(&[common::opendrive::Xodr {
        file: roads,
        map: None,
        tracks: None,
    }]);
    // ASAM's own checker: schema, entity references, data types; the scenario has
    // pedestrians (Pedestrian entities) and cyclists (vehicles of category bicycle).
    assert!(g
        .scenario
        .others
        .iter()
        .any(|o| o.class == Class::Pedestrian));
    assert!(g.scenario.others.iter().any(|o| o.class == Class::Bicycle));
    common::openscenario::check(&[&p]);

    // Read back with quick-xml: the ego's polyline has one timed vertex per frame.
    let text = std::fs::read_to_string(&p).unwrap();
    let mut reader = quick_xml::Reader::from_str(&text);
    let (mut in_ego, mut times, mut xs) = (false, Vec::new(), Vec::new());
    let mut objects = 0;
    loop {
        match reader.read_event().unwrap() {
            quick_xml::events::Event::Eof => break,
            quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e) => {
                let attr = |k: &str| {
                    e.try_get_attribute(k)
                        .unwrap()
                        .map(|a| a.unescape_value().unwrap().into_owned())
                };
                match e.name().as_ref() {
                    b"ScenarioObject" => objects += 1,
                    b"Trajectory" => in_ego = attr("name").as_deref() == Some("ego_path"),
                    b"Vertex" if in_ego => {
                        times.push(attr("time").unwrap().parse::<f64>().unwrap())
                    }
                    b"WorldPosition" if in_ego && times.len() > xs.len() => {
                        xs.push(attr("x").unwrap().parse::<f64>().unwrap())
                    }
                    _ => {}
                }
            }
            quick_xml::events::Event::End(e) if e.name().as_ref() == b"Trajectory" => {
                in_ego = false
            }
            _ => {}
        }
    }
    let users = g
        .scenario
        .others
        .iter()
        .filter(|o| o.states.len() >= 2)
        .count();
    assert_eq!(objects, users + 1);
    assert_eq!(times.len(), g.scenario.window.len());
    assert!((times[1] - 0.04).abs() < 1e-9 && (times[349] - 349.0 * 0.04).abs() < 1e-6);
    for (x, s) in xs.iter().zip(&g.scenario.ego.states) {
        assert!((x - s.x).abs() < 1e-4);
    }
}

/// Every figure of the verdict can be recomputed from what the scenario writes: its ego
/// and the other road users as written (clipped to the window) give the same distance and
/// PET for every pair (PET is judged within the window, `CriticalityOptions::pet_window`).
#[test]
fn distance_and_pet_recompute_from_the_written_road_users() {
    let g = generate(&[(1, 0.8)], -6).unwrap();
    let s = &g.scenario;
    let written: Vec<check::Actor> = s
        .others
        .iter()
        .filter(|o| !o.states.is_empty())
        .map(|o| {
            let poses = o.states.iter().map(|p| [p.x, p.y, p.theta]).collect();
            check::Actor::new(
                o.track_id,
                o.class,
                o.length,
                o.width,
                o.states[0].frame,
                poses,
            )
        })
        .collect();
    let again = check::check(&s.ego_trajectory(), &written, &CheckOptions::default()).unwrap();
    assert_eq!(again.pairs.len(), s.verdict.pairs.len());
    let mut pets = 0;
    for (a, b) in again.pairs.iter().zip(&s.verdict.pairs) {
        assert_eq!(a.other_track_id, b.other_track_id);
        assert_eq!(
            a.min_distance, b.min_distance,
            "distance to {}",
            a.other_track_id
        );
        assert_eq!(a.pet, b.pet, "PET with {}", a.other_track_id);
        pets += usize::from(b.pet.is_some());
    }
    assert!(pets >= 3, "only {pets} pairs with a PET");
    assert_eq!(again.min_pet, s.verdict.min_pet);
}

/// The OpenDRIVE of every bundled site: ASAM's checker (every check of 1.7, 0 errors, 0
/// warnings) and pyxodr's read-back against the lanelet map and the sample's vehicles.
#[test]
fn opendrive_of_every_site_passes_asams_checker_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for site in pita::map::SITES {
        let rec = round::read_recording(&Path::new(ROOT).join("assets/sample"), site.location_id)
            .unwrap();
        assert_eq!(rec.meta.location_id, site.location_id);
        let map = pita::map::builtin(site.map_name).unwrap();
        let geo = export::opendrive::GeoReference::of(&rec.meta);
        let x = export::opendrive::to_xodr(&map, Some(&geo), "2026-12-20");
        assert!(x.contains("<geoReference><![CDATA[+proj=tmerc "));
        // Every lanelet has its road, named after it.
        for l in &map.lanelets {
            assert!(
                x.contains(&format!("name=\"lanelet {}\"", l.id)),
                "{}",
                l.id
            );
        }
        let file = dir.path().join(format!("{}.xodr", site.map_name));
        std::fs::write(&file, x).unwrap();
        files.push(common::opendrive::Xodr {
            file,
            map: Some(Path::new(ROOT).join(format!("assets/maps/{}.xml", site.map_name))),
            tracks: Some(
                Path::new(ROOT).join(format!("assets/sample/{:02}_tracks.csv", site.location_id)),
            ),
        });
    }
    let out = common::opendrive::check(&files);
    if !out.is_empty() {
        assert_eq!(out.matches("0 ERROR, 0 WARNING").count(), 3, "{out}");
        assert_eq!(out.matches("-> OK").count(), 6, "{out}");
    }
}

#[test]
fn round_export_reads_back_consistently() {
    let g = generate(&[(0, -1.0), (3, 0.5)], 12).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("aug");
    let s = &g.scenario;
    pita::export::round::write(&out, recording(), s, 42, false).unwrap();
    let csv = dir.path().join("ego.csv");
    write(Format::Csv, &csv, s, false).unwrap();

    let back = round::read_recording(&out, 42).unwrap();
    let src = recording();
    assert_eq!(back.tracks.len(), src.tracks.len());
    let ego = back.track(s.ego.track_id).unwrap();
    assert_eq!(ego.meta.initial_frame, s.window.first);
    assert_eq!(ego.meta.num_frames as usize, s.window.len());
    for (i, e) in s.ego.states.iter().enumerate() {
        assert!((ego.frames.x[i] - e.x).abs() < 1e-6 && (ego.frames.y[i] - e.y).abs() < 1e-6);
    }
    // Velocity columns are the central differences of the written positions.
    let vx = pita::kbm::gradient(&ego.frames.x, pita::kbm::DT);
    for (a, b) in vx.iter().zip(&ego.frames.x_velocity) {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
    }
    // Every other track is as it was.
    for t in src
        .tracks
        .iter()
        .filter(|t| t.meta.track_id != s.ego.track_id)
    {
        let b = back.track(t.meta.track_id).unwrap();
        assert_eq!(b.frames.frame, t.frames.frame);
        assert!(b
            .frames
            .x
            .iter()
            .zip(&t.frames.x)
            .all(|(a, c)| (a - c).abs() < 1e-6));
    }
    // Existing files are not overwritten without force.
    let err = pita::export::round::write(&out, recording(), s, 42, false).unwrap_err();
    assert!(matches!(err, pita::export::ExportError::Exists(_)), "{err}");

    // The dataset's own way of reading it (pandas, grouped by trackId).
    let py = Command::new("python3")
        .args(["-c", "import pandas, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !py {
        assert!(
            !require_tools(),
            "python3 with pandas is required (PITA_REQUIRE_TOOLS=1)"
        );
        eprintln!("SKIPPED: python3 with pandas and numpy is not installed");
        return;
    }
    let o = Command::new("python3")
        .arg(Path::new(ROOT).join("tests/reference/round_tools.py"))
        .arg(&out)
        .arg("42")
        .arg(s.ego.track_id.to_string())
        .arg(&csv)
        .output()
        .unwrap();
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).trim() == "ok",
        "round_tools.py: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}
