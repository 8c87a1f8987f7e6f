//! What the product generates, measured as the reconstructions are: for each model, its
//! reconstructions of the validation windows, random draws of its latent distribution and
//! slider moves (±σ along the top components) from validation windows, each through the
//! paper's metrics (from positions), the drivable area, the physics check on the raw
//! decode and the KBM projection; and for the draws, whether they are as diverse as the
//! data (KS distances of speed, curvature and turn) without copying a training window.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use super::metrics::{control_effort, smoothness, three_point_accel, SmootherSettings};
use super::suite::{Entry, EvalError, Summary};
use crate::check::kinematics::Tier;
use crate::check::{self, CheckOptions, EgoTrajectory};
use crate::dataset::windows::Window;
use crate::kbm::DT;
use crate::model::infer::Reconstruction;
use crate::render::DrivableMask;
use crate::trajectory::projection::ProjectionSettings;

/// How many trajectories of each kind, and which slider moves.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerationOptions {
    /// Random draws per model, and (about) as many slider moves.
    pub draws: usize,
    /// Slider moves along the first this many components...
    pub components: usize,
    /// ...to each of these values (σ units; all other sliders at the window's code).
    pub sigmas: Vec<f64>,
    /// Seed of the draws.
    pub seed: u64,
    /// A draw counts as new when its RMSE to the nearest training window is at least this
    /// (m).
    pub novelty_rmse: f64,
}

impl Default for GenerationOptions {
    fn default() -> Self {
        GenerationOptions {
            draws: 200,
            components: 2,
            sigmas: vec![-2.0, -1.0, 1.0, 2.0],
            seed: 7,
            novelty_rmse: 0.5,
        }
    }
}

/// Where a set of trajectories comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The model's reconstruction of each validation window.
    Reconstruction,
    /// Codes drawn from the model's fitted latent distribution (`LatentSpace::sample`).
    Draw,
    /// A validation window's code moved along one of the top components.
    SliderMove,
}

impl Source {
    /// Label in tables.
    pub fn label(self) -> &'static str {
        match self {
            Source::Reconstruction => "reconstructions",
            Source::Draw => "random draws",
            Source::SliderMove => "slider moves",
        }
    }
}

/// One model's trajectories of one source, summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetMetrics {
    pub model: String,
    pub source: Source,
    pub n: usize,
    /// Medians: |a| per step from central differences (the paper's) and from the
    /// three-point stencil (m/s²), |κ| per step (1/m), UKF distance per trajectory (m).
    pub abs_accel: f64,
    pub abs_accel_3pt: f64,
    pub abs_kappa: f64,
    pub ukf_distance: f64,
    /// Share of frames whose centre is on the drivable lanelets (placed at the window's
    /// start pose; a draw where its nearest validation window starts); NaN without maps.
    pub on_road: f64,
    /// Share of trajectories the physics check does not call infeasible, judged on the
    /// raw decode (positions, and states against positions), as `--raw` would export it.
    pub not_infeasible: f64,
    /// The same for the decoded positions alone (their kinematics; the states left out).
    pub not_infeasible_positions: f64,
    /// KBM projection: median RMSE and median max displacement from the decoded
    /// positions (m); trajectories it could not project.
    pub projection_rmse: f64,
    pub projection_max: f64,
    pub projection_failures: usize,
}

/// Whether a model's random draws look like the data without copying it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diversity {
    pub model: String,
    /// How the draws were made: around the stored training codes (`anchors`, with the
    /// kernel width in σ) or from the fitted Gaussian (latent.json without anchors).
    pub sampler: String,
    /// Two-sample Kolmogorov–Smirnov distances between the draws and the validation
    /// windows: mean speed, mean |κ| (steps above 1 m/s), net heading change.
    pub ks_mean_speed: f64,
    pub ks_mean_abs_kappa: f64,
    pub ks_net_turn: f64,
    /// RMSE (m) of each draw to its nearest training window.
    pub nearest_training_rmse: Summary,
    /// Share of draws at least [`GenerationOptions::novelty_rmse`] from every training
    /// window.
    pub share_novel: f64,
    pub training_windows: usize,
}

/// The generation section of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Generation {
    pub options: GenerationOptions,
    pub sets: Vec<SetMetrics>,
    pub diversity: Vec<Diversity>,
    /// Models left out (no latent.json: nothing to draw from).
    pub skipped: Vec<String>,
}

/// Mean speed (m/s: path length over duration, the path through every fifth position so
/// that centimetre jitter does not lengthen it), mean |κ| of the path (the check's
/// curvature over ±3 m of travel) where it moves faster than 1 m/s (1/m), and net heading
/// change (rad) of a trajectory.
pub fn features(xy: &[[f64; 2]]) -> [f64; 3] {
    let coarse: Vec<[f64; 2]> = xy.iter().step_by(5).chain(xy.last()).copied().collect();
    let len: f64 = coarse
        .windows(2)
        .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]))
        .sum();
    let speed = len / (DT * xy.len().saturating_sub(1).max(1) as f64);
    let motion = crate::check::kinematics::motion_from_positions(xy, DT);
    let k: Vec<f64> = motion
        .iter()
        .filter(|m| m.speed > 1.0)
        .map(|m| m.curvature.abs())
        .collect();
    let kappa = if k.is_empty() {
        0.0
    } else {
        k.iter().sum::<f64>() / k.len() as f64
    };
    [speed, kappa, net_turn(xy)]
}

/// Net heading change (rad) along the path, from chords of 10 steps (long enough to
/// average out position noise), skipping chords shorter than 0.5 m (standing still).
pub fn net_turn(xy: &[[f64; 2]]) -> f64 {
    let pts: Vec<[f64; 2]> = xy.iter().step_by(10).copied().collect();
    let mut last: Option<f64> = None;
    let mut total = 0.0;
    for p in pts.windows(2) {
        let (dx, dy) = (p[1][0] - p[0][0], p[1][1] - p[0][1]);
        if dx.hypot(dy) < 0.5 {
            continue;
        }
        let h = dy.atan2(dx);
        if let Some(l) = last {
            let d = h - l;
            total += d.sin().atan2(d.cos());
        }
        last = Some(h);
    }
    total
}

/// The two-sample Kolmogorov–Smirnov statistic: the largest distance between the two
/// empirical distribution functions (0 for equal samples, 1 for disjoint ones).
pub fn ks_distance(a: &[f64], b: &[f64]) -> f64 {
    let mut a: Vec<f64> = a.iter().copied().filter(|x| x.is_finite()).collect();
    let mut b: Vec<f64> = b.iter().copied().filter(|x| x.is_finite()).collect();
    if a.is_empty() || b.is_empty() {
        return f64::NAN;
    }
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut d) = (0usize, 0usize, 0.0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        d = d.max((i as f64 / a.len() as f64 - j as f64 / b.len() as f64).abs());
    }
    d
}

/// The window of `pool` nearest to `xy` and its RMSE (m), in the window frame.
fn nearest(xy: &[[f64; 2]], pool: &[&Window]) -> Option<(usize, f64)> {
    let n = xy.len().max(1) as f64;
    let mut best: Option<(usize, f64)> = None;
    for (i, w) in pool.iter().enumerate() {
        let limit = best.map_or(f64::INFINITY, |(_, b)| b * b * n);
        let mut s = 0.0;
        for (p, q) in xy.iter().zip(&w.xy) {
            s += (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if s >= limit {
                break;
            }
        }
        if s < limit {
            best = Some((i, (s / n).sqrt()));
        }
    }
    best
}

/// RMSE (m) of `xy` to the nearest of `pool` (infinite for an empty pool).
pub fn nearest_rmse(xy: &[[f64; 2]], pool: &[&Window]) -> f64 {
    nearest(xy, pool).map_or(f64::INFINITY, |(_, r)| r)
}

/// Per-trajectory numbers of one set, before summarising.
struct One {
    accel: Vec<f64>,
    accel3: Vec<f64>,
    kappa: Vec<f64>,
    ukf: f64,
    on: usize,
    off: usize,
    not_infeasible: bool,
    not_infeasible_positions: bool,
    projection: Option<(f64, f64)>,
}

fn measure(
    rec: &Reconstruction,
    w: &Window,
    masks: &[(u32, DrivableMask)],
    settings: &SmootherSettings,
) -> One {
    let (accel, kappa) = control_effort(&rec.xy, DT);
    // As `--raw` would check it: placed at the window's pose, states as decoded.
    let ego = EgoTrajectory::from_decode(w, rec, w.class);
    let (on, off) = match masks.iter().find(|(l, _)| *l == w.location_id) {
        Some((_, m)) => {
            let off = m.count_off(&ego.xy);
            (ego.xy.len() - off, off)
        }
        None => (0, 0),
    };
    let opts = CheckOptions::default();
    let passes = |e: &EgoTrajectory| {
        check::check(e, &[], &opts)
            .map(|v| v.feasibility != Tier::Infeasible)
            .unwrap_or(false)
    };
    let not_infeasible = passes(&ego);
    let not_infeasible_positions = passes(&EgoTrajectory {
        heading: None,
        states_controls: None,
        ..ego.clone()
    });
    let projection = ego
        .projected(&ProjectionSettings::default())
        .ok()
        .and_then(|p| p.projection)
        .map(|r| (r.displacement_rmse, r.displacement_max));
    One {
        accel3: three_point_accel(&rec.xy, DT),
        accel,
        kappa,
        ukf: smoothness(&rec.xy, DT, settings).unwrap_or(f64::NAN),
        on,
        off,
        not_infeasible,
        not_infeasible_positions,
        projection,
    }
}

fn summarise(model: &str, source: Source, ones: &[One]) -> SetMetrics {
    let pooled = |f: &dyn Fn(&One) -> &Vec<f64>| {
        Summary::of(ones.iter().flat_map(|o| f(o).iter().copied()).collect()).median
    };
    let (on, off) = ones.iter().fold((0, 0), |(a, b), o| (a + o.on, b + o.off));
    let proj: Vec<(f64, f64)> = ones.iter().filter_map(|o| o.projection).collect();
    SetMetrics {
        model: model.to_string(),
        source,
        n: ones.len(),
        abs_accel: pooled(&|o| &o.accel),
        abs_accel_3pt: pooled(&|o| &o.accel3),
        abs_kappa: pooled(&|o| &o.kappa),
        ukf_distance: Summary::of(ones.iter().map(|o| o.ukf).collect()).median,
        on_road: if on + off == 0 {
            f64::NAN
        } else {
            on as f64 / (on + off) as f64
        },
        not_infeasible: ones.iter().filter(|o| o.not_infeasible).count() as f64
            / ones.len().max(1) as f64,
        not_infeasible_positions: ones.iter().filter(|o| o.not_infeasible_positions).count() as f64
            / ones.len().max(1) as f64,
        projection_rmse: Summary::of(proj.iter().map(|p| p.0).collect()).median,
        projection_max: Summary::of(proj.iter().map(|p| p.1).collect()).median,
        projection_failures: ones.len() - proj.len(),
    }
}

/// Runs the generation section over `windows` (validation) for every model with a
/// latent space; `train` are the training windows (the draws' novelty), `masks` the
/// drivable area per location id.
pub fn evaluate_generation(
    models: &[Entry],
    windows: &[&Window],
    train: &[&Window],
    masks: &[(u32, DrivableMask)],
    opts: &GenerationOptions,
    settings: &SmootherSettings,
    progress: super::suite::ProgressFn,
) -> Result<Generation, EvalError> {
    if windows.is_empty() {
        return Err(EvalError::NoWindows);
    }
    let mut out = Generation {
        options: opts.clone(),
        sets: Vec::new(),
        diversity: Vec::new(),
        skipped: Vec::new(),
    };
    let val_features: Vec<[f64; 3]> = windows.par_iter().map(|w| features(&w.xy)).collect();
    for e in models {
        let Some(space) = e.model.latent.as_ref() else {
            out.skipped.push(e.name.clone());
            continue;
        };
        let infer = |source| {
            move |s: InferErr| EvalError::Infer {
                model: format!("{} ({})", e.name, Source::label(source)),
                source: s,
            }
        };
        let decode =
            |codes: &[Vec<f32>], source: Source| -> Result<Vec<Reconstruction>, EvalError> {
                let mut recs = Vec::with_capacity(codes.len());
                for chunk in codes.chunks(256) {
                    recs.extend(e.model.decode_batch(chunk).map_err(infer(source))?);
                }
                Ok(recs)
            };
        let mut codes = Vec::with_capacity(windows.len());
        for chunk in windows.chunks(256) {
            codes.extend(
                e.model
                    .encode_batch(chunk)
                    .map_err(infer(Source::Reconstruction))?,
            );
        }
        let recon = decode(&codes, Source::Reconstruction)?;
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let draw_codes: Vec<Vec<f32>> = (0..opts.draws).map(|_| space.sample(&mut rng)).collect();
        let draws = decode(&draw_codes, Source::Draw)?;
        let per_window = (opts.components.min(space.k()) * opts.sigmas.len()).max(1);
        let bases = opts.draws.div_ceil(per_window).min(windows.len());
        let mut move_codes = Vec::new();
        let mut move_windows = Vec::new();
        for b in 0..bases {
            let i = b * windows.len() / bases.max(1);
            for c in 0..opts.components.min(space.k()) {
                for &s in &opts.sigmas {
                    let mut delta = vec![0.0; c + 1];
                    delta[c] = s;
                    move_codes.push(space.shift(&codes[i], &delta));
                    move_windows.push(windows[i]);
                }
            }
        }
        let moves = decode(&move_codes, Source::SliderMove)?;
        let stage = format!("generation {}", e.name);
        let total = (recon.len() + draws.len() + moves.len()) as u64;
        let done = std::sync::atomic::AtomicU64::new(0);
        let tick = || {
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if d.is_multiple_of(32) || d == total {
                progress(&stage, d, total);
            }
        };
        let run = |recs: &[Reconstruction], at: &[&Window]| -> Vec<One> {
            recs.par_iter()
                .zip(at.par_iter())
                .map(|(r, w)| {
                    let o = measure(r, w, masks, settings);
                    tick();
                    o
                })
                .collect()
        };
        // A draw is placed where the validation window nearest to it starts.
        let draw_windows: Vec<&Window> = draws
            .par_iter()
            .map(|r| nearest(&r.xy, windows).map_or(windows[0], |(i, _)| windows[i]))
            .collect();
        let r = run(&recon, windows);
        let d = run(&draws, &draw_windows);
        let m = run(&moves, &move_windows);
        out.sets
            .push(summarise(&e.name, Source::Reconstruction, &r));
        out.sets.push(summarise(&e.name, Source::Draw, &d));
        out.sets.push(summarise(&e.name, Source::SliderMove, &m));

        let draw_features: Vec<[f64; 3]> = draws.par_iter().map(|r| features(&r.xy)).collect();
        let ks = |k: usize| {
            ks_distance(
                &draw_features.iter().map(|f| f[k]).collect::<Vec<_>>(),
                &val_features.iter().map(|f| f[k]).collect::<Vec<_>>(),
            )
        };
        let nearest: Vec<f64> = draws
            .par_iter()
            .map(|r| {
                if train.is_empty() {
                    f64::NAN
                } else {
                    nearest_rmse(&r.xy, train)
                }
            })
            .collect();
        let novel = nearest.iter().filter(|&&x| x >= opts.novelty_rmse).count() as f64
            / nearest.len().max(1) as f64;
        out.diversity.push(Diversity {
            model: e.name.clone(),
            sampler: if space.anchors.is_empty() {
                "fitted Gaussian".into()
            } else {
                format!(
                    "{} anchors, kernel {} σ",
                    space.anchors.len(),
                    space.anchor_bandwidth
                )
            },
            ks_mean_speed: ks(0),
            ks_mean_abs_kappa: ks(1),
            ks_net_turn: ks(2),
            nearest_training_rmse: Summary::of(nearest),
            share_novel: if train.is_empty() { f64::NAN } else { novel },
            training_windows: train.len(),
        });
    }
    Ok(out)
}

type InferErr = crate::model::infer::InferError;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::windows::StartPose;
    use crate::dataset::Class;

    #[test]
    fn ks_distance_is_scipys_two_sample_statistic() {
        // scipy.stats.ks_2samp([1, 2, 3, 4], [3, 4, 5, 6]).statistic = 0.5
        assert_eq!(
            ks_distance(&[1.0, 2.0, 3.0, 4.0], &[3.0, 4.0, 5.0, 6.0]),
            0.5
        );
        assert_eq!(ks_distance(&[1.0, 2.0], &[1.0, 2.0]), 0.0);
        assert_eq!(ks_distance(&[1.0, 2.0], &[5.0, 6.0]), 1.0);
        // ks_2samp([0, 1, 2], [0.5, 1.5, 2.5, 3.5]).statistic = 0.5 (at 2: 1 against 1/2).
        assert_eq!(ks_distance(&[0.0, 1.0, 2.0], &[0.5, 1.5, 2.5, 3.5]), 0.5);
        // Ties across the samples: ks_2samp([1, 1, 2], [1, 2, 2]).statistic = 1/3.
        let d = ks_distance(&[1.0, 1.0, 2.0], &[1.0, 2.0, 2.0]);
        assert!((d - 1.0 / 3.0).abs() < 1e-12, "{d}");
    }

    #[test]
    fn features_read_speed_curvature_and_turn() {
        // A quarter circle of radius 20 m at 10 m/s: κ 0.05, turn π/2, speed 10.
        let (r, v) = (20.0, 10.0);
        let n = ((std::f64::consts::FRAC_PI_2 * r / v) / DT) as usize + 1;
        let xy: Vec<[f64; 2]> = (0..n)
            .map(|k| {
                let a = k as f64 * DT * v / r;
                [r * a.sin(), r * (1.0 - a.cos())]
            })
            .collect();
        let [speed, kappa, turn] = features(&xy);
        assert!((speed - v).abs() < 0.05, "{speed}");
        assert!((kappa - 1.0 / r).abs() < 2e-3, "{kappa}");
        // Between the first and the last 10-step chord (steps 5 and 65 of 79): 60 steps
        // of 0.02 rad.
        assert!((turn - 1.2).abs() < 1e-9, "{turn}");
    }

    #[test]
    fn nearest_rmse_finds_the_closest_window() {
        let mk = |dy: f64| Window {
            recording_id: 0,
            location_id: 0,
            track_id: 0,
            class: Class::Car,
            start_frame: 0,
            pose: StartPose {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            xy: (0..10).map(|k| [k as f64, dy]).collect(),
        };
        let (a, b, c) = (mk(3.0), mk(-1.0), mk(0.5));
        let xy: Vec<[f64; 2]> = (0..10).map(|k| [k as f64, 0.0]).collect();
        assert_eq!(nearest_rmse(&xy, &[&a, &b, &c]), 0.5);
        assert_eq!(nearest_rmse(&xy, &[&a]), 3.0);
    }
}
