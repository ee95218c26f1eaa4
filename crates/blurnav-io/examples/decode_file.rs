//! Decode a recording `REPEAT` times from memory and print the event count
//! and rate: a small driver for profilers (`valgrind --tool=callgrind`).
//!
//! `cargo run -p blurnav-io --release --example decode_file -- FILE [REPEAT] [FORMAT] [--packed] [--whole] [--from-file]`
//!
//! By default the events go into one reused batch (`next_batch`);
//! `--packed` fills one reused buffer of packed records (`next_packed`,
//! the path Python's reader takes) instead, and `--whole` fills one new
//! buffer holding the whole recording's records (what `blurnav.read`
//! returns; getting that memory from the kernel is inside the timed part,
//! and an untimed first pass counts the events). `--from-file` reads the file
//! through the page cache as `blurnav.open` does, rather than from bytes
//! already in memory.

use std::path::Path;
use std::time::Instant;

use blurnav_io::{DEFAULT_BATCH_EVENTS, PackedEvent};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (flags, args): (Vec<String>, Vec<String>) =
        std::env::args().skip(1).partition(|a| a.starts_with("--"));
    let packed = flags.iter().any(|f| f == "--packed");
    let whole = flags.iter().any(|f| f == "--whole");
    let from_file = flags.iter().any(|f| f == "--from-file");
    if let Some(f) = flags
        .iter()
        .find(|f| !["--packed", "--whole", "--from-file"].contains(&f.as_str()))
    {
        return Err(format!("unknown flag {f}").into());
    }
    let mut args = args.into_iter();
    let file = args
        .next()
        .ok_or("usage: decode_file FILE [REPEAT] [FORMAT] [--packed] [--whole] [--from-file]")?;
    let repeat: usize = args.next().map_or(Ok(1), |s| s.parse())?;
    let format = args
        .next()
        .map(|s| s.parse::<blurnav_io::Format>())
        .transpose()?;
    let bytes: std::sync::Arc<[u8]> = std::fs::read(&file)?.into();
    let mut options = blurnav_io::OpenOptions::new();
    if let Some(f) = format {
        options.format(f);
    }
    let mut batch = blurnav_core::EventBuffer::with_capacity(DEFAULT_BATCH_EVENTS);
    let mut records = vec![PackedEvent::default(); DEFAULT_BATCH_EVENTS];
    let open = || -> Result<blurnav_io::EventReader, blurnav_io::IoError> {
        if from_file {
            options.open(&file)
        } else {
            let src = std::io::Cursor::new(bytes.clone());
            options.open_source(src, Path::new(&file))
        }
    };
    let count = if whole {
        let mut r = open()?;
        let mut count = 0;
        while r.next_batch(&mut batch)? {
            count += batch.len();
        }
        count
    } else {
        0
    };
    let t0 = Instant::now();
    let mut n = 0usize;
    for _ in 0..repeat {
        let mut r = open()?;
        if whole {
            // Zeroed memory from the allocator (calloc: fresh pages, not
            // written until the decoder writes them), as numpy.empty
            // gives blurnav.read, and one more record so that the end is
            // found without growing.
            let mut bytes = vec![0u8; (count + 1) * PackedEvent::BYTES];
            let all = PackedEvent::slice_from_bytes_mut(&mut bytes).ok_or("record size")?;
            let k = r.next_packed(all)?;
            n += k;
            std::hint::black_box(&bytes);
        } else if packed {
            loop {
                let k = r.next_packed(&mut records)?;
                if k == 0 {
                    break;
                }
                n += k;
            }
        } else {
            while r.next_batch(&mut batch)? {
                n += batch.len();
            }
        }
    }
    let s = t0.elapsed().as_secs_f64();
    println!("{n} events in {s:.3} s: {:.1} Mev/s", n as f64 / s / 1e6);
    Ok(())
}
