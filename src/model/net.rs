//! The networks: a plain MLP encoder and decoder (the paper's "traditional layout"),
//! ReLU between layers, linear output layers (GELU measured 1.4× slower to train on CPU).

use burn::nn::{Initializer, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation;

/// A stack of linear layers with ReLU between them (none after the last).
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
}

impl Mlp {
    /// Layers `dims[0] → dims[1] → … → dims[n]` on `device`. Weights are He-initialised
    /// (normal, gain √2, keeping the activations' variance through the 12 ReLU layers;
    /// burn's default, PyTorch's, shrinks it sixfold per layer and left the paper-size
    /// models on a plateau that predicts the mean trajectory); the linear output layer
    /// uses gain 1.
    pub fn new(dims: &[usize], device: &Device) -> Mlp {
        let n = dims.len().saturating_sub(1);
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let gain = if i + 1 < n {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                LinearConfig::new(w[0], w[1])
                    .with_initializer(Initializer::KaimingNormal {
                        gain,
                        fan_out_only: false,
                    })
                    .init(device)
            })
            .collect();
        Mlp { layers }
    }

    /// [batch, dims[0]] → [batch, dims[n]].
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i + 1 < n {
                x = activation::relu(x);
            }
        }
        x
    }

    /// Number of linear layers.
    pub fn depth(&self) -> usize {
        self.layers.len()
    }
}

/// Encoder and decoder of one variant.
#[derive(Module, Debug)]
pub struct Autoencoder {
    pub encoder: Mlp,
    pub decoder: Mlp,
}

impl Autoencoder {
    /// The network a configuration describes (weights drawn lazily, from the device's RNG).
    pub fn new(cfg: &super::ModelConfig, device: &Device) -> Autoencoder {
        Autoencoder {
            encoder: Mlp::new(&cfg.encoder_dims(), device),
            decoder: Mlp::new(&cfg.decoder_dims(), device),
        }
    }

    /// Normalised positions [batch, 2T] → latent [batch, latent].
    pub fn encode(&self, x: Tensor<2>) -> Tensor<2> {
        self.encoder.forward(x)
    }

    /// Latent [batch, latent] → raw (normalised) outputs [batch, output_dim].
    pub fn decode(&self, z: Tensor<2>) -> Tensor<2> {
        self.decoder.forward(z)
    }
}
