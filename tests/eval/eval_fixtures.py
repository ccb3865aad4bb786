"""Fakes and file writers shared by the eval tests (imported by name, not from a conftest)."""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from torch import nn

from ignav.sim import metrics

ROOT = Path(__file__).resolve().parents[2]
SIM_CFG = OmegaConf.load(ROOT / "conf" / "sim" / "default.yaml")


def save_tiny_checkpoint(path: Path, overrides=(), seed: int = 0) -> Path:
    """Build the smoke experiment's GCBCModule and write it as a Lightning checkpoint. Its random
    weights come from `seed`, not from whatever the tests before it left in torch's generator."""
    import lightning as L
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("train", overrides=["+experiment=smoke", "logger=none", *overrides])
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        module = instantiate(cfg.model)
    trainer = L.Trainer(logger=False, enable_checkpointing=False, accelerator="cpu", devices=1)
    trainer.strategy.connect(module)
    path.parent.mkdir(parents=True, exist_ok=True)
    trainer.save_checkpoint(path)
    return path


def gridhouse_envs(limit: int):
    """A factory of GridHouse envs with the default sim config and `limit` steps per episode in
    every difficulty."""
    from ignav.eval.rollout import make_env_factory

    limits = {"easy": limit, "medium": limit, "hard": limit}
    return make_env_factory({**OmegaConf.to_container(SIM_CFG), "step_limits": limits})


DETECTOR_ARCH = {"layers": [[8, 4, 4], [8, 3, 2]], "dim": 16, "image_size": 32, "hidden": 8}


def constant_detector(out: Path, logit: float) -> str:
    """A tiny stop-detector directory whose logit is `logit` for every view (its head's last
    layer zeroed but for the bias)."""
    from ignav.models.stop_detector import build_detector, save_detector

    detector = build_detector(DETECTOR_ARCH)
    with torch.no_grad():
        detector.head[-1].weight.zero_()
        detector.head[-1].bias.fill_(float(logit))
    save_detector(detector, out, {"objective": "test"})
    return str(out)


def sample_few_episodes():
    """Four GridHouse episodes of one scene (straight and curved, easy and medium)."""
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene
    from ignav.task import DIFFICULTIES, PATH_TYPES

    scene = make_scene(200000)
    quotas = {(p, d): 1 for p in PATH_TYPES for d in DIFFICULTIES if d != "hard"}
    return sample_episodes(scene, NavGrid(scene), quotas, seed=1)


@dataclasses.dataclass(frozen=True)
class FakeEpisode:
    episode_id: str
    scene_id: str
    start_position: tuple
    start_heading: float
    goal_position: tuple
    goal_heading: float
    geodesic_distance: float
    euclidean_distance: float
    path_type: str
    difficulty: str


@dataclasses.dataclass(frozen=True)
class FakeState:
    x: float
    y: float
    heading_index: int


class FakeEnv:
    """A walled 4 x 2 m room with 30-degree turns and 0.25 m steps; euclidean distance as geodesic.

    Its `info` carries the measures GridHouseEnv reports, from the same functions (ignav.sim.metrics).
    """

    bounds = (0.0, -1.0, 4.0, 1.0)

    def __init__(self, step_limits=None, size=8, success_distance=1.0):
        self.step_limits = step_limits or {"easy": 100, "medium": 350, "hard": 350}
        self.size = size
        self.success_distance = success_distance

    def _obs(self):
        img = np.zeros((self.size, self.size, 3), np.uint8)
        img[..., 0] = int(self.state.x * 50) % 256
        img[..., 1] = int((self.state.y + 1) * 100) % 256
        img[..., 2] = self.state.heading_index * 20
        goal = np.full_like(img, int(self.episode.goal_position[0] * 50) % 256)
        return {"rgb": img, "goal_rgb": goal}

    def _dist(self):
        return math.dist((self.state.x, self.state.y), self.episode.goal_position)

    def reset(self, seed=None, options=None):
        self.episode = options["episode"]
        x, y = self.episode.start_position
        self.state = FakeState(x, y, round(self.episode.start_heading / (math.pi / 6)) % 12)
        self.path = [(x, y)]
        self.num_steps = 0
        self.path_length = 0.0
        return self._obs(), {"distance_to_goal": self._dist(), **self._pose()}

    def _pose(self) -> dict:
        """The env protocol's pose keys of `info` (ignav.sim.protocol.INFO_KEYS)."""
        return {
            "position": (self.state.x, self.state.y),
            "heading": self.state.heading_index * math.pi / 6,
        }

    def step(self, action):
        s, collided = self.state, False
        if action == 1:
            h = s.heading_index * math.pi / 6
            x, y = s.x + 0.25 * math.cos(h), s.y + 0.25 * math.sin(h)
            xmin, ymin, xmax, ymax = self.bounds
            if xmin <= x <= xmax and ymin <= y <= ymax:
                self.path_length += 0.25
                self.state = FakeState(x, y, s.heading_index)
            else:
                collided = True
        elif action in (2, 3):
            self.state = FakeState(s.x, s.y, (s.heading_index + (1 if action == 2 else -1)) % 12)
        self.path.append((self.state.x, self.state.y))
        self.num_steps += 1
        terminated = action == 0
        truncated = not terminated and self.num_steps >= self.step_limits[self.episode.difficulty]
        d, geo = self._dist(), self.episode.geodesic_distance
        succeeded = metrics.success(terminated, d, self.success_distance)
        info = {
            "distance_to_goal": d,
            "collided": collided,
            "collision_kind": "wall" if collided else None,
            "success": bool(succeeded),
            "spl": metrics.spl(succeeded, geo, self.path_length),
            "soft_spl": metrics.soft_spl(d, geo, self.path_length),
            "num_steps": self.num_steps,
            "path_length": self.path_length,
            **self._pose(),
        }
        return self._obs(), 0.0, terminated, truncated, info


def make_fake_episodes(n: int) -> list[FakeEpisode]:
    """Episodes along the corridor, alternating categories, goal 1.5 to 3.5 m ahead."""
    eps = []
    for i in range(n):
        gx = 0.5 + 1.5 + (i % 5) * 0.5
        eps.append(
            FakeEpisode(
                episode_id=f"ep{i:03d}",
                scene_id="gridhouse/0",
                start_position=(0.5, 0.0),
                start_heading=0.0 if i % 2 else math.pi / 3,
                goal_position=(gx, 0.0),
                goal_heading=0.0,
                geodesic_distance=gx - 0.5,
                euclidean_distance=gx - 0.5,
                path_type=("straight", "curved")[i % 2],
                difficulty=("easy", "medium")[(i // 2) % 2],
            )
        )
    return eps


class MeanColourEncoder(nn.Module):
    """Features = mean colour per channel plus a fixed random projection (deterministic)."""

    def __init__(self, dim=6):
        super().__init__()
        self.proj = nn.Linear(3, dim)
        torch.nn.init.normal_(self.proj.weight, generator=torch.Generator().manual_seed(0))
        self.dim = dim

    @torch.no_grad()
    def forward(self, images):
        return self.proj(images.float().mean(dim=(1, 2)) / 255.0)


class TinyModule(nn.Module):
    """Stands in for GCBCModule: .encoder, .policy, .context_length."""

    def __init__(self, context_length=4, policy=None):
        super().__init__()
        from ignav.models.policy import GCBCTransformer

        torch.manual_seed(0)
        self.encoder = MeanColourEncoder()
        self.policy = policy or GCBCTransformer(
            6,
            d_model=16,
            n_layers=1,
            n_heads=2,
            d_ff=32,
            dropout=0.0,
            context_length=context_length,
        )
        self.context_length = context_length


def write_gibson_episodes(path) -> None:
    """A Habitat episode file of another simulator (a Gibson scene), which evaluation must refuse."""
    episode = {
        "episode_id": "0",
        "scene_id": "data/scene_datasets/gibson/Adrian.glb",
        "start_position": [0.0, 0.1, 0.0],
        "start_rotation": [0.0, 0.0, 0.0, 1.0],
        "info": {"geodesic_distance": 2.0},
        "goals": [{"position": [1.0, 0.1, 1.0], "radius": None}],
    }
    with gzip.open(path, "wt") as fh:
        json.dump({"episodes": [episode]}, fh)
