"""The task's shared names: actions, the begin-of-sequence token, episode categories and splits.

Dependency-free (plain Python only), so every room - the simulator, the models, the data pipeline,
evaluation, callbacks and the apps - imports these from here and none defines its own copy.
"""

from __future__ import annotations

# Discrete actions of the agent (the env's action space is Discrete(NUM_ACTIONS)).
STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2, 3
NUM_ACTIONS = 4
ACTION_NAMES = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT")

# The "previous action" paired with an episode's first observation: one id past the real actions,
# so a policy's action embedding has NUM_ACTIONS + 1 rows.
BOS = NUM_ACTIONS

# Episode categories: path type x difficulty. Stores and batches code them as indices into these
# tuples, and a category's group code is path_type * len(DIFFICULTIES) + difficulty (GROUPS order).
PATH_TYPES = ("straight", "curved")
DIFFICULTIES = ("easy", "medium", "hard")
GROUPS = tuple(f"{p}_{d}" for p in PATH_TYPES for d in DIFFICULTIES)

# Dataset splits; each split draws its scenes from its own seed range, so test scenes are unseen.
SPLITS = ("train", "val", "test")

# Optional per-step policy inputs (`model.inputs`), name -> width; ignav.sim.step_inputs computes
# them: `goal_pose` the goal in the agent's frame (privileged GPS + compass), `goal_pose_in_view` the
# same only while the goal is in view (what a perfect goal-locating encoder could give),
# `goal_bearing_in_view` of that only the bearing and the in-view bit, `goal_in_view` the bit alone,
# `collided` whether the previous action was a blocked move (a bump sensor); `goal_estimate` is a
# goal localiser's answer from the two images and `goal_tracked` a goal tracker's goal fed by its
# fixes (ignav.localize.inputs), never the simulator's pose.
STEP_INPUT_DIMS = {
    "goal_pose": 7,
    "goal_pose_in_view": 8,
    "goal_bearing_in_view": 3,
    "goal_in_view": 1,
    "goal_overlap": 1,
    "collided": 1,
    "goal_estimate": 5,
    "goal_tracked": 8,
}
STEP_INPUTS = tuple(STEP_INPUT_DIMS)
# The inputs a camera computes (a goal localiser and its tracker), never an env's sensor.
CAMERA_INPUTS = ("goal_estimate", "goal_tracked")

__all__ = [
    "ACTION_NAMES",
    "BOS",
    "CAMERA_INPUTS",
    "DIFFICULTIES",
    "GROUPS",
    "MOVE_FORWARD",
    "NUM_ACTIONS",
    "PATH_TYPES",
    "SPLITS",
    "STEP_INPUTS",
    "STEP_INPUT_DIMS",
    "STOP",
    "TURN_LEFT",
    "TURN_RIGHT",
]
