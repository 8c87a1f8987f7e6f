//! Where a paper-size training step spends its time: forward, loss, backward and the
//! optimiser step, each averaged over 20 steps (after 5 untimed ones) at batch 256, with
//! burn's AdamW or the fused one. `pita bench` gives only the total.
//!
//! `cargo run --release --example train_profile -- [ae|action|pita-rec|pita-phy] [burn|fused]`
//! (default `pita-rec fused`). `NO_REUSE=1` keeps glibc's allocator defaults
//! (see `pita::model::optim::reuse_freed_buffers`).

use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;
use pita::model::bench::synthetic_rows;
use pita::model::loss::loss;
use pita::model::optim::{reuse_freed_buffers, FusedAdamW};
use pita::model::{Autoencoder, ModelConfig, Variant};
use std::time::Instant;

fn main() {
    if std::env::var_os("NO_REUSE").is_none() {
        reuse_freed_buffers();
    }
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "pita-rec".into());
    let Some(variant) = Variant::parse(&name) else {
        eprintln!("unknown variant {name}");
        std::process::exit(2);
    };
    let fused = args.next().is_none_or(|a| a != "burn");
    let cfg = ModelConfig::paper(variant);
    let device = Device::flex().autodiff();
    device.seed(1);
    let mut net = Autoencoder::new(&cfg, &device);
    let mut optim = if fused {
        FusedAdamW::new(1e-4).init()
    } else {
        AdamWConfig::new()
            .with_epsilon(1e-8)
            .with_weight_decay(1e-4)
            .init()
    };
    let batch = 256;
    let rows = synthetic_rows(&cfg, batch, 1);
    let input = Tensor::<2>::from_data(TensorData::new(rows, [batch, 2 * cfg.t]), &device);
    let (warmup, timed) = (5, 20);
    let mut acc = [0.0f64; 4];
    for i in 0..warmup + timed {
        let t0 = Instant::now();
        let out = net.decode(net.encode(input.clone()));
        let t1 = Instant::now();
        let l = loss(&cfg, &out, &input, 0.5);
        let _ = l.total.clone().into_scalar::<f32>();
        let t2 = Instant::now();
        let g = l.total.backward();
        let t3 = Instant::now();
        let grads = GradientsParams::from_grads(g, &net);
        net = optim.step(1e-4, net, grads);
        let t4 = Instant::now();
        if i >= warmup {
            for (a, d) in acc.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2, t4 - t3]) {
                *a += d.as_secs_f64() * 1e3 / timed as f64;
            }
        }
    }
    println!(
        "{} ({} AdamW): forward {:.1} ms, loss {:.1} ms, backward {:.1} ms, optimiser {:.1} ms; step {:.1} ms ({:.0} samples/s)",
        variant.as_str(),
        if fused { "fused" } else { "burn's" },
        acc[0],
        acc[1],
        acc[2],
        acc[3],
        acc.iter().sum::<f64>(),
        batch as f64 * 1e3 / acc.iter().sum::<f64>(),
    );
}
