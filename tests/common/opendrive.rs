//! Runs `tests/reference/xodr_check.py` (ASAM's OpenDRIVE checker, `asam-qc-opendrive`, and
//! the pyxodr read-back, in the venv that `.ci/run` makes and names by `PITA_XODR_PYTHON`)
//! on exported `.xodr` files: no ERROR-level issue, every check of the file's version
//! completed, and, where a lanelet map is given, the read-back goals met (boundary distance,
//! road-area IoU, links, recorded vehicles on a driving lane along it).

use std::path::{Path, PathBuf};
use std::process::Command;

/// One file to check, with the lanelet map it was written from and a rounD tracks file of
/// the same location (both optional: without a map only ASAM's checker runs).
pub struct Xodr {
    pub file: PathBuf,
    pub map: Option<PathBuf>,
    pub tracks: Option<PathBuf>,
}

/// Checks `files`; skips with a message when no such python is set up, unless
/// `PITA_REQUIRE_TOOLS=1`. Returns the script's output (empty when skipped).
pub fn check(files: &[Xodr]) -> String {
    let Some(py) = std::env::var_os("PITA_XODR_PYTHON") else {
        assert!(
            std::env::var("PITA_REQUIRE_TOOLS").as_deref() != Ok("1"),
            "PITA_XODR_PYTHON (a python with asam-qc-opendrive and pyxodr) is required \
             (PITA_REQUIRE_TOOLS=1)"
        );
        eprintln!("SKIPPED: PITA_XODR_PYTHON is not set (see .ci/run)");
        return String::new();
    };
    let args: Vec<String> = files
        .iter()
        .map(|x| {
            let mut a = x.file.display().to_string();
            if let Some(m) = &x.map {
                a += &format!("={}", m.display());
                if let Some(t) = &x.tracks {
                    a += &format!(",{}", t.display());
                }
            }
            a
        })
        .collect();
    let o = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/xodr_check.py"))
        .args(&args)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "xodr_check.py: {out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Every checker that applies to 1.7 completed: the one skipped is a 1.8 rule.
    for line in out.lines().filter(|l| l.contains(" checkers (")) {
        assert!(line.contains(", 1 skipped, 0 failed to run"), "{line}");
    }
    for line in out
        .lines()
        .filter(|l| l.trim_start().starts_with("skipped:"))
    {
        assert_eq!(
            line.trim(),
            "skipped: check_asam_xodr_junctions_connection_one_link_to_incoming",
            "{out}"
        );
    }
    out
}
