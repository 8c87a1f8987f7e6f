//! `pita latent`, `pita generate`, `pita export`, `pita mine`, `pita merge`: latent PCA,
//! one edited scenario, a written scenario in other formats, edge-case search and joining
//! shard manifests.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use pita::attributes::{Attribute, Roundabout};
use pita::check::{self, CheckOptions, Safety};
use pita::dataset::{round, Class, Recording};
use pita::edit::{self, Edit};
use pita::export::{self, Format};
use pita::fsutil::guard_overwrite;
use pita::goal::Goal;
use pita::map::MapCatalog;
use pita::mine::{self, Manifest, MineOptions, Shard, Target};
use pita::model::directions::{self, Directions};
use pita::model::infer::Model;
use pita::model::{latent, latent_fit};
use pita::render::DrivableMask;

/// Arguments of `pita latent`.
#[derive(clap::Args)]
pub struct LatentArgs {
    /// Model folders (or names under models/).
    #[arg(long, num_args = 1.., required = true)]
    pub model: Vec<String>,
    /// rounD data folder with the model's training recordings.
    #[arg(long)]
    pub data: PathBuf,
    /// Keep each model's stored PCA (latent.json) and fit only its attribute directions
    /// (attributes.json) on it.
    #[arg(long)]
    pub attributes_only: bool,
}

/// Arguments of `pita generate`.
#[derive(clap::Args)]
pub struct GenerateArgs {
    /// rounD data folder.
    #[arg(long)]
    pub data: PathBuf,
    #[arg(long)]
    pub recording: u32,
    /// trackId of the vehicle to edit (it is replaced by the variant).
    #[arg(long)]
    pub track: u32,
    /// Model name under models/ (pita-smooth, ae, action, pita-rec, pita-phy) or a model folder.
    #[arg(long, default_value = pita::model::DEFAULT_MODEL)]
    pub model: String,
    /// Slider K (1-based PCA component) set to VALUE σ; repeatable.
    #[arg(long = "slider", value_name = "K=VALUE")]
    pub sliders: Vec<String>,
    /// Slider K moved by DELTA σ from the encoded trajectory's value; repeatable.
    #[arg(long = "offset", value_name = "K=DELTA")]
    pub offsets: Vec<String>,
    /// Number of sliders.
    #[arg(long, default_value_t = latent::DEFAULT_SLIDERS)]
    pub k: usize,
    /// Start from a draw of the fitted Gaussian with this seed instead of the encoding.
    #[arg(long, value_name = "SEED")]
    pub sample: Option<u64>,
    /// Start from the code a fraction T of the way to another track's: TRACK:T.
    #[arg(long, value_name = "TRACK:T")]
    pub interpolate_to: Option<String>,
    /// Move the variant by this many frames (25 per second; negative: earlier).
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    pub time_shift: i64,
    /// Absolute frame where the encoded window starts [default: centred on the track].
    #[arg(long)]
    pub start_frame: Option<u32>,
    /// An attribute at VALUE in its unit, reached by the goal solver: speed (m/s), offset
    /// (m, + left), arrival (s), decel, lat-accel (m/s²); or exit=ARM (a compass name of
    /// the site's exits); repeatable.
    #[arg(
        long = "attribute",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    pub attributes: Vec<String>,
    /// An attribute moved by DELTA (its unit) from the variant's own value; repeatable.
    #[arg(
        long = "attribute-offset",
        value_name = "NAME=DELTA",
        allow_hyphen_values = true
    )]
    pub attribute_offsets: Vec<String>,
    /// The variant passes through X, Y (scene frame, m) at recording frame FRAME; repeatable.
    #[arg(long = "through", value_name = "FRAME:X,Y", allow_hyphen_values = true)]
    pub through: Vec<String>,
    /// Keep the variant's position at recording frame FRAME while solving; repeatable.
    #[arg(long = "pin", value_name = "FRAME")]
    pub pins: Vec<u32>,
    /// Let the goal solver take the variant off the road to meet the intent flags (by
    /// default it keeps to the road and reports what it then misses). The verdict's road
    /// line says how far off the result goes.
    #[arg(long)]
    pub may_leave_road: bool,
    /// Output formats, comma-separated: json, csv, round, commonroad, openscenario (with
    /// its OpenDRIVE roads beside it), opendrive.
    #[arg(long, value_delimiter = ',', default_value = "json")]
    pub format: Vec<Format>,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Keep the decoder's own output instead of its KBM projection (then checked as
    /// written: positions, and states against positions).
    #[arg(long)]
    pub raw: bool,
}

/// Arguments of `pita export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// A scenario JSON written by `pita generate`, `pita mine` or the app.
    #[arg(long)]
    pub scenario: PathBuf,
    /// rounD data folder with the recording the scenario was cut from.
    #[arg(long)]
    pub data: PathBuf,
    /// Output formats, comma-separated: json, csv, round, commonroad, openscenario (with
    /// its OpenDRIVE roads beside it), opendrive.
    #[arg(long, value_delimiter = ',', required = true)]
    pub format: Vec<Format>,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Where `generate` and `export` write, and with which limits they check.
#[derive(clap::Args)]
pub struct OutputArgs {
    /// Output file (one format) or folder (several, or round).
    #[arg(long)]
    pub out: PathBuf,
    /// Recording id of a rounD export [default: the source's].
    #[arg(long)]
    pub recording_id: Option<u32>,
    /// JSON file replacing limit values (see `pita check`).
    #[arg(long)]
    pub limits: Option<PathBuf>,
    /// Overwrite existing outputs.
    #[arg(long)]
    pub force: bool,
}

impl OutputArgs {
    /// Writes `s` (cut from `rec`) in `formats`; the paths written.
    fn write(
        &self,
        formats: &[Format],
        s: &pita::scenario::Scenario,
        rec: &Recording,
        catalog: &MapCatalog,
    ) -> Result<Vec<PathBuf>> {
        Ok(export::Plan::at(formats, &self.out).write(
            s,
            rec,
            catalog,
            self.recording_id.unwrap_or(rec.meta.recording_id),
            self.force,
        )?)
    }

    fn check_options(&self) -> Result<CheckOptions> {
        check_options(self.limits.as_deref())
    }
}

/// Arguments of `pita mine`.
#[derive(clap::Args)]
pub struct MineArgs {
    /// rounD data folder.
    #[arg(long)]
    pub data: PathBuf,
    /// Recordings to search, comma-separated [default: all].
    #[arg(long, value_delimiter = ',')]
    pub recordings: Option<Vec<u32>>,
    /// Only these tracks, comma-separated [default: every vehicle with a full window].
    #[arg(long, value_delimiter = ',')]
    pub tracks: Option<Vec<u32>>,
    /// Model name under models/ or a model folder.
    #[arg(long, default_value = pita::model::DEFAULT_MODEL)]
    pub model: String,
    /// collision, near-miss, ttc:SECONDS or pet:SECONDS.
    #[arg(long, default_value = "collision")]
    pub target: Target,
    /// Aim the target at these classes only, comma-separated (e.g. pedestrian,bicycle;
    /// `vru` for both) [default: every road user]. Touching anyone else is no hit.
    #[arg(long, value_delimiter = ',', value_parser = parse_classes)]
    pub against: Option<Vec<Classes>>,
    /// Candidates decoded and checked by the whole job (split over the tracks and shards).
    #[arg(long, default_value_t = 10_000)]
    pub budget: usize,
    /// Output folder: one folder per edge case and manifest.json / manifest.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// This process's part of the job, I/N (0-based): tracks i with i mod N = I; or
    /// `auto`: from a Slurm job array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT or
    /// _MIN/_MAX) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, with --shards N).
    #[arg(long, default_value = "0/1")]
    pub shard: mine::ShardSpec,
    /// The number of shards of an `auto` job (a Kubernetes Indexed Job's completions;
    /// checked against a Slurm array's size).
    #[arg(long)]
    pub shards: Option<usize>,
    /// Formats written per edge case, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "json,csv,commonroad,openscenario"
    )]
    pub format: Vec<Format>,
    /// Sliders searched.
    #[arg(long, default_value_t = latent::DEFAULT_SLIDERS)]
    pub k: usize,
    /// CMA-ES population per generation.
    #[arg(long, default_value_t = 12)]
    pub population: usize,
    /// Largest time shift searched (s).
    #[arg(long, default_value_t = 2.0)]
    pub max_shift: f64,
    /// Most edge cases kept per track.
    #[arg(long, default_value_t = 3)]
    pub per_track: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// JSON file replacing limit values (see `pita check`).
    #[arg(long)]
    pub limits: Option<PathBuf>,
    /// Allow variants whose centre leaves the map's drivable lanelets (by default a
    /// variant may not leave them more often than the unedited reconstruction does).
    #[arg(long)]
    pub off_road: bool,
    /// Search the decoder's own output instead of its KBM projection.
    #[arg(long)]
    pub raw: bool,
    /// Reject candidates whose projection moves the decode by more than this RMSE (m).
    #[arg(long, default_value_t = mine::MAX_DISPLACEMENT)]
    pub max_displacement: f64,
    /// Replace an existing output folder's files.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `pita merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// Shard output folders of one `pita mine` job.
    #[arg(required = true, num_args = 1..)]
    pub shards: Vec<PathBuf>,
    /// Where the merged manifest goes (entries point into the shard folders).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub force: bool,
}

fn load_model(name: &str) -> Result<(Model, String)> {
    Ok(pita::model::catalog::load(name)?)
}

fn read_recording(data: &Path, id: u32) -> Result<Recording> {
    round::read_recording(data, id)
        .with_context(|| format!("reading recording {id:02} in {}", data.display()))
}

/// The default check options with `limits` (a JSON file of limit values) applied.
pub(crate) fn check_options(limits: Option<&Path>) -> Result<CheckOptions> {
    let mut opts = CheckOptions::default();
    if let Some(p) = limits {
        opts.limits = check::limits::Limits::load(p)?;
    }
    Ok(opts)
}

fn bar(len: u64, msg: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{msg:>10} [{bar:40}] {pos}/{len} {per_sec} {elapsed_precise} eta {eta}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_message(msg.to_string());
    pb
}

/// The roundabout of every location among `recs` (what attributes are measured on).
pub fn roundabouts(
    recs: &[Recording],
    catalog: &MapCatalog,
) -> Result<std::collections::HashMap<u32, Roundabout>> {
    let mut out = std::collections::HashMap::new();
    for r in recs {
        let l = r.meta.location_id;
        if let std::collections::hash_map::Entry::Vacant(e) = out.entry(l) {
            let map = catalog
                .load(l)
                .with_context(|| format!("the map of locationId {l}"))?;
            e.insert(Roundabout::new(&map));
        }
    }
    Ok(out)
}

/// Prints each attribute's recorded σ and its probe's held-out R².
pub fn print_directions(d: &Directions, path: &Path) {
    println!(
        "wrote {}: attribute probes on {} training windows (held-out R² by recording; linear from R² {}):",
        path.display(),
        d.windows,
        directions::LINEAR_R2
    );
    for f in &d.attributes {
        println!(
            "  {:<10} σ {:>6.3} {:<5} mean {:>7.3}  R² {:.3} (fit {:.3})  {}",
            f.attribute.name(),
            f.sigma,
            f.unit,
            f.mean,
            f.probe.r2_cv,
            f.probe.r2_fit,
            if f.linear {
                format!("linear, {:.3} {} per σ of its direction", f.gain, f.unit)
            } else {
                "by the goal solver".to_string()
            }
        );
    }
}

/// `pita latent`: fits and stores each model's latent PCA and attribute directions.
pub fn latent(args: &LatentArgs, catalog: &MapCatalog) -> Result<()> {
    let recs = round::read_dir(&args.data)
        .with_context(|| format!("reading recordings in {}", args.data.display()))?;
    let roads = roundabouts(&recs, catalog)?;
    for name in &args.model {
        let (dir, label) = pita::model::catalog::resolve(name)?;
        let model =
            Model::load(&dir).with_context(|| format!("loading model {}", dir.display()))?;
        let pb = bar(0, &label);
        if args.attributes_only {
            let space = model.latent.as_ref().with_context(|| {
                format!(
                    "--attributes-only: {} has no latent.json to keep",
                    dir.display()
                )
            })?;
            let dirs =
                latent_fit::fit_directions(&model, space, &recs, &roads, &|n| pb.inc(n as u64))
                    .with_context(|| format!("fitting the attributes of {}", dir.display()))?;
            pb.finish_and_clear();
            match dirs {
                Some(d) => {
                    d.save(&dir)?;
                    print_directions(&d, &Directions::path(&dir));
                }
                None => println!("{label}: no window on a known roundabout, nothing written"),
            }
            continue;
        }
        let (space, dirs) =
            latent_fit::fit_with_attributes(&model, &recs, &roads, &|n| pb.inc(n as u64))
                .with_context(|| format!("fitting the latent PCA of {}", dir.display()))?;
        pb.finish_and_clear();
        space.save(&dir)?;
        let top: f64 = space.explained.iter().take(latent::DEFAULT_SLIDERS).sum();
        println!(
            "{label}: PCA of {} codes (recordings {:?}, stride {}) → {}; the first {} components \
             explain {:.1} % of the variance (σ₁ = {:.3})",
            space.fit.codes,
            space.fit.recordings,
            space.fit.stride,
            latent::LatentSpace::path(&dir).display(),
            latent::DEFAULT_SLIDERS,
            100.0 * top,
            space.sigma.first().copied().unwrap_or(0.0)
        );
        if let Some(d) = dirs {
            d.save(&dir)?;
            print_directions(&d, &Directions::path(&dir));
        }
    }
    Ok(())
}

fn parse_slider(s: &str) -> Result<(usize, f64)> {
    let (k, v) = s
        .split_once('=')
        .with_context(|| format!("slider {s:?}: expected K=VALUE, e.g. 1=2.5"))?;
    let k: usize = k
        .trim()
        .parse()
        .with_context(|| format!("slider {s:?}: K is not a number"))?;
    let v: f64 = v
        .trim()
        .parse()
        .with_context(|| format!("slider {s:?}: VALUE is not a number"))?;
    if k == 0 || !v.is_finite() {
        bail!("slider {s:?}: K counts from 1 and VALUE must be finite");
    }
    Ok((k - 1, v))
}

/// Projected (default) or raw output.
fn output(raw: bool) -> pita::projection::Output {
    if raw {
        pita::projection::Output::Raw
    } else {
        pita::projection::Output::default()
    }
}

/// `pita export`: a written scenario in other formats — its ego exactly as written (no
/// decoding), checked again against its recording so the verdict is about what is
/// exported.
pub fn export_scenario(args: &ExportArgs, catalog: &MapCatalog) -> Result<()> {
    let stored = pita::scenario::Scenario::read_json(&args.scenario)?;
    let id = stored.recording.recording_id;
    let rec = read_recording(&args.data, id)?;
    let map = catalog
        .load(rec.meta.location_id)
        .with_context(|| format!("the map of locationId {}", rec.meta.location_id))?;
    let mut opts = args.output.check_options()?;
    opts.road = Some(std::sync::Arc::new(pita::map::road::RoadDistance::new(
        &map,
    )));
    let s = stored.rechecked(&rec, &opts, &args.scenario)?;
    let written = args.output.write(&args.format, &s, &rec, catalog)?;
    let (old, v) = (&stored.verdict, &s.verdict);
    println!(
        "{}: track {} of recording {id:02}, frames {}..={}, {}: {}, {}, {}",
        args.scenario.display(),
        s.ego.track_id,
        s.window.first,
        s.window.last,
        match s.provenance.projection {
            Some(p) => format!("projected (moved {:.3} m RMS)", p.displacement_rmse),
            None => "raw decoder output".into(),
        },
        v.feasibility,
        v.safety,
        road_words(v.road)
    );
    if (old.feasibility, old.safety) != (v.feasibility, v.safety) {
        println!(
            "note: the file's verdict was {}, {}; checked again here it is {}, {} (other \
             limits, or an edited file): the export carries the new one",
            old.feasibility, old.safety, v.feasibility, v.safety
        );
    }
    let frames_off = |r: Option<pita::check::RoadReport>| r.map(|r| r.frames_off);
    if old.road.is_some() && frames_off(old.road) != frames_off(v.road) {
        println!(
            "note: the file's verdict had it {}; checked again here it is {} (another map, \
             or an edited file): the export carries the new one",
            road_words(old.road),
            road_words(v.road)
        );
    }
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// `pita generate`: one edited variant of a track, checked and exported.
pub fn generate(args: &GenerateArgs, catalog: &MapCatalog) -> Result<()> {
    let (model, label) = load_model(&args.model)?;
    let rec = read_recording(&args.data, args.recording)?;
    let mut e = Edit::new(&model, &label, &rec, args.track, args.start_frame, args.k)?;
    let space = edit::space(&model, &label)?;
    if let Some(seed) = args.sample {
        e.sample(space, seed);
    }
    if let Some(spec) = &args.interpolate_to {
        let (track, t) = spec
            .split_once(':')
            .with_context(|| format!("--interpolate-to {spec:?}: expected TRACK:T, e.g. 12:0.5"))?;
        let track: u32 = track.trim().parse().context("--interpolate-to: TRACK")?;
        let t: f64 = t.trim().parse().context("--interpolate-to: T")?;
        let w = pita::dataset::windows::select_window(&rec, track, None, model.config().t)?;
        let other = model.encode(&w)?;
        e.interpolate(space, &other, t);
    }
    for s in &args.sliders {
        let (k, v) = parse_slider(s)?;
        e.sliders.set(k, v)?;
    }
    for s in &args.offsets {
        let (k, d) = parse_slider(s)?;
        let v = e.sliders.values.get(k).copied().unwrap_or(0.0) + d;
        e.sliders.set(k, v)?;
    }
    e.time_shift = args.time_shift;
    let map = catalog
        .load(rec.meta.location_id)
        .with_context(|| format!("the map of locationId {}", rec.meta.location_id))?;
    let road = Roundabout::new(&map);
    let mut opts = args.output.check_options()?;
    opts.road = Some(road.road_distance().clone());
    let others = check::others(&rec, Some(args.track));
    let mut g = e.generate(&model, space, &rec, &others, &opts, &output(args.raw))?;
    let intent = !(args.attributes.is_empty()
        && args.attribute_offsets.is_empty()
        && args.through.is_empty()
        && args.pins.is_empty());
    if intent {
        let goals = parse_goals(args, &road, &g.ego)?;
        let sol = e
            .solve(
                &model,
                space,
                &road,
                &opts.limits,
                &goals,
                pita::goal::Settings {
                    written: output(args.raw),
                    road_tolerance: if args.may_leave_road {
                        0.0
                    } else {
                        pita::goal::Settings::default().road_tolerance
                    },
                    ..pita::goal::Settings::default()
                },
            )
            .context("--attribute / --attribute-offset / --through / --pin")?;
        g = e.generate(&model, space, &rec, &others, &opts, &output(args.raw))?;
        e.measure_goals(&model, &road, &mut g);
        println!(
            "goal solver: {} iterations, {} decodes, cost {:.3} → {:.3}",
            sol.iterations, sol.decodes, sol.initial_cost, sol.cost
        );
        for a in &g.achieved {
            println!("  {}", describe_achieved(a));
        }
    }
    let s = e.scenario(&model, &label, space, &rec, &g);
    let written = args.output.write(&args.format, &s, &rec, catalog)?;
    let v = &g.verdict;
    println!(
        "track {} of recording {:02}, frames {}..={} (shift {}), model {label}: {}, {}, {}; \
         closest {}; {}; decode {:.2} ms, projection {:.2} ms, check {:.2} ms",
        args.track,
        args.recording,
        s.window.first,
        s.window.last,
        e.time_shift,
        v.feasibility,
        v.safety,
        road_words(v.road),
        v.min_distance.map_or("none".into(), |(id, a)| format!(
            "{:.2} m to track {id}",
            a.value
        )),
        v.projection
            .map_or("raw decoder output".into(), |p| format!(
                "projected onto the KBM: moved {:.3} m RMS, {:.3} m at most (frame {})",
                p.displacement_rmse, p.displacement_max, p.displacement_max_frame
            )),
        g.decode_ms,
        g.project_ms,
        g.check_ms
    );
    println!(
        "sliders (σ): {}",
        e.sliders
            .values
            .iter()
            .map(|v| format!("{v:+.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// A verdict's road report in words: "on the road", or how far and where it leaves it.
pub(crate) fn road_words(r: Option<pita::check::RoadReport>) -> String {
    match r {
        None => "the road not checked".into(),
        Some(r) if r.frames_off == 0 => "on the road".into(),
        Some(r) => format!(
            "OFF THE ROAD: {} frames more than {} m off, up to {:.2} m (frame {})",
            r.frames_off, r.tolerance, r.worst.value, r.worst.frame
        ),
    }
}

/// The goals of `generate`'s intent flags; attribute offsets and pins are measured on
/// `ego` (the variant as written before the solve).
fn parse_goals(
    args: &GenerateArgs,
    road: &Roundabout,
    ego: &pita::check::EgoTrajectory,
) -> Result<Vec<Goal>> {
    let own = pita::attributes::measure(road, &ego.xy);
    let mut goals = Vec::new();
    let split = |s: &str, flag: &str| -> Result<(String, String)> {
        let (n, v) = s
            .split_once('=')
            .with_context(|| format!("{flag} {s:?}: expected NAME=VALUE, e.g. speed=8"))?;
        Ok((n.trim().to_string(), v.trim().to_string()))
    };
    let number = |v: &str, s: &str, flag: &str| -> Result<f64> {
        let x: f64 = v
            .parse()
            .with_context(|| format!("{flag} {s:?}: {v:?} is not a number"))?;
        if !x.is_finite() {
            bail!("{flag} {s:?}: the value must be finite");
        }
        Ok(x)
    };
    for s in &args.attributes {
        let (name, v) = split(s, "--attribute")?;
        if name.eq_ignore_ascii_case("exit") {
            let arm = road.arm_by_name(&v).with_context(|| {
                format!(
                    "--attribute {s:?}: no exit arm {v:?} at {} (its arms: {})",
                    road.map,
                    road.arms
                        .iter()
                        .map(|a| a.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            goals.push(Goal::Exit {
                arm: road.arms[arm].name.clone(),
            });
            continue;
        }
        let attribute: Attribute = name
            .parse()
            .map_err(|e: String| anyhow::anyhow!("--attribute {s:?}: {e}"))?;
        goals.push(Goal::Attribute {
            attribute,
            value: number(&v, s, "--attribute")?,
        });
    }
    for s in &args.attribute_offsets {
        let (name, v) = split(s, "--attribute-offset")?;
        let attribute: Attribute = name
            .parse()
            .map_err(|e: String| anyhow::anyhow!("--attribute-offset {s:?}: {e}"))?;
        let d = number(&v, s, "--attribute-offset")?;
        let base = own.get(attribute).with_context(|| {
            format!(
                "--attribute-offset {s:?}: the variant has no {attribute} to move ({})",
                attribute.description()
            )
        })?;
        goals.push(Goal::Attribute {
            attribute,
            value: base + d,
        });
    }
    let first = ego.first_frame as i64;
    let last = first + ego.xy.len() as i64 - 1;
    for s in &args.through {
        let bad = || format!("--through {s:?}: expected FRAME:X,Y, e.g. 850:12.5,-30");
        let (f, xy) = s.split_once(':').with_context(bad)?;
        let (x, y) = xy.split_once(',').with_context(bad)?;
        let frame: u32 = f.trim().parse().with_context(bad)?;
        let at = [
            number(x.trim(), s, "--through")?,
            number(y.trim(), s, "--through")?,
        ];
        if (frame as i64) < first || frame as i64 > last {
            bail!(
                "--through {s:?}: frame {frame} is outside the variant's frames {first}..={last}"
            );
        }
        goals.push(Goal::Through { frame, at });
    }
    for &frame in &args.pins {
        if (frame as i64) < first || frame as i64 > last {
            bail!("--pin {frame}: the frame is outside the variant's frames {first}..={last}");
        }
        let at = ego.xy[(frame as i64 - first) as usize];
        goals.push(Goal::Pin { frame, at });
    }
    Ok(goals)
}

/// One line of a goal as achieved.
fn describe_achieved(a: &pita::goal::Achieved) -> String {
    let verdict = if a.met { "met" } else { "NOT met" };
    match &a.goal {
        Goal::Attribute { attribute, value } => match a.value {
            Some(v) => format!(
                "{attribute}: asked {value:.3}, written {v:.3} {} (off by {:.3}): {verdict}",
                attribute.unit(),
                (v - value).abs()
            ),
            None => format!(
                "{attribute}: asked {value:.3}, undefined for the written variant ({}): {verdict}",
                attribute.description()
            ),
        },
        Goal::Exit { arm } => format!(
            "exit: asked {arm}, written {}: {verdict}",
            a.exit.as_deref().unwrap_or("none within the window")
        ),
        g => format!(
            "{g}: written {} m away: {verdict}",
            a.residual.map_or("—".into(), |d| format!("{d:.3}"))
        ),
    }
}

/// `pita mine`: edge-case search, scenarios and a ranked manifest.
pub fn mine(args: &MineArgs, catalog: &MapCatalog) -> Result<()> {
    let (model, label) = load_model(&args.model)?;
    let space = edit::space(&model, &label)?;
    let mut ids = round::list_recordings(&args.data)
        .with_context(|| format!("listing recordings in {}", args.data.display()))?;
    if let Some(want) = &args.recordings {
        for r in want {
            if !ids.contains(r) {
                bail!("{}: no recording {r:02}", args.data.display());
            }
        }
        ids.retain(|r| want.contains(r));
    }
    let recs: Vec<Recording> = ids
        .iter()
        .map(|r| read_recording(&args.data, *r))
        .collect::<Result<_>>()?;
    let manifest_path = args.out.join(mine::MANIFEST_FILE);
    guard_overwrite(&manifest_path, args.force)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let opts = MineOptions {
        target: args.target,
        budget: args.budget,
        sliders: args.k,
        population: args.population,
        max_shift: args.max_shift,
        max_per_track: args.per_track,
        seed: args.seed,
        shard: match args.shard {
            mine::ShardSpec::Given(s) => s,
            mine::ShardSpec::Auto => Shard::from_env(&|k| std::env::var(k).ok(), args.shards)?,
        },
        tracks: args.tracks.clone().unwrap_or_default(),
        against: args
            .against
            .iter()
            .flatten()
            .flat_map(|c| c.0.iter().copied())
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect(),
        stay_on_road: !args.off_road,
        output: if args.raw {
            pita::projection::Output::Raw
        } else {
            pita::projection::Output::Projected(mine::MINING_PROJECTION)
        },
        max_displacement: args.max_displacement,
        check: check_options(args.limits.as_deref())?,
        ..Default::default()
    };
    let share = mine::Share::of(&mine::tasks(&recs, model.config().t, &opts.tracks), &opts);
    eprintln!(
        "mining {} for {} with {label}: {} of {} tracks (shard {}/{}), {} of {} candidates",
        ids.iter()
            .map(|r| format!("{r:02}"))
            .collect::<Vec<_>>()
            .join(","),
        opts.target,
        share.tasks,
        share.all_tasks,
        opts.shard.index,
        opts.shard.count,
        share.candidates,
        opts.budget
    );
    let pb = bar(share.candidates as u64, "mining");
    let (drivable, roads): (Vec<DrivableMask>, Vec<_>) = recs
        .iter()
        .map(|r| {
            let map = catalog.load(r.meta.location_id).with_context(|| {
                format!("loading the map of recording {:02}", r.meta.recording_id)
            })?;
            Ok((
                DrivableMask::standard(&map),
                std::sync::Arc::new(pita::map::road::RoadDistance::new(&map)),
            ))
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();
    let opts = mine::MineOptions { roads, ..opts };
    let report = mine::mine(&model, space, &recs, &drivable, &opts, &|n| {
        pb.inc(n as u64)
    })?;
    pb.finish_and_clear();

    let wb = bar(report.found.len() as u64, "writing");
    let manifest = mine::write_cases(
        &report,
        &recs,
        &opts,
        &label,
        model.config().variant.as_str(),
        &format!("mine {}", opts.target),
        &args.format,
        &args.out,
        catalog,
        args.force,
        &|| wb.inc(1),
    )?;
    wb.finish_and_clear();
    manifest.write(&args.out)?;
    let collisions = manifest
        .entries
        .iter()
        .filter(|e| e.safety == Safety::Collides)
        .count();
    println!(
        "{} candidates on {} tracks in {:.1} s ({:.0}/s): {} rejected, {} hits → {} \
         edge cases ({} collisions) in {}",
        report.candidates,
        report.tasks,
        report.seconds,
        report.candidates as f64 / report.seconds.max(1e-9),
        report.infeasible,
        report.hits,
        manifest.entries.len(),
        collisions,
        manifest_path.display()
    );
    println!(
        "  rejected: {} beyond the hard limits, {} off the road, {} not projected, {} moved \
         more than {} m by the projection; time: decode {:.2} s, projection {:.2} s (core \
         seconds), place + project + check {:.2} s",
        report.rejected.limits,
        report.rejected.off_road,
        report.rejected.projection,
        report.rejected.displacement,
        opts.max_displacement,
        report.decode_seconds,
        report.project_seconds,
        report.check_seconds
    );
    for e in manifest.entries.iter().take(10) {
        println!(
            "  #{:<3} recording {:02} track {:<5} shift {:+4} frames: {}, criticality {:.3}, \
             closest {}{}",
            e.rank,
            e.recording_id,
            e.track_id,
            e.time_shift,
            e.safety,
            e.criticality,
            e.min_distance.map_or("-".into(), |d| format!("{d:.2} m")),
            e.other_track_id.map_or(String::new(), |id| {
                let class = recs
                    .iter()
                    .find(|r| r.meta.recording_id == e.recording_id)
                    .and_then(|r| r.track(id))
                    .map_or("road user".to_string(), |t| t.meta.class.to_string());
                format!(" to {class} {id}")
            })
        );
    }
    Ok(())
}

/// `pita merge`: joins shard manifests.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let out_file = args.out.join(mine::MANIFEST_FILE);
    guard_overwrite(&out_file, args.force)?;
    let mut parts = Vec::new();
    for d in &args.shards {
        let m = Manifest::read(d)?;
        let prefix = relative_to(d, &args.out);
        parts.push((prefix, m));
    }
    let merged = mine::merge(&parts)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    merged.write(&args.out)?;
    let covered = merged.shards.len();
    let count = merged.shards.first().map_or(0, |s| s.count);
    println!(
        "merged {} manifests ({covered} of {count} shards{}): {} edge cases from {} candidates → {}",
        parts.len(),
        if covered < count { ", INCOMPLETE" } else { "" },
        merged.entries.len(),
        merged.candidates,
        out_file.display()
    );
    Ok(())
}

/// `path` as seen from folder `base` (both relative to the working directory, or both
/// absolute); falls back to `path` as given.
fn relative_to(path: &Path, base: &Path) -> String {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (p, b) = (abs(path), abs(base));
    let pc: Vec<_> = p.components().collect();
    let bc: Vec<_> = b.components().collect();
    let common = pc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    let mut r = PathBuf::new();
    for _ in common..bc.len() {
        r.push("..");
    }
    for c in &pc[common..] {
        r.push(c);
    }
    r.to_string_lossy().into_owned()
}

/// Classes named by one `--against` item.
#[derive(Debug, Clone)]
pub struct Classes(pub Vec<Class>);

/// A class name of tracksMeta, or `vru` (pedestrian and bicycle) / `vehicle`.
fn parse_classes(s: &str) -> std::result::Result<Classes, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "vru" | "vrus" => Ok(Classes(vec![Class::Pedestrian, Class::Bicycle])),
        "vehicle" | "vehicles" => Ok(Classes(
            Class::ALL.into_iter().filter(|c| c.is_vehicle()).collect(),
        )),
        other => Class::parse(other)
            .map(|c| Classes(vec![c]))
            .ok_or_else(|| {
                format!(
                    "unknown class {s:?}; one of {}, vru, vehicle",
                    Class::ALL.map(|c| c.as_str()).join(", ")
                )
            }),
    }
}
