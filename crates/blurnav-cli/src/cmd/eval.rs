//! `blurnav eval`: the closed-loop benchmark (the paper's Table 1): every
//! method flies the same fixed trial set; writes results.csv, summary.md,
//! summary.json, trajectories.png and sr_by_density.png.

use std::path::PathBuf;

use anyhow::Context;
use blurnav_eval::Method;
use blurnav_experiments::{
    Density, RunDescription, SummaryReport, TrialSetConfig, results_csv, run_benchmark,
    sr_by_density_figure, trajectories_figure, trial_set,
};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Trials per density level.
    #[arg(long, default_value_t = 100)]
    pub trials: usize,
    /// Distinct seeded forests the trials cycle through.
    #[arg(long, default_value_t = 10)]
    pub forests: usize,
    /// Seed of the trial set (forests, start/goal pairs, sensor noise).
    #[arg(long, default_value_t = TrialSetConfig::default().seed)]
    pub seed: u64,
    /// Methods, comma-separated (default: all, in report order).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "gt-depth,defocus,events-pinhole,flow,onnx-depth"
    )]
    pub methods: Vec<String>,
    /// Trunk density levels, comma-separated: sparse, medium, dense.
    #[arg(long, value_delimiter = ',', default_value = "medium")]
    pub density: Vec<String>,
    /// Camera resolution WxH on the same sensor (default: the config's).
    #[arg(long, value_name = "WxH")]
    pub resolution: Option<String>,
    /// Configuration file (TOML); missing fields take their defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// ONNX depth model for the `onnx-depth` method (sets
    /// `onnx_depth.model_path`; needs a build with `--features onnx`).
    #[arg(long, value_name = "FILE")]
    pub onnx_model: Option<PathBuf>,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut config = super::experiment_config(args.config.as_deref(), args.resolution.as_deref())?;
    if let Some(model) = &args.onnx_model {
        config.onnx_depth.model_path = model.clone();
        config.validate().context("--onnx-model")?;
    }
    let methods: Vec<Method> = args
        .methods
        .iter()
        .map(|m| m.trim().parse::<Method>())
        .collect::<Result<_, _>>()?;
    let densities: Vec<Density> = args
        .density
        .iter()
        .map(|d| d.trim().parse::<Density>())
        .collect::<Result<_, _>>()?;
    let set = TrialSetConfig {
        trials: args.trials,
        forests: args.forests,
        seed: args.seed,
        ..TrialSetConfig::default()
    };
    let mut cases = Vec::new();
    for &d in &densities {
        cases.extend(trial_set(&config, &set, d)?);
    }
    let jobs = cases.len() * methods.len();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(jobs as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} trials × methods  eta {eta}",
        )
        .context("progress bar template")?,
    );
    let tick = || bar.inc(1);
    let run = run_benchmark(&config, &cases, &methods, &tick)?;
    bar.finish_and_clear();

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let write = |name: &str, text: &str| -> anyhow::Result<()> {
        let path = args.out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    let description = RunDescription::new(&config, &set, &densities, rayon::current_num_threads());
    let report = SummaryReport::new(&run, description);
    write("results.csv", &results_csv(&run.rows))?;
    write("summary.md", &report.to_markdown())?;
    write("summary.json", &report.to_json()?)?;
    if let Some(first) = cases.first() {
        let path = args.out.join("trajectories.png");
        let image = trajectories_figure(&first.spec, config.trial.goal_radius_m, &run)?;
        blurnav_viz::save_png(&path, &image).with_context(|| path.display().to_string())?;
    }
    let path = args.out.join("sr_by_density.png");
    blurnav_viz::save_png(&path, &sr_by_density_figure(&report)?)
        .with_context(|| path.display().to_string())?;

    print!("{}", report.to_markdown());
    let [r, e, p, c] = report.stage_shares_pct;
    println!(
        "\nwall time {:.1} s on {} thread(s); stage shares: render {r:.1} %, emulate {e:.1} %, perceive {p:.1} %, control {c:.1} %",
        report.wall_s,
        rayon::current_num_threads()
    );
    println!("wrote {}", args.out.display());
    Ok(())
}
