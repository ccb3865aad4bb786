"""The `eval` group: online evaluation's settings, shared by `ignav.evaluate`, train's online-eval and
video callbacks, DAgger's learner and `ignav.agent.Agent.from_config` (one name per setting).

Each field states its default, its type and range (the rule `python -m ignav.evaluate` checks first,
one `error:` line per mistake) and what it means, once; `python -m ignav.evaluate --cfg job` shows the
resolved values. A new setting is one `setting(...)` line in the class it belongs to.

`ignav.evaluate`'s agents read the whole group. The training callbacks take the sampling and stop
settings (`eval.online` seed and batch size too), and DAgger's learner the sampling, `eval.stop` and
the context length; the rest stay at these defaults there (no locator errors, no probe).
"""

# `setting` and `group` return dataclasses.field(...) (RUF009 sees a call in a default).
# ruff: noqa: RUF009
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ignav.schema.fields import group, setting
from ignav.schema.rules import below_one, step_inputs_problem, stop_rule_problem

# fmt: off


@dataclass
class Sampling:
    """`eval.sampling`: how an action is drawn from the policy's logits."""

    k: Any = setting(2, None, checked_by="ignav.models.inference.TopKSampling: 1..the actions",
                     what="top-k sampling of the policy's action logits (k=1: greedy)")
    temperature: Any = setting(1.0, None, checked_by="ignav.models.inference.TopKSampling: > 0",
                               what="the softmax temperature of the top-k sampling")


@dataclass
class StopDetector:
    """`eval.stop_detector`: the camera-only stop of `eval.stop=detector` and its scans.

    A scan (ignav.agent.scan): the agent turns a full circle in place, the detector reading every
    heading, and STOPs where it fires; otherwise it takes the move its policy chose. 0: no scans.
    """

    path: Any = setting(None, "str", nullable=True, example="outputs/stop_detector/stop_detector",
                        what="a directory of python -m ignav.stop_detector; eval.stop=detector",
                        doc="a directory of `python -m ignav.stop_detector` (detector.pt + "
                        "manifest.json)")
    threshold: Any = setting(0.5, "float", gt=0, check=below_one, example=0.5,
                             what="the stop detector's probability from which the agent STOPs; "
                             "eval.stop=detector",
                             doc="its probability of 'inside the STOP region' from which the agent "
                             "STOPs (choose it on val; sweep with "
                             "-m eval.stop_detector.threshold=0.5,0.7,0.9)")
    n: Any = setting(1, "int", ge=1, example=2,
                     what="consecutive steps the stop detector must say so; eval.stop=detector",
                     doc="consecutive steps it must say so before the agent STOPs, >= 1")
    scan_policy_prob: Any = setting(0.0, "float", ge=0, check=below_one, example=0.2,
                                    what="the policy's STOP probability from which the agent scans "
                                    "(0: never)",
                                    doc="scan where the policy's own STOP probability reaches "
                                    "this, in [0, 1); 0: never")
    scan_detector_prob: Any = setting(0.0, "float", ge=0, check=below_one, example=0.2,
                                      what="the stop detector's probability from which the agent "
                                      "scans (0: never)",
                                      doc="scan where the detector's probability reaches this, in "
                                      "[0, 1); 0: never")
    scan_oracle: Any = setting(False, "bool", example=False,
                               what="privileged: also scan wherever a STOP would succeed (an upper "
                               "bound for the trigger)")
    scan_cooldown: Any = setting(8, "int", ge=0, example=8,
                                 what="forward moves after a scan before the next one")


@dataclass
class Tracking:
    """`eval.tracking`: the goal tracker of `eval.stop=tracking` (ignav.localize.tracker; choose
    these on val)."""

    localizer: Any = setting("geometric", "str", nullable=True, example="geometric",
                             what="the goal localiser of the tracking stop (geometric | learned); "
                             "eval.stop=tracking",
                             doc="the goal localiser (conf/localizer/: geometric | learned); its "
                             "camera is the default one (128x128, hfov 90, 1.25 m), checked against "
                             "every image")
    radius: Any = setting(0.75, "float", gt=0, example=0.75,
                          what="metres: the tracking stop STOPs once the tracked goal is this near")
    confirmed_within: Any = setting(8, "int", ge=0, example=8,
                                    what="steps since the fix that last confirmed the track; "
                                    "eval.stop=tracking",
                                    doc="... and a fix confirmed it within this many steps")
    min_confidence: Any = setting(0.1, "float", ge=0, le=1, example=0.1,
                                  what="the localiser confidence from which a fix counts; "
                                  "eval.stop=tracking",
                                  doc="0.1, chosen on val rollouts with the geometric "
                                  "localiser's confidence (which reads its in-view score)")
    forget_steps: Any = setting(40, "int", ge=1, example=40,
                                what="steps without a confirming fix after which the track is "
                                "dropped")
    weak_confidence: Any = setting(None, "float", ge=0, le=1, nullable=True, example=0.1,
                                   what="temporal confirmation: a weak fix (confidence from this "
                                   "to min_confidence) starts a track only when a later fix from "
                                   "another view agrees with it; null: off (weak fixes ignored)",
                                   doc="weak fixes wait as candidates, carried by the agent's moves, "
                                   "for candidate_steps steps; at most min_confidence "
                                   "(ignav.localize.tracker)")
    candidate_steps: Any = setting(5, "int", ge=1, example=5,
                                   what="steps a waiting fix (weak_confidence, reacquire) stays a "
                                   "candidate for an agreeing one")
    weak_confirms: Any = setting(False, "bool", example=False,
                                 what="a weak fix inside the track's gate confirms it (forget_steps, "
                                 "the tracking stop); weak_confidence set")
    reacquire: Any = setting(False, "bool", example=True,
                             what="fixes outside the track's gate wait as candidates; two that "
                             "agree (another view) replace the track (false: outliers ignored)")


@dataclass
class StopHead:
    """`eval.stop_head`: the rule of `eval.stop=head` (chosen on val; sweep with
    -m eval.stop_head.tau=0.5,1.0,1.5)."""

    tau: Any = setting(1.0, "float", gt=0, example=1.0,
                       what="distance (m) below which the head rule counts a step; eval.stop=head")
    n: Any = setting(2, "int", ge=1, example=2,
                     what="consecutive steps below tau before STOP; eval.stop=head")


@dataclass
class Online:
    """`eval.online`: the rollouts (ignav.evaluate and the online_eval training callback)."""

    batch_size: Any = setting(16, "int", ge=1, example=16, what="environments stepping together",
                              doc="environments stepping together (results do not depend on it)")
    context_length: Any = setting(None, "int", ge=1, nullable=True, example="null",
                                  what="FIFO length T; null: the checkpoint's T",
                                  doc="FIFO length T (null: the checkpoint's T; larger than the "
                                  "model's is an error)")
    seed: Any = setting(0, "int", example=0, what="per-episode RNG seed",
                        doc="per-episode RNG = f(seed, episode_id)")
    bootstrap_resamples: Any = setting(1000, "int", ge=1, example=1000,
                                       what="resamples of the 95% percentile bootstrap CIs")


STOP_DOC = """when the policy may STOP (ignav.models.inference.STOP_RULES):
sample (the paper: STOP is one more top-k token) |
argmax (STOP only when it is the arg-max; otherwise top-k among the moves) |
prob (STOP once the policy's STOP probability >= stop_prob; otherwise top-k among the moves) |
head (STOP once the goal-distance head reads < stop_head.tau for stop_head.n consecutive steps;
otherwise top-k among the moves; needs model.distance_weight > 0) |
oracle (privileged, rollouts only: STOP exactly when a STOP would succeed, the simulator says;
otherwise top-k among the moves: what a perfect stop buys) |
oracle_view (the same, but only in the default stop_region: within 0.75 m and heading within 30
degrees of the goal's, where the view shows the goal image) |
oracle_seen (like oracle, but only once the goal image's content has been in view this episode: a
camera stop that recognises the goal view once and then tracks it by perfect odometry) |
detector (camera only: STOP where the learned stop detector at stop_detector.path says the view is
inside that region; otherwise top-k among the moves) |
tracking (camera only: STOP where a goal tracker, fed by a goal localiser's confident fixes and the
agent's own moves, holds the goal within tracking.radius, confirmed by a fix in the last
tracking.confirmed_within steps)"""


@dataclass
class EvalConfig:
    """The `eval` group (Hydra's ConfigStore node `eval/default`)."""

    sampling: Sampling = group(Sampling, "how an action is drawn from the policy's logits")
    stop: Any = setting("sample", "str", check=stop_rule_problem, example="sample",
                        what="stop rule at rollout time", doc=STOP_DOC)
    stop_prob: Any = setting(0.5, "float", gt=0, check=below_one, example=0.3,
                             what="the STOP probability from which the prob rule stops; "
                             "eval.stop=prob",
                             doc="eval.stop=prob only: softmax over all actions, in (0, 1) (choose "
                             "it on val; sweep with -m eval.stop_prob=0.1,0.2,0.3)")
    stop_detector: StopDetector = group(StopDetector, "eval.stop=detector only")
    tracking: Tracking = group(Tracking, "eval.stop=tracking, eval.goal_source=tracker and the "
                               "camera inputs (goal_estimate, goal_tracked)")
    stop_head: StopHead = group(StopHead, "eval.stop=head only")
    inputs: Any = setting(None, "list", nullable=True, check=step_inputs_problem, example="null",
                          what="per-step extra policy inputs; null: the checkpoint's own",
                          doc="per-step extra policy inputs (null: the checkpoint's model.inputs; "
                          "a list that differs from the checkpoint's is refused: they are part of "
                          "the trained model)")
    bearing_noise_deg: Any = setting(0.0, "float", ge=0, example=20.0,
                                     what="std (deg) of the goal-bearing error at rollout; goal "
                                     "inputs only",
                                     doc="rollouts of a policy with a goal input (goal_pose, "
                                     "goal_pose_in_view, goal_bearing_in_view): Gaussian error "
                                     "(std, deg) on the goal's bearing, as from an imperfect goal "
                                     "locator; 0: exact")
    bearing_noise_kind: Any = setting("step", "str", choices=("step", "episode"), example="step",
                                      what="a fresh bearing error every step, or one per episode",
                                      doc="step (a fresh draw every step) | episode (one draw per "
                                      "episode: a constant bias)")
    # A goal detector's errors on an in-view input (goal_pose_in_view, goal_bearing_in_view,
    # goal_in_view; ignav.sim.locator), 0: none. Per step, from each episode's own RNG.
    bearing_bins: Any = setting(0, "int", ge=0, example=3,
                                what="a visible goal's bearing as the centre of one of N bins "
                                "across the view; 0: exact")
    in_view_miss: Any = setting(0.0, "float", ge=0, le=1, example=0.25,
                                what="per-step probability that a goal in view reads as out of "
                                "view; in-view inputs")
    in_view_false_alarm: Any = setting(0.0, "float", ge=0, le=1, example=0.05,
                                       what="per-step probability that a goal out of view reads "
                                       "as in view; in-view inputs",
                                       doc="per-step probability that a goal out of view reads as "
                                       "in view, at a uniform bearing (goal_bearing_in_view, "
                                       "goal_in_view)")
    in_view_probe: Any = setting(None, "str", nullable=True, example="outputs/probe",
                                 what="a probe directory giving a goal_in_view policy its bit from "
                                 "the camera; null: none",
                                 doc="a directory of `python -m ignav.analysis.in_view_probe`: a "
                                 "model.inputs=[goal_in_view] (or [goal_overlap], with a probe "
                                 "fitted --input goal_overlap) policy reads its bit from that MLP "
                                 "on its own encoder features (camera only)")
    in_view_probe_threshold: Any = setting(
        0.5, "float", gt=0, example=0.5,
        check=lambda v: None if v < 1 else "give one below 1: at 1 the probe never says 'in view'",
        what="the probability above which the in-view probe says 'in view'",
        doc="the probe says 'in view' above this probability (choose it on val)")
    goal_source: Any = setting(None, "str", nullable=True, choices=("tracker",), example="tracker",
                               what="null: each goal input from its own source; tracker: from the "
                               "goal tracker (camera only)",
                               doc="where a policy's goal inputs come from at rollout: null (their "
                               "own source: the simulator for goal_pose and its in-view variants, "
                               "the checkpoint's localiser for goal_estimate) | tracker (camera "
                               "only: the goal tracker of eval.tracking, fed by its localiser's "
                               "fixes, fills them; a policy trained with the privileged pose is "
                               "then tested on the camera alone: label it so)")
    online: Online = group(Online, "online rollouts (ignav.evaluate and the online_eval callback)")

# fmt: on

__all__ = ["EvalConfig", "Online", "Sampling", "StopDetector", "StopHead", "Tracking"]
