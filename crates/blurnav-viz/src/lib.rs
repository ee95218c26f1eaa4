//! blurnav-viz: Pictures and plots: colour maps, triptychs, trajectory plots, GIFs.
