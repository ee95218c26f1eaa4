//! End-to-end tests of `blurnav render`.
#![allow(clippy::unwrap_used)] // tests: a panic is the failure report

use std::process::Command;

fn blurnav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_blurnav"))
}

/// Parse a little-endian f32 `.npy` file: (shape, data).
fn read_npy(path: &std::path::Path) -> ((usize, usize), Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0, "header padded to 64 bytes");
    let header = std::str::from_utf8(&bytes[10..10 + hlen]).unwrap();
    assert!(
        header.contains("'descr': '<f4'") && header.ends_with('\n'),
        "{header}"
    );
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let dims: Vec<usize> = shape
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let data: Vec<f32> = bytes[10 + hlen..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(data.len(), dims[0] * dims[1]);
    ((dims[0], dims[1]), data)
}

#[test]
fn render_writes_pictures_arrays_and_a_reloadable_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let status = blurnav()
        .args([
            "render",
            "--width",
            "80",
            "--height",
            "60",
            "--mode",
            "fast",
            "--aperture",
            "1.6",
        ])
        .args(["--pose", "1.5,5,1.2,0.1,-0.05,0", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    for f in ["luminance.png", "depth.png", "coc_px.png", "scene.toml"] {
        assert!(out.join(f).metadata().unwrap().len() > 0, "{f}");
    }
    let ((h, w), depth) = read_npy(&out.join("depth_m.npy"));
    assert_eq!((h, w), (60, 80));
    assert!(depth.iter().all(|z| z.is_finite() && *z > 0.0));
    let (_, coc) = read_npy(&out.join("coc_px.npy"));
    let (_, lum) = read_npy(&out.join("luminance.npy"));
    assert!(coc.iter().all(|c| *c >= 0.0) && lum.iter().all(|l| *l > 0.0));

    // The scene file written is loadable and renders the same frame in exact mode's depth.
    let out2 = dir.path().join("r2");
    let status = blurnav()
        .args([
            "render",
            "--width",
            "40",
            "--height",
            "30",
            "--mode",
            "exact",
            "--samples",
            "4",
        ])
        .args(["--pose", "1.5,5,1.2,0.1,-0.05,0", "--scene"])
        .arg(out.join("scene.toml"))
        .arg("--out")
        .arg(&out2)
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(read_npy(&out2.join("luminance.npy")).0, (30, 40));
}

#[test]
fn render_bad_input_fails_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let o = blurnav()
            .arg("render")
            .args(args)
            .arg("--out")
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?} should fail");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(run(&["--aperture", "0", "--width", "8", "--height", "8"]).contains("f_number"));
    assert!(run(&["--pose", "1,2,3"]).contains("6 comma-separated"));
    assert!(run(&["--mode", "blurry"]).contains("--mode"));
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "wall_material = \"x\"\n").unwrap();
    let msg = run(&["--scene", bad.to_str().unwrap()]);
    assert!(msg.contains("bad.toml"), "{msg}");
    // Inside a trunk: find one in the default forest via its scene file.
    let ok = dir.path().join("ok");
    assert!(
        blurnav()
            .args(["render", "--width", "8", "--height", "8", "--out"])
            .arg(&ok)
            .status()
            .unwrap()
            .success()
    );
    let text = std::fs::read_to_string(ok.join("scene.toml")).unwrap();
    let trunk = text.split("[[trunks]]").nth(1).unwrap();
    let xy = trunk
        .split("center_xy_m = [")
        .nth(1)
        .unwrap()
        .split(']')
        .next()
        .unwrap()
        .to_owned();
    let msg = run(&["--pose", &format!("{xy},1.0,0,0,0")]);
    assert!(msg.contains("inside") && msg.contains("Trunk"), "{msg}");
}
