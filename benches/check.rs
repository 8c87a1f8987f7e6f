//! Physics check speed: one 350-step ego against every other vehicle of a busy synthesized
//! recording (Neuweiler, 2 500 vehicles/h), and batched checking of 2 000 variants of it
//! (lateral bumps, as latent-space edits make) on all cores.
//!   cargo bench --bench check

use std::time::Instant;

use criterion::Criterion;
use pita::check::{check, check_batch, others, CheckOptions, EgoTrajectory};
use pita::map::{self, MapCatalog};
use pita::synth::{self, SynthConfig};

fn main() {
    let site = map::site_by_name("0").expect("site 0");
    let lanelets = MapCatalog::default().load(0).expect("built-in map");
    let cfg = SynthConfig {
        minutes: 4.0,
        seed: 7,
        flow_per_hour: 2500.0,
        ..Default::default()
    };
    let (rec, _) = synth::synthesize(&lanelets, site, &cfg, &mut |_| {}).expect("synthesis");
    // The ego: the 350-frame window with the most vehicles present beside it.
    let (track, start, company) = rec
        .tracks
        .iter()
        .filter(|t| t.meta.class.is_vehicle() && t.frames.len() >= 350)
        .map(|t| {
            let (f0, f1) = (t.meta.initial_frame, t.meta.initial_frame + 349);
            let n = rec
                .tracks
                .iter()
                .filter(|o| o.meta.initial_frame <= f1 && o.meta.final_frame >= f0)
                .count();
            (t, 0usize, n - 1)
        })
        .max_by_key(|x| x.2)
        .expect("a 350-frame track");
    let mut ego = EgoTrajectory::from_track(track);
    ego.xy.truncate(start + 350);
    if let Some(h) = ego.heading.as_mut() {
        h.truncate(350);
    }
    let all = others(&rec, ego.replaces);
    let opts = CheckOptions::default();
    let v = check(&ego, &all, &opts).expect("check");
    eprintln!(
        "check bench: track {} (350 frames) with {company} vehicles present, {} others in \
         the recording; verdict {:?} / {:?}, {} rayon threads",
        track.meta.track_id,
        all.len(),
        v.feasibility,
        v.safety,
        rayon::current_num_threads()
    );

    // Where the time goes (1 000 runs each).
    {
        use pita::check::{collision, criticality, kinematics};
        let actor = ego.actor();
        let refs: Vec<&pita::check::Actor> = all.iter().collect();
        let time = |name: &str, f: &dyn Fn()| {
            let t0 = Instant::now();
            for _ in 0..1000 {
                f();
            }
            eprintln!("  {name}: {:.3} ms", t0.elapsed().as_secs_f64());
        };
        time("ego actor", &|| {
            std::hint::black_box(ego.actor());
        });
        time("kinematics", &|| {
            let m = kinematics::motion_from_positions(&ego.xy, pita::kbm::DT);
            std::hint::black_box(kinematics::violations(
                &m,
                &pita::check::limits::LimitProfile::CAR,
            ));
        });
        time("contacts (rapier)", &|| {
            std::hint::black_box(collision::contacts(&actor, &refs, 0.01));
        });
        time("criticality (parry)", &|| {
            std::hint::black_box(criticality::criticality(&actor, &refs, &opts.criticality));
        });
    }
    let mut c = Criterion::default().configure_from_args();
    c.bench_function("check one 350-step ego", |b| {
        b.iter(|| check(&ego, &all, &opts).unwrap())
    });
    c.final_summary();

    // Batched: variants with a smooth lateral bump of up to ±2 m.
    let n = 2000;
    let variants: Vec<EgoTrajectory> = (0..n)
        .map(|i| {
            let mut e = ego.clone();
            let amp = 2.0 * ((i as f64 / n as f64) * 2.0 - 1.0);
            let h = e.heading.clone().unwrap_or_default();
            for (k, p) in e.xy.iter_mut().enumerate() {
                let w = (std::f64::consts::PI * k as f64 / 349.0).sin().powi(2) * amp;
                let th = h.get(k).copied().unwrap_or(0.0);
                p[0] -= w * th.sin();
                p[1] += w * th.cos();
            }
            e.heading = None;
            e
        })
        .collect();
    let _ = check_batch(&variants[..50], &all, &opts);
    let t0 = Instant::now();
    let out = check_batch(&variants, &all, &opts);
    let s = t0.elapsed().as_secs_f64();
    let collide = out
        .iter()
        .filter(|v| {
            v.as_ref()
                .is_ok_and(|v| v.safety == pita::check::Safety::Collides)
        })
        .count();
    eprintln!(
        "check bench: batch of {n} variants in {s:.3} s = {:.0} candidates/s ({collide} collide)",
        n as f64 / s
    );
}
