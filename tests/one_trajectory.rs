//! One trajectory: what is shown, checked and exported is one series, and the verdict is
//! about exactly that series.
//!
//! - Projected variants of every bundled model are exact KBM rollouts: re-integrating the
//!   scenario JSON's controls from its first state reproduces every exported position.
//! - For every model, raw and projected, the verdict agrees with what is recomputed from
//!   the written positions alone (no `feasible` where they need > 15 m/s² on more than 1 %
//!   of the steps; the speed state within 0.5 m/s of the positions' speed unless
//!   infeasible).
//! - Every export format, read back, holds the checked series to the file's precision.

use std::path::Path;
use std::sync::OnceLock;

use pita::check::kinematics::Tier;
use pita::check::{self, CheckOptions};
use pita::dataset::{round, Recording};
use pita::edit::{self, Edit, Generated};
use pita::export::{self, Format};
use pita::kbm::{self, Control, State, DT};
use pita::model::infer::Model;
use pita::projection::{Output, ProjectionSettings};
use pita::scenario::Scenario;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const MODELS: [&str; 5] = ["ae", "action", "pita-rec", "pita-phy", "pita-smooth"];

fn recording() -> &'static Recording {
    static R: OnceLock<Recording> = OnceLock::new();
    R.get_or_init(|| round::read_recording(&Path::new(ROOT).join("assets/sample"), 0).unwrap())
}

fn model(name: &str) -> Model {
    Model::load(&Path::new(ROOT).join("models").join(name)).expect("bundled model")
}

/// Variants of track 14: the reconstruction, two slider moves and a random draw.
fn variants(m: &Model, name: &str, output: &Output) -> Vec<(String, Edit, Generated)> {
    let rec = recording();
    let space = edit::space(m, name).unwrap().clone();
    let others = check::others(rec, Some(14));
    let base = Edit::new(m, name, rec, 14, None, 8).unwrap();
    let mut out = Vec::new();
    for (label, moves) in [
        ("reconstruction", vec![]),
        ("slider 1 +2σ", vec![(0, 2.0)]),
        ("sliders 2 −1.5σ, 3 +1σ", vec![(1, -1.5), (2, 1.0)]),
    ] {
        let mut e = base.clone();
        for (k, d) in moves {
            let v = e.sliders.values[k] + d;
            e.sliders.set(k, v).unwrap();
        }
        let g = e
            .generate(m, &space, rec, &others, &CheckOptions::default(), output)
            .unwrap_or_else(|err| panic!("{name} {label}: {err}"));
        out.push((label.to_string(), e, g));
    }
    // A random draw: the first of seeds 7, 8, 9 whose decode projects. A draw far from any
    // KBM path (pita-rec's draw 7: 2.8 m from its decode after 200 iterations) is refused
    // with an error naming the frame, never a silent fallback.
    for seed in 7..10 {
        let mut e = base.clone();
        e.sample(&space, seed);
        match e.generate(m, &space, rec, &others, &CheckOptions::default(), output) {
            Ok(g) => {
                out.push((format!("draw {seed}"), e, g));
                return out;
            }
            Err(err) => {
                let msg = err.to_string();
                assert!(
                    msg.contains("did not converge") && msg.contains("at frame"),
                    "{name} draw {seed}: {msg}"
                );
            }
        }
    }
    panic!("{name}: none of draws 7, 8, 9 projects");
}

#[test]
fn projected_variants_of_every_model_are_exact_rollouts() {
    let dir = tempfile::tempdir().unwrap();
    for name in MODELS {
        let m = model(name);
        let space = edit::space(&m, name).unwrap().clone();
        for (label, e, g) in variants(&m, name, &Output::default()) {
            let s = e.scenario(&m, name, &space, recording(), &g);
            let p = dir.path().join(format!("{name}.json"));
            s.write_json(&p).unwrap();
            let back = Scenario::read_json(&p).unwrap();
            let st = &back.ego.states;
            let s0 = State {
                x: st[0].x,
                y: st[0].y,
                theta: st[0].theta,
                v: st[0].v,
            };
            let u: Vec<Control> = st[..st.len() - 1]
                .iter()
                .map(|e| Control {
                    kappa: e.kappa,
                    a: e.a,
                })
                .collect();
            let again = kbm::rollout(s0, &u, DT);
            let worst = again
                .iter()
                .zip(st)
                .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
                .fold(0.0, f64::max);
            assert!(
                worst <= 1e-6,
                "{name} {label}: re-integration off by {worst} m"
            );
            let vmin = st.iter().map(|e| e.v).fold(f64::INFINITY, f64::min);
            assert!(
                vmin >= 0.0,
                "{name} {label}: v down to {vmin}: {:?}",
                g.verdict.projection
            );
            // The check saw an exact rollout: zero defect.
            let c = g
                .verdict
                .consistency
                .expect("projected series carry states");
            assert!(c.position.value < 1e-9, "{name} {label}: {c:?}");
            assert_eq!(c.tier, Tier::Feasible);
            // The displacement is reported in the verdict and the provenance.
            let pr = back
                .provenance
                .projection
                .expect("projection in provenance");
            let vp = g.verdict.projection.expect("projection in the verdict");
            assert!((pr.displacement_rmse - vp.displacement_rmse).abs() < 1e-12);
            assert_eq!(pr.displacement_max_frame, vp.displacement_max_frame);
            // With the settings it was solved with, read back from the file.
            assert_eq!(pr.settings, Some(ProjectionSettings::default()));
            assert!(pr.converged);
            assert_eq!(
                back.provenance.output,
                pita::projection::OutputKind::Projected
            );
            assert!(
                pr.displacement_rmse > 0.0 && pr.displacement_rmse < 1.0,
                "{name} {label}: {pr:?}"
            );
        }
    }
}

/// The three-point |a| of the written positions, per interior step (m/s²), and the speed
/// of the positions by central differences.
fn from_positions(xy: &[[f64; 2]]) -> (Vec<f64>, Vec<f64>) {
    let n = xy.len();
    let acc = (1..n - 1)
        .map(|k| {
            let ax = xy[k + 1][0] - 2.0 * xy[k][0] + xy[k - 1][0];
            let ay = xy[k + 1][1] - 2.0 * xy[k][1] + xy[k - 1][1];
            ax.hypot(ay) / (DT * DT)
        })
        .collect();
    let speed = (1..n - 1)
        .map(|k| (xy[k + 1][0] - xy[k - 1][0]).hypot(xy[k + 1][1] - xy[k - 1][1]) / (2.0 * DT))
        .collect();
    (acc, speed)
}

#[test]
fn verdicts_agree_with_the_written_positions_for_every_model_raw_and_projected() {
    let dir = tempfile::tempdir().unwrap();
    for name in MODELS {
        let m = model(name);
        let space = edit::space(&m, name).unwrap().clone();
        for output in [Output::default(), Output::Raw] {
            for (label, e, g) in variants(&m, name, &output) {
                let s = e.scenario(&m, name, &space, recording(), &g);
                let p = dir.path().join("ego.csv");
                std::fs::write(&p, export::ego_csv(&s)).unwrap();
                // Read the positions and speeds back from the file alone.
                let text = std::fs::read_to_string(&p).unwrap();
                let rows: Vec<Vec<f64>> = text
                    .lines()
                    .skip(1)
                    .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
                    .collect();
                let xy: Vec<[f64; 2]> = rows.iter().map(|r| [r[2], r[3]]).collect();
                let (acc, speed) = from_positions(&xy);
                let hard = acc.iter().filter(|a| **a > 15.0).count();
                let v = g.verdict.feasibility;
                let what = format!("{name} {:?} {label}", output.kind());
                if hard * 100 > acc.len() {
                    assert_ne!(
                        v,
                        Tier::Feasible,
                        "{what}: {hard} steps need > 15 m/s², verdict feasible"
                    );
                }
                if v != Tier::Infeasible {
                    let off = speed
                        .iter()
                        .zip(&rows[1..])
                        .map(|(s, r)| (s - r[5]).abs())
                        .fold(0.0, f64::max);
                    assert!(
                        off <= 0.5,
                        "{what}: verdict {v:?} but the speed state is {off:.2} m/s off the \
                         positions' speed"
                    );
                }
                if name.starts_with("pita") && matches!(output, Output::Raw) {
                    // The raw PITA decode's states disagree with its positions, and the
                    // verdict says so.
                    let c = g.verdict.consistency.expect("PITA decodes carry states");
                    assert_eq!(c.tier, Tier::Infeasible, "{what}: {c:?}");
                }
                if matches!(output, Output::Projected(_)) {
                    // A projected series is consistent by construction (its kinematics
                    // may still be beyond the limits: they are judged as they are).
                    let c = g.verdict.consistency.unwrap();
                    assert_eq!(c.tier, Tier::Feasible, "{what}: {c:?}");
                }
            }
        }
    }
}

#[test]
fn every_format_holds_the_checked_series() {
    let name = "pita-phy";
    let m = model(name);
    let space = edit::space(&m, name).unwrap().clone();
    let (_, e, g) = variants(&m, name, &Output::default()).remove(1);
    let rec = recording();
    let s = e.scenario(&m, name, &space, rec, &g);
    let checked: Vec<[f64; 3]> = g
        .ego
        .xy
        .iter()
        .zip(g.ego.headings())
        .map(|(p, h)| [p[0], p[1], h])
        .collect();
    let same_angle = |a: f64, b: f64, tol: f64, what: &str| {
        let d = pita::geometry::wrap_pi(a - b).abs();
        assert!(d <= tol, "{what}: heading {a} vs {b}");
    };
    let dir = tempfile::tempdir().unwrap();
    let xml = pita::map::MapCatalog::default()
        .xml(s.recording.location_id)
        .unwrap();
    let ctx = export::Context {
        recording: rec,
        map_xml: &xml,
        force: false,
    };

    // JSON: full precision.
    let p = dir.path().join("s.json");
    export::write(Format::Json, &p, &s, &ctx).unwrap();
    let back = Scenario::read_json(&p).unwrap();
    for (b, c) in back.ego.states.iter().zip(&checked) {
        assert!((b.x - c[0]).abs() < 1e-12 && (b.y - c[1]).abs() < 1e-12);
        same_angle(b.theta, c[2], 1e-12, "json");
    }
    // The states written are the states checked.
    let (st, ctl) = g.ego.states_controls.as_ref().unwrap();
    for ((b, s), u) in back.ego.states.iter().zip(st).zip(ctl) {
        assert!((b.v - s.v).abs() < 1e-12 && (b.kappa - u.kappa).abs() < 1e-12);
        assert!((b.a - u.a).abs() < 1e-12);
    }

    // CSV: 6 decimals.
    let p = dir.path().join("ego.csv");
    export::write(Format::Csv, &p, &s, &ctx).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    for (line, c) in text.lines().skip(1).zip(&checked) {
        let r: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(
            (r[2] - c[0]).abs() <= 5e-7 && (r[3] - c[1]).abs() <= 5e-7,
            "csv"
        );
        same_angle(r[4], c[2], 5e-7, "csv");
    }

    // rounD: the ego's rows (positions 6 decimals, heading in degrees).
    let out = dir.path().join("round");
    export::round::write(&out, rec, &s, 42, false).unwrap();
    let r = round::read_recording(&out, 42).unwrap();
    let t = r.track(s.ego.track_id).unwrap();
    assert_eq!(t.frames.len(), checked.len());
    for (i, c) in checked.iter().enumerate() {
        assert!((t.frames.x[i] - c[0]).abs() <= 5e-7 && (t.frames.y[i] - c[1]).abs() <= 5e-7);
        same_angle(t.frames.heading[i].to_radians(), c[2], 1e-5, "round");
    }

    // OpenSCENARIO: the ego's timed vertices (positions 4 decimals, h 5 decimals).
    let p = dir.path().join("s.xosc");
    export::write(Format::OpenScenario, &p, &s, &ctx).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let verts = world_positions(&text, "ego_path");
    assert_eq!(verts.len(), checked.len());
    for (v, c) in verts.iter().zip(&checked) {
        assert!(
            (v[0] - c[0]).abs() <= 5e-5 && (v[1] - c[1]).abs() <= 5e-5,
            "xosc"
        );
        same_angle(v[2], c[2], 5e-6, "xosc");
    }
}

/// (x, y, h) of every WorldPosition inside the trajectory named `name`.
fn world_positions(text: &str, name: &str) -> Vec<[f64; 3]> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    let mut inside = false;
    let mut out = Vec::new();
    loop {
        match reader.read_event().unwrap() {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let attr = |k: &str| {
                    e.try_get_attribute(k)
                        .unwrap()
                        .map(|a| a.unescape_value().unwrap().into_owned())
                };
                match e.name().as_ref() {
                    b"Trajectory" => inside = attr("name").as_deref() == Some(name),
                    b"WorldPosition" if inside => out.push([
                        attr("x").unwrap().parse().unwrap(),
                        attr("y").unwrap().parse().unwrap(),
                        attr("h").unwrap().parse().unwrap(),
                    ]),
                    _ => {}
                }
            }
            Event::End(e) if e.name().as_ref() == b"Trajectory" => inside = false,
            _ => {}
        }
    }
    out
}
