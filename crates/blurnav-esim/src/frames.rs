//! External frames: a directory of PNG files plus timestamps.
