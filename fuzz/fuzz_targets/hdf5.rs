//! Fuzz the HDF5 decoder (feature `hdf5`, through hdf5-pure): any bytes give
//! events or an error, never a panic, hang or oversized allocation.
#![no_main]

use blurnav_io::{EventReader, Format};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let name = std::path::Path::new("fuzz.input");
    let Ok(mut reader) = EventReader::from_bytes(data.to_vec(), Some(Format::Hdf5), name) else {
        return;
    };
    reader.set_batch_events(997);
    let mut batch = blurnav_core::EventBuffer::new();
    while let Ok(true) = reader.next_batch(&mut batch) {
        assert!(batch.len() <= 997 + 64);
    }
});
