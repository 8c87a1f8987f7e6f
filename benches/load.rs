//! Load benchmark: `read_recording` on a big recording (≈ 1.5 M rows for 40 minutes).
//!
//! Data folder: `$PITA_BENCH_DATA` (default `bench-data/`), recording `$PITA_BENCH_REC`
//! (default 0). Compare with `python3 benches/load_pandas.py bench-data 0`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, Throughput};
use pita::dataset::round::{read_recording, recording_meta_file_name, tracks_file_name};

fn main() {
    let dir =
        PathBuf::from(std::env::var("PITA_BENCH_DATA").unwrap_or_else(|_| "bench-data".into()));
    let rec: u32 = match std::env::var("PITA_BENCH_REC") {
        Ok(s) => match s.trim().parse() {
            Ok(v) => v,
            Err(_) => {
                eprintln!("PITA_BENCH_REC={s:?} is not a recording id");
                std::process::exit(2);
            }
        },
        Err(_) => 0,
    };
    if !dir.join(recording_meta_file_name(rec)).exists() {
        eprintln!(
            "load bench: no recording {rec:02} in {} — skipping.\n\
             Create the benchmark data first (≈ 150 MB, 1.5 M rows):\n    \
             cargo run --release -- synth --location 0 --minutes 40 --seed 1 --out bench-data\n\
             or point PITA_BENCH_DATA at a rounD `data/` folder (and PITA_BENCH_REC at a recording).",
            dir.display()
        );
        return;
    }
    let bytes = std::fs::metadata(dir.join(tracks_file_name(rec)))
        .map(|m| m.len())
        .unwrap_or(0);
    let rows = match read_recording(&dir, rec) {
        Ok(r) => r.num_rows(),
        Err(e) => {
            eprintln!("load bench: cannot read recording {rec:02}: {e}");
            std::process::exit(1);
        }
    };
    eprintln!(
        "load bench: {} recording {rec:02}: {rows} rows, tracks.csv {:.1} MB, {} rayon threads",
        dir.display(),
        bytes as f64 / 1e6,
        rayon::current_num_threads()
    );

    let mut c = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(10))
        .configure_from_args();
    {
        let mut g = c.benchmark_group("load");
        g.throughput(Throughput::Bytes(bytes));
        g.bench_function(format!("read_recording/{rec:02}"), |b| {
            b.iter(|| read_recording(&dir, rec).expect("read_recording"))
        });
        g.finish();
    }
    c.final_summary();
}
