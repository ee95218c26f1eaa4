//! blurnav-focus: Perception: event frames, sharpness maps, free space, velocity commands.
