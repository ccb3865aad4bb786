"""Every config file composes; experiments select what they say; interpolations resolve."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

import ignav.train  # noqa: F401  (registers the run-dir resolver)

CONF = Path(__file__).parents[1] / "conf"
TRAIN_GROUPS = ("model", "trainer", "logger", "callbacks", "eval", "experiment", "data", "encoder")


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def _compose(overrides=(), hydra=False):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("train", overrides=list(overrides), return_hydra_config=hydra)


@pytest.mark.parametrize(
    "override", [f"{g}={o}" for g in TRAIN_GROUPS for o in _options(g)], ids=str
)
def test_train_composes_with_every_group_option(override):
    cfg = _compose([override], hydra=True)
    HydraConfig().set_config(cfg)
    cfg.paths.output_dir = "/tmp/run"  # what hydra.runtime.output_dir would be
    del cfg.hydra
    resolved = OmegaConf.to_container(cfg, resolve=True)
    assert resolved["model"]["context_length"] == resolved["data"]["context_length"]


@pytest.mark.parametrize("launcher", ["basic", "joblib", "joblib_local", "slurm"])
def test_hydra_launcher_configs_compose(launcher):
    cfg = _compose([f"hydra/launcher={launcher}"], hydra=True)
    assert cfg.hydra.launcher._target_.startswith("hydra")


@pytest.mark.parametrize(
    "name",
    [p.stem for p in CONF.glob("*.yaml")],
)
def test_every_primary_config_composes(name):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(name, return_hydra_config=True)
    assert "paths" in cfg


def test_defaults_are_the_quickstart_and_paper_is_the_paper():
    base = _compose()
    assert base.data.name == "quickstart" and base.encoder.name == "tiny"
    assert base.experiment_name == "quickstart" and base.eval.sampling.k == 2
    paper = _compose(["experiment=paper"])
    p = paper.model.policy
    assert (p.n_layers, p.n_heads, p.d_model, p.d_ff) == (12, 8, 384, 1024)
    assert paper.encoder.name == "dinov2_vitb14_reg" and paper.encoder.pretrained
    assert paper.data.context_length == 8 and paper.data.batch_size == 16
    assert paper.trainer.max_epochs == 20 and paper.eval.sampling.k == 2
    assert paper.model.optimizer.lr == 1e-4 and paper.model.optimizer.weight_decay == 0.01
    assert _compose(["experiment=baseline_gru"]).model.policy._target_.endswith("BCGRU")


@pytest.mark.parametrize(
    ("experiment", "key", "values"),
    [
        ("ablate_topk", "eval.sampling.k", "1,2,3,4"),
        ("ablate_context", "data.context_length", "2,4,8,16"),
        ("ablate_decoder", "model.policy.n_layers", "3,6,12"),
    ],
)
def test_ablations_declare_their_sweeps(experiment, key, values):
    cfg = _compose([f"experiment={experiment}"], hydra=True)
    assert str(cfg.hydra.sweeper.params[key]) == values
