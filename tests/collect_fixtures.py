"""The composed `ignav.collect` config on tiny scenes, shared by the collection and bad-input tests."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir

CONF = str(Path(__file__).resolve().parents[1] / "conf")
# Scenes of 6-7 cells and at most 3 rooms: every collect test runs in seconds.
TINY_SCENES = ("+sim.scene.min_size=6", "+sim.scene.max_size=7", "+sim.scene.max_rooms=3")


def collect_cfg(root: Path, *overrides: str, image_size: int = 32):
    """The smoke dataset's val split under `root` on tiny scenes (one worker, no progress bar)."""
    with initialize_config_dir(CONF, version_base="1.3"):
        return compose(
            "collect",
            overrides=[
                f"paths.root_dir={root}",
                "data=smoke",
                f"data.image_size={image_size}",
                "split=val",
                "workers=1",
                "progress=false",
                *TINY_SCENES,
                *overrides,
            ],
        )
