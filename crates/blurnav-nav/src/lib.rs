//! blurnav-nav: Quadrotor model, PID velocity tracking, collisions.
