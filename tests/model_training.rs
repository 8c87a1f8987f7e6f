//! Training determinism and learning on a tiny action-space model. Alone in its test
//! binary: burn's flex RNG is process-global, so parallel tests would share it.

use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;

use pita::kbm::DT;
use pita::model::loss::loss;
use pita::model::{Autoencoder, ModelConfig, Variant};

#[test]
fn a_tiny_model_learns_and_is_deterministic() {
    let run = || {
        let device = Device::flex().autodiff();
        device.seed(7);
        let cfg = ModelConfig::tiny(Variant::Action, 16);
        let mut net = Autoencoder::new(&cfg, &device);
        let mut opt = AdamWConfig::new()
            .with_epsilon(1e-8)
            .with_weight_decay(0.0)
            .init();
        // Straight lines at different speeds, normalised.
        let rows: Vec<Vec<f64>> = (0..8)
            .map(|k| {
                let v = 3.0 + k as f64;
                let mut r: Vec<f64> = (0..16)
                    .map(|i| v * DT * i as f64 / cfg.norm.position)
                    .collect();
                r.extend(std::iter::repeat_n(0.0, 16));
                r
            })
            .collect();
        let flat: Vec<f32> = rows.iter().flatten().map(|v| *v as f32).collect();
        let input = Tensor::<2>::from_data(TensorData::new(flat, [8, 32]), &device);
        let mut losses = Vec::new();
        for _ in 0..60 {
            let out = net.decode(net.encode(input.clone()));
            let l = loss(&cfg, &out, &input, 1.0);
            losses.push(l.total.clone().into_scalar::<f32>() as f64);
            let g = GradientsParams::from_grads(l.total.backward(), &net);
            net = opt.step(3e-3, net, g);
        }
        losses
    };
    let a = run();
    assert!(a[59] < 0.2 * a[0], "loss {} → {}", a[0], a[59]);
    assert_eq!(a, run(), "same seed, same losses");
}
