//! Fly the demo trial (defocus, default configuration unless a TOML file
//! is given) on several forest seeds and print one line per seed: a quick
//! check that the defaults are not tuned to one seed.
//!
//! `cargo run --release -p blurnav-eval --example demo_seeds -- 1 8 [config.toml]`
//! flies seeds 1..=8.

use blurnav_eval::{BlurnavConfig, Method, Outcome, TrialSpec, run_trial};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let first: u64 = args.first().map_or(Ok(1), |s| s.parse())?;
    let last: u64 = args.get(1).map_or(Ok(first + 4), |s| s.parse())?;
    let base = match args.get(2) {
        Some(path) => BlurnavConfig::load(path)?,
        None => BlurnavConfig::default(),
    };
    let mut successes = 0;
    for seed in first..=last {
        let mut config = base.clone();
        config.trial.seed = seed;
        let spec = TrialSpec::from_config(&config)?;
        let r = run_trial(&config, Method::Defocus, &spec, &mut |_| Ok(()))?;
        successes += usize::from(r.success);
        let how = match &r.outcome {
            Outcome::ReachedGoal => "goal".to_owned(),
            Outcome::TimedOut => "timeout".to_owned(),
            Outcome::Collided(c) => format!(
                "{}{} at ({:.2}, {:.2})",
                c.kind,
                c.trunk_index.map(|i| format!(" {i}")).unwrap_or_default(),
                c.position_m[0],
                c.position_m[1]
            ),
        };
        println!(
            "seed {seed:3}: {how:28} path {:6.2} m  t {:5.2} s  steps {:4}  trunks {:3}  blocked {}",
            r.path_length_m,
            r.time_s,
            r.steps,
            spec.scene.trunks.len(),
            r.records.iter().filter(|s| s.command.blocked).count()
        );
    }
    println!("{successes}/{} reached the goal", last - first + 1);
    Ok(())
}
