//! Running the trial set: every method on every trial, in parallel, with
//! results in trial order.

use std::time::Instant;

use blurnav_eval::{
    BlurnavConfig, EvalError, Method, Outcome, TrialResult, map_source, percentile_sorted,
    run_trial_with,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::ExperimentError;
use crate::trialset::{Density, TrialCase};

/// One trial × method: the reproducible figures first, then wall-clock
/// timing (which varies run to run and is kept out of comparisons).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Trial index in the set.
    pub trial: usize,
    /// Forest index.
    pub forest: usize,
    /// Start/goal pair index within the forest.
    pub pair: usize,
    /// Density level.
    pub density: Density,
    /// Method flown.
    pub method: Method,
    /// Reached the goal without a collision within the time limit.
    pub success: bool,
    /// `reached-goal`, `collided` or `timed-out`.
    pub outcome: String,
    /// `trunk`, `wall`, `floor`, `ceiling`, or empty when no collision.
    pub collision_kind: String,
    /// Distance flown, metres.
    pub path_length_m: f64,
    /// Straight-line start–goal distance, metres.
    pub straight_line_m: f64,
    /// Simulated flight time, seconds.
    pub time_s: f64,
    /// Control steps.
    pub steps: usize,
    /// Mean events (pixels, for frame-based methods) processed per step.
    pub events_per_step_mean: f64,
    /// Steps whose command was "blocked".
    pub blocked_steps: usize,
    /// Median perception time per step, µs (timing).
    pub perception_us_median: f64,
    /// 99th percentile (nearest rank) perception time, µs (timing).
    pub perception_us_p99: f64,
    /// Wall-clock seconds rendering (timing).
    pub render_s: f64,
    /// Wall-clock seconds emulating the sensor (timing).
    pub emulate_s: f64,
    /// Wall-clock seconds in perception (timing).
    pub perceive_s: f64,
    /// Wall-clock seconds flying the control periods (timing).
    pub control_s: f64,
}

/// The CSV columns that hold wall-clock timing (not reproducible).
pub const TIMING_COLUMNS: [&str; 6] = [
    "perception_us_median",
    "perception_us_p99",
    "render_s",
    "emulate_s",
    "perceive_s",
    "control_s",
];

impl TrialRow {
    /// The row of `result` flown on `case`.
    pub fn new(case: &TrialCase, result: &TrialResult) -> Self {
        let sorted = result.sorted_perception_us();
        let (render_s, emulate_s, perceive_s, control_s) = result.stage_seconds();
        let (outcome, collision_kind) = match &result.outcome {
            Outcome::ReachedGoal => ("reached-goal", String::new()),
            Outcome::Collided(c) => ("collided", c.kind.clone()),
            Outcome::TimedOut => ("timed-out", String::new()),
        };
        Self {
            trial: case.index,
            forest: case.forest,
            pair: case.pair,
            density: case.density,
            method: result.method,
            success: result.success,
            outcome: outcome.to_owned(),
            collision_kind,
            path_length_m: result.path_length_m,
            straight_line_m: result.straight_line_m,
            time_s: result.time_s,
            steps: result.steps,
            events_per_step_mean: result.mean_events_per_step(),
            blocked_steps: result.records.iter().filter(|r| r.command.blocked).count(),
            perception_us_median: percentile_sorted(&sorted, 0.5),
            perception_us_p99: percentile_sorted(&sorted, 0.99),
            render_s,
            emulate_s,
            perceive_s,
            control_s,
        }
    }
}

/// One job's row, sorted perception times, and (for the first trial) the full result.
type JobOutput = (TrialRow, Vec<f64>, Option<TrialResult>);

/// A method that could not fly in this build or set-up, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NotRun {
    /// The method.
    pub method: Method,
    /// Why (e.g. "no model").
    pub reason: String,
}

/// Everything one benchmark run produced.
#[derive(Debug, Clone)]
pub struct BenchmarkRun {
    /// One row per trial × method that ran, ordered by density, trial,
    /// then method (the order of `methods`).
    pub rows: Vec<TrialRow>,
    /// Per-step perception times of each row, µs, sorted (parallel to `rows`).
    pub perception_us: Vec<Vec<f64>>,
    /// Methods that did not run.
    pub not_run: Vec<NotRun>,
    /// The full results (all steps) of the first trial of the first
    /// density, one per method that ran, for the trajectory figure.
    pub first_trial: Vec<TrialResult>,
    /// Wall-clock time of the whole run, seconds.
    pub wall_s: f64,
}

/// Which of `methods` can run here: a method whose map source is
/// unavailable (feature off, no model) is listed with the reason instead.
pub fn available_methods(config: &BlurnavConfig, methods: &[Method]) -> (Vec<Method>, Vec<NotRun>) {
    let mut ok = Vec::new();
    let mut not_run = Vec::new();
    for &m in methods {
        match map_source(config, m, 0) {
            Ok(_) => ok.push(m),
            Err(EvalError::MethodUnavailable { reason, .. }) => {
                let reason = if reason.starts_with("no model") {
                    "no model".to_owned()
                } else {
                    reason
                };
                not_run.push(NotRun { method: m, reason });
            }
            // Any other error is a real set-up problem: let the trial report it.
            Err(_) => ok.push(m),
        }
    }
    (ok, not_run)
}

/// Fly every method in `methods` on every case, in parallel on the
/// current rayon pool. Each (case, method) job builds its own map source
/// seeded from the case, so results do not depend on the thread count or
/// order; they are collected in job order. `progress` is called once per
/// finished job (from any thread).
pub fn run_benchmark(
    config: &BlurnavConfig,
    cases: &[TrialCase],
    methods: &[Method],
    progress: &(dyn Fn() + Sync),
) -> Result<BenchmarkRun, ExperimentError> {
    config.validate()?;
    let started = Instant::now();
    let (methods, not_run) = available_methods(config, methods);
    let jobs: Vec<(usize, Method)> = (0..cases.len())
        .flat_map(|c| methods.iter().map(move |&m| (c, m)))
        .collect();
    let first_case = cases.first().map(|c| (c.index, c.density));
    let results: Vec<Result<JobOutput, ExperimentError>> = jobs
        .par_iter()
        .map(|&(c, method)| {
            let case = &cases[c];
            let wrap = |source| ExperimentError::Trial {
                trial: case.index,
                density: case.density.to_string(),
                method: method.to_string(),
                source: Box::new(source),
            };
            let mut source = map_source(config, method, case.spec.seed).map_err(wrap)?;
            let result = run_trial_with(config, source.as_mut(), &case.spec, &mut |_| Ok(()))
                .map_err(wrap)?;
            let row = TrialRow::new(case, &result);
            let times = result.sorted_perception_us();
            let keep = (first_case == Some((case.index, case.density))).then_some(result);
            progress();
            Ok((row, times, keep))
        })
        .collect();
    let mut run = BenchmarkRun {
        rows: Vec::with_capacity(results.len()),
        perception_us: Vec::with_capacity(results.len()),
        not_run,
        first_trial: Vec::new(),
        wall_s: 0.0,
    };
    for r in results {
        let (row, times, keep) = r?;
        run.rows.push(row);
        run.perception_us.push(times);
        run.first_trial.extend(keep);
    }
    run.wall_s = started.elapsed().as_secs_f64();
    Ok(run)
}
