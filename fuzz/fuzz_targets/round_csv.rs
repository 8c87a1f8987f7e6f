//! The rounD readers on arbitrary bytes: each of the three CSV parsers on the whole input,
//! then the whole-recording reader (with its cross-file checks) on the input split at the
//! first two form feeds into tracks, tracksMeta and recordingMeta. Errors are fine; panics,
//! overflows and hangs are bugs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pita::dataset::round;

fuzz_target!(|data: &[u8]| {
    let _ = round::parse_tracks_csv(data, "00_tracks.csv", None);
    let _ = round::parse_tracks_meta_csv(data, "00_tracksMeta.csv", None);
    let _ = round::parse_recording_meta_csv(data, "00_recordingMeta.csv", None);
    let mut parts = data.splitn(3, |b| *b == 0x0c);
    if let (Some(tracks), Some(meta), Some(rec)) = (parts.next(), parts.next(), parts.next()) {
        if let Ok(r) = round::parse_recording(0, tracks, meta, rec, None) {
            // What reads must also validate and write.
            let _ = round::recording_files(&r);
        }
    }
});
