//! The onnx-depth plumbing, end to end, with the tiny models in testdata/
//! (see testdata/README.md): resizing, normalisation, both layouts, both
//! output conventions, both thresholds.
#![cfg(feature = "onnx")]

use std::path::PathBuf;

use blurnav_baselines::{
    BaselineError, OnnxDepth, OnnxDepthConfig, OutputKind, TensorLayout, ThresholdMode,
};
use blurnav_core::{Image, ThinLens};

fn model(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("testdata")
        .join(name)
}

/// The default camera cropped to 64×48 (same pixels, same near band).
fn lens() -> ThinLens {
    ThinLens {
        width_px: 64,
        height_px: 48,
        sensor_width_m: 64.0 * 56.25e-6,
        ..ThinLens::default()
    }
}

/// Luminance ramp: dark (near, for these models) on the left.
fn luminance_at(x: f64) -> f64 {
    0.1 + 0.8 * x / 63.0
}

fn ramp() -> Image<f32> {
    let mut img = Image::new(64, 48, 0.0f32);
    for y in 0..48 {
        for (x, v) in img.row_mut(y).iter_mut().enumerate() {
            *v = luminance_at(x as f64) as f32;
        }
    }
    img
}

/// Plain values in: no sRGB curve, zero mean, unit std.
fn plain(name: &str) -> OnnxDepthConfig {
    OnnxDepthConfig {
        model_path: model(name),
        input_width_px: 32,
        input_height_px: 24,
        srgb_encode: false,
        mean: [0.0; 3],
        std: [1.0; 3],
        ..OnnxDepthConfig::default()
    }
}

fn obstacle_columns(mask: &Image<u8>) -> Vec<usize> {
    (0..mask.width)
        .filter(|&x| (0..mask.height).all(|y| *mask.at(x, y) == 1))
        .collect()
}

#[test]
fn nchw_inverse_depth_top_fraction_and_near_band() {
    let config = OnnxDepthConfig {
        top_fraction: 0.25,
        ..plain("tiny_inverse_luminance_nchw.onnx")
    };
    let mut onnx = OnnxDepth::new(&config, &lens()).unwrap();
    let mut mask = Image::default();
    let n = onnx.compute(&ramp(), &mut mask).unwrap();
    assert_eq!((mask.width, mask.height), (64, 48));
    // The model's output, resized back to 64×48, is 1/(L + 0.1).
    for x in 2..62 {
        let want = 1.0 / (luminance_at(x as f64) + 0.1);
        let got = f64::from(*onnx.inverse_depth().at(x, 20));
        assert!((got - want).abs() / want < 0.03, "x={x}: {got} vs {want}");
    }
    // The nearest quarter: the 16 leftmost columns.
    assert!(n.abs_diff(16 * 48) <= 48, "{n} obstacle pixels");
    let cols = obstacle_columns(&mask);
    assert!(
        cols.len() >= 15 && cols.iter().enumerate().all(|(i, &c)| i == c),
        "{cols:?}"
    );
    assert!((17..64).all(|x| (0..48).all(|y| *mask.at(x, y) == 0)));

    // Metric: calibrate the scale so that the near limit falls between
    // columns 15 and 16.
    let near_limit_m = 1.5 + lens().depth_of_field_m(1.0) / 2.0;
    let scale = (luminance_at(15.5) + 0.1) / near_limit_m;
    let config = OnnxDepthConfig {
        threshold: ThresholdMode::NearBand,
        output_scale: scale as f32,
        ..config
    };
    let mut onnx = OnnxDepth::new(&config, &lens()).unwrap();
    let n = onnx.compute(&ramp(), &mut mask).unwrap();
    assert_eq!(obstacle_columns(&mask), (0..16).collect::<Vec<_>>());
    assert_eq!(n, 16 * 48);
    assert!((f64::from(onnx.threshold()) - 1.0 / near_limit_m).abs() < 1e-6);
}

#[test]
fn nhwc_metric_depth() {
    // depth = 4·(mean of the 3 channels = exposure·L) + 0.5 m; put the near limit between columns
    // 15 and 16 through the exposure.
    let near_limit_m = 1.5 + lens().depth_of_field_m(1.0) / 2.0;
    let exposure = (near_limit_m - 0.5) / 4.0 / luminance_at(15.5);
    let config = OnnxDepthConfig {
        layout: TensorLayout::Nhwc,
        input_channels: 3,
        exposure: exposure as f32,
        output_kind: OutputKind::Depth,
        threshold: ThresholdMode::NearBand,
        ..plain("tiny_depth_nhwc.onnx")
    };
    let mut onnx = OnnxDepth::new(&config, &lens()).unwrap();
    let mut mask = Image::default();
    let n = onnx.compute(&ramp(), &mut mask).unwrap();
    assert_eq!(obstacle_columns(&mask), (0..16).collect::<Vec<_>>());
    assert_eq!(n, 16 * 48);
    let want = 1.0 / (4.0 * exposure * luminance_at(40.0) + 0.5);
    let got = f64::from(*onnx.inverse_depth().at(40, 10));
    assert!((got - want).abs() / want < 0.01, "{got} vs {want}");
    // Buffers are reused: a second step gives the same mask.
    let before = mask.clone();
    onnx.compute(&ramp(), &mut mask).unwrap();
    assert_eq!(before, mask);
}

#[test]
fn errors_name_the_problem() {
    let missing = OnnxDepthConfig::default();
    match OnnxDepth::new(&missing, &lens()) {
        Err(BaselineError::Config(e)) => assert_eq!(e.field, "model_path"),
        other => panic!("{other:?}"),
    }
    let absent = OnnxDepthConfig {
        model_path: model("no_such_model.onnx"),
        ..plain("x")
    };
    let err = OnnxDepth::new(&absent, &lens()).unwrap_err();
    assert!(err.to_string().contains("no_such_model.onnx"), "{err}");
    let not_onnx = OnnxDepthConfig {
        model_path: model("README.md"),
        ..plain("x")
    };
    assert!(matches!(
        OnnxDepth::new(&not_onnx, &lens()),
        Err(BaselineError::Model { .. })
    ));
    let bad_channels = OnnxDepthConfig {
        input_channels: 2,
        ..plain("tiny_depth_nhwc.onnx")
    };
    assert!(matches!(
        OnnxDepth::new(&bad_channels, &lens()),
        Err(BaselineError::Config(_))
    ));

    let mut onnx = OnnxDepth::new(&plain("tiny_inverse_luminance_nchw.onnx"), &lens()).unwrap();
    let err = onnx
        .compute(&Image::new(32, 24, 0.5), &mut Image::default())
        .unwrap_err();
    assert!(matches!(err, BaselineError::SizeMismatch { .. }), "{err}");

    let parsed: OnnxDepthConfig =
        toml::from_str("model_path = \"m.onnx\"\nlayout = \"nhwc\"\nthreshold = \"near-band\"")
            .unwrap();
    assert_eq!(parsed.layout, TensorLayout::Nhwc);
    assert_eq!(parsed.threshold, ThresholdMode::NearBand);
    assert!(toml::from_str::<OnnxDepthConfig>("modle_path = \"m.onnx\"").is_err());
}
