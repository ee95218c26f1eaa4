//! `blurnav demo`: fly one closed-loop defocus trial through the default
//! forest (or replay one trial of the benchmark with any method), show
//! progress, print the summary, write pictures.

use std::path::PathBuf;

use anyhow::Context;
use blurnav_eval::{DemoProgress, Method, Outcome, TrialSpec, run_demo_trial};
use blurnav_experiments::{Density, TrialSetConfig, trial_set};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Configuration file (TOML); missing fields take their defaults
    /// (`blurnav config --print-defaults` shows them all).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Output folder for summary.json, trajectory.png and frames/.
    #[arg(long, value_name = "DIR", default_value = "out/demo")]
    pub out: PathBuf,
    /// Override `trial.seed` (the forest and the sensor noise).
    #[arg(long, conflicts_with = "trial")]
    pub seed: Option<u64>,
    /// Replay trial N of `blurnav eval`'s trial set (the index in its
    /// results.csv) instead of the demo trial: the same forest, start, goal
    /// and sensor seed, so the same flight.
    #[arg(long, value_name = "N")]
    pub trial: Option<usize>,
    /// With `--trial`: the trial set's seed, as `blurnav eval --seed`.
    #[arg(long, value_name = "SEED", requires = "trial", default_value_t = TrialSetConfig::default().seed)]
    pub set_seed: u64,
    /// With `--trial`: the density level, as `blurnav eval --density`.
    #[arg(long, requires = "trial", default_value = "medium")]
    pub density: String,
    /// Method to fly (default defocus), as in `blurnav eval --methods`.
    #[arg(long, default_value = "defocus")]
    pub method: String,
    /// A picture every N steps (default: about 24 over the flight).
    #[arg(long, value_name = "N")]
    pub frames_every: Option<usize>,
    /// Camera resolution WxH on the same sensor (default: the config's).
    #[arg(long, value_name = "WxH")]
    pub resolution: Option<String>,
    /// No progress bar (for scripts and tests).
    #[arg(long)]
    pub quiet: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut config = super::experiment_config(args.config.as_deref(), args.resolution.as_deref())?;
    if let Some(seed) = args.seed {
        config.trial.seed = seed;
    }
    let method: Method = args.method.trim().parse()?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(1)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps  {msg}",
        )
        .context("progress bar template")?,
    );
    let mut progress = |p: DemoProgress| match p {
        DemoProgress::Setup => bar.set_message("generating the forest"),
        DemoProgress::Step {
            step,
            expected_steps,
            time_s,
            distance_to_goal_m,
        } => {
            bar.set_length(expected_steps.max(step) as u64);
            bar.set_position(step as u64);
            bar.set_message(format!(
                "t = {time_s:.2} s, {distance_to_goal_m:.1} m to go"
            ));
        }
        DemoProgress::Writing => bar.set_message("writing pictures"),
    };
    progress(DemoProgress::Setup);
    // The benchmark's trial when one is named (its set is fixed by the
    // seed, forest count and density: the default set of `blurnav eval`).
    let spec = match args.trial {
        Some(index) => {
            // (The set is built up to the trial: keep that bounded.)
            anyhow::ensure!(index < 10_000, "--trial {index}: at most 9999");
            let density: Density = args.density.trim().parse()?;
            let set = TrialSetConfig {
                trials: TrialSetConfig::default().trials.max(index + 1),
                seed: args.set_seed,
                ..TrialSetConfig::default()
            };
            let case = trial_set(&config, &set, density)?
                .into_iter()
                .nth(index)
                .with_context(|| format!("--trial {index}: no such trial"))?;
            case.spec
        }
        None => TrialSpec::from_config(&config)?,
    };
    let summary = run_demo_trial(
        &config,
        &spec,
        method,
        args.frames_every,
        &args.out,
        &mut progress,
    )
    .with_context(|| format!("demo into {}", args.out.display()))?;
    bar.finish_and_clear();

    let r = &summary.result;
    let t = &summary.timing;
    let how = match &r.outcome {
        Outcome::ReachedGoal => "reached the goal".to_owned(),
        Outcome::TimedOut => format!("timed out after {:.1} s", r.time_s),
        Outcome::Collided(c) => format!(
            "collided with {} at ({:.2}, {:.2}, {:.2}) m, t = {:.2} s",
            match c.trunk_index {
                Some(i) => format!("trunk {i}"),
                None => c.kind.clone(),
            },
            c.position_m[0],
            c.position_m[1],
            c.position_m[2],
            c.time_s
        ),
    };
    println!(
        "blurnav demo ({}): {} ({how})",
        r.method,
        if r.success { "SUCCESS" } else { "FAILURE" }
    );
    println!(
        "  path length      {:.2} m (straight line {:.2} m, {:+.1} %)",
        r.path_length_m,
        r.straight_line_m,
        100.0 * (r.path_length_m / r.straight_line_m - 1.0)
    );
    println!("  flight time      {:.2} s in {} steps", r.time_s, r.steps);
    println!(
        "  perception/step  median {:.1} µs, p99 {:.1} µs",
        t.perception_us_median, t.perception_us_p99
    );
    println!(
        "  events/step      mean {:.0}, median {:.0}",
        r.events_per_step_mean, r.events_per_step_median
    );
    println!(
        "  wall time        {:.1} s (render {:.1} s, emulate {:.1} s, perceive {:.2} s, fly {:.2} s)",
        t.wall_s, t.render_s, t.emulate_s, t.perceive_s, t.control_s
    );
    println!(
        "  wrote            {}",
        args.out.join("summary.json").display()
    );
    Ok(())
}
