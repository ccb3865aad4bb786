"""The `data` group: the dataset spec, read by ignav.collect (what to build), ignav.features and
ignav.train (where it is); the windows that train reads from it are the datamodule group's job.

Each field states its type and range (the rule collect, features and train check first, one `error:`
line per mistake), what it means and, for the settings every dataset shares, its default, once. The
dataset options (`conf/data/<name>.yaml`: quickstart, smoke, study, paper) extend this node
(`defaults: [schema]`) with their name, scene ranges and episode counts, which have no default
(`???`); `python -m ignav.collect data=<name> --cfg job` shows the resolved values.
"""

# `setting` and `group` return dataclasses.field(...) (RUF009 sees a call in a default).
# ruff: noqa: RUF009
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from omegaconf import MISSING

from ignav.schema.fields import group, setting


def expert_kind_problem(value) -> str | None:
    """An expert that ignav.sim.experts knows (its EXPERT_KINDS name them once)."""
    from ignav.sim.experts import EXPERT_KINDS  # deferred: numba, and --help imports none

    return None if value in EXPERT_KINDS else "expected one of " + " | ".join(EXPERT_KINDS)


def trigger_problem(value) -> str | None:
    """What makes the explorer's goal seen (ignav.sim.explorer.TRIGGERS)."""
    from ignav.sim.explorer import TRIGGERS

    return None if value in TRIGGERS else "expected one of " + " | ".join(TRIGGERS)


# fmt: off
@dataclass
class SceneRange:
    """One split's scene seeds (`data.scenes.<split>`); the splits' ranges are disjoint (unseen
    test scenes)."""

    seed_start: Any = setting(MISSING, "int", ge=0, example=0,
                              what="first scene seed of the split")
    count: Any = setting(MISSING, "int", ge=1, example=2, what="number of scenes of the split")


@dataclass
class Scenes:
    """`data.scenes`: the scene seed range of each split."""

    train: SceneRange = group(SceneRange, "the train split's scenes")
    val: SceneRange = group(SceneRange, "the val split's scenes")
    test: SceneRange = group(SceneRange, "the test split's scenes (unseen in training)")


_PER_CATEGORY = "episodes per scene per path type x difficulty"


@dataclass
class EpisodesPerCategory:
    """`data.episodes_per_category`: per scene, per (path type, difficulty), of each split."""

    train: Any = setting(MISSING, "int", ge=1, example=1, what=_PER_CATEGORY)
    val: Any = setting(MISSING, "int", ge=1, example=1, what=_PER_CATEGORY)
    test: Any = setting(MISSING, "int", ge=1, example=1, what=_PER_CATEGORY)


@dataclass
class Explorer:
    """`data.expert.explorer`: the explorer's settings (ignav.sim.explorer.ExplorerConfig; ignored
    by the oracle)."""

    view_range: Any = setting(4.0, "float", gt=0, example=4.0,
                              what="the goal counts as seen once in view within this distance (m)")
    trigger: Any = setting("in_view", "str", check=trigger_problem, example="in_view",
                           what="what makes the goal seen",
                           doc="what makes the goal seen: in_view (its position) | overlap (the "
                           "goal image's content)")


@dataclass
class StopRegion:
    """`data.expert.stop_region`: where STOP is labelled (ignav.sim.experts): pose (walk to
    stop_radius, turn to the goal heading, STOP) | region (STOP anywhere within radius of the goal,
    geodesic m, heading within angle_deg of the goal heading); region settings are recorded in the
    store's expert attrs and fingerprint."""

    kind: Any = setting("pose", "str", choices=("pose", "region"), example="pose",
                        what="where the expert labels STOP")
    radius: Any = setting(0.75, "float", gt=0, example=0.75,
                          what="geodesic radius (m) of the STOP region; stop_region.kind=region")
    angle_deg: Any = setting(30.0, "float", ge=0, le=180, example=30.0,
                             what="largest heading difference to the goal heading inside the STOP "
                             "region")


@dataclass
class Expert:
    """`data.expert`: the expert whose trajectories are the labels."""

    kind: Any = setting("oracle", "str", check=expert_kind_problem, example="oracle",
                        what="the expert",
                        doc="oracle (reads the map and goal) | explorer (maps from its own depth "
                        "views)")
    explorer: Explorer = group(Explorer, "explorer settings (ignored by the oracle)")
    noise: Any = setting(0.0, "float", ge=0, le=1, example=0.0,
                         what="random-action probability",
                         doc="probability of a random action per step (the expert then recovers)")
    stop_radius: Any = setting(0.25, "float", gt=0, example=0.25,
                               what="the expert walks to within this of the goal (m)",
                               doc="the expert walks to within this of the goal, turns to its "
                               "heading, STOPs")
    stop_region: StopRegion = group(StopRegion, "where STOP is labelled")
    keep_failed: Any = setting(False, "bool", example=False,
                               what="keep failed expert episodes",
                               doc="false: failed expert episodes are dropped (and replaced), "
                               "counted in the summary")


@dataclass
class DataConfig:
    """The `data` group (Hydra's ConfigStore node `data/schema`, which each option extends)."""

    name: Any = setting(MISSING, "str", example="quickstart",
                        what="the dataset's name (its folder under paths.data_dir)")
    dir: Any = setting("${paths.data_dir}/${data.name}", "str", example="data/quickstart",
                       what="where its split stores are")
    image_size: Any = setting(128, "int", ge=1, example=128, what="frame size in pixels")
    seed: Any = setting(0, "int", example=0, what="episode sampling seed")
    scenes: Scenes = group(Scenes, "the scene seed range of each split")
    episodes_per_category: EpisodesPerCategory = group(
        EpisodesPerCategory, "episodes per scene, per (path type, difficulty), of each split")
    expert: Expert = group(Expert, "the expert whose trajectories are the labels")
# fmt: on


__all__ = [
    "DataConfig",
    "EpisodesPerCategory",
    "Expert",
    "Explorer",
    "SceneRange",
    "Scenes",
    "StopRegion",
]
