//! The pixel model against analytic cases and invariants.

// Helpers outside #[test] fns: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use blurnav_core::{Event, EventBuffer, EventLabel, Image};
use blurnav_esim::synthetic::translating_texture;
use blurnav_esim::{EsimConfig, EsimError, EventSimulator};

fn no_mismatch() -> EsimConfig {
    EsimConfig {
        threshold_sigma: 0.0,
        ..EsimConfig::default()
    }
}

/// Luminance whose `ln(I + ε)` is exactly `l`.
fn lum_for_log(l: f64, eps: f64) -> f32 {
    (l.exp() - eps) as f32
}

fn per_pixel(events: &EventBuffer, width: usize, height: usize) -> Vec<Vec<(Event, EventLabel)>> {
    let mut v = vec![Vec::new(); width * height];
    for i in 0..events.len() {
        let e = events.get(i);
        v[e.y as usize * width + e.x as usize].push((e, events.label(i)));
    }
    v
}

#[test]
fn single_pixel_ramp_fires_at_the_analytic_times() {
    let cfg = no_mismatch();
    let eps = cfg.log_epsilon;
    let c = cfg.contrast_threshold_on;
    for (slope_per_us, label) in [(1.3e-3, "up"), (-0.77e-3, "down")] {
        let mut sim = EventSimulator::new(1, 1, &cfg, 1).unwrap();
        let l_start = -1.5f64;
        sim.reset(&Image::new(1, 1, lum_for_log(l_start, eps)), 0)
            .unwrap();
        let mut out = EventBuffer::new();
        // 20 frames 250 µs apart (crossings spread over many intervals,
        // several per interval).
        let dt = 250i64;
        for k in 1..=20 {
            let t = k * dt;
            let l = l_start + slope_per_us * t as f64;
            sim.advance(&Image::new(1, 1, lum_for_log(l, eps)), t, &mut out)
                .unwrap();
        }
        let total_dl = slope_per_us * 20.0 * dt as f64;
        let expected = (total_dl.abs() / c).floor() as usize;
        assert_eq!(out.len(), expected, "{label}: count");
        for (j, e) in out.iter().enumerate() {
            assert_eq!(e.on, slope_per_us > 0.0, "{label}: polarity");
            let t_exact = (j + 1) as f64 * c / slope_per_us.abs();
            assert!(
                (e.t_us as f64 - t_exact).abs() <= 1.0,
                "{label}: event {j} at {} µs, analytic {t_exact:.3} µs",
                e.t_us
            );
        }
        assert_eq!(out.labels, vec![EventLabel::Signal; out.len()]);
    }
}

#[test]
fn one_large_step_gives_floor_of_dl_over_c_events_spread_in_the_interval() {
    let cfg = no_mismatch();
    let eps = cfg.log_epsilon;
    let mut sim = EventSimulator::new(1, 1, &cfg, 1).unwrap();
    sim.reset(&Image::new(1, 1, lum_for_log(-2.0, eps)), 1_000)
        .unwrap();
    let mut out = EventBuffer::new();
    // ΔL = 1.1 over 1000 µs: 5 events at 1000 + k·0.2/1.1·1000 µs.
    sim.advance(&Image::new(1, 1, lum_for_log(-0.9, eps)), 2_000, &mut out)
        .unwrap();
    assert_eq!(out.len(), 5);
    for (k, e) in out.iter().enumerate() {
        let t = 1_000.0 + (k + 1) as f64 * 0.2 / 1.1 * 1_000.0;
        assert!((e.t_us as f64 - t).abs() <= 1.0, "{} vs {t}", e.t_us);
    }
    // The remaining 0.1 is kept: another +0.1 fires exactly one more event.
    sim.advance(&Image::new(1, 1, lum_for_log(-0.79, eps)), 3_000, &mut out)
        .unwrap();
    assert_eq!(out.len(), 6);
    assert!((sim.reference_level(0, 0).unwrap() - (-2.0 + 6.0 * 0.2) as f32).abs() < 1e-4);
}

#[test]
fn static_input_gives_no_events_in_either_mode() {
    let (w, h) = (64, 48);
    let mut frame = Image::default();
    translating_texture(w, h, 3.0, 1.0, 5, &mut frame);
    let mut sim = EventSimulator::new(w, h, &EsimConfig::default(), 9).unwrap();
    let mut out = EventBuffer::new();
    sim.reset(&frame, 0).unwrap();
    for k in 1..=20 {
        sim.advance(&frame, k * 1000, &mut out).unwrap();
    }
    for k in 0..5u64 {
        let t0 = 100_000 + k as i64 * 1000;
        sim.reset_random_phase(&frame, t0, k).unwrap();
        sim.advance(&frame, t0 + 1000, &mut out).unwrap();
    }
    assert!(out.is_empty(), "{} events from a static scene", out.len());
    assert_eq!(sim.events_fired_total(), 0);
}

/// ESIM's test: adding ±C (the pixel's own thresholds) per event to the
/// first log image reproduces the last log image within one threshold.
#[test]
fn reconstruction_invariant_with_mismatch() {
    let (w, h) = (96, 64);
    let cfg = EsimConfig::default(); // σ_C = 0.03
    let mut sim = EventSimulator::new(w, h, &cfg, 42).unwrap();
    let mut frame = Image::default();
    translating_texture(w, h, 0.0, 0.0, 3, &mut frame);
    let mut first = Image::default();
    sim.log_intensity(&frame, &mut first).unwrap();
    sim.reset(&frame, 0).unwrap();
    let mut out = EventBuffer::new();
    for k in 1..=60 {
        // Uneven speed, including reversals.
        let s = 0.7 * k as f64 + 4.0 * (k as f64 * 0.3).sin();
        translating_texture(w, h, s, 0.4 * s, 3, &mut frame);
        sim.advance(&frame, k * 700, &mut out).unwrap();
    }
    assert!(out.len() > 10_000, "only {} events", out.len());
    assert!(out.is_time_sorted());
    let mut last = Image::default();
    sim.log_intensity(&frame, &mut last).unwrap();
    let mut recon = first.data.clone();
    for e in out.iter() {
        let i = e.y as usize * w + e.x as usize;
        let (c_on, c_off) = sim.contrast_thresholds(e.x as usize, e.y as usize).unwrap();
        recon[i] += if e.on { c_on } else { -c_off };
    }
    let mut distinct = std::collections::BTreeSet::new();
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let (c_on, c_off) = sim.contrast_thresholds(x, y).unwrap();
            distinct.insert(c_on.to_bits());
            let d = last.data[i] - recon[i];
            assert!(
                d < c_on + 1e-4 && d > -c_off - 1e-4,
                "pixel ({x}, {y}): last − reconstruction = {d}, thresholds {c_on}/{c_off}"
            );
            // And the reconstruction is exactly the emulator's reference.
            assert!((sim.reference_level(x, y).unwrap() - recon[i]).abs() < 1e-3);
        }
    }
    assert!(distinct.len() > 1000, "thresholds are not mismatched");
}

#[test]
fn refractory_period_is_respected_and_delays_rather_than_drops_change() {
    let (w, h) = (48, 32);
    let refractory_us = 300;
    let mut cfg = EsimConfig {
        refractory_period_us: refractory_us,
        ..EsimConfig::default()
    };
    cfg.noise.shot_rate_hz = 50.0;
    cfg.noise.leak_rate_hz = 20.0;
    cfg.noise.hot_pixel_fraction = 0.02;
    let mut sim = EventSimulator::new(w, h, &cfg, 3).unwrap();
    let mut frame = Image::default();
    translating_texture(w, h, 0.0, 0.0, 8, &mut frame);
    sim.reset(&frame, 0).unwrap();
    let mut out = EventBuffer::new();
    for k in 1..=40 {
        translating_texture(w, h, 1.5 * k as f64, 0.0, 8, &mut frame);
        sim.advance(&frame, k * 1000, &mut out).unwrap();
    }
    let counts = sim.counts();
    assert!(counts.signal > 1000 && counts.hot > 100, "{counts:?}");
    assert!(counts.suppressed_noise > 0, "{counts:?}");
    for (i, evs) in per_pixel(&out, w, h).iter().enumerate() {
        for pair in evs.windows(2) {
            let gap = pair[1].0.t_us - pair[0].0.t_us;
            assert!(gap >= refractory_us, "pixel {i}: events {gap} µs apart");
        }
    }

    // The choice: a crossing inside the refractory period does not move the
    // reference, so the change fires as soon as the period ends.
    let cfg = EsimConfig {
        refractory_period_us: 200,
        ..no_mismatch()
    };
    let eps = cfg.log_epsilon;
    let mut sim = EventSimulator::new(1, 1, &cfg, 1).unwrap();
    sim.reset(&Image::new(1, 1, lum_for_log(-2.0, eps)), 0)
        .unwrap();
    let mut out = EventBuffer::new();
    // ΔL = 0.7 in 100 µs: crossings at 28.6, 57.1, 85.7 µs; with a 200 µs
    // refractory period they come out at 29, 229, 429 µs.
    sim.advance(&Image::new(1, 1, lum_for_log(-1.3, eps)), 100, &mut out)
        .unwrap();
    sim.advance(&Image::new(1, 1, lum_for_log(-1.3, eps)), 1_000, &mut out)
        .unwrap();
    let t: Vec<i64> = out.t_us.clone();
    assert_eq!(t, vec![29, 229, 429]);
    assert!((sim.reference_level(0, 0).unwrap() - (-1.4)).abs() < 1e-4);
}

#[test]
fn output_is_sorted_with_ties_in_pixel_order_and_labels_are_filled() {
    let (w, h) = (40, 30);
    let mut sim = EventSimulator::new(w, h, &EsimConfig::default(), 11).unwrap();
    let mut frame = Image::default();
    translating_texture(w, h, 0.0, 0.0, 2, &mut frame);
    sim.reset(&frame, 0).unwrap();
    // A caller's buffer that already holds an unlabelled event.
    let mut out = EventBuffer::new();
    out.push(Event {
        t_us: -5,
        x: 0,
        y: 0,
        on: true,
    });
    translating_texture(w, h, 6.0, 2.0, 2, &mut frame);
    sim.advance(&frame, 20, &mut out).unwrap(); // 20 µs: many ties
    assert!(out.len() > 500);
    assert_eq!(out.labels.len(), out.len());
    for i in 2..out.len() {
        let (a, b) = (out.get(i - 1), out.get(i));
        let ka = (a.t_us, a.y as usize * w + a.x as usize);
        let kb = (b.t_us, b.y as usize * w + b.x as usize);
        assert!(ka <= kb, "out of order at {i}: {ka:?} then {kb:?}");
        assert!(b.t_us > 0 && b.t_us <= 20);
    }
}

#[test]
fn bad_input_is_rejected_without_panicking() {
    let cfg = EsimConfig::default();
    let mut sim = EventSimulator::new(8, 4, &cfg, 0).unwrap();
    let good = Image::new(8, 4, 0.5f32);
    let mut out = EventBuffer::new();
    assert!(matches!(
        sim.advance(&good, 10, &mut out),
        Err(EsimError::NotReset)
    ));
    let err = sim.reset(&Image::new(4, 8, 0.5f32), 0).unwrap_err();
    assert!(err.to_string().contains("4×8"), "{err}");
    let broken = Image {
        width: 8,
        height: 4,
        data: vec![0.5f32; 31],
    };
    assert!(matches!(
        sim.reset(&broken, 0),
        Err(EsimError::FrameSize { len: 31, .. })
    ));
    sim.reset(&good, 100).unwrap();
    let err = sim.advance(&good, 100, &mut out).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("100")
            && matches!(
                err,
                EsimError::NonIncreasingTime {
                    previous_us: 100,
                    got_us: 100
                }
            ),
        "{msg}"
    );
    let err = sim.advance(&good, 50, &mut out).unwrap_err();
    assert!(err.to_string().contains("50") && err.to_string().contains("100"));
    let err = sim
        .advance(&good, 100 + (1i64 << 40), &mut out)
        .unwrap_err();
    assert!(matches!(err, EsimError::TimeStepTooLarge { .. }), "{err}");
    let mut nan = good.clone();
    nan.data[8 * 2 + 5] = f32::NAN;
    let err = sim.advance(&nan, 200, &mut out).unwrap_err();
    assert!(
        matches!(err, EsimError::NonFiniteLuminance { x: 5, y: 2, .. }),
        "{err}"
    );
    // Nothing changed: the next good frame still works from t = 100.
    sim.advance(&good, 200, &mut out).unwrap();
    assert!(out.is_empty());
    // Negative luminance counts as black rather than failing.
    sim.advance(&Image::new(8, 4, -1.0f32), 300, &mut out)
        .unwrap();
    assert!(out.iter().all(|e| !e.on) && !out.is_empty());

    assert!(EventSimulator::new(0, 4, &cfg, 0).is_err());
    assert!(EventSimulator::new(70_000, 1, &cfg, 0).is_err());
    let bad = EsimConfig {
        contrast_threshold_on: 0.0,
        ..cfg
    };
    match EventSimulator::new(8, 4, &bad, 0) {
        Err(EsimError::Config(e)) => assert_eq!(e.field, "esim.contrast_threshold_on"),
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn low_pass_follows_the_first_order_step_response() {
    // Step from L0 to L1 at t = 0; the filtered signal is
    // L(t) = L1 − ΔL·exp(−t/τ), so the k-th event fires at
    // t_k = −τ·ln(1 − k·C/ΔL). Luminance after the step is 0.5, so the
    // cut-off is f·(0.5 + d)/(1 + d).
    let mut cfg = no_mismatch();
    cfg.lowpass_cutoff_hz = 200.0;
    let eps = cfg.log_epsilon;
    let d = cfg.lowpass_dark_luminance;
    let i1 = 0.5f64;
    let l1 = (i1 + eps).ln();
    let l0 = l1 - 1.05;
    let fc = cfg.lowpass_cutoff_hz * (i1 + d) / (1.0 + d);
    let tau_us = 1e6 / (std::f64::consts::TAU * fc);
    let expected: Vec<f64> = (1..=5)
        .map(|k| -tau_us * (1.0 - k as f64 * 0.2 / 1.05).ln())
        .collect();
    for step_us in [5i64, 50] {
        let mut sim = EventSimulator::new(1, 1, &cfg, 1).unwrap();
        sim.reset(&Image::new(1, 1, lum_for_log(l0, eps)), 0)
            .unwrap();
        let mut out = EventBuffer::new();
        let frame = Image::new(1, 1, i1 as f32);
        let mut t = 0;
        while t < 20_000 {
            t += step_us;
            sim.advance(&frame, t, &mut out).unwrap();
        }
        assert_eq!(out.len(), 5, "step {step_us} µs");
        for (e, want) in out.iter().zip(&expected) {
            // Linear interpolation of a convex curve between samples errs
            // by at most ~step²/(8τ) in time; allow that plus 1 µs.
            let tol =
                1.0 + (step_us * step_us) as f64 / (8.0 * tau_us) * 2.0 + 0.02 * step_us as f64;
            assert!(
                (e.t_us as f64 - want).abs() <= tol,
                "step {step_us}: event at {} µs, analytic {want:.1} (tol {tol:.1})",
                e.t_us
            );
        }
    }
}

#[test]
fn adaptive_sampling_follows_a_curved_signal() {
    // L(t) = L0 + b·(t/T)²: the k-th event is at T·sqrt(k·C/b). One linear
    // step over T misplaces them; adaptive sampling (max 0.02 per step)
    // places them within a few µs.
    let cfg = no_mismatch();
    let eps = cfg.log_epsilon;
    let (l0, b, t_end) = (-2.0f64, 1.05f64, 10_000i64);
    let signal = |t_us: i64, f: &mut Image<f32>| -> Result<(), EsimError> {
        let x = t_us as f64 / t_end as f64;
        *f = Image::new(1, 1, lum_for_log(l0 + b * x * x, eps));
        Ok(())
    };
    let expected: Vec<f64> = (1..=5)
        .map(|k| t_end as f64 * (k as f64 * 0.2 / b).sqrt())
        .collect();
    let mut frame = Image::default();
    let run = |max_change: f32, frame: &mut Image<f32>| {
        let mut sim = EventSimulator::new(1, 1, &cfg, 1).unwrap();
        signal(0, frame).unwrap();
        sim.reset(frame, 0).unwrap();
        let mut out = EventBuffer::new();
        let renders = sim
            .advance_adaptive(t_end, max_change, 1, frame, signal, &mut out)
            .unwrap();
        (out, renders)
    };
    let (coarse, renders) = run(10.0, &mut frame);
    assert_eq!((coarse.len(), renders), (5, 1));
    let worst = |ev: &EventBuffer| {
        ev.iter()
            .zip(&expected)
            .map(|(e, want)| (e.t_us as f64 - want).abs())
            .fold(0.0, f64::max)
    };
    assert!(worst(&coarse) > 500.0, "coarse error {}", worst(&coarse));
    let (fine, renders) = run(0.02, &mut frame);
    assert_eq!(fine.len(), 5);
    assert!(renders > 50 && renders < 400, "{renders} samples");
    assert!(worst(&fine) < 15.0, "adaptive error {} µs", worst(&fine));
}
