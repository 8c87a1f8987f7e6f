//! CommonRoad 2020a export: the location's lanelet network (the map file's own lanelets,
//! traffic signs and intersections, kept verbatim) and the road users of the scenario as
//! dynamic obstacles with their trajectories at dt = 0.04 s. Two documents:
//!
//! - the planner's ([`to_xml`], `scenario.cr.xml`): every other road user as a dynamic
//!   obstacle and the ego only as the planning problem (its initial state and a goal), so a
//!   planner does not collide with the ego's own recorded box at t = 0;
//! - the replay ([`to_replay_xml`], `scenario.replay.cr.xml`): the same road users plus the
//!   ego's generated trajectory as dynamic obstacle `OBSTACLE_ID_BASE + trackId`, and no
//!   planning problem (it is the generated scene to look at or check, not a benchmark).
//!
//! Each obstacle exists exactly at the steps where the road user has a pose, laid out as
//! commonroad-io and the CommonRoad dataset converters write it: the initial state at its
//! first step, the trajectory from the next step on (no trajectory for a road user present
//! at one step only). The 2020a XSD fixes every initial state at time step 0 and asks for a
//! trajectory, so a document validates exactly when [`fits_2020a`] holds (and the replay,
//! having no planning problem, not at all); a road user entering later is not given a
//! phantom pose at step 0.

use std::fmt::Write;

use super::xml_escape;
use super::ExportError;
use crate::dataset::{Body, Class};
use crate::scenario::{RoadUser, Scenario};

/// Obstacle ids are `OBSTACLE_ID_BASE + trackId` (lanelet ids stay below it).
pub const OBSTACLE_ID_BASE: u64 = 100_000;
/// The planning problem's id is `PLANNING_ID_BASE + ego trackId`.
pub const PLANNING_ID_BASE: u64 = 900_000;

/// CommonRoad's obstacle type of a rounD class.
pub fn obstacle_type(class: Class) -> &'static str {
    match class {
        Class::Car | Class::Van => "car",
        Class::Truck | Class::Trailer => "truck",
        Class::Bus => "bus",
        Class::Motorcycle => "motorcycle",
        Class::Bicycle => "bicycle",
        Class::Pedestrian => "pedestrian",
    }
}

struct Step {
    k: u32,
    x: f64,
    y: f64,
    theta: f64,
    v: f64,
    a: Option<f64>,
    kappa: Option<f64>,
}

/// Which of the two documents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Document {
    /// Other road users as obstacles, the ego as the planning problem.
    Planner,
    /// Other road users and the ego as obstacles, no planning problem.
    Replay,
}

/// The planner's CommonRoad 2020a document of the scenario, on the lanelets of `map_xml` (a
/// CommonRoad file of the location), dated `date` (YYYY-MM-DD): the other road users as
/// dynamic obstacles and the ego as planning problem `PLANNING_ID_BASE + trackId` only (no
/// ego obstacle).
pub fn to_xml(s: &Scenario, map_xml: &str, date: &str) -> Result<String, ExportError> {
    document(s, map_xml, date, Document::Planner)
}

/// The replay document of the scenario: as [`to_xml`], with the ego's generated trajectory
/// as dynamic obstacle `OBSTACLE_ID_BASE + trackId` instead of the planning problem.
pub fn to_replay_xml(s: &Scenario, map_xml: &str, date: &str) -> Result<String, ExportError> {
    document(s, map_xml, date, Document::Replay)
}

/// The replay file's name beside the planner file `name`: `scenario.cr.xml` →
/// `scenario.replay.cr.xml` (`x.xml` → `x.replay.xml`, anything else gets
/// `.replay.cr.xml` appended).
pub fn replay_file_name(name: &str) -> String {
    if let Some(stem) = name.strip_suffix(".cr.xml") {
        format!("{stem}.replay.cr.xml")
    } else if let Some(stem) = name.strip_suffix(".xml") {
        format!("{stem}.replay.xml")
    } else {
        format!("{name}.replay.cr.xml")
    }
}

/// Whether the planner document validates against the 2020a XSD: every road user is present
/// at time step 0 and at a later step (the schema fixes initial states at step 0 and asks
/// each obstacle for a trajectory of at least one state).
pub fn fits_2020a(s: &Scenario) -> bool {
    let from_start = |o: &RoadUser| o.states.len() >= 2 && o.states[0].frame == s.window.first;
    s.window.len() >= 2 && s.others.iter().all(from_start)
}

fn document(s: &Scenario, map_xml: &str, date: &str, doc: Document) -> Result<String, ExportError> {
    let invalid = |message: &str| ExportError::Invalid {
        path: "map".into(),
        message: message.to_string(),
    };
    let open = map_xml
        .find("<commonRoad")
        .ok_or_else(|| invalid("no <commonRoad> element in the map"))?;
    let open_end = open
        + map_xml[open..]
            .find('>')
            .ok_or_else(|| invalid("unterminated <commonRoad> tag"))?;
    let close = map_xml
        .rfind("</commonRoad>")
        .ok_or_else(|| invalid("no </commonRoad> in the map"))?;
    let body = map_xml[open_end + 1..close].trim_end();
    let map = s.recording.map.as_deref().unwrap_or("unknown");
    let benchmark = format!("{map}_{}_T-{}", s.recording.recording_id, s.ego.track_id);

    let mut x = String::with_capacity(body.len() + 200 * (s.others.len() + 1) * s.window.len());
    x.push_str("<?xml version='1.0' encoding='UTF-8'?>\n");
    let _ = writeln!(
        x,
        "<commonRoad timeStepSize=\"0.04\" commonRoadVersion=\"2020a\" author=\"PITA Studio\" \
         affiliation=\"PITA Studio ({})\" source=\"{}\" benchmarkID=\"{}\" date=\"{date}\">",
        xml_escape(&s.provenance.tool),
        xml_escape(&format!(
            "rounD recording {} (location {}), track {} replaced by {} ({})",
            s.recording.recording_id,
            s.recording.location_id,
            s.ego.track_id,
            s.provenance.model,
            s.provenance.method
        )),
        xml_escape(&benchmark)
    );
    x.push_str(body);
    x.push('\n');

    let ego_steps: Vec<Step> = s
        .ego
        .states
        .iter()
        .map(|e| Step {
            k: e.frame - s.window.first,
            x: e.x,
            y: e.y,
            theta: e.theta,
            v: e.v,
            a: Some(e.a),
            kappa: Some(e.kappa),
        })
        .collect();
    let ego_obstacle = OBSTACLE_ID_BASE + s.ego.track_id as u64;
    let planning = PLANNING_ID_BASE + s.ego.track_id as u64;
    let model = xml_escape(&s.provenance.model);
    match doc {
        Document::Planner => {
            let _ = writeln!(
                x,
                "  <!-- ego: rounD track {}, generated by {model}: planningProblem {planning} \
                 only; its generated trajectory is dynamicObstacle {ego_obstacle} of the \
                 replay file -->",
                s.ego.track_id
            );
        }
        Document::Replay => {
            let _ = writeln!(
                x,
                "  <!-- replay: ego rounD track {}, generated by {model}, is dynamicObstacle \
                 {ego_obstacle}; no planning problem (planners get the scenario file with \
                 planningProblem {planning}) -->",
                s.ego.track_id
            );
        }
    }
    if !fits_2020a(s) {
        x.push_str(
            "  <!-- road users absent at time step 0 (or present at one step only) start at \
             their first step, as commonroad-io writes them: outside the 2020a XSD, which \
             fixes initial states at step 0 -->\n",
        );
    }
    if doc == Document::Replay {
        let body = Body::of(s.ego.class, s.ego.length, s.ego.width);
        obstacle(&mut x, s.ego.track_id, s.ego.class, body, &ego_steps);
    }
    for o in &s.others {
        let steps: Vec<Step> = o
            .states
            .iter()
            .map(|p| Step {
                k: p.frame - s.window.first,
                x: p.x,
                y: p.y,
                theta: p.theta,
                v: p.v,
                a: None,
                kappa: None,
            })
            .collect();
        let body = Body::of(o.class, o.length, o.width);
        obstacle(&mut x, o.track_id, o.class, body, &steps);
    }
    if doc == Document::Planner {
        planning_problem(&mut x, s);
    }
    x.push_str("</commonRoad>\n");
    Ok(x)
}

fn obstacle(x: &mut String, track_id: u32, class: Class, body: Body, steps: &[Step]) {
    // As commonroad-io writes it: the initial state at the first step the road user is
    // present, the trajectory from the next one (none when there is no next one).
    let Some((first, rest)) = steps.split_first() else {
        return;
    };
    // The shared body table: pedestrians are circles, as the rounD converter writes them.
    let shape = match body {
        Body::Rect { length, width } => format!(
            "<rectangle>\n        <length>{length:.3}</length>\n        <width>{width:.3}</width>\n      \
             </rectangle>"
        ),
        Body::Circle { radius } => {
            format!("<circle>\n        <radius>{radius:.3}</radius>\n      </circle>")
        }
    };
    let _ = writeln!(
        x,
        "  <dynamicObstacle id=\"{}\">\n    <type>{}</type>\n    <shape>\n      {shape}\n    \
         </shape>",
        OBSTACLE_ID_BASE + track_id as u64,
        obstacle_type(class)
    );
    state(x, "initialState", first);
    if !rest.is_empty() {
        x.push_str("    <trajectory>\n");
        for st in rest {
            state(x, "state", st);
        }
        x.push_str("    </trajectory>\n");
    }
    x.push_str("  </dynamicObstacle>\n");
}

fn state(x: &mut String, tag: &str, s: &Step) {
    let indent = if tag == "state" { "      " } else { "    " };
    let _ = write!(
        x,
        "{indent}<{tag}>\n{indent}  <position>\n{indent}    <point>\n{indent}      <x>{:.4}</x>\n\
         {indent}      <y>{:.4}</y>\n{indent}    </point>\n{indent}  </position>\n{indent}  \
         <orientation>\n{indent}    <exact>{:.5}</exact>\n{indent}  </orientation>\n{indent}  \
         <time>\n{indent}    <exact>{}</exact>\n{indent}  </time>\n{indent}  <velocity>\n{indent}    \
         <exact>{:.4}</exact>\n{indent}  </velocity>\n",
        s.x,
        s.y,
        s.theta,
        s.k,
        s.v
    );
    if let Some(a) = s.a {
        let _ = write!(
            x,
            "{indent}  <acceleration>\n{indent}    <exact>{a:.4}</exact>\n{indent}  </acceleration>\n"
        );
    }
    if let Some(k) = s.kappa {
        let _ = write!(
            x,
            "{indent}  <curvature>\n{indent}    <exact>{k:.6}</exact>\n{indent}  </curvature>\n"
        );
    }
    let _ = writeln!(x, "{indent}</{tag}>");
}

fn planning_problem(x: &mut String, s: &Scenario) {
    let (Some(e0), Some(e1)) = (s.ego.states.first(), s.ego.states.last()) else {
        return;
    };
    let last = (s.window.len() - 1) as u32;
    let _ = write!(
        x,
        "  <planningProblem id=\"{}\">\n    <initialState>\n      <position>\n        <point>\n          \
         <x>{:.4}</x>\n          <y>{:.4}</y>\n        </point>\n      </position>\n      \
         <velocity>\n        <exact>{:.4}</exact>\n      </velocity>\n      <orientation>\n        \
         <exact>{:.5}</exact>\n      </orientation>\n      <yawRate>\n        <exact>{:.5}</exact>\n      \
         </yawRate>\n      <slipAngle>\n        <exact>0.0</exact>\n      </slipAngle>\n      <time>\n        \
         <exact>0</exact>\n      </time>\n      <acceleration>\n        <exact>{:.4}</exact>\n      \
         </acceleration>\n    </initialState>\n",
        PLANNING_ID_BASE + s.ego.track_id as u64,
        e0.x,
        e0.y,
        e0.v,
        e0.theta,
        e0.v * e0.kappa,
        e0.a
    );
    // Goal: where the generated ego ends, within 3 m and the last second.
    let _ = write!(
        x,
        "    <goalState>\n      <time>\n        <intervalStart>{}</intervalStart>\n        \
         <intervalEnd>{}</intervalEnd>\n      </time>\n      <position>\n        <circle>\n          \
         <radius>3.0</radius>\n          <center>\n            <x>{:.4}</x>\n            \
         <y>{:.4}</y>\n          </center>\n        </circle>\n      </position>\n    </goalState>\n  \
         </planningProblem>\n",
        last.saturating_sub(25),
        last.max(1),
        e1.x,
        e1.y
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(k: u32) -> Step {
        Step {
            k,
            x: 1.0,
            y: 2.0,
            theta: 0.5,
            v: 3.0,
            a: None,
            kappa: None,
        }
    }

    #[test]
    fn obstacles_start_at_their_first_step() {
        // A late entrant: initial state at its entry step, trajectory from the next one.
        let mut x = String::new();
        obstacle(
            &mut x,
            3,
            Class::Car,
            Body::of(Class::Car, 4.5, 1.8),
            &[step(5), step(6), step(7)],
        );
        let (initial, trajectory) = x.split_once("<trajectory>").expect("a trajectory");
        assert!(initial.contains("<initialState>") && initial.contains("<exact>5</exact>"));
        assert_eq!(trajectory.matches("<state>").count(), 2);
        assert!(trajectory.contains("<exact>6</exact>") && trajectory.contains("<exact>7</exact>"));
        assert!(
            !x.contains("<exact>0</exact>"),
            "no phantom at step 0:\n{x}"
        );
        // One step only: the initial state and no trajectory, as commonroad-io writes it.
        let mut one = String::new();
        obstacle(
            &mut one,
            4,
            Class::Pedestrian,
            Body::of(Class::Pedestrian, 0.0, 0.0),
            &[step(9)],
        );
        assert!(one.contains("<dynamicObstacle id=\"100004\">"));
        assert!(one.contains("<exact>9</exact>") && !one.contains("<trajectory>"));
    }

    #[test]
    fn replay_files_sit_beside_the_planner_file() {
        assert_eq!(
            replay_file_name("scenario.cr.xml"),
            "scenario.replay.cr.xml"
        );
        assert_eq!(replay_file_name("v.xml"), "v.replay.xml");
        assert_eq!(replay_file_name("out"), "out.replay.cr.xml");
    }
}
