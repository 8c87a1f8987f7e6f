//! `pita gui`: the desktop app.

use std::path::{Path, PathBuf};

use anyhow::Result;

use super::sample_dir;
use pita::map::MapCatalog;

/// Arguments of `pita gui`.
#[derive(clap::Args)]
pub struct GuiArgs {
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Folder of model folders [default: models/ here or beside the crate].
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Model selected at start (when no saved session).
    #[arg(long, default_value = pita::model::DEFAULT_MODEL)]
    pub model: String,
    /// Open this recording at start (instead of the saved session).
    #[arg(long)]
    pub recording: Option<u32>,
    /// And select this vehicle.
    #[arg(long, requires = "recording")]
    pub track: Option<u32>,
}

/// `pita gui`.
pub fn gui(args: GuiArgs, cat: &MapCatalog) -> Result<()> {
    let GuiArgs {
        data,
        models,
        model,
        recording,
        track,
    } = args;
    open(
        &data.unwrap_or_else(sample_dir),
        models.as_deref(),
        &model,
        recording.map(|r| (r, track)),
        cat,
    )
}

/// Runs the app until its window closes.
#[cfg(feature = "gui")]
pub fn open(
    data: &Path,
    models: Option<&Path>,
    model: &str,
    select: Option<(u32, Option<u32>)>,
    catalog: &MapCatalog,
) -> Result<()> {
    let args = pita::app::AppArgs {
        data: pita::files::Files::dir(data),
        models: pita::files::Files::dir(
            models.map_or_else(pita::model::catalog::bundled_dir, Path::to_path_buf),
        ),
        catalog: catalog.clone(),
        default_model: model.to_string(),
        restore: true,
        select,
    };
    pita::app::run_native(args).map_err(|e| anyhow::anyhow!("{e}"))
}
