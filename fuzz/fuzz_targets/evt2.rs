//! Fuzz the Evt2 decoder: any bytes give events or an error naming a byte
//! offset or line, never a panic, hang or oversized allocation.
#![no_main]

use blurnav_io::{EventReader, Format};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let name = std::path::Path::new("fuzz.input");
    let Ok(mut reader) = EventReader::from_bytes(data.to_vec(), Some(Format::Evt2), name) else {
        return;
    };
    reader.set_batch_events(997);
    let mut batch = blurnav_core::EventBuffer::new();
    while let Ok(true) = reader.next_batch(&mut batch) {
        assert!(batch.len() <= 997 + 64);
    }
});
