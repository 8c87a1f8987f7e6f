//! The bad-input corpus (`tests/bad-inputs/`, made by its `make_corpus.py`, expectations in
//! its `cases.tsv`): every malformed input real users produce gives a clear error naming the
//! file, line and field, or is a documented tolerance; the CLI exits non-zero, never panics,
//! and leaves no output file behind. Plus cases built at run time: model weights that are
//! missing, truncated or another model's; a very large file; bad command-line arguments.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn corpus() -> PathBuf {
    Path::new(ROOT).join("tests/bad-inputs")
}

fn pita(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pita"))
        .args(args)
        .current_dir(ROOT)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("pita runs")
}

/// One run's failures against its expectation (empty: as expected).
fn judge(
    what: &str,
    out: &Output,
    ok: bool,
    expect: &[&str],
    output: Option<&Path>,
) -> Vec<String> {
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut bad = Vec::new();
    if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
        bad.push(format!("{what}: panicked: {stderr}"));
    }
    if out.status.success() != ok {
        bad.push(format!(
            "{what}: expected {}, got {} (stderr: {})",
            if ok { "success" } else { "an error" },
            out.status,
            stderr.trim()
        ));
    }
    let text = if ok { &stdout } else { &stderr };
    for e in expect {
        if !text.contains(e) {
            bad.push(format!("{what}: message lacks {e:?}: {}", text.trim()));
        }
    }
    if let Some(p) = output {
        if !ok {
            let leftovers: Vec<_> = p
                .parent()
                .and_then(|d| std::fs::read_dir(d).ok())
                .map(|rd| rd.filter_map(Result::ok).map(|e| e.path()).collect())
                .unwrap_or_default();
            if !leftovers.is_empty() {
                bad.push(format!("{what}: left output behind: {leftovers:?}"));
            }
        }
    }
    bad
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A model folder with `card` as its card beside the bundled pita-phy's weights and latent.
fn model_with_card(dir: &Path, card: &[u8]) -> PathBuf {
    let m = dir.join("model");
    copy_dir(&Path::new(ROOT).join("models/pita-phy"), &m);
    std::fs::write(m.join("card.json"), card).unwrap();
    m
}

/// `pita generate` of the sample's track 14 with `model`, JSON to `out`.
fn generate_args(model: &str, out: &str) -> Vec<String> {
    [
        "generate",
        "--data",
        "assets/sample",
        "--recording",
        "0",
        "--track",
        "14",
        "--model",
        model,
        "--format",
        "json",
        "--out",
        out,
    ]
    .map(String::from)
    .to_vec()
}

fn generate_with(model: &Path, out: &Path) -> Output {
    let args = generate_args(s(model), s(out));
    pita(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn corpus_cases_give_their_expected_outcome() {
    let table = std::fs::read_to_string(corpus().join("cases.tsv")).unwrap();
    let mut failures = Vec::new();
    let mut n = 0;
    for line in table
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let cols: Vec<&str> = line.split('\t').collect();
        assert!(cols.len() >= 3, "cases.tsv: bad row {line:?}");
        let (kind, case, ok) = (cols[0], cols[1], cols[2] == "ok");
        let expect: Vec<&str> = cols
            .get(3)
            .map(|e| e.split('|').collect())
            .unwrap_or_default();
        let tmp = tempfile::tempdir().unwrap();
        let out_dir = tmp.path().join("out");
        std::fs::create_dir(&out_dir).unwrap();
        n += 1;
        match kind {
            "round" => {
                let data = tmp.path().join("data");
                copy_dir(&corpus().join("round").join(case), &data);
                let what = format!("round/{case}: pita info");
                failures.extend(judge(&what, &pita(&["info", s(&data)]), ok, &expect, None));
                let png = out_dir.join("frame.png");
                let out = pita(&[
                    "snapshot",
                    s(&data),
                    "--recording",
                    "0",
                    "--frame",
                    "10",
                    "--out",
                    s(&png),
                ]);
                let what = format!("round/{case}: pita snapshot");
                let expect_snap: Vec<&str> = if ok { vec!["wrote"] } else { expect.clone() };
                failures.extend(judge(&what, &out, ok, &expect_snap, Some(&png)));
            }
            "limits" => {
                let file = corpus().join("limits").join(format!("{case}.json"));
                let out = pita(&[
                    "check",
                    "--data",
                    s(&corpus().join("round/base")),
                    "--recording",
                    "0",
                    "--track",
                    "5",
                    "--limits",
                    s(&file),
                ]);
                failures.extend(judge(&format!("limits/{case}"), &out, ok, &expect, None));
            }
            "card" => {
                let card =
                    std::fs::read(corpus().join("card").join(format!("{case}.json"))).unwrap();
                let model = model_with_card(tmp.path(), &card);
                let json = out_dir.join("s.json");
                let out = generate_with(&model, &json);
                failures.extend(judge(
                    &format!("card/{case}"),
                    &out,
                    ok,
                    &expect,
                    Some(&json),
                ));
            }
            "scenario" => {
                let file = corpus().join("scenario").join(format!("{case}.json"));
                let r = std::panic::catch_unwind(|| pita::scenario::Scenario::read_json(&file));
                match r {
                    Err(_) => failures.push(format!("scenario/{case}: panicked")),
                    Ok(Ok(_)) if !ok => failures.push(format!("scenario/{case}: accepted")),
                    Ok(Err(e)) if ok => failures.push(format!("scenario/{case}: {e}")),
                    Ok(Err(e)) => {
                        let msg = e.to_string();
                        for x in &expect {
                            if !msg.contains(x) {
                                failures
                                    .push(format!("scenario/{case}: message lacks {x:?}: {msg}"));
                            }
                        }
                    }
                    Ok(Ok(_)) => {}
                }
            }
            other => panic!("cases.tsv: unknown kind {other:?}"),
        }
    }
    assert!(n >= 40, "only {n} cases");
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn broken_model_weights_and_latent_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let card = std::fs::read(Path::new(ROOT).join("models/pita-phy/card.json")).unwrap();
    let weights = std::fs::read(Path::new(ROOT).join("models/pita-phy/model.safetensors")).unwrap();
    let other = std::fs::read(Path::new(ROOT).join("models/ae/model.safetensors")).unwrap();
    type Damage<'a> = (&'a str, Box<dyn Fn(&Path)>, &'a [&'a str]);
    let cases: Vec<Damage> = vec![
        (
            "weights missing",
            Box::new(|m: &Path| std::fs::remove_file(m.join("model.safetensors")).unwrap()),
            &["model.safetensors", "not found"],
        ),
        (
            "weights truncated",
            Box::new({
                let w = weights.clone();
                move |m: &Path| {
                    std::fs::write(m.join("model.safetensors"), &w[..w.len() / 2]).unwrap()
                }
            }),
            &["model.safetensors"],
        ),
        (
            "weights empty",
            Box::new(|m: &Path| std::fs::write(m.join("model.safetensors"), b"").unwrap()),
            &["model.safetensors"],
        ),
        (
            "weights of another model",
            Box::new(move |m: &Path| std::fs::write(m.join("model.safetensors"), &other).unwrap()),
            &["model.safetensors", "card.json"],
        ),
        (
            "latent truncated",
            Box::new(|m: &Path| {
                let t = std::fs::read(m.join("latent.json")).unwrap();
                std::fs::write(m.join("latent.json"), &t[..t.len() / 2]).unwrap()
            }),
            &["latent.json", "line"],
        ),
    ];
    let mut failures = Vec::new();
    for (i, (what, damage, expect)) in cases.iter().enumerate() {
        let dir = tmp.path().join(format!("case{i}"));
        let model = model_with_card(&dir, &card);
        damage(&model);
        let out_dir = dir.join("out");
        std::fs::create_dir(&out_dir).unwrap();
        let json = out_dir.join("s.json");
        failures.extend(judge(
            what,
            &generate_with(&model, &json),
            false,
            expect,
            Some(&json),
        ));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn an_error_at_the_end_of_a_large_tracks_file_names_its_line() {
    // Track 5 of the base stretched to 400 000 frames (≈ 45 MB), with a NaN in the last row.
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    copy_dir(&corpus().join("round/base"), &data);
    let tracks = std::fs::read_to_string(data.join("00_tracks.csv")).unwrap();
    let header = tracks.lines().next().unwrap().to_string();
    let row = tracks
        .lines()
        .find(|l| l.starts_with("0,5,"))
        .unwrap()
        .to_string();
    let f: Vec<&str> = row.split(',').collect();
    let n: u32 = 400_000;
    let mut big = String::with_capacity(n as usize * 120);
    big.push_str(&header);
    big.push('\n');
    for k in 0..n {
        let x = if k == n - 1 {
            "NaN".to_string()
        } else {
            f[4].to_string()
        };
        big.push_str(&format!("0,5,{k},{k},{x},{}\n", f[5..].join(",")));
    }
    std::fs::write(data.join("00_tracks.csv"), big).unwrap();
    std::fs::write(
        data.join("00_tracksMeta.csv"),
        format!(
            "recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class\n0,5,0,{},{n},1.8,4.5,car\n",
            n - 1
        ),
    )
    .unwrap();
    let out = pita(&["info", s(&data)]);
    let line = format!("line {}", n + 1);
    let bad = judge(
        "large file",
        &out,
        false,
        &["00_tracks.csv", &line, "xCenter"],
        None,
    );
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn bad_arguments_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let o = out.join("x.json");
    let o = s(&o);
    // A base command line plus the flags under test.
    let plus = |mut v: Vec<String>, extra: &[&str]| -> Vec<String> {
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let gen = |extra: &[&str]| plus(generate_args("pita-phy", o), extra);
    // A one-epoch tiny PITA run with mixed codes, plus the flags under test.
    let train = |extra: &[&str]| {
        let base = [
            "train",
            "--variant",
            "pita-phy",
            "--data",
            "assets/sample",
            "--tiny",
            "--epochs",
            "1",
            "--mix-physics",
            "1",
            "--out",
            o,
        ];
        plus(base.map(String::from).to_vec(), extra)
    };
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            ["info", "/nonexistent/rounD"].map(String::from).to_vec(),
            vec!["/nonexistent/rounD"],
        ),
        (
            [
                "check",
                "--data",
                "assets/sample",
                "--recording",
                "7",
                "--track",
                "1",
            ]
            .map(String::from)
            .to_vec(),
            vec!["07"],
        ),
        (
            [
                "check",
                "--data",
                "assets/sample",
                "--recording",
                "0",
                "--track",
                "999",
            ]
            .map(String::from)
            .to_vec(),
            vec!["999"],
        ),
        (
            [
                "check",
                "--data",
                "assets/sample",
                "--recording",
                "zero",
                "--track",
                "1",
            ]
            .map(String::from)
            .to_vec(),
            vec!["--recording", "zero"],
        ),
        (gen(&["--slider", "0=1"]), vec!["slider", "0=1", "from 1"]),
        (gen(&["--slider", "1=abc"]), vec!["slider", "abc"]),
        (gen(&["--slider", "99=1"]), vec!["slider 99", "1..=8"]),
        (gen(&["--time-shift", "100000"]), vec!["shift"]),
        (gen(&["--format", "pdf"]), vec!["pdf"]),
        (train(&["--mix-reach=-0.5"]), vec!["--mix-reach", "-0.5"]),
        (train(&["--mix-lerp=-1"]), vec!["--mix-lerp", "-1"]),
        (
            train(&["--mix-lerp", "0.1", "--mix-lerp-reach=NaN"]),
            vec!["--mix-lerp-reach", "NaN"],
        ),
        (
            [
                "mine",
                "--data",
                "assets/sample",
                "--model",
                "pita-phy",
                "--target",
                "sideswipe",
                "--out",
                o,
            ]
            .map(String::from)
            .to_vec(),
            vec!["sideswipe"],
        ),
        (
            [
                "mine",
                "--data",
                "assets/sample",
                "--model",
                "pita-phy",
                "--target",
                "collision",
                "--shard",
                "2/2",
                "--out",
                o,
            ]
            .map(String::from)
            .to_vec(),
            vec!["2/2"],
        ),
        (
            [
                "mine",
                "--data",
                "assets/sample",
                "--model",
                "nosuchmodel",
                "--target",
                "collision",
                "--out",
                o,
            ]
            .map(String::from)
            .to_vec(),
            vec!["nosuchmodel"],
        ),
        (
            [
                "synth",
                "--location",
                "9",
                "--minutes",
                "1",
                "--seed",
                "1",
                "--out",
                o,
            ]
            .map(String::from)
            .to_vec(),
            vec!["9"],
        ),
        (
            [
                "synth",
                "--location",
                "0",
                "--minutes=-1",
                "--seed",
                "1",
                "--out",
                o,
            ]
            .map(String::from)
            .to_vec(),
            vec!["minutes"],
        ),
    ];
    let mut failures = Vec::new();
    for (args, expect) in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        failures.extend(judge(
            &a.join(" "),
            &pita(&a),
            false,
            expect,
            Some(&out.join("x.json")),
        ));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
