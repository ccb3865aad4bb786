"""`python -m ignav.analysis.localize_weights`: refit the geometric localiser's in-view weights.

    python -m ignav.analysis.localize_weights               # the shipped GeometricConfig.in_view_weights
    python -m ignav.analysis.localize_weights data.seed=1   # any `ignav.analysis.localize` override

The in-view score of `localizer=geometric` is a logistic model over a few statistics of its fit
(`ignav.localize.geometric.in_view_features`). Its weights are fitted here on pairs around the
goals of training scenes, whose labels the renderer gives for free (`WEIGHT_PAIRS`: the first 40
scenes of the `train` split, 4 episodes per category, 3 views per goal: 2,880 pairs for
`data=study`), never on the pairs `python -m ignav.analysis.localize` chooses its thresholds on
(val) or reports (test). The line to paste into `GeometricConfig` is printed; nothing is written.
`tests/localize/test_geometric.py` checks that the shipped weights are this refit.
"""

from __future__ import annotations

import sys

from ignav.errors import exit_on_error
from ignav.localize import localizer_from_config
from ignav.localize.geometric import fit_in_view_weights
from ignav.localize.pairs import build_pairs, check_pairs_config
from ignav.sim.visibility import overlap_seen
from ignav.utils.run_dirs import compose_app_config

# The pairs the weights are fitted on: a split and its scene/episode settings (applied before the
# command line's overrides), and the views drawn around each goal.
WEIGHT_PAIRS = {
    "split": "train",
    "overrides": ("data.scenes.train.count=40", "data.episodes_per_category.train=4"),
    "views_per_goal": 3,
}


def refit_in_view_weights(overrides=()) -> tuple[float, ...]:
    """The in-view weights fitted on the `WEIGHT_PAIRS` pairs (`ignav.analysis.localize`'s config
    with those settings, then `overrides`), the in-view label being shared content
    (`goal_overlap` >= 25%)."""
    cfg = compose_app_config("localize", ["progress=false", *WEIGHT_PAIRS["overrides"], *overrides])
    check_pairs_config(cfg)  # the app's own checks of its config
    localizer = localizer_from_config(cfg.localizer, cfg.sim)
    pairs = build_pairs(cfg, WEIGHT_PAIRS["split"], WEIGHT_PAIRS["views_per_goal"])
    stats = localizer.statistics(pairs.goal_rgb, pairs.rgb)
    seen = overlap_seen(pairs.truth["overlap"])
    return fit_in_view_weights(stats, seen, localizer.camera.width, localizer.config.floor_weight)


def main(argv=None) -> None:
    """Print the refitted weights (`--help`: this module's docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return
    with exit_on_error():
        weights = refit_in_view_weights(argv)
        print("in_view_weights: tuple = (" + ", ".join(f"{w:.4f}" for w in weights) + ")")


if __name__ == "__main__":
    main()
