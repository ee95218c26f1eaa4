//! `blurnav demo`: fly one closed-loop defocus trial through the default
//! forest, show progress, print the summary, write pictures.

use std::path::PathBuf;

use anyhow::Context;
use blurnav_eval::{BlurnavConfig, DemoProgress, Outcome, run_demo};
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
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress bar (for scripts and tests).
    #[arg(long)]
    pub quiet: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => BlurnavConfig::load(path)?,
        None => BlurnavConfig::default(),
    };
    if let Some(seed) = args.seed {
        config.trial.seed = seed;
    }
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
    let summary = run_demo(&config, &args.out, &mut progress)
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
        "blurnav demo: {} ({how})",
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
