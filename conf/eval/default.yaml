# Evaluation settings shared by training-time callbacks and ignav.evaluate (one name per setting).
sampling:
  k: 2              # top-k sampling of the policy's action logits (k=1: greedy)
  temperature: 1.0
stop: sample        # when the policy may STOP: sample (the paper: STOP is one more top-k token) |
                    # argmax (STOP only when it is the arg-max; otherwise top-k among the moves) |
                    # prob (STOP once the policy's STOP probability >= stop_prob; otherwise top-k
                    # among the moves) |
                    # head (STOP once the goal-distance head reads < stop_head.tau for stop_head.n
                    # consecutive steps; otherwise top-k among the moves; needs model.distance_weight > 0)
                    # | oracle (privileged, rollouts only: STOP exactly when a STOP would succeed,
                    # the simulator says; otherwise top-k among the moves: what a perfect stop buys) |
                    # oracle_view (the same, but only in the default stop_region: within 0.75 m and
                    # heading within 30 degrees of the goal's, where the view shows the goal image)
                    # | oracle_seen (like oracle, but only once the goal image's content has been in
                    # view this episode: a camera stop that recognises the goal view once and then
                    # tracks it by perfect odometry)
                    # | detector (camera only: STOP where the learned stop detector at
                    # stop_detector.path says the view is inside that region; otherwise top-k
                    # among the moves)
                    # | tracking (camera only: STOP where a goal tracker, fed by a goal localiser's
                    # confident fixes and the agent's own moves, holds the goal within
                    # tracking.radius, confirmed by a fix in the last tracking.confirmed_within steps)
stop_prob: 0.5      # eval.stop=prob only: softmax over all actions, in (0, 1) (choose it on val;
                    # sweep with -m eval.stop_prob=0.1,0.2,0.3)
stop_detector:      # eval.stop=detector only
  path: null        # a directory of `python -m ignav.stop_detector` (detector.pt + manifest.json)
  threshold: 0.5    # its probability of "inside the STOP region" from which the agent STOPs
                    # (choose it on val; sweep with -m eval.stop_detector.threshold=0.5,0.7,0.9)
  n: 1              # consecutive steps it must say so before the agent STOPs, >= 1
  # A scan (ignav.eval.scan): the agent turns a full circle in place, the detector reading every
  # heading, and STOPs where it fires; otherwise it takes the move its policy chose. 0: no scans.
  scan_policy_prob: 0.0    # scan where the policy's own STOP probability reaches this, in [0, 1)
  scan_detector_prob: 0.0  # scan where the detector's probability reaches this, in [0, 1)
  scan_oracle: false       # privileged, an upper bound: also scan wherever a STOP would succeed
  scan_cooldown: 8         # forward moves after a scan before the next one, >= 0
tracking:           # eval.stop=tracking and eval.goal_source=tracker (ignav.localize.tracker; choose on val)
  localizer: geometric  # the goal localiser (conf/localizer/: geometric | learned); its camera is the
                    # default one (128x128, hfov 90, 1.25 m), checked against every image
  radius: 0.75      # m: STOP once the tracked goal is this near ...
  confirmed_within: 8   # ... and a fix confirmed it within this many steps
  min_confidence: 0.2   # a localiser fix counts from this confidence on
  forget_steps: 40  # a track no fix confirmed for this many steps is dropped
goal_source: null   # where a policy's goal inputs come from at rollout: null (their own source: the
                    # simulator for goal_pose and its in-view variants, the checkpoint's localiser for
                    # goal_estimate) | tracker (camera only: the goal tracker of eval.tracking, fed by
                    # its localiser's fixes, fills them; a policy trained with the privileged pose is
                    # then tested on the camera alone: label it so)
stop_head:          # eval.stop=head only (chosen on val; sweep with -m eval.stop_head.tau=0.5,1.0,1.5)
  tau: 1.0          # metres, > 0
  n: 2              # consecutive steps below tau, >= 1
inputs: null        # per-step extra policy inputs (null: the checkpoint's model.inputs; a list that
                    # differs from the checkpoint's is refused: they are part of the trained model)
bearing_noise_deg: 0.0  # rollouts of a policy with a goal input (goal_pose, goal_pose_in_view,
                    # goal_bearing_in_view): Gaussian error (std, deg) on the goal's bearing, as
                    # from an imperfect goal locator; 0: exact
bearing_noise_kind: step  # step (a fresh draw every step) | episode (one draw per episode: a constant bias)
# A goal detector's errors on an in-view input (goal_pose_in_view, goal_bearing_in_view,
# goal_in_view; ignav.sim.locator), 0: none. Per step, from each episode's own RNG:
bearing_bins: 0           # N > 0: a visible goal's bearing is the centre of one of N equal bins across the view
in_view_miss: 0.0         # probability that a goal in view reads as out of view
in_view_false_alarm: 0.0  # probability that a goal out of view reads as in view, at a uniform bearing
                          # (goal_bearing_in_view, goal_in_view)
in_view_probe: null  # a directory of `python -m ignav.analysis.in_view_probe`: a model.inputs=[goal_in_view]
                    # (or [goal_overlap], with a probe fitted --input goal_overlap) policy reads its
                    # bit from that MLP on its own encoder features (camera only)
in_view_probe_threshold: 0.5  # the probe says "in view" above this probability (choose it on val)
online:             # online rollouts (ignav.evaluate and the online_eval training callback)
  batch_size: 16    # environments stepping together (results do not depend on it)
  context_length: null   # FIFO length T (null: the checkpoint's T; larger than the model's is an error)
  seed: 0           # per-episode RNG = f(seed, episode_id)
  bootstrap_resamples: 1000   # 95% percentile bootstrap CIs
