"""Where the stop detector stops early: replay a run's premature stops and say where they were.

    python experiments/ladder/stop_false_alarms.py RUN_DIR EPISODES.json.gz OUT_PREFIX

RUN_DIR is an `ignav.evaluate` folder. Every episode that ended in a premature STOP is replayed in
its env with its recorded actions (ignav.results.replay); at the STOP it
notes whether the agent stood in the goal's room, how far its heading was from the goal heading,
and the distance to the goal. Writes OUT_PREFIX.md (counts) and OUT_PREFIX.png (the view at the
STOP beside the goal image, for the first 8 such episodes in the goal's room).
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import numpy as np

from ignav.io import atomic_file
from ignav.results import episodes as run_episodes
from ignav.results import replay
from ignav.sim.experts import heading_difference_deg


def main(run: Path, episodes: Path, out: Path) -> None:
    stops = []

    def at_stop(rec, t, obs, env):  # the observation the STOP was called on
        if t == len(rec["actions"]) - 1:
            st, scene, ep = env.state, env.scene, env.episode
            same = scene.room_at(st.x, st.y) == scene.room_at(*ep.goal_position[:2])
            dh = heading_difference_deg(st.heading, ep.goal_heading)
            stops.append((rec["distance_to_goal"], same, dh, obs["rgb"], obs["goal_rgb"]))

    replay(
        run, at_stop, select=lambda r: (r["failure"] or "").startswith("premature"),
        episodes_file=episodes,
    )  # fmt: skip
    rows = run_episodes(run)
    n = len(stops)
    if not n:
        sys.exit(f"error: no premature stops in {run}")
    bands = collections.Counter(
        ("in the goal's room" if s else "in another room", "facing >= 90 deg away" if d >= 90
         else "facing < 90 deg away") for _, s, d, _, _ in stops
    )  # fmt: skip
    dist = np.array([d for d, *_ in stops])
    lines = [
        f"# Premature stops of {run.name} ({n} of {len(rows)} episodes)", "",
        f"Distance to the goal at the STOP: median {np.median(dist):.1f} m, quartiles "
        f"{np.quantile(dist, 0.25):.1f}-{np.quantile(dist, 0.75):.1f} m.", "",
        "| where | heading against the goal's | stops |", "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for (a, b), c in sorted(bands.items())],
    ]  # fmt: skip
    with atomic_file(out.with_suffix(".md")) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [s for s in stops if s[1]][:8]
    fig, axes = plt.subplots(2, len(shown), figsize=(1.6 * len(shown), 3.6), squeeze=False)
    for k, (d, _, dh, view, goal) in enumerate(shown):
        axes[0][k].imshow(view)
        axes[0][k].set_title(f"{d:.1f} m, {dh:.0f}°", fontsize=8)
        axes[1][k].imshow(goal)
        for ax in (axes[0][k], axes[1][k]):
            ax.set_xticks([])
            ax.set_yticks([])
    axes[0][0].set_ylabel("view at STOP", fontsize=8)
    axes[1][0].set_ylabel("goal image", fontsize=8)
    fig.tight_layout()
    with atomic_file(out.with_suffix(".png")) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit("usage: stop_false_alarms.py RUN_DIR EPISODES.json.gz OUT_PREFIX")
    main(Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]))
