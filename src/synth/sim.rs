//! The traffic simulation: drivers with an intelligent-driver-model longitudinal law,
//! gap acceptance at merges, first-come priority at crossings, curve speed from a
//! comfortable lateral acceleration, and a path-tracking controller that steers each
//! vehicle through the kinematic bicycle model.

use crate::dataset::Class;
use crate::geometry::{wrap_pi, Obb};
use crate::kbm::{rk4_step, Control, State, DT};

use super::relations::{Relations, ZoneKind};
use super::walk::{WalkKind, Walks};
use super::RouteInfo;

/// One driver-vehicle unit's parameters.
#[derive(Debug, Clone, Copy)]
pub struct Driver {
    /// Desired speed on a straight (m/s).
    pub v_des: f64,
    /// IDM maximum acceleration (m/s²).
    pub a_max: f64,
    /// IDM comfortable deceleration (m/s²).
    pub b_comf: f64,
    /// IDM time headway (s).
    pub headway: f64,
    /// IDM standstill gap (m).
    pub s0: f64,
    /// Lateral acceleration the driver accepts in curves (m/s²).
    pub a_lat: f64,
    /// Critical gap for entering (s).
    pub t_gap: f64,
}

/// A road user waiting to enter: when, where and who.
#[derive(Debug, Clone, Copy)]
pub struct Arrival {
    /// Time of arrival (s, negative during warm-up).
    pub t: f64,
    /// The vehicle route (cyclists too), or for a pedestrian the walk ([`Walks`]).
    pub route: usize,
    pub class: Class,
    /// Body size in the simulation (m); VRUs are written with rounD's zero size.
    pub length: f64,
    pub width: f64,
    /// A pedestrian uses `v_des` (walking speed) only.
    pub driver: Driver,
}

/// One recorded step of a road user.
#[derive(Debug, Clone, Copy)]
pub struct Sample {
    pub frame: u32,
    pub state: State,
}

/// What the simulation produced for one arrival.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Index into the arrival list.
    pub arrival: usize,
    pub samples: Vec<Sample>,
    /// Taken out of the simulation after standing in a gridlock for too long.
    pub stuck: bool,
}

struct Veh {
    arrival: usize,
    route: usize,
    len: f64,
    wid: f64,
    drv: Driver,
    st: State,
    s: f64,
    a: f64,
    kappa: f64,
    wait: f64,
    /// Seconds left of going on despite give-way rules (gridlock breaker).
    force: f64,
    /// Seconds standing while held by give-way rules.
    held: f64,
    samples: Vec<Sample>,
}

/// A pedestrian on its walk.
struct Ped {
    arrival: usize,
    walk: usize,
    s: f64,
    v: f64,
    v_des: f64,
    /// The walk is cleared for crossing up to here (after looking at the traffic).
    go_until: f64,
    st: State,
    samples: Vec<Sample>,
}

/// Walking acceleration and deceleration (m/s²).
const PED_ACCEL: f64 = 1.0;
const PED_DECEL: f64 = 2.5;
/// Where a pedestrian waits before the first zone of a crossing (m).
const PED_KERB: f64 = 0.8;
/// A vehicle that needs more than this to stop for a pedestrian (m/s²) is let pass.
const PED_STOP_DECEL: f64 = 2.0;

/// Maximum braking (m/s²) and the jerk limits of the actuator lag (m/s³).
const A_MIN: f64 = -9.0;
const JERK_UP: f64 = 4.0;
const JERK_DOWN: f64 = 20.0;
/// Path-tracking gains in the distance domain (1/m², 1/m): a critically damped
/// lateral error with a 4 m length scale.
const K_Y: f64 = 0.0625;
const K_THETA: f64 = 0.5;
const KAPPA_MAX: f64 = 0.3;
const KAPPA_RATE: f64 = 0.06;
/// Lateral acceleration no driver exceeds on purpose (m/s²): speed is capped by the
/// curvature actually driven, not only by the planned one.
const LAT_ACCEL_HARD: f64 = 2.8;
/// Seconds held by give-way rules after which the gridlock breaker may act, and how
/// long it lets the vehicle go on.
const DEADLOCK_WAIT: f64 = 15.0;
const DEADLOCK_FORCE: f64 = 4.0;
/// A vehicle held standing this long (s) is taken out of the simulation; the
/// synthesizer then runs again without it.
const GRIDLOCK_REMOVE: f64 = 45.0;
/// Deceleration a vehicle entering the scene can brake with to its first yield line (m/s²).
const SPAWN_BRAKE: f64 = 1.8;

fn idm(d: &Driver, v: f64, v0: f64, gap: Option<(f64, f64)>) -> f64 {
    let free = 1.0 - (v / v0.max(0.5)).powi(4);
    let inter = match gap {
        Some((g, dv)) => {
            let s_star =
                d.s0 + (v * d.headway + v * dv / (2.0 * (d.a_max * d.b_comf).sqrt())).max(0.0);
            (s_star / g.max(0.05)).powi(2)
        }
        None => 0.0,
    };
    d.a_max * (free - inter)
}

/// IDM behind a leader `gap` metres ahead driving at `v_lead`, braking no harder than
/// 1.3 times what stopping 0.5 m short of the leader's path needs: plain IDM over-brakes
/// when closing in at low speed, which real drivers do not.
fn idm_follow(d: &Driver, v: f64, v0: f64, gap: f64, v_lead: f64) -> f64 {
    let a = idm(d, v, v0, Some((gap, v - v_lead)));
    let closing = (v * v - v_lead.max(0.0).powi(2)).max(0.0);
    let need = closing / (2.0 * (gap - 0.5).max(0.05));
    a.max(-(1.3 * need + 0.3))
}

/// Deceleration to stop 0.5 m before a line `dist` metres ahead: IDM over-brakes towards a
/// standing obstacle, drivers brake about as hard as the stop needs.
fn stop_before(d: &Driver, v: f64, v0: f64, dist: f64) -> f64 {
    let need = v * v / (2.0 * (dist - 0.5).max(0.05));
    idm(d, v, v0, Some(((dist - 0.5).max(0.01), v))).max(-(1.3 * need + 0.3))
}

/// True when stopping before a line `dist` metres ahead needs more than a comfortable
/// braking: the driver goes on.
fn past_comfortable_stop(d: &Driver, v: f64, dist: f64) -> bool {
    v * v / (2.0 * dist.max(0.1)) > (1.5 * d.b_comf).max(3.5)
}

fn travel_time(dist: f64, v: f64, a: f64) -> f64 {
    if dist <= 0.0 {
        return 0.0;
    }
    let a = a.max(0.3);
    (-v + (v * v + 2.0 * a * dist).sqrt()) / a
}

/// Runs the simulation from `t_start` (s, ≤ 0) to `duration` (s); frames are recorded
/// from t = 0. Arrivals in `banned` are skipped. `progress` gets the fraction done.
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    routes: &[RouteInfo],
    rel: &Relations,
    walks: &Walks,
    arrivals: &[Arrival],
    banned: &[bool],
    t_start: f64,
    duration: f64,
    progress: &mut dyn FnMut(f64),
) -> Vec<Trace> {
    let steps_warm = (-t_start / DT).round() as i64;
    let steps_total = (duration / DT).round() as i64;
    let mut order: Vec<usize> = (0..arrivals.len()).filter(|&i| !banned[i]).collect();
    order.sort_by(|&a, &b| arrivals[a].t.total_cmp(&arrivals[b].t).then(a.cmp(&b)));
    // One FIFO queue per entry lanelet.
    let mut queues: Vec<(u64, std::collections::VecDeque<usize>)> = Vec::new();
    let mut next_arrival = 0;
    let mut active: Vec<Veh> = Vec::new();
    let mut ped_queue: std::collections::VecDeque<usize> = Default::default();
    let mut peds: Vec<Ped> = Vec::new();
    let mut ped_v = Vec::new();
    let mut done: Vec<Trace> = Vec::new();
    let mut accel = Vec::new();
    let mut last_report = 0;
    let debug_at: Option<f64> = std::env::var("PITA_SYNTH_DEBUG_AT")
        .ok()
        .and_then(|v| v.parse().ok());
    for step in -steps_warm..steps_total {
        let t = step as f64 * DT;
        while next_arrival < order.len() && arrivals[order[next_arrival]].t <= t {
            let i = order[next_arrival];
            if arrivals[i].class == Class::Pedestrian {
                ped_queue.push_back(i);
                next_arrival += 1;
                continue;
            }
            let entry = routes[arrivals[i].route].entry;
            match queues.iter_mut().find(|q| q.0 == entry) {
                Some(q) => q.1.push_back(i),
                None => queues.push((entry, [i].into_iter().collect())),
            }
            next_arrival += 1;
        }
        for q in queues.iter_mut() {
            if let Some(&i) = q.1.front() {
                if let Some(v) = try_spawn(routes, rel, arrivals, i, &active) {
                    active.push(v);
                    q.1.pop_front();
                }
            }
        }
        // Pedestrians step onto their walk where nobody stands at its start.
        let mut waiting = std::collections::VecDeque::new();
        while let Some(i) = ped_queue.pop_front() {
            match spawn_ped(walks, arrivals, i, &peds, &active) {
                Some(p) => peds.push(p),
                None => waiting.push_back(i),
            }
        }
        ped_queue = waiting;
        // Longitudinal decisions for everybody first, from the same snapshot.
        let explain = debug_at.is_some_and(|d| (t - d).abs() < DT / 2.0);
        accel.clear();
        if active.len() >= 24 {
            use rayon::prelude::*;
            (0..active.len())
                .into_par_iter()
                .map(|i| decide(routes, rel, walks, &active, &peds, i, explain))
                .collect_into_vec(&mut accel);
        } else {
            accel.extend(
                (0..active.len()).map(|i| decide(routes, rel, walks, &active, &peds, i, explain)),
            );
        }
        ped_v.clear();
        ped_v.extend((0..peds.len()).map(|k| walk_decide(walks, &active, &peds, k)));
        if explain {
            for (v, (a, why, _)) in active.iter().zip(&accel) {
                eprintln!(
                    "t={t:.1} veh {} route {} s {:.1} v {:.2} a {a:.2}: {}",
                    v.arrival,
                    v.route,
                    v.s,
                    v.st.v,
                    why.as_deref().unwrap_or("")
                );
            }
        }
        // Gridlock breaker: a vehicle held by give-way rules for a long time, with room
        // ahead and nobody moving near it, goes on for a few seconds on its lane alone.
        for k in 0..active.len() {
            let (a_all, _, a_lane) = (accel[k].0, (), accel[k].2);
            let v = &active[k];
            if v.force <= 0.0
                && v.wait > DEADLOCK_WAIT
                && a_lane > a_all + 0.1
                && room_ahead(routes, walks, &active, &peds, k)
            {
                active[k].force = DEADLOCK_FORCE;
            }
        }
        for (v, (a_all, _, a_lane)) in active.iter_mut().zip(&accel) {
            if v.st.v < 0.3 && *a_lane > *a_all + 0.1 {
                v.held += DT;
            } else {
                v.held = 0.0;
            }
            let a_cmd = if v.force > 0.0 {
                v.force -= DT;
                *a_lane
            } else {
                *a_all
            };
            advance(routes, v, a_cmd);
        }
        for (p, &(v, go)) in peds.iter_mut().zip(&ped_v) {
            walk_advance(walks, p, v, go);
        }
        if step >= 0 {
            for v in active.iter_mut() {
                v.samples.push(Sample {
                    frame: step as u32,
                    state: v.st,
                });
            }
            for p in peds.iter_mut() {
                p.samples.push(Sample {
                    frame: step as u32,
                    state: p.st,
                });
            }
        }
        let mut k = 0;
        while k < peds.len() {
            if peds[k].s >= walks.walks[peds[k].walk].path.length() - 0.05 {
                let p = peds.swap_remove(k);
                done.push(Trace {
                    arrival: p.arrival,
                    samples: p.samples,
                    stuck: false,
                });
            } else {
                k += 1;
            }
        }
        let mut k = 0;
        while k < active.len() {
            let stuck = active[k].held > GRIDLOCK_REMOVE;
            if stuck || active[k].s >= routes[active[k].route].path.length() - 0.3 {
                let v = active.swap_remove(k);
                done.push(Trace {
                    arrival: v.arrival,
                    samples: v.samples,
                    stuck,
                });
            } else {
                k += 1;
            }
        }
        let pct = ((step + steps_warm) * 100 / (steps_warm + steps_total).max(1)) as i32;
        if pct != last_report {
            last_report = pct;
            progress(pct as f64 / 100.0);
        }
    }
    for v in active {
        done.push(Trace {
            arrival: v.arrival,
            samples: v.samples,
            stuck: false,
        });
    }
    for p in peds {
        done.push(Trace {
            arrival: p.arrival,
            samples: p.samples,
            stuck: false,
        });
    }
    done.sort_by_key(|t| t.arrival);
    done
}

fn obb(v: &Veh) -> Obb {
    Obb {
        center: [v.st.x, v.st.y],
        heading: v.st.theta,
        length: v.len,
        width: v.wid,
    }
}

/// True when the lane 4 m ahead of vehicle `k` is free of boxes and nobody within
/// 15 m is moving, and no pedestrian within 15 m is on (or at) a crossing of its route.
fn room_ahead(routes: &[RouteInfo], walks: &Walks, vs: &[Veh], peds: &[Ped], k: usize) -> bool {
    let me = &vs[k];
    let path = &routes[me.route].path;
    let (p, h, _) = path.sample(me.s + 4.0);
    let ahead = Obb {
        center: p,
        heading: h,
        length: me.len + 4.0,
        width: me.wid + 0.4,
    };
    let ped_near = peds.iter().any(|p| {
        (p.st.x - me.st.x).powi(2) + (p.st.y - me.st.y).powi(2) < 15.0 * 15.0
            && walks.by_route[me.route]
                .iter()
                .any(|z| z.walk == p.walk && p.s > z.b0 - 3.0 && p.s < z.b1 + 0.3)
    });
    !ped_near
        && vs.iter().enumerate().all(|(j, o)| {
            if j == k {
                return true;
            }
            let d2 = (o.st.x - me.st.x).powi(2) + (o.st.y - me.st.y).powi(2);
            let moving_near = d2 < 15.0 * 15.0 && o.st.v > 1.0;
            !moving_near && !ahead.overlaps(&obb(o), 0.0)
        })
}

fn try_spawn(
    routes: &[RouteInfo],
    rel: &Relations,
    arrivals: &[Arrival],
    i: usize,
    active: &[Veh],
) -> Option<Veh> {
    let a = &arrivals[i];
    let r = &routes[a.route];
    let (p, h, _) = r.path.sample(0.0);
    let mut v0 = a.driver.v_des.min(r.speed_at(0.0, a.driver.a_lat));
    // Arrive at a speed from which the first place to give way can be reached comfortably.
    let first_yield = rel.first_yield(a.route);
    if first_yield.is_finite() {
        let d = (first_yield - a.length / 2.0 - 1.0).max(0.0);
        v0 = v0.min((2.0 * SPAWN_BRAKE * d).sqrt());
    }
    let me = Obb {
        center: p,
        heading: h,
        length: a.length + 2.0,
        width: a.width + 0.6,
    };
    for o in active {
        if me.overlaps(&obb(o), 0.0) {
            return None;
        }
        // A route may start inside a merge zone: keep clear of whoever is there.
        for z in &rel.get(a.route, o.route).zones {
            if z.a0 > 10.0 || !matches!(z.kind, ZoneKind::Merge { .. }) {
                continue;
            }
            if o.s + o.len / 2.0 < z.b0 - 20.0 || o.s - o.len / 2.0 > z.b1 {
                continue;
            }
            let ratio = (z.a1 - z.a0) / (z.b1 - z.b0).max(0.1);
            let o_pos = z.a0 + (o.s - z.b0) * ratio;
            if o_pos.abs() < (a.length + o.len) / 2.0 + 4.0 + o.st.v * 1.0 {
                return None;
            }
        }
        for sh in &rel.get(a.route, o.route).shared {
            let span = sh.a1 - sh.a0;
            if o.s + o.len / 2.0 < sh.b0 || o.s - o.len / 2.0 > sh.b0 + span {
                continue;
            }
            let s_o = sh.a0 + (o.s - sh.b0);
            let gap = s_o - (a.length + o.len) / 2.0;
            if s_o > -o.len {
                if gap < 4.0 + o.st.v * 0.8 {
                    return None;
                }
                v0 = v0.min(o.st.v + (gap / 3.0));
            }
        }
    }
    Some(Veh {
        arrival: i,
        route: a.route,
        len: a.length,
        wid: a.width,
        drv: a.driver,
        st: State {
            x: p[0],
            y: p[1],
            theta: h,
            v: v0.max(1.0),
        },
        s: 0.0,
        a: 0.0,
        kappa: r.path.sample(0.0).2,
        wait: 0.0,
        force: 0.0,
        held: 0.0,
        samples: Vec::new(),
    })
}

/// The IDM acceleration of vehicle `i` against its leader and the zones it must yield at.
/// Returns the acceleration with every rule, why, and the acceleration from the lane
/// alone (free road and leaders on the same lane, no give-way rules).
/// `explain` adds a reason for debugging (`PITA_SYNTH_DEBUG_AT`).
fn decide(
    routes: &[RouteInfo],
    rel: &Relations,
    walks: &Walks,
    vs: &[Veh],
    peds: &[Ped],
    i: usize,
    explain: bool,
) -> (f64, Option<String>, f64) {
    let me = &vs[i];
    let r = &routes[me.route];
    let v = me.st.v;
    let v0 = me
        .drv
        .v_des
        .min(r.speed_at(me.s + v * 0.7, me.drv.a_lat))
        .min(r.speed_at(me.s, me.drv.a_lat) + 0.5)
        .min((LAT_ACCEL_HARD / me.kappa.abs().max(1e-4)).sqrt());
    let mut a = idm(&me.drv, v, v0, None);
    let mut a_lane = a;
    let mut why = explain.then(|| String::from("free"));
    let front = me.s + me.len / 2.0;
    let t_gap = (me.drv.t_gap - 0.08 * me.wait).max(2.2);
    for (j, o) in vs.iter().enumerate() {
        if j == i {
            continue;
        }
        let dx = o.st.x - me.st.x;
        let dy = o.st.y - me.st.y;
        if dx * dx + dy * dy > 90.0 * 90.0 {
            continue;
        }
        let pr = rel.get(me.route, o.route);
        // Car following on shared stretches.
        for sh in &pr.shared {
            let span = sh.a1 - sh.a0;
            if o.s + o.len / 2.0 < sh.b0 || o.s - o.len / 2.0 > sh.b0 + span {
                continue;
            }
            let s_o = sh.a0 + (o.s - sh.b0);
            let ds = s_o - me.s;
            if ds < 0.0 || (ds == 0.0 && j < i) {
                continue;
            }
            let gap = ds - (me.len + o.len) / 2.0;
            let al = idm_follow(&me.drv, v, v0, gap, o.st.v);
            a_lane = a_lane.min(al);
            if al < a {
                a = al;
                if explain {
                    why = Some(format!("leader {} gap {gap:.1}", o.arrival));
                }
            }
        }
        // Yielding at merges and crossings.
        for z in &pr.zones {
            let o_front = o.s + o.len / 2.0;
            let o_rear = o.s - o.len / 2.0;
            if o_rear > z.b1 || me.s - me.len / 2.0 > z.a1 {
                continue;
            }
            let o_in = o_front > z.b0;
            if let ZoneKind::Merge { a_yields } = z.kind {
                // Once either is in a merge zone, the two are ordered along the merged
                // lane and the one behind follows the one ahead (a zipper).
                if front > z.a0 || o_in {
                    let ratio = (z.a1 - z.a0) / (z.b1 - z.b0).max(0.1);
                    let o_pos = z.a0 + (o.s - z.b0) * ratio;
                    if o_pos > me.s || (o_pos == me.s && j < i) {
                        let gap = o_pos - me.s - (me.len + o.len) / 2.0;
                        // Side by side: the one giving way drops back, the other goes on.
                        let al = if gap > 0.0 {
                            idm_follow(&me.drv, v, v0, gap, o.st.v)
                        } else if a_yields {
                            -1.5 * me.drv.b_comf
                        } else {
                            a
                        };
                        if al < a {
                            a = al;
                            if explain {
                                why = Some(format!("merging behind {} gap {gap:.1}", o.arrival));
                            }
                        }
                    }
                }
            }
            if front > z.a0 {
                continue;
            }
            let dist = z.a0 - front;
            let t_me = travel_time(dist, v, me.drv.a_max);
            let t_me_clear = travel_time(z.a1 - (me.s - me.len / 2.0), v, me.drv.a_max);
            let t_o = if o_in {
                0.0
            } else {
                (z.b0 - o_front) / o.st.v.max(0.5)
            };
            let t_o_clear = (z.b1 - o_rear) / o.st.v.max(0.5);
            // Gap acceptance: the other is in, or will not have cleared when I arrive and
            // comes sooner than my critical gap.
            let gap_refused = o_in || (t_o_clear + 0.5 > t_me && t_o < (t_me + 1.5).max(t_gap));
            let yield_now = match z.kind {
                ZoneKind::Merge { a_yields: true } => {
                    gap_refused || blocked_after(me, i, z.a1, rel, vs)
                }
                ZoneKind::Merge { a_yields: false } => false,
                ZoneKind::Priority { a_yields: true } => gap_refused,
                ZoneKind::Priority { a_yields: false } => o_in,
                ZoneKind::Cross => {
                    o_in || (t_o_clear + 0.3 > t_me
                        && t_me_clear + 0.5 > t_o
                        && (t_o < t_me || (t_o == t_me && j < i)))
                }
            };
            // Past the point of a comfortable stop a driver goes on unless the zone is taken.
            let committed = !o_in && past_comfortable_stop(&me.drv, v, dist);
            if yield_now && !committed {
                let az = stop_before(&me.drv, v, v0, dist);
                if az < a {
                    a = az;
                    if explain {
                        why = Some(format!(
                            "zone {:?} with {} (o_in {o_in}, t_o {t_o:.1}, t_me {t_me:.1})",
                            z.kind, o.arrival
                        ));
                    }
                }
            }
        }
    }
    // Pedestrians crossing (cleared to cross, or on the zone): stop before it, unless
    // too close to stop comfortably (the pedestrian judged that gap).
    for z in &walks.by_route[me.route] {
        if front > z.a0 || z.a0 - front > 60.0 {
            continue;
        }
        let dist = z.a0 - front;
        for p in peds.iter().filter(|p| p.walk == z.walk) {
            let inside = p.s > z.b0 - 0.3 && p.s < z.b1 + 0.3;
            // Cleared and walking towards the zone (one held back by a walker ahead loses its
            // clearance and looks again).
            let cleared = p.go_until >= z.b1 && p.v > 0.3 && p.s < z.b1 + 0.3;
            if !(inside || cleared) {
                continue;
            }
            if past_comfortable_stop(&me.drv, v, dist) && !inside {
                continue;
            }
            let az = stop_before(&me.drv, v, v0, dist);
            if az < a {
                a = az;
                if explain {
                    why = Some(format!("pedestrian {} on walk {}", p.arrival, p.walk));
                }
            }
        }
    }
    (a, why, a_lane)
}

fn spawn_ped(
    walks: &Walks,
    arrivals: &[Arrival],
    i: usize,
    peds: &[Ped],
    vs: &[Veh],
) -> Option<Ped> {
    let a = &arrivals[i];
    let path = &walks.walks[a.route].path;
    let (p, h, _) = path.sample(0.0);
    let me = crate::dataset::Body::of(Class::Pedestrian, 0.0, 0.0).at(p, h);
    let clear_of_peds = peds
        .iter()
        .all(|q| (q.st.x - p[0]).powi(2) + (q.st.y - p[1]).powi(2) > 1.2 * 1.2);
    let clear_of_vehicles = vs
        .iter()
        .all(|v| !crate::dataset::body::Footprint::Rect(obb(v)).overlaps(&me, -0.3));
    (clear_of_peds && clear_of_vehicles).then(|| Ped {
        arrival: i,
        walk: a.route,
        s: 0.0,
        v: a.driver.v_des,
        v_des: a.driver.v_des,
        go_until: f64::NEG_INFINITY,
        st: State {
            x: p[0],
            y: p[1],
            theta: h,
            v: a.driver.v_des,
        },
        samples: Vec::new(),
    })
}

/// A pedestrian's target speed and how far its walk is cleared for crossing: it waits at
/// the kerb before a crossing until no vehicle is on it and every approaching vehicle
/// arrives well after the pedestrian has crossed, or, on a zebra crossing, can stop
/// comfortably; it keeps behind whoever walks ahead of it.
fn walk_decide(walks: &Walks, vs: &[Veh], peds: &[Ped], k: usize) -> (f64, f64) {
    let me = &peds[k];
    let mut go = me.go_until;
    let mut stop_at = f64::INFINITY;
    let zones = &walks.by_walk[me.walk];
    let zebra = walks.walks[me.walk].kind == WalkKind::Crosswalk;
    if let Some(z) = zones.iter().find(|z| z.b1 > me.s && z.b0 > go) {
        let kerb = z.b0 - PED_KERB;
        if me.s <= kerb + 0.05 && me.s + 3.0 >= kerb {
            // The whole crossing: this zone and those that follow within 20 m.
            let group: Vec<_> = zones
                .iter()
                .filter(|y| y.b0 >= z.b0 && y.b0 <= z.b0 + 20.0)
                .collect();
            let clear = group.iter().all(|y| {
                let t_ped = (y.b1 - me.s) / me.v_des.max(0.5) + 1.0;
                vs.iter().filter(|v| v.route == y.route).all(|v| {
                    let (front, rear) = (v.s + v.len / 2.0, v.s - v.len / 2.0);
                    if rear > y.a1 {
                        return true;
                    }
                    if front >= y.a0 {
                        return false;
                    }
                    let dist = y.a0 - front;
                    // Off a zebra, a vehicle standing close before the zone is about to go.
                    if !zebra && v.st.v < 0.5 && dist < 10.0 {
                        return false;
                    }
                    let t_veh = dist / v.st.v.max(0.1);
                    // On a zebra crossing a vehicle that can stop comfortably must; elsewhere
                    // pedestrians wait for a real gap.
                    let can_stop =
                        zebra && v.st.v * v.st.v / (2.0 * (dist - 1.0).max(0.1)) <= PED_STOP_DECEL;
                    can_stop || t_veh > t_ped + 1.0
                })
            });
            if clear {
                go = group.iter().map(|y| y.b1).fold(go, f64::max);
            } else {
                stop_at = kerb;
            }
        } else if me.s < kerb {
            stop_at = kerb;
        }
    }
    // Keep behind whoever is ahead within reach; crossing walkers give way by arrival.
    let (hs, hc) = me.st.theta.sin_cos();
    let mut v_max = me.v_des;
    for (j, q) in peds.iter().enumerate() {
        if j == k {
            continue;
        }
        let d = [q.st.x - me.st.x, q.st.y - me.st.y];
        let r = d[0].hypot(d[1]);
        if !(1e-9..=1.6).contains(&r) {
            continue;
        }
        let ahead = (d[0] * hc + d[1] * hs) / r;
        let same_way = (q.st.theta - me.st.theta).cos();
        if ahead < 0.2 || same_way < -0.5 {
            continue;
        }
        // Whoever the other does not see gives way; two who see each other (converging
        // walks) settle it by arrival.
        let q_sees_me = -(d[0] * q.st.theta.cos() + d[1] * q.st.theta.sin()) / r > 0.2;
        if !q_sees_me || q.arrival < me.arrival {
            if r < 1.1 {
                v_max = 0.0;
            } else {
                v_max = v_max.min(q.v);
            }
        }
    }
    // Cleared but held back before the road by a walker ahead: the clearance is stale; look
    // again at the kerb.
    let before_road = zones
        .iter()
        .filter(|z| z.b1 <= go)
        .all(|z| me.s < z.b0 - 0.3);
    if v_max == 0.0 && go > me.s && before_road {
        go = f64::NEG_INFINITY;
    }
    // A cleared walker stops before a zone that a vehicle has entered since (a queue
    // spilling back over the crossing).
    for z in zones.iter().filter(|z| z.b0 > me.s && z.b1 <= go) {
        let occupied = vs
            .iter()
            .filter(|v| v.route == z.route)
            .any(|v| v.s + v.len / 2.0 >= z.a0 && v.s - v.len / 2.0 <= z.a1);
        if occupied {
            stop_at = stop_at.min(z.b0 - 0.3);
        }
    }
    let room = stop_at - me.s - 0.05;
    let v = v_max.min((2.0 * PED_DECEL * room.max(0.0)).sqrt());
    (v, go)
}

fn walk_advance(walks: &Walks, p: &mut Ped, v_target: f64, go: f64) {
    p.go_until = go;
    let dv = (v_target - p.v).clamp(-PED_DECEL * DT, PED_ACCEL * DT);
    p.v = (p.v + dv).max(0.0);
    let path = &walks.walks[p.walk].path;
    p.s = (p.s + p.v * DT).min(path.length());
    let (q, h, _) = path.sample(p.s);
    p.st = State {
        x: q[0],
        y: q[1],
        theta: h,
        v: p.v,
    };
}

/// Keep-clear rule: an entering vehicle waits at its line while the lane beyond the
/// merge has no room for it, so that the ring never fills up with blocked entrants.
fn blocked_after(me: &Veh, i: usize, zone_end: f64, rel: &Relations, vs: &[Veh]) -> bool {
    for (j, o) in vs.iter().enumerate() {
        if j == i || o.st.v > 5.0 {
            continue;
        }
        for sh in &rel.get(me.route, o.route).shared {
            let span = sh.a1 - sh.a0;
            if o.s + o.len / 2.0 < sh.b0 || o.s - o.len / 2.0 > sh.b0 + span {
                continue;
            }
            let rear = sh.a0 + (o.s - sh.b0) - o.len / 2.0;
            if rear > me.s && rear - zone_end < me.len + 4.0 {
                return true;
            }
        }
    }
    false
}

fn advance(routes: &[RouteInfo], v: &mut Veh, a_cmd: f64) {
    let path = &routes[v.route].path;
    let a_cmd = a_cmd.clamp(A_MIN, v.drv.a_max);
    let da = (a_cmd - v.a).clamp(-JERK_DOWN * DT, JERK_UP * DT);
    v.a += da;
    if v.st.v + v.a * DT < 0.0 {
        v.a = -v.st.v / DT;
    }
    let pr = path.project([v.st.x, v.st.y], v.s - 2.0, v.s + 3.0);
    let (_, h, _) = path.sample(pr.s);
    let (_, _, k_ref) = path.sample(pr.s + v.st.v * 0.2);
    let e_y = pr.lateral;
    let e_th = wrap_pi(v.st.theta - h);
    let k_cmd = (k_ref - K_Y * e_y - K_THETA * e_th).clamp(-KAPPA_MAX, KAPPA_MAX);
    let dk = KAPPA_RATE * DT * v.st.v.max(1.0);
    v.kappa += (k_cmd - v.kappa).clamp(-dk, dk);
    v.st = rk4_step(
        v.st,
        Control {
            kappa: v.kappa,
            a: v.a,
        },
        DT,
    );
    v.st.v = v.st.v.max(0.0);
    let pr = path.project([v.st.x, v.st.y], pr.s - 1.0, pr.s + v.st.v * DT + 2.0);
    v.s = pr.s;
    if v.st.v < 0.3 {
        v.wait += DT;
    } else {
        v.wait = 0.0;
    }
}
