# @package _global_
# Privileged training, camera-only test ("learning by cheating"): the policy trains with the goal's
# pose while the goal is in view (as +experiment=privileged_in_view), and every rollout takes that
# input from the goal tracker instead (eval.goal_source=tracker: ignav.localize.tracker fed by the
# geometric localiser's fixes and the agent's own moves), with the tracker's stop
# (eval.stop=tracking). `python -m ignav.evaluate ckpt_path=<run>` follows these eval settings
# (ignav.eval.checkpoints.follow_checkpoint_eval). Findings: experiments/tracking/.
defaults:
  - override /goal: tracker
experiment_name: privileged_tracker
