//! blurnav-eval: Closed-loop trials, methods, metrics, benchmark and reports.
