//! A tiny exact pinhole renderer of textured planes, so the flow tests
//! (and the benchmark) have frames whose motion and depth are known
//! analytically. Textures are sums of a few sinusoids on the plane
//! (band-limited, so they do not alias at the chosen scales).
#![allow(dead_code)]

use blurnav_baselines::BodyMotion;
use blurnav_core::{CameraPose, DVec3, Image, ThinLens};

/// An infinite textured plane.
pub struct Plane {
    /// A point on the plane, world metres.
    pub origin_m: DVec3,
    /// Unit normal.
    pub normal: DVec3,
    /// Two in-plane unit axes for the texture coordinates.
    pub axes: [DVec3; 2],
    /// Texture wavelengths are multiplied by this (metres per unit).
    pub texture_scale_m: f64,
    /// Half-extent along `axes[0]` from `origin_m`, metres (∞: unbounded).
    pub half_width_m: f64,
}

impl Plane {
    /// A wall facing the camera at world `x = x0 − k·y` (k tilts it: with
    /// k > 0 the left side, world +y, is nearer).
    pub fn wall(x0_m: f64, k: f64, texture_scale_m: f64) -> Self {
        let normal = DVec3::new(1.0, k, 0.0).normalize();
        let along = DVec3::new(-k, 1.0, 0.0).normalize();
        Self {
            origin_m: DVec3::new(x0_m, 0.0, 0.0),
            normal,
            axes: [along, DVec3::Z],
            texture_scale_m,
            half_width_m: f64::INFINITY,
        }
    }

    /// A vertical board facing the camera at world `x = x0`, centred at
    /// world `y = y0`, `2·half_width_m` wide (a stand-in for a trunk).
    pub fn board(x0_m: f64, y0_m: f64, half_width_m: f64, texture_scale_m: f64) -> Self {
        Self {
            origin_m: DVec3::new(x0_m, y0_m, 0.0),
            normal: DVec3::X,
            axes: [DVec3::Y, DVec3::Z],
            texture_scale_m,
            half_width_m,
        }
    }
}

const WAVES: [(f64, f64, f64, f64); 6] = [
    (0.23, 0.3, 0.0, 0.10),
    (0.17, 1.9, 1.0, 0.08),
    (0.31, 2.6, 2.0, 0.10),
    (0.41, 0.9, 0.5, 0.05),
    (0.60, 4.0, 1.5, 0.06),
    (0.19, 3.3, 2.5, 0.05),
];

fn texture(a: f64, b: f64, scale: f64) -> f64 {
    let mut value = 0.5;
    for (lambda, theta, phase, amp) in WAVES {
        let k = std::f64::consts::TAU / (lambda * scale);
        value += amp * (k * (a * theta.cos() + b * theta.sin()) + phase).sin();
    }
    value
}

/// Luminance and z-depth (metres, +∞ where nothing is hit) seen from `pose`.
pub fn render(lens: &ThinLens, pose: &CameraPose, planes: &[Plane]) -> (Image<f32>, Image<f32>) {
    let (w, h) = (lens.width_px as usize, lens.height_px as usize);
    let mut lum = Image::new(w, h, 0.5f32);
    let mut depth = Image::new(w, h, f32::INFINITY);
    for y in 0..h {
        for x in 0..w {
            let [r, d, f] = lens.ray_direction(x as f64 + 0.5, y as f64 + 0.5);
            // forward component 1: the ray parameter is the z-depth.
            let dir = pose.camera_to_world_dir(DVec3::new(r, d, f));
            let mut best = f64::INFINITY;
            let mut value = 0.5;
            for p in planes {
                let denom = p.normal.dot(dir);
                if denom.abs() < 1e-12 {
                    continue;
                }
                let t = p.normal.dot(p.origin_m - pose.position_m) / denom;
                let hit = pose.position_m + dir * t - p.origin_m;
                let along = hit.dot(p.axes[0]);
                if t > 0.0 && t < best && along.abs() <= p.half_width_m {
                    best = t;
                    value = texture(along, hit.dot(p.axes[1]), p.texture_scale_m);
                }
            }
            *lum.at_mut(x, y) = value as f32;
            *depth.at_mut(x, y) = best as f32;
        }
    }
    (lum, depth)
}

/// Two frames `dt_s` apart, flying from `pose` with body `motion` (constant
/// rates, first-order position step along the body velocity).
pub fn two_frames(
    lens: &ThinLens,
    pose: &CameraPose,
    velocity_body_mps: DVec3,
    yaw_rate_radps: f64,
    dt_s: f64,
    planes: &[Plane],
) -> (Image<f32>, Image<f32>, CameraPose, Image<f32>) {
    let step = pose.body_to_world() * velocity_body_mps * dt_s;
    let next = CameraPose {
        position_m: pose.position_m + step,
        yaw_rad: pose.yaw_rad + yaw_rate_radps * dt_s,
        ..*pose
    };
    let (a, depth_a) = render(lens, pose, planes);
    let (b, _) = render(lens, &next, planes);
    (a, b, next, depth_a)
}

/// Convenience: the motion between two level poses.
pub fn motion(prev: &CameraPose, next: &CameraPose, dt_s: f64) -> BodyMotion {
    BodyMotion::from_poses(prev, next, dt_s).expect("valid poses")
}
