//! Emulation on frames from the built-in renderer: the default forest,
//! flown straight at the default speed (1.5 m/s, 1 m up, heading +x from
//! near the default start), at a reduced resolution (256×192, same field of
//! view) to keep the test fast.

// Helpers outside test functions: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use blurnav_core::{CameraPose, DVec3, EventBuffer, Image, ThinLens};
use blurnav_esim::{EsimConfig, EventSimulator};
use blurnav_render::{Frame, RenderConfig, Renderer};
use blurnav_scene::{ForestParams, Scene};

const SPEED_MPS: f64 = 1.5;

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

fn tile_frame(events: &EventBuffer, w: usize, h: usize, tile: usize) -> Vec<f64> {
    let (tw, th) = (w / tile, h / tile);
    let mut f = vec![0.0; tw * th];
    for e in events.iter() {
        let (tx, ty) = (e.x as usize / tile, e.y as usize / tile);
        if tx < tw && ty < th {
            f[ty * tw + tx] += 1.0;
        }
    }
    f
}

/// The closed loop's cheap way to keep the sensor's state: sample only each
/// window's start and end, carrying the state across the gap between
/// windows with one coarse interval (its events discarded). Against
/// emulation at 1 kHz throughout: mean count per 1 ms window within 10 %,
/// Pearson r of the 8×8-tile event frames ≥ 0.8. The random-phase window
/// mode is measured too and printed (`--nocapture`): on rendered frames it
/// overcounts by about 2× (see the crate docs), so it is not asserted.
#[test]
fn carried_state_agrees_with_continuous_on_rendered_flight() {
    let lens = ThinLens {
        width_px: 256,
        height_px: 192,
        ..ThinLens::default()
    };
    let (w, h) = (256usize, 192usize);
    let scene = Scene::generate(&ForestParams::default(), 0).unwrap();
    let mut renderer = Renderer::new(&lens, &RenderConfig::default()).unwrap();
    // Frame k (1 kHz) at t = k ms, 1 m in from the default start, where
    // trunks fill the view.
    let start = DVec3::new(2.5, 5.0, 1.0);
    let mut render_at = |t_us: i64| {
        let pose = CameraPose::level(start + DVec3::X * (SPEED_MPS * t_us as f64 * 1e-6), 0.0);
        let mut f = Frame::new(w, h);
        renderer.render(&scene, &pose, &mut f).unwrap();
        f.luminance
    };
    let (gap_ms, n_windows) = (20i64, 6i64);
    let last_ms = gap_ms * n_windows;
    let frames: Vec<Image<f32>> = (0..=last_ms).map(|k| render_at(k * 1000)).collect();
    // The reference must be in its steady state: most of the image moves
    // well under 0.1 px/ms, so it first flies 0.3 m (200 ms, sampled every
    // 5 ms), then runs at 1 kHz.
    let cfg = EsimConfig::default();
    let mut cont = EventSimulator::new(w, h, &cfg, 1).unwrap();
    let mut scratch = EventBuffer::new();
    cont.reset(&render_at(-200_000), -200_000).unwrap();
    for t_us in (-195_000..=0).step_by(5000) {
        let f = if t_us == 0 {
            frames[0].clone()
        } else {
            render_at(t_us)
        };
        cont.advance(&f, t_us, &mut scratch).unwrap();
    }
    let steady = cont.clone();
    let windows: Vec<i64> = (0..n_windows).map(|i| i * gap_ms + gap_ms / 2).collect();

    // Reference: every frame; keep the events of each window (k, k + 1] ms.
    let mut reference = Vec::new();
    let mut ev = EventBuffer::new();
    for k in 1..=last_ms {
        ev.clear();
        cont.advance(&frames[k as usize], k * 1000, &mut ev)
            .unwrap();
        if windows.contains(&(k - 1)) {
            reference.push(ev.clone());
        }
    }
    let compare = |name: &str, got: &[EventBuffer]| {
        let n_ref: usize = reference.iter().map(EventBuffer::len).sum();
        let n_got: usize = got.iter().map(EventBuffer::len).sum();
        let r = reference
            .iter()
            .zip(got)
            .map(|(a, b)| pearson(&tile_frame(a, w, h, 8), &tile_frame(b, w, h, 8)))
            .sum::<f64>()
            / got.len() as f64;
        let (mr, mg) = (
            n_ref as f64 / got.len() as f64,
            n_got as f64 / got.len() as f64,
        );
        println!(
            "rendered flight, {name}: mean per 1 ms window {mg:.0} vs 1 kHz continuous {mr:.0} \
             ({:+.1} %), r(8×8 tiles) {r:.3}",
            100.0 * (mg / mr - 1.0)
        );
        (mr, mg, r)
    };

    // Carried state: the window's start and end only.
    let mut carried = steady.clone();
    let mut got = Vec::new();
    for &k in &windows {
        carried
            .advance(&frames[k as usize], k * 1000, &mut scratch)
            .unwrap();
        ev.clear();
        carried
            .advance(&frames[(k + 1) as usize], (k + 1) * 1000, &mut ev)
            .unwrap();
        got.push(ev.clone());
    }
    let (mr, mg, r) = compare(&format!("state carried over {gap_ms} ms gaps"), &got);

    // Random phase at every window, cold and with an 8 ms one-frame burn-in.
    for burn_in_ms in [0i64, 8] {
        let mut win = EventSimulator::new(w, h, &cfg, 1).unwrap();
        let mut got = Vec::new();
        for &k in &windows {
            let kb = k - burn_in_ms;
            win.reset_random_phase(&frames[kb as usize], kb * 1000, k as u64)
                .unwrap();
            if burn_in_ms > 0 {
                win.advance(&frames[k as usize], k * 1000, &mut scratch)
                    .unwrap();
            }
            ev.clear();
            win.advance(&frames[(k + 1) as usize], (k + 1) * 1000, &mut ev)
                .unwrap();
            got.push(ev.clone());
        }
        compare(&format!("random phase, burn-in {burn_in_ms} ms"), &got);
    }

    assert!(mr > 100.0, "too few events to compare: {mr}");
    assert!(
        (mg / mr - 1.0).abs() < 0.1,
        "carried {mg} vs continuous {mr}"
    );
    assert!(r >= 0.8, "tile correlation {r}");
}
