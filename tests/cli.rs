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
    assert!(text.contains("overlapping box pairs 0"), "{text}");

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
    let o = pita()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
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
