//! `pita search`: the pair search (one ego against one chosen road user) headless, one
//! scenario per candidate and a manifest.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::{Context, Result};

use pita::edit::{self, Edit};
use pita::export::Format;
use pita::files::Files;
use pita::fsutil::guard_overwrite;
use pita::map::MapCatalog;
use pita::mine::{self, MineOptions, MineReport};
use pita::search::{Candidate, PairSearch, PairTarget, SearchOptions};
use pita::studio::Scene;

/// Arguments of `pita search`.
#[derive(clap::Args)]
pub struct SearchArgs {
    /// rounD data folder.
    #[arg(long)]
    pub data: PathBuf,
    #[arg(long)]
    pub recording: u32,
    /// The ego: a vehicle track of the recording.
    #[arg(long)]
    pub track: u32,
    /// The road user to aim at (vehicle, cyclist or pedestrian track id).
    #[arg(long)]
    pub against: u32,
    /// collision[:front|side|rear], near-miss:METRES, ttc:SECONDS or pet:SECONDS.
    #[arg(long, default_value = "collision")]
    pub target: PairTarget,
    /// Time budget of the search (s).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Stop after this many distinct candidates.
    #[arg(long, default_value_t = 5)]
    pub candidates: usize,
    /// Stop after this many decoded codes (a machine-independent budget: the same seed
    /// and budget give the same list).
    #[arg(long)]
    pub max_codes: Option<usize>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest time shift searched (s).
    #[arg(long, default_value_t = 3.0)]
    pub max_shift: f64,
    /// The window's first frame [default: centred on the track].
    #[arg(long)]
    pub start_frame: Option<u32>,
    /// Model name under models/ or a model folder.
    #[arg(long, default_value = pita::model::DEFAULT_MODEL)]
    pub model: String,
    /// Allow contacts with road users other than the one aimed at (such candidates count
    /// like clean ones).
    #[arg(long, conflicts_with = "refuse_others")]
    pub allow_others: bool,
    /// Refuse candidates that also touch another road user. By default they are listed
    /// after every clean one, saying whom they also touch, and the search goes on for clean
    /// ones.
    #[arg(long)]
    pub refuse_others: bool,
    /// Allow variants whose centre leaves the drivable lanelets more often than the
    /// unedited reconstruction.
    #[arg(long)]
    pub off_road: bool,
    /// Search and write the decoder's own output instead of its KBM projection.
    #[arg(long)]
    pub raw: bool,
    /// Formats written per candidate, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "json,csv,commonroad,openscenario"
    )]
    pub format: Vec<Format>,
    /// Output folder: one folder per candidate and manifest.json / manifest.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// JSON file replacing limit values (see `pita check`).
    #[arg(long)]
    pub limits: Option<PathBuf>,
    /// Replace an existing output folder's files.
    #[arg(long)]
    pub force: bool,
}

/// One line per candidate: its summary, where the event is and how it was found.
pub fn describe(c: &Candidate) -> String {
    format!(
        "{}; frame {} ({}; {}, {})",
        c.summary(),
        c.event_frame,
        c.stage,
        c.verdict.feasibility,
        super::scenario::road_words(c.verdict.road)
    )
}

/// `pita search`.
pub fn search(args: &SearchArgs, catalog: &MapCatalog) -> Result<()> {
    let (model, label) = pita::model::catalog::load(&args.model)?;
    let model = Arc::new(model);
    let scene =
        Scene::load(&Files::dir(&args.data), args.recording, catalog).with_context(|| {
            format!(
                "reading recording {:02} in {}",
                args.recording,
                args.data.display()
            )
        })?;
    let k = pita::model::latent::DEFAULT_SLIDERS;
    let e = Edit::new(
        &model,
        &label,
        &scene.recording,
        args.track,
        args.start_frame,
        k,
    )?;
    edit::space(&model, &label)?;
    let manifest_path = args.out.join(mine::MANIFEST_FILE);
    guard_overwrite(&manifest_path, args.force)?;
    let mut check = super::scenario::check_options(args.limits.as_deref())?;
    check.road = Some(scene.road.road_distance().clone());
    let opts = SearchOptions {
        target: args.target,
        candidates: args.candidates,
        seconds: args.seconds,
        max_codes: args.max_codes,
        seed: args.seed,
        max_shift: args.max_shift,
        allow_others: args.allow_others,
        refuse_others: args.refuse_others,
        stay_on_road: !args.off_road,
        output: if args.raw {
            pita::projection::Output::Raw
        } else {
            pita::projection::Output::default()
        },
        check,
        ..Default::default()
    };
    let problem = scene.search_problem(&e, model.clone(), &label, args.against);
    let mut search = PairSearch::new(problem, opts.clone())?;
    eprintln!(
        "searching recording {:02}: track {} against {} for {} with {label} ({} s, {} candidates at most)",
        args.recording, args.track, args.against, args.target, args.seconds, args.candidates
    );
    let cancel = AtomicBool::new(false);
    search.run(&cancel, &mut |c, p| {
        println!(
            "candidate after {:.2} s ({} codes): {}",
            c.found_after,
            p.codes,
            describe(c)
        );
    })?;
    let p = search.progress();
    let found: Vec<mine::Found> = search
        .candidates()
        .iter()
        .map(|c| search.found(c))
        .collect();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let report = MineReport {
        tasks: 1,
        candidates: p.codes,
        hits: found.len(),
        seconds: p.seconds,
        found,
        ..Default::default()
    };
    let mine_opts = MineOptions {
        target: args.target.mine_target(),
        budget: p.codes,
        seed: args.seed,
        output: opts.output,
        max_displacement: opts.max_displacement,
        tracks: vec![args.track],
        ..Default::default()
    };
    let method = format!("search {} against {}", args.target, args.against);
    let mut manifest = mine::write_cases(
        &report,
        std::slice::from_ref(&*scene.recording),
        &mine_opts,
        &label,
        model.config().variant.as_str(),
        &method,
        &args.format,
        &args.out,
        catalog,
        args.force,
        &|| {},
    )?;
    manifest.search = Some(format!(
        "recording {} track {} against {}: {}",
        args.recording, args.track, args.against, args.target
    ));
    manifest.write(&args.out)?;
    let first = search
        .candidates()
        .iter()
        .map(|c| c.found_after)
        .fold(f64::INFINITY, f64::min);
    println!(
        "{} candidate(s) in {:.2} s ({} codes, {} checks); first after {}; written to {}",
        search.candidates().len(),
        p.seconds,
        p.codes,
        p.checks,
        if first.is_finite() {
            format!("{first:.2} s")
        } else {
            "-".to_string()
        },
        args.out.display()
    );
    for (i, c) in search.candidates().iter().enumerate() {
        println!("  {}. {}", i + 1, describe(c));
    }
    Ok(())
}
