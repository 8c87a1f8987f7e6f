//! `pita synth`, `pita info`, `pita snapshot`: making, summarising and drawing rounD
//! recordings.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use super::write_atomic;
use pita::dataset::summary::RecordingSummary;
use pita::dataset::windows::WindowConfig;
use pita::dataset::{round, stats, Class};
use pita::map::{self, MapCatalog};
use pita::synth::{self, SynthConfig};

/// Arguments of `pita synth`.
#[derive(clap::Args)]
pub struct SynthArgs {
    /// Location: 0 / neuweiler, 1 / kackertstrasse, 2 / thiergarten.
    #[arg(long)]
    pub location: String,
    /// Recorded minutes.
    #[arg(long, default_value_t = 10.0)]
    pub minutes: f64,
    /// Random seed; the same seed gives the same recording.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// recordingId, the NN of the file names.
    #[arg(long, default_value_t = 0)]
    pub recording_id: u32,
    /// Vehicles entering per hour, all entries together [default: the site's,
    /// 1500 at Neuweiler, 900 at Kackertstrasse and Thiergarten].
    #[arg(long)]
    pub flow: Option<f64>,
    /// Pedestrians per hour on the site's sidewalks and crossings [default: rounD's
    /// share, 1.0 % of the vehicle flow: 14 at Neuweiler, 9 elsewhere]. 0: none.
    #[arg(long)]
    pub ped_flow: Option<f64>,
    /// Cyclists per hour on the road lanes [default: rounD's share, 0.8 % of the
    /// vehicle flow: 12 at Neuweiler, 7 elsewhere]. 0: none.
    #[arg(long)]
    pub bike_flow: Option<f64>,
    /// Standard deviation of the smooth position noise (m).
    #[arg(long, default_value_t = 0.03)]
    pub noise: f64,
    /// Overwrite an existing recording with the same id.
    #[arg(long)]
    pub force: bool,
}

/// `pita synth`.
pub fn synth(args: SynthArgs, cat: &MapCatalog) -> Result<()> {
    let SynthArgs {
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
    } = args;
    let site = map::site_by_name(&location).with_context(|| {
        format!("unknown location '{location}' (use 0/neuweiler, 1/kackertstrasse, 2/thiergarten)")
    })?;
    let lanelets = cat
        .load(site.location_id)
        .with_context(|| format!("loading the map of location {}", site.location_id))?;
    let existing = out.join(round::tracks_file_name(recording_id));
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
    round::write_recording(&out, &rec)
        .with_context(|| format!("writing recording {recording_id:02} to {}", out.display()))?;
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

/// Arguments of `pita info`.
#[derive(clap::Args)]
pub struct InfoArgs {
    /// Folder with NN_tracks.csv, NN_tracksMeta.csv, NN_recordingMeta.csv files.
    pub dir: PathBuf,
    /// Window length in frames, for the window count.
    #[arg(long, default_value_t = 350)]
    pub window: usize,
    /// Window stride in frames.
    #[arg(long, default_value_t = 25)]
    pub stride: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also check motion quality per location: track lengths, speeds, accelerations
    /// and curvatures recovered from positions, box overlaps, frames off the road.
    #[arg(long)]
    pub stats: bool,
}

/// `pita info`.
pub fn info_cmd(args: InfoArgs, cat: &MapCatalog) -> Result<()> {
    let InfoArgs {
        dir,
        window,
        stride,
        json,
        stats,
    } = args;
    info(&dir, window, stride, json, stats, cat)
}

/// Prints one line per recording of `dir` (windows of `window` frames at `stride`), and
/// with `with_stats` each location's data quality; JSON with `json`.
pub fn info(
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
    let mut recs = Vec::new();
    for id in ids {
        let rec = round::read_recording(dir, id)
            .with_context(|| format!("reading recording {id:02} in {}", dir.display()))?;
        rows.push(RecordingSummary::of(&rec, &wcfg));
        if with_stats {
            recs.push(rec);
        }
    }
    let reports = stats::quality_by_location(&recs, &|loc| cat.load(loc).ok());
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
            r.rows.unwrap_or(0),
            r.windows.unwrap_or(0),
            classes.join(", ")
        );
    }
    let total_w: usize = rows.iter().filter_map(|r| r.windows).sum();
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
fn print_quality(r: &stats::QualityReport) {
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
/// Arguments of `pita snapshot`.
#[derive(clap::Args)]
pub struct SnapshotArgs {
    pub dir: PathBuf,
    #[arg(long)]
    pub recording: u32,
    #[arg(long, default_value_t = 0)]
    pub frame: u32,
    /// Trail length in frames.
    #[arg(long, default_value_t = 75)]
    pub trail: u32,
    /// Pixels per metre.
    #[arg(long, default_value_t = 6.0)]
    pub scale: f64,
    #[arg(long)]
    pub out: PathBuf,
}

/// `pita snapshot`.
pub fn snapshot(args: SnapshotArgs, cat: &MapCatalog) -> Result<()> {
    let SnapshotArgs {
        dir,
        recording,
        frame,
        trail,
        scale,
        out,
    } = args;
    let rec = round::read_recording(&dir, recording)?;
    let lanelets = cat.load(rec.meta.location_id)?;
    let png = pita::render::scene_png(&lanelets, &rec, frame, trail, scale)?;
    write_atomic(&out, &png)?;
    println!("wrote {}", out.display());
    Ok(())
}
