//! `blurnav demo` end to end at a reduced resolution: it writes its files,
//! the summary is byte-identical (timing aside) on 1 and 2 threads, and a
//! bad config is rejected naming the field.

use std::path::Path;
use std::process::{Command, Output};

/// 160×120 on the same sensor, the focus window scaled with it, a short
/// flight through the default forest's first metres.
const SMALL: &str = r#"
[camera]
width_px = 160
height_px = 120

[perception.measure]
kind = "local_variance"
window_px = 8
stride_px = 2

[trial]
seed = 5
goal_xy_m = [7.0, 5.0]
time_limit_s = 8.0
"#;

fn demo(config: &Path, out: &Path, threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args(["demo", "--quiet", "--config"])
        .arg(config)
        .arg("--out")
        .arg(out)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("the blurnav binary runs")
}

/// The summary without its `timing` section, as text.
fn reproducible_part(summary: &str) -> String {
    let mut v: serde_json::Value = serde_json::from_str(summary).expect("summary.json parses");
    let obj = v.as_object_mut().expect("summary is an object");
    assert!(
        obj.remove("timing").is_some(),
        "summary has a timing section"
    );
    serde_json::to_string_pretty(&v).expect("re-serialise")
}

#[test]
fn demo_writes_files_and_is_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("small.toml");
    std::fs::write(&config, SMALL).expect("write config");
    let (out1, out2) = (dir.path().join("t1"), dir.path().join("t2"));
    for (out, threads) in [(&out1, "1"), (&out2, "2")] {
        let o = demo(&config, out, threads);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{}\n{stdout}",
            String::from_utf8_lossy(&o.stderr)
        );
        for word in ["path length", "steps", "perception/step", "events/step"] {
            assert!(stdout.contains(word), "{word} missing from\n{stdout}");
        }
        assert!(out.join("trajectory.png").is_file());
        let frames = std::fs::read_dir(out.join("frames"))
            .expect("frames/")
            .count();
        assert!(frames >= 1, "no triptychs written");
    }
    let s1 = std::fs::read_to_string(out1.join("summary.json")).expect("summary 1");
    let s2 = std::fs::read_to_string(out2.join("summary.json")).expect("summary 2");
    // Byte for byte up to the timing section (the last one), and equal as
    // JSON without it.
    let cut = |s: &str| {
        s.find("\"timing\"")
            .map(|i| s[..i].to_owned())
            .expect("timing key")
    };
    assert_eq!(
        cut(&s1),
        cut(&s2),
        "summary.json differs between 1 and 2 threads"
    );
    assert_eq!(reproducible_part(&s1), reproducible_part(&s2));
    // Every parameter used is recorded.
    let v: serde_json::Value = serde_json::from_str(&s1).expect("parse");
    assert_eq!(v["config"]["camera"]["width_px"], 160);
    assert_eq!(v["config"]["trial"]["seed"], 5);
    assert!(v["result"]["steps"].as_u64().expect("steps") > 0);
    assert!(
        v["timing"]["perception_us_median"]
            .as_f64()
            .expect("median")
            > 0.0
    );
    // A different seed gives a different forest.
    let o = Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args(["demo", "--quiet", "--seed", "6", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(dir.path().join("t3"))
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s3 = std::fs::read_to_string(dir.path().join("t3/summary.json")).expect("summary 3");
    assert_ne!(reproducible_part(&s1), reproducible_part(&s3));
}

#[test]
fn demo_rejects_a_bad_config_naming_the_field() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (text, field) in [
        ("[camera]\nf_number = -1.0\n", "camera.f_number"),
        (
            "[camera]\nfocus_distance_m = 0.01\n",
            "camera.focus_distance_m",
        ),
        ("[camera]\nwidth_px = 0\n", "camera.width_px"),
        ("[trial]\nspeed = 3.0\n", "speed"),
    ] {
        let config = dir.path().join("bad.toml");
        std::fs::write(&config, text).expect("write");
        let o = demo(&config, &dir.path().join("never"), "1");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(field), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(
            !dir.path().join("never").exists(),
            "nothing written for a bad config"
        );
    }
}
