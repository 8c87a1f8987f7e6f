//! Field parsers (hand-written number parsing with range checks) and the `csv`-crate
//! table reader for the small files and the quoted-field fallback.

use super::*;

/// Outcome of parsing a numeric field, before it is turned into a located error.
pub(super) enum NumErr {
    /// Not a number at all.
    Syntax,
    /// NaN or infinite.
    NonFinite,
    /// A number, but not a u32 (fractional, negative, too large).
    Fractional,
    /// Finite, but beyond ±[`MAX_MAGNITUDE`].
    Huge,
}

/// The largest magnitude a rounD number may have (UTM origins are ~6·10⁶ m; every other
/// quantity is far smaller). Larger values are refused: they would overflow to infinity in
/// the distances and squares computed downstream.
pub const MAX_MAGNITUDE: f64 = 1e9;

pub(super) fn display_value(b: &[u8]) -> String {
    let s = String::from_utf8_lossy(b);
    if s.chars().count() > 64 {
        let mut t: String = s.chars().take(64).collect();
        t.push('…');
        t
    } else {
        s.into_owned()
    }
}

pub(super) fn num_error(
    kind: NumErr,
    file: &str,
    line: usize,
    column: &'static str,
    b: &[u8],
) -> RoundError {
    let file = file.to_string();
    let value = display_value(b);
    match kind {
        NumErr::Syntax => RoundError::NotANumber {
            file,
            line,
            column,
            value,
        },
        NumErr::NonFinite => RoundError::NotFinite {
            file,
            line,
            column,
            value,
        },
        NumErr::Fractional => RoundError::NotAnInteger {
            file,
            line,
            column,
            value,
        },
        NumErr::Huge => RoundError::OutOfRange {
            file,
            line,
            column,
            value,
            expected: "at most 1e9 in magnitude",
        },
    }
}

#[inline]
pub(super) fn trim(mut b: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = b {
        if first.is_ascii_whitespace() {
            b = rest;
        } else {
            break;
        }
    }
    while let [rest @ .., last] = b {
        if last.is_ascii_whitespace() {
            b = rest;
        } else {
            break;
        }
    }
    b
}

pub(super) const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a finite f64. Plain decimals (`-12.345`, at most 15 significant digits) take an
/// exact fast path (Clinger: exact mantissa / exact power of ten, one correctly rounded
/// division); everything else goes through `str::parse`. NaN and infinities are rejected.
#[inline]
pub(super) fn parse_f64(field: &[u8]) -> Result<f64, NumErr> {
    let b = trim(field);
    let (neg, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        Some(b'+') => (false, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut n_digits = 0usize;
    let mut frac = 0usize;
    let mut seen_dot = false;
    let mut fast = !digits.is_empty();
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                m = m.wrapping_mul(10).wrapping_add((c - b'0') as u64);
                n_digits += 1;
                if seen_dot {
                    frac += 1;
                }
            }
            b'.' if !seen_dot => seen_dot = true,
            _ => {
                fast = false;
                break;
            }
        }
    }
    if fast && n_digits > 0 && n_digits <= 15 && frac < POW10.len() {
        // m < 10^15 < 2^63: the signed conversion is one instruction, the unsigned one is not.
        let v = (m as i64) as f64 / POW10[frac];
        if v > MAX_MAGNITUDE {
            return Err(NumErr::Huge);
        }
        return Ok(if neg { -v } else { v });
    }
    let s = std::str::from_utf8(b).map_err(|_| NumErr::Syntax)?;
    match s.parse::<f64>() {
        Ok(v) if v.abs() > MAX_MAGNITUDE && v.is_finite() => Err(NumErr::Huge),
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(NumErr::NonFinite),
        Err(_) => Err(NumErr::Syntax),
    }
}

/// Parses a non-negative integer that fits u32; tolerates a zero fraction (`12.0`, `12.`).
#[inline]
pub(super) fn parse_u32(field: &[u8]) -> Result<u32, NumErr> {
    let b = trim(field);
    let b = b.strip_prefix(b"+").unwrap_or(b);
    let mut v: u64 = 0;
    let mut i = 0;
    while i < b.len() && b[i].is_ascii_digit() {
        v = v * 10 + (b[i] - b'0') as u64;
        if v > u32::MAX as u64 {
            return Err(NumErr::Fractional);
        }
        i += 1;
    }
    let ok_int = i > 0 && (i == b.len() || (b[i] == b'.' && b[i + 1..].iter().all(|&c| c == b'0')));
    if ok_int {
        return Ok(v as u32);
    }
    // Not a plain integer: classify the failure.
    match parse_f64(b) {
        Ok(f) if f >= 0.0 && f <= u32::MAX as f64 && f.fract() == 0.0 => Ok(f as u32),
        Ok(_) => Err(NumErr::Fractional),
        Err(e) => Err(e),
    }
}

pub(super) fn header_index(
    header: &[String],
    name: &'static str,
    file: &str,
    line: usize,
) -> Result<usize, RoundError> {
    header
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| RoundError::MissingColumn {
            file: file.to_string(),
            line,
            column: name,
        })
}

/// A CSV file read through the `csv` crate: header names and positioned records.
pub(super) struct RawTable {
    pub(super) header: Vec<String>,
    pub(super) header_line: usize,
    pub(super) rows: Vec<(usize, csv::ByteRecord)>,
}

pub(super) fn csv_error(file: &str, e: csv::Error) -> RoundError {
    let line = e.position().map(|p| p.line()).unwrap_or(0);
    RoundError::Csv {
        file: file.to_string(),
        line,
        message: e.to_string(),
    }
}

/// Iterates positioned byte records of `bytes` (BOM stripped) with the `csv` crate.
pub(super) fn csv_records(
    bytes: &[u8],
    file: &str,
    mut each: impl FnMut(usize, &csv::ByteRecord) -> Result<(), RoundError>,
) -> Result<(), RoundError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(strip_bom(bytes));
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(true) => {
                let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
                // A record that is one empty field is a blank line.
                if rec.len() == 1 && trim(&rec[0]).is_empty() {
                    continue;
                }
                each(line, &rec)?;
            }
            Ok(false) => return Ok(()),
            Err(e) => return Err(csv_error(file, e)),
        }
    }
}

pub(super) fn header_from_fields<'a>(fields: impl Iterator<Item = &'a [u8]>) -> Vec<String> {
    fields
        .map(|f| String::from_utf8_lossy(trim(f)).into_owned())
        .collect()
}

pub(super) fn read_raw_table(bytes: &[u8], file: &str) -> Result<RawTable, RoundError> {
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows = Vec::new();
    csv_records(bytes, file, |line, rec| {
        if header.is_none() {
            header = Some((line, header_from_fields(rec.iter())));
        } else {
            rows.push((line, rec.clone()));
        }
        Ok(())
    })?;
    let (header_line, header) = header.ok_or_else(|| RoundError::Empty {
        file: file.to_string(),
    })?;
    Ok(RawTable {
        header,
        header_line,
        rows,
    })
}

impl RawTable {
    pub(super) fn cols<const N: usize>(
        &self,
        names: [&'static str; N],
        file: &str,
    ) -> Result<[usize; N], RoundError> {
        let mut out = [0usize; N];
        for (o, name) in out.iter_mut().zip(names) {
            *o = header_index(&self.header, name, file, self.header_line)?;
        }
        Ok(out)
    }

    pub(super) fn check_len(
        &self,
        file: &str,
        line: usize,
        rec: &csv::ByteRecord,
    ) -> Result<(), RoundError> {
        if rec.len() < self.header.len() {
            return Err(RoundError::TooFewFields {
                file: file.to_string(),
                line,
                expected: self.header.len(),
                found: rec.len(),
            });
        }
        Ok(())
    }
}

pub(super) fn field_u32(
    rec: &csv::ByteRecord,
    idx: usize,
    file: &str,
    line: usize,
    column: &'static str,
) -> Result<u32, RoundError> {
    let b = rec.get(idx).unwrap_or(b"");
    parse_u32(b).map_err(|e| num_error(e, file, line, column, b))
}

pub(super) fn field_f64(
    rec: &csv::ByteRecord,
    idx: usize,
    file: &str,
    line: usize,
    column: &'static str,
) -> Result<f64, RoundError> {
    let b = rec.get(idx).unwrap_or(b"");
    parse_f64(b).map_err(|e| num_error(e, file, line, column, b))
}

/// A box size: a number ≥ 0 (rounD gives pedestrians and cyclists 0).
pub(super) fn field_size(
    rec: &csv::ByteRecord,
    idx: usize,
    file: &str,
    line: usize,
    column: &'static str,
) -> Result<f64, RoundError> {
    let v = field_f64(rec, idx, file, line, column)?;
    if v < 0.0 {
        return Err(RoundError::OutOfRange {
            file: file.to_string(),
            line,
            column,
            value: display_value(rec.get(idx).unwrap_or(b"")),
            expected: "a size, at least 0",
        });
    }
    Ok(v)
}

pub(super) fn check_recording_id(
    expected: &mut Option<u32>,
    found: u32,
    file: &str,
    line: usize,
) -> Result<(), RoundError> {
    match *expected {
        Some(e) if e != found => Err(RoundError::RecordingIdMismatch {
            file: file.to_string(),
            line,
            expected: e,
            found,
        }),
        Some(_) => Ok(()),
        None => {
            *expected = Some(found);
            Ok(())
        }
    }
}
