"""The simulated world: scene specs, the apartment generator, the pybullet world, episodes."""
