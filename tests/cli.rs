//! The `pita` binary end to end: synth → info → snapshot, and errors that name the file.

use std::process::Command;

fn pita() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pita"))
}

#[test]
fn synth_then_info_then_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("data");
    let st = pita()
        .args([
            "synth",
            "--location",
            "kackertstrasse",
            "--minutes",
            "1",
            "--seed",
            "3",
            "--recording-id",
            "7",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    for f in [
        "07_tracks.csv",
        "07_tracksMeta.csv",
        "07_recordingMeta.csv",
        "07_background.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // A second run without --force refuses to overwrite.
    let again = pita()
        .args([
            "synth",
            "--location",
            "1",
            "--minutes",
            "1",
            "--recording-id",
            "7",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));

    let info = pita().arg("info").arg(&out).arg("--json").output().unwrap();
    assert!(info.status.success());
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(v[0]["recording_id"], 7);
    assert_eq!(v[0]["location_id"], 1);
    assert!(v[0]["tracks"].as_u64().unwrap() > 5);

    let stats = pita()
        .arg("info")
        .arg(&out)
        .arg("--stats")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&stats.stdout);
    assert!(text.contains("overlapping body pairs 0"), "{text}");

    let png = dir.path().join("snap.png");
    let snap = pita()
        .args(["snapshot"])
        .arg(&out)
        .args(["--recording", "7", "--frame", "1000", "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        snap.status.success(),
        "{}",
        String::from_utf8_lossy(&snap.stderr)
    );
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn info_on_a_bad_folder_names_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let empty = pita().arg("info").arg(dir.path()).output().unwrap();
    assert_eq!(empty.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&empty.stderr).contains("no NN_recordingMeta.csv"));
    // A recording whose tracksMeta is missing: the error names that file.
    std::fs::write(
        dir.path().join("03_recordingMeta.csv"),
        "recordingId,locationId\n3,0\n",
    )
    .unwrap();
    let bad = pita().arg("info").arg(dir.path()).output().unwrap();
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1));
    assert!(msg.contains("03_tracksMeta.csv"), "{msg}");
    assert!(!msg.contains("panicked"), "{msg}");
    // A copy of a sample recording with a non-numeric field: file, line and column named.
    let sample = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample");
    let d2 = tempfile::tempdir().unwrap();
    for f in ["00_tracks.csv", "00_tracksMeta.csv", "00_recordingMeta.csv"] {
        std::fs::copy(sample.join(f), d2.path().join(f)).unwrap();
    }
    let p = d2.path().join("00_tracks.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut fields: Vec<String> = lines[5].split(',').map(String::from).collect();
    fields[4] = "abc".into();
    lines[5] = fields.join(",");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let bad = pita().arg("info").arg(d2.path()).output().unwrap();
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(bad.status.code(), Some(1));
    assert!(
        msg.contains("00_tracks.csv") && msg.contains("line 6") && msg.contains("xCenter"),
        "{msg}"
    );
}

#[test]
fn unknown_location_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = pita()
        .args(["synth", "--location", "atlantis", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown location"));
}

#[test]
fn default_run_summarises_the_bundled_sample() {
    // Without a display the app cannot open and the default run prints the summary.
    let o = pita()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for name in [
        "DEU_Neuweiler-1",
        "DEU_Kackertstrasse-1",
        "DEU_Thiergarten-1",
    ] {
        assert!(text.contains(name), "{text}");
    }
}

#[test]
fn check_prints_a_verdict_and_refuses_bad_trajectories() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let sample = root.join("assets/sample");
    let st = pita()
        .args(["check", "--data"])
        .arg(&sample)
        .args(["--recording", "1", "--track", "4", "--json"])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["track_id"], 4);
    assert!(["feasible", "aggressive", "infeasible"].contains(&v["feasibility"].as_str().unwrap()));
    // A trajectory file with a gap in its frames names the line and field.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("t.csv");
    std::fs::write(&f, "frame,x,y\n100,1.0,2.0\n101,1.1,2.0\n103,1.2,2.0\n").unwrap();
    let st = pita()
        .args(["check", "--data"])
        .arg(&sample)
        .args(["--recording", "1", "--track", "4", "--trajectory"])
        .arg(&f)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(!st.status.success());
    assert!(err.contains("t.csv: line 4, field `frame`"), "{err}");
    // A trajectory that drives into another vehicle collides.
    let rec = pita::dataset::round::read_recording(&sample, 1).unwrap();
    let other = rec
        .tracks
        .iter()
        .find(|t| t.meta.track_id != 4 && t.meta.class.is_vehicle())
        .unwrap();
    let mut csv = String::from("frame,x,y,heading\n");
    for i in 0..other.frames.len().min(50) {
        let fr = &other.frames;
        csv += &format!(
            "{},{},{},{}\n",
            fr.frame[i], fr.x[i], fr.y[i], fr.heading[i]
        );
    }
    std::fs::write(&f, csv).unwrap();
    let st = pita()
        .args(["check", "--data"])
        .arg(&sample)
        .args(["--recording", "1", "--track", "4", "--trajectory"])
        .arg(&f)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(out.contains("safety: COLLIDES"), "{out}");
    assert!(
        out.contains(&format!("contact with track {}", other.meta.track_id)),
        "{out}"
    );
}

#[test]
fn check_says_where_a_trajectory_leaves_the_road() {
    // Track 4 of sample recording 1 as recorded, then its first 150 frames moved 6 m to
    // its right: the verdict counts the frames off the road as the map's road field does.
    let rec = pita::dataset::round::read_recording(&sample(), 1).unwrap();
    let map = pita::map::MapCatalog::default()
        .load(rec.meta.location_id)
        .unwrap();
    let road = pita::map::road::RoadDistance::new(&map);
    let run = |extra: &[&std::ffi::OsStr]| {
        let mut c = pita();
        c.args(["check", "--data"])
            .arg(sample())
            .args(["--recording", "1", "--track", "4"])
            .args(extra);
        c.output().unwrap()
    };
    let v: serde_json::Value = serde_json::from_str(&ok(&run(&["--json".as_ref()]))).unwrap();
    let t = rec.track(4).unwrap();
    let fr = &t.frames;
    let recorded = (0..fr.frame.len())
        .filter(|&i| road.at([fr.x[i], fr.y[i]]) > pita::map::road::OFF_ROAD)
        .count();
    assert_eq!(v["road"]["frames_off"], recorded, "{}", v["road"]);
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("right.csv");
    let mut csv = String::from("frame,x,y,heading\n");
    let mut off = 0;
    for i in 0..fr.frame.len().min(150) {
        let h = fr.heading[i].to_radians();
        let p = [fr.x[i] + 6.0 * h.sin(), fr.y[i] - 6.0 * h.cos()];
        off += usize::from(road.at(p) > pita::map::road::OFF_ROAD);
        csv += &format!("{},{},{},{}\n", fr.frame[i], p[0], p[1], fr.heading[i]);
    }
    assert!(off > 20, "{off}: the moved path should leave the road");
    std::fs::write(&f, csv).unwrap();
    let text = ok(&run(&["--trajectory".as_ref(), f.as_os_str()]));
    assert!(
        text.contains(&format!(
            "road: OFF THE ROAD: {off} frames more than 0.5 m off"
        )),
        "{text}"
    );
}

fn sample() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample")
}

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn generate_writes_each_format_and_refuses_to_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gen");
    let args = |o: &std::path::Path| {
        let mut c = pita();
        c.arg("generate")
            .arg("--data")
            .arg(sample())
            .args(["--recording", "0", "--track", "14", "--model", "action"])
            .args([
                "--slider",
                "1=1.0",
                "--offset",
                "2=-0.5",
                "--time-shift",
                "-12",
            ])
            .args([
                "--format",
                "json,csv,commonroad,openscenario,round",
                "--out",
            ])
            .arg(o);
        c
    };
    let text = ok(&args(&out).output().unwrap());
    assert!(
        text.contains("shift -12") && text.contains("sliders (σ): +1.00"),
        "{text}"
    );
    for f in [
        "scenario.json",
        "ego.csv",
        "scenario.cr.xml",
        "scenario.xosc",
        "round/00_tracks.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let before = std::fs::read(out.join("scenario.json")).unwrap();
    let again = args(&out).output().unwrap();
    assert!(!again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(out.join("scenario.json")).unwrap(), before);
    ok(&args(&out).arg("--force").output().unwrap());

    let bad = pita()
        .arg("generate")
        .arg("--data")
        .arg(sample())
        .args(["--recording", "0", "--track", "5", "--out"])
        .arg(dir.path().join("x.json"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("track 5 has 13 frames"), "{err}");
}

#[test]
fn export_rewrites_a_written_scenario_exactly() {
    // `pita export` writes the scenario's own ego (no decoding) in other formats and checks
    // it again: the same ego.csv as the original export, the same verdict, for a projected
    // and a raw variant; a recording that is not the scenario's is refused.
    let dir = tempfile::tempdir().unwrap();
    for (name, extra) in [
        ("projected", vec![]),
        ("raw", vec!["--raw", "--model", "pita-phy"]),
    ] {
        let first = dir.path().join(format!("{name}-generate"));
        ok(&pita()
            .arg("generate")
            .arg("--data")
            .arg(sample())
            .args(["--recording", "0", "--track", "14", "--slider", "1=1.5"])
            .args(&extra)
            .args(["--format", "json,csv", "--out"])
            .arg(&first)
            .output()
            .unwrap());
        let again = dir.path().join(format!("{name}-export"));
        let text = ok(&pita()
            .arg("export")
            .arg("--scenario")
            .arg(first.join("scenario.json"))
            .arg("--data")
            .arg(sample())
            .args(["--format", "json,csv,openscenario,commonroad", "--out"])
            .arg(&again)
            .output()
            .unwrap());
        assert!(!text.contains("note:"), "{text}");
        assert_eq!(
            std::fs::read(first.join("ego.csv")).unwrap(),
            std::fs::read(again.join("ego.csv")).unwrap(),
            "{name}: ego.csv differs"
        );
        let read = |p: std::path::PathBuf| pita::scenario::Scenario::read_json(&p).unwrap();
        let (a, b) = (
            read(first.join("scenario.json")),
            read(again.join("scenario.json")),
        );
        assert_eq!(a.ego, b.ego, "{name}");
        assert_eq!(a.others, b.others, "{name}");
        assert_eq!(a.provenance, b.provenance, "{name}");
        assert_eq!(
            (a.verdict.feasibility, a.verdict.safety),
            (b.verdict.feasibility, b.verdict.safety),
            "{name}"
        );
        // The road as well: both commands checked it on the same map.
        assert!(a.verdict.road.is_some(), "{name}");
        assert_eq!(a.verdict.road, b.verdict.road, "{name}");
        // The same states-against-positions defects, up to the JSON's last digit.
        let (ca, cb) = (
            a.verdict.consistency.unwrap(),
            b.verdict.consistency.unwrap(),
        );
        assert_eq!(ca.tier, cb.tier, "{name}");
        for (x, y) in [
            (ca.position.value, cb.position.value),
            (ca.heading.value, cb.heading.value),
            (ca.speed.value, cb.speed.value),
        ] {
            assert!((x - y).abs() < 1e-9, "{name}: {ca:?} against {cb:?}");
        }
        assert_eq!(
            a.verdict.violations.len(),
            b.verdict.violations.len(),
            "{name}"
        );
        for f in ["scenario.xosc", "scenario.cr.xml"] {
            assert!(again.join(f).is_file(), "{name}: {f} missing");
        }
        if name == "raw" {
            assert_eq!(b.verdict.feasibility.to_string(), "infeasible", "{text}");
        }
    }
    // A file whose road report is not what the written ego gives (edited by hand) is told
    // so, and the export carries the report checked again.
    let mut s =
        pita::scenario::Scenario::read_json(&dir.path().join("projected-generate/scenario.json"))
            .unwrap();
    let road = s.verdict.road.unwrap();
    s.verdict.road = Some(pita::check::RoadReport {
        frames_off: road.frames_off + 7,
        ..road
    });
    let edited = dir.path().join("edited.json");
    s.write_json(&edited).unwrap();
    let text = ok(&pita()
        .arg("export")
        .arg("--scenario")
        .arg(&edited)
        .arg("--data")
        .arg(sample())
        .args(["--format", "json", "--out"])
        .arg(dir.path().join("edited-export.json"))
        .output()
        .unwrap());
    assert!(
        text.contains("note: the file's verdict had it OFF THE ROAD: "),
        "{text}"
    );
    let again =
        pita::scenario::Scenario::read_json(&dir.path().join("edited-export.json")).unwrap();
    assert_eq!(again.verdict.road, Some(road));
    // The scenario names recording 00; recording 01 of the sample is another one.
    s.recording.recording_id = 1;
    let moved = dir.path().join("moved.json");
    s.write_json(&moved).unwrap();
    let bad = pita()
        .arg("export")
        .arg("--scenario")
        .arg(&moved)
        .arg("--data")
        .arg(sample())
        .args(["--format", "csv", "--out"])
        .arg(dir.path().join("x.csv"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("moved.json") && err.contains("cut from recording 01"),
        "{err}"
    );
    assert!(!dir.path().join("x.csv").exists());
}

#[test]
fn mine_in_shards_then_merge() {
    let dir = tempfile::tempdir().unwrap();
    let mine = |shard: &str, out: &str| {
        let mut c = pita();
        c.arg("mine");
        if out.starts_with("raw") {
            c.arg("--raw");
        }
        c.arg("--data")
            .arg(sample())
            .args([
                "--recordings",
                "0",
                "--tracks",
                "12,13,27,29",
                "--model",
                "pita-phy",
            ])
            .args([
                "--target",
                "collision",
                "--budget",
                "96",
                "--format",
                "json,openscenario",
            ])
            .args(["--shard", shard, "--out"])
            .arg(dir.path().join(out))
            .output()
            .unwrap()
    };
    ok(&mine("0/2", "s0"));
    ok(&mine("1/2", "s1"));
    let m0: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s0/manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m0["format"], "pita-mine/2");
    assert_eq!(m0["output"], "projected");
    assert_eq!(m0["max_displacement"], 0.5);
    let n0 = m0["entries"].as_array().unwrap().len();
    for e in m0["entries"].as_array().unwrap() {
        assert_eq!(e["safety"], "collides");
        for f in e["files"].as_array().unwrap() {
            assert!(dir.path().join("s0").join(f.as_str().unwrap()).is_file());
        }
    }
    let merged = dir.path().join("all");
    let text = ok(&pita()
        .arg("merge")
        .arg(dir.path().join("s0"))
        .arg(dir.path().join("s1"))
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap());
    assert!(text.contains("2 of 2 shards"), "{text}");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(merged.join("manifest.json")).unwrap()).unwrap();
    let entries = m["entries"].as_array().unwrap();
    assert!(entries.len() >= n0 && n0 > 0);
    assert_eq!(m["candidates"], 96);
    for (i, e) in entries.iter().enumerate() {
        assert_eq!(e["rank"], i + 1);
        for f in e["files"].as_array().unwrap() {
            assert!(merged.join(f.as_str().unwrap()).is_file(), "{f}");
        }
    }
    assert!(
        std::fs::read_to_string(merged.join("manifest.csv"))
            .unwrap()
            .lines()
            .count()
            == entries.len() + 1
    );
    // The same shard twice is refused.
    let dup = pita()
        .arg("merge")
        .arg(dir.path().join("s0"))
        .arg(dir.path().join("s0"))
        .arg("--out")
        .arg(dir.path().join("dup"))
        .output()
        .unwrap();
    assert!(!dup.status.success());
    assert!(String::from_utf8_lossy(&dup.stderr).contains("given twice"));
    // Raw cases do not merge with projected ones.
    ok(&mine("1/2", "raw1"));
    let raw: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("raw1/manifest.json")).unwrap())
            .unwrap();
    assert_eq!(raw["output"], "raw");
    assert!(raw["max_displacement"].is_null());
    let mixed = pita()
        .arg("merge")
        .arg(dir.path().join("s0"))
        .arg(dir.path().join("raw1"))
        .arg("--out")
        .arg(dir.path().join("mixed"))
        .output()
        .unwrap();
    assert!(!mixed.status.success());
    let err = String::from_utf8_lossy(&mixed.stderr);
    assert!(
        err.contains("raw and projected cases do not merge"),
        "{err}"
    );
    assert!(!dir.path().join("mixed").exists(), "nothing written");
}

/// `pita info … | head`: a closed pipe ends the program quietly (SIGPIPE), not in a panic.
#[cfg(unix)]
#[test]
fn a_closed_stdout_pipe_is_not_a_panic() {
    use std::process::Stdio;
    let mut child = pita()
        .args(["info", "assets/sample", "--stats"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the first line is written
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// `--shard auto` on a Kubernetes Indexed Job (JOB_COMPLETION_INDEX with --shards) and a
/// Slurm array (SLURM_ARRAY_TASK_ID / _MIN / _MAX): the parts merged are the unsharded run;
/// with neither set it refuses and says what it looked for.
#[test]
fn mine_shard_auto_from_slurm_and_kubernetes() {
    const SCHEDULER_VARS: [&str; 6] = [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_MAX",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_STEP",
        "JOB_COMPLETION_INDEX",
    ];
    let dir = tempfile::tempdir().unwrap();
    let mine = |shard: &[&str], env: &[(&str, &str)], out: &str| {
        let mut c = pita();
        for v in SCHEDULER_VARS {
            c.env_remove(v);
        }
        c.envs(env.iter().copied())
            .arg("mine")
            .arg("--data")
            .arg(sample())
            .args(["--recordings", "0", "--tracks", "12,13,27,29"])
            .args(["--model", "pita-phy", "--target", "collision"])
            .args(["--budget", "96", "--format", "json"])
            .arg("--shard")
            .args(shard)
            .arg("--out")
            .arg(dir.path().join(out))
            .output()
            .unwrap()
    };
    // Rank, place and sliders (to 1e-4 σ: a shard encodes its tracks in other batches, whose
    // float sums differ in the last bits).
    let entries = |p: std::path::PathBuf| -> Vec<(u64, u64, i64, String)> {
        let m: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        let mut e: Vec<_> = m["entries"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                (
                    e["recording_id"].as_u64().unwrap(),
                    e["track_id"].as_u64().unwrap(),
                    e["time_shift"].as_i64().unwrap(),
                    e["sliders"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| format!("{:.4}", v.as_f64().unwrap()))
                        .collect::<Vec<_>>()
                        .join(","),
                )
            })
            .collect();
        e.sort();
        e
    };
    ok(&mine(&["0/1"], &[], "whole"));
    let whole = entries(dir.path().join("whole/manifest.json"));
    assert!(!whole.is_empty());
    // Kubernetes: completions 2, indices 0 and 1.
    for i in ["0", "1"] {
        let out = mine(
            &["auto", "--shards", "2"],
            &[("JOB_COMPLETION_INDEX", i)],
            &format!("k{i}"),
        );
        ok(&out);
    }
    let merged = dir.path().join("k");
    ok(&pita()
        .arg("merge")
        .args([dir.path().join("k0"), dir.path().join("k1")])
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap());
    assert_eq!(entries(merged.join("manifest.json")), whole);
    // Slurm: --array=1-2, tasks 1 and 2 are shards 0 and 1 of 2.
    for id in ["1", "2"] {
        let out = mine(
            &["auto"],
            &[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "2"),
            ],
            &format!("s{id}"),
        );
        ok(&out);
    }
    let merged = dir.path().join("s");
    ok(&pita()
        .arg("merge")
        .args([dir.path().join("s1"), dir.path().join("s2")])
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap());
    assert_eq!(entries(merged.join("manifest.json")), whole);
    // Neither scheduler: refused, naming both variables.
    let none = mine(&["auto", "--shards", "2"], &[], "none");
    assert!(!none.status.success());
    let err = String::from_utf8_lossy(&none.stderr);
    assert!(
        err.contains("SLURM_ARRAY_TASK_ID") && err.contains("JOB_COMPLETION_INDEX"),
        "{err}"
    );
    // An Indexed Job without --shards: refused.
    let k = mine(&["auto"], &[("JOB_COMPLETION_INDEX", "0")], "nocount");
    assert!(String::from_utf8_lossy(&k.stderr).contains("--shards N"));
}
