//! The evaluation's files: `report.md` (tables, checks, figures), `metrics.json`, and
//! `trajectories.csv` (one row per model and window, enough to recompute the
//! per-trajectory metrics' tables), optionally `steps.csv` (every step's |a| and |κ|).
//! Every file is written atomically.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::generation::Generation;
use super::metrics::SmootherSettings;
use super::plots::{write_figures, PlotError};
use super::suite::{paper_checks, sig, Check, Evaluation, Metric, Summary, WindowId};
use crate::fsutil::{write_atomic, write_bytes_atomic, WriteError};

/// Format tag of metrics.json.
pub const METRICS_FORMAT: &str = "pita-eval/1";

/// What the evaluation ran on, for the report's header.
#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    /// The command line that reproduces the report.
    pub command: String,
    pub data_dir: String,
    pub recordings: Vec<u32>,
    pub window_stride: usize,
    /// Model folders, in series order (without the ground truth).
    pub model_dirs: Vec<String>,
    /// Wall-clock seconds of the evaluation (reconstruction and metrics).
    pub seconds: f64,
}

/// Errors writing the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error(transparent)]
    Plot(#[from] PlotError),
}

#[derive(Serialize)]
struct SeriesJson<'a> {
    name: &'a str,
    variant: Option<&'static str>,
    /// Pooled per-step distributions for abs_accel and abs_kappa, per trajectory for the
    /// others.
    metrics: std::collections::BTreeMap<&'static str, Summary>,
    per_trajectory_mean_abs_accel: Summary,
    per_trajectory_mean_abs_kappa: Summary,
    ukf_failures: usize,
}

#[derive(Serialize)]
struct MetricsJson<'a> {
    format: &'static str,
    run: &'a RunInfo,
    windows: usize,
    example_window: WindowId,
    smoother: SmootherSettings,
    series: Vec<SeriesJson<'a>>,
    checks: &'a [Check],
    /// What the models generate (draws, slider moves); absent when not run.
    #[serde(skip_serializing_if = "Option::is_none")]
    generation: Option<&'a Generation>,
}

/// Writes figures, report.md, metrics.json and trajectories.csv (and steps.csv when
/// `per_step`) into `dir` (created if missing), with the generation section when given;
/// returns the checks and the files written.
pub fn write_report(
    ev: &Evaluation,
    generation: Option<&Generation>,
    run: &RunInfo,
    dir: &Path,
    per_step: bool,
) -> Result<(Vec<Check>, Vec<PathBuf>), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| WriteError {
        path: dir.to_path_buf(),
        source,
    })?;
    let checks = paper_checks(ev);
    let mut files = write_figures(ev, dir)?;

    let json = MetricsJson {
        format: METRICS_FORMAT,
        run,
        windows: ev.windows.len(),
        example_window: ev.windows[ev.example],
        smoother: ev.settings,
        series: ev
            .series
            .iter()
            .map(|s| SeriesJson {
                name: &s.name,
                variant: s.variant.map(|v| v.as_str()),
                metrics: Metric::ALL
                    .iter()
                    .map(|&m| (m.key(), s.summary(m)))
                    .collect(),
                per_trajectory_mean_abs_accel: Summary::of(
                    s.trajectories.iter().map(|t| t.mean_abs_accel).collect(),
                ),
                per_trajectory_mean_abs_kappa: Summary::of(
                    s.trajectories.iter().map(|t| t.mean_abs_kappa).collect(),
                ),
                ukf_failures: s.ukf_failures,
            })
            .collect(),
        checks: &checks,
        generation,
    };
    let p = dir.join("metrics.json");
    let text = serde_json::to_string_pretty(&json).expect("metrics serialise") + "\n";
    write_bytes_atomic(&p, text.as_bytes())?;
    files.push(p);

    let p = dir.join("trajectories.csv");
    write_atomic(&p, |w| write_trajectories(ev, w))?;
    files.push(p);
    if per_step {
        let p = dir.join("steps.csv");
        write_atomic(&p, |w| write_steps(ev, w))?;
        files.push(p);
    }

    let p = dir.join("report.md");
    let mut md = markdown(ev, run, &checks);
    if let Some(g) = generation {
        md.push_str(&generation_markdown(g));
    }
    write_bytes_atomic(&p, md.as_bytes())?;
    files.push(p);
    Ok((checks, files))
}

fn write_trajectories(ev: &Evaluation, w: &mut impl Write) -> std::io::Result<()> {
    writeln!(
        w,
        "series,window,recording_id,track_id,start_frame,rmse_m,mean_abs_accel_mps2,\
         median_abs_accel_mps2,mean_abs_kappa_per_m,median_abs_kappa_per_m,ukf_distance_m"
    )?;
    for s in &ev.series {
        for (i, (t, id)) in s.trajectories.iter().zip(&ev.windows).enumerate() {
            writeln!(
                w,
                "{},{i},{},{},{},{},{},{},{},{},{}",
                s.name,
                id.recording_id,
                id.track_id,
                id.start_frame,
                t.rmse,
                t.mean_abs_accel,
                t.median_abs_accel,
                t.mean_abs_kappa,
                t.median_abs_kappa,
                t.ukf_distance
            )?;
        }
    }
    Ok(())
}

fn write_steps(ev: &Evaluation, w: &mut impl Write) -> std::io::Result<()> {
    writeln!(w, "series,window,step,abs_accel_mps2,abs_kappa_per_m")?;
    let n = ev.windows.len().max(1);
    for s in &ev.series {
        let per = s.abs_accel.len() / n;
        for (j, (a, k)) in s.abs_accel.iter().zip(&s.abs_kappa).enumerate() {
            writeln!(w, "{},{},{},{a},{k}", s.name, j / per, j % per)?;
        }
    }
    Ok(())
}

/// The report's Markdown: header, one table per metric, the checks, the figures.
pub fn markdown(ev: &Evaluation, run: &RunInfo, checks: &[Check]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# PITA evaluation\n");
    let _ = writeln!(
        md,
        "{} validation windows (350 steps, every {} frames) of recordings {:?} in `{}`, \
         {} models, {:.1} s. Reproduce with:\n\n```\n{}\n```\n",
        ev.windows.len(),
        run.window_stride,
        run.recordings,
        run.data_dir,
        run.model_dirs.len(),
        run.seconds,
        run.command
    );
    let _ = writeln!(md, "## Metrics\n");
    let _ = writeln!(
        md,
        "Quartiles are numpy's (linear interpolation). RMSE and UKF distance are per \
         trajectory; |a| and |κ| are per step, pooled over all trajectories (as in the paper's \
         box plots), from the positions alone: central differences of central differences \
         (the paper's metric) and the three-point stencil p[t+1] − 2p[t] + p[t−1] (which also \
         sees step-to-step jitter). \
         `trajectories.csv` has every trajectory's values.\n"
    );
    for m in Metric::ALL {
        let _ = writeln!(md, "### {}\n", m.label());
        let _ = writeln!(md, "| series | n | median | q1 | q3 | mean | max |");
        let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|");
        for s in &ev.series {
            if m == Metric::Rmse && s.is_truth() {
                continue;
            }
            let x = s.summary(m);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} |",
                s.name,
                x.n,
                sig(x.median),
                sig(x.q1),
                sig(x.q3),
                sig(x.mean),
                sig(x.max)
            );
        }
        let _ = writeln!(md, "\n![{}]({}.svg)\n", m.label(), m.key());
    }
    let failures: Vec<String> = ev
        .series
        .iter()
        .filter(|s| s.ukf_failures > 0)
        .map(|s| format!("{} {}", s.name, s.ukf_failures))
        .collect();
    if !failures.is_empty() {
        let _ = writeln!(
            md,
            "The smoother failed on some trajectories (left out of the UKF distance): {}.\n",
            failures.join(", ")
        );
    }
    let _ = writeln!(md, "## The paper's findings on this data\n");
    for c in checks {
        let mark = match c.holds {
            Some(true) => "holds",
            Some(false) => "**does not hold**",
            None => "not tested (models missing)",
        };
        let _ = writeln!(md, "- {}: {mark} ({})", c.claim, c.detail);
    }
    let id = ev.windows[ev.example];
    let _ = writeln!(
        md,
        "\n## Example\n\nRecording {} track {} from frame {}: the validation window that turns \
         most.\n\n![reconstruction example](reconstruction_example.svg)\n",
        id.recording_id, id.track_id, id.start_frame
    );
    let s = &ev.settings;
    let _ = writeln!(
        md,
        "## Smoother\n\nUKF (Merwe points α {}, β {}, κ {}) and RTS smoother on the state \
         [x, y, θ, v, κ, a] with KBM dynamics, κ and a random walks (σ {} 1/m and {} m/s² per \
         step), position measurements with σ {} m, σ {} on the other states per step. See \
         `pita::eval::metrics::SmootherSettings` for why.",
        s.points.alpha,
        s.points.beta,
        s.points.kappa,
        s.sigma_kappa,
        s.sigma_accel,
        s.sigma_position,
        s.sigma_state
    );
    md
}

/// The generation section of report.md.
pub fn generation_markdown(g: &Generation) -> String {
    let mut md = String::new();
    let o = &g.options;
    let _ = writeln!(
        md,
        "\n## What the models generate\n\nPer model: its reconstructions of the validation \
         windows, {} random draws of its latent distribution, and slider moves of validation \
         windows' codes to {:?} σ along each of the first {} components (one slider at a \
         time). Medians from the positions as above; the check and the projection as \
         `pita generate --raw` and `pita generate` would judge them (no other road users); \
         a draw is placed where its nearest validation window starts, for the drivable area.\n",
        o.draws, o.sigmas, o.components
    );
    let _ = writeln!(
        md,
        "| model | trajectories | n | \\|a\\| m/s² | \\|a\\| 3-point m/s² | \\|κ\\| 1/m | \
         UKF dist. m | on road | not infeasible (raw decode) | not infeasible (its positions) | projection RMSE / max m |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for s in &g.sets {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:.1} % | {:.1} % | {:.1} % | {} / {}{} |",
            s.model,
            s.source.label(),
            s.n,
            sig(s.abs_accel),
            sig(s.abs_accel_3pt),
            sig(s.abs_kappa),
            sig(s.ukf_distance),
            100.0 * s.on_road,
            100.0 * s.not_infeasible,
            100.0 * s.not_infeasible_positions,
            sig(s.projection_rmse),
            sig(s.projection_max),
            if s.projection_failures > 0 {
                format!(" ({} not projected)", s.projection_failures)
            } else {
                String::new()
            }
        );
    }
    let _ = writeln!(
        md,
        "\nDiversity of the draws: Kolmogorov–Smirnov distance to the validation windows' \
         distributions, and the RMSE of each draw to its nearest training window.\n"
    );
    let _ = writeln!(
        md,
        "| model | sampler | KS mean speed | KS mean \\|κ\\| | KS net turn | nearest training window: median RMSE m | ≥ {} m from every training window | training windows |",
        o.novelty_rmse
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|");
    for d in &g.diversity {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {:.1} % | {} |",
            d.model,
            d.sampler,
            sig(d.ks_mean_speed),
            sig(d.ks_mean_abs_kappa),
            sig(d.ks_net_turn),
            if d.training_windows == 0 {
                "— (no training windows given)".to_string()
            } else {
                sig(d.nearest_training_rmse.median)
            },
            100.0 * d.share_novel,
            d.training_windows
        );
    }
    if !g.skipped.is_empty() {
        let _ = writeln!(
            md,
            "\nWithout a latent space (no draws or moves): {}.",
            g.skipped.join(", ")
        );
    }
    md
}
