//! Peak memory of loading rounD data, against the bound ARCHITECTURE.md states: reading a
//! recording takes at most twice its `tracks.csv` plus 40 MB (the mapped file and the
//! parsed columns: 14 f64 per row ≈ 0.8× the file). One test in its own binary, because the
//! peak is read from `getrusage(RUSAGE_CHILDREN)`, the largest of this process's children.

#![cfg(target_os = "linux")]

use std::path::Path;
use std::process::Command;

/// The peak resident set of every child waited for so far (bytes).
fn children_peak_rss() -> u64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut ru) };
    assert_eq!(rc, 0);
    ru.ru_maxrss as u64 * 1024 // kB on Linux
}

fn info(dir: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_pita"))
        .args(["info", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn loading_stays_within_twice_the_file_plus_40_mb() {
    const MB: u64 = 1 << 20;
    // The bundled sample first (the peak only grows).
    info(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sample"));
    let small = children_peak_rss();
    assert!(small < 40 * MB, "sample: {} MB", small / MB);

    // One 400 000-frame track (≈ 45 MB of tracks.csv), valid.
    let tmp = tempfile::tempdir().unwrap();
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-inputs/round/base");
    let meta = "00_recordingMeta.csv";
    std::fs::copy(base.join(meta), tmp.path().join(meta)).unwrap();
    let n: u32 = 400_000;
    let mut csv = String::with_capacity(n as usize * 120);
    csv.push_str("recordingId,trackId,frame,trackLifetime,xCenter,yCenter,heading,width,length,xVelocity,yVelocity,xAcceleration,yAcceleration,lonVelocity,latVelocity,lonAcceleration,latAcceleration\n");
    for k in 0..n {
        let x = (k as f64 * 0.01).sin() * 40.0;
        csv.push_str(&format!(
            "0,5,{k},{k},{x:.6},-25.521913,169.042979,1.80863,4.609982,-9.461234,1.803456,0.012345,-0.023456,9.631234,0.001234,0.012345,-0.001234\n"
        ));
    }
    let size = csv.len() as u64;
    std::fs::write(tmp.path().join("00_tracks.csv"), csv).unwrap();
    std::fs::write(
        tmp.path().join("00_tracksMeta.csv"),
        format!(
            "recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class\n0,5,0,{},{n},1.8,4.6,car\n",
            n - 1
        ),
    )
    .unwrap();
    info(tmp.path());
    let peak = children_peak_rss();
    assert!(
        peak <= 2 * size + 40 * MB,
        "{} MB peak for a {} MB tracks.csv",
        peak / MB,
        size / MB
    );
    eprintln!(
        "peak RSS: sample {} MB; {} MB tracks.csv {} MB",
        small / MB,
        size / MB,
        peak / MB
    );
}
