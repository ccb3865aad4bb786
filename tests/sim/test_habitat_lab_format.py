"""Episode files load with habitat-lab's own episode classes, the way `PointNavDatasetV1.from_json` does.

`import habitat` needs habitat-sim (a compiled simulator), so the classes are built from habitat-lab's
source instead: the attrs class definitions of `habitat/core/dataset.py` (BaseEpisode, Episode) and
`habitat/tasks/nav/nav.py` (NavigationGoal, NavigationEpisode) are cut out of the source and executed
with the real `attr`, from an installed habitat-lab or from `IGNAV_HABITAT_LAB_SRC` (its wheel or an
unpacked source tree: `pip download --no-deps habitat-lab==0.3.320260507`). habitat-lab pins
numpy==1.26.4, so it cannot be installed beside ignav's pins; without its source the tests use the
field lists below, copied from habitat-lab 0.3.320260507, and the source test checks that copy
whenever the source is there.
"""

from __future__ import annotations

import ast
import dataclasses
import gzip
import importlib.util
import json
import os
import typing
import zipfile
from pathlib import Path

import pytest

from ignav.sim.episodes import Episode, episode_to_dict, load_episodes, save_episodes

HABITAT_LAB_VERSION = "0.3.320260507"
# The constructor fields of habitat-lab 0.3.320260507's attrs classes: (name, default, refuses None).
# Those that refuse None (habitat's not_none_validator) and default to None must be given.
NAVIGATION_EPISODE_FIELDS = (
    ("episode_id", None, True),
    ("scene_id", None, True),
    ("scene_dataset_config", "default", True),
    ("additional_obj_config_paths", (), True),
    ("start_position", None, True),
    ("start_rotation", None, True),
    ("info", None, False),
    ("goals", None, True),
    ("start_room", None, False),
    ("shortest_paths", None, False),
)
NAVIGATION_GOAL_FIELDS = (("position", None, True), ("radius", None, False))
CLASSES = {
    "habitat/core/dataset.py": ("BaseEpisode", "Episode"),
    "habitat/tasks/nav/nav.py": ("NavigationGoal", "NavigationEpisode"),
}


def _read_source(rel: str) -> str | None:
    """Text of a habitat-lab source file from IGNAV_HABITAT_LAB_SRC or an installed habitat-lab."""
    given = os.environ.get("IGNAV_HABITAT_LAB_SRC")
    if given:
        root = Path(given)
        if root.is_file():
            with zipfile.ZipFile(root) as wheel:
                return wheel.read(rel).decode()
        return (root / rel).read_text()
    spec = importlib.util.find_spec("habitat")  # locates the package without importing it
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations))).parent / rel
    return path.read_text() if path.is_file() else None


def _classes_from_source() -> dict[str, type] | None:
    """habitat-lab's episode classes, executed from its source with the real `attr`."""
    attr = pytest.importorskip("attr", reason="attrs is needed to build habitat-lab's classes")

    def not_none_validator(self, attribute, value):  # habitat.core.utils.not_none_validator
        if value is None:
            raise ValueError(f"Argument '{attribute.name}' must be set")

    namespace = {"attr": attr, "not_none_validator": not_none_validator, "ShortestPathPoint": dict}
    namespace.update({name: getattr(typing, name) for name in typing.__all__})
    for rel, names in CLASSES.items():
        text = _read_source(rel)
        if text is None:
            return None
        tree = ast.parse(text)
        found = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name in names]
        assert [n.name for n in found] == list(names), f"{rel} no longer defines {names}"
        exec(compile(ast.Module(body=found, type_ignores=[]), rel, "exec"), namespace)
    return {
        "NavigationEpisode": namespace["NavigationEpisode"],
        "NavigationGoal": namespace["NavigationGoal"],
    }


def _vendored_class(name: str, fields) -> type:
    """A keyword-only class with exactly these constructor fields, refusing None where habitat does."""

    def check(self):
        for field, _, refuses_none in fields:
            if refuses_none and getattr(self, field) is None:
                raise ValueError(f"Argument '{field}' must be set")

    spec = [(f, typing.Any, dataclasses.field(default=d)) for f, d, _ in fields]
    return dataclasses.make_dataclass(name, spec, kw_only=True, namespace={"__post_init__": check})


def _vendored_classes() -> dict[str, type]:
    return {
        "NavigationEpisode": _vendored_class("NavigationEpisode", NAVIGATION_EPISODE_FIELDS),
        "NavigationGoal": _vendored_class("NavigationGoal", NAVIGATION_GOAL_FIELDS),
    }


@pytest.fixture(scope="module", params=["source", "vendored"])
def habitat_classes(request):
    if request.param == "vendored":
        return _vendored_classes()
    classes = _classes_from_source()
    if classes is None:
        pytest.skip(
            f"habitat-lab's source not found (it cannot be installed beside ignav's numpy pin): "
            f"`pip download --no-deps habitat-lab=={HABITAT_LAB_VERSION}` and set "
            "IGNAV_HABITAT_LAB_SRC=<the wheel> to test against it; the vendored field lists are used"
        )
    return classes


def from_json(json_str: str, classes: dict[str, type]) -> list:
    """What habitat-lab's PointNavDatasetV1.from_json does with each episode (scenes_dir=None)."""
    episodes = []
    for d in json.loads(json_str)["episodes"]:
        episode = classes["NavigationEpisode"](**d)
        for i, goal in enumerate(episode.goals):
            episode.goals[i] = classes["NavigationGoal"](**goal)
        episodes.append(episode)
    return episodes


def _check_loads(path: Path, classes: dict[str, type]) -> None:
    ours = load_episodes(path)
    with gzip.open(path, "rt") as f:
        theirs = from_json(f.read(), classes)
    assert len(theirs) == len(ours) > 0
    for habitat_ep, ep in zip(theirs, ours, strict=True):
        assert (habitat_ep.episode_id, habitat_ep.scene_id) == (ep.episode_id, ep.scene_id)
        assert habitat_ep.start_position == [ep.start_position[0], 0.0, -ep.start_position[1]]
        goal = habitat_ep.goals[0]
        assert goal.position == [ep.goal_position[0], 0.0, -ep.goal_position[1]]
        assert goal.radius == 1.0
        assert habitat_ep.info["geodesic_distance"] == ep.geodesic_distance
        assert len(habitat_ep.info["goal_rotation"]) == 4  # the goal heading travels in info


def test_collected_episode_file_loads_in_habitat_lab(tiny_data_dir, habitat_classes):
    for split in ("train", "val", "test"):
        _check_loads(tiny_data_dir / f"{split}.json.gz", habitat_classes)


def test_saved_episodes_load_in_habitat_lab(tmp_path, habitat_classes):
    ep = Episode("e0", "gridhouse/3", (1.5, 2.25), 1.5707963267948966, (4.0, 1.0), 0.0, 3.5, 3.0,
                 "curved", "medium")  # fmt: skip
    save_episodes(tmp_path / "e.json.gz", [ep])
    _check_loads(tmp_path / "e.json.gz", habitat_classes)


def test_the_old_format_is_what_habitat_lab_rejected(habitat_classes):
    """The check can fail: a goal carrying `rotation` (ignav's older files) is refused."""
    d = episode_to_dict(
        Episode(
            "e0", "gridhouse/3", (1.5, 2.25), 0.0, (4.0, 1.0), 0.0, 3.5, 3.0, "curved", "medium"
        )
    )
    d["goals"][0]["rotation"] = d["info"].pop("goal_rotation")
    with pytest.raises(TypeError, match="unexpected keyword argument 'rotation'"):
        from_json(json.dumps({"episodes": [d]}), habitat_classes)


def test_vendored_field_lists_match_habitat_lab_source():
    classes = _classes_from_source()
    if classes is None:
        pytest.skip(
            "habitat-lab's source not found: set IGNAV_HABITAT_LAB_SRC=<habitat_lab wheel> "
            f"(`pip download --no-deps habitat-lab=={HABITAT_LAB_VERSION}`) to check the vendored lists"
        )
    import attr

    for name, vendored in (
        ("NavigationEpisode", NAVIGATION_EPISODE_FIELDS),
        ("NavigationGoal", NAVIGATION_GOAL_FIELDS),
    ):
        fields = [a for a in attr.fields(classes[name]) if a.init]
        assert [a.name for a in fields] == [f for f, _, _ in vendored]
        assert [a.validator is not None for a in fields] == [r for _, _, r in vendored]
        assert [a.default if a.default != [] else () for a in fields] == [d for _, d, _ in vendored]
