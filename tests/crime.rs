//! CommonRoad's criticality library (CriMe, `commonroad-crime`) against our verdicts, on
//! mined sample cases of all three sites, vehicles and pedestrians/cyclists:
//! `tests/reference/crime_check.py` compares every near pair's minimum distance with CriMe's
//! distance of closest encounter (agreeing within 0.01 m, or explained by a written
//! definition: the last shared step, a pedestrian's drawn radius) and recomputes every PET
//! from the scenario JSON exactly; `tests/reference/ttc_check.py` recomputes every pair's
//! TTC from the scenario JSON with a textbook constant-velocity box test (numpy only) and
//! must agree within 0.01 s. Needs `PITA_CRIME_PYTHON` (the venv `.ci/run` makes);
//! skipped without it unless `PITA_REQUIRE_TOOLS=1`.

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn mine(out: &Path, extra: &[&str]) -> Vec<PathBuf> {
    let o = Command::new(env!("CARGO_BIN_EXE_pita"))
        .args(["mine", "--data"])
        .arg(Path::new(ROOT).join("assets/sample"))
        .args(["--budget", "300", "--format", "json,commonroad", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The first case of each recording (one per site in the sample).
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("scenario.replay.cr.xml").is_file())
        .collect();
    dirs.sort();
    let mut seen = Vec::new();
    dirs.retain(|d| {
        let rec = d.file_name().unwrap().to_string_lossy()[..3].to_string();
        let new = !seen.contains(&rec);
        seen.push(rec);
        new
    });
    dirs
}

/// Runs `tests/reference/SCRIPT --json REPORT CASES…` with `py`; its report and stdout.
fn run(
    py: &std::ffi::OsStr,
    script: &str,
    report: &Path,
    cases: &[PathBuf],
) -> (serde_json::Value, String) {
    let o = Command::new(py)
        .arg(Path::new(ROOT).join("tests/reference").join(script))
        .arg("--json")
        .arg(report)
        .args(cases)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    eprintln!("{out}");
    assert!(
        o.status.success(),
        "{script}: {out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = serde_json::from_slice(&std::fs::read(report).unwrap()).unwrap();
    (r, out)
}

#[test]
fn crime_agrees_with_the_verdicts_of_mined_cases() {
    let Some(py) = std::env::var_os("PITA_CRIME_PYTHON") else {
        assert!(
            std::env::var("PITA_REQUIRE_TOOLS").as_deref() != Ok("1"),
            "PITA_CRIME_PYTHON (a python with commonroad-crime) is required (PITA_REQUIRE_TOOLS=1)"
        );
        eprintln!("SKIPPED: PITA_CRIME_PYTHON is not set (see .ci/run)");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let mut cases = mine(&tmp.path().join("vehicles"), &["--target", "near-miss"]);
    cases.extend(mine(
        &tmp.path().join("vru"),
        &["--target", "collision", "--against", "vru"],
    ));
    let sites: std::collections::BTreeSet<String> = cases
        .iter()
        .map(|c| c.file_name().unwrap().to_string_lossy()[..3].to_string())
        .collect();
    assert_eq!(sites.len(), 3, "{cases:?}");
    let (r, out) = run(
        &py,
        "crime_check.py",
        &tmp.path().join("crime.json"),
        &cases,
    );
    let compared: u64 = r
        .as_object()
        .unwrap()
        .values()
        .map(|c| {
            let n = &c["counts"];
            ["agree", "last step", "pedestrian"]
                .iter()
                .map(|k| n[k].as_u64().unwrap())
                .sum::<u64>()
        })
        .sum();
    assert!(compared >= 30, "only {compared} pairs compared: {out}");

    // TTC: every pair recomputed from the written file.
    let (r, out) = run(&py, "ttc_check.py", &tmp.path().join("ttc.json"), &cases);
    let with_ttc: usize = r
        .as_object()
        .unwrap()
        .values()
        .map(|c| c["diffs"].as_array().unwrap().len())
        .sum();
    assert!(
        with_ttc >= 5,
        "only {with_ttc} pairs with a TTC compared: {out}"
    );
}
