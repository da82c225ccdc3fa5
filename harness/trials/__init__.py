"""Trials: a scenario, the closed loop of platform, plant, sensors and controller, its reward,
and the same loop as a Gymnasium environment."""
