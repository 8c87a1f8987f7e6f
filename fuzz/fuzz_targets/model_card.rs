//! The model-card reader (`card.json`) and the latent-space reader (`latent.json`) on
//! arbitrary bytes, as the app reads them from a model folder in memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pita::files::{Bytes, Files};
use pita::model::latent::LatentSpace;
use pita::model::io;

fuzz_target!(|data: &[u8]| {
    let files = Files::memory(
        "fuzz",
        [
            ("card.json".to_string(), Bytes::from(data.to_vec())),
            ("latent.json".to_string(), Bytes::from(data.to_vec())),
        ],
    );
    if let Ok(card) = io::read_card_from(&files) {
        let _ = card.config.num_params();
    }
    let _ = LatentSpace::load_from(&files);
});
