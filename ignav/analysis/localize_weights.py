"""`python -m ignav.analysis.localize_weights`: refit the geometric localiser's in-view weights.

    python -m ignav.analysis.localize_weights               # the shipped GeometricConfig.in_view_weights
    python -m ignav.analysis.localize_weights data.seed=1   # any `ignav.analysis.localize` override

The in-view score of `localizer=geometric` is a logistic model over a few statistics of its fit
(`ignav.localize.geometric.in_view_features`). Its weights are fitted here on the pairs that
`python -m ignav.analysis.localize` chooses its thresholds on (`choose_on`, val: 288 pairs), never on
the pairs it reports, and printed as the line to paste into `GeometricConfig`; nothing is written.
`tests/localize/test_geometric.py` checks that the shipped weights are this refit.
"""

from __future__ import annotations

import sys

import ignav.schema  # noqa: F401  (registers the structured groups before composing)
from ignav.errors import IgnavError, exit_on_error
from ignav.localize import localizer_from_config
from ignav.localize.geometric import fit_in_view_weights
from ignav.localize.pairs import build_pairs, check_pairs_config
from ignav.sim.visibility import overlap_seen


def refit_in_view_weights(overrides=()) -> tuple[float, ...]:
    """The in-view weights fitted on `ignav.analysis.localize`'s `choose_on` pairs (its config with
    `overrides`), the in-view label being shared content (`goal_overlap` >= 25%)."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException

    from ignav import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        try:
            cfg = compose("localize", overrides=["progress=false", *overrides])
        except HydraException as err:  # a bad override: one line, as the apps say it
            raise IgnavError(str(err).splitlines()[0]) from None
    check_pairs_config(cfg)  # the app's own checks of its config
    localizer = localizer_from_config(cfg.localizer, cfg.sim)
    pairs = build_pairs(cfg, cfg.choose_on, cfg.choose_views_per_goal)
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
