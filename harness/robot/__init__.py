"""The robot and its platform: the Exudyn plant of the NAO legs (model, geometry, initial
pose, state, stepper, figure), the URDF and NAO tables, the platform component and its
motion profiles."""
