//! clap subcommands: argument parsing, progress bars and printing; the work is the library's.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[cfg(feature = "gui")]
mod app;
mod check;
mod data;
mod eval;
mod scenario;
mod search;
mod train;

use anyhow::Result;
use clap::{Parser, Subcommand};

use pita::map::MapCatalog;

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
    Synth(data::SynthArgs),
    /// Summarise the recordings in a rounD data folder.
    Info(data::InfoArgs),
    /// Train an autoencoder (ae, action, pita-rec, pita-phy) on the recordings in a folder.
    Train(train::TrainArgs),
    /// Open PITA Studio (the desktop app) on a rounD folder [default: the bundled sample].
    #[cfg(feature = "gui")]
    Gui(app::GuiArgs),
    /// Fit and store each model's latent PCA (latent.json: the sliders' axes and σ).
    Latent(scenario::LatentArgs),
    /// Generate one scenario: a track's encoding moved by latent sliders and a time
    /// shift, checked, and exported (json, csv, round, commonroad, openscenario with its
    /// OpenDRIVE roads beside it, opendrive).
    Generate(scenario::GenerateArgs),
    /// Write a scenario JSON in other formats: its ego exactly as written (no decoding),
    /// checked again against its recording.
    Export(scenario::ExportArgs),
    /// Search the latent space for edge cases (collision, near miss, TTC below a bound)
    /// within the hard limits; writes each found scenario and a ranked manifest.
    Mine(scenario::MineArgs),
    /// Search one vehicle's variants for a collision (front, side or rear), a near miss at
    /// a distance, a TTC or a PET against one chosen road user; writes each candidate's
    /// scenario and a manifest, printing when each was found.
    Search(search::SearchArgs),
    /// Join the manifests of `pita mine --shard I/N` runs.
    Merge(scenario::MergeArgs),
    /// Measure training samples/s of each variant at the paper's size and the one-sample
    /// decode latency (compare with `python3 benches/train_torch.py`).
    Bench(train::BenchArgs),
    /// Evaluate models as in the paper: reconstruction RMSE, control effort, UKF
    /// smoothness, on the validation windows; writes figures, report.md, metrics.json and
    /// trajectories.csv.
    Eval(eval::EvalArgs),
    /// Check a trajectory: KBM limits (feasible / aggressive / infeasible), contacts with
    /// the recording's other vehicles, closest approach, time to collision, PET.
    Check(check::CheckArgs),
    /// Render a recording frame over its map to a PNG (road users with trails: vehicles and
    /// cyclists as boxes, pedestrians as discs).
    Snapshot(data::SnapshotArgs),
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
            eprintln!("error: {}", report(&e));
            ExitCode::from(1)
        }
    }
}

/// The error and its causes, joined by ": ", leaving out a cause the message before it
/// already ends with (library errors print their source, e.g. `file: No such file`).
fn report(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if out.ends_with(&s) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&s);
    }
    out
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(pita::fsutil::write_bytes_atomic(path, bytes)?)
}

fn catalog(cli: &Cli) -> Result<MapCatalog> {
    match &cli.map_config {
        Some(p) => Ok(MapCatalog::with_overrides(p)?),
        None => Ok(MapCatalog::default()),
    }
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
                match app::open(&dir, None, pita::model::DEFAULT_MODEL, None, &cat) {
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
            data::info(&dir, 350, 25, false, false, &cat)?;
            eval::bundled_models(&dir)
        }
        #[cfg(feature = "gui")]
        Some(Command::Gui(args)) => app::gui(args, &cat),
        Some(Command::Eval(args)) => eval::eval(&args, &cat),
        Some(Command::Latent(args)) => scenario::latent(&args, &cat),
        Some(Command::Generate(args)) => scenario::generate(&args, &cat),
        Some(Command::Export(args)) => scenario::export_scenario(&args, &cat),
        Some(Command::Mine(args)) => scenario::mine(&args, &cat),
        Some(Command::Search(args)) => search::search(&args, &cat),
        Some(Command::Merge(args)) => scenario::merge(&args),
        Some(Command::Check(args)) => check::check(args, &cat),
        Some(Command::Info(args)) => data::info_cmd(args, &cat),
        Some(Command::Synth(args)) => data::synth(args, &cat),
        Some(Command::Train(args)) => train::train(args, &cat),
        Some(Command::Bench(args)) => train::bench_cmd(args),
        Some(Command::Snapshot(args)) => data::snapshot(args, &cat),
    }
}

#[cfg(test)]
mod tests {
    use super::report;

    #[test]
    fn report_leaves_out_causes_already_printed() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(pita::fsutil::JsonError::Io {
            path: "/x/manifest.json".into(),
            source: io,
        })
        .context("merging");
        assert_eq!(report(&e), "merging: /x/manifest.json: No such file");
        let plain = anyhow::anyhow!("inner").context("outer");
        assert_eq!(report(&plain), "outer: inner");
    }
}
