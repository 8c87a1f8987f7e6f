//! The paper's evaluation over a set of windows: every model's reconstruction and the
//! ground truth through the three metrics, their distributions, and the paper's
//! qualitative findings as checks.

use rayon::prelude::*;
use serde::Serialize;

use super::metrics::{control_effort, rmse, smoothness, three_point_accel, SmootherSettings};
use crate::dataset::stats::Sorted;
use crate::dataset::windows::Window;
use crate::kbm::DT;
use crate::model::infer::{InferError, Model};
use crate::model::Variant;

/// Errors of an evaluation run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error("no windows to evaluate")]
    NoWindows,
    #[error("model {model}: {source}")]
    Infer {
        model: String,
        #[source]
        source: InferError,
    },
}

/// A model under evaluation, under the name the report uses.
pub struct Entry {
    pub name: String,
    pub model: Model,
}

/// The metrics of one trajectory (a model's reconstruction of one window, or the window).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryMetrics {
    /// Position RMSE against the ground truth (m); 0 for the ground truth itself.
    pub rmse: f64,
    /// Mean and median over the steps of |a| (m/s²) a KBM needs to follow the positions.
    pub mean_abs_accel: f64,
    pub median_abs_accel: f64,
    /// Mean and median over the steps of |κ| (1/m).
    pub mean_abs_kappa: f64,
    pub median_abs_kappa: f64,
    /// Mean distance (m) of the positions to their UKF + RTS smoothed path; NaN where the
    /// filter failed (counted in [`Series::ukf_failures`]).
    pub ukf_distance: f64,
}

/// The per-step values of a series, pooled over its trajectories.
#[derive(Debug, Clone, Default)]
pub struct PooledSteps {
    /// |a| (m/s²), central of central differences.
    pub abs_accel: Vec<f32>,
    /// |κ| (1/m).
    pub abs_kappa: Vec<f32>,
    /// |a| (m/s²), three-point stencil (interior steps).
    pub abs_accel_3pt: Vec<f32>,
}

/// One model's (or the ground truth's) results over all windows.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    /// None for the ground truth.
    pub variant: Option<Variant>,
    /// One per window, in window order.
    pub trajectories: Vec<TrajectoryMetrics>,
    /// |a| (m/s²) and |κ| (1/m) of every step of every trajectory, pooled (the paper's box
    /// plots).
    pub abs_accel: Vec<f32>,
    pub abs_kappa: Vec<f32>,
    /// |a| (m/s²) of every interior step from the three-point stencil, pooled.
    pub abs_accel_3pt: Vec<f32>,
    /// Trajectories whose smoother failed (non-finite or non-positive-definite covariance).
    pub ukf_failures: usize,
    /// Positions of the example window (window frame, m).
    pub example: Vec<[f64; 2]>,
    /// Whether the model is one of the paper's (raw output head, central differences):
    /// only those enter the paper's findings.
    pub paper: bool,
    /// The distribution of each metric, in [`Metric::ALL`] order, computed once by
    /// [`Series::new`] (sorting 10⁶ pooled steps per call is not free).
    summaries: [Summary; 5],
}

impl Series {
    /// A series with its metric distributions.
    pub fn new(
        name: String,
        variant: Option<Variant>,
        trajectories: Vec<TrajectoryMetrics>,
        steps: PooledSteps,
        ukf_failures: usize,
        example: Vec<[f64; 2]>,
    ) -> Series {
        let PooledSteps {
            abs_accel,
            abs_kappa,
            abs_accel_3pt,
        } = steps;
        let summaries = Metric::ALL.map(|m| {
            Summary::of(match m {
                Metric::Rmse => trajectories.iter().map(|t| t.rmse).collect(),
                Metric::AbsAccel => abs_accel.iter().map(|&x| x as f64).collect(),
                Metric::AbsKappa => abs_kappa.iter().map(|&x| x as f64).collect(),
                Metric::AbsAccel3pt => abs_accel_3pt.iter().map(|&x| x as f64).collect(),
                Metric::UkfDistance => trajectories.iter().map(|t| t.ukf_distance).collect(),
            })
        });
        Series {
            name,
            variant,
            trajectories,
            abs_accel,
            abs_kappa,
            abs_accel_3pt,
            ukf_failures,
            example,
            paper: true,
            summaries,
        }
    }

    /// Whether this is the ground truth.
    pub fn is_truth(&self) -> bool {
        self.variant.is_none()
    }

    /// The distribution of one metric over this series.
    pub fn summary(&self, metric: Metric) -> Summary {
        let i = Metric::ALL
            .iter()
            .position(|&m| m == metric)
            .expect("listed");
        self.summaries[i]
    }
}

/// The metrics the report shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Position RMSE per trajectory (m).
    Rmse,
    /// |a| per step (m/s²), central of central differences (the paper's).
    AbsAccel,
    /// |κ| per step (1/m).
    AbsKappa,
    /// |a| per step (m/s²), three-point stencil (sees step-to-step jitter).
    AbsAccel3pt,
    /// UKF distance per trajectory (m).
    UkfDistance,
}

impl Metric {
    pub const ALL: [Metric; 5] = [
        Metric::Rmse,
        Metric::AbsAccel,
        Metric::AbsKappa,
        Metric::AbsAccel3pt,
        Metric::UkfDistance,
    ];

    /// Short key (JSON, file names).
    pub fn key(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::AbsAccel => "abs_accel",
            Metric::AbsKappa => "abs_kappa",
            Metric::AbsAccel3pt => "abs_accel_3pt",
            Metric::UkfDistance => "ukf_distance",
        }
    }

    /// Human label with unit.
    pub fn label(self) -> &'static str {
        match self {
            Metric::Rmse => "reconstruction RMSE per trajectory (m)",
            Metric::AbsAccel => "|a| per step (m/s²)",
            Metric::AbsKappa => "|κ| per step (1/m)",
            Metric::AbsAccel3pt => "|a| per step, three-point stencil (m/s²)",
            Metric::UkfDistance => "distance to UKF-smoothed path per trajectory (m)",
        }
    }
}

/// Distribution of a sample: numpy-style (linear interpolation) percentiles, mean and
/// range. NaNs are left out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub min: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub max: f64,
    /// 5th and 95th percentiles (the box plots' whiskers: Tukey's 1.5 IQR fences reach
    /// below zero on these skewed, log-scaled samples).
    pub p5: f64,
    pub p95: f64,
}

impl Summary {
    /// The summary of `v`; all zero when it holds no finite value.
    pub fn of(v: Vec<f64>) -> Summary {
        let s = Sorted::new(v);
        let v = s.values();
        if v.is_empty() {
            return Summary::default();
        }
        let q = |p: f64| s.quantile(p);
        let (q1, median, q3) = (q(0.25), q(0.5), q(0.75));
        Summary {
            n: v.len(),
            mean: v.iter().sum::<f64>() / v.len() as f64,
            min: v[0],
            q1,
            median,
            q3,
            max: v[v.len() - 1],
            p5: q(0.05),
            p95: q(0.95),
        }
    }
}

/// Where a window comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WindowId {
    pub recording_id: u32,
    pub track_id: u32,
    pub start_frame: u32,
}

/// The outcome of [`evaluate`].
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub windows: Vec<WindowId>,
    /// The ground truth first, then the models in the order given.
    pub series: Vec<Series>,
    /// Index (into `windows`) of the example trajectory of the figures.
    pub example: usize,
    pub settings: SmootherSettings,
}

impl Evaluation {
    /// The series of a paper model of variant `v` (the first, if several share it; models
    /// with our extensions, such as a spline head, are not the paper's).
    pub fn variant(&self, v: Variant) -> Option<&Series> {
        self.series.iter().find(|s| s.variant == Some(v) && s.paper)
    }
}

/// Progress of an evaluation: a stage name, units done, units in total.
pub type ProgressFn<'a> = &'a (dyn Fn(&str, u64, u64) + Sync);

/// The example window: the one whose heading turns most between its ends (a roundabout
/// passage shows the differences between the models best).
pub fn pick_example(windows: &[&Window]) -> usize {
    let turn = |w: &Window| super::generation::net_turn(&w.xy).abs();
    windows
        .iter()
        .enumerate()
        .max_by(|a, b| turn(a.1).total_cmp(&turn(b.1)))
        .map_or(0, |(i, _)| i)
}

/// Metrics of one series of trajectories (`preds`, one per window).
fn series(
    name: &str,
    variant: Option<Variant>,
    preds: &[Vec<[f64; 2]>],
    windows: &[&Window],
    example: usize,
    settings: &SmootherSettings,
    progress: ProgressFn,
) -> Series {
    let done = std::sync::atomic::AtomicU64::new(0);
    let total = preds.len() as u64;
    let stage = format!("metrics {name}");
    type PerTrajectory = (TrajectoryMetrics, Vec<f64>, Vec<f64>, Vec<f64>, bool);
    let per: Vec<PerTrajectory> = preds
        .par_iter()
        .zip(windows.par_iter())
        .map(|(p, w)| {
            let (a, k) = control_effort(p, DT);
            let ukf = smoothness(p, DT, settings);
            let m = TrajectoryMetrics {
                rmse: rmse(p, &w.xy),
                mean_abs_accel: mean(&a),
                median_abs_accel: Summary::of(a.clone()).median,
                mean_abs_kappa: mean(&k),
                median_abs_kappa: Summary::of(k.clone()).median,
                ukf_distance: *ukf.as_ref().unwrap_or(&f64::NAN),
            };
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if d.is_multiple_of(64) || d == total {
                progress(&stage, d, total);
            }
            (m, a, k, three_point_accel(p, DT), ukf.is_err())
        })
        .collect();
    let mut trajectories = Vec::with_capacity(per.len());
    let mut steps = PooledSteps::default();
    let mut ukf_failures = 0;
    for (m, a, k, a3, failed) in per {
        trajectories.push(m);
        steps.abs_accel.extend(a.iter().map(|&x| x as f32));
        steps.abs_kappa.extend(k.iter().map(|&x| x as f32));
        steps.abs_accel_3pt.extend(a3.iter().map(|&x| x as f32));
        ukf_failures += failed as usize;
    }
    Series::new(
        name.to_string(),
        variant,
        trajectories,
        steps,
        ukf_failures,
        preds[example].clone(),
    )
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Runs the evaluation: reconstructs every window with every model (batches of `batch`)
/// and computes the metrics for them and for the ground truth.
pub fn evaluate(
    models: &[Entry],
    windows: &[&Window],
    batch: usize,
    settings: &SmootherSettings,
    progress: ProgressFn,
) -> Result<Evaluation, EvalError> {
    if windows.is_empty() {
        return Err(EvalError::NoWindows);
    }
    let example = pick_example(windows);
    let truth: Vec<Vec<[f64; 2]>> = windows.iter().map(|w| w.xy.clone()).collect();
    let mut out = vec![series(
        "ground truth",
        None,
        &truth,
        windows,
        example,
        settings,
        progress,
    )];
    drop(truth);
    for e in models {
        let stage = format!("reconstruct {}", e.name);
        let mut preds = Vec::with_capacity(windows.len());
        for chunk in windows.chunks(batch.max(1)) {
            let recs =
                e.model
                    .reconstruct(chunk, chunk.len())
                    .map_err(|source| EvalError::Infer {
                        model: e.name.clone(),
                        source,
                    })?;
            preds.extend(recs.into_iter().map(|r| r.xy));
            progress(&stage, preds.len() as u64, windows.len() as u64);
        }
        let mut s = series(
            &e.name,
            Some(e.model.config().variant),
            &preds,
            windows,
            example,
            settings,
            progress,
        );
        let cfg = e.model.config();
        s.paper = cfg.basis == crate::model::OutputBasis::Raw
            && cfg.phys_diff == crate::model::PhysDiff::Central;
        out.push(s);
    }
    Ok(Evaluation {
        windows: windows
            .iter()
            .map(|w| WindowId {
                recording_id: w.recording_id,
                track_id: w.track_id,
                start_frame: w.start_frame,
            })
            .collect(),
        series: out,
        example,
        settings: *settings,
    })
}

/// One of the paper's qualitative findings, tested on this evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// The finding, as the paper states it.
    pub claim: String,
    /// None when the models it needs are not all evaluated.
    pub holds: Option<bool>,
    /// The medians it compared.
    pub detail: String,
}

/// How much higher "far above" is: the paper's ae needs "drastically" more control input
/// than PITA; we call a median at least this many times higher far above.
pub const FAR_ABOVE: f64 = 3.0;

/// The paper's findings (Evaluation section) as checks on the medians.
pub fn paper_checks(ev: &Evaluation) -> Vec<Check> {
    use Variant::*;
    let med = |v: Variant, m: Metric| ev.variant(v).map(|s| s.summary(m).median);
    let truth = ev.series.iter().find(|s| s.is_truth());
    let fmt = |pairs: &[(&str, Option<f64>)]| {
        pairs
            .iter()
            .map(|(n, v)| match v {
                Some(v) => format!("{n} {}", sig(*v)),
                None => format!("{n} —"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let check = |claim: &str, vals: &[(&str, Option<f64>)], test: &dyn Fn(&[f64]) -> bool| {
        let all: Option<Vec<f64>> = vals.iter().map(|(_, v)| *v).collect();
        Check {
            claim: claim.to_string(),
            holds: all.map(|v| test(&v)),
            detail: fmt(vals),
        }
    };
    let increasing = |v: &[f64]| v.windows(2).all(|p| p[0] < p[1]);
    let mut out = Vec::new();
    let m = Metric::Rmse;
    out.push(check(
        "RMSE: ae < pita-rec < pita-phy < action",
        &[
            ("ae", med(Ae, m)),
            ("pita-rec", med(PitaRec, m)),
            ("pita-phy", med(PitaPhy, m)),
            ("action", med(Action, m)),
        ],
        &increasing,
    ));
    for (m, sym) in [(Metric::AbsAccel, "|a|"), (Metric::AbsKappa, "|κ|")] {
        let vals = [
            ("ae", med(Ae, m)),
            ("pita-rec", med(PitaRec, m)),
            ("pita-phy", med(PitaPhy, m)),
            ("action", med(Action, m)),
        ];
        out.push(check(
            &format!("control effort {sym}: ae far above (≥ {FAR_ABOVE}×) pita-rec"),
            &vals[..2],
            &|v| v[0] >= FAR_ABOVE * v[1],
        ));
        out.push(check(
            &format!("control effort {sym}: pita-rec > pita-phy > action"),
            &vals[1..],
            &|v| v[0] > v[1] && v[1] > v[2],
        ));
    }
    let m = Metric::UkfDistance;
    let vals = [
        ("ae", med(Ae, m)),
        ("pita-rec", med(PitaRec, m)),
        ("pita-phy", med(PitaPhy, m)),
        ("action", med(Action, m)),
    ];
    out.push(check(
        "UKF distance: highest for ae, lowest for action",
        &vals,
        &|v| v[1..].iter().all(|&x| x < v[0]) && v[..3].iter().all(|&x| x > v[3]),
    ));
    out.push(check(
        "UKF distance: pita-phy below pita-rec",
        &vals[1..3],
        &|v| v[1] < v[0],
    ));
    out.push(check(
        "UKF distance: ground truth between action and pita-phy",
        &[
            ("action", vals[3].1),
            ("ground truth", truth.map(|s| s.summary(m).median)),
            ("pita-phy", vals[2].1),
        ],
        &|v| v[0] < v[1] && v[1] < v[2],
    ));
    out
}

/// A number with 3 significant digits, for tables and checks.
pub fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_matches_numpy() {
        // numpy.percentile([1, 2, 3, 4, 100], [25, 50, 75]) = [2, 3, 4].
        let s = Summary::of(vec![4.0, 2.0, 100.0, 1.0, 3.0, f64::NAN]);
        assert_eq!((s.n, s.q1, s.median, s.q3), (5, 2.0, 3.0, 4.0));
        assert_eq!((s.min, s.max, s.mean), (1.0, 100.0, 22.0));
        // numpy.percentile([1, 2, 3, 4, 100], [5, 95]) = [1.2, 80.8].
        assert!((s.p5 - 1.2).abs() < 1e-12 && (s.p95 - 80.8).abs() < 1e-12);
        // numpy.percentile([1, 2, 3, 4], 25) = 1.75.
        assert_eq!(Summary::of(vec![1.0, 2.0, 3.0, 4.0]).q1, 1.75);
        assert_eq!(Summary::of(vec![]).n, 0);
    }

    fn fake(variant: Option<Variant>, rmse: f64, effort: f32, ukf: f64) -> Series {
        let t = TrajectoryMetrics {
            rmse,
            mean_abs_accel: effort as f64,
            median_abs_accel: effort as f64,
            mean_abs_kappa: effort as f64 / 10.0,
            median_abs_kappa: effort as f64 / 10.0,
            ukf_distance: ukf,
        };
        Series::new(
            variant.map_or("ground truth", |v| v.as_str()).into(),
            variant,
            vec![t],
            PooledSteps {
                abs_accel: vec![effort; 3],
                abs_kappa: vec![effort / 10.0; 3],
                abs_accel_3pt: vec![effort * 2.0; 3],
            },
            0,
            vec![[0.0, 0.0]],
        )
    }

    fn evaluation(series: Vec<Series>) -> Evaluation {
        Evaluation {
            windows: vec![WindowId {
                recording_id: 1,
                track_id: 2,
                start_frame: 3,
            }],
            series,
            example: 0,
            settings: SmootherSettings::default(),
        }
    }

    #[test]
    fn checks_follow_the_medians() {
        use Variant::*;
        // The paper's picture: every finding holds.
        let paper = evaluation(vec![
            fake(None, 0.0, 0.4, 0.02),
            fake(Some(Ae), 0.5, 40.0, 0.2),
            fake(Some(Action), 1.5, 0.3, 0.005),
            fake(Some(PitaRec), 0.6, 5.0, 0.1),
            fake(Some(PitaPhy), 0.9, 2.0, 0.05),
        ]);
        let c = paper_checks(&paper);
        assert_eq!(c.len(), 8);
        assert!(c.iter().all(|c| c.holds == Some(true)), "{c:#?}");
        assert_eq!(
            c[0].detail,
            "ae 0.500, pita-rec 0.600, pita-phy 0.900, action 1.50"
        );
        // pita-rec reconstructing better than ae, and ae only 2× pita-rec's effort.
        let ours = evaluation(vec![
            fake(None, 0.0, 0.4, 0.02),
            fake(Some(Ae), 1.0, 10.0, 0.2),
            fake(Some(Action), 1.5, 0.3, 0.005),
            fake(Some(PitaRec), 0.8, 5.0, 0.1),
            fake(Some(PitaPhy), 0.9, 2.0, 0.05),
        ]);
        let holds: Vec<_> = paper_checks(&ours).iter().map(|c| c.holds).collect();
        let (t, f) = (Some(true), Some(false));
        assert_eq!(holds, [f, f, t, f, t, t, t, t]);
        // Without the PITA models only the ae/action parts could be tested: none is.
        let two = evaluation(vec![
            fake(None, 0.0, 0.4, 0.02),
            fake(Some(Ae), 1.0, 10.0, 0.2),
            fake(Some(Action), 1.5, 0.3, 0.005),
        ]);
        assert!(paper_checks(&two).iter().all(|c| c.holds.is_none()));
    }

    #[test]
    fn sig_keeps_three_digits() {
        assert_eq!(sig(36.712), "36.7");
        assert_eq!(sig(0.0195), "0.0195");
        assert_eq!(sig(1234.5), "1234");
        assert_eq!(sig(1.0), "1.00");
    }
}
