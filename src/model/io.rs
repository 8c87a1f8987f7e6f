//! Model files: `NAME/model.safetensors` (weights, f16) and `NAME/card.json` (the model
//! card: configuration, training settings, data, split, final losses, crate version).
//! Loading checks the card against the weights and says what is wrong and where.

use std::path::{Path, PathBuf};

use burn::optim::OptimizerRecord;
use burn::prelude::*;
use burn::store::{
    BurnpackStore, HalfPrecisionAdapter, ModuleSnapshot, ModuleStore, SafetensorsStore,
};
use serde::{Deserialize, Serialize};

use super::{Autoencoder, ModelConfig};
use crate::files::Files;

/// Why a model could not be saved or loaded.
#[derive(Debug, thiserror::Error)]
pub enum ModelIoError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Json(#[from] crate::fsutil::JsonError),
    #[error("{path}: {message}")]
    Weights { path: PathBuf, message: String },
    #[error("{path}: model card says {found}, expected {expected}")]
    Mismatch {
        path: PathBuf,
        expected: String,
        found: String,
    },
    #[error(transparent)]
    Latent(#[from] super::latent::LatentError),
    #[error(transparent)]
    Directions(#[from] super::directions::DirectionsError),
}

/// Training settings recorded in the card.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainSettings {
    pub batch_size: usize,
    pub epochs: usize,
    /// Peak learning rate; cosine decay to `learning_rate · final_lr_ratio` at the end.
    pub learning_rate: f64,
    #[serde(default = "one")]
    pub final_lr_ratio: f64,
    pub weight_decay: f64,
    pub adam_epsilon: f64,
    pub seed: u64,
    /// Optimiser steps taken (τ_max of the PITA schedule is epochs × steps per epoch).
    pub steps: u64,
    /// Weight of the physics loss on mixed codes (`pita train --mix-physics`; None: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix_physics: Option<f64>,
    /// Reach of the mixed codes beyond a pair (`pita train --mix-reach`; None: 0.25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix_reach: Option<f64>,
    /// Weight of the mixed decodes' distance to the mix of the decodes (`pita train
    /// --mix-lerp`; None: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix_lerp: Option<f64>,
    /// Mixing weights beyond a pair that get that pull (`--mix-lerp-reach`; None: all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix_lerp_reach: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// Where the training data came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataInfo {
    pub dir: String,
    pub train_recordings: Vec<u32>,
    pub validation_recordings: Vec<u32>,
    pub train_windows: usize,
    pub validation_windows: usize,
    pub window_stride: usize,
}

/// Final losses (L_rec in m² per window; total is what was minimised).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct FinalLosses {
    pub train_total: f64,
    pub train_rec: f64,
    pub validation_total: f64,
    pub validation_rec: f64,
}

/// The JSON model card saved beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCard {
    pub format: String,
    pub crate_version: String,
    pub config: ModelConfig,
    pub parameters: usize,
    pub training: Option<TrainSettings>,
    pub data: Option<DataInfo>,
    pub losses: Option<FinalLosses>,
}

/// Card format tag; bumped when the layout changes.
pub const CARD_FORMAT: &str = "pita-model-card/1";

impl ModelCard {
    /// A card for a freshly built model.
    pub fn new(config: ModelConfig) -> ModelCard {
        ModelCard {
            format: CARD_FORMAT.into(),
            crate_version: env!("CARGO_PKG_VERSION").into(),
            parameters: config.num_params(),
            config,
            training: None,
            data: None,
            losses: None,
        }
    }
}

/// The weights' file name in a model folder.
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// The card's file name in a model folder.
pub const CARD_FILE: &str = "card.json";

/// Paths of a model folder.
pub fn weights_path(dir: &Path) -> PathBuf {
    dir.join(WEIGHTS_FILE)
}

/// The card's path in a model folder.
pub fn card_path(dir: &Path) -> PathBuf {
    dir.join(CARD_FILE)
}

/// Saves weights (f16) and card into `dir`, each written to a temporary file first.
pub fn save(dir: &Path, net: &Autoencoder, card: &ModelCard) -> Result<(), ModelIoError> {
    std::fs::create_dir_all(dir).map_err(|source| ModelIoError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let wp = weights_path(dir);
    let wtmp = dir.join("model.safetensors.tmp");
    let mut store = SafetensorsStore::from_file(&wtmp)
        .overwrite(true)
        .metadata("variant", card.config.variant.as_str())
        .with_to_adapter(HalfPrecisionAdapter::new());
    net.save_into(&mut store)
        .map_err(|e| ModelIoError::Weights {
            path: wtmp.clone(),
            message: e.to_string(),
        })?;
    rename(&wtmp, &wp)?;
    write_json(&card_path(dir), card)
}

fn rename(from: &Path, to: &Path) -> Result<(), ModelIoError> {
    std::fs::rename(from, to).map_err(|source| ModelIoError::Io {
        path: to.to_path_buf(),
        source,
    })
}

/// Writes pretty JSON to a temporary file beside `path`, then renames it into place.
fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ModelIoError> {
    let text = serde_json::to_string_pretty(value).expect("value serialises");
    crate::fsutil::write_bytes_atomic(path, (text + "\n").as_bytes()).map_err(|e| {
        ModelIoError::Io {
            path: e.path,
            source: e.source,
        }
    })
}

/// Loads `store` (the file `path`) into `net`; every tensor must be present and fit.
/// `hint` is appended to a read error.
fn apply_weights<S: ModuleStore>(
    net: &mut Autoencoder,
    store: &mut S,
    path: &Path,
    hint: &str,
) -> Result<(), ModelIoError> {
    let res = net.load_from(store).map_err(|e| ModelIoError::Weights {
        path: path.to_path_buf(),
        message: format!("{e}{hint}"),
    })?;
    if !res.errors.is_empty() || !res.missing.is_empty() {
        return Err(ModelIoError::Weights {
            path: path.to_path_buf(),
            message: format!("missing {:?}, errors {:?}", res.missing, res.errors),
        });
    }
    Ok(())
}

/// Where a training run is after an epoch: enough, with the checkpoint's weights and
/// optimiser state, to continue bit for bit as if it had never stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    /// Epochs completed.
    pub epoch: usize,
    /// Optimiser steps taken.
    pub step: u64,
    /// The configuration trained (with the calibrated physics weights).
    pub config: ModelConfig,
    /// The run's seed (the batch order is replayed from it).
    pub seed: u64,
    pub batch_size: usize,
    /// The last completed epoch's losses.
    pub losses: FinalLosses,
}

/// The checkpoint folder of a model folder (f32 weights, optimiser state, state.json).
pub fn checkpoint_dir(dir: &Path) -> PathBuf {
    dir.join("checkpoint")
}

/// Saves a full-precision checkpoint into `dir/checkpoint`: weights with their parameter
/// ids (so the optimiser state matches them on reload), AdamW moments, and the state.
pub fn save_checkpoint(
    dir: &Path,
    net: &Autoencoder,
    optim: OptimizerRecord,
    state: &CheckpointState,
) -> Result<(), ModelIoError> {
    let cdir = checkpoint_dir(dir);
    std::fs::create_dir_all(&cdir).map_err(|source| ModelIoError::Io {
        path: cdir.clone(),
        source,
    })?;
    let mtmp = cdir.join("model.bpk.tmp");
    let mut store = BurnpackStore::from_file(&mtmp)
        .auto_extension(false)
        .overwrite(true);
    net.save_into(&mut store)
        .map_err(|e| ModelIoError::Weights {
            path: mtmp.clone(),
            message: e.to_string(),
        })?;
    rename(&mtmp, &cdir.join("model.bpk"))?;
    let otmp = cdir.join("optimizer.bpk.tmp");
    optim.save(&otmp).map_err(|e| ModelIoError::Weights {
        path: otmp.clone(),
        message: e.to_string(),
    })?;
    rename(&otmp, &cdir.join("optimizer.bpk"))?;
    write_json(&cdir.join("state.json"), state)
}

/// Loads the checkpoint in `dir/checkpoint` onto `device`.
pub fn load_checkpoint(
    dir: &Path,
    device: &Device,
) -> Result<(Autoencoder, OptimizerRecord, CheckpointState), ModelIoError> {
    let cdir = checkpoint_dir(dir);
    let sp = cdir.join("state.json");
    let state: CheckpointState = crate::fsutil::read_json(&sp)?;
    let mp = cdir.join("model.bpk");
    if !mp.is_file() {
        return Err(ModelIoError::Io {
            path: mp,
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "checkpoint weights not found",
            ),
        });
    }
    let mut net = Autoencoder::new(&state.config, device);
    let mut store = BurnpackStore::from_file(&mp).auto_extension(false);
    apply_weights(&mut net, &mut store, &mp, "")?;
    let op = cdir.join("optimizer.bpk");
    let optim = OptimizerRecord::load(&op).map_err(|e| ModelIoError::Weights {
        path: op.clone(),
        message: e.to_string(),
    })?;
    Ok((net, optim, state))
}

/// Reads a model card.
pub fn read_card(dir: &Path) -> Result<ModelCard, ModelIoError> {
    read_card_from(&Files::dir(dir))
}

/// Reads the model card of a model folder on disk or in memory.
pub fn read_card_from(files: &Files) -> Result<ModelCard, ModelIoError> {
    let cp = files.path_of(CARD_FILE);
    let text = files.read(CARD_FILE).map_err(|source| ModelIoError::Io {
        path: cp.clone(),
        source,
    })?;
    let card: ModelCard = crate::fsutil::parse_json(&text, &cp)?;
    if card.format != CARD_FORMAT {
        return Err(ModelIoError::Mismatch {
            path: cp,
            expected: format!("format {CARD_FORMAT}"),
            found: format!("format {}", card.format),
        });
    }
    if let Err(message) = card.config.validate() {
        return Err(ModelIoError::Mismatch {
            path: cp.clone(),
            expected: "a configuration that can be built".into(),
            found: message.to_string(),
        });
    }
    if card.parameters != card.config.num_params() {
        return Err(ModelIoError::Mismatch {
            path: cp,
            expected: format!(
                "{} parameters for its configuration",
                card.config.num_params()
            ),
            found: format!("{} parameters", card.parameters),
        });
    }
    Ok(card)
}

/// Loads the model in `dir` onto `device` (f32), checking every tensor's shape.
pub fn load(dir: &Path, device: &Device) -> Result<(Autoencoder, ModelCard), ModelIoError> {
    load_from(&Files::dir(dir), device)
}

/// [`load`] from a model folder on disk or in memory.
pub fn load_from(files: &Files, device: &Device) -> Result<(Autoencoder, ModelCard), ModelIoError> {
    let card = read_card_from(files)?;
    let mut net = Autoencoder::new(&card.config, device);
    let wp = files.path_of(WEIGHTS_FILE);
    let hint = format!(
        " (does {} belong to this card?)",
        files.path_of(CARD_FILE).display()
    );
    let missing = || ModelIoError::Io {
        path: wp.clone(),
        source: std::io::Error::new(std::io::ErrorKind::NotFound, "weights file not found"),
    };
    let mut store = match files {
        Files::Dir(d) => {
            let path = weights_path(d);
            if !path.is_file() {
                return Err(missing());
            }
            SafetensorsStore::from_file(path)
        }
        Files::Memory(_) => {
            let bytes = files.read(WEIGHTS_FILE).map_err(|_| missing())?;
            SafetensorsStore::from_bytes(Some(bytes.to_vec()))
        }
    }
    .with_from_adapter(HalfPrecisionAdapter::new());
    apply_weights(&mut net, &mut store, &wp, &hint)?;
    Ok((net, card))
}
