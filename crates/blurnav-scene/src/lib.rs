//! blurnav-scene: Forest scenes: seeded generator, geometry, materials, scene files, collision queries.
