//! The streaming perception object a robot runs: events in, a command out
//! whenever a window closes.

use std::time::{Duration, Instant};

use blurnav_core::{EventSlice, Image, ThinLens};

use crate::frame::check_slice;
use crate::{
    Command, EventFrame, FocusError, PerceptionConfig, PolicyState, SharpnessMap, SharpnessScratch,
    WindowGrid, command_from_obstacle_mask, obstacle_mask_into, sharpness_into,
};

/// Counters of what the stream has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PerceptionStats {
    /// Windows closed (commands produced).
    pub windows: u64,
    /// Events added to event frames.
    pub events: u64,
    /// Events dropped for coming out of time order, or with a timestamp
    /// within 2·ΔT of the ends of the i64 range (`drop_invalid_events`).
    pub dropped_out_of_order: u64,
    /// Events dropped for lying off the sensor (`drop_invalid_events`).
    pub dropped_out_of_range: u64,
    /// Events dropped by [`Perception::process_window`] for lying outside
    /// its window (`drop_invalid_events`).
    pub dropped_outside_window: u64,
    /// Empty windows skipped without a command (`max_quiet_windows`).
    pub windows_skipped: u64,
}

/// Details of one step beside its [`Command`], for replay tools.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Wall-clock time of sharpness + threshold + policy for this window
    /// (accumulation happens as events arrive and is not included).
    pub compute_time: Duration,
    /// The threshold applied to the sharpness map (measure's units).
    pub threshold: f32,
    /// Fraction of sharpness samples marked obstacle.
    pub obstacle_fraction: f32,
}

/// The perception step, configured once: event frame over `window_us`,
/// focus measure, threshold, free-space policy. All buffers are allocated
/// in [`new`](Self::new); a step allocates nothing.
///
/// Streaming ([`push`](Self::push)): windows are `[k·ΔT, (k+1)·ΔT)`
/// aligned to the first event's time rounded down to a multiple of ΔT =
/// `window_us`; a window closes when an event at or after its end arrives
/// (or [`advance_to`](Self::advance_to) passes it), emitting one command
/// stamped with the window end. Windows without events close too (an empty
/// frame: nothing in view moved), up to `max_quiet_windows` in a row; longer
/// quiet gaps are skipped and counted. The command stream depends only on the
/// events, never on how they are sliced.
#[derive(Debug, Clone)]
pub struct Perception {
    lens: ThinLens,
    config: PerceptionConfig,
    /// `frames[active]` accumulates; the other holds the last closed window.
    frames: [EventFrame; 2],
    active: usize,
    scratch: SharpnessScratch,
    sharpness: SharpnessMap,
    threshold_scratch: Vec<f32>,
    mask: Image<u8>,
    policy: PolicyState,
    goal_yaw_rad: f64,
    goal_pitch_rad: f64,
    window_start_us: Option<i64>,
    last_t_us: Option<i64>,
    /// The last closed frame was empty and its products are all-zero.
    products_empty: bool,
    /// Consecutive empty windows closed by the stream so far.
    quiet_run: u64,
    last_info: StepInfo,
    stats: PerceptionStats,
}

impl Perception {
    /// Validate `lens` (errors under `camera.`) and `config` (under
    /// `perception.`) and allocate every buffer.
    pub fn new(lens: &ThinLens, config: &PerceptionConfig) -> Result<Self, FocusError> {
        lens.validate().map_err(|e| e.within("camera"))?;
        config.validate().map_err(|e| e.within("perception"))?;
        let (w, h) = (lens.width_px as usize, lens.height_px as usize);
        let grid = WindowGrid::for_measure(&config.measure, w, h)?;
        Ok(Self {
            lens: lens.clone(),
            config: config.clone(),
            frames: [EventFrame::new(w, h)?, EventFrame::new(w, h)?],
            active: 0,
            scratch: SharpnessScratch::for_grid(&grid),
            sharpness: SharpnessMap::new(grid),
            threshold_scratch: Vec::with_capacity(grid.cols * grid.rows),
            mask: Image::new(grid.cols, grid.rows, 0),
            policy: PolicyState::with_capacity(grid.cols),
            goal_yaw_rad: 0.0,
            goal_pitch_rad: 0.0,
            window_start_us: None,
            last_t_us: None,
            products_empty: false,
            quiet_run: 0,
            last_info: StepInfo {
                compute_time: Duration::ZERO,
                threshold: f32::INFINITY,
                obstacle_fraction: 0.0,
            },
            stats: PerceptionStats::default(),
        })
    }

    /// Goal direction relative to the optical axis, rad (+yaw = left,
    /// +pitch = up); used from the next window on. Non-finite values are
    /// taken as 0 (straight ahead).
    pub fn set_goal_bearing(&mut self, yaw_rad: f64, pitch_rad: f64) {
        self.goal_yaw_rad = if yaw_rad.is_finite() { yaw_rad } else { 0.0 };
        self.goal_pitch_rad = if pitch_rad.is_finite() {
            pitch_rad
        } else {
            0.0
        };
    }

    /// The configuration in use.
    pub fn config(&self) -> &PerceptionConfig {
        &self.config
    }

    /// The lens in use.
    pub fn lens(&self) -> &ThinLens {
        &self.lens
    }

    /// Event frame of the last closed window.
    pub fn event_frame(&self) -> &EventFrame {
        &self.frames[1 - self.active]
    }

    /// Sharpness map of the last closed window.
    pub fn sharpness(&self) -> &SharpnessMap {
        &self.sharpness
    }

    /// Obstacle mask of the last closed window (1 = near obstacle), on the
    /// sharpness grid.
    pub fn obstacle_mask(&self) -> &Image<u8> {
        &self.mask
    }

    /// Policy state (column occupancy, free regions) of the last step.
    pub fn policy_state(&self) -> &PolicyState {
        &self.policy
    }

    /// Details of the last step.
    pub fn last_step(&self) -> StepInfo {
        self.last_info
    }

    /// Counters.
    pub fn stats(&self) -> PerceptionStats {
        self.stats
    }

    /// Start of the window being accumulated, µs (`None` before the first event).
    pub fn window_start_us(&self) -> Option<i64> {
        self.window_start_us
    }

    /// Forget the stream (window alignment, time order, partial window,
    /// previous target); keeps configuration, goal and buffers.
    pub fn reset(&mut self) {
        for f in &mut self.frames {
            f.clear();
        }
        self.window_start_us = None;
        self.last_t_us = None;
        self.products_empty = false;
        self.quiet_run = 0;
        self.policy.reset();
    }

    /// Feed the next events (time-ordered, continuing the stream) and
    /// append a command to `out` for every window that closes.
    ///
    /// Bad input: unless `drop_invalid_events`, an event older than its
    /// predecessor, off the sensor, or within 2·ΔT of the ends of the i64 range is an
    /// error and then *nothing* of this slice is consumed (the state is as
    /// before the call). With `drop_invalid_events` such events are skipped
    /// and counted in [`stats`](Self::stats).
    pub fn push(
        &mut self,
        events: EventSlice<'_>,
        out: &mut Vec<Command>,
    ) -> Result<(), FocusError> {
        self.push_with(events, |c, _| out.push(*c))
    }

    /// [`push`](Self::push) calling `on_command` with each command and its
    /// [`StepInfo`] instead of collecting them.
    pub fn push_with(
        &mut self,
        events: EventSlice<'_>,
        mut on_command: impl FnMut(&Command, &StepInfo),
    ) -> Result<(), FocusError> {
        check_slice(&events)?;
        let drop = self.config.drop_invalid_events;
        if !drop {
            self.check_stream(&events)?;
        }
        let (w, h) = (self.lens.width_px as usize, self.lens.height_px as usize);
        let window = self.config.window_us;
        let (t_min, t_max) = (i64::MIN + 2 * window, i64::MAX - 2 * window);
        for i in 0..events.len() {
            let (t, x, y) = (events.t_us[i], events.x[i], events.y[i]);
            if self.last_t_us.is_some_and(|last| t < last) || t > t_max || t < t_min {
                self.stats.dropped_out_of_order += 1;
                continue;
            }
            if usize::from(x) >= w || usize::from(y) >= h {
                self.stats.dropped_out_of_range += 1;
                continue;
            }
            self.last_t_us = Some(t);
            let start = *self
                .window_start_us
                .get_or_insert_with(|| t.div_euclid(window) * window);
            if t >= start + window {
                self.close_windows_until(t, &mut on_command);
            }
            self.frames[self.active].add(x, y);
            self.stats.events += 1;
        }
        Ok(())
    }

    /// Close every window whose end is `<= t_us` (a robot's clock tick when
    /// no events come); later events must have `t >= t_us`. Before the
    /// first event there is no window to close and this only records the time.
    pub fn advance_to(&mut self, t_us: i64, out: &mut Vec<Command>) {
        self.advance_to_with(t_us, |c, _| out.push(*c));
    }

    /// [`advance_to`](Self::advance_to) with a callback.
    pub fn advance_to_with(&mut self, t_us: i64, mut on_command: impl FnMut(&Command, &StepInfo)) {
        let w2 = 2 * self.config.window_us;
        let t_us = t_us.clamp(i64::MIN + w2, i64::MAX - w2);
        if self.last_t_us.is_none_or(|last| t_us > last) {
            self.last_t_us = Some(t_us);
        }
        if self.window_start_us.is_some() {
            self.close_windows_until(t_us, &mut on_command);
        }
    }

    /// Close the window being accumulated now (end of a recording), if any.
    pub fn flush(&mut self, out: &mut Vec<Command>) {
        self.flush_with(|c, _| out.push(*c));
    }

    /// [`flush`](Self::flush) with a callback.
    pub fn flush_with(&mut self, on_command: impl FnMut(&Command, &StepInfo)) {
        if let Some(start) = self.window_start_us {
            self.advance_to_with(start + self.config.window_us, on_command);
        }
    }

    /// The error `push` would return for `events`, if any.
    fn check_stream(&self, events: &EventSlice<'_>) -> Result<(), FocusError> {
        let (w, h) = (self.lens.width_px as usize, self.lens.height_px as usize);
        let t_min = i64::MIN + 2 * self.config.window_us;
        let t_max = i64::MAX - 2 * self.config.window_us;
        let mut last = self.last_t_us;
        for (index, ((&t, &x), &y)) in events.t_us.iter().zip(events.x).zip(events.y).enumerate() {
            if let Some(previous_t_us) = last.filter(|&l| t < l) {
                return Err(FocusError::OutOfOrder {
                    index,
                    t_us: t,
                    previous_t_us,
                });
            }
            if t > t_max || t < t_min {
                return Err(FocusError::TimestampOverflow { index, t_us: t });
            }
            if usize::from(x) >= w || usize::from(y) >= h {
                return Err(FocusError::OutOfRange {
                    index,
                    x,
                    y,
                    width_px: w,
                    height_px: h,
                });
            }
            last = Some(t);
        }
        Ok(())
    }

    /// Close windows while their end is `<= t_us`.
    fn close_windows_until(&mut self, t_us: i64, on_command: &mut impl FnMut(&Command, &StepInfo)) {
        let window = self.config.window_us;
        while let Some(start) = self.window_start_us {
            let end = start + window;
            if end > t_us {
                break;
            }
            if self.frames[self.active].is_empty()
                && self.quiet_run >= self.config.max_quiet_windows
            {
                // A long quiet gap: jump to the window holding `t_us`.
                let skip_to = t_us.div_euclid(window) * window;
                let skipped = (i128::from(skip_to) - i128::from(start)) / i128::from(window);
                self.stats.windows_skipped += u64::try_from(skipped).unwrap_or(u64::MAX);
                self.window_start_us = Some(skip_to);
                break;
            }
            let cmd = self.step(self.active, end);
            if self.frames[self.active].is_empty() {
                self.quiet_run += 1;
            } else {
                self.quiet_run = 0;
            }
            // The closed frame becomes the picture; the older one is reused.
            self.active = 1 - self.active;
            self.frames[self.active].clear();
            on_command(&cmd, &self.last_info);
            self.window_start_us = Some(end);
        }
    }

    /// Run sharpness → mask → policy on `frames[which]`.
    fn step(&mut self, which: usize, t_end_us: i64) -> Command {
        let started = Instant::now();
        let frame = &self.frames[which & 1];
        let events = frame.event_count();
        // An empty frame gives an all-zero map and mask: skip recomputing
        // them when the previous window was empty too (long quiet gaps).
        if !(frame.is_empty() && self.products_empty) {
            // The grid matches the frame by construction, so this cannot fail.
            if sharpness_into(
                frame,
                &self.config.measure,
                &mut self.scratch,
                &mut self.sharpness,
            )
            .is_err()
            {
                self.sharpness.values.data.fill(0.0);
            }
            self.last_info.threshold = obstacle_mask_into(
                &self.sharpness,
                &self.config.threshold,
                self.config.min_sharpness,
                &mut self.threshold_scratch,
                &mut self.mask,
            );
            let n = self.mask.data.len().max(1);
            let obstacles = self.mask.data.iter().filter(|&&m| m != 0).count();
            self.last_info.obstacle_fraction = obstacles as f32 / n as f32;
            self.products_empty = frame.is_empty();
        }
        let mut cmd = command_from_obstacle_mask(
            &self.mask,
            self.goal_yaw_rad,
            self.goal_pitch_rad,
            &self.lens,
            &self.config,
            &mut self.policy,
        );
        cmd.t_us = t_end_us;
        cmd.events_in_window = events;
        self.last_info.compute_time = started.elapsed();
        self.stats.windows += 1;
        cmd
    }

    /// One window directly (the closed loop's call): the events of
    /// `[t_start_us, t_end_us)`, time-ordered and on the sensor, give the
    /// command stamped `t_end_us`. Independent of the streaming state
    /// (alignment, partial window), but it shares the policy's hysteresis
    /// and updates the picture accessors. Unless `drop_invalid_events`, a
    /// bad event is an error (nothing changes); else it is dropped and counted.
    pub fn process_window(
        &mut self,
        events: EventSlice<'_>,
        t_start_us: i64,
        t_end_us: i64,
    ) -> Result<Command, FocusError> {
        self.process_window_with_info(events, t_start_us, t_end_us)
            .map(|(c, _)| c)
    }

    /// [`process_window`](Self::process_window) returning the step details too.
    pub fn process_window_with_info(
        &mut self,
        events: EventSlice<'_>,
        t_start_us: i64,
        t_end_us: i64,
    ) -> Result<(Command, StepInfo), FocusError> {
        if t_end_us <= t_start_us {
            return Err(FocusError::EmptyWindow {
                t_start_us,
                t_end_us,
            });
        }
        check_slice(&events)?;
        let (w, h) = (self.lens.width_px as usize, self.lens.height_px as usize);
        let drop = self.config.drop_invalid_events;
        let mut last: Option<i64> = None;
        if !drop {
            for (index, ((&t, &x), &y)) in
                events.t_us.iter().zip(events.x).zip(events.y).enumerate()
            {
                if let Some(previous_t_us) = last.filter(|&l| t < l) {
                    return Err(FocusError::OutOfOrder {
                        index,
                        t_us: t,
                        previous_t_us,
                    });
                }
                if t < t_start_us || t >= t_end_us {
                    return Err(FocusError::OutsideWindow {
                        index,
                        t_us: t,
                        t_start_us,
                        t_end_us,
                    });
                }
                if usize::from(x) >= w || usize::from(y) >= h {
                    return Err(FocusError::OutOfRange {
                        index,
                        x,
                        y,
                        width_px: w,
                        height_px: h,
                    });
                }
                last = Some(t);
            }
            last = None;
        }
        // The streaming partial window (if any) sits in the active frame:
        // use the other one, which then is the picture of the last window.
        let which = 1 - self.active;
        self.frames[which].clear();
        for ((&t, &x), &y) in events.t_us.iter().zip(events.x).zip(events.y) {
            if last.is_some_and(|l| t < l) {
                self.stats.dropped_out_of_order += 1;
                continue;
            }
            if t < t_start_us || t >= t_end_us {
                self.stats.dropped_outside_window += 1;
                continue;
            }
            if !self.frames[which].add(x, y) {
                self.stats.dropped_out_of_range += 1;
                continue;
            }
            last = Some(t);
            self.stats.events += 1;
        }
        let cmd = self.step(which, t_end_us);
        Ok((cmd, self.last_info))
    }
}
