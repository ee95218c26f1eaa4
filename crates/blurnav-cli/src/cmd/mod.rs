//! One module per subcommand: each has `Args` (clap) and `run`.
pub mod config;
pub mod convert;
pub mod demo;
pub mod eval;
pub mod events;
pub mod info;
pub mod perceive;
pub mod render;
pub mod sharpness;
pub mod sweep;

/// The configuration for `eval` and `sweep`: `--config FILE` (or the
/// defaults), then `--resolution WxH` on the same sensor.
fn experiment_config(
    config: Option<&std::path::Path>,
    resolution: Option<&str>,
) -> anyhow::Result<blurnav_eval::BlurnavConfig> {
    use anyhow::Context;
    let mut config = match config {
        Some(path) => blurnav_eval::BlurnavConfig::load(path)?,
        None => blurnav_eval::BlurnavConfig::default(),
    };
    if let Some(r) = resolution {
        let (w, h) = blurnav_experiments::parse_resolution(r)?;
        config = blurnav_experiments::with_resolution(&config, w, h);
        config.validate().context("--resolution")?;
    }
    Ok(config)
}
