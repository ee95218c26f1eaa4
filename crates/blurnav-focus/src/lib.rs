//! # blurnav-focus
//!
//! The perception step of defocus-driven navigation: events in, a velocity
//! command out. A fast lens (f/1.6) focused at Z_f blurs everything far
//! away; blurred regions have weak spatial gradients and fire few events,
//! so the local variance of a 1 ms event frame (per-pixel |p| counts) in
//! 32×32 windows is high only on sharp, *near* obstacles. An adaptive
//! threshold (Otsu by default, with an absolute floor so that pure noise
//! never counts) marks them; the policy reasons per image column, fills the
//! event-free hole the focus of expansion leaves inside a trunk's outline,
//! picks a free region wide enough for the robot at Z_f and nearest the goal
//! bearing, and commands a constant forward speed with a lateral velocity
//! towards it. No depth is ever computed: the optics do the work.
//!
//! Pieces: [`EventFrame`] and [`accumulate_event_frame`]; focus measures
//! ([`FocusMeasure`], [`local_variance_into`], [`sharpness_into`]) on a
//! [`WindowGrid`] via integral images; thresholds ([`ThresholdRule`],
//! [`otsu_threshold`], [`obstacle_mask_into`]); the shared policy
//! [`command_from_obstacle_mask`] that every method of the benchmark uses;
//! and the streaming [`Perception`] object that ties them together with no
//! allocation per step. This crate depends on `blurnav-core` only, so a
//! robot can link it alone.
//!
//! ```
//! use blurnav_core::{Event, EventBuffer, ThinLens};
//! use blurnav_focus::{Perception, PerceptionConfig};
//!
//! let lens = ThinLens::default(); // 640×480, f/1.6, Z_f = 1.5 m
//! let mut perception = Perception::new(&lens, &PerceptionConfig::default())?;
//! perception.set_goal_bearing(0.0, 0.0); // goal straight ahead
//!
//! // 1 ms of events: a sharp near trunk fires densely in columns 280..360.
//! let mut events = EventBuffer::new();
//! for y in 0..480u16 {
//!     for x in (280..360u16).step_by(3) {
//!         events.push(Event { t_us: i64::from(y), x, y, on: y % 2 == 0 });
//!     }
//! }
//! let cmd = perception.process_window(events.as_slice(), 0, 1000)?;
//! assert!(!cmd.blocked);
//! assert!(cmd.target_yaw_rad.abs() > 0.15, "steers around the trunk: {cmd:?}");
//! assert_eq!(cmd.velocity_body_mps[0], 1.5); // constant forward speed
//! assert_eq!(cmd.events_in_window, events.len());
//! # Ok::<(), blurnav_focus::FocusError>(())
//! ```

mod config;
mod error;
mod frame;
mod measure;
mod perception;
mod policy;
mod threshold;

pub use config::{FocusMeasure, PerceptionConfig, ThresholdRule};
pub use error::FocusError;
pub use frame::{EventFrame, accumulate_event_frame};
pub use measure::{
    SharpnessMap, SharpnessScratch, WindowGrid, local_variance_into, local_variance_naive,
    sharpness_into,
};
pub use perception::{Perception, PerceptionStats, StepInfo};
pub use policy::{
    Command, FreeRegion, PolicyState, bearing_to_px, column_to_yaw_rad, command_from_obstacle_mask,
};
pub use threshold::{
    mean_std_threshold, obstacle_mask_into, otsu_threshold, percentile_threshold, threshold_value,
};
