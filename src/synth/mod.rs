//! Traffic synthesizer: rounD-format recordings of simulated traffic on the real lane
//! geometry of the rounD roundabouts.
//!
//! Vehicles arrive at the map's entries (Poisson), pick an exit (right, straight, left,
//! U-turn), follow an intelligent-driver-model law with curve speeds from a comfortable
//! lateral acceleration, give way at merges with gap acceptance, and are steered along
//! their lane by a path-tracking controller through the kinematic bicycle model. Boxes
//! never overlap: vehicles whose boxes would still touch are dropped and the simulation
//! is run again without them. The written positions carry a small, smooth tracking noise;
//! velocity and acceleration columns are the central differences of the written positions.

pub mod relations;
pub mod sim;
pub mod walk;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, Normal};

use crate::dataset::stats::find_overlaps;
use crate::dataset::{Class, Recording, RecordingMeta, Track, TrackFrames, TrackMeta};
use crate::geometry::Path;
use crate::kbm::DT;
use crate::map::{LaneletMap, RouteOptions, Site, Turn};

use relations::Relations;
use sim::{Arrival, Driver, Trace};
use walk::Walks;

/// Settings of one synthesized recording.
#[derive(Debug, Clone)]
pub struct SynthConfig {
    pub recording_id: u32,
    /// Recorded duration (minutes).
    pub minutes: f64,
    pub seed: u64,
    /// Vehicles entering per hour over all entries.
    pub flow_per_hour: f64,
    /// Pedestrians per hour over all walks (sidewalks, crosswalks, kerb crossings).
    pub ped_flow_per_hour: f64,
    /// Cyclists per hour over all entries (on the road lanes: the maps have no cycle lanes).
    pub bike_flow_per_hour: f64,
    /// Standard deviation of the tracking noise on positions (m).
    pub noise_std: f64,
    /// Correlation time of the tracking noise (s): the noise is white noise smoothed
    /// with a Gaussian of this width, so finite differences of positions stay plausible.
    pub noise_corr_time: f64,
    /// Simulated time before frame 0 so the recording starts with traffic (s).
    pub warmup: f64,
    /// Share of each class among arrivals.
    pub class_mix: Vec<(Class, f64)>,
    /// Turn shares (right, straight, left, U-turn) among the exits an entry can reach.
    pub turn_weights: [f64; 4],
    /// Tracks shorter than this many frames are not written.
    pub min_frames: usize,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            recording_id: 0,
            minutes: 10.0,
            seed: 0,
            flow_per_hour: 1200.0,
            ped_flow_per_hour: 0.0,
            bike_flow_per_hour: 0.0,
            noise_std: 0.03,
            noise_corr_time: 0.4,
            warmup: 60.0,
            class_mix: vec![
                (Class::Car, 0.86),
                (Class::Van, 0.07),
                (Class::Truck, 0.03),
                (Class::Bus, 0.02),
                (Class::Motorcycle, 0.02),
            ],
            turn_weights: [0.3, 0.35, 0.3, 0.05],
            min_frames: 10,
        }
    }
}

/// Why a synthesis failed.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("map {0} has no drivable route from an entry to an exit")]
    NoRoutes(String),
    #[error("invalid setting: {0}")]
    Config(String),
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
}

/// What happened during a synthesis, for reports and tests.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SynthStats {
    pub routes: usize,
    pub arrivals: usize,
    /// Arrivals dropped because their box still touched another one.
    pub dropped_for_overlap: usize,
    /// Arrivals that never entered (their entry stayed blocked to the end).
    pub never_entered: usize,
    /// Arrivals taken out because they stood in a gridlock (not written).
    pub removed_in_gridlock: usize,
    pub simulation_runs: usize,
}

/// A route with the speed profile drivers derive from its curvature.
#[derive(Debug, Clone)]
pub struct RouteInfo {
    pub route: crate::map::Route,
    pub entry: u64,
    pub exit: u64,
    pub turn: Turn,
    pub path: Path,
    /// Curve speed for a lateral acceleration of 1 m/s², limited backwards by a
    /// deceleration of 1.5 m/s² per (m/s²) of lateral acceleration; scale by √a_lat.
    unit_speed: Vec<f64>,
}

impl RouteInfo {
    fn new(r: crate::map::Route) -> RouteInfo {
        let p = r.path.clone();
        // Smooth |κ| a little more so the speed profile does not chase sample noise.
        let n = p.kappa.len();
        let mut v2: Vec<f64> = (0..n)
            .map(|i| {
                let lo = i.saturating_sub(8);
                let hi = (i + 9).min(n);
                let k = p.kappa[lo..hi].iter().map(|k| k.abs()).fold(0.0, f64::max);
                1.0 / k.max(1e-4)
            })
            .collect();
        for i in (0..n.saturating_sub(1)).rev() {
            let ds = p.s[i + 1] - p.s[i];
            v2[i] = v2[i].min(v2[i + 1] + 2.0 * 1.5 * ds);
        }
        for i in 1..n {
            let ds = p.s[i] - p.s[i - 1];
            v2[i] = v2[i].min(v2[i - 1] + 2.0 * 1.0 * ds);
        }
        RouteInfo {
            entry: r.lanelets[0],
            exit: *r.lanelets.last().unwrap_or(&0),
            turn: r.turn,
            unit_speed: v2.iter().map(|x| x.sqrt()).collect(),
            path: p,
            route: r,
        }
    }

    /// Curve speed (m/s) at arc length `s` for a driver accepting `a_lat` (m/s²).
    pub fn speed_at(&self, s: f64, a_lat: f64) -> f64 {
        self.path.interp(&self.unit_speed, s) * a_lat.sqrt()
    }
}

/// The routes the synthesizer drives on a map.
pub fn routes_for(map: &LaneletMap) -> Vec<RouteInfo> {
    map.routes(&RouteOptions::default())
        .into_iter()
        .map(RouteInfo::new)
        .collect()
}

fn normal(rng: &mut ChaCha8Rng, mean: f64, sd: f64, lo: f64, hi: f64) -> f64 {
    let n = Normal::new(mean, sd).expect("valid normal");
    n.sample(rng).clamp(lo, hi)
}

fn make_arrivals(
    routes: &[RouteInfo],
    cfg: &SynthConfig,
    speed_limit: f64,
    t_start: f64,
    duration: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<Arrival> {
    let mut entries: Vec<u64> = routes.iter().map(|r| r.entry).collect();
    entries.sort_unstable();
    entries.dedup();
    // Entries differ in demand, as real arms of a roundabout do.
    let demand: Vec<f64> = entries.iter().map(|_| rng.gen_range(0.5..1.5)).collect();
    let total: f64 = demand.iter().sum();
    let class_total: f64 = cfg.class_mix.iter().map(|c| c.1).sum();
    let mut out = Vec::new();
    for (e, d) in entries.iter().zip(&demand) {
        let rate = cfg.flow_per_hour / 3600.0 * d / total;
        let options: Vec<usize> = (0..routes.len())
            .filter(|&i| routes[i].entry == *e)
            .collect();
        let w: Vec<f64> = options
            .iter()
            .map(|&i| {
                cfg.turn_weights[match routes[i].turn {
                    Turn::Right => 0,
                    Turn::Straight => 1,
                    Turn::Left => 2,
                    Turn::UTurn => 3,
                }]
                .max(1e-3)
            })
            .collect();
        let wsum: f64 = w.iter().sum();
        let exp = Exp::new(rate.max(1e-9)).expect("positive rate");
        let mut t = t_start + exp.sample(rng);
        while t < duration {
            let mut pick = rng.gen_range(0.0..wsum);
            let mut route = options[0];
            for (k, wk) in options.iter().zip(&w) {
                if pick < *wk {
                    route = *k;
                    break;
                }
                pick -= wk;
            }
            let mut c = rng.gen_range(0.0..class_total);
            let mut class = Class::Car;
            for (cl, share) in &cfg.class_mix {
                if c < *share {
                    class = *cl;
                    break;
                }
                c -= share;
            }
            let (length, width) = match class {
                Class::Car => (
                    normal(rng, 4.5, 0.35, 3.5, 5.4),
                    normal(rng, 1.85, 0.08, 1.6, 2.05),
                ),
                Class::Van => (
                    normal(rng, 5.3, 0.4, 4.6, 6.5),
                    normal(rng, 2.0, 0.06, 1.85, 2.2),
                ),
                Class::Truck => (rng.gen_range(7.5..11.0), normal(rng, 2.5, 0.03, 2.4, 2.55)),
                Class::Bus => (rng.gen_range(11.0..12.5), normal(rng, 2.55, 0.02, 2.5, 2.6)),
                Class::Motorcycle => (
                    normal(rng, 2.1, 0.15, 1.8, 2.5),
                    normal(rng, 0.8, 0.05, 0.7, 1.0),
                ),
                _ => (
                    normal(rng, 4.5, 0.35, 3.5, 5.4),
                    normal(rng, 1.85, 0.08, 1.6, 2.05),
                ),
            };
            let heavy = matches!(class, Class::Truck | Class::Bus);
            let driver = Driver {
                v_des: speed_limit * normal(rng, if heavy { 0.85 } else { 0.95 }, 0.08, 0.7, 1.15),
                a_max: if heavy {
                    rng.gen_range(0.8..1.3)
                } else {
                    rng.gen_range(1.2..2.2)
                },
                b_comf: rng.gen_range(1.5..2.5),
                headway: rng.gen_range(1.0..1.8),
                s0: rng.gen_range(1.5..2.5),
                a_lat: if heavy {
                    rng.gen_range(1.2..1.8)
                } else {
                    rng.gen_range(1.6..2.5)
                },
                t_gap: rng.gen_range(2.8..4.0),
            };
            out.push(Arrival {
                t,
                route,
                class,
                length,
                width,
                driver,
            });
            t += exp.sample(rng);
        }
    }
    out
}

/// Shares of rounD's road users that are pedestrians and cyclists, per vehicle: rounD
/// has 13 746 road users of which 13 509 are vehicles (Krajewski et al. 2020, as cited by
/// the PITA paper), so 237 (1.7 %) are VRUs; the split between pedestrians and cyclists
/// is not published per class in the paper, so it is taken as 55 : 45.
pub const PED_PER_VEHICLE: f64 = 237.0 / 13_509.0 * 0.55;
pub const BIKE_PER_VEHICLE: f64 = 237.0 / 13_509.0 * 0.45;

/// Pedestrians (on `walks`) and cyclists (on the vehicle routes) arriving over the
/// recording, from their own random stream so that the vehicles' arrivals stay the same.
fn make_vru_arrivals(
    routes: &[RouteInfo],
    walks: &Walks,
    cfg: &SynthConfig,
    speed_limit: f64,
    t_start: f64,
    duration: f64,
) -> Vec<Arrival> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5652_555f_666c_6f77);
    let mut out = Vec::new();
    let (len, wid) = crate::dataset::body::BICYCLE_SIZE;
    if cfg.bike_flow_per_hour > 0.0 && !routes.is_empty() {
        let exp = Exp::new(cfg.bike_flow_per_hour / 3600.0).expect("positive rate");
        let mut t = t_start + exp.sample(&mut rng);
        while t < duration {
            let route = rng.gen_range(0..routes.len());
            let driver = Driver {
                v_des: normal(&mut rng, 5.0, 1.0, 3.0, 7.0).min(speed_limit),
                a_max: rng.gen_range(0.8..1.2),
                b_comf: rng.gen_range(1.5..2.5),
                headway: rng.gen_range(1.0..1.5),
                s0: rng.gen_range(1.5..2.0),
                a_lat: rng.gen_range(1.5..2.5),
                t_gap: rng.gen_range(3.0..4.0),
            };
            out.push(Arrival {
                t,
                route,
                class: Class::Bicycle,
                length: len,
                width: wid,
                driver,
            });
            t += exp.sample(&mut rng);
        }
    }
    if cfg.ped_flow_per_hour > 0.0 && !walks.walks.is_empty() {
        let exp = Exp::new(cfg.ped_flow_per_hour / 3600.0).expect("positive rate");
        let d = 2.0 * crate::dataset::body::PEDESTRIAN_RADIUS;
        let mut t = t_start + exp.sample(&mut rng);
        while t < duration {
            let walk = rng.gen_range(0..walks.walks.len());
            let v = normal(&mut rng, 1.3, 0.15, 1.0, 1.6);
            out.push(Arrival {
                t,
                route: walk,
                class: Class::Pedestrian,
                length: d,
                width: d,
                driver: Driver {
                    v_des: v,
                    a_max: 1.0,
                    b_comf: 2.5,
                    headway: 1.0,
                    s0: 0.5,
                    a_lat: 1.0,
                    t_gap: 0.0,
                },
            });
            t += exp.sample(&mut rng);
        }
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// Smooth tracking noise: white noise convolved with a unit-energy Gaussian kernel of
/// `corr` seconds, so its standard deviation is `sd`.
fn smooth_noise(n: usize, sd: f64, corr: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    if sd <= 0.0 || n == 0 {
        return vec![0.0; n];
    }
    let sigma = (corr / DT).max(0.5);
    let r = (3.0 * sigma).ceil() as usize;
    let k: Vec<f64> = (0..=2 * r)
        .map(|i| (-0.5 * ((i as f64 - r as f64) / sigma).powi(2)).exp())
        .collect();
    let norm = k.iter().map(|x| x * x).sum::<f64>().sqrt();
    let normal = Normal::new(0.0, sd).expect("valid normal");
    let white: Vec<f64> = (0..n + 2 * r).map(|_| normal.sample(rng)).collect();
    (0..n)
        .map(|i| {
            k.iter()
                .zip(&white[i..i + 2 * r + 1])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / norm
        })
        .collect()
}

fn build_track(
    recording_id: u32,
    track_id: u32,
    a: &Arrival,
    tr: &Trace,
    noise_x: &[f64],
    noise_y: &[f64],
) -> Track {
    let x: Vec<f64> = tr
        .samples
        .iter()
        .zip(noise_x)
        .map(|(s, e)| s.state.x + e)
        .collect();
    let y: Vec<f64> = tr
        .samples
        .iter()
        .zip(noise_y)
        .map(|(s, e)| s.state.y + e)
        .collect();
    let theta: Vec<f64> = tr.samples.iter().map(|s| s.state.theta).collect();
    // rounD writes VRUs without a size; their bodies come from `dataset::body`.
    let (width, length) = if a.class.is_vru() {
        (0.0, 0.0)
    } else {
        (a.width, a.length)
    };
    let f = TrackFrames::from_poses(tr.samples[0].frame, x, y, &theta, width, length);
    debug_assert!(tr.samples.iter().zip(&f.frame).all(|(s, f)| s.frame == *f));
    let initial = f.frame[0];
    let last = *f.frame.last().unwrap_or(&initial);
    Track {
        meta: TrackMeta {
            recording_id,
            track_id,
            initial_frame: initial,
            final_frame: last,
            num_frames: last - initial + 1,
            width,
            length,
            class: a.class,
        },
        frames: f,
    }
}

/// Synthesizes one recording on `map` at `site`. `progress` receives the fraction done.
pub fn synthesize(
    map: &LaneletMap,
    site: &Site,
    cfg: &SynthConfig,
    progress: &mut dyn FnMut(f64),
) -> Result<(Recording, SynthStats), SynthError> {
    if !(cfg.minutes > 0.0 && cfg.minutes <= 24.0 * 60.0) {
        return Err(SynthError::Config(format!(
            "minutes must be in (0, 1440], got {}",
            cfg.minutes
        )));
    }
    let ok = |x: f64, strict: bool| x.is_finite() && (x > 0.0 || (!strict && x == 0.0));
    if !ok(cfg.flow_per_hour, true)
        || !ok(cfg.noise_std, false)
        || !ok(cfg.warmup, false)
        || !ok(cfg.ped_flow_per_hour, false)
        || !ok(cfg.bike_flow_per_hour, false)
    {
        return Err(SynthError::Config(
            "flow must be > 0; pedestrian and cyclist flows, noise and warm-up ≥ 0".into(),
        ));
    }
    if cfg.class_mix.iter().any(|(c, _)| c.is_vru()) {
        return Err(SynthError::Config(
            "class_mix is for vehicles; pedestrians and cyclists have their own flows".into(),
        ));
    }
    let routes = routes_for(map);
    if routes.is_empty() {
        return Err(SynthError::NoRoutes(map.name.clone()));
    }
    let paths: Vec<&Path> = routes.iter().map(|r| &r.path).collect();
    let reach = map.entry_reach_counts();
    let rank = |r: usize, s: f64| {
        reach
            .get(&routes[r].route.lanelet_at(s))
            .copied()
            .unwrap_or(0)
    };
    let lanelet = |r: usize, s: f64| routes[r].route.lanelet_at(s);
    let rel = Relations::new(&paths, &rank, &lanelet);
    let duration = cfg.minutes * 60.0;
    let t_start = -cfg.warmup;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut arrivals = make_arrivals(&routes, cfg, site.speed_limit, t_start, duration, &mut rng);
    let walks = if cfg.ped_flow_per_hour > 0.0 {
        Walks::new(map, &routes)
    } else {
        Walks::none(routes.len())
    };
    // VRUs come after the vehicles: the vehicles keep their arrival indices (and with them
    // their noise streams), and an overlap drops the VRU, the later index.
    arrivals.extend(make_vru_arrivals(
        &routes,
        &walks,
        cfg,
        site.speed_limit,
        t_start,
        duration,
    ));
    let png = crate::render::background_png(map, site.ortho_px_to_meter)?;
    let mut banned = vec![false; arrivals.len()];
    let mut stats = SynthStats {
        routes: routes.len(),
        arrivals: arrivals.len(),
        ..Default::default()
    };
    let max_runs = 3;
    loop {
        stats.simulation_runs += 1;
        let run = stats.simulation_runs;
        let mut inner = |f: f64| progress(f * 0.98);
        let simulated = banned.iter().filter(|b| !**b).count();
        let traces = sim::simulate(
            &routes, &rel, &walks, &arrivals, &banned, t_start, duration, &mut inner,
        );
        let stuck: Vec<usize> = traces
            .iter()
            .filter(|t| t.stuck)
            .map(|t| t.arrival)
            .collect();
        for &a in &stuck {
            banned[a] = true;
        }
        if std::env::var_os("PITA_SYNTH_DEBUG_OVERLAPS").is_some() {
            for t in traces.iter().filter(|t| t.stuck) {
                let last = t.samples.last().map(|s| (s.frame, s.state.x, s.state.y));
                eprintln!(
                    "run {} gridlock: arrival {} ({:?}, route {}) taken out at {last:?}",
                    stats.simulation_runs,
                    t.arrival,
                    arrivals[t.arrival].class,
                    arrivals[t.arrival].route
                );
            }
        }
        stats.removed_in_gridlock =
            banned.iter().filter(|b| **b).count() - stats.dropped_for_overlap;
        let rec = assemble(site, cfg, &arrivals, &traces, &png);
        let overlaps = find_overlaps(&rec.0, 0.0);
        if overlaps.is_empty() && (stuck.is_empty() || run >= max_runs) {
            stats.never_entered = simulated.saturating_sub(traces.len());
            progress(1.0);
            return Ok((rec.0, stats));
        }
        if std::env::var_os("PITA_SYNTH_DEBUG_OVERLAPS").is_some() {
            for (a, b, f) in &overlaps {
                let (ta, tb) = (&rec.0.tracks[*a], &rec.0.tracks[*b]);
                let ia = ta.index_of_frame(*f).unwrap_or(0);
                let ib = tb.index_of_frame(*f).unwrap_or(0);
                eprintln!(
                    "run {run} overlap frame {f}: arrival {} route {} at ({:.1},{:.1}) v {:.1} / arrival {} route {} at ({:.1},{:.1}) v {:.1}",
                    rec.1[*a], arrivals[rec.1[*a]].route, ta.frames.x[ia], ta.frames.y[ia], ta.frames.lon_velocity[ia],
                    rec.1[*b], arrivals[rec.1[*b]].route, tb.frames.x[ib], tb.frames.y[ib], tb.frames.lon_velocity[ib],
                );
            }
        }
        // Drop the later arrival of each touching pair and simulate again.
        for (a, b, _) in overlaps {
            let ia = rec.1[a];
            let ib = rec.1[b];
            banned[ia.max(ib)] = true;
        }
        stats.dropped_for_overlap =
            banned.iter().filter(|b| **b).count() - stats.removed_in_gridlock;
        if run >= max_runs {
            // Last resort: remove the offenders from this run's output.
            let mut rec = rec;
            loop {
                let ov = find_overlaps(&rec.0, 0.0);
                if ov.is_empty() {
                    break;
                }
                let drop: std::collections::BTreeSet<usize> = ov
                    .iter()
                    .map(|(a, b, _)| if rec.1[*a] > rec.1[*b] { *a } else { *b })
                    .collect();
                stats.dropped_for_overlap += drop.len();
                let mut k = 0;
                rec.0.tracks.retain(|_| {
                    k += 1;
                    !drop.contains(&(k - 1))
                });
                let mut k = 0;
                rec.1.retain(|_| {
                    k += 1;
                    !drop.contains(&(k - 1))
                });
            }
            renumber(&mut rec.0);
            progress(1.0);
            return Ok((rec.0, stats));
        }
    }
}

fn renumber(rec: &mut Recording) {
    for (i, t) in rec.tracks.iter_mut().enumerate() {
        t.meta.track_id = i as u32;
    }
    rec.meta.num_tracks = rec.tracks.len() as u32;
    rec.meta.num_vrus = rec.tracks.iter().filter(|t| t.meta.class.is_vru()).count() as u32;
    rec.meta.num_vehicles = rec.meta.num_tracks - rec.meta.num_vrus;
}

/// Builds the recording from simulation traces; also returns, per track, its arrival index.
fn assemble(
    site: &Site,
    cfg: &SynthConfig,
    arrivals: &[Arrival],
    traces: &[Trace],
    png: &[u8],
) -> (Recording, Vec<usize>) {
    // Noise streams are per arrival so that dropping one vehicle leaves the others' noise.
    let mut kept: Vec<&Trace> = traces
        .iter()
        .filter(|t| !t.stuck && t.samples.len() >= cfg.min_frames)
        .collect();
    // Vehicles first, then VRUs, each by first frame: adding VRUs does not renumber vehicles.
    kept.sort_by_key(|t| {
        (
            arrivals[t.arrival].class.is_vru(),
            t.samples[0].frame,
            t.arrival,
        )
    });
    let tracks: Vec<(Track, usize)> = kept
        .iter()
        .enumerate()
        .map(|(i, tr)| {
            let mut rng = ChaCha8Rng::seed_from_u64(
                cfg.seed ^ (0x9e37_79b9_7f4a_7c15u64.wrapping_mul(tr.arrival as u64 + 1)),
            );
            let n = tr.samples.len();
            let nx = smooth_noise(n, cfg.noise_std, cfg.noise_corr_time, &mut rng);
            let ny = smooth_noise(n, cfg.noise_std, cfg.noise_corr_time, &mut rng);
            (
                build_track(
                    cfg.recording_id,
                    i as u32,
                    &arrivals[tr.arrival],
                    tr,
                    &nx,
                    &ny,
                ),
                tr.arrival,
            )
        })
        .collect();
    let (tracks, idx): (Vec<Track>, Vec<usize>) = tracks.into_iter().unzip();
    let num_vrus = tracks.iter().filter(|t| t.meta.class.is_vru()).count() as u32;
    let meta = RecordingMeta {
        recording_id: cfg.recording_id,
        location_id: site.location_id,
        frame_rate: 25.0,
        speed_limit: site.speed_limit,
        weekday: ["monday", "tuesday", "wednesday", "thursday", "friday"][(cfg.seed % 5) as usize]
            .to_string(),
        start_time: format!("{}", 8 + cfg.seed % 10),
        duration: cfg.minutes * 60.0,
        num_tracks: tracks.len() as u32,
        num_vehicles: tracks.len() as u32 - num_vrus,
        num_vrus,
        lat_location: site.lat,
        lon_location: site.lon,
        x_utm_origin: site.x_utm_origin,
        y_utm_origin: site.y_utm_origin,
        ortho_px_to_meter: site.ortho_px_to_meter,
    };
    (
        Recording {
            meta,
            tracks,
            background_png: Some(png.to_vec()),
        },
        idx,
    )
}
