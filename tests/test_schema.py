"""The structured config groups (ignav.schema): each setting stated once, a typo'd key refused in one
line naming the nearest valid key, a partial group settled over the defaults."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf
from test_architecture import imports_of, module_names

from ignav.agent import check_stop_settings, eval_settings, settings_of
from ignav.config_schema import SCHEMAS, validate_app
from ignav.errors import IgnavError
from ignav.schema import GROUPS, DataConfig, EvalConfig, command_line_problem, rules_of, settle
from ignav.schema.fields import checked_elsewhere, docs_of, keys_of
from ignav.utils.run_dirs import unknown_option

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"


def _compose(app: str, overrides=()):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(app, overrides=list(overrides))


def _leaves(node, prefix: str) -> list[str]:
    out = []
    for key, value in node.items():
        name = f"{prefix}.{key}"
        out += _leaves(value, name) if hasattr(value, "items") else [name]
    return out


# ---------------------------------------------------------------------------- stated once
@pytest.mark.parametrize("app", ["train", "evaluate", "dagger"])
def test_the_eval_group_is_the_dataclass_alone(app):
    # No YAML restates it: Hydra composes the ConfigStore node, with the dataclass's defaults.
    assert not (CONF / "eval").exists()
    assert "default.yaml" in ConfigStore.instance().repo["eval"]
    cfg = _compose(app)
    expected = dataclasses.asdict(EvalConfig())
    if app == "train":  # the goal group's default (conf/goal/tracker.yaml) sets its eval keys
        expected.update(OmegaConf.to_container(OmegaConf.load(CONF / "goal" / "tracker.yaml").eval))
        assert expected["goal_source"] == "tracker" and expected["stop"] == "tracking"
    assert OmegaConf.to_container(cfg.eval) == expected
    # Every leaf has its rule, or the library that takes it checks it (sampling: TopKSampling's
    # message), and says what it means.
    keys = [r.key for r in rules_of(EvalConfig, "eval")]
    elsewhere = checked_elsewhere(EvalConfig, "eval")
    assert elsewhere == ["eval.sampling.k", "eval.sampling.temperature"]
    assert sorted(keys + elsewhere) == sorted(_leaves(cfg.eval, "eval"))
    assert set(keys) <= {r.key for r in SCHEMAS["evaluate"]}
    assert all(docs_of(EvalConfig, "eval").values())


DATA_OPTIONS = sorted(p.stem for p in (CONF / "data").glob("*.yaml"))


@pytest.mark.parametrize("option", DATA_OPTIONS)
def test_each_dataset_option_extends_the_data_schema_and_states_only_its_own_values(option):
    cfg = _compose("collect", [f"data={option}"])
    keys = [r.key for r in rules_of(DataConfig, "data")]
    assert checked_elsewhere(DataConfig, "data") == []
    assert sorted(keys) == sorted(_leaves(cfg.data, "data"))  # every key checked, no other key
    assert set(keys) <= {r.key for r in SCHEMAS["collect"]}
    assert all(docs_of(DataConfig, "data").values())
    # What an option sets is its own: a shared default is not restated (the schema holds it).
    defaults = OmegaConf.structured(DataConfig)
    mine = OmegaConf.load(CONF / "data" / f"{option}.yaml")
    for key in _leaves(mine, "data"):
        if key != "data.defaults":
            default = OmegaConf.select(defaults, key[5:], throw_on_missing=False)
            assert default is None or OmegaConf.select(mine, key[5:]) != default, key


def test_the_data_schema_node_is_no_option():
    assert unknown_option(CONF, ["data=schema"]).startswith("data=schema is not valid")


def test_every_composing_module_registers_the_groups_first():
    """A module that composes a config itself imports ignav.schema (directly or through ignav
    modules), so the ConfigStore holds the structured groups before Hydra looks for them."""
    sources = {name: path.read_text() for name, path in module_names().items()}
    known = set(sources)

    def reaches_schema(source: str, seen: set[str]) -> bool:
        for target, _ in imports_of(source, known):
            if target == "ignav.schema" or target.startswith("ignav.schema."):
                return True
            if target in sources and target not in seen:
                seen.add(target)
                if reaches_schema(sources[target], seen):
                    return True
        return False

    scripts = sorted((ROOT / "experiments").rglob("*.py"))
    files = {**{n: sources[n] for n in sources}, **{str(p): p.read_text() for p in scripts}}
    composing = [n for n, s in files.items() if "initialize_config_dir(" in s]
    assert composing  # the scan sees them
    assert [n for n in composing if not reaches_schema(files[n], set())] == []


# ---------------------------------------------------------------------------- unknown keys
@pytest.mark.parametrize(
    ("arg", "message"),
    [
        ("eval.stpo=sample", "eval.stpo=sample is not valid: unknown eval setting(s) ['stpo']; "
         "did you mean eval.stop?"),
        ("+eval.stop_probb=0.3", "+eval.stop_probb=0.3 is not valid: unknown eval setting(s) "
         "['stop_probb']; did you mean eval.stop_prob?"),
        ("eval.stop_detector.treshold=0.7", "eval.stop_detector.treshold=0.7 is not valid: unknown "
         "eval.stop_detector setting(s) ['treshold']; did you mean eval.stop_detector.threshold?"),
        ("eval.onlin.seed=3", "eval.onlin.seed=3 is not valid: unknown eval setting(s) ['onlin']; "
         "did you mean eval.online?"),
        ("eval.stop.x=1", "eval.stop.x=1 is not valid: eval.stop is one setting, with no settings "
         "below it"),
        ("eval.sampling.qqq=1", "eval.sampling.qqq=1 is not valid: unknown eval.sampling "
         "setting(s) ['qqq']; eval.sampling has k | temperature"),
        ("data.scenes.trian.count=3", "data.scenes.trian.count=3 is not valid: unknown data.scenes "
         "setting(s) ['trian']; did you mean data.scenes.train?"),
        ("data.expert.stop_regoin.kind=region", "data.expert.stop_regoin.kind=region is not valid: "
         "unknown data.expert setting(s) ['stop_regoin']; did you mean data.expert.stop_region?"),
        ("data.imagesize=64", "data.imagesize=64 is not valid: unknown data setting(s) "
         "['imagesize']; did you mean data.image_size?"),
    ],
)  # fmt: skip
def test_an_unknown_key_on_the_command_line_names_the_nearest_valid_one(arg, message):
    assert command_line_problem(["ckpt_path=x", arg]) == message


@pytest.mark.parametrize(
    "arg",
    ["eval.sampling.k=1,2", "eval.stop_detector.path=null", "eval=default", "~eval.stop",
     "evaluation.x=1", "datamodule.x=3", "-m", "eval.tracking={radius: 1}", "data=smoke",
     "data.scenes.train.count=3", "+data.expert.stop_region.kind=region"],
)  # fmt: skip
def test_known_keys_and_other_arguments_pass(arg):
    assert command_line_problem([arg]) is None


def test_a_key_added_past_the_command_line_check_is_refused_by_the_app_check():
    cfg = _compose("evaluate", ["++eval.stpo=1"])  # Hydra adds it to the structured node
    with pytest.raises(IgnavError, match=r"^unknown eval setting\(s\) \['stpo'\]; did you mean"):
        validate_app(cfg, "evaluate")


ENV = {**os.environ, "PYTHONPATH": str(ROOT), "WANDB_MODE": "offline", "CUDA_VISIBLE_DEVICES": ""}


@pytest.mark.parametrize("module", ["ignav.evaluate", "ignav.train"])
def test_apps_refuse_a_typod_eval_key_in_one_line_and_write_nothing(tmp_path, module):
    proc = subprocess.run(
        [sys.executable, "-m", module, f"paths.root_dir={tmp_path}", "eval.stpo=sample"],
        env=ENV, capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [
        "error: eval.stpo=sample is not valid: unknown eval setting(s) ['stpo']; "
        "did you mean eval.stop?"
    ]
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- settling
def test_a_partial_group_takes_the_defaults_for_the_rest():
    ev = settings_of({"stop": "prob", "stop_head": {"tau": 0.5}})
    default = EvalConfig()
    assert isinstance(ev, EvalConfig) and ev.stop == "prob"
    assert ev.stop_head.tau == 0.5 and ev.stop_head.n == default.stop_head.n
    assert ev.sampling == default.sampling and ev.online == default.online
    assert settings_of(None) == default == settings_of(OmegaConf.create({}))
    assert settings_of({"stop_detector": None}) == default  # a group given as None: its defaults
    with pytest.raises(IgnavError, match=r"^eval\.sampling=3 is not valid: eval\.sampling is a "
                       r"group of settings \(k \| temperature\)$"):  # fmt: skip
        settings_of({"sampling": 3})
    # Values stay as written (an int stays an int); the rules check them, not OmegaConf.
    assert settings_of({"stop_prob": 1}).stop_prob == 1
    assert type(settings_of({"stop_prob": 1}).stop_prob) is int


def test_a_typod_key_in_a_mapping_names_the_nearest_valid_one():
    with pytest.raises(IgnavError, match=r"^unknown eval setting\(s\) \['stpo'\]; did you mean "
                       r"eval\.stop\?$"):  # fmt: skip
        check_stop_settings({"stpo": "argmax"})
    with pytest.raises(IgnavError, match=r"unknown eval\.tracking setting\(s\) \['raduis'\]; did "
                       r"you mean eval\.tracking\.radius\?"):  # fmt: skip
        settle(EvalConfig, "eval", {"tracking": {"raduis": 1.0}})


def test_loose_settings_land_where_the_group_keeps_them():
    given = eval_settings(k=1, context_length=4, seed=3, stop="argmax", stop_prob=None)
    assert given == {"sampling": {"k": 1}, "online": {"context_length": 4, "seed": 3},
                     "stop": "argmax"}  # fmt: skip
    ev = settings_of(given)
    assert (ev.sampling.k, ev.online.context_length, ev.online.seed) == (1, 4, 3)
    assert ev.sampling.temperature == EvalConfig().sampling.temperature


def test_structured_groups_are_named_once():
    assert {"eval": EvalConfig, "data": DataConfig} == GROUPS
    keys = keys_of(EvalConfig, "eval")
    assert len(keys) == len(set(keys)) and "eval.stop_detector.scan_cooldown" in keys
    # The dataclass' fields are the only place a default lives: no YAML under conf/ names an
    # eval setting except as an override (experiments) or an interpolation (callbacks).
    for path in CONF.rglob("*.yaml"):
        tree = OmegaConf.load(path)
        if "eval" in tree and "# @package _global_" not in path.read_text():
            pytest.fail(f"{path} restates the eval group")


def test_a_dataset_option_without_a_mandatory_value_is_refused_in_one_line(tmp_path):
    # An option of the data group must give its scene ranges (no default): a user's own option that
    # forgets one is named, the fix shown.
    conf = tmp_path / "conf"
    shutil.copytree(CONF, conf, symlinks=True)
    (conf / "data" / "mine.yaml").write_text(
        "defaults:\n  - schema\n  - _self_\nname: mine\nscenes:\n  train: {seed_start: 0, count: 2}\n"
        "  val: {seed_start: 100000}\n  test: {seed_start: 200000, count: 1}\n"
        "episodes_per_category: {train: 1, val: 1, test: 1}\n"
    )
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose("collect", overrides=["data=mine"])
    with pytest.raises(IgnavError) as info:
        validate_app(cfg, "collect")
    assert str(info.value) == (
        "data.scenes.val.count is not set: this config has no default for it; give it "
        "(e.g. data.scenes.val.count=2)"
    )


def test_the_callbacks_take_the_eval_defaults_for_what_they_are_not_given(tmp_path):
    from ignav.callbacks.online_eval import OnlineEvalCallback
    from ignav.callbacks.video import RolloutVideoCallback

    default, episodes = EvalConfig(), str(tmp_path / "val.json.gz")  # read only when rolling out
    cb = OnlineEvalCallback(episodes)
    assert settings_of(cb.eval) == default
    assert (cb.batch_size, cb.seed) == (default.online.batch_size, default.online.seed)
    cb = OnlineEvalCallback(episodes, k=1, seed=3, stop="head", stop_head={"tau": 0.5})
    ev = settings_of(cb.eval)
    assert (ev.sampling.k, ev.online.seed, cb.seed, ev.stop) == (1, 3, 3, "head")
    assert (ev.stop_head.tau, ev.stop_head.n) == (0.5, default.stop_head.n)
    assert RolloutVideoCallback(episodes, str(tmp_path)).seed == default.online.seed
    with pytest.raises(
        IgnavError, match=r"unknown eval\.stop_detector setting\(s\) \['treshold'\]"
    ):
        OnlineEvalCallback(episodes, stop_detector={"treshold": 0.5})
