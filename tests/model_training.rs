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

/// A two-layer ReLU network built from fixed numbers (no RNG: this binary's other test
/// owns the process-global one). The first weight has 20 000 elements, more than one
/// chunk of the fused optimiser's parallel loop.
fn fixed_net(device: &Device) -> Vec<burn::nn::Linear> {
    let values = |n: usize, salt: f32| -> Vec<f32> {
        (0..n)
            .map(|i| ((i as f32 * 0.618_034 + salt).fract() - 0.5) * 0.2)
            .collect()
    };
    let layer = |i: usize, o: usize, salt: f32| burn::nn::Linear {
        weight: burn::module::Param::from_tensor(Tensor::<2>::from_data(
            TensorData::new(values(i * o, salt), [i, o]),
            device,
        )),
        bias: Some(burn::module::Param::from_tensor(Tensor::<1>::from_data(
            TensorData::new(values(o, salt + 0.3), [o]),
            device,
        ))),
    };
    vec![layer(200, 100, 0.1), layer(100, 7, 0.7)]
}

fn forward(net: &[burn::nn::Linear], x: Tensor<2>) -> Tensor<2> {
    let h = burn::tensor::activation::relu(net[0].forward(x));
    net[1].forward(h)
}

/// Runs `steps` AdamW steps from `net` with `optim`, returning the net and every step's
/// outputs (bit patterns).
fn adamw_run(
    mut net: Vec<burn::nn::Linear>,
    optim: &mut burn::optim::ModuleOptimizer,
    steps: std::ops::Range<usize>,
    device: &Device,
) -> (Vec<burn::nn::Linear>, Vec<Vec<u32>>) {
    let x = Tensor::<2>::from_data(
        TensorData::new(
            (0..16 * 200)
                .map(|i| ((i * 37 % 101) as f32) / 50.0 - 1.0)
                .collect::<Vec<f32>>(),
            [16, 200],
        ),
        device,
    );
    let target = Tensor::<2>::from_data(
        TensorData::new(
            (0..16 * 7)
                .map(|i| ((i * 13 % 29) as f32) / 10.0)
                .collect::<Vec<f32>>(),
            [16, 7],
        ),
        device,
    );
    let mut outs = Vec::new();
    for step in steps {
        let y = forward(&net, x.clone());
        outs.push(
            y.clone()
                .into_data()
                .iter::<f32>()
                .map(f32::to_bits)
                .collect(),
        );
        let l = (y - target.clone()).powi_scalar(2).mean();
        let g = GradientsParams::from_grads(l.backward(), &net);
        // A changing learning rate, as the cosine schedule gives.
        net = optim.step(1e-3 * (1.0 + 0.1 * step as f64), net, g);
    }
    (net, outs)
}

#[test]
fn fused_adamw_is_burns_adamw_bit_for_bit_and_shares_its_checkpoints() {
    use pita::model::optim::FusedAdamW;
    let device = Device::flex().autodiff();
    for decay in [0.0f32, 0.05] {
        let burn_opt = || {
            AdamWConfig::new()
                .with_beta_1(0.9)
                .with_beta_2(0.999)
                .with_epsilon(1e-8)
                .with_weight_decay(decay)
                .init()
        };
        let mut reference = burn_opt();
        let mut fused = FusedAdamW::new(decay).init();
        let (net_b, outs_b) = adamw_run(fixed_net(&device), &mut reference, 0..12, &device);
        let (net_f, outs_f) = adamw_run(fixed_net(&device), &mut fused, 0..12, &device);
        assert_eq!(outs_b, outs_f, "weight decay {decay}: outputs differ");
        assert_eq!(
            reference.to_record().len(),
            8,
            "two moments of four parameters"
        );
        assert_eq!(fused.to_record().len(), 8, "two moments of four parameters");
        // A checkpoint of burn's optimiser continues in the fused one, and the other way:
        // the moments and step counts are the same, under the same names.
        let mut f_from_b = FusedAdamW::new(decay)
            .init()
            .load_record(reference.to_record());
        let mut b_from_f = burn_opt().load_record(fused.to_record());
        let (_, a) = adamw_run(net_b.clone(), &mut reference, 12..20, &device);
        let (_, b) = adamw_run(net_b, &mut f_from_b, 12..20, &device);
        let (_, c) = adamw_run(net_f, &mut b_from_f, 12..20, &device);
        assert_eq!(a, b, "weight decay {decay}: resumed in the fused optimiser");
        assert_eq!(a, c, "weight decay {decay}: resumed in burn's optimiser");
        assert_ne!(a[0], a[7], "the steps changed the network");
    }
}
