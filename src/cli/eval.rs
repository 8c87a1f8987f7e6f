//! `pita eval`: the paper's evaluation of models, and the bundled models' check of the
//! default job.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use pita::dataset::round;
use pita::dataset::windows::WindowConfig;
use pita::map::MapCatalog;

/// Arguments of `pita eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Model folders (with card.json), or folders holding them (e.g. models/).
    #[arg(long, num_args = 1.., default_value = "models")]
    pub models: Vec<PathBuf>,
    /// rounD data folder with the recordings the models were trained on.
    #[arg(long)]
    pub data: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Recordings to evaluate, comma-separated [default: the models' validation
    /// recordings, which must agree].
    #[arg(long, value_delimiter = ',')]
    pub recordings: Option<Vec<u32>>,
    /// Frames between window starts [default: the models' training stride].
    #[arg(long)]
    pub stride: Option<usize>,
    /// Evaluate at most this many windows, evenly spread over all of them.
    #[arg(long)]
    pub max_windows: Option<usize>,
    /// Reconstruction batch size.
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    /// Load each model's f32 training checkpoint (NAME/checkpoint/) instead of its f16
    /// model.safetensors.
    #[arg(long)]
    pub checkpoint: bool,
    /// Also write steps.csv: every step's |a| and |κ| (large: 350 rows per window and series).
    #[arg(long)]
    pub per_step: bool,
    /// Random latent draws (and about as many slider moves) per model for the generation
    /// section; 0 leaves it out.
    #[arg(long, default_value_t = 200)]
    pub draws: usize,
    /// Folder with the models' training recordings (the draws' nearest training window)
    /// [default: --data].
    #[arg(long)]
    pub train_data: Option<PathBuf>,
}

fn model_dirs(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    Ok(pita::model::catalog::model_dirs(paths)?)
}
/// `pita eval`: plans from the cards, evaluates, writes the report and prints the medians.
pub fn eval(args: &EvalArgs, catalog: &MapCatalog) -> Result<()> {
    use pita::eval::generation::{evaluate_generation, GenerationOptions};
    use pita::eval::metrics::SmootherSettings;
    use pita::eval::plan::Plan;
    use pita::eval::report::{write_report, RunInfo};
    use pita::eval::suite::{evaluate, Entry, Metric};
    use pita::model::infer::Model;
    use pita::render::DrivableMask;

    let mut entries = Vec::new();
    for dir in model_dirs(&args.models)? {
        let model = if args.checkpoint {
            Model::load_checkpoint(&dir)
        } else {
            Model::load(&dir)
        }
        .with_context(|| format!("loading model {}", dir.display()))?;
        let name = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        entries.push((dir, Entry { name, model }));
    }
    pita::eval::plan::order(&mut entries);
    let plan = Plan::new(&entries, args.recordings.as_deref(), args.stride)?;
    let recs = round::read_dir(&args.data)
        .with_context(|| format!("reading recordings in {}", args.data.display()))?;
    let windows = plan.windows(&recs, &args.data, args.max_windows)?;
    let (recordings, stride) = (plan.recordings.clone(), plan.window_stride);
    let refs: Vec<_> = windows.iter().collect();
    eprintln!(
        "evaluating {} models on {} windows of recordings {recordings:?} (stride {stride})",
        entries.len(),
        refs.len()
    );
    let pb = ProgressBar::new(1);
    pb.set_style(
        ProgressStyle::with_template("{msg:>24} [{bar:40}] {pos}/{len} {elapsed_precise}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let progress = |stage: &str, done: u64, total: u64| {
        if pb.message() != stage {
            pb.set_message(stage.to_string());
            pb.set_length(total);
        }
        pb.set_position(done);
    };
    let t0 = std::time::Instant::now();
    let (dirs, models): (Vec<PathBuf>, Vec<Entry>) = entries.into_iter().unzip();
    let ev = evaluate(
        &models,
        &refs,
        args.batch,
        &SmootherSettings::default(),
        &progress,
    )?;
    let generation = if args.draws > 0 {
        let train_recs = match &args.train_data {
            Some(d) if d != &args.data => round::read_dir(d)
                .with_context(|| format!("reading training recordings in {}", d.display()))?,
            _ => Vec::new(),
        };
        let pool = if args.train_data.as_ref().is_some_and(|d| d != &args.data) {
            &train_recs
        } else {
            &recs
        };
        let train_windows = plan.train_windows(pool);
        let train_recordings = &plan.train_recordings;
        if train_windows.is_empty() {
            eprintln!(
                "note: none of the training recordings {train_recordings:?} is in {}: the draws' \
                 novelty is not measured (give --train-data)",
                args.train_data.as_ref().unwrap_or(&args.data).display()
            );
        }
        let train_refs: Vec<_> = train_windows.iter().collect();
        let mut locations: Vec<u32> = refs.iter().map(|w| w.location_id).collect();
        locations.sort_unstable();
        locations.dedup();
        let masks = locations
            .into_iter()
            .map(|l| {
                let map = catalog
                    .load(l)
                    .with_context(|| format!("loading the map of location {l}"))?;
                Ok((l, DrivableMask::standard(&map)))
            })
            .collect::<Result<Vec<_>>>()?;
        let opts = GenerationOptions {
            draws: args.draws,
            ..Default::default()
        };
        Some(evaluate_generation(
            &models,
            &refs,
            &train_refs,
            &masks,
            &opts,
            &SmootherSettings::default(),
            &progress,
        )?)
    } else {
        None
    };
    let seconds = t0.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let run = RunInfo {
        command: std::iter::once("pita".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
        data_dir: args.data.display().to_string(),
        recordings,
        window_stride: stride,
        model_dirs: dirs.iter().map(|d| d.display().to_string()).collect(),
        seconds,
    };
    let (checks, files) = write_report(&ev, generation.as_ref(), &run, &args.out, args.per_step)
        .with_context(|| format!("writing the report into {}", args.out.display()))?;
    println!(
        "{} windows × {} models in {seconds:.1} s; medians:",
        refs.len(),
        models.len()
    );
    println!(
        "{:<14} {:>9} {:>12} {:>14} {:>12} {:>14}",
        "series", "RMSE m", "|a| m/s²", "|a| 3-pt m/s²", "|κ| 1/m", "UKF dist. m"
    );
    for s in &ev.series {
        let m = |x: Metric| pita::eval::suite::sig(s.summary(x).median);
        println!(
            "{:<14} {:>9} {:>12} {:>14} {:>12} {:>14}",
            s.name,
            if s.is_truth() {
                "—".into()
            } else {
                m(Metric::Rmse)
            },
            m(Metric::AbsAccel),
            m(Metric::AbsAccel3pt),
            m(Metric::AbsKappa),
            m(Metric::UkfDistance)
        );
    }
    if let Some(g) = &generation {
        use pita::eval::suite::sig;
        println!("\nwhat the models generate (medians; shares of trajectories or frames):");
        println!(
            "{:<14} {:<16} {:>10} {:>14} {:>11} {:>8} {:>15} {:>14}",
            "model",
            "trajectories",
            "|a| m/s²",
            "|a| 3-pt m/s²",
            "UKF dist. m",
            "on road",
            "not infeasible",
            "proj. RMSE m"
        );
        for s in &g.sets {
            println!(
                "{:<14} {:<16} {:>10} {:>14} {:>11} {:>7.1}% {:>14.1}% {:>10.1}% {:>14}",
                s.model,
                s.source.label(),
                sig(s.abs_accel),
                sig(s.abs_accel_3pt),
                sig(s.ukf_distance),
                100.0 * s.on_road,
                100.0 * s.not_infeasible,
                100.0 * s.not_infeasible_positions,
                sig(s.projection_rmse)
            );
        }
        for d in &g.diversity {
            println!(
                "{} ({}): draws' KS distance to the validation windows: speed {}, |κ| {}, turn {}; nearest training window {} m (median), {:.1} % ≥ {} m",
                d.model,
                d.sampler,
                sig(d.ks_mean_speed),
                sig(d.ks_mean_abs_kappa),
                sig(d.ks_net_turn),
                sig(d.nearest_training_rmse.median),
                100.0 * d.share_novel,
                g.options.novelty_rmse
            );
        }
    }
    println!("\nthe paper's findings:");
    for c in &checks {
        let mark = match c.holds {
            Some(true) => "holds        ",
            Some(false) => "DOES NOT HOLD",
            None => "not tested   ",
        };
        println!("  {mark}  {} ({})", c.claim, c.detail);
    }
    println!("\nwrote {} files into {}", files.len(), args.out.display());
    Ok(())
}
/// The bundled models (`models/` beside the sample): each one's reconstruction RMSE on the
/// sample's windows, so the default job exercises loading and inference end to end.
pub fn bundled_models(sample: &Path) -> Result<()> {
    use pita::model::infer::{position_rmse, Model};
    let root = sample
        .parent()
        .and_then(Path::parent)
        .map_or_else(|| PathBuf::from("models"), |p| p.join("models"));
    let recs = round::read_dir(sample)?;
    let wcfg = WindowConfig {
        stride: 50,
        ..Default::default()
    };
    let windows: Vec<_> = recs
        .iter()
        .flat_map(|r| pita::dataset::windows::recording_windows(r, &wcfg))
        .collect();
    let refs: Vec<_> = windows.iter().collect();
    println!(
        "\nbundled models in {} on {} sample windows:",
        root.display(),
        refs.len()
    );
    for name in pita::model::catalog::BUNDLED {
        let dir = root.join(name);
        if !dir.join("card.json").is_file() {
            println!("  {name:<11} not found");
            continue;
        }
        let m = Model::load(&dir).with_context(|| format!("loading model {}", dir.display()))?;
        let t0 = std::time::Instant::now();
        let out = m.reconstruct(&refs, 256)?;
        println!(
            "  {name:<11} reconstruction RMSE {:.3} m ({} windows in {:.2} s)",
            position_rmse(&refs, &out),
            refs.len(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
