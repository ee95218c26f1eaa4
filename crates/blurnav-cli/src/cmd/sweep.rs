//! `blurnav sweep`: vary one design parameter; writes the Fig. 2 grid
//! (rendered | events | sharpness per value at the same pose), SR and the
//! foreground/background sharpness ratio vs the value, and a CSV/JSON.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use blurnav_experiments::{SweepParam, TrialSetConfig, run_sweep, sweep_plots};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// aperture (N), focus (Z_f m), focal-length (f mm, Z_f scaled),
    /// window (ΔT µs) or speed (m/s).
    #[arg(long)]
    pub param: String,
    /// Values, comma-separated (default: a range around the paper's).
    #[arg(long, value_delimiter = ',')]
    pub values: Vec<f64>,
    /// Defocus trials per value (medium density) for the success rate.
    #[arg(long, default_value_t = 4)]
    pub trials: usize,
    /// Camera resolution WxH on the same sensor (default: the config's).
    #[arg(long, value_name = "WxH")]
    pub resolution: Option<String>,
    /// Configuration file (TOML); missing fields take their defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let config = super::experiment_config(args.config.as_deref(), args.resolution.as_deref())?;
    let param: SweepParam = args.param.parse()?;
    let values = if args.values.is_empty() {
        param.default_values()
    } else {
        args.values.clone()
    };
    let set = TrialSetConfig {
        trials: args.trials,
        ..TrialSetConfig::default()
    };
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(values.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} values")
            .context("progress bar template")?,
    );
    let tick = || bar.inc(1);
    let result = run_sweep(&config, param, &values, &set, &tick)?;
    bar.finish_and_clear();

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let save = |name: &str, image: &blurnav_viz::RgbImage| -> anyhow::Result<()> {
        let path = args.out.join(name);
        blurnav_viz::save_png(&path, image).with_context(|| path.display().to_string())
    };
    save("grid.png", &result.grid)?;
    let (sr, ratio) = sweep_plots(&result)?;
    save("sr.png", &sr)?;
    save("sharpness_ratio.png", &ratio)?;
    let mut csv = String::from(
        "value,foreground_sharpness,background_sharpness,sharpness_ratio,events_per_window,success_rate_pct,trials\n",
    );
    for p in &result.points {
        let _ = writeln!(
            csv,
            "{},{:.6},{:.6},{},{:.1},{:.1},{}",
            p.value,
            p.foreground_sharpness,
            p.background_sharpness,
            p.sharpness_ratio
                .map_or(String::new(), |r| format!("{r:.4}")),
            p.events_per_window,
            p.success_rate_pct,
            p.trials
        );
    }
    let path = args.out.join("sweep.csv");
    std::fs::write(&path, &csv).with_context(|| path.display().to_string())?;
    let json = serde_json::json!({ "param": param, "points": result.points });
    let path = args.out.join("sweep.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)
        .with_context(|| path.display().to_string())?;
    print!("{csv}");
    println!("wrote {}", args.out.display());
    Ok(())
}
