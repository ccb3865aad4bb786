"""The structured config groups: each setting's type, range, default and meaning, stated once.

A group is a dataclass of `ignav.schema.fields.setting` fields, registered in Hydra's ConfigStore:
`eval` (`ignav.schema.eval.EvalConfig`) as `eval/default`, the option the apps' defaults lists name
(the group has no YAML file); `data` (`ignav.schema.data.DataConfig`) as `data/schema`, which each
dataset option (`conf/data/<name>.yaml`) extends with its own values. Importing this package
registers them; every composition goes through a
module that imports it (`ignav.utils.run_dirs`, `ignav.training`, ...). From the same fields come the
apps' rule tables (`ignav.config_schema`), the refusal of an unknown key naming the nearest valid
one, on the command line (`override_problem`) and in a mapping (`settle`), and the settings a
library reads (`settle(EvalConfig, "eval", cfg.eval)`).
"""

from __future__ import annotations

from hydra.core.config_store import ConfigStore

from ignav.schema.data import DataConfig
from ignav.schema.eval import EvalConfig
from ignav.schema.fields import override_problem, rules_of, settle

# group name -> its dataclass, and the name of its ConfigStore node (`<group>/<node>`).
GROUPS: dict[str, type] = {"eval": EvalConfig, "data": DataConfig}
NODES: dict[str, str] = {"eval": "default", "data": "schema"}


def register() -> None:
    """Store every structured group in Hydra's ConfigStore (idempotent)."""
    store = ConfigStore.instance()
    for name, cls in GROUPS.items():
        store.store(group=name, name=NODES[name], node=cls)


def command_line_problem(args: list[str]) -> str | None:
    """The problem with the first command-line override that names a key no structured group has
    (`eval.stpo=sample`), naming the nearest valid key; None when every such key exists."""
    for arg in args:
        for name, cls in GROUPS.items():
            why = override_problem(cls, name, arg)
            if why:
                return why
    return None


register()

__all__ = [
    "GROUPS",
    "NODES",
    "DataConfig",
    "EvalConfig",
    "command_line_problem",
    "register",
    "rules_of",
    "settle",
]
