//! The autoencoders' building blocks against the f64 reference implementations in
//! `kbm` (RK4, central differences), on small inputs; shapes and parameter counts;
//! a tiny training run that must reduce the loss.

use burn::module::Module;
use burn::prelude::*;

use pita::kbm::{gradient, rollout, Control, State, DT};
use pita::model::loss::{loss, physics_terms, rk4_rollout, time_gradient, Trajectory};
use pita::model::{Autoencoder, ModelConfig, Variant};

fn dev() -> Device {
    Device::flex()
}

fn t2(rows: &[Vec<f64>]) -> Tensor<2> {
    let n = rows.len();
    let m = rows[0].len();
    let flat: Vec<f32> = rows.iter().flatten().map(|v| *v as f32).collect();
    Tensor::from_data(TensorData::new(flat, [n, m]), &dev())
}

fn to_vec(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().unwrap()
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

/// Deterministic pseudo-random numbers in [-1, 1).
fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// A car's window at the origin with positions `xy`.
fn car_window(xy: Vec<[f64; 2]>) -> pita::dataset::windows::Window {
    use pita::dataset::windows::{StartPose, Window};
    Window {
        recording_id: 0,
        location_id: 0,
        track_id: 1,
        class: pita::dataset::Class::Car,
        start_frame: 0,
        pose: StartPose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        xy,
    }
}

/// Relative closeness with an absolute floor at f32 resolution of values near zero.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1.0)
}

#[test]
fn time_gradient_is_numpy_gradient() {
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|k| noise(9, k).iter().map(|v| v * 10.0).collect())
        .collect();
    let g = to_vec(time_gradient(&t2(&rows), DT));
    for (r, row) in rows.iter().enumerate() {
        let want = gradient(row, DT);
        for (i, w) in want.iter().enumerate() {
            assert!(
                close(g[r * 9 + i] as f64, *w, 1e-4),
                "row {r} step {i}: {} vs {w}",
                g[r * 9 + i]
            );
        }
    }
}

#[test]
fn tensor_rk4_matches_kbm_rollout() {
    let t = 40;
    let b = 3;
    let mut kap = Vec::new();
    let mut acc = Vec::new();
    let mut s0s = Vec::new();
    for k in 0..b {
        kap.push(
            noise(t, 10 + k as u64)
                .iter()
                .map(|v| v * 0.1)
                .collect::<Vec<f64>>(),
        );
        acc.push(
            noise(t, 20 + k as u64)
                .iter()
                .map(|v| v * 2.0)
                .collect::<Vec<f64>>(),
        );
        s0s.push(State {
            x: k as f64,
            y: -1.0,
            theta: 0.3 * k as f64,
            v: 5.0 + k as f64,
        });
    }
    let col = |f: &dyn Fn(&State) -> f64| t2(&s0s.iter().map(|s| vec![f(s)]).collect::<Vec<_>>());
    let s0 = [
        col(&|s| s.x),
        col(&|s| s.y),
        col(&|s| s.theta),
        col(&|s| s.v),
    ];
    let [x, y, th, v] = rk4_rollout(s0, &t2(&kap), &t2(&acc), DT);
    let (x, y, th, v) = (to_vec(x), to_vec(y), to_vec(th), to_vec(v));
    for k in 0..b {
        let controls: Vec<Control> = (0..t - 1)
            .map(|i| Control {
                kappa: kap[k][i],
                a: acc[k][i],
            })
            .collect();
        let want = rollout(s0s[k], &controls, DT);
        assert_eq!(want.len(), t);
        for (i, w) in want.iter().enumerate() {
            let j = k * t + i;
            // f32 against f64 over 40 steps.
            assert!(
                close(x[j] as f64, w.x, 2e-5),
                "x {k} {i}: {} vs {}",
                x[j],
                w.x
            );
            assert!(
                close(y[j] as f64, w.y, 2e-5),
                "y {k} {i}: {} vs {}",
                y[j],
                w.y
            );
            assert!(close(th[j] as f64, w.theta, 2e-5), "θ {k} {i}");
            assert!(close(v[j] as f64, w.v, 2e-5), "v {k} {i}");
        }
    }
}

#[test]
#[allow(clippy::needless_range_loop)] // index-parallel arrays read clearest with an index
fn physics_terms_match_an_f64_computation() {
    let t = 30;
    let b = 2;
    let gen = |seed: u64, scale: f64, off: f64| -> Vec<Vec<f64>> {
        (0..b)
            .map(|k| {
                noise(t, seed + k as u64)
                    .iter()
                    .map(|v| v * scale + off)
                    .collect()
            })
            .collect()
    };
    let (xs, ys, ths, vs, ks, az) = (
        gen(1, 5.0, 0.0),
        gen(3, 5.0, 0.0),
        gen(5, 1.0, 0.0),
        gen(7, 3.0, 6.0),
        gen(9, 0.05, 0.0),
        gen(11, 1.0, 0.0),
    );
    let tr = Trajectory {
        x: t2(&xs),
        y: t2(&ys),
        theta: t2(&ths),
        v: t2(&vs),
        kappa: t2(&ks),
        a: t2(&az),
    };
    let got: Vec<f64> = physics_terms(&tr, DT, pita::model::PhysDiff::Central)
        .into_iter()
        .map(scalar)
        .collect();
    let mut want = [0.0f64; 6];
    for k in 0..b {
        let (dx, dy, dth, dv) = (
            gradient(&xs[k], DT),
            gradient(&ys[k], DT),
            gradient(&ths[k], DT),
            gradient(&vs[k], DT),
        );
        for i in 0..t {
            let (th, v) = (ths[k][i], vs[k][i]);
            want[0] += (dx[i] - v * th.cos()).powi(2);
            want[1] += (dy[i] - v * th.sin()).powi(2);
            want[2] += (dth[i] - v * ks[k][i]).powi(2);
            want[3] += (dv[i] - az[k][i]).powi(2);
            want[4] += ks[k][i].powi(2);
            want[5] += az[k][i].powi(2);
        }
    }
    for i in 0..6 {
        want[i] /= b as f64;
        assert!(
            close(got[i], want[i], 1e-4),
            "term {}: {} vs {}",
            i + 1,
            got[i],
            want[i]
        );
    }
}

#[test]
fn networks_have_the_configured_shapes_and_parameter_counts() {
    for v in Variant::ALL {
        let cfg = ModelConfig::paper(v);
        let net = Autoencoder::new(&cfg, &dev());
        assert_eq!(Module::num_params(&net), cfg.num_params(), "{v}");
        assert_eq!(net.encoder.depth(), 12);
        assert_eq!(net.decoder.depth(), 12);
        let tiny = ModelConfig::tiny(v, 20);
        let net = Autoencoder::new(&tiny, &dev());
        let x = Tensor::<2>::zeros([5, 40], &dev());
        let z = net.encode(x.clone());
        assert_eq!(z.dims(), [5, 16]);
        assert_eq!(net.decode(z).dims(), [5, v.output_dim(20)]);
    }
}

#[test]
fn pita_total_is_lambda_weighted_sum() {
    let mut cfg = ModelConfig::tiny(Variant::PitaRec, 12);
    cfg.phys.w = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
    let out = t2(&[noise(72, 1).iter().map(|v| v * 0.5).collect()]);
    let input = t2(&[noise(24, 2).iter().map(|v| v * 0.5).collect()]);
    let l = loss(&cfg, &out, &input, 0.25);
    let rec = scalar(l.rec.clone());
    let terms: Vec<f64> = l.phy.clone().unwrap().into_iter().map(scalar).collect();
    let p = cfg.preset.unwrap();
    let want = p.lambda1 * rec
        + 0.25
            * p.lambda2
            * terms
                .iter()
                .zip(cfg.phys.w)
                .map(|(t, w)| t * w)
                .sum::<f64>();
    assert!(close(scalar(l.total), want, 1e-5));
    // ae: the loss is the reconstruction loss, positions compared in metres.
    let cfg = ModelConfig::tiny(Variant::Ae, 12);
    let input = t2(&[vec![0.1; 24]]);
    let out = t2(&[vec![0.0; 24]]);
    let l = loss(&cfg, &out, &input, 1.0);
    let want = 24.0 * (0.1 * cfg.norm.position).powi(2);
    assert!(close(scalar(l.total), want, 1e-5), "{}", scalar(l.rec));
}

#[test]
fn save_load_round_trip_and_clear_errors() {
    use pita::model::io::{self, ModelCard};
    let dir = tempfile::tempdir().unwrap();
    let cfg = ModelConfig::tiny(Variant::PitaPhy, 20);
    let net = Autoencoder::new(&cfg, &dev());
    let x = Tensor::<2>::from_data(
        TensorData::new(
            noise(80, 4).iter().map(|v| *v as f32).collect::<Vec<_>>(),
            [2, 40],
        ),
        &dev(),
    );
    let before = to_vec(net.decode(net.encode(x.clone())));
    let card = ModelCard::new(cfg.clone());
    io::save(dir.path(), &net, &card).unwrap();
    let (back, card2) = io::load(dir.path(), &dev()).unwrap();
    assert_eq!(card2, card);
    let after = to_vec(back.decode(back.encode(x)));
    for (a, b) in before.iter().zip(&after) {
        // f16 weights: close, not equal.
        assert!((a - b).abs() < 2e-2 * a.abs().max(1.0), "{a} vs {b}");
    }
    // A card that does not match the weights: named in the error.
    let mut other = ModelCard::new(ModelConfig::tiny(Variant::Ae, 20));
    other.config.encoder_widths = vec![32, 48];
    other.parameters = other.config.num_params();
    std::fs::write(
        io::card_path(dir.path()),
        serde_json::to_string(&other).unwrap(),
    )
    .unwrap();
    let e = io::load(dir.path(), &dev()).unwrap_err().to_string();
    assert!(e.contains("model.safetensors"), "{e}");
    // A corrupt card: file, line and column.
    std::fs::write(io::card_path(dir.path()), "{\n  \"format\": 3,\n}").unwrap();
    let e = io::load(dir.path(), &dev()).unwrap_err().to_string();
    assert!(e.contains("card.json") && e.contains("line 2"), "{e}");
    // Missing weights.
    io::save(dir.path(), &net, &card).unwrap();
    std::fs::remove_file(io::weights_path(dir.path())).unwrap();
    let e = io::load(dir.path(), &dev()).unwrap_err().to_string();
    assert!(e.contains("model.safetensors"), "{e}");
    // Corrupt weights.
    std::fs::write(io::weights_path(dir.path()), b"not a safetensors file").unwrap();
    assert!(io::load(dir.path(), &dev()).is_err());
}

#[test]
fn encode_decode_give_positions_states_and_controls_for_every_variant() {
    use pita::dataset::windows::Window;
    use pita::model::infer::Model;
    use pita::model::io::ModelCard;
    let t = 20;
    let w = car_window((0..t).map(|k| [k as f64 * 0.3, 0.0]).collect());
    for v in Variant::ALL {
        let cfg = ModelConfig::tiny(v, t);
        let m = Model::from_net(&Autoencoder::new(&cfg, &dev()), ModelCard::new(cfg.clone()));
        let z = m.encode(&w).unwrap();
        assert_eq!(z.len(), cfg.latent);
        let r = m.decode(&z).unwrap();
        assert_eq!(
            (r.xy.len(), r.states.len(), r.controls.len()),
            (t, t, t),
            "{v}"
        );
        for (p, s) in r.xy.iter().zip(&r.states) {
            assert!(p[0].is_finite() && (p[0] - s.x).abs() < 1e-9 && (p[1] - s.y).abs() < 1e-9);
        }
        let batch = m.decode_batch(&[z.clone(), z.clone()]).unwrap();
        assert_eq!(batch[0], batch[1]);
        // A large batch goes through burn's kernels, a small one through DenseMlp: same numbers.
        let many = vec![z.clone(); pita::model::infer::DENSE_MAX_BATCH + 1];
        let big = m.decode_batch(&many).unwrap();
        for (a, b) in r.xy.iter().zip(&big[0].xy) {
            let d = (a[0] - b[0]).abs() + (a[1] - b[1]).abs();
            assert!(d < 1e-4, "{v}: dense and batched decodes differ by {d} m");
        }
        assert!(m.decode(&z[1..]).is_err(), "wrong latent size is an error");
        let short = Window {
            xy: w.xy[..5].to_vec(),
            ..w.clone()
        };
        assert!(m.encode(&short).is_err(), "wrong window length is an error");
        let mut bad = w.clone();
        bad.xy[3][1] = f64::NAN;
        assert_eq!(
            m.encode(&bad).unwrap_err(),
            pita::model::infer::InferError::NonFinite { frame: 3 }
        );
    }
}

#[test]
fn spline_head_decodes_piecewise_cubic_series_through_every_path() {
    use pita::model::infer::Model;
    use pita::model::io::{self, ModelCard};
    use pita::model::OutputBasis;
    let (t, h) = (40, 5);
    let w = car_window(
        (0..t)
            .map(|k| [k as f64 * 0.3, 0.01 * (k as f64).powi(2)])
            .collect(),
    );
    // Third differences of a cubic are constant: inside one knot interval the fourth
    // difference of a spline series vanishes, while a raw head's outputs are arbitrary.
    let max_fourth_inside_intervals = |q: &[f64]| {
        let mut worst: f64 = 0.0;
        for start in (0..t - h).step_by(h) {
            let d3: Vec<f64> = (start..start + h - 2)
                .map(|i| q[i + 3] - 3.0 * q[i + 2] + 3.0 * q[i + 1] - q[i])
                .collect();
            for p in d3.windows(2) {
                worst = worst.max((p[1] - p[0]).abs());
            }
        }
        worst
    };
    for v in Variant::ALL {
        let raw_cfg = ModelConfig::tiny(v, t);
        let mut cfg = raw_cfg.clone();
        cfg.basis = OutputBasis::Spline { knot_spacing: h };
        let (scalars, series) = v.output_layout();
        assert_eq!(cfg.head_dim(), scalars + series * ((t - 1).div_ceil(h) + 3));
        assert!(
            cfg.num_params() < raw_cfg.num_params(),
            "{v}: a smaller last layer"
        );
        let net = Autoencoder::new(&cfg, &dev());
        assert_eq!(Module::num_params(&net), cfg.num_params(), "{v}");
        let m = Model::from_net(&net, ModelCard::new(cfg.clone()));
        let z = m.encode(&w).unwrap();
        let r = m.decode(&z).unwrap();
        assert_eq!(r.xy.len(), t);
        let many = vec![z.clone(); pita::model::infer::DENSE_MAX_BATCH + 1];
        let big = m.decode_batch(&many).unwrap();
        for (a, b) in r.xy.iter().zip(&big[0].xy) {
            let d = (a[0] - b[0]).abs() + (a[1] - b[1]).abs();
            assert!(d < 1e-4, "{v}: dense and batched decodes differ by {d} m");
        }
        if v.is_pita() {
            let xs: Vec<f64> = r.xy.iter().map(|p| p[0]).collect();
            let vs: Vec<f64> = r.states.iter().map(|s| s.v).collect();
            let scale = xs.iter().chain(&vs).fold(1.0f64, |m, x| m.max(x.abs()));
            for q in [&xs, &vs] {
                let e = max_fourth_inside_intervals(q);
                assert!(
                    e < 1e-4 * scale,
                    "{v}: fourth difference {e} inside an interval"
                );
            }
            let raw = Model::from_net(
                &Autoencoder::new(&raw_cfg, &dev()),
                ModelCard::new(raw_cfg.clone()),
            );
            let rr = raw.decode(&raw.encode(&w).unwrap()).unwrap();
            let rx: Vec<f64> = rr.xy.iter().map(|p| p[0]).collect();
            assert!(
                max_fourth_inside_intervals(&rx) > 1e-3,
                "the measure must see a raw head's outputs"
            );
        }
        // Saved and loaded: the card keeps the basis, the head is rebuilt from it.
        let dir = tempfile::tempdir().unwrap();
        io::save(dir.path(), &net, &ModelCard::new(cfg.clone())).unwrap();
        let back = Model::load(dir.path()).unwrap();
        assert_eq!(back.config().basis, cfg.basis);
        let rb = back.decode(&z).unwrap();
        for (a, b) in r.xy.iter().zip(&rb.xy) {
            assert!(
                (a[0] - b[0]).abs() < 2e-2 * a[0].abs().max(1.0),
                "{v}: f16 round trip"
            );
        }
    }
}

#[test]
fn cards_written_before_the_output_basis_read_as_the_paper_model() {
    use pita::model::{OutputBasis, PhysDiff};
    let mut v = serde_json::to_value(ModelConfig::paper(Variant::PitaPhy)).unwrap();
    let obj = v.as_object_mut().unwrap();
    obj.remove("basis").expect("written");
    obj.remove("phys_diff").expect("written");
    let c: ModelConfig = serde_json::from_value(v).unwrap();
    assert_eq!(
        (c.basis, c.phys_diff),
        (OutputBasis::Raw, PhysDiff::Central)
    );
    let mut s = ModelConfig::paper(Variant::Ae);
    s.basis = OutputBasis::Spline { knot_spacing: 10 };
    let j = serde_json::to_string(&s).unwrap();
    assert!(
        j.contains(r#""basis":{"kind":"spline","knot_spacing":10}"#),
        "{j}"
    );
    assert_eq!(serde_json::from_str::<ModelConfig>(&j).unwrap(), s);
    s.basis = OutputBasis::Spline { knot_spacing: 0 };
    assert!(s
        .validate()
        .unwrap_err()
        .to_string()
        .contains("knot spacing"));
}

#[test]
fn staggered_differences_see_the_alternating_mode_central_ones_miss() {
    use pita::model::PhysDiff;
    // x alternates ±1 cm around a standstill: v = 0, θ = 0 everywhere.
    let t = 30;
    let x: Vec<f64> = (0..t)
        .map(|k| if k % 2 == 0 { 0.01 } else { -0.01 })
        .collect();
    let zero = || t2(&[vec![0.0; t]]);
    let tr = Trajectory {
        x: t2(&[x]),
        y: zero(),
        theta: zero(),
        v: zero(),
        kappa: zero(),
        a: zero(),
    };
    let central = scalar(physics_terms(&tr, DT, PhysDiff::Central)[0].clone());
    let stag = scalar(physics_terms(&tr, DT, PhysDiff::Staggered)[0].clone());
    // Central: only the one-sided ends see it (2 × (0.02/0.04)² = 0.5).
    assert!(central < 0.6, "{central}");
    // Staggered: every one of the 29 steps, (0.02 / 0.04)² each.
    assert!(close(stag, 29.0 * 0.25, 1e-4), "{stag}");
}

#[test]
fn a_mix_mixes_decodes_as_it_mixes_their_codes() {
    use pita::model::train::{mixed_codes, Mix, MIX_REACH};
    let z = t2(&[
        vec![0.0, 1.0],
        vec![1.0, -2.0],
        vec![2.5, 4.0],
        vec![-3.0, 0.5],
        vec![0.7, 0.2],
    ]);
    let mix = Mix::draw(5, 9, 4, MIX_REACH, &dev());
    // The same draw as the codes' mix of that (seed, step).
    assert_eq!(
        to_vec(mix.apply(&z)),
        to_vec(mixed_codes(&z, 9, 4, MIX_REACH))
    );
    // For an affine map of the codes, the mix of the images is the image of the mix: the
    // --mix-lerp target of a decoder that is affine along its chords is its own decode.
    let image = |t: &Tensor<2>| {
        let v = to_vec(t.clone());
        let rows: Vec<Vec<f64>> = v
            .chunks(2)
            .map(|c| {
                let (a, b) = (c[0] as f64, c[1] as f64);
                vec![2.0 * a - b + 1.0, 0.5 * b + 3.0, -a]
            })
            .collect();
        t2(&rows)
    };
    let lhs = to_vec(mix.apply(&image(&z)));
    let rhs = to_vec(image(&mix.apply(&z)));
    for (l, r) in lhs.iter().zip(&rhs) {
        assert!((l - r).abs() < 1e-4, "{lhs:?} against {rhs:?}");
    }
    // Not the identity: some row moved.
    assert_ne!(to_vec(mix.apply(&z)), to_vec(z));

    // `within` marks the rows whose weight λ lies in [−r, 1 + r). Recover λ and the
    // partner π from the mixes of i and i² (i + λ(π − i), i² + λ(π² − i²)).
    let n = 16;
    let mix = Mix::draw(n, 2, 11, MIX_REACH, &dev());
    let lin = to_vec(mix.apply(&t2(&(0..n).map(|i| vec![i as f64]).collect::<Vec<_>>())));
    let sq = to_vec(mix.apply(&t2(
        &(0..n).map(|i| vec![(i * i) as f64]).collect::<Vec<_>>(),
    )));
    let inside = to_vec(mix.within(0.0));
    assert!(to_vec(mix.within(MIX_REACH)).iter().all(|&w| w == 1.0));
    let (mut between, mut beyond) = (0, 0);
    for i in 0..n {
        let (fi, d1) = (i as f32, lin[i] - i as f32);
        if d1.abs() < 1e-4 {
            continue; // its own partner, or λ = 0
        }
        let sum = (sq[i] - fi * fi) / d1; // π + i
        let lambda = d1 / (sum - 2.0 * fi); // d1 / (π − i)
        let expect = (0.0..1.0).contains(&lambda);
        assert_eq!(inside[i] == 1.0, expect, "row {i}: λ {lambda}");
        if expect {
            between += 1;
        } else {
            beyond += 1;
        }
    }
    assert!(
        between > 0 && beyond > 0,
        "{between} between, {beyond} beyond"
    );
}

#[test]
fn mixed_codes_lie_between_and_a_little_beyond_the_batch_codes() {
    use pita::model::train::{mixed_codes, MIX_REACH};
    // Four codes on a line: every mix lies on it, within a quarter beyond its ends.
    let z = t2(&[
        vec![0.0, 0.0],
        vec![1.0, 2.0],
        vec![2.0, 4.0],
        vec![3.0, 6.0],
    ]);
    let m = to_vec(mixed_codes(&z, 5, 17, MIX_REACH));
    assert_eq!(m.len(), 8);
    for p in m.chunks(2) {
        assert!((p[1] - 2.0 * p[0]).abs() < 1e-5, "{p:?} off the line");
        assert!((-0.75..=3.75).contains(&p[0]), "{p:?} too far out");
    }
    // Deterministic in (seed, step), different across steps.
    assert_eq!(m, to_vec(mixed_codes(&z, 5, 17, MIX_REACH)));
    assert_ne!(m, to_vec(mixed_codes(&z, 5, 18, MIX_REACH)));
    // A reach of 1 goes as far as a whole pair beyond either code (here up to 3 beyond
    // the ends), and does go beyond the default's quarter.
    let far: Vec<f32> = (0..20)
        .flat_map(|step| to_vec(mixed_codes(&z, 5, step, 1.0)))
        .collect();
    for p in far.chunks(2) {
        assert!((p[1] - 2.0 * p[0]).abs() < 1e-4, "{p:?} off the line");
        assert!((-3.0..=6.0).contains(&p[0]), "{p:?} beyond reach 1");
    }
    assert!(
        far.chunks(2).any(|p| !(-0.75..=3.75).contains(&p[0])),
        "reach 1 never went beyond a quarter"
    );
}
