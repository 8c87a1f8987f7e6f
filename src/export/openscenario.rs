//! ASAM OpenSCENARIO 1.2 export: every road user of the scenario as an entity with its
//! dimensions; each follows a timed polyline (FollowTrajectoryAction, absolute timing,
//! position following mode) of its frames; the storyboard stops at the window's end.
//!
//! There is no OpenDRIVE road for rounD sites, so the road network is empty and positions
//! are world positions in the recording's local frame. Road users present at t = 0 are
//! teleported there in Init; one that enters later is removed in Init and added at its
//! first pose when it enters (EntityAction), and one that leaves is deleted then.

use std::fmt::Write;

use super::{export_size, xml_escape};
use crate::check::limits::Limits;
use crate::dataset::Class;
use crate::kbm::DT;
use crate::scenario::Scenario;

/// Entity name of the ego.
pub const EGO_NAME: &str = "ego";

struct Entity<'a> {
    name: String,
    track_id: u32,
    class: Class,
    length: f64,
    width: f64,
    /// (time s, x, y, heading rad)
    path: Vec<(f64, f64, f64, f64)>,
    is_ego: bool,
    max_speed: f64,
    model: &'a str,
}

/// Height (m) of a class, for the bounding box.
fn height(class: Class) -> f64 {
    match class {
        Class::Car => 1.5,
        Class::Van => 2.0,
        Class::Truck | Class::Trailer => 3.5,
        Class::Bus => 3.2,
        Class::Motorcycle => 1.4,
        Class::Bicycle => 1.7,
        Class::Pedestrian => 1.8,
    }
}

fn vehicle_category(class: Class) -> Option<&'static str> {
    Some(match class {
        Class::Car => "car",
        Class::Van => "van",
        Class::Truck => "truck",
        Class::Trailer => "trailer",
        Class::Bus => "bus",
        Class::Motorcycle => "motorbike",
        Class::Bicycle => "bicycle",
        Class::Pedestrian => return None,
    })
}

/// The scenario as an OpenSCENARIO 1.2 document dated `date` (YYYY-MM-DD); its
/// `RoadNetwork` names `logic_file` (the OpenDRIVE beside it, a relative path) when given.
pub fn to_xml(s: &Scenario, date: &str, logic_file: Option<&str>) -> String {
    let t0 = s.window.first;
    let time = |f: u32| (f - t0) as f64 * DT;
    let mut entities = vec![Entity {
        name: EGO_NAME.to_string(),
        track_id: s.ego.track_id,
        class: s.ego.class,
        length: s.ego.length,
        width: s.ego.width,
        path: s
            .ego
            .states
            .iter()
            .map(|e| (time(e.frame), e.x, e.y, e.theta))
            .collect(),
        is_ego: true,
        max_speed: s.ego.states.iter().map(|e| e.v).fold(0.0, f64::max),
        model: &s.provenance.model,
    }];
    for o in &s.others {
        if o.states.len() < 2 {
            continue;
        }
        let prefix = if o.class == Class::Pedestrian {
            "ped"
        } else {
            "veh"
        };
        entities.push(Entity {
            name: format!("{prefix}_{}", o.track_id),
            track_id: o.track_id,
            class: o.class,
            length: o.length,
            width: o.width,
            path: o
                .states
                .iter()
                .map(|p| (time(p.frame), p.x, p.y, p.theta))
                .collect(),
            is_ego: false,
            max_speed: o.states.iter().map(|p| p.v).fold(0.0, f64::max),
            model: "",
        });
    }
    let end = s.duration() - DT;
    let limits = Limits::default();

    let mut x = String::with_capacity(200 * entities.len() * s.window.len());
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<OpenSCENARIO>\n");
    let _ = writeln!(
        x,
        "  <FileHeader revMajor=\"1\" revMinor=\"2\" date=\"{date}T00:00:00\" author=\"PITA Studio\" \
         description=\"{}\"/>",
        xml_escape(&format!(
            "rounD recording {} (location {}{}), frames {}..={}: track {} replaced by {} ({}), \
             safety {:?}",
            s.recording.recording_id,
            s.recording.location_id,
            s.recording
                .map
                .as_deref()
                .map_or(String::new(), |m| format!(", {m}")),
            s.window.first,
            s.window.last,
            s.ego.track_id,
            s.provenance.model,
            s.provenance.method,
            s.verdict.safety
        ))
    );
    x.push_str("  <CatalogLocations/>\n");
    match logic_file {
        Some(f) => {
            let _ = writeln!(
                x,
                "  <RoadNetwork>\n    <LogicFile filepath=\"{}\"/>\n  </RoadNetwork>",
                xml_escape(f)
            );
        }
        None => x.push_str("  <RoadNetwork/>\n"),
    }
    x.push_str("  <Entities>\n");
    for e in &entities {
        entity(&mut x, e, &limits);
    }
    x.push_str("  </Entities>\n  <Storyboard>\n    <Init>\n      <Actions>\n");
    // Road users absent at t = 0 leave the simulation until they enter.
    for e in entities.iter().filter(|e| e.path[0].0 > 0.0) {
        let _ = writeln!(
            x,
            "        <GlobalAction>\n          <EntityAction entityRef=\"{}\">\n            \
             <DeleteEntityAction/>\n          </EntityAction>\n        </GlobalAction>",
            e.name
        );
    }
    for e in entities.iter().filter(|e| e.path[0].0 == 0.0) {
        let (_, px, py, h) = e.path[0];
        let _ = writeln!(
            x,
            "        <Private entityRef=\"{}\">\n          <PrivateAction>\n            \
             <TeleportAction>\n              <Position>\n                {}\n              \
             </Position>\n            </TeleportAction>\n          </PrivateAction>\n        \
             </Private>",
            e.name,
            world(px, py, h)
        );
    }
    x.push_str(
        "      </Actions>\n    </Init>\n    <Story name=\"pita\">\n      <Act name=\"traffic\">\n",
    );
    for e in &entities {
        maneuver_group(&mut x, e, end);
    }
    let _ = writeln!(
        x,
        "        <StartTrigger>\n{}        </StartTrigger>\n      </Act>\n    </Story>\n    \
         <StopTrigger>\n{}    </StopTrigger>\n  </Storyboard>\n</OpenSCENARIO>",
        sim_time_condition("act_start", 0.0, "          "),
        sim_time_condition("scenario_end", end, "      ")
    );
    x
}

fn world(x: f64, y: f64, h: f64) -> String {
    format!("<WorldPosition x=\"{x:.4}\" y=\"{y:.4}\" z=\"0\" h=\"{h:.5}\"/>")
}

fn sim_time_condition(name: &str, t: f64, indent: &str) -> String {
    format!(
        "{indent}<ConditionGroup>\n{indent}  <Condition name=\"{name}\" delay=\"0\" \
         conditionEdge=\"rising\">\n{indent}    <ByValueCondition>\n{indent}      \
         <SimulationTimeCondition value=\"{t:.2}\" rule=\"greaterOrEqual\"/>\n{indent}    \
         </ByValueCondition>\n{indent}  </Condition>\n{indent}</ConditionGroup>\n"
    )
}

fn entity(x: &mut String, e: &Entity, limits: &Limits) {
    let (l, w) = export_size(e.class, e.length, e.width);
    let hgt = height(e.class);
    let bbox = format!(
        "<BoundingBox>\n          <Center x=\"0\" y=\"0\" z=\"{:.3}\"/>\n          <Dimensions \
         length=\"{l:.3}\" width=\"{w:.3}\" height=\"{hgt:.3}\"/>\n        </BoundingBox>",
        hgt / 2.0
    );
    let mut props = format!(
        "<Property name=\"rounD.trackId\" value=\"{}\"/>",
        e.track_id
    );
    if e.is_ego {
        let _ = write!(
            props,
            "\n          <Property name=\"pita.role\" value=\"ego\"/>\n          <Property \
             name=\"pita.model\" value=\"{}\"/>",
            xml_escape(e.model)
        );
    }
    let _ = writeln!(x, "    <ScenarioObject name=\"{}\">", e.name);
    match vehicle_category(e.class) {
        None => {
            let _ = writeln!(
                x,
                "      <Pedestrian name=\"{}\" mass=\"80\" pedestrianCategory=\"pedestrian\">\n        \
                 {bbox}\n        <Properties>\n          {props}\n        </Properties>\n      \
                 </Pedestrian>",
                e.name
            );
        }
        Some(cat) => {
            // Performance from the class's infeasible tier (the check's hard limits).
            let (acc, dec, vmax) = match limits.profile(e.class) {
                Some(p) => (
                    p.acceleration.infeasible,
                    p.braking.infeasible,
                    p.speed.infeasible,
                ),
                None => (3.0, 6.0, 12.0),
            };
            let vmax = vmax.max(e.max_speed);
            let wheel = if matches!(e.class, Class::Bicycle | Class::Motorcycle) {
                0.65
            } else {
                0.7
            };
            let _ = writeln!(
                x,
                "      <Vehicle name=\"{}\" vehicleCategory=\"{cat}\">\n        {bbox}\n        \
                 <Performance maxSpeed=\"{vmax:.2}\" maxAcceleration=\"{acc:.2}\" \
                 maxDeceleration=\"{dec:.2}\"/>\n        <Axles>\n          <FrontAxle \
                 maxSteering=\"0.6\" wheelDiameter=\"{wheel}\" trackWidth=\"{tw:.3}\" \
                 positionX=\"{fx:.3}\" positionZ=\"{wz:.3}\"/>\n          <RearAxle \
                 maxSteering=\"0\" wheelDiameter=\"{wheel}\" trackWidth=\"{tw:.3}\" \
                 positionX=\"{rx:.3}\" positionZ=\"{wz:.3}\"/>\n        </Axles>\n        \
                 <Properties>\n          {props}\n        </Properties>\n      </Vehicle>",
                e.name,
                tw = (w - 0.2).max(0.1),
                fx = 0.3 * l,
                rx = -0.3 * l,
                wz = wheel / 2.0
            );
        }
    }
    x.push_str("    </ScenarioObject>\n");
}

fn maneuver_group(x: &mut String, e: &Entity, end: f64) {
    let (t_in, px, py, h) = e.path[0];
    let t_out = e.path[e.path.len() - 1].0;
    let _ = writeln!(
        x,
        "        <ManeuverGroup name=\"{n}_group\" maximumExecutionCount=\"1\">\n          <Actors \
         selectTriggeringEntities=\"false\">\n            <EntityRef entityRef=\"{n}\"/>\n          \
         </Actors>\n          <Maneuver name=\"{n}_maneuver\">",
        n = e.name
    );
    let ind = "            ";
    if t_in > 0.0 {
        let _ = writeln!(
            x,
            "{ind}<Event name=\"{n}_enter\" priority=\"parallel\">\n{ind}  <Action name=\"{n}_add\">\n\
             {ind}    <GlobalAction>\n{ind}      <EntityAction entityRef=\"{n}\">\n{ind}        \
             <AddEntityAction>\n{ind}          <Position>\n{ind}            {}\n{ind}          \
             </Position>\n{ind}        </AddEntityAction>\n{ind}      </EntityAction>\n{ind}    \
             </GlobalAction>\n{ind}  </Action>\n{ind}  <StartTrigger>\n{}{ind}  </StartTrigger>\n\
             {ind}</Event>",
            world(px, py, h),
            sim_time_condition(&format!("{}_enters", e.name), t_in, &format!("{ind}    ")),
            n = e.name
        );
    }
    let _ = writeln!(
        x,
        "{ind}<Event name=\"{n}_follow\" priority=\"parallel\">\n{ind}  <Action name=\"{n}_trajectory\">\n\
         {ind}    <PrivateAction>\n{ind}      <RoutingAction>\n{ind}        <FollowTrajectoryAction>\n\
         {ind}          <TrajectoryRef>\n{ind}            <Trajectory name=\"{n}_path\" closed=\"false\">\n\
         {ind}              <Shape>\n{ind}                <Polyline>",
        n = e.name
    );
    for &(t, px, py, h) in &e.path {
        let _ = writeln!(
            x,
            "{ind}                  <Vertex time=\"{t:.2}\">\n{ind}                    <Position>\
             {}</Position>\n{ind}                  </Vertex>",
            world(px, py, h)
        );
    }
    let _ = writeln!(
        x,
        "{ind}                </Polyline>\n{ind}              </Shape>\n{ind}            </Trajectory>\n\
         {ind}          </TrajectoryRef>\n{ind}          <TimeReference>\n{ind}            <Timing \
         domainAbsoluteRelative=\"absolute\" scale=\"1\" offset=\"0\"/>\n{ind}          \
         </TimeReference>\n{ind}          <TrajectoryFollowingMode followingMode=\"position\"/>\n\
         {ind}        </FollowTrajectoryAction>\n{ind}      </RoutingAction>\n{ind}    \
         </PrivateAction>\n{ind}  </Action>\n{ind}  <StartTrigger>\n{}{ind}  </StartTrigger>\n{ind}</Event>",
        sim_time_condition(&format!("{}_starts", e.name), t_in, &format!("{ind}    "))
    );
    if t_out < end {
        let _ = writeln!(
            x,
            "{ind}<Event name=\"{n}_leave\" priority=\"parallel\">\n{ind}  <Action name=\"{n}_delete\">\n\
             {ind}    <GlobalAction>\n{ind}      <EntityAction entityRef=\"{n}\">\n{ind}        \
             <DeleteEntityAction/>\n{ind}      </EntityAction>\n{ind}    </GlobalAction>\n{ind}  \
             </Action>\n{ind}  <StartTrigger>\n{}{ind}  </StartTrigger>\n{ind}</Event>",
            sim_time_condition(&format!("{}_leaves", e.name), t_out + DT, &format!("{ind}    ")),
            n = e.name
        );
    }
    x.push_str("          </Maneuver>\n        </ManeuverGroup>\n");
}
