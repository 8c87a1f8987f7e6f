//! Runs `tests/reference/xosc_check.py` (ASAM's OpenSCENARIO XML checker,
//! `asam-qc-openscenarioxml`, in the venv that `.ci/run` makes and names by
//! `PITA_XOSC_PYTHON`) on exported `.xosc` files: no ERROR-level issue (schema, references,
//! data types, parameters) and none of its checks skipped (the road network named by the
//! `LogicFile` resolves). Shared by tests/export.rs and tests/mine.rs.

use std::path::Path;
use std::process::Command;

/// Checks `files` with the ASAM checker; skips with a message when no such python is set
/// up, unless `PITA_REQUIRE_TOOLS=1`.
pub fn check(files: &[&Path]) {
    let Some(py) = std::env::var_os("PITA_XOSC_PYTHON") else {
        assert!(
            std::env::var("PITA_REQUIRE_TOOLS").as_deref() != Ok("1"),
            "PITA_XOSC_PYTHON (a python with asam-qc-openscenarioxml) is required \
             (PITA_REQUIRE_TOOLS=1)"
        );
        eprintln!("SKIPPED: PITA_XOSC_PYTHON is not set (see .ci/run)");
        return;
    };
    let o = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/xosc_check.py"))
        .args(files)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "xosc_check.py: {out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let results: Vec<&str> = out.lines().filter(|l| l.contains(" checkers (")).collect();
    assert_eq!(results.len(), files.len(), "{out}");
    for line in results {
        assert!(line.contains(", 0 skipped, 0 failed to run"), "{line}");
    }
}
