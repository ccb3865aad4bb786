# GridHouse embedded simulator settings shared by collect, training callbacks and evaluate.
# Another simulator: `_target_: <its env class>` (absent: ignav.sim.env.GridHouseEnv), an env of
# the protocol in docs/ENV_PROTOCOL.md; it gets the settings below that its constructor takes.
width: 128
height: 128
hfov_deg: 90.0
camera_height: 1.25
agent_radius: 0.1
forward_step: 0.25
turn_deg: 30
success_distance: 1.0
step_limits: {easy: 100, medium: 350, hard: 350}
