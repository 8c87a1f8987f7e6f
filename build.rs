//! For the browser app only (target wasm32, feature `gui`): packs the bundled files the
//! module carries into `OUT_DIR` — the default model's weights as byte planes, sample
//! recording 00's tracks by columns, the latent space as it is — each zstd-compressed
//! (level 19), for `src/app/web.rs` to include and unpack on load. Lossless
//! (`src/files/packed.rs`); it brings the module's gzip size under 20 MB where gzip of the
//! plain files could not. Other builds read the files themselves: nothing to do.

use std::path::Path;

#[path = "src/files/packed.rs"]
#[allow(dead_code)]
mod packed;

/// (source, transform, name in OUT_DIR).
const BUNDLED: [(&str, Option<packed::Transform>, &str); 3] = [
    (
        "models/pita-smooth/model.safetensors",
        Some(packed::Transform::Planes),
        "model.safetensors.zst",
    ),
    ("models/pita-smooth/latent.json", None, "latent.json.zst"),
    (
        "assets/sample/00_tracks.csv",
        Some(packed::Transform::Columns),
        "00_tracks.csv.zst",
    ),
];

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/files/packed.rs");
    let wasm = std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() == Ok("wasm32");
    if !wasm || std::env::var_os("CARGO_FEATURE_GUI").is_none() {
        return;
    }
    let out = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    for (src, transform, name) in BUNDLED {
        println!("cargo:rerun-if-changed={src}");
        let raw = std::fs::read(src).unwrap_or_else(|e| panic!("reading {src}: {e}"));
        let body = match transform {
            Some(t) => packed::pack(t, &raw)
                .unwrap_or_else(|| panic!("{src}: {t:?} cannot restore it exactly")),
            None => raw,
        };
        let z = zstd::bulk::compress(&body, 19).unwrap_or_else(|e| panic!("zstd {src}: {e}"));
        let dest = Path::new(&out).join(name);
        std::fs::write(&dest, z).unwrap_or_else(|e| panic!("writing {}: {e}", dest.display()));
    }
}
