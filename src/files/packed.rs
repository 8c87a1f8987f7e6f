//! Lossless transforms that let a general compressor (zstd, in `build.rs`) pack the browser
//! build's bundled files tighter, and their inverses (run in the browser on load).
//!
//! - [`Transform::Planes`]: the bytes of 2-byte words as two planes, low bytes then high
//!   bytes. The f16 weights' high bytes (sign, exponent, top of the mantissa) repeat a
//!   few dozen values; interleaved with the low bytes (noise) a compressor sees none of it.
//! - [`Transform::Columns`]: a CSV without quoting, cell by cell column after column: a
//!   rounD tracks file's columns each change slowly, its rows do not.
//!
//! Both are exact: `unpack(pack(b)) == b` for every input they accept (`pack` declines an
//! input it could not restore: a quoted CSV, ragged rows). Std only, so that `build.rs`
//! includes this file as it is.

/// Which transform a packed file went through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transform {
    Planes,
    Columns,
}

/// Why packed bytes could not be restored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnpackError(pub String);

impl std::fmt::Display for UnpackError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "packed file: {}", self.0)
    }
}

impl std::error::Error for UnpackError {}

/// `raw` transformed, or None when `t` cannot restore it exactly.
pub fn pack(t: Transform, raw: &[u8]) -> Option<Vec<u8>> {
    let out = match t {
        Transform::Planes => planes(raw),
        Transform::Columns => columns(raw)?,
    };
    (unpack(t, &out).ok()?.as_slice() == raw).then_some(out)
}

/// The bytes `pack(t, …)` was given.
pub fn unpack(t: Transform, packed: &[u8]) -> Result<Vec<u8>, UnpackError> {
    match t {
        Transform::Planes => Ok(unplanes(packed)),
        Transform::Columns => uncolumns(packed),
    }
}

fn planes(raw: &[u8]) -> Vec<u8> {
    let half = raw.len() / 2;
    let mut out = Vec::with_capacity(raw.len());
    out.extend(raw[..2 * half].iter().step_by(2));
    out.extend(raw[..2 * half].iter().skip(1).step_by(2));
    out.extend(&raw[2 * half..]);
    out
}

fn unplanes(p: &[u8]) -> Vec<u8> {
    let half = p.len() / 2;
    let mut out = Vec::with_capacity(p.len());
    for i in 0..half {
        out.push(p[i]);
        out.push(p[half + i]);
    }
    out.extend(&p[2 * half..]);
    out
}

/// Header `C R T\n` (columns, rows, 1 when the last row ends with a newline), then the
/// cells of column 0 row by row, then column 1, …, each followed by `\n`.
fn columns(raw: &[u8]) -> Option<Vec<u8>> {
    if raw.contains(&b'"') || raw.contains(&b'\r') || raw.is_empty() {
        return None;
    }
    let trailing = raw.ends_with(b"\n");
    let body = if trailing { &raw[..raw.len() - 1] } else { raw };
    let rows: Vec<Vec<&[u8]>> = body
        .split(|&b| b == b'\n')
        .map(|l| l.split(|&b| b == b',').collect())
        .collect();
    let c = rows[0].len();
    if rows.iter().any(|r| r.len() != c) {
        return None;
    }
    let mut out = format!("{c} {} {}\n", rows.len(), u8::from(trailing)).into_bytes();
    out.reserve(raw.len());
    for j in 0..c {
        for r in &rows {
            out.extend_from_slice(r[j]);
            out.push(b'\n');
        }
    }
    Some(out)
}

fn uncolumns(p: &[u8]) -> Result<Vec<u8>, UnpackError> {
    let err = |m: &str| UnpackError(m.to_string());
    let nl = p
        .iter()
        .position(|&b| b == b'\n')
        .ok_or_else(|| err("no header"))?;
    let header = std::str::from_utf8(&p[..nl]).map_err(|_| err("header is not text"))?;
    let n: Vec<usize> = header
        .split(' ')
        .map(str::parse)
        .collect::<Result<_, _>>()
        .map_err(|_| err("header is not three numbers"))?;
    let [c, r, trailing] = n[..] else {
        return Err(err("header is not three numbers"));
    };
    let cells: Vec<&[u8]> = p[nl + 1..]
        .strip_suffix(b"\n")
        .unwrap_or(&p[nl + 1..])
        .split(|&b| b == b'\n')
        .collect();
    if cells.len() != c * r || c == 0 {
        return Err(UnpackError(format!(
            "{} cells for {c} columns of {r} rows",
            cells.len()
        )));
    }
    let mut out = Vec::with_capacity(p.len());
    for i in 0..r {
        for j in 0..c {
            if j > 0 {
                out.push(b',');
            }
            out.extend_from_slice(cells[j * r + i]);
        }
        if i + 1 < r || trailing == 1 {
            out.push(b'\n');
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planes_restore_every_length() {
        for n in 0..9 {
            let raw: Vec<u8> = (0..n as u8).map(|b| b.wrapping_mul(37)).collect();
            let p = pack(Transform::Planes, &raw).unwrap();
            assert_eq!(p.len(), raw.len());
            assert_eq!(unpack(Transform::Planes, &p).unwrap(), raw);
        }
        assert_eq!(planes(&[1, 2, 3, 4, 5]), [1, 3, 2, 4, 5]);
    }

    #[test]
    fn columns_restore_a_csv_and_refuse_what_they_cannot() {
        for raw in [
            &b"a,b\n1,2\n3,\n"[..],
            b"a,b\n1,2\n3,4",
            b"x\n",
            b"a,b,c\n,,\n",
        ] {
            let p = pack(Transform::Columns, raw).unwrap();
            assert_eq!(unpack(Transform::Columns, &p).unwrap(), raw);
        }
        assert_eq!(
            columns(b"a,b\n1,2\n").unwrap(),
            b"2 2 1\na\n1\nb\n2\n".to_vec()
        );
        for bad in [&b"a,b\n1\n"[..], b"a,\"b,c\"\n", b"a\r\n1\r\n", b""] {
            assert_eq!(pack(Transform::Columns, bad), None, "{bad:?}");
        }
        assert!(unpack(Transform::Columns, b"2 2 1\na\n1\n").is_err());
        assert!(unpack(Transform::Columns, b"2 x\n").is_err());
    }

    #[test]
    fn the_bundled_files_pack_exactly() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let csv = std::fs::read(root.join("assets/sample/00_tracks.csv")).unwrap();
        assert!(pack(Transform::Columns, &csv).is_some());
        let w = std::fs::read(root.join("models/pita-smooth/model.safetensors")).unwrap();
        assert!(pack(Transform::Planes, &w).is_some());
    }
}
