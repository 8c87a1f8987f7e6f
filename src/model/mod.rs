//! The paper's trajectory autoencoders (plain, action-space, PITA): configuration,
//! networks, losses, training, inference, the latent PCA the sliders move along, and
//! finding models on disk. Burn with the pure-Rust `flex` CPU backend; the backend is chosen
//! at run time through the `Device` (autodiff for training, plain for inference).

pub mod bench;
pub mod catalog;
pub mod config;
pub mod directions;
pub mod infer;
pub mod io;
pub mod latent;
pub mod latent_fit;
pub mod loss;
pub mod net;
pub mod optim;
pub mod train;

pub use config::{
    schedule_alpha, InvalidConfig, ModelConfig, Normalization, OutputBasis, PhysDiff, PhysWeights,
    Preset, Variant,
};
pub use net::{Autoencoder, Mlp, OutputHead};

/// The product's model: what the app, `pita generate` and `pita mine` use unless told
/// otherwise, and the one the browser build bundles. PITA with the spline output head and
/// staggered differences (models/README.md says why).
pub const DEFAULT_MODEL: &str = "pita-smooth";
