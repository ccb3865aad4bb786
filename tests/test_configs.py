"""Every config of every app composes; experiments select what they say; interpolations resolve."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

import ignav.utils.run_dirs  # noqa: F401  (registers the run-directory resolvers)

CONF = Path(__file__).parents[1] / "conf"
APPS = ("train", "evaluate", "collect", "features")
TRAIN_GROUPS = (
    "model", "trainer", "logger", "callbacks", "eval", "data", "datamodule", "encoder", "goal"
)  # fmt: skip
# The experiments each app accepts with `+experiment=<name>`: evaluate has no model or encoder
# group, so only experiments that change no group reach it.
APP_EXPERIMENTS = {"train": "all", "evaluate": ("ablate_topk",)}


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


def _compose(overrides=(), hydra=False, app="train"):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(app, overrides=list(overrides), return_hydra_config=hydra)


def _resolved(cfg) -> dict:
    HydraConfig().set_config(cfg)
    cfg.paths.output_dir = "/tmp/run"  # what hydra.runtime.output_dir would be
    del cfg.hydra
    return OmegaConf.to_container(cfg, resolve=True)


def _app_overrides():
    cases = [(app, f"{g}={o}") for app in ("collect", "features", "evaluate") for g in
             ("data", "sim") for o in _options(g)]  # fmt: skip
    cases += [("train", f"{g}={o}") for g in TRAIN_GROUPS for o in _options(g)]
    for app, names in APP_EXPERIMENTS.items():
        names = _options("experiment") if names == "all" else names
        cases += [(app, f"+experiment={name}") for name in names]
    return cases


@pytest.mark.parametrize(("app", "override"), _app_overrides(), ids=str)
def test_every_app_composes_with_every_option(app, override):
    resolved = _resolved(_compose([override], hydra=True, app=app))
    if app == "train":
        assert resolved["model"]["context_length"] == resolved["datamodule"]["context_length"]
        assert resolved["datamodule"]["dir"] == resolved["data"]["dir"]


@pytest.mark.parametrize("app", APPS)
def test_every_app_shares_one_hydra_convention(app):
    cfg = _compose(hydra=True, app=app)
    assert cfg.task_name == app
    h = cfg.hydra
    assert h.job.chdir is False
    HydraConfig().set_config(cfg)
    run_dir = OmegaConf.to_container(h.run, resolve=True)["dir"]
    assert run_dir.startswith(f"./outputs/{app}/runs/")
    assert h.sweep.dir.startswith(f"./outputs/{app}/multiruns/")
    assert OmegaConf.to_container(h.sweep)["subdir"] == "${hydra.job.num}"


def test_only_train_resumes_into_a_run_directory(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text("{}\n")
    ckpt = run / "checkpoints" / "last.ckpt"
    for app, expect_run in (("train", True), ("evaluate", False)):
        cfg = _compose([f"ckpt_path={ckpt}"], hydra=True, app=app)
        HydraConfig().set_config(cfg)
        assert (
            OmegaConf.to_container(cfg.hydra.run, resolve=True)["dir"] == str(run)
        ) is expect_run
        assert cfg.hydra.output_subdir.startswith(".hydra/resume-") is expect_run


@pytest.mark.parametrize("launcher", ["basic", "joblib", "joblib_local", "slurm"])
def test_hydra_launcher_configs_compose(launcher):
    cfg = _compose([f"hydra/launcher={launcher}"], hydra=True)
    assert cfg.hydra.launcher._target_.startswith("hydra")


@pytest.mark.parametrize("name", [p.stem for p in CONF.glob("*.yaml")])
def test_every_primary_config_composes(name):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(name, return_hydra_config=True)
    assert "paths" in cfg and cfg.task_name == name


def test_evaluate_has_one_name_per_setting():
    cfg = _compose(app="evaluate")
    for second_name in ("sampling", "seed", "batch_size", "context_length", "bootstrap"):
        assert second_name not in cfg, f"evaluate.yaml repeats eval.* as `{second_name}`"
    assert cfg.eval.sampling.k == 2 and cfg.eval.online.seed == 0


def test_data_is_the_dataset_spec_and_datamodule_the_windows():
    for name in _options("data"):
        data = _compose([f"data={name}"]).data
        assert {"name", "dir", "image_size", "scenes", "episodes_per_category", "expert"} <= set(
            data
        )
        assert "datamodule" not in data and "batch_size" not in data


def test_defaults_are_the_quickstart_and_paper_is_the_paper():
    base = _compose()
    assert base.data.name == "quickstart" and base.encoder.name == "fused_cnn_gridhouse"
    assert base.encoder.pretrained and not base.encoder.get("trainable", False)
    assert _compose(["+experiment=quickstart"]).encoder == base.encoder
    assert _compose(["+experiment=quickstart_tiny"]).encoder.name == "tiny"
    assert base.experiment_name == "quickstart" and base.eval.sampling.k == 2
    paper = _compose(["+experiment=paper"])
    p = paper.model.policy
    assert (p.n_layers, p.n_heads, p.d_model, p.d_ff) == (12, 8, 384, 1024)
    assert paper.encoder.name == "dinov2_vitb14_reg" and paper.encoder.pretrained
    assert paper.datamodule.context_length == 8 and paper.datamodule.batch_size == 16
    assert paper.trainer.max_epochs == 20 and paper.eval.sampling.k == 2
    assert paper.model.optimizer.lr == 1e-4 and paper.model.optimizer.weight_decay == 0.01
    assert _compose(["+experiment=baseline_gru"]).model.policy._target_.endswith("BCGRU")
    assert _compose(["+experiment=smoke"]).datamodule.batch_size == 4
    assert list(_compose(["+experiment=privileged_in_view"]).model.inputs) == ["goal_pose_in_view"]


def _goal(cfg) -> tuple:
    return list(cfg.model.inputs), cfg.eval.goal_source, cfg.eval.stop


TRACKER = (["goal_pose_in_view"], "tracker", "tracking")  # privileged train, camera-only test
IMAGE = ([], None, "sample")  # the goal image only, the policy's own STOP


def test_the_default_trains_privileged_and_tests_on_the_tracker_and_goal_image_is_the_image_alone():
    assert _goal(_compose()) == TRACKER
    assert _goal(_compose(["+experiment=quickstart"])) == TRACKER
    assert _goal(_compose(["+experiment=privileged_tracker"])) == TRACKER
    assert _goal(_compose(["goal=image"])) == IMAGE
    # sweeps and the GRU baseline are the default recipe with one thing changed
    for name in ("ablate_topk", "ablate_context", "memory", "baseline_gru"):
        assert _goal(_compose([f"+experiment={name}"])) == TRACKER, name
    # the image path's experiments, and those that set their own inputs, name goal=image
    for name in ("smoke", "paper", "quickstart_tiny", "e2e_fused_cnn", "features_fused_cnn"):
        assert _goal(_compose([f"+experiment={name}"])) == IMAGE, name
    assert _goal(_compose(["+experiment=privileged"])) == (["goal_pose"], None, "sample")
    assert _goal(_compose(["+experiment=bump_sensor"])) == (["collided"], None, "sample")
    assert _goal(_compose(["+experiment=camera_tracked"])) == (["goal_tracked"], None, "tracking")
    # the command line's goal= wins over an experiment's
    assert _goal(_compose(["+experiment=privileged_tracker", "goal=image"])) == IMAGE
    assert _goal(_compose(["+experiment=smoke", "goal=tracker"])) == TRACKER


@pytest.mark.parametrize(
    ("app", "experiment"),
    [("features", "features_fused_cnn"), ("features", "e2e_fused_cnn"), ("dagger", "smoke"),
     ("dagger", "privileged"), ("dagger", "privileged_tracker"), ("evaluate", "privileged_tracker"),
     ("collect", "privileged")],
)  # fmt: skip
def test_an_experiments_goal_composes_in_every_app_that_takes_it(app, experiment):
    cfg = _compose([f"+experiment={experiment}"], app=app)
    assert cfg.experiment_name == experiment
    if app == "dagger":  # DAgger keeps the goal image unless the experiment says otherwise
        assert _goal(_compose(app="dagger")) == IMAGE
        want = {"smoke": IMAGE, "privileged": (["goal_pose"], None, "sample")}.get(
            experiment, TRACKER
        )
        assert _goal(cfg) == want


@pytest.mark.parametrize(
    ("app", "experiment", "key", "values"),
    [
        ("train", "ablate_topk", "eval.sampling.k", "1,2,3,4"),
        ("evaluate", "ablate_topk", "eval.sampling.k", "1,2,3,4"),
        ("train", "ablate_context", "datamodule.context_length", "2,4,8,16"),
        ("train", "ablate_decoder", "model.policy.n_layers", "3,6,12"),
    ],
)
def test_ablations_declare_their_sweeps(app, experiment, key, values):
    cfg = _compose([f"+experiment={experiment}"], hydra=True, app=app)
    assert str(cfg.hydra.sweeper.params[key]) == values


@pytest.mark.parametrize(
    ("name", "encoder", "size"),
    [
        ("e2e_fused_cnn", "fused_cnn", 64),
        ("e2e_fused_cnn_aug", "fused_cnn", 64),
        ("e2e_tiny", "tiny", 56),
    ],
)
def test_end_to_end_experiments_train_the_encoder_from_images(name, encoder, size):
    cfg = _resolved(_compose([f"+experiment={name}"], hydra=True))
    assert cfg["experiment_name"] == name and cfg["encoder"]["name"] == encoder
    assert cfg["encoder"]["trainable"] is True and cfg["encoder"]["dtype"] in ("fp32", "auto")
    assert cfg["datamodule"]["source"] == "images"
    assert cfg["encoder"]["image_size"] == cfg["datamodule"]["image_size"] == size
    assert cfg["model"]["encoder"] == cfg["encoder"]  # the module builds what the config says
    augment = cfg["encoder"]["augment"]
    on = name.endswith("_aug")
    assert bool(augment["shift"] or augment["brightness"]) is on
    # The same experiment composes with the study data, as the measurement runs it.
    study = _compose([f"+experiment={name}", "data=study"])
    assert study.data.name == "study" and study.datamodule.source == "images"


def test_frozen_encoders_read_cached_features_and_augment_nothing():
    for name in _options("encoder"):
        enc = _compose([f"encoder={name}"]).encoder
        assert enc.trainable is False, name
        assert not any(enc.augment[k] for k in ("shift", "brightness", "contrast", "saturation"))
    cfg = _compose(["+experiment=features_fused_cnn"])
    assert cfg.encoder.name == "fused_cnn" and cfg.datamodule.source == "features"


def test_two_runs_started_in_the_same_second_get_two_run_directories(tmp_path):
    from ignav.utils.run_dirs import fresh_run_dir, run_dir_of

    stamp = str(tmp_path / "runs" / "2026-12-24_05-43-49")
    assert run_dir_of(None, stamp) == stamp  # free: the stamp itself, every time in this process
    Path(stamp).mkdir(parents=True)
    assert run_dir_of(None, stamp) == stamp
    other = str(tmp_path / "runs" / "2026-12-24_05-43-50")
    Path(other).mkdir()
    (Path(other + "-2")).mkdir()
    assert fresh_run_dir(other) == other + "-3"  # another process took it (and its -2)
    assert run_dir_of("null", other) == other + "-3"
