//! `blurnav config`: the printed defaults are a valid, complete file, and
//! bad files are rejected naming the field, without a panic.

use std::path::Path;
use std::process::{Command, Output};

fn blurnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args(args)
        .output()
        .expect("the blurnav binary runs")
}

fn check(dir: &Path, name: &str, text: &str) -> Output {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write config");
    blurnav(&["config", "--check", path.to_str().expect("utf-8 path")])
}

#[test]
fn printed_defaults_pass_the_check() {
    let out = blurnav(&["config", "--print-defaults"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    for section in [
        "[camera]",
        "[scene]",
        "[render]",
        "[esim]",
        "[perception]",
        "[flight]",
        "[trial]",
        "[gt_depth.near_band]",
        "[flow]",
        "[flow.solver]",
        "[onnx_depth]",
    ] {
        assert!(text.contains(section), "{section} missing");
    }
    assert!(text.contains("f_number = 1.6"), "{text}");
    let dir = tempfile::tempdir().expect("tempdir");
    let out = check(dir.path(), "defaults.toml", &text);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("ok"));
}

#[test]
fn bad_files_are_rejected_naming_the_field() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, text, field) in [
        (
            "n_zero.toml",
            "[camera]\nf_number = 0.0\n",
            "camera.f_number",
        ),
        (
            "n_negative.toml",
            "[camera]\nf_number = -2.0\n",
            "camera.f_number",
        ),
        (
            "zf_below_f.toml",
            "[camera]\nfocus_distance_m = 0.035\n",
            "camera.focus_distance_m",
        ),
        (
            "zero_width.toml",
            "[camera]\nwidth_px = 0\n",
            "camera.width_px",
        ),
        (
            "zero_height.toml",
            "[camera]\nheight_px = 0\n",
            "camera.height_px",
        ),
        ("unknown.toml", "[camera]\naperture = 2.0\n", "aperture"),
        ("unknown_section.toml", "[lens]\nf_number = 2.0\n", "lens"),
        ("syntax.toml", "[camera\n", "camera"),
    ] {
        let out = check(dir.path(), name, text);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains(field), "{name}: {stderr}");
        assert!(
            stderr.contains(name),
            "{name}: the error should name the file: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    let out = blurnav(&["config", "--check", "/nonexistent/blurnav.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/blurnav.toml"));
}

/// The file `blurnav config --print-defaults` wrote before `[perception]`
/// was split into parts (flat keys `window_us`, `robot_radius_m`, …) loads
/// to exactly today's defaults, and passes the check.
#[test]
fn the_old_flat_defaults_load_as_the_defaults() {
    let old =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/defaults_flat_perception.toml");
    let text = std::fs::read_to_string(&old).expect("fixture");
    assert!(
        text.contains("\n[perception]\nwindow_us = 1000\n"),
        "{text}"
    );
    let loaded = blurnav_eval::BlurnavConfig::load(&old).expect("the old file loads");
    // The file was written when the emulator's default was the noise-free
    // sensor and the clearance margin 0.05 m, and it spells both out, so
    // those keep the file's values; everything else is today's defaults.
    let mut expected = blurnav_eval::BlurnavConfig {
        esim: blurnav_esim::EsimConfig::default(),
        ..blurnav_eval::BlurnavConfig::default()
    };
    expected.perception.policy.clearance_margin_m = 0.05;
    assert_eq!(loaded, expected);
    let out = blurnav(&["config", "--check", old.to_str().expect("utf-8 path")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
