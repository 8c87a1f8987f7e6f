//! The measurements of the issue "edit by intent", on recordings of a data folder with one
//! model: attribute commands, exits and scripted drags, each solved by the goal solver,
//! projected and checked as `pita generate` does, measured on the written series.
//!
//! 1. **Attributes**: for every vehicle window (one per track, centred), each continuous
//!    attribute commanded at −2, −1, +1, +2 σ from the vehicle's own value (`speed` also at
//!    ±1, ±2 m/s); a command outside the attribute's range (a negative speed or peak, an
//!    arrival outside the window) or beyond the vehicle's reach (an arrival earlier than
//!    its class's hard limits allow from anywhere, an offset wider than the ring lanes it
//!    drives) is refused by the solver and counted apart. Per window
//!    with at least two commands solved, the line of achieved against commanded change
//!    through no change (slope, R²); a window where a command fails to solve or to
//!    generate, or leaves the written variant without the attribute, is off the line;
//!    the share of windows with slope 0.8–1.2 and R² ≥ 0.9; the other attributes' mean
//!    move per commanded σ (coupled pairs left out).
//! 2. **Exit**: every other arm reachable from where the window is in the ring within the
//!    window (the solver refuses the others): the share that lands on it.
//!    Attributes and exits are measured on every `STRIDE`-th vehicle (default 10).
//! 3. **Drags**: `DRAGS` per recording (one site each), seeded, spread over all vehicles: a window, a frame 2–12 s in, a target ±3 m
//!    across or ±10 m along the path; targets a KBM cannot reach within 4 m/s² from the
//!    window's start (along: |Δs| ≤ 2 t²) are skipped. Within 0.5 m of the target; outside
//!    ±3 s of it ≤ 0.3 m RMS (along-path drags: distance to the previous path's polyline);
//!    the first second ≤ 0.1 m. A drag that fails to solve meets none of them.
//! 4. Every edit: not infeasible, on the drivable area (no more frames off it than the
//!    unedited variant), projection ≤ 0.3 m RMS.
//!
//! ```sh
//! cargo run --release --example intent_eval -- models/pita-smooth data/train 1,13,23 [DRAGS [STRIDE [CORRECTIONS]]]
//! ```

use std::path::Path;

use anyhow::{Context, Result};
use pita::attributes::{self, Attribute, Roundabout, CONTINUOUS};
use pita::check::kinematics::Tier;
use pita::check::{self, CheckOptions};
use pita::dataset::round;
use pita::edit::{self, Edit, Generated};
use pita::goal::{self, Goal};
use pita::map::MapCatalog;
use pita::model::infer::Model;
use pita::projection::Output;
use pita::render::DrivableMask;
use rand::{Rng, SeedableRng};

#[derive(Default)]
struct Guard {
    edits: usize,
    ok: usize,
    /// Edits that fail each condition: infeasible, off the road, projected > 0.3 m.
    failed: [usize; 3],
    beyond: usize,
    /// Edits passing with the road measured with the lanes that end at the map's edge
    /// continued straight on ([`Roundabout::off_road`] over the masks' 0.5 m).
    ok_continued: usize,
}

impl Guard {
    fn add(&mut self, g: &Generated, base: (usize, usize), mask: &DrivableMask, road: &Roundabout) {
        let base_off = base.0;
        self.edits += 1;
        let feasible = g.verdict.feasibility != Tier::Infeasible;
        let on_road = mask.count_off(&g.ego.xy) <= base_off;
        let close = g.ego.projection.is_some_and(|p| p.displacement_rmse <= 0.3);
        self.ok += usize::from(feasible && on_road && close);
        let on_continued = road.frames_off_road(&g.ego.xy) <= base.1;
        self.ok_continued += usize::from(feasible && on_continued && close);
        for (f, ok) in self.failed.iter_mut().zip([feasible, on_road, close]) {
            *f += usize::from(!ok);
        }
        if !on_road {
            // Off frames in a run that touches the window's end: driven beyond the map.
            let off: Vec<bool> = g.ego.xy.iter().map(|p| !mask.contains(*p)).collect();
            let tail = off.iter().rev().take_while(|o| **o).count();
            let total = off.iter().filter(|o| **o).count();
            if total - tail <= base_off {
                self.beyond += 1;
            }
        }
    }
}

fn line(xs: &[f64], ys: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let syy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
    let slope = sxy / sxx.max(1e-12);
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy).max(1e-300)
    } else {
        0.0
    };
    (slope, r2)
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model_dir = Path::new(args.first().context("MODEL")?);
    let data = Path::new(args.get(1).context("DATA")?);
    let ids: Vec<u32> = args
        .get(2)
        .context("RECORDINGS")?
        .split(',')
        .map(|s| s.parse().context("a recording id"))
        .collect::<Result<_>>()?;
    let drags: usize = args.get(3).map_or(Ok(200), |s| s.parse())?;
    let stride: usize = args.get(4).map_or(Ok(10), |s| s.parse())?;
    let model = Model::load(model_dir)?;
    let name = model_dir.file_name().unwrap().to_string_lossy().to_string();
    let space = edit::space(&model, &name)?.clone();
    let dirs = model.directions.clone().context("attributes.json")?;
    let sigma = |a: Attribute| dirs.get(a).map_or(1.0, |f| f.sigma);
    let opts = CheckOptions::default();
    // Optional: the solver's correction rounds (default: the solver's own).
    let settings = match args.get(5) {
        Some(c) => goal::Settings {
            corrections: c.parse().context("CORRECTIONS")?,
            ..goal::Settings::default()
        },
        None => goal::Settings::default(),
    };
    // The drag trade-off (target against the rest of the window) can be measured with
    // other weights: PITA_GOAL_POSITION_TOLERANCE (m), PITA_GOAL_KEEP_RMS (m),
    // PITA_GOAL_HEAD_WEIGHT (the first second's weight over the rest's); the path kept by
    // timing commands with PITA_GOAL_PATH_RMS (m; 0: not kept); the encoder's second start
    // with PITA_GOAL_ENCODER_START (0: off); the road with PITA_GOAL_ROAD_TOLERANCE (m; 0:
    // not kept) and PITA_GOAL_ROAD_SLACK (m); the wall with PITA_GOAL_RANGE (σ), the held
    // attributes with PITA_GOAL_HOLD_TOLERANCE (σ), the iterations with
    // PITA_GOAL_MAX_ITERATIONS.
    let env = |k: &str, d: f64| -> Result<f64> {
        std::env::var(k).map_or(Ok(d), |v| v.parse().with_context(|| format!("{k}={v:?}")))
    };
    let settings = goal::Settings {
        position_tolerance: env("PITA_GOAL_POSITION_TOLERANCE", settings.position_tolerance)?,
        keep_rms: env("PITA_GOAL_KEEP_RMS", settings.keep_rms)?,
        path_rms: env("PITA_GOAL_PATH_RMS", settings.path_rms)?,
        head_weight: env("PITA_GOAL_HEAD_WEIGHT", settings.head_weight)?,
        encoder_start: env("PITA_GOAL_ENCODER_START", 1.0)? != 0.0,
        road_tolerance: env("PITA_GOAL_ROAD_TOLERANCE", settings.road_tolerance)?,
        road_slack: env("PITA_GOAL_ROAD_SLACK", settings.road_slack)?,
        range: env("PITA_GOAL_RANGE", settings.range)?,
        hold_tolerance: env("PITA_GOAL_HOLD_TOLERANCE", settings.hold_tolerance)?,
        max_iterations: env("PITA_GOAL_MAX_ITERATIONS", settings.max_iterations as f64)? as usize,
        ..settings
    };
    let catalog = MapCatalog::default();
    // PITA_EVAL_LOG: a line per exit edit and drag on stderr. PITA_EVAL_PARTS: what to
    // measure, comma-separated from attributes (or single names: speed, offset, …), exits,
    // drags; default all.
    let log = std::env::var_os("PITA_EVAL_LOG").is_some();
    let parts = std::env::var("PITA_EVAL_PARTS").unwrap_or_default();
    let part = |p: &str| parts.is_empty() || parts.split(',').any(|x| x == p);

    // Per attribute: windows meeting the line, windows measured; cross moves per σ.
    let mut lines = [(0usize, 0usize); 6];
    let mut refused = [0usize; 6];
    let mut cross = [(0.0f64, 0usize); 5];
    // The same per pair: [commanded][moved].
    let mut pairs = [[(0.0f64, 0usize); 5]; 5];
    let mut guard_attr = Guard::default();
    let mut guard_by: [Guard; 6] = Default::default();
    let mut exits = (0usize, 0usize);
    let mut guard_exit = Guard::default();
    let mut drag_hits = [0usize; 4]; // target, outside, head, all three
    let mut drag_n = 0usize;
    let mut guard_drag = Guard::default();
    let t0 = std::time::Instant::now();

    for &id in &ids {
        let rec = round::read_recording(data, id)?;
        let map = catalog.load(rec.meta.location_id)?;
        let road = Roundabout::new(&map);
        let mask = DrivableMask::standard(&map);
        let vehicles: Vec<u32> = rec
            .tracks
            .iter()
            .filter(|t| t.meta.class.is_vehicle() && t.frames.len() >= model.config().t)
            .map(|t| t.meta.track_id)
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(id as u64);
        let mut todo_drags = drags;
        for (ti, &tid) in vehicles.iter().enumerate() {
            let Ok(base) = Edit::new(&model, &name, &rec, tid, None, 8) else {
                continue;
            };
            let others = check::others(&rec, Some(tid));
            let gen = |e: &Edit| {
                e.generate(&model, &space, &rec, &others, &opts, &Output::default())
                    .ok()
            };
            let Some(g0) = gen(&base) else { continue };
            let base_off = mask.count_off(&g0.ego.xy);
            let base_offs = (base_off, road.frames_off_road(&g0.ego.xy));
            let own = attributes::measure(&road, &g0.ego.xy);
            // None: refused, the command lies outside what the attribute can be.
            let solve_gen = |goals: &[Goal]| -> Option<Option<Generated>> {
                let mut e = base.clone();
                match e.solve(&model, &space, &road, &opts.limits, goals, settings) {
                    Err(edit::EditError::Goal(err @ goal::GoalError::OutOfRange { .. })) => {
                        if log {
                            eprintln!("refused rec {id:02} track {tid}: {err}");
                        }
                        None
                    }
                    Err(err) => {
                        if log {
                            eprintln!("solve rec {id:02} track {tid}: {goals:?}: {err}");
                        }
                        Some(None)
                    }
                    Ok(_) => {
                        let g =
                            e.generate(&model, &space, &rec, &others, &opts, &Output::default());
                        if let (Err(err), true) = (&g, log) {
                            eprintln!("generate rec {id:02} track {tid}: {goals:?}: {err}");
                        }
                        Some(g.ok())
                    }
                }
            };
            // 1. Attributes (every `stride`-th vehicle).
            let measured = ti % stride.max(1) == 0;
            for (slot, (a, steps)) in CONTINUOUS
                .iter()
                .map(|a| (*a, vec![-2.0, -1.0, 1.0, 2.0]))
                .chain([(Attribute::Speed, vec![-2.0, -1.0, 1.0, 2.0])])
                .enumerate()
                .filter(|(_, (a, _))| measured && (part("attributes") || part(a.name())))
            {
                let Some(v0) = own.get(a) else { continue };
                let unit = if slot == 5 { 1.0 } else { sigma(a) };
                let (mut xs, mut ys) = (vec![0.0], vec![0.0]);
                // A command that fails to solve or to generate, or whose attribute the
                // written variant no longer has, fails its window's line.
                let mut broken = false;
                for s in steps {
                    let target = v0 + s * unit;
                    let Some(g) = solve_gen(&[Goal::Attribute {
                        attribute: a,
                        value: target,
                    }]) else {
                        refused[slot] += 1;
                        continue;
                    };
                    let Some(g) = g else {
                        broken = true;
                        continue;
                    };
                    guard_attr.add(&g, base_offs, &mask, &road);
                    guard_by[slot].add(&g, base_offs, &mask, &road);
                    if log {
                        let off: Vec<f64> = g.ego.xy.iter().map(|p| road.off_road(*p)).collect();
                        let (jmax, dmax) = off.iter().enumerate().fold((0, 0.0f64), |m, (j, d)| {
                            if *d > m.1 {
                                (j, *d)
                            } else {
                                m
                            }
                        });
                        eprintln!(
                            "attr rec {id:02} track {tid} {a} {s:+} : off(strict) {} (unedited {base_off}), off(continued) {} (unedited {}), max {dmax:.2} m at {jmax}, feasibility {:?}, projected {:.3} m",
                            mask.count_off(&g.ego.xy),
                            road.frames_off_road(&g.ego.xy),
                            base_offs.1,
                            g.verdict.feasibility,
                            g.ego.projection.map_or(f64::NAN, |p| p.displacement_rmse)
                        );
                    }
                    let got = attributes::measure(&road, &g.ego.xy);
                    let Some(v) = got.get(a) else {
                        broken = true;
                        continue;
                    };
                    xs.push(s * unit);
                    ys.push(v - v0);
                    if slot < 5 {
                        for b in CONTINUOUS {
                            if b == a || a.coupled(b) {
                                continue;
                            }
                            if let (Some(b0), Some(b1)) = (own.get(b), got.get(b)) {
                                let m = ((b1 - b0) / sigma(b)).abs() / s.abs();
                                cross[a.index()].0 += m;
                                cross[a.index()].1 += 1;
                                pairs[a.index()][b.index()].0 += m;
                                pairs[a.index()][b.index()].1 += 1;
                            }
                        }
                    }
                }
                // A line through no change and at least two commands.
                if xs.len() >= 3 || broken {
                    let (slope, r2) = line(&xs, &ys);
                    if log {
                        let pairs: Vec<String> = xs
                            .iter()
                            .zip(&ys)
                            .skip(1)
                            .map(|(x, y)| format!("{x:+.2}->{y:+.2}"))
                            .collect();
                        eprintln!(
                            "line rec {id:02} track {tid} {a} slot {slot}: own {v0:.2}, slope {slope:.2}, R² {r2:.2}{}: {}",
                            if broken { " (a command failed)" } else { "" },
                            pairs.join(" ")
                        );
                    }
                    lines[slot].1 += 1;
                    lines[slot].0 +=
                        usize::from(!broken && (0.8..=1.2).contains(&slope) && r2 >= 0.9);
                }
            }
            // 2. Exits (the same vehicles).
            if measured && part("exits") && own.offset.is_some() {
                for arm in &road.arms {
                    if Some(&arm.name) == own.exit.as_ref() {
                        continue;
                    }
                    let mut e = base.clone();
                    let goals = [Goal::Exit {
                        arm: arm.name.clone(),
                    }];
                    match e.solve(&model, &space, &road, &opts.limits, &goals, settings) {
                        // Not reachable from where it is in the ring, or not in its window.
                        Err(edit::EditError::Goal(
                            goal::GoalError::NotInRing { .. }
                            | goal::GoalError::Unreachable { .. }
                            | goal::GoalError::BeyondWindow { .. },
                        )) => continue,
                        Err(_) => {
                            exits.1 += 1; // asked, and failed
                            continue;
                        }
                        Ok(_) => {}
                    }
                    let Some(g) = gen(&e) else {
                        exits.1 += 1;
                        continue;
                    };
                    guard_exit.add(&g, base_offs, &mask, &road);
                    exits.1 += 1;
                    let landed =
                        attributes::measure(&road, &g.ego.xy).exit.as_ref() == Some(&arm.name);
                    exits.0 += usize::from(landed);
                    if log {
                        let off: Vec<usize> = (0..g.ego.xy.len())
                            .filter(|&k| !mask.contains(g.ego.xy[k]))
                            .collect();
                        eprintln!(
                            "exit rec {id:02} track {tid} from {:?} to {}: landed {landed}, off {} of {} frames (unedited {base_off}), first off {:?}, last off {:?}, feasibility {:?}, projected {:.3} m",
                            own.exit, arm.name, off.len(), g.ego.xy.len(), off.first(), off.last(),
                            g.verdict.feasibility,
                            g.ego.projection.map_or(f64::NAN, |p| p.displacement_rmse)
                        );
                    }
                }
            }
            // 3. Drags, spread over the recording's vehicles.
            let left = vehicles.len() - ti;
            let here = if part("drags") {
                todo_drags.div_ceil(left.max(1))
            } else {
                0
            };
            for _ in 0..here {
                let j = rng.gen_range(50..=300usize);
                let t = j as f64 * pita::kbm::DT;
                let heading = g0.ego.headings()[j];
                let p = g0.ego.xy[j];
                let across = rng.gen_bool(0.5);
                let d: f64 = if across {
                    rng.gen_range(-3.0..=3.0)
                } else {
                    rng.gen_range(-10.0..=10.0)
                };
                if !across && d.abs() > 2.0 * t * t {
                    continue;
                }
                let at = if across {
                    [p[0] - d * heading.sin(), p[1] + d * heading.cos()]
                } else {
                    [p[0] + d * heading.cos(), p[1] + d * heading.sin()]
                };
                let frame = g0.ego.first_frame + j as u32;
                let Some(g) = solve_gen(&[Goal::Through { frame, at }]) else {
                    continue;
                };
                todo_drags = todo_drags.saturating_sub(1);
                drag_n += 1;
                // A drag that fails to solve or to generate meets none of the three.
                let Some(g) = g else { continue };
                guard_drag.add(&g, base_offs, &mask, &road);
                let q = g.ego.xy[j];
                let hit = (q[0] - at[0]).hypot(q[1] - at[1]) <= 0.5;
                let outside: Vec<usize> = (0..g.ego.xy.len())
                    .filter(|k| (*k as i64 - j as i64).abs() > 75)
                    .collect();
                let moved = if across {
                    outside
                        .iter()
                        .map(|&k| {
                            let (a, b) = (g.ego.xy[k], g0.ego.xy[k]);
                            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                        })
                        .sum::<f64>()
                } else {
                    outside
                        .iter()
                        .map(|&k| {
                            pita::geometry::distance_to_polyline(g.ego.xy[k], &g0.ego.xy).powi(2)
                        })
                        .sum::<f64>()
                };
                let moved = (moved / outside.len().max(1) as f64).sqrt();
                let head = ((0..25)
                    .map(|k| {
                        let (a, b) = (g.ego.xy[k], g0.ego.xy[k]);
                        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
                    })
                    .sum::<f64>()
                    / 25.0)
                    .sqrt();
                let (o, h) = (moved <= 0.3, head <= 0.1);
                if log {
                    let miss = (q[0] - at[0]).hypot(q[1] - at[1]);
                    eprintln!("drag rec {id:02} track {tid} t {t:.2} s {} {d:+.2} m: miss {miss:.3} m, outside {moved:.3} m, head {head:.3} m", if across { "across" } else { "along" });
                }
                drag_hits[0] += usize::from(hit);
                drag_hits[1] += usize::from(o);
                drag_hits[2] += usize::from(h);
                drag_hits[3] += usize::from(hit && o && h);
            }
        }
        eprintln!(
            "recording {id:02}: {} vehicles done, {:.0} s",
            vehicles.len(),
            t0.elapsed().as_secs_f64()
        );
    }
    let pct = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
    println!("model {name}, recordings {ids:?}");
    println!("| attribute | windows on the line (slope 0.8–1.2, R² ≥ 0.9) | others' move per σ | commands refused (outside the attribute's range or the vehicle's reach) | edits passing the guard (off the road) |");
    println!("|---|---:|---:|---:|---:|");
    for (slot, label) in CONTINUOUS
        .iter()
        .map(|a| a.name().to_string())
        .chain(["speed (m/s steps)".to_string()])
        .enumerate()
    {
        let (ok, n) = lines[slot];
        let c = if slot < 5 {
            let (s, k) = cross[slot];
            format!("{:.3} σ", s / k.max(1) as f64)
        } else {
            "—".into()
        };
        let g = &guard_by[slot];
        println!(
            "| {label} | {:.1} % of {n} | {c} | {} | {:.1} % of {} ({}, {} only beyond the map's lanes) |",
            pct(ok, n),
            refused[slot],
            pct(g.ok, g.edits),
            g.edits,
            g.failed[1],
            g.beyond
        );
    }
    println!("others' move per commanded σ, pair by pair (— : coupled, not counted):");
    println!(
        "| commanded \\ moved | {} |",
        CONTINUOUS.map(|a| a.name()).join(" | ")
    );
    println!("|---|{}", "---:|".repeat(5));
    for a in CONTINUOUS {
        let row: Vec<String> = CONTINUOUS
            .iter()
            .map(|b| {
                let (s, k) = pairs[a.index()][b.index()];
                if k == 0 {
                    "—".to_string()
                } else {
                    format!("{:.2}", s / k as f64)
                }
            })
            .collect();
        println!("| {} | {} |", a.name(), row.join(" | "));
    }
    println!(
        "exit: {:.1} % of {} asks landed on the asked arm",
        pct(exits.0, exits.1),
        exits.1
    );
    println!(
        "drags: {drag_n}: within 0.5 m {:.1} %, outside ±3 s ≤ 0.3 m {:.1} %, first second ≤ 0.1 m {:.1} %, all three {:.1} %",
        pct(drag_hits[0], drag_n),
        pct(drag_hits[1], drag_n),
        pct(drag_hits[2], drag_n),
        pct(drag_hits[3], drag_n)
    );
    for (label, g) in [
        ("attribute edits", &guard_attr),
        ("exit edits", &guard_exit),
        ("drags", &guard_drag),
    ] {
        println!(
            "{label}: {:.1} % of {} not infeasible, on the drivable area and projected ≤ 0.3 m RMS (failing: infeasible {}, off the road {}, projected > 0.3 m {})",
            pct(g.ok, g.edits),
            g.edits,
            g.failed[0],
            g.failed[1],
            g.failed[2]
        );
        println!(
            "  of those off the road, off only at the window's end (beyond the map's lanes): {}",
            g.beyond
        );
        println!(
            "  passing with the lanes that end at the map's edge continued straight on: {:.1} %",
            pct(g.ok_continued, g.edits)
        );
    }
    println!("wall time {:.0} s", t0.elapsed().as_secs_f64());
    Ok(())
}
