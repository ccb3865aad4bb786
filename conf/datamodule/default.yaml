# The training windows (ignav.data.datamodule.TrajectoryDataModule) over the stores of ${data.dir}.
_target_: ignav.data.datamodule.TrajectoryDataModule
dir: ${data.dir}
context_length: 8          # window length T (the model's T follows it)
batch_size: 16
num_workers: 0             # features are in memory: worker processes only add overhead
path_types: [straight, curved]
difficulties: [easy, medium, hard]
source: features           # features (cached) | images (encoded on the fly: end to end, benchmarks)
# With source=images: hold each split's frames and goals in memory resized to this size (null: read
# full-size frames from the store per batch). End-to-end runs set it to ${encoder.image_size}.
image_size: null
seed: ${seed}
# Random training windows per trajectory per epoch: 1 (the paper's scheme: one random-start window
# each), an integer n, or proportional (ceil(steps / T) each: long trajectories - DAgger rounds,
# stuck episodes - are seen in proportion to their length). Val/test always use every window.
windows_per_trajectory: 1
# Per-step geodesic distance to the goal in the batches (the targets of a goal-distance head;
# ignav.train turns it on when model.distance_weight > 0), computed from the scenes, cached here.
goal_distance: false
distance_cache_dir: ${paths.root_dir}/cache/goal_distance
# With a goal input (model.inputs=[goal_pose], [goal_pose_in_view] or [goal_bearing_in_view]): std
# (deg) of a Gaussian error on the goal's bearing, one fixed draw per frame, as from an imperfect goal
# locator (0: exact; rollouts: eval.bearing_noise_deg).
bearing_noise_deg: 0.0
# With model.inputs=[goal_in_view] (or [goal_overlap]): a probe directory (python -m
# ignav.analysis.in_view_probe, --input for goal_overlap) whose MLP on the cached features gives each
# frame's bit instead of the simulator (null: the simulator's); rollouts: eval.in_view_probe.
in_view_probe: null
