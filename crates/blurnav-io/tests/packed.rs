//! `EventReader::next_packed` gives exactly the events of `next_batch`:
//! on every shared recording, on the saved fuzz inputs and on damaged
//! files, through time windows, seeks and skipped packets, with buffers
//! of many sizes (smaller than a vector word's events, odd, larger than a
//! batch). Where the input breaks, both fail with the same error, each
//! after a prefix of the same events.

mod common;

use std::path::Path;

use blurnav_core::{Event, EventBuffer};
use blurnav_io::{EventReader, Format, Metadata, OpenOptions, PackedEvent};

/// Buffer sizes: 1 and 5 are below EVT 3.0's vector-word slack (a word
/// may bring 12 events), 11/12/13 straddle it, the rest are batch-like.
const SIZES: [usize; 8] = [1, 5, 11, 12, 13, 997, 1 << 14, (1 << 14) + 3];

/// Everything a reader delivers, and how it ended.
#[derive(Debug, PartialEq)]
struct Outcome {
    events: Vec<Event>,
    error: Option<String>,
}

fn by_batches(r: &mut EventReader) -> Outcome {
    let mut events = Vec::new();
    let mut b = EventBuffer::new();
    loop {
        match r.next_batch(&mut b) {
            Ok(true) => events.extend(b.iter()),
            Ok(false) => {
                return Outcome {
                    events,
                    error: None,
                };
            }
            Err(e) => {
                return Outcome {
                    events,
                    error: Some(e.to_string()),
                };
            }
        }
    }
}

fn by_records(r: &mut EventReader, size: usize) -> Outcome {
    let mut events = Vec::new();
    let mut buf = vec![PackedEvent::default(); size];
    loop {
        match r.next_packed(&mut buf) {
            Ok(0) => {
                return Outcome {
                    events,
                    error: None,
                };
            }
            Ok(n) => {
                assert!(n <= size);
                events.extend(buf[..n].iter().map(|&p| Event::from(p)));
            }
            Err(e) => {
                return Outcome {
                    events,
                    error: Some(e.to_string()),
                };
            }
        }
    }
}

/// The packed outcome agrees with the batch one: the same events, or the
/// same error after a prefix of the same events (where an error falls
/// inside a batch, the events decoded before it in that batch are not
/// delivered, so the prefixes differ with the batch boundaries).
fn assert_agree(want: &Outcome, got: &Outcome, what: &str) {
    assert_eq!(got.error, want.error, "{what}: error");
    if want.error.is_none() {
        assert_eq!(got.events.len(), want.events.len(), "{what}: count");
        assert!(got.events == want.events, "{what}: events differ");
    } else {
        let n = got.events.len().min(want.events.len());
        assert!(
            got.events[..n] == want.events[..n],
            "{what}: the events before the error differ"
        );
    }
}

/// Open `bytes` with `setup`'s options and compare both paths at every
/// buffer size.
fn compare(bytes: &[u8], name: &str, setup: impl Fn(&mut OpenOptions), sizes: &[usize]) {
    let open = || {
        let mut o = OpenOptions::new();
        setup(&mut o);
        o.open_bytes(bytes.to_vec(), Path::new(name))
    };
    let Ok(mut r) = open() else {
        return;
    };
    let want = by_batches(&mut r);
    for &size in sizes {
        let mut r = open().expect("opened once");
        let got = by_records(&mut r, size);
        assert_agree(&want, &got, &format!("{name}, buffer {size}"));
    }
}

#[test]
fn packed_records_are_the_batches_events_on_every_shared_file() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let text = std::fs::read_to_string(dir.join("expected.json")).expect("read expected.json");
    let expected: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&text).expect("parse");
    for name in expected.keys() {
        let bytes = std::fs::read(dir.join(name)).expect("read");
        compare(&bytes, name, |_| {}, &SIZES);
        // A window in the middle of the recording, and small batches on
        // the reference side.
        let (_, all) = blurnav_io::read_all(dir.join(name)).expect("read_all");
        if all.len() > 2 {
            let (t0, t1) = (all.t_us[all.len() / 3], all.t_us[2 * all.len() / 3]);
            compare(
                &bytes,
                name,
                |o| {
                    o.time_window_us(t0, t1).batch_events(333);
                },
                &SIZES,
            );
        }
    }
}

#[test]
fn packed_records_follow_seeks_by_the_time_index() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let name = "aedat4/dvxplorer_lite_tonic.aedat4";
    let path = dir.join(name);
    let (_, all) = blurnav_io::read_all(&path).expect("read_all");
    for t in [
        all.t_us[0],
        all.t_us[all.len() / 2] + 1,
        all.t_us[all.len() - 1],
    ] {
        let seeked = || {
            let mut r = blurnav_io::open(&path).expect("open");
            let mut first = vec![PackedEvent::default(); 100];
            r.next_packed(&mut first).expect("before the seek");
            r.seek_to_time_us(t).expect("seek");
            r
        };
        let want = by_batches(&mut seeked());
        assert!(
            want.events.first().is_some_and(|e| e.t_us >= t),
            "seek to {t}"
        );
        for size in [1, 12, 4096] {
            let got = by_records(&mut seeked(), size);
            assert_agree(&want, &got, &format!("{name}: seek to {t}, buffer {size}"));
        }
    }
}

#[test]
fn packed_records_agree_on_the_saved_fuzz_inputs() {
    for f in &common::saved_fuzz_inputs() {
        let bytes = std::fs::read(f).expect("read");
        for format in common::readable_formats() {
            let name = format!("{}.{format}", f.display());
            compare(
                &bytes,
                &name,
                |o| {
                    o.format(format).batch_events(997);
                },
                &[1, 12, 997, 1 << 14],
            );
        }
    }
}

/// Files with damage the decoders must survive: cut short, bit flips,
/// runs of 0xFF (the corruption tests' damages), each read both ways.
#[test]
fn packed_records_agree_on_damaged_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let events = common::synthetic(5_000, 640, 480, 9);
    let meta = Metadata::new(Format::Npy).with_resolution(640, 480);
    let mut inputs: Vec<(String, Vec<u8>)> = Vec::new();
    for f in [
        Format::Npy,
        Format::Csv,
        Format::Evt3,
        Format::Evt2,
        Format::Aedat4,
    ] {
        let path = dir.path().join(format!("d.{}", f.extension()));
        blurnav_io::WriteOptions::new()
            .format(f)
            .metadata(&meta)
            .write_all(&path, &events)
            .expect("write");
        inputs.push((
            format!("d.{}", f.extension()),
            std::fs::read(&path).expect("read"),
        ));
    }
    if let Some(shared) = common::shared_data() {
        for name in ["aedat4/davis346_aestream.aedat4", "dat/ncars_tonic.dat"] {
            inputs.push((name.into(), std::fs::read(shared.join(name)).expect("read")));
        }
    }
    for (k, (name, bytes)) in inputs.iter().enumerate() {
        let len = bytes.len();
        for j in 0..24u64 {
            let mut d = bytes.clone();
            let r = common::mix(1000 * k as u64 + j);
            let at = (r % len as u64) as usize;
            match j % 4 {
                0 => d.truncate(at),
                1 => d[at] ^= 1 << ((r >> 40) % 8),
                2 => d[at..(at + 4).min(len)].fill(0xff),
                _ => {
                    for (i, b) in d[at..(at + 8).min(len)].iter_mut().enumerate() {
                        *b = (common::mix(r + i as u64) & 0xff) as u8;
                    }
                }
            }
            let what = format!("{name}, damage {j} at {at}");
            compare(&d, &what, |_| {}, &[1, 12, 4096]);
            compare(
                &d,
                &what,
                |o| {
                    o.skip_bad_packets(true);
                },
                &[13, 4096],
            );
        }
    }
}

#[test]
fn skipped_packets_are_reported_alike() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let mut bytes = std::fs::read(dir.join("aedat4/davis346_aestream.aedat4")).expect("read");
    // Damage the middle of the file: some packets no longer decode.
    let mid = bytes.len() / 2;
    bytes[mid..mid + 64].fill(0x5a);
    let open = || {
        OpenOptions::new()
            .skip_bad_packets(true)
            .open_bytes(bytes.clone(), Path::new("damaged.aedat4"))
            .expect("open")
    };
    let mut r = open();
    let want = by_batches(&mut r);
    let want_skipped: Vec<String> = r.take_skipped().0.iter().map(|e| e.to_string()).collect();
    let mut r = open();
    let got = by_records(&mut r, 4096);
    let got_skipped: Vec<String> = r.take_skipped().0.iter().map(|e| e.to_string()).collect();
    assert_agree(&want, &got, "damaged.aedat4");
    assert_eq!(got_skipped, want_skipped);
}

#[test]
fn mixing_records_and_batches_loses_nothing() {
    let events = common::synthetic(20_000, 1280, 720, 3);
    let meta = Metadata::new(Format::Evt3).with_resolution(1280, 720);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("m.raw");
    blurnav_io::write_all(&path, &meta, &events).expect("write");
    let mut r = OpenOptions::new()
        .batch_events(1000)
        .open(&path)
        .expect("open");
    let mut got = Vec::new();
    let mut buf = vec![PackedEvent::default(); 5];
    let mut b = EventBuffer::new();
    for k in 0.. {
        // Tiny record buffers leave events in the reader's spill, which
        // the next batch must start with.
        if k % 2 == 0 {
            let n = r.next_packed(&mut buf).expect("records");
            got.extend(buf[..n].iter().map(|&p| Event::from(p)));
        } else if r.next_batch(&mut b).expect("batch") {
            got.extend(b.iter());
        } else {
            break;
        }
    }
    assert!(got == events.iter().collect::<Vec<_>>(), "events differ");
}

#[test]
fn formats_with_unsigned_time_never_decode_a_negative_one() {
    // Random words after a valid header: whatever the type mix, time-high
    // values and wraps, no decoded time is negative (what
    // `Format::time_is_unsigned` promises and the Python layer relies on).
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let headers: [(Format, &[u8]); 4] = [
        (
            Format::Evt2,
            b"% evt 2.0\n% format EVT2;height=480;width=640\n% end\n",
        ),
        (
            Format::Evt21,
            b"% evt 2.1\n% format EVT21;height=720;width=1280\n% end\n",
        ),
        (
            Format::Evt3,
            b"% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n",
        ),
        (
            Format::Dat,
            b"% Data file containing CD events.\n% end\n\x0c\x08",
        ),
    ];
    for (format, header) in headers {
        assert!(format.time_is_unsigned());
        let mut decoded = 0usize;
        for round in 0..8 {
            let mut bytes = header.to_vec();
            for _ in 0..20_000 {
                bytes.extend_from_slice(&next().to_le_bytes());
            }
            let mut r = OpenOptions::new()
                .format(format)
                .open_bytes(bytes, Path::new("random"))
                .unwrap_or_else(|e| panic!("{format:?}: {e}"));
            let mut b = EventBuffer::new();
            while r.next_batch(&mut b).unwrap_or(false) {
                decoded += b.len();
                if let Some(t) = b.t_us.iter().find(|&&t| t < 0) {
                    panic!("{format:?} round {round}: t = {t}");
                }
            }
        }
        assert!(
            decoded > 10_000,
            "{format:?}: only {decoded} events decoded"
        );
    }
    for format in [Format::Aedat4, Format::Npy, Format::Text] {
        assert!(!format.time_is_unsigned(), "{format:?}");
    }
}

#[test]
fn aedat4_knows_whether_a_time_before_zero_was_read() {
    // The Python layer skips its sign check on AEDAT4 only while the
    // decoder says no packet held a negative time; a file with one must
    // turn that off by the time the event is delivered.
    let dir = tempfile::tempdir().expect("tempdir");
    let meta = Metadata {
        width: Some(64),
        height: Some(48),
        ..Metadata::default()
    };
    let ev = |t_us| Event {
        t_us,
        x: 1,
        y: 2,
        on: true,
    };
    for (name, times, known) in [
        ("plain", vec![0, 5, 9], true),
        ("negative", vec![4, -3, 9], false),
    ] {
        let path = dir.path().join(format!("{name}.aedat4"));
        let events: EventBuffer = times.iter().map(|&t| ev(t)).collect();
        blurnav_io::WriteOptions::new()
            .format(Format::Aedat4)
            .metadata(&meta)
            .write_all(&path, &events)
            .expect("write");
        let mut r = blurnav_io::open(&path).expect("open");
        let mut out = vec![PackedEvent::default(); 8];
        assert_eq!(r.next_packed(&mut out).expect("decode"), 3, "{name}");
        assert_eq!(r.times_known_nonnegative(), known, "{name}");
        let ts: Vec<i64> = out[..3].iter().map(PackedEvent::t_us).collect();
        assert_eq!(ts, times, "{name}");
    }
    let csv = dir.path().join("any.csv");
    std::fs::write(&csv, "t_us,x,y,p\n1,1,1,1\n").expect("write");
    let mut r = blurnav_io::open(&csv).expect("open");
    assert!(!r.times_known_nonnegative(), "text: not known");
    let mut b = EventBuffer::new();
    assert!(r.next_batch(&mut b).expect("decode"));
}
