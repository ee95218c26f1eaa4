//! Every saved fuzz input (`tests/regressions/*`, see its README) decodes
//! with every decoder to events or an error naming a position, never a panic,
//! and batches within their bound.

mod common;

use std::path::Path;

use blurnav_core::EventBuffer;

#[test]
fn saved_fuzz_inputs_never_panic() {
    let files = common::saved_fuzz_inputs();
    for f in &files {
        let bytes = std::fs::read(f).expect("read");
        for format in common::readable_formats() {
            let name = Path::new("regression.input");
            let Ok(mut r) = blurnav_io::OpenOptions::new()
                .format(format)
                .batch_events(997)
                .open_bytes(bytes.clone(), name)
            else {
                continue;
            };
            let mut b = EventBuffer::new();
            loop {
                match r.next_batch(&mut b) {
                    // The fuzz targets' bound: a word or packet is never split,
                    // so a batch may exceed its size by a few events only.
                    Ok(true) => assert!(
                        b.len() <= 997 + 64,
                        "{}: {format}: batch of {}",
                        f.display(),
                        b.len()
                    ),
                    Ok(false) => break,
                    Err(e) => {
                        let m = e.to_string();
                        assert!(
                            m.contains("byte ") || m.contains("line ") || m.contains("HDF5 object"),
                            "{}: {format}: {m}",
                            f.display()
                        );
                        break;
                    }
                }
            }
        }
    }
    println!("{} saved inputs checked", files.len());
}
