//! Checkpoint and resume: one epoch, stop, resume for a second must equal two epochs
//! straight, bit for bit (weights, AdamW moments, batch order and PITA schedule).
//! Alone in its test binary: burn's flex RNG is process-global.

use std::path::Path;

use burn::prelude::*;

use pita::dataset::round;
use pita::model::io;
use pita::model::train::{train, TrainOptions};
use pita::model::{ModelConfig, Variant};

/// The checkpointed network's output on a fixed input (equal outputs ⇔ equal weights here).
fn outputs(dir: &Path) -> Vec<f32> {
    let device = Device::flex();
    let (net, _, _) = io::load_checkpoint(dir, &device).expect("checkpoint loads");
    let x: Vec<f32> = (0..2 * 48).map(|i| (i as f32 * 0.37).sin()).collect();
    let x = Tensor::<2>::from_data(TensorData::new(x, [2, 48]), &device);
    net.decode(net.encode(x))
        .into_data()
        .try_into_vec::<f32>()
        .unwrap()
}

#[test]
fn resume_equals_an_uninterrupted_run() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample");
    let recs = round::read_dir(&data).expect("sample reads");
    let tmp = tempfile::tempdir().unwrap();
    let opts = |out: &Path, epochs: usize, resume: bool| {
        let mut o = TrainOptions::new(ModelConfig::tiny(Variant::PitaRec, 24), out.to_path_buf());
        o.epochs = epochs;
        o.batch_size = 64;
        o.window_stride = 150;
        o.validation_ratio = 0.34;
        o.seed = 3;
        o.resume = resume;
        // The mixed codes' terms too: their draws must replay exactly on resume.
        o.mix_physics = Some(1.0);
        o.mix_lerp = Some(0.5);
        o.mix_lerp_reach = Some(0.0);
        o
    };
    let straight = tmp.path().join("straight");
    let split = tmp.path().join("split");
    let mut lerps = Vec::new();
    let a = train(&recs, &data, &opts(&straight, 2, false), &mut |p| {
        lerps.extend(p.lerp)
    })
    .unwrap();
    let settings = a.training.as_ref().expect("card has training settings");
    assert_eq!(
        settings.mix_lerp,
        Some(0.5),
        "--mix-lerp recorded in the card"
    );
    assert!(
        !lerps.is_empty() && lerps.iter().all(|d| d.is_finite() && *d > 0.0),
        "the mix-lerp distance is reported: {lerps:?}"
    );
    let mut first = opts(&split, 2, false);
    first.stop_after = Some(1);
    train(&recs, &data, &first, &mut |_| {}).unwrap();
    let b = train(&recs, &data, &opts(&split, 2, true), &mut |_| {}).unwrap();
    assert_eq!(a.losses, b.losses, "final losses differ after resume");
    assert_eq!(
        a.config, b.config,
        "calibrated weights w1..w6 must survive resume"
    );
    assert_eq!(
        outputs(&straight),
        outputs(&split),
        "weights differ after resume"
    );

    // A checkpoint of another variant is refused with the file named.
    let mut other = opts(&split, 3, true);
    other.config = ModelConfig::tiny(Variant::Ae, 24);
    let err = train(&recs, &data, &other, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("state.json") && err.contains("variant"),
        "{err}"
    );
    // No checkpoint: a clear error naming the file.
    let err = train(
        &recs,
        &data,
        &opts(&tmp.path().join("none"), 1, true),
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("checkpoint"), "{err}");

    // A learning rate that blows the weights up stops at the step with the term named.
    let mut wild = opts(&tmp.path().join("wild"), 2, false);
    wild.learning_rate = 1e30;
    let err = train(&recs, &data, &wild, &mut |_| {}).unwrap_err();
    match &err {
        pita::model::train::TrainError::Diverged { step, term, .. } => {
            assert!(*step >= 1 && !term.is_empty(), "{err}");
        }
        e => panic!("expected Diverged, got {e}"),
    }
    assert!(err.to_string().contains("became"), "{err}");
}
