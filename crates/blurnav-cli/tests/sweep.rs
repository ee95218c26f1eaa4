//! `blurnav sweep` end to end: a small aperture sweep at 160×120 writes the
//! Fig. 2 grid, both plots and a CSV whose physics is right: the f/1.6
//! lens separates the near trunk from the far background better than f/22.

use std::process::Command;

#[test]
fn small_aperture_sweep_writes_figures_and_defocus_separates_near_from_far() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("short.toml");
    std::fs::write(&config, "[trial]\ntime_limit_s = 3.0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args([
            "sweep", "--quiet", "--param", "aperture", "--values", "1.6,22",
        ])
        .args(["--trials", "1", "--resolution", "160x120", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in [
        "grid.png",
        "sr.png",
        "sharpness_ratio.png",
        "sweep.csv",
        "sweep.json",
    ] {
        assert!(dir.path().join(name).is_file(), "{name} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("sweep.json")).unwrap())
            .unwrap();
    assert_eq!(json["param"], "aperture");
    let points = json["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    let ratio = |i: usize| {
        points[i]["sharpness_ratio"]
            .as_f64()
            .unwrap_or(f64::INFINITY)
    };
    assert!(
        ratio(0) > ratio(1),
        "f/1.6 must favour the near trunk more than f/22: {points:?}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args(["sweep", "--param", "iso", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("iso"));
}
