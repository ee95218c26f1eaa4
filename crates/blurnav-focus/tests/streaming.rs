//! The streaming API: slicing invariance, window alignment, bad input.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

mod common;

use blurnav_core::{EventBuffer, EventSlice, ThinLens};
use blurnav_focus::{Command, FocusError, Perception, PerceptionConfig};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

const T0_US: i64 = 1_234_567;

fn perception() -> Perception {
    let mut p = Perception::new(&ThinLens::default(), &PerceptionConfig::default()).unwrap();
    p.set_goal_bearing(0.05, 0.0);
    p
}

fn recording() -> EventBuffer {
    // 12 windows' worth, two of them quiet (they must still close).
    common::synthetic_recording(42, T0_US, 12, &[4, 5])
}

fn run_in_slices(events: &EventBuffer, cuts: &[usize]) -> Vec<Command> {
    let mut p = perception();
    let mut out = Vec::new();
    let mut start = 0;
    for &end in cuts.iter().chain(std::iter::once(&events.len())) {
        p.push(events.slice(start, end), &mut out).unwrap();
        start = end;
    }
    p.flush(&mut out);
    out
}

#[test]
fn command_stream_is_independent_of_slicing() {
    let events = recording();
    assert!(events.len() > 10_000);
    let whole = run_in_slices(&events, &[]);

    // Windows aligned to the first event rounded down to a multiple of 1 ms.
    let first_end = T0_US.div_euclid(1000) * 1000 + 1000;
    assert_eq!(whole.first().map(|c| c.t_us), Some(first_end));
    let last_t = *events.t_us.last().unwrap();
    assert_eq!(
        whole.last().map(|c| c.t_us),
        Some(last_t.div_euclid(1000) * 1000 + 1000)
    );
    assert!(whole.windows(2).all(|w| w[1].t_us == w[0].t_us + 1000));
    assert_eq!(
        whole.iter().map(|c| c.events_in_window).sum::<usize>(),
        events.len()
    );
    // The quiet stretch gives empty windows; without occupancy memory the
    // policy answers them with the goal bearing (with the default memory
    // it keeps steering around the trunk it saw a moment ago).
    assert!(whole.iter().any(|c| c.events_in_window == 0));
    let memoryless = {
        let config = PerceptionConfig {
            occupancy_smoothing: 0.0,
            occupancy_hold: 0.0,
            commit_margin_rad: 0.0,
            ..PerceptionConfig::default()
        };
        let mut p = Perception::new(&ThinLens::default(), &config).unwrap();
        p.set_goal_bearing(0.05, 0.0);
        let mut out = Vec::new();
        p.push(events.as_slice(), &mut out).unwrap();
        p.flush(&mut out);
        out
    };
    assert!(
        memoryless
            .iter()
            .any(|c| c.events_in_window == 0 && c.target_yaw_rad == 0.05)
    );
    assert!(
        whole.iter().any(|c| c.target_yaw_rad != 0.05),
        "the trunk must matter"
    );

    // 1 µs slices: cut at every timestamp step, empty slices included.
    let mut cuts = Vec::new();
    let mut i = 0;
    for t in events.t_us[0]..=last_t {
        while i < events.len() && events.t_us[i] < t {
            i += 1;
        }
        cuts.push(i);
    }
    assert_eq!(run_in_slices(&events, &cuts), whole);

    // Random slice sizes, zero included.
    let mut rng = Pcg64::seed_from_u64(9);
    for _ in 0..3 {
        let mut cuts = Vec::new();
        let mut at = 0;
        while at < events.len() {
            at = (at + rng.random_range(0..700usize)).min(events.len());
            cuts.push(at);
        }
        assert_eq!(run_in_slices(&events, &cuts), whole);
    }

    // One window at a time through process_window: the same commands.
    let mut p = perception();
    for c in &whole {
        let (a, b) = events.time_range(c.t_us - 1000, c.t_us);
        let direct = p
            .process_window(events.slice(a, b), c.t_us - 1000, c.t_us)
            .unwrap();
        assert_eq!(&direct, c);
    }
}

#[test]
fn advance_to_closes_quiet_windows_and_then_rejects_older_events() {
    let events = recording();
    let mut p = perception();
    let mut out = Vec::new();
    p.push(events.slice(0, 10), &mut out).unwrap();
    assert!(out.is_empty());
    let end = T0_US.div_euclid(1000) * 1000 + 3000;
    p.advance_to(end, &mut out);
    assert_eq!(
        out.iter().map(|c| c.t_us).collect::<Vec<_>>(),
        [end - 2000, end - 1000, end]
    );
    assert_eq!(out[0].events_in_window, 10);
    let err = p.push(events.slice(10, 11), &mut out).unwrap_err();
    assert!(
        matches!(err, FocusError::OutOfOrder { index: 0, previous_t_us, .. } if previous_t_us == end)
    );
    // Before any event there is nothing to close.
    let mut fresh = perception();
    fresh.advance_to(10_000, &mut out);
    assert_eq!(out.len(), 3);
}

#[test]
fn bad_events_are_errors_and_consume_nothing() {
    let events = recording();
    let n = 2000;
    let mut good = perception();
    let mut want = Vec::new();
    good.push(events.slice(0, n), &mut want).unwrap();
    good.flush(&mut want);

    // Out of time order inside a slice: error naming the index, then the
    // same stream as if the bad slice had never been pushed.
    let mut bad = events.clone();
    bad.t_us[n + 5] = bad.t_us[n + 4] - 1;
    let mut p = perception();
    let mut got = Vec::new();
    p.push(bad.slice(0, n), &mut got).unwrap();
    let err = p.push(bad.slice(n, n + 10), &mut got).unwrap_err();
    assert_eq!(
        err,
        FocusError::OutOfOrder {
            index: 5,
            t_us: bad.t_us[n + 5],
            previous_t_us: bad.t_us[n + 4]
        }
    );
    assert!(err.to_string().contains("event 5"), "{err}");
    p.flush(&mut got);
    assert_eq!(got, want);

    // Off the sensor.
    let mut bad = events.clone();
    bad.x[3] = 640;
    let err = perception()
        .push(bad.slice(0, 10), &mut Vec::new())
        .unwrap_err();
    assert_eq!(
        err,
        FocusError::OutOfRange {
            index: 3,
            x: 640,
            y: bad.y[3],
            width_px: 640,
            height_px: 480
        }
    );
    assert!(err.to_string().contains("(640,"), "{err}");

    // Timestamps at the end of the i64 range.
    let mut bad = events.clone();
    bad.t_us[0] = i64::MAX;
    let err = perception()
        .push(bad.slice(0, 1), &mut Vec::new())
        .unwrap_err();
    assert!(
        matches!(err, FocusError::TimestampOverflow { index: 0, .. }),
        "{err}"
    );

    // Arrays of different lengths.
    let s = events.as_slice();
    let ragged = EventSlice { x: &s.x[1..], ..s };
    assert!(matches!(
        perception().push(ragged, &mut Vec::new()),
        Err(FocusError::SliceLengthMismatch { .. })
    ));

    // process_window: outside the window, reversed window.
    let mut p = perception();
    let err = p
        .process_window(events.slice(0, 10), T0_US + 1, T0_US + 1000)
        .unwrap_err();
    assert!(
        matches!(err, FocusError::OutsideWindow { index: 0, .. }),
        "{err}"
    );
    assert!(matches!(
        p.process_window(s, 5, 5),
        Err(FocusError::EmptyWindow { .. })
    ));
}

#[test]
fn drop_mode_counts_bad_events_and_keeps_the_good_stream() {
    let events = recording();
    let n = 3000;
    let config = PerceptionConfig {
        drop_invalid_events: true,
        ..Default::default()
    };
    let mut want = Vec::new();
    let mut p = Perception::new(&ThinLens::default(), &config).unwrap();
    p.push(events.slice(0, n), &mut want).unwrap();
    p.flush(&mut want);

    // Insert an off-sensor event and a late one.
    let mut dirty = EventBuffer::new();
    for i in 0..n {
        dirty.push(events.get(i));
        if i == 100 {
            dirty.push(blurnav_core::Event {
                x: 700,
                ..events.get(i)
            });
        }
        if i == 2000 {
            dirty.push(blurnav_core::Event {
                t_us: events.t_us[0],
                ..events.get(i)
            });
        }
    }
    let mut got = Vec::new();
    let mut p = Perception::new(&ThinLens::default(), &config).unwrap();
    p.push(dirty.as_slice(), &mut got).unwrap();
    p.flush(&mut got);
    assert_eq!(got, want);
    let stats = p.stats();
    assert_eq!(
        (stats.dropped_out_of_range, stats.dropped_out_of_order),
        (1, 1)
    );
    assert_eq!(stats.events, n as u64);
}

#[test]
fn long_quiet_gaps_are_skipped_and_counted() {
    let mut events = common::synthetic_recording(7, 0, 2, &[]);
    // The same two windows again 5 s later.
    let later = common::synthetic_recording(8, 5_000_000, 2, &[]);
    events.extend_from(&later);
    let config = PerceptionConfig {
        max_quiet_windows: 10,
        ..Default::default()
    };
    let run = |cuts: &[usize]| {
        let mut p = Perception::new(&ThinLens::default(), &config).unwrap();
        let mut out = Vec::new();
        let mut start = 0;
        for &end in cuts.iter().chain(std::iter::once(&events.len())) {
            p.push(events.slice(start, end), &mut out).unwrap();
            start = end;
        }
        p.flush(&mut out);
        (out, p.stats())
    };
    let (out, stats) = run(&[]);
    assert_eq!(out.len(), 2 + 10 + 2);
    assert_eq!(stats.windows_skipped, 5000 - 2 - 10);
    assert_eq!(out[12].t_us, 5_001_000);
    let (sliced, _) = run(&[1, 100, events.len() / 2, events.len() / 2 + 1]);
    assert_eq!(sliced, out);
}

#[test]
fn random_garbage_never_panics() {
    let mut rng = Pcg64::seed_from_u64(5);
    for drop in [false, true] {
        let config = PerceptionConfig {
            drop_invalid_events: drop,
            ..Default::default()
        };
        let mut p = Perception::new(&ThinLens::default(), &config).unwrap();
        let mut out = Vec::new();
        for _ in 0..200 {
            let mut b = EventBuffer::new();
            for _ in 0..rng.random_range(0..50) {
                b.push(blurnav_core::Event {
                    t_us: rng.random_range(-5_000i64..5_000)
                        * if rng.random_bool(0.01) {
                            i64::MAX / 8000
                        } else {
                            1
                        },
                    x: rng.random_range(0..700),
                    y: rng.random_range(0..520),
                    on: rng.random(),
                });
            }
            let _ = p.push(b.as_slice(), &mut out);
            let _ = p.process_window(b.as_slice(), -100, 100);
        }
        for c in &out {
            assert!(c.velocity_body_mps.iter().all(|v| v.is_finite()));
        }
    }
}
