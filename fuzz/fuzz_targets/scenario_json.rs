//! The scenario JSON reader (`pita-scenario/1`) on arbitrary bytes; a scenario it accepts
//! must serialise again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pita::scenario::Scenario;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = Scenario::from_json(data, std::path::Path::new("scenario.json")) {
        let _ = s.to_json();
        let _ = s.duration();
    }
});
