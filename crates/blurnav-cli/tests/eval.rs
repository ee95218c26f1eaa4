//! `blurnav eval` end to end at 160×120 on the same sensor: it writes all
//! its outputs, they parse, and results.csv is identical (timing columns
//! aside) on 1 and 2 threads.

use std::path::Path;
use std::process::{Command, Output};

/// Short trials: goals are the trial set's, but a 6 s limit keeps CI quick
/// (a timeout is a legitimate outcome here; the test checks plumbing).
const SMALL: &str = "[trial]\ntime_limit_s = 6.0\n";

fn eval(config: &Path, out: &Path, threads: &str, methods: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args([
            "eval",
            "--quiet",
            "--trials",
            "2",
            "--resolution",
            "160x120",
        ])
        .args(["--methods", methods, "--config"])
        .arg(config)
        .arg("--out")
        .arg(out)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("the blurnav binary runs")
}

/// results.csv without the timing columns.
fn reproducible_csv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).expect("results.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !blurnav_experiments::TIMING_COLUMNS.contains(&header[i]))
        .collect();
    assert_eq!(keep.len() + 6, header.len(), "{header:?}");
    std::iter::once(header.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        .chain(lines.map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "{l}");
            keep.iter().map(|&i| cells[i].to_owned()).collect()
        }))
        .collect()
}

#[test]
fn small_evaluation_writes_parseable_outputs_identical_on_1_and_2_threads() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("small.toml");
    std::fs::write(&config, SMALL).unwrap();
    let methods = "gt-depth,defocus,events-pinhole,flow,onnx-depth";
    let (a, b) = (dir.path().join("one"), dir.path().join("two"));
    let out = eval(&config, &a, "1", methods);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("stage shares: render"), "{stdout}");
    let out = eval(&config, &b, "2", methods);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    for name in [
        "results.csv",
        "summary.md",
        "summary.json",
        "trajectories.png",
        "sr_by_density.png",
    ] {
        assert!(a.join(name).is_file(), "{name} missing");
    }
    let csv = reproducible_csv(&a.join("results.csv"));
    // 2 trials × 4 built-in methods (onnx-depth has no model).
    assert_eq!(csv.len(), 1 + 8, "{csv:?}");
    assert_eq!(csv, reproducible_csv(&b.join("results.csv")));

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    let methods = summary["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 4);
    for m in methods {
        let sr = m["success_rate_pct"].as_f64().unwrap();
        assert!((0.0..=100.0).contains(&sr));
        assert_eq!(m["trials"].as_u64(), Some(2));
    }
    assert_eq!(summary["not_run"][0]["method"], "onnx-depth");
    assert_eq!(summary["not_run"][0]["reason"], "no model");
    let shares: f64 = summary["stage_shares_pct"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!((shares - 100.0).abs() < 1e-6, "{shares}");
    let md = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(
        md.contains("paper, for reference") && md.contains("not run: no model"),
        "{md}"
    );
    for png in ["trajectories.png", "sr_by_density.png"] {
        let bytes = std::fs::read(a.join(png)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
    }
}

#[test]
fn bad_arguments_are_rejected_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_blurnav"))
            .arg("eval")
            .args(args)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap()
    };
    let out = run(&["--methods", "defocus,magic"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("magic"));
    let out = run(&["--density", "thick"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("thick"));
    let out = run(&["--resolution", "160by120"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("160by120"));
}

/// `blurnav demo --trial N --method M` replays trial N of the benchmark:
/// the same flight as the row of results.csv, with pictures.
#[test]
fn demo_replays_a_benchmark_trial() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("small.toml");
    std::fs::write(&config, SMALL).unwrap();
    let bench = dir.path().join("bench");
    let out = eval(&config, &bench, "2", "events-pinhole");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(bench.join("results.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let row: Vec<&str> = csv
        .lines()
        .find(|l| l.starts_with("1,"))
        .expect("trial 1 in results.csv")
        .split(',')
        .collect();
    let replay = dir.path().join("replay");
    let out = Command::new(env!("CARGO_BIN_EXE_blurnav"))
        .args([
            "demo",
            "--quiet",
            "--trial",
            "1",
            "--method",
            "events-pinhole",
        ])
        .args(["--resolution", "160x120", "--frames-every", "5", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&replay)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("(events-pinhole)"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(replay.join("summary.json")).unwrap())
            .unwrap();
    let r = &summary["result"];
    assert_eq!(r["method"], "events-pinhole");
    assert_eq!(
        format!("{:.6}", r["path_length_m"].as_f64().unwrap()),
        row[col("path_length_m")]
    );
    let steps = r["steps"].as_u64().unwrap();
    assert_eq!(steps.to_string(), row[col("steps")]);
    assert_eq!(
        r["success"].as_bool().unwrap().to_string(),
        row[col("success")]
    );
    // A picture every 5 steps, and the last.
    let frames = std::fs::read_dir(replay.join("frames")).unwrap().count() as u64;
    assert!(
        frames >= steps / 5 && frames <= steps / 5 + 2,
        "{frames} for {steps} steps"
    );
    // An unknown method or an absurd trial index is an error naming it.
    for (args, value) in [
        (["--trial", "1", "--method", "magic"], "magic"),
        (["--trial", "123456", "--method", "flow"], "123456"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_blurnav"))
            .args(["demo", "--quiet"])
            .args(args)
            .arg("--out")
            .arg(&replay)
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(value),
            "{value}"
        );
    }
}
