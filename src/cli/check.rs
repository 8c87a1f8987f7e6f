//! `pita check`: the physics check of a recorded track or of a trajectory file.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use pita::dataset::round;

/// Arguments of `pita check`.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// rounD data folder.
    #[arg(long)]
    pub data: PathBuf,
    /// recordingId.
    #[arg(long)]
    pub recording: u32,
    /// trackId of the ego (its recorded trajectory, or the one --trajectory replaces).
    #[arg(long)]
    pub track: u32,
    /// CSV with columns frame, x, y [, heading in degrees] that replaces the track.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// JSON file replacing limit values, e.g. {"car": {"speed": {"aggressive": 13.9}}}.
    #[arg(long)]
    pub limits: Option<PathBuf>,
    /// Print the verdict as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `pita check`.
pub fn check(args: CheckArgs, catalog: &pita::map::MapCatalog) -> Result<()> {
    let CheckArgs {
        data,
        recording,
        track,
        trajectory,
        limits,
        json,
    } = args;
    check_track(
        &data,
        recording,
        track,
        trajectory.as_deref(),
        limits.as_deref(),
        json,
        catalog,
    )
}

fn check_track(
    data: &Path,
    recording: u32,
    track: u32,
    trajectory: Option<&Path>,
    limits: Option<&Path>,
    json: bool,
    catalog: &pita::map::MapCatalog,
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
    let map = catalog
        .load(rec.meta.location_id)
        .with_context(|| format!("the map of locationId {}", rec.meta.location_id))?;
    opts.road = Some(std::sync::Arc::new(pita::map::road::RoadDistance::new(
        &map,
    )));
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
    // The worst outcomes shout.
    let tier = |t: Tier| match t {
        Tier::Infeasible => t.to_string().to_uppercase(),
        _ => t.to_string(),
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
            Safety::Safe => v.safety.to_string(),
            _ => v.safety.to_string().to_uppercase(),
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
    println!(
        "road: {} (the centre more than {} m off the drivable lanelets; lanes that end at \
         the map's edge continued straight on)",
        super::scenario::road_words(v.road),
        pita::map::road::OFF_ROAD
    );
    Ok(())
}
