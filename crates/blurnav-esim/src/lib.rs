//! blurnav-esim: Event-camera emulator: v2e/ESIM-grade pixel model with noise.
