//! blurnav-baselines: baseline obstacle maps (ground-truth depth, optical flow, learned depth).
