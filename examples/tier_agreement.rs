//! Does the check's tier of a recorded track measure the driving or the tracking noise?
//! Synthesizes the same traffic twice per site (the simulation is identical; only the
//! written positions differ): with the default smooth tracking noise and with none, which
//! are the simulator's own states. Every vehicle track is checked from its written
//! positions in both; the tiers should agree. Prints the agreement, the causes of each
//! disagreement (the quantity that raised the noisy tier) and the causes of the aggressive
//! tracks themselves (the simulator's drivers, judged on the noise-free positions).
//!   cargo run --release --example tier_agreement [-- MINUTES SEED]

use std::collections::BTreeMap;

use pita::check::kinematics::{Quantity, Tier, ViolationSummary};
use pita::check::{self, CheckOptions, EgoTrajectory};
use pita::map::{self, MapCatalog};
use pita::synth::{self, SynthConfig};

fn worst_quantity(v: &[ViolationSummary], tier: Tier) -> Option<Quantity> {
    // The quantity with the most steps at the track's worst tier.
    v.iter()
        .filter(|s| s.tier == tier)
        .max_by_key(|s| s.steps)
        .map(|s| s.quantity)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let minutes: f64 = args.get(1).map_or(Ok(5.0), |s| s.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(11), |s| s.parse())?;
    let catalog = MapCatalog::default();
    let opts = CheckOptions::default();
    let (mut agree, mut total) = (0usize, 0usize);
    let mut disagree: BTreeMap<String, usize> = BTreeMap::new();
    let mut clean_causes: BTreeMap<String, usize> = BTreeMap::new();
    let mut tiers = [[0usize; 3]; 2];
    for loc in 0..3u32 {
        let site = map::site(loc).expect("built-in site");
        let lanelets = catalog.load(loc)?;
        let flow = site.default_flow;
        let cfg = |noise: f64| SynthConfig {
            minutes,
            seed,
            flow_per_hour: flow,
            ped_flow_per_hour: flow * synth::PED_PER_VEHICLE,
            bike_flow_per_hour: flow * synth::BIKE_PER_VEHICLE,
            noise_std: noise,
            ..Default::default()
        };
        let (noisy, _) = synth::synthesize(&lanelets, site, &cfg(0.03), &mut |_| {})?;
        let (clean, _) = synth::synthesize(&lanelets, site, &cfg(0.0), &mut |_| {})?;
        assert_eq!(noisy.tracks.len(), clean.tracks.len());
        for (tn, tc) in noisy.tracks.iter().zip(&clean.tracks) {
            if !tn.meta.class.is_vehicle() {
                continue;
            }
            let vn = check::check(&EgoTrajectory::from_track(tn), &[], &opts)?;
            let vc = check::check(&EgoTrajectory::from_track(tc), &[], &opts)?;
            total += 1;
            tiers[0][vn.feasibility as usize] += 1;
            tiers[1][vc.feasibility as usize] += 1;
            if vc.feasibility != Tier::Feasible {
                let q = worst_quantity(&vc.violations, vc.feasibility).expect("a violation");
                *clean_causes
                    .entry(format!("{:?} {}", vc.feasibility, q.label()))
                    .or_default() += 1;
            }
            if vn.feasibility == vc.feasibility {
                agree += 1;
                continue;
            }
            let (hi, lo) = if vn.feasibility > vc.feasibility {
                (&vn, "noise raised")
            } else {
                (&vc, "noise lowered")
            };
            let q = worst_quantity(&hi.violations, hi.feasibility).expect("a violation");
            let w = hi
                .violations
                .iter()
                .find(|s| s.quantity == q && s.tier == hi.feasibility)
                .expect("found above");
            let speed = tc.frames.lon_velocity[w.worst_step].abs();
            eprintln!(
                "loc {loc} track {:>3} {:?}: {lo} to {:?} by {} (worst {:.3} at step {}, {:.1} m/s)",
                tn.meta.track_id,
                tn.meta.class,
                hi.feasibility,
                q.label(),
                w.worst,
                w.worst_step,
                speed
            );
            *disagree.entry(format!("{lo}: {}", q.label())).or_default() += 1;
        }
    }
    println!("{minutes} min per site, seed {seed}: {total} vehicle tracks");
    println!(
        "tier from noisy positions == tier from noise-free: {agree} of {total} ({:.1} %)",
        100.0 * agree as f64 / total as f64
    );
    for (name, t) in ["noisy", "noise-free"].iter().zip(tiers) {
        println!(
            "  {name:>10}: feasible {} / aggressive {} / infeasible {}",
            t[0], t[1], t[2]
        );
    }
    println!("disagreements by cause:");
    for (k, n) in &disagree {
        println!("  {n:>4}  {k}");
    }
    println!("noise-free tracks not feasible, by cause (the simulator's drivers):");
    for (k, n) in &clean_causes {
        println!("  {n:>4}  {k}");
    }
    Ok(())
}
