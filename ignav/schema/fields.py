"""How a structured config group states a setting once: `setting(default, type, ...)` on a field.

A group is a dataclass whose leaves are `setting(...)` fields (the default, the type and bounds of
`ignav.schema.rules.Rule`, a short `what` for messages, a longer `doc` for readers) and whose inner
nodes are `group(Cls, doc)` fields. From that one statement come the Hydra ConfigStore node (the
defaults `--cfg job` shows), the app's rule table (`rules_of`), the refusal of an unknown key that
names the nearest valid one (`unknown_problem`, `check_known`) and the settings a library reads
(`settle`: a partial mapping over the defaults, as the dataclass).

Leaves are typed `Any` for OmegaConf, so a value stays as written (an int stays an int) and a bad one
reaches the rule's one-line message instead of an OmegaConf validation error.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
from collections.abc import Iterator, Mapping
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ignav.errors import IgnavError
from ignav.schema.rules import Rule, show


def setting(
    default: Any, type: str | None, what: str = "", doc: str = "", checked_by: str = "", **rule
) -> Any:
    """A leaf: its default, its `Rule` (type, ge/gt/le, choices, special, nullable, example,
    check; the key comes from where it sits), `what` it means (in messages) and its `doc`.
    `type=None` with `checked_by`: the library that takes the value checks it (its one message
    and range), so the schema states no rule of its own."""
    if (type is None) != bool(checked_by):
        raise ValueError("a setting has a type, or names what checks it (checked_by)")
    meta = {
        "rule": None if type is None else {"type": type, "what": what, **rule},
        "doc": (doc or what) + (f" (checked by {checked_by})" if checked_by else ""),
    }
    if isinstance(default, list | dict):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def group(cls: type, doc: str = "") -> Any:
    """An inner node: the group `cls` at its defaults."""
    return dataclasses.field(default_factory=cls, metadata={"doc": doc})


def _children(cls: type) -> Iterator[tuple[str, dataclasses.Field, type | None]]:
    """(name, field, inner group class or None for a leaf) per field of `cls`."""
    for f in dataclasses.fields(cls):
        inner = f.default_factory if "rule" not in f.metadata else None
        yield f.name, f, inner if dataclasses.is_dataclass(inner) else None


def rules_of(cls: type, prefix: str) -> tuple[Rule, ...]:
    """The `Rule` of every leaf under `prefix` (e.g. `eval.stop_detector.threshold`), in order."""
    out: list[Rule] = []
    for name, f, inner in _children(cls):
        key = f"{prefix}.{name}"
        if inner:
            out.extend(rules_of(inner, key))
        elif f.metadata["rule"] is not None:
            out.append(Rule(key, **f.metadata["rule"]))
    return tuple(out)


def checked_elsewhere(cls: type, prefix: str) -> list[str]:
    """The leaves without a rule here: the library that takes each value checks it."""
    out: list[str] = []
    for name, f, inner in _children(cls):
        key = f"{prefix}.{name}"
        if inner:
            out.extend(checked_elsewhere(inner, key))
        elif f.metadata["rule"] is None:
            out.append(key)
    return out


def keys_of(cls: type, prefix: str) -> list[str]:
    """Every dotted key of the group, inner nodes included."""
    out: list[str] = []
    for name, _, inner in _children(cls):
        out.append(f"{prefix}.{name}")
        if inner:
            out.extend(keys_of(inner, f"{prefix}.{name}"))
    return out


def docs_of(cls: type, prefix: str) -> dict[str, str]:
    """key -> what it means, for every key of the group."""
    out: dict[str, str] = {}
    for name, f, inner in _children(cls):
        out[f"{prefix}.{name}"] = f.metadata.get("doc", "")
        if inner:
            out.update(docs_of(inner, f"{prefix}.{name}"))
    return out


def _node_class(cls: type, parts: list[str]) -> type | None:
    """The group class at the dotted path `parts` below `cls` (None: not an inner node)."""
    for part in parts:
        inner = dict((n, i) for n, _, i in _children(cls)).get(part)
        if inner is None:
            return None
        cls = inner
    return cls


def unknown_problem(cls: type, prefix: str, node: str, names: list[str]) -> str:
    """'unknown eval.stop_detector setting(s) ['thresh']; did you mean
    eval.stop_detector.threshold?' for unknown `names` of the node `node` (a key of the group)."""
    valid = keys_of(cls, prefix)
    name = sorted(names)[0]
    siblings = [k.rpartition(".")[2] for k in valid if k.rpartition(".")[0] == node]
    # The nearest among the node's own settings, else the setting of that name elsewhere.
    close = [f"{node}.{c}" for c in difflib.get_close_matches(name, siblings, n=1, cutoff=0.6)]
    if not close:
        by_name = {k.rpartition(".")[2]: k for k in reversed(valid)}
        close = [by_name[c] for c in difflib.get_close_matches(name, list(by_name), 1, 0.75)]
    if close:
        hint = f"did you mean {close[0]}?"
    else:
        hint = f"{node} has " + (" | ".join(siblings) if siblings else "no settings below it")
    return f"unknown {node} setting(s) {sorted(names)}; {hint}"


def check_known(cls: type, prefix: str, given: Mapping | None, node: str | None = None) -> None:
    """IgnavError (one line, naming the nearest valid key) for the first key of the nested mapping
    `given` that the group lacks."""
    node = node or prefix
    if not isinstance(given, Mapping | DictConfig):
        return
    inner_cls = _node_class(cls, node.split(".")[1:])
    names = dict((n, i) for n, _, i in _children(inner_cls)) if inner_cls else {}
    keys = list(given.keys())  # (not the values: a `???` one raises when read)
    unknown = [str(k) for k in keys if str(k) not in names]
    if unknown:
        raise IgnavError(unknown_problem(cls, prefix, node, unknown))
    for k in keys:
        if names[str(k)] is not None:
            check_known(cls, prefix, given[k], f"{node}.{k}")


def override_problem(cls: type, prefix: str, arg: str) -> str | None:
    """The problem with a command-line `key=value` (or `+key=value`, `++key=value`) under `prefix`
    whose key the group lacks (None when it has the key, or the argument is not under `prefix`)."""
    if arg.startswith(("-", "~")) or "=" not in arg:
        return None
    key = arg.partition("=")[0].lstrip("+")
    if key != prefix and not key.startswith(prefix + "."):
        return None
    if key == prefix or key in keys_of(cls, prefix):
        return None
    node, _, name = key.rpartition(".")
    while node != prefix and node not in keys_of(cls, prefix):  # the deepest node that exists
        node, _, name = node.rpartition(".")
    if _node_class(cls, node.split(".")[1:]) is None:  # below a leaf (eval.stop.x=1)
        return f"{arg} is not valid: {node} is one setting, with no settings below it"
    return f"{arg} is not valid: {unknown_problem(cls, prefix, node, [name])}"


def settle(cls: type, prefix: str, given: Any = None) -> Any:
    """The group's settings as a `cls` object: `given` (a nested mapping or DictConfig, possibly
    partial; None: all defaults) over the defaults; IgnavError for an unknown key. The values
    themselves are checked where they are used and by the app's rule table."""
    if isinstance(given, DictConfig):
        given = OmegaConf.to_container(given, resolve=True)
    given = _without_null_groups(cls, prefix, given or {})
    check_known(cls, prefix, given)
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), given))


def _without_null_groups(cls: type, node: str, given: Any) -> Any:
    """`given` without the inner groups given as None (a caller's "not given": the defaults);
    IgnavError for an inner group given as something other than a mapping."""
    if not isinstance(given, Mapping):
        return given
    inner = {n: i for n, _, i in _children(cls) if i is not None}
    out = {}
    for k, v in given.items():
        if k in inner and v is None:
            continue
        if k in inner and not isinstance(v, Mapping):
            names = " | ".join(n for n, _, _ in _children(inner[k]))
            raise IgnavError(
                f"{node}.{k}={show(v)} is not valid: {node}.{k} is a group of settings ({names})"
            )
        out[k] = _without_null_groups(inner[k], f"{node}.{k}", v) if k in inner else v
    return out


def as_dict(node: Any) -> dict:
    """A settled group node as a plain dict (what the libraries below the schema read)."""
    return dataclasses.asdict(node)


__all__ = [
    "as_dict",
    "check_known",
    "checked_elsewhere",
    "docs_of",
    "group",
    "keys_of",
    "override_problem",
    "rules_of",
    "setting",
    "settle",
    "unknown_problem",
]
