//! `pita eval` end to end on the bundled sample and two bundled models: every file of the
//! report, numbers that agree between them, and errors that say what is wrong.

use std::path::{Path, PathBuf};
use std::process::Command;

fn pita() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pita"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let r = 0.5 * (v.len() - 1) as f64;
    let (i, f) = (r.floor() as usize, r - r.floor());
    if i + 1 < v.len() {
        v[i] + (v[i + 1] - v[i]) * f
    } else {
        v[i]
    }
}

fn run_eval(out: &Path) -> std::process::Output {
    pita()
        .arg("eval")
        .arg("--models")
        .arg(root().join("models/ae"))
        .arg(root().join("models/pita-phy"))
        .arg("--data")
        .arg(root().join("assets/sample"))
        .args([
            "--recordings",
            "0,1,2",
            "--max-windows",
            "12",
            "--draws",
            "16",
        ])
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn eval_writes_figures_tables_and_recomputable_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let st = run_eval(&out);
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{}\n{stdout}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(stdout.contains("the paper's findings"), "{stdout}");
    for stem in [
        "reconstruction_example",
        "rmse",
        "abs_accel",
        "abs_kappa",
        "abs_accel_3pt",
        "ukf_distance",
    ] {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG") && png.len() > 10_000,
            "{stem}.png"
        );
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("</svg>"), "{stem}.svg");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["format"], "pita-eval/1");
    assert_eq!(m["windows"], 12);
    let names: Vec<&str> = m["series"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["ground truth", "ae", "pita-phy"]);
    assert_eq!(m["series"][0]["metrics"]["rmse"]["median"], 0.0);
    assert_eq!(m["checks"].as_array().unwrap().len(), 8);

    // The per-trajectory CSV reproduces the table's per-trajectory medians.
    let csv = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 3 * 12);
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (si, series) in names.iter().enumerate() {
        for (key, c) in [("rmse", "rmse_m"), ("ukf_distance", "ukf_distance_m")] {
            let v: Vec<f64> = lines[1..]
                .iter()
                .map(|l| l.split(',').collect::<Vec<_>>())
                .filter(|f| f[0] == *series)
                .map(|f| f[col(c)].parse().unwrap())
                .collect();
            let want = m["series"][si]["metrics"][key]["median"].as_f64().unwrap();
            assert!((median(v) - want).abs() < 1e-12, "{series} {key}");
        }
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "![reconstruction example](reconstruction_example.svg)",
        "| ae | 12 |",
        "RMSE: ae < pita-rec < pita-phy < action: not tested",
        "UKF distance: pita-phy below pita-rec: not tested",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle:?}:\n{md}");
    }
    // The generation section: three sets per model, the draws' diversity.
    assert!(md.contains("## What the models generate"), "{md}");
    let g = &m["generation"];
    let sets = g["sets"].as_array().unwrap();
    let kinds: Vec<(&str, &str, u64)> = sets
        .iter()
        .map(|s| {
            (
                s["model"].as_str().unwrap(),
                s["source"].as_str().unwrap(),
                s["n"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        kinds,
        [
            ("ae", "reconstruction", 12),
            ("ae", "draw", 16),
            ("ae", "slider_move", 16),
            ("pita-phy", "reconstruction", 12),
            ("pita-phy", "draw", 16),
            ("pita-phy", "slider_move", 16),
        ]
    );
    for s in sets {
        for key in ["on_road", "not_infeasible"] {
            let v = s[key].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&v), "{key} {v}");
        }
        assert!(s["projection_rmse"].as_f64().unwrap() > 0.0);
        // The three-point stencil sees the raw heads' step-to-step jitter that the
        // paper's central-of-central |a| misses.
        assert!(s["abs_accel_3pt"].as_f64().unwrap() > 2.0 * s["abs_accel"].as_f64().unwrap());
    }
    // Reconstructions stay on the road.
    assert!(sets[0]["on_road"].as_f64().unwrap() > 0.9);
    assert_eq!(g["diversity"].as_array().unwrap().len(), 2);
    let ks = g["diversity"][1]["ks_net_turn"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&ks), "{ks}");

    // ae jitters more than pita-phy, even on these few windows.
    let ukf = |i: usize| {
        m["series"][i]["metrics"]["ukf_distance"]["median"]
            .as_f64()
            .unwrap()
    };
    assert!(ukf(1) > ukf(2), "ae {} pita-phy {}", ukf(1), ukf(2));
}

#[test]
fn eval_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let st = pita()
        .args(["eval", "--models"])
        .arg(root().join("assets"))
        .arg("--data")
        .arg(root().join("assets/sample"))
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        !st.status.success() && err.contains("no card.json"),
        "{err}"
    );

    let st = pita()
        .args(["eval", "--models"])
        .arg(root().join("models/ae"))
        .arg("--data")
        .arg(root().join("assets/sample"))
        .args(["--recordings", "99", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        !st.status.success() && err.contains("recordings [99] not found"),
        "{err}"
    );
}
