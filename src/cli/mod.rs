//! clap subcommands: argument parsing, progress bars and printing; the work is the library's.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod scenario;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use pita::dataset::windows::{count_windows, WindowConfig};
use pita::dataset::{round, stats, Class, Recording};
use pita::map::{self, MapCatalog};
use pita::model::train::{self, TrainOptions};
use pita::model::{ModelConfig, Variant};
use pita::synth::{self, SynthConfig};

/// PITA Studio: rounD recordings, a traffic synthesizer on the real rounD roundabouts,
/// and physics-informed trajectory autoencoders.
#[derive(Parser)]
#[command(name = "pita", version, about, long_about = None)]
struct Cli {
    /// JSON file mapping locationId to a CommonRoad map file or built-in map name,
    /// e.g. {"0": "my/DEU_Neuweiler-1.xml"}; overrides the built-in mapping.
    #[arg(long, global = true, value_name = "FILE")]
    map_config: Option<PathBuf>,
    #[command(subcommand)]
    command: Option<Command>,
}

impl Cli {
    /// Whether this run opens the app.
    fn is_gui(&self) -> bool {
        #[cfg(feature = "gui")]
        if matches!(self.command, Some(Command::Gui { .. })) {
            return true;
        }
        self.command.is_none()
    }
}

#[derive(Subcommand)]
enum Command {
    /// Synthesize a rounD-format recording (four files) on a real rounD map.
    Synth {
        /// Location: 0 / neuweiler, 1 / kackertstrasse, 2 / thiergarten.
        #[arg(long)]
        location: String,
        /// Recorded minutes.
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
        /// Random seed; the same seed gives the same recording.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// recordingId, the NN of the file names.
        #[arg(long, default_value_t = 0)]
        recording_id: u32,
        /// Vehicles entering per hour, all entries together [default: the site's,
        /// 1500 at Neuweiler, 900 at Kackertstrasse and Thiergarten].
        #[arg(long)]
        flow: Option<f64>,
        /// Pedestrians per hour on the site's sidewalks and crossings [default: rounD's
        /// share, 1.0 % of the vehicle flow: 14 at Neuweiler, 9 elsewhere]. 0: none.
        #[arg(long)]
        ped_flow: Option<f64>,
        /// Cyclists per hour on the road lanes [default: rounD's share, 0.8 % of the
        /// vehicle flow: 12 at Neuweiler, 7 elsewhere]. 0: none.
        #[arg(long)]
        bike_flow: Option<f64>,
        /// Standard deviation of the smooth position noise (m).
        #[arg(long, default_value_t = 0.03)]
        noise: f64,
        /// Overwrite an existing recording with the same id.
        #[arg(long)]
        force: bool,
    },
    /// Summarise the recordings in a rounD data folder.
    Info {
        /// Folder with NN_tracks.csv, NN_tracksMeta.csv, NN_recordingMeta.csv files.
        dir: PathBuf,
        /// Window length in frames, for the window count.
        #[arg(long, default_value_t = 350)]
        window: usize,
        /// Window stride in frames.
        #[arg(long, default_value_t = 25)]
        stride: usize,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Also check motion quality per location: track lengths, speeds, accelerations
        /// and curvatures recovered from positions, box overlaps, frames off the road.
        #[arg(long)]
        stats: bool,
    },
    /// Train an autoencoder (ae, action, pita-rec, pita-phy) on the recordings in a folder.
    Train {
        /// ae | action | pita-rec | pita-phy.
        #[arg(long)]
        variant: String,
        /// rounD data folder (all recordings in it are used; split by recording).
        #[arg(long)]
        data: PathBuf,
        #[arg(long, default_value_t = 30)]
        epochs: usize,
        /// Model folder to write (model.safetensors + card.json), e.g. models/ae.
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value_t = 256)]
        batch: usize,
        /// AdamW learning rate (peak; cosine decay to --final-lr-ratio of it).
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
        /// Learning rate at the last step as a share of --lr (1 = constant).
        #[arg(long, default_value_t = 0.01)]
        final_lr_ratio: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Share of recordings held out for validation.
        #[arg(long, default_value_t = 0.2)]
        validation: f64,
        /// Frames between window starts.
        #[arg(long, default_value_t = 25)]
        stride: usize,
        /// PITA's w1..w6 as six comma-separated numbers (ẋ, ẏ, θ̇, v̇ residuals, ‖κ‖², ‖a‖²)
        /// instead of the calibration on the first batch.
        #[arg(long, value_delimiter = ',')]
        phys_weights: Option<Vec<f64>>,
        /// PITA: also apply the physics loss, times W, to decodes of codes mixed from the
        /// batch's (between two codes and a quarter beyond), keeping the decoder physical
        /// where sliders and random draws go.
        #[arg(long, value_name = "W")]
        mix_physics: Option<f64>,
        /// Stop after this epoch of the planned --epochs (continue later with --resume).
        #[arg(long)]
        stop_after: Option<usize>,
        /// Continue from the checkpoint in --out.
        #[arg(long)]
        resume: bool,
        /// A small network of the same shape (quick checks, not the paper's size).
        #[arg(long)]
        tiny: bool,
        /// Decoder output head: raw (the paper's, one value per step) or spline (cubic
        /// B-spline coefficients per series, knots every --knot-spacing steps; smooth by
        /// construction).
        #[arg(long, default_value = "raw", value_parser = ["raw", "spline"])]
        basis: String,
        /// Steps between spline knots (--basis spline).
        #[arg(long, default_value_t = 10)]
        knot_spacing: usize,
        /// PITA's physics-loss differences: central (the paper's) or staggered (forward
        /// difference against the trapezoidal mean; sees step-to-step jitter).
        #[arg(long, default_value = "central", value_parser = ["central", "staggered"])]
        phys_diff: String,
    },
    /// Open PITA Studio (the desktop app) on a rounD folder [default: the bundled sample].
    #[cfg(feature = "gui")]
    Gui {
        #[arg(long)]
        data: Option<PathBuf>,
        /// Folder of model folders [default: models/ here or beside the crate].
        #[arg(long)]
        models: Option<PathBuf>,
        /// Model selected at start (when no saved session).
        #[arg(long, default_value = pita::model::DEFAULT_MODEL)]
        model: String,
        /// Open this recording at start (instead of the saved session).
        #[arg(long)]
        recording: Option<u32>,
        /// And select this vehicle.
        #[arg(long, requires = "recording")]
        track: Option<u32>,
    },
    /// Fit and store each model's latent PCA (latent.json: the sliders' axes and σ).
    Latent(scenario::LatentArgs),
    /// Generate one scenario: a track's encoding moved by latent sliders and a time
    /// shift, checked, and exported (json, csv, round, commonroad, openscenario).
    Generate(scenario::GenerateArgs),
    /// Search the latent space for edge cases (collision, near miss, TTC below a bound)
    /// within the hard limits; writes each found scenario and a ranked manifest.
    Mine(scenario::MineArgs),
    /// Join the manifests of `pita mine --shard I/N` runs.
    Merge(scenario::MergeArgs),
    /// Measure training samples/s of each variant at the paper's size and the one-sample
    /// decode latency (compare with `python3 benches/train_torch.py`).
    Bench {
        /// Variants to measure, comma-separated.
        #[arg(long, default_value = "ae,action,pita-rec")]
        variants: String,
        #[arg(long, default_value_t = 256)]
        batch: usize,
        /// Timed training steps per variant (after 2 untimed ones).
        #[arg(long, default_value_t = 10)]
        steps: usize,
        /// Timed decodes per variant (the median is reported).
        #[arg(long, default_value_t = 200)]
        decodes: usize,
        /// Write the results as JSON to this file as well.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Evaluate models as in the paper: reconstruction RMSE, control effort, UKF
    /// smoothness, on the validation windows; writes figures, report.md, metrics.json and
    /// trajectories.csv.
    Eval(EvalArgs),
    /// Check a trajectory: KBM limits (feasible / aggressive / infeasible), contacts with
    /// the recording's other vehicles, closest approach, time to collision, PET.
    Check {
        /// rounD data folder.
        #[arg(long)]
        data: PathBuf,
        /// recordingId.
        #[arg(long)]
        recording: u32,
        /// trackId of the ego (its recorded trajectory, or the one --trajectory replaces).
        #[arg(long)]
        track: u32,
        /// CSV with columns frame, x, y [, heading in degrees] that replaces the track.
        #[arg(long)]
        trajectory: Option<PathBuf>,
        /// JSON file replacing limit values, e.g. {"car": {"speed": {"aggressive": 13.9}}}.
        #[arg(long)]
        limits: Option<PathBuf>,
        /// Print the verdict as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Render a recording frame over its map to a PNG (road users with trails: vehicles and
    /// cyclists as boxes, pedestrians as discs).
    Snapshot {
        dir: PathBuf,
        #[arg(long)]
        recording: u32,
        #[arg(long, default_value_t = 0)]
        frame: u32,
        /// Trail length in frames.
        #[arg(long, default_value_t = 75)]
        trail: u32,
        /// Pixels per metre.
        #[arg(long, default_value_t = 6.0)]
        scale: f64,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(clap::Args)]
struct EvalArgs {
    /// Model folders (with card.json), or folders holding them (e.g. models/).
    #[arg(long, num_args = 1.., default_value = "models")]
    models: Vec<PathBuf>,
    /// rounD data folder with the recordings the models were trained on.
    #[arg(long)]
    data: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "report")]
    out: PathBuf,
    /// Recordings to evaluate, comma-separated [default: the models' validation
    /// recordings, which must agree].
    #[arg(long, value_delimiter = ',')]
    recordings: Option<Vec<u32>>,
    /// Frames between window starts [default: the models' training stride].
    #[arg(long)]
    stride: Option<usize>,
    /// Evaluate at most this many windows, evenly spread over all of them.
    #[arg(long)]
    max_windows: Option<usize>,
    /// Reconstruction batch size.
    #[arg(long, default_value_t = 256)]
    batch: usize,
    /// Load each model's f32 training checkpoint (NAME/checkpoint/) instead of its f16
    /// model.safetensors.
    #[arg(long)]
    checkpoint: bool,
    /// Also write steps.csv: every step's |a| and |κ| (large: 350 rows per window and series).
    #[arg(long)]
    per_step: bool,
    /// Random latent draws (and about as many slider moves) per model for the generation
    /// section; 0 leaves it out.
    #[arg(long, default_value_t = 200)]
    draws: usize,
    /// Folder with the models' training recordings (the draws' nearest training window)
    /// [default: --data].
    #[arg(long)]
    train_data: Option<PathBuf>,
}

/// Entry point of the binary: errors are printed with their context chain, exit code 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // Text commands end quietly on a closed pipe (`pita info … | head`), as Unix tools do;
    // the app (no subcommand, or `gui`) keeps Rust's default for its display connections.
    // SAFETY: before any thread exists; SIG_DFL is always a valid disposition for SIGPIPE.
    #[cfg(unix)]
    if !cli.is_gui() {
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn catalog(cli: &Cli) -> Result<MapCatalog> {
    match &cli.map_config {
        Some(p) => Ok(MapCatalog::with_overrides(p)?),
        None => Ok(MapCatalog::default()),
    }
}

/// The bundled models: `models/` under the working directory, else under the crate.
#[cfg(feature = "gui")]
fn models_dir() -> PathBuf {
    let local = PathBuf::from("models");
    if local.is_dir() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
    }
}

/// Runs the app until its window closes.
#[cfg(feature = "gui")]
fn gui(
    data: &Path,
    models: Option<&Path>,
    model: &str,
    select: Option<(u32, Option<u32>)>,
) -> Result<()> {
    let args = pita::app::AppArgs {
        data: pita::files::Files::dir(data),
        models: pita::files::Files::dir(models.map_or_else(models_dir, Path::to_path_buf)),
        default_model: model.to_string(),
        restore: true,
        select,
    };
    pita::app::run_native(args).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The bundled sample: `assets/sample` under the working directory, else under the crate.
fn sample_dir() -> PathBuf {
    let local = PathBuf::from("assets/sample");
    if local.is_dir() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample")
    }
}

fn run(cli: Cli) -> Result<()> {
    let cat = catalog(&cli)?;
    match cli.command {
        None => {
            let dir = sample_dir();
            #[cfg(feature = "gui")]
            {
                eprintln!(
                    "opening PITA Studio on the bundled sample {} (`pita --help` lists the commands)",
                    dir.display()
                );
                match gui(&dir, None, pita::model::DEFAULT_MODEL, None) {
                    Ok(()) => return Ok(()),
                    Err(e) => {
                        eprintln!("the app could not open ({e:#}); summarising the sample instead")
                    }
                }
            }
            eprintln!(
                "no subcommand: summarising the bundled sample {} (see `pita --help`)",
                dir.display()
            );
            info(&dir, 350, 25, false, false, &cat)?;
            bundled_models(&dir)
        }
        #[cfg(feature = "gui")]
        Some(Command::Gui {
            data,
            models,
            model,
            recording,
            track,
        }) => gui(
            &data.unwrap_or_else(sample_dir),
            models.as_deref(),
            &model,
            recording.map(|r| (r, track)),
        ),
        Some(Command::Eval(args)) => eval(&args, &cat),
        Some(Command::Latent(args)) => scenario::latent(&args),
        Some(Command::Generate(args)) => scenario::generate(&args, &cat),
        Some(Command::Mine(args)) => scenario::mine(&args, &cat),
        Some(Command::Merge(args)) => scenario::merge(&args),
        Some(Command::Check {
            data,
            recording,
            track,
            trajectory,
            limits,
            json,
        }) => check(
            &data,
            recording,
            track,
            trajectory.as_deref(),
            limits.as_deref(),
            json,
        ),
        Some(Command::Info {
            dir,
            window,
            stride,
            json,
            stats,
        }) => info(&dir, window, stride, json, stats, &cat),
        Some(Command::Synth {
            location,
            minutes,
            seed,
            out,
            recording_id,
            flow,
            ped_flow,
            bike_flow,
            noise,
            force,
        }) => {
            let site = map::site_by_name(&location).with_context(|| {
                format!("unknown location '{location}' (use 0/neuweiler, 1/kackertstrasse, 2/thiergarten)")
            })?;
            let lanelets = cat
                .load(site.location_id)
                .with_context(|| format!("loading the map of location {}", site.location_id))?;
            let existing = out.join(format!("{recording_id:02}_tracks.csv"));
            if existing.exists() && !force {
                bail!(
                    "{} exists; pass --force to overwrite recording {recording_id:02}",
                    existing.display()
                );
            }
            let cfg = SynthConfig {
                recording_id,
                minutes,
                seed,
                flow_per_hour: flow.unwrap_or(site.default_flow),
                ped_flow_per_hour: ped_flow
                    .unwrap_or(flow.unwrap_or(site.default_flow) * synth::PED_PER_VEHICLE),
                bike_flow_per_hour: bike_flow
                    .unwrap_or(flow.unwrap_or(site.default_flow) * synth::BIKE_PER_VEHICLE),
                noise_std: noise,
                ..Default::default()
            };
            let pb = ProgressBar::new(1000);
            pb.set_style(
                ProgressStyle::with_template(
                    "{msg:>12} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            pb.set_message(site.map_name.trim_start_matches("DEU_").to_string());
            let t0 = std::time::Instant::now();
            let (rec, stats) = synth::synthesize(&lanelets, site, &cfg, &mut |f| {
                pb.set_position((f * 1000.0) as u64)
            })?;
            pb.finish_and_clear();
            let sim_s = t0.elapsed().as_secs_f64();
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            round::write_recording(&out, &rec).with_context(|| {
                format!("writing recording {recording_id:02} to {}", out.display())
            })?;
            let count = |c: Class| rec.tracks.iter().filter(|t| t.meta.class == c).count();
            println!(
                "wrote {}/{:02}_*: {} tracks ({} pedestrians, {} cyclists), {} rows, {:.0} s \
                 recorded, simulated in {:.1} s ({} routes, {} arrivals, {} dropped for overlap, \
                 {} removed in gridlock, {} simulation runs)",
                out.display(),
                recording_id,
                rec.tracks.len(),
                count(Class::Pedestrian),
                count(Class::Bicycle),
                rec.num_rows(),
                rec.meta.duration,
                sim_s,
                stats.routes,
                stats.arrivals,
                stats.dropped_for_overlap,
                stats.removed_in_gridlock,
                stats.simulation_runs
            );
            Ok(())
        }
        Some(Command::Train {
            variant,
            data,
            epochs,
            out,
            batch,
            lr,
            final_lr_ratio,
            seed,
            validation,
            stride,
            phys_weights,
            mix_physics,
            stop_after,
            resume,
            tiny,
            basis,
            knot_spacing,
            phys_diff,
        }) => {
            let v = Variant::parse(&variant).with_context(|| {
                format!("unknown variant '{variant}' (use ae, action, pita-rec, pita-phy)")
            })?;
            let recs = round::read_dir(&data)
                .with_context(|| format!("reading recordings in {}", data.display()))?;
            let mut config = if tiny {
                ModelConfig::tiny(v, 350)
            } else {
                ModelConfig::paper(v)
            };
            if basis == "spline" {
                config.basis = pita::model::OutputBasis::Spline { knot_spacing };
            }
            config.phys_diff = pita::model::PhysDiff::parse(&phys_diff)
                .with_context(|| format!("unknown --phys-diff '{phys_diff}'"))?;
            config
                .validate()
                .map_err(|e| anyhow::anyhow!("model configuration: {e}"))?;
            let mut opts = TrainOptions::new(config, out.clone());
            opts.epochs = epochs;
            opts.batch_size = batch;
            opts.learning_rate = lr;
            opts.final_lr_ratio = final_lr_ratio;
            opts.seed = seed;
            opts.validation_ratio = validation;
            opts.window_stride = stride;
            opts.resume = resume;
            opts.stop_after = stop_after;
            opts.mix_physics = mix_physics;
            opts.phys_weights = match phys_weights.as_deref() {
                None => None,
                Some(&[a, b, c, d, e, f]) => Some([a, b, c, d, e, f]),
                Some(w) => bail!("--phys-weights takes six numbers, got {}", w.len()),
            };
            let pb = ProgressBar::new(1);
            pb.set_style(
                ProgressStyle::with_template(
                    "{bar:30} {pos}/{len} steps {elapsed_precise} eta {eta} {msg}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            let card = train::train(&recs, &data, &opts, &mut |p| {
                pb.set_length(p.max_steps);
                pb.set_position(p.step);
                let phy = p
                    .phy
                    .map(|t| format!(" phy [{}]", t.map(|x| format!("{x:.3e}")).join(" ")))
                    .unwrap_or_default();
                pb.set_message(format!(
                    "epoch {}/{} loss {:.4e} rec {:.3} m²{phy} α {:.3} {:.0} samples/s",
                    p.epoch, p.epochs, p.total, p.rec, p.alpha, p.samples_per_s
                ));
                if let Some((vt, vr)) = p.validation {
                    let line = format!(
                        "epoch {:>3}/{}: train {:.4e} (rec {:.3} m²), validation {:.4e} (rec {:.3} m²), {:.0} samples/s",
                        p.epoch, p.epochs, p.total, p.rec, vt, vr, p.samples_per_s
                    );
                    if pb.is_hidden() {
                        eprintln!("{line}");
                    } else {
                        pb.println(line);
                    }
                }
            })?;
            pb.finish_and_clear();
            let l = card.losses.unwrap_or_default();
            println!(
                "wrote {}: {} ({} parameters), validation loss {:.4e}, validation L_rec {:.3} m² per window",
                out.display(),
                card.config.variant,
                card.parameters,
                l.validation_total,
                l.validation_rec
            );
            // The latent PCA the sliders need, from the model just written.
            let model = pita::model::infer::Model::load(&out)?;
            let space = pita::latent::fit_model(&model, &recs, &|_| {})?;
            space.save(&out)?;
            println!(
                "wrote {} (PCA of {} training codes)",
                pita::latent::LatentSpace::path(&out).display(),
                space.fit.codes
            );
            Ok(())
        }
        Some(Command::Bench {
            variants,
            batch,
            steps,
            decodes,
            json,
        }) => bench(&variants, batch, steps, decodes, json.as_deref()),
        Some(Command::Snapshot {
            dir,
            recording,
            frame,
            trail,
            scale,
            out,
        }) => {
            let rec = round::read_recording(&dir, recording)?;
            let lanelets = cat.load(rec.meta.location_id)?;
            let png = pita::render::scene_png(&lanelets, &rec, frame, trail, scale)?;
            write_atomic(&out, &png)?;
            println!("wrote {}", out.display());
            Ok(())
        }
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(pita::fsutil::write_bytes_atomic(path, bytes)?)
}

#[derive(serde::Serialize)]
struct RecordingSummary {
    recording_id: u32,
    location_id: u32,
    map: String,
    duration_s: f64,
    tracks: usize,
    rows: usize,
    per_class: Vec<(Class, usize)>,
    windows: usize,
}

fn summarise(rec: &Recording, wcfg: &WindowConfig) -> RecordingSummary {
    let per_class = Class::ALL
        .iter()
        .map(|c| (*c, rec.tracks.iter().filter(|t| t.meta.class == *c).count()))
        .filter(|x| x.1 > 0)
        .collect();
    RecordingSummary {
        recording_id: rec.meta.recording_id,
        location_id: rec.meta.location_id,
        map: map::site(rec.meta.location_id)
            .map(|s| s.map_name.to_string())
            .unwrap_or_else(|| "?".into()),
        duration_s: rec.meta.duration,
        tracks: rec.tracks.len(),
        rows: rec.num_rows(),
        per_class,
        windows: count_windows(rec, wcfg),
    }
}

fn info(
    dir: &Path,
    window: usize,
    stride: usize,
    json: bool,
    with_stats: bool,
    cat: &MapCatalog,
) -> Result<()> {
    let ids = round::list_recordings(dir)?;
    if ids.is_empty() {
        bail!("{}: no NN_recordingMeta.csv files", dir.display());
    }
    let wcfg = WindowConfig {
        length: window,
        stride,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut quality: Vec<LocationQuality> = Vec::new();
    for id in ids {
        let rec = round::read_recording(dir, id)
            .with_context(|| format!("reading recording {id:02} in {}", dir.display()))?;
        rows.push(summarise(&rec, &wcfg));
        if with_stats {
            let loc = rec.meta.location_id;
            let overlaps = stats::find_overlaps(&rec, 0.0).len();
            let (off, total) = match cat.load(loc) {
                Ok(m) => off_road(&m, &rec),
                Err(_) => (0, 0),
            };
            let minutes = rec.meta.duration / 60.0;
            match quality.iter_mut().find(|q| q.location_id == loc) {
                Some(q) => {
                    q.recs.push(rec);
                    q.overlapping_pairs += overlaps;
                    q.off_road_frames += off;
                    q.checked_frames += total;
                    q.minutes += minutes;
                }
                None => quality.push(LocationQuality {
                    location_id: loc,
                    recs: vec![rec],
                    overlapping_pairs: overlaps,
                    off_road_frames: off,
                    checked_frames: total,
                    minutes,
                }),
            }
        }
    }
    quality.sort_by_key(|q| q.location_id);
    let reports: Vec<QualityReport> = quality
        .iter()
        .map(|q| QualityReport {
            location_id: q.location_id,
            minutes: q.minutes,
            motion: stats::motion_stats(&q.recs),
            vrus: stats::vru_stats(&q.recs),
            overlapping_pairs: q.overlapping_pairs,
            off_road_frames: q.off_road_frames,
            checked_frames: q.checked_frames,
        })
        .collect();
    if json {
        if with_stats {
            let v = serde_json::json!({ "recordings": rows, "quality": reports });
            println!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            println!("{}", serde_json::to_string_pretty(&rows)?);
        }
        return Ok(());
    }
    println!(
        "{:>4} {:>4} {:<22} {:>9} {:>7} {:>9} {:>8}  classes",
        "rec", "loc", "map", "duration", "tracks", "rows", "windows"
    );
    for r in &rows {
        let classes: Vec<String> = r
            .per_class
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        println!(
            "{:>4} {:>4} {:<22} {:>8.0}s {:>7} {:>9} {:>8}  {}",
            format!("{:02}", r.recording_id),
            r.location_id,
            r.map,
            r.duration_s,
            r.tracks,
            r.rows,
            r.windows,
            classes.join(", ")
        );
    }
    let total_w: usize = rows.iter().map(|r| r.windows).sum();
    let total_t: usize = rows.iter().map(|r| r.tracks).sum();
    println!(
        "{} recordings, {} tracks, {} windows of {} frames (stride {})",
        rows.len(),
        total_t,
        total_w,
        window,
        stride
    );
    for r in &reports {
        print_quality(r);
    }
    Ok(())
}

struct LocationQuality {
    location_id: u32,
    recs: Vec<Recording>,
    overlapping_pairs: usize,
    off_road_frames: usize,
    checked_frames: usize,
    minutes: f64,
}

#[derive(serde::Serialize)]
struct QualityReport {
    location_id: u32,
    minutes: f64,
    motion: stats::MotionStats,
    vrus: stats::VruStats,
    overlapping_pairs: usize,
    off_road_frames: usize,
    checked_frames: usize,
}

/// Vehicle frames whose centre is off every drivable lanelet (by more than 0.5 m).
fn off_road(m: &map::LaneletMap, rec: &Recording) -> (usize, usize) {
    let mut off = 0;
    let mut total = 0;
    for t in rec.tracks.iter().filter(|t| t.meta.class.is_vehicle()) {
        for (x, y) in t.frames.x.iter().zip(&t.frames.y).step_by(5) {
            total += 1;
            if !m.on_drivable([*x, *y], 0.5) {
                off += 1;
            }
        }
    }
    (off, total)
}

fn print_quality(r: &QualityReport) {
    let m = &r.motion;
    let tf = &m.track_frames;
    println!(
        "\nlocation {} ({:.1} min): {} vehicle tracks, {:.0} per 10 min",
        r.location_id,
        r.minutes,
        m.tracks,
        m.tracks as f64 * 10.0 / r.minutes.max(1e-9)
    );
    println!(
        "  track frames    min {:.0}  p5 {:.0}  median {:.0}  p95 {:.0}  max {:.0}; {:.0}% ≥ 350",
        tf.min,
        tf.p5,
        tf.median,
        tf.p95,
        tf.max,
        100.0 * m.share_at_least_350
    );
    println!(
        "  speed (m/s)     median {:.2}  p95 {:.2}  max {:.2}",
        m.speed.median, m.speed.p95, m.speed.max
    );
    println!(
        "  from positions  max |a| {:.2} m/s² (p99.9 {:.2}), max |κ| {:.3} 1/m, \
         max lateral accel {:.2} m/s² (p99.9 {:.2}) at v ≥ {} m/s",
        m.max_abs_accel,
        m.p999_abs_accel,
        m.max_abs_kappa,
        m.max_lat_accel,
        m.p999_lat_accel,
        stats::MIN_SPEED_FOR_CURVATURE
    );
    let u = &r.vrus;
    println!(
        "  VRUs            {} pedestrians ({:.0}/h, median speed {:.2} m/s), {} cyclists \
         ({:.0}/h, median speed {:.2} m/s): {:.1}% of road users",
        u.pedestrians,
        u.pedestrians_per_hour,
        u.pedestrian_speed.median,
        u.bicycles,
        u.bicycles_per_hour,
        u.bicycle_speed.median,
        100.0 * u.share_of_road_users
    );
    println!(
        "  overlapping body pairs {}, off-road frames {} of {} checked",
        r.overlapping_pairs, r.off_road_frames, r.checked_frames
    );
}

/// Model folders named by `paths`: each path is a model folder or holds model folders.
/// Sorted in the paper's order (ae, action, pita-rec, pita-phy), then by name.
fn model_dirs(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    use pita::model::io::card_path;
    let mut dirs = Vec::new();
    for p in paths {
        if card_path(p).is_file() {
            dirs.push(p.clone());
            continue;
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .with_context(|| format!("reading model folder {}", p.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|d| card_path(d).is_file())
            .collect();
        if found.is_empty() {
            bail!(
                "{}: no card.json in it or in its subfolders (expected a model folder)",
                p.display()
            );
        }
        found.sort();
        dirs.extend(found);
    }
    Ok(dirs)
}

fn eval(args: &EvalArgs, catalog: &MapCatalog) -> Result<()> {
    use pita::dataset::windows::recording_windows;
    use pita::eval::generation::{evaluate_generation, GenerationOptions};
    use pita::eval::metrics::SmootherSettings;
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
    entries.sort_by_key(|(d, e)| {
        let v = e.model.config().variant;
        (Variant::ALL.iter().position(|&x| x == v), d.clone())
    });
    let data_of = |e: &Entry| e.model.card.data.clone();
    let first = data_of(&entries[0].1);
    let train_recordings = first
        .as_ref()
        .map(|f| f.train_recordings.clone())
        .unwrap_or_default();
    let recordings = match (&args.recordings, &first) {
        (Some(r), _) => r.clone(),
        (None, None) => bail!(
            "{}: its card names no training data; choose recordings with --recordings",
            entries[0].0.display()
        ),
        (None, Some(f)) => {
            for (d, e) in &entries[1..] {
                let v = data_of(e).map(|x| x.validation_recordings);
                if v.as_ref() != Some(&f.validation_recordings) {
                    bail!(
                        "{} validates on recordings {v:?} but {} on {:?}; choose with --recordings",
                        d.display(),
                        entries[0].0.display(),
                        f.validation_recordings
                    );
                }
            }
            f.validation_recordings.clone()
        }
    };
    let stride = args
        .stride
        .unwrap_or(first.map_or(50, |f| f.window_stride.max(1)));
    let recs = round::read_dir(&args.data)
        .with_context(|| format!("reading recordings in {}", args.data.display()))?;
    let missing: Vec<u32> = recordings
        .iter()
        .copied()
        .filter(|id| !recs.iter().any(|r| r.meta.recording_id == *id))
        .collect();
    if !missing.is_empty() {
        bail!(
            "{}: recordings {missing:?} not found (the models validate on {recordings:?})",
            args.data.display()
        );
    }
    let wcfg = WindowConfig {
        stride,
        ..Default::default()
    };
    let mut windows: Vec<_> = recs
        .iter()
        .filter(|r| recordings.contains(&r.meta.recording_id))
        .flat_map(|r| recording_windows(r, &wcfg))
        .collect();
    if let Some(m) = args.max_windows {
        if m > 0 && windows.len() > m {
            let n = windows.len();
            windows = (0..m).map(|i| windows[i * n / m].clone()).collect();
        }
    }
    if windows.is_empty() {
        bail!(
            "{}: recordings {recordings:?} have no full 350-frame vehicle windows",
            args.data.display()
        );
    }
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
        let train_windows: Vec<_> = pool
            .iter()
            .filter(|r| train_recordings.contains(&r.meta.recording_id))
            .flat_map(|r| recording_windows(r, &wcfg))
            .collect();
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
                Ok((
                    l,
                    DrivableMask::new(&map, 0.25, pita::mine::DRIVABLE_TOLERANCE),
                ))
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

fn check(
    data: &Path,
    recording: u32,
    track: u32,
    trajectory: Option<&Path>,
    limits: Option<&Path>,
    json: bool,
) -> Result<()> {
    use pita::check::{self, input, kinematics::Tier, CheckOptions, EgoTrajectory, Safety};
    let mut opts = CheckOptions::default();
    if let Some(p) = limits {
        opts.limits = check::limits::Limits::load(p)?;
    }
    let recs = round::read_dir(data)
        .with_context(|| format!("reading recordings in {}", data.display()))?;
    let rec = recs
        .iter()
        .find(|r| r.meta.recording_id == recording)
        .with_context(|| format!("{}: no recording {recording:02}", data.display()))?;
    let t = rec.track(track).with_context(|| {
        format!(
            "{}: recording {recording:02} has no track {track}",
            data.display()
        )
    })?;
    let ego = match trajectory {
        Some(p) => input::read_trajectory(p, t)?,
        None => EgoTrajectory::from_track(t),
    };
    let others = check::others(rec, ego.replaces);
    let v = check::check(&ego, &others, &opts)
        .with_context(|| format!("checking track {track} of recording {recording:02}"))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let secs = (v.last_frame - v.first_frame + 1) as f64 * pita::kbm::DT;
    println!(
        "track {} ({}, frames {}–{}, {secs:.1} s){}",
        v.track_id,
        v.class.as_str(),
        v.first_frame,
        v.last_frame,
        if trajectory.is_some() {
            " — trajectory from file"
        } else {
            ""
        }
    );
    let tier = |t: Tier| match t {
        Tier::Feasible => "feasible",
        Tier::Aggressive => "aggressive",
        Tier::Infeasible => "INFEASIBLE",
    };
    println!("feasibility: {}", tier(v.feasibility));
    for s in &v.violations {
        println!(
            "  {:<10} {}: {} steps, frames {}–{}, worst {:.3} at frame {} (limit {})",
            tier(s.tier),
            s.quantity.label(),
            s.steps,
            v.first_frame + s.first_step as u32,
            v.first_frame + s.last_step as u32,
            s.worst,
            v.first_frame + s.worst_step as u32,
            s.limit
        );
    }
    if let Some(c) = v.consistency {
        println!(
            "  states against positions ({}): largest one-step defect {:.4} m (frame {}), {:.4} rad \
             (frame {}), {:.4} m/s (frame {})",
            tier(c.tier),
            c.position.value,
            c.position.frame,
            c.heading.value,
            c.heading.frame,
            c.speed.value,
            c.speed.frame
        );
    }
    if let Some(p) = v.projection {
        println!(
            "  projected onto the KBM: moved {:.3} m RMS, {:.3} m at most (frame {})",
            p.displacement_rmse, p.displacement_max, p.displacement_max_frame
        );
    }
    let th = &v.thresholds;
    println!(
        "safety: {} (contact deeper than {} m; near miss below {} m, TTC {} s, PET {} s; \
         against pedestrians and cyclists {} m, TTC {} s, PET {} s)",
        match v.safety {
            Safety::Safe => "safe",
            Safety::NearMiss => "NEAR MISS",
            Safety::Collides => "COLLIDES",
        },
        th.min_contact_depth,
        th.near_miss_distance,
        th.near_miss_ttc,
        th.near_miss_pet,
        th.vru_near_miss_distance,
        th.near_miss_ttc,
        th.vru_near_miss_pet
    );
    for c in &v.contacts {
        println!(
            "  contact with track {}: frames {}–{}, at {:.1} m/s, depth up to {:.3} m at frame {}",
            c.other_track_id,
            c.first_frame,
            c.last_frame,
            c.impact_speed,
            c.max_depth,
            c.max_depth_frame
        );
    }
    let show = |name: &str, unit: &str, x: Option<(u32, check::criticality::AtFrame)>| match x {
        Some((id, a)) => println!(
            "  {name}: {:.2} {unit} to track {id} at frame {}",
            a.value, a.frame
        ),
        None => println!("  {name}: none"),
    };
    show("closest approach", "m", v.min_distance);
    show("shortest time to collision", "s", v.min_ttc);
    show("shortest post-encroachment time", "s", v.min_pet);
    println!("  {} other vehicles in range", v.pairs.len());
    Ok(())
}

fn bench(
    variants: &str,
    batch: usize,
    steps: usize,
    decodes: usize,
    json: Option<&Path>,
) -> Result<()> {
    use pita::model::bench;
    let mut rows = Vec::new();
    println!("variant    batch  train samples/s  decode 1 sample (median ms)");
    for name in variants.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let v = Variant::parse(name).with_context(|| {
            format!("unknown variant '{name}' (use ae, action, pita-rec, pita-phy)")
        })?;
        let t = bench::train_throughput(v, batch, 2, steps);
        let ms = bench::decode_latency_ms(v, decodes);
        println!(
            "{:<10} {:>5}  {:>15.0}  {:>10.3}",
            t.variant, t.batch, t.samples_per_s, ms
        );
        rows.push(serde_json::json!({
            "variant": t.variant, "batch": t.batch, "steps": t.steps,
            "seconds": t.seconds, "samples_per_s": t.samples_per_s, "decode_ms": ms,
        }));
    }
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&rows)? + "\n";
        write_atomic(p, text.as_bytes())?;
    }
    Ok(())
}

/// The bundled models (`models/` beside the sample): each one's reconstruction RMSE on the
/// sample's windows, so the default job exercises loading and inference end to end.
fn bundled_models(sample: &Path) -> Result<()> {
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
    for name in ["ae", "action", "pita-rec", "pita-phy"] {
        let dir = root.join(name);
        if !dir.join("card.json").is_file() {
            println!("  {name:<9} not found");
            continue;
        }
        let m = Model::load(&dir).with_context(|| format!("loading model {}", dir.display()))?;
        let t0 = std::time::Instant::now();
        let out = m.reconstruct(&refs, 256)?;
        println!(
            "  {name:<9} reconstruction RMSE {:.3} m ({} windows in {:.2} s)",
            position_rmse(&refs, &out),
            refs.len(),
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
