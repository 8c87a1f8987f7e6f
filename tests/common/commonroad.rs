//! Runs `tests/reference/commonroad_check.py` (commonroad-io + the Drivability Checker's
//! pycrcc, in the venv that `.ci/run` makes and names by `PITA_CR_PYTHON`) on a scenario and
//! its CommonRoad files: every obstacle exists exactly at pita's frames with pita's pose, and
//! pycrcc sees pita's contacts. Shared by tests/export.rs and tests/mine.rs.

use std::path::Path;
use std::process::Command;

use pita::scenario::Scenario;

/// Checks `files` (planner and/or replay CommonRoad files of `s`); skips with a message
/// when no such python is set up, unless `PITA_REQUIRE_TOOLS=1`.
pub fn check(s: &Scenario, files: &[&Path]) {
    let Some(py) = std::env::var_os("PITA_CR_PYTHON") else {
        assert!(
            std::env::var("PITA_REQUIRE_TOOLS").as_deref() != Ok("1"),
            "PITA_CR_PYTHON (a python with commonroad-io and the drivability checker) is \
             required (PITA_REQUIRE_TOOLS=1)"
        );
        eprintln!("SKIPPED: PITA_CR_PYTHON is not set (see .ci/run)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    s.write_json(&json).unwrap();
    let o = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/commonroad_check.py"))
        .arg(&json)
        .args(files)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "commonroad_check.py: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}
