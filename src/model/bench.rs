//! Throughput measurements at the paper's size: training samples/s of each variant
//! (forward, loss, backward, AdamW step on one batch) and one-sample decode latency.
//! `pita bench` prints them; `benches/train_torch.py` measures the same in PyTorch.

use web_time::Instant;

use burn::optim::GradientsParams;
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::infer::Model;
use super::io::ModelCard;
use super::loss::loss;
use super::optim::FusedAdamW;
use super::{Autoencoder, ModelConfig, Variant};

/// Normalised smooth input rows: arcs at random speeds and curvatures (only the cost is
/// measured, but the physics terms should see plausible magnitudes).
pub fn synthetic_rows(cfg: &ModelConfig, n: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = cfg.t;
    let mut out = Vec::with_capacity(n * 2 * t);
    for _ in 0..n {
        let v: f64 = rng.gen_range(2.0..14.0);
        let k: f64 = rng.gen_range(-0.05..0.05);
        let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
        let mut xs = Vec::with_capacity(t);
        let mut ys = Vec::with_capacity(t);
        for _ in 0..t {
            xs.push((x / cfg.norm.position) as f32);
            ys.push((y / cfg.norm.position) as f32);
            x += v * th.cos() * cfg.dt;
            y += v * th.sin() * cfg.dt;
            th += v * k * cfg.dt;
        }
        out.extend(xs);
        out.extend(ys);
    }
    out
}

/// One variant's measured training throughput.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrainThroughput {
    pub variant: String,
    pub batch: usize,
    pub steps: usize,
    pub seconds: f64,
    pub samples_per_s: f64,
}

/// Times `steps` training steps (after `warmup` untimed ones) of `variant` at the
/// paper's size with batch `batch`.
pub fn train_throughput(
    variant: Variant,
    batch: usize,
    warmup: usize,
    steps: usize,
) -> TrainThroughput {
    let cfg = ModelConfig::paper(variant);
    let device = Device::flex().autodiff();
    device.seed(1);
    let mut net = Autoencoder::new(&cfg, &device);
    let mut optim = FusedAdamW::new(1e-4).init();
    let rows = synthetic_rows(&cfg, batch, 1);
    let input = Tensor::<2>::from_data(TensorData::new(rows, [batch, 2 * cfg.t]), &device);
    let mut run = |n: usize, net: Autoencoder| {
        let mut net = net;
        for _ in 0..n {
            let out = net.decode(net.encode(input.clone()));
            let l = loss(&cfg, &out, &input, 0.5);
            // Read the loss as training does (it syncs and is what the progress bar shows).
            let _ = l.total.clone().into_scalar::<f32>();
            let grads = GradientsParams::from_grads(l.total.backward(), &net);
            net = optim.step(1e-4, net, grads);
        }
        net
    };
    net = run(warmup, net);
    let t0 = Instant::now();
    let _ = run(steps, net);
    let seconds = t0.elapsed().as_secs_f64();
    TrainThroughput {
        variant: variant.as_str().into(),
        batch,
        steps,
        seconds,
        samples_per_s: (batch * steps) as f64 / seconds,
    }
}

/// Median wall time (ms) of decoding one latent code into a full [`super::infer::Reconstruction`]
/// with a paper-size model of `variant` (untrained weights: the cost does not depend on them).
pub fn decode_latency_ms(variant: Variant, repeats: usize) -> f64 {
    let cfg = ModelConfig::paper(variant);
    let device = Device::flex();
    device.seed(2);
    let net = Autoencoder::new(&cfg, &device);
    let model = Model::from_net(&net, ModelCard::new(cfg.clone()));
    let z: Vec<f32> = (0..cfg.latent).map(|i| (i as f32 * 0.1).sin()).collect();
    for _ in 0..5 {
        let _ = model.decode(&z);
    }
    let mut times: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let t0 = Instant::now();
            let r = model.decode(&z);
            let dt = t0.elapsed().as_secs_f64() * 1e3;
            assert!(r.is_ok());
            dt
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}
