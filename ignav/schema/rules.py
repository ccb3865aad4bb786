"""`Rule`: what one config key accepts, and `validate`: one `error:` line for the first rule broken.

A rule names a dotted key (a `*` segment stands for every child of a node), the type, the bounds or
allowed values, whether null is allowed, and what the key means, so the message names the key, the
bad value and the fix. The structured groups (`ignav.schema.fields.setting`) state their rules on
their fields; `ignav.config_schema` gathers each app's table.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ignav.errors import IgnavError

_ABSENT = object()


@dataclass(frozen=True)
class Rule:
    """What one config key accepts.

    Args:
        key: dotted key; a `*` segment matches every child (e.g. `data.scenes.*.count`).
        type: "int", "float" (ints accepted), "str", "bool" or "list".
        ge / gt / le: inclusive lower, exclusive lower, inclusive upper bound (numbers).
        choices: the allowed values (any type), checked after `type`.
        special: values accepted besides the typed ones (e.g. "auto" for a worker count).
        nullable: null is accepted (say what it means in `what`).
        what: what the key means / what null means, shown in the message.
        example: a valid value for the fix (`key=example`).
        when: the rule applies only when this is true of the whole config.
        check: an extra test of an accepted value; returns a problem (str) or None.
    """

    key: str
    type: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    choices: tuple | None = None
    special: tuple = ()
    nullable: bool = False
    what: str = ""
    example: Any = None
    when: Callable[[Any], bool] | None = None
    check: Callable[[Any], str | None] | None = None

    def expected(self) -> str:
        """'an integer >= 1, or auto', for the message."""
        if self.choices is not None:
            text = "one of " + " | ".join(show(c) for c in self.choices)
        else:
            text = {
                "int": "an integer",
                "float": "a number",
                "str": "a string",
                "bool": "true or false",
                "list": "a list",
            }[self.type]
            bounds = [
                f"{op} {show(v)}"
                for op, v in ((">=", self.ge), (">", self.gt), ("<=", self.le))
                if v is not None
            ]
            if bounds:
                text += " " + " and ".join(bounds)
        extra = [show(v) for v in self.special] + (["null"] if self.nullable else [])
        return text + (", or " + " or ".join(extra) if extra else "")


def show(value) -> str:
    """A value as the user writes it on the command line."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return value if value else "''"
    if isinstance(value, list | tuple) or type(value).__name__ == "ListConfig":
        return "[" + ", ".join(show(v) for v in value) + "]"
    return repr(value) if not hasattr(value, "_metadata") else str(value)


def _type_ok(rule: Rule, value) -> bool:
    if isinstance(value, bool):
        return rule.type == "bool"
    if rule.type == "int":
        return isinstance(value, int)
    if rule.type == "float":
        return isinstance(value, int | float) and math.isfinite(value)
    if rule.type == "str":
        return isinstance(value, str)
    if rule.type == "bool":
        return False
    if rule.type == "list":
        return isinstance(value, list | tuple) or type(value).__name__ == "ListConfig"
    raise ValueError(f"unknown rule type {rule.type!r} for {rule.key}")


def problem(rule: Rule, value) -> str | None:
    """Why `value` breaks `rule` (None if it does not)."""
    if value is None and rule.nullable:
        return None
    if value in rule.special and not isinstance(value, bool):
        return None
    if not _type_ok(rule, value):
        return f"expected {rule.expected()}"
    if rule.choices is not None and value not in rule.choices:
        return f"expected {rule.expected()}"
    if rule.type in ("int", "float"):
        too_small = (rule.ge is not None and value < rule.ge) or (
            rule.gt is not None and value <= rule.gt
        )
        if too_small or (rule.le is not None and value > rule.le):
            return f"expected {rule.expected()}"
    return rule.check(value) if rule.check else None


NOT_SET = "???"  # OmegaConf's mark of a mandatory value not given (a structured group's field)


def _is_missing(node, name: str) -> bool:
    from omegaconf import DictConfig, OmegaConf

    # `name in node` is False for a missing value; its keys still hold it.
    return (
        isinstance(node, DictConfig)
        and name in set(node.keys())
        and OmegaConf.is_missing(node, name)
    )


def _lookup(cfg, key: str) -> list[tuple[str, Any]]:
    """(concrete key, value) pairs for a dotted key with optional `*` segments; [] if absent."""
    found = [("", cfg)]
    for segment in key.split("."):
        nxt = []
        for prefix, node in found:
            if not hasattr(node, "keys") or node is None:
                continue
            names = [str(k) for k in node] if segment == "*" else [segment]
            for name in names:
                if _is_missing(node, name):  # `???`: a value the config must give
                    nxt.append((f"{prefix}{name}.", NOT_SET))
                    continue
                try:
                    value = node.get(name, _ABSENT)
                except Exception as err:  # an interpolation that does not resolve
                    raise IgnavError(
                        f"{prefix}{name}: cannot be read ({type(err).__name__}: {err})"
                    ) from None
                if value is not _ABSENT:
                    nxt.append((f"{prefix}{name}.", value))
        found = nxt
    return [(prefix[:-1], value) for prefix, value in found]


def validate(cfg, schema: Sequence[Rule]) -> None:
    """Check `cfg` against `schema`; IgnavError naming the first bad key, its value and the fix."""
    for rule in schema:
        if rule.when is not None and not rule.when(cfg):
            continue
        for key, value in _lookup(cfg, rule.key):
            if value is NOT_SET:
                fix = f" (e.g. {key}={show(rule.example)})" if rule.example is not None else ""
                raise IgnavError(
                    f"{key} is not set: this config has no default for it; give it{fix}"
                )
            why = problem(rule, value)
            if why is None:
                continue
            what = f" ({rule.what})" if rule.what else ""
            fix = f", e.g. {key}={show(rule.example)}" if rule.example is not None else ""
            raise IgnavError(f"{key}={show(value)} is not valid{what}: {why}{fix}")


def missing_keys(cfg, schema: Sequence[Rule]) -> list[str]:
    """Schema keys with no match in `cfg` (a renamed key leaves its rule checking nothing)."""
    return [rule.key for rule in schema if not _lookup(cfg, rule.key)]


def below_one(value) -> str | None:
    """A probability threshold that something can reach: below 1."""
    return None if value < 1 else "give one below 1: no probability exceeds 1"


def stop_rule_problem(value) -> str | None:
    """An `eval.stop` rule that ignav.models.inference knows (its STOP_RULES name them once)."""
    # Deferred: collect and features validate their configs without importing torch.
    from ignav.models.inference import STOP_RULES

    if value not in STOP_RULES:
        return "expected one of " + " | ".join(STOP_RULES)
    return None


def step_inputs_problem(value) -> str | None:
    """Names of per-step policy inputs that ignav.task.STEP_INPUTS knows, each once."""
    from ignav.task import STEP_INPUTS

    names = [str(v) for v in value]
    unknown = [n for n in names if n not in STEP_INPUTS]
    if unknown:
        return f"unknown input {unknown[0]!r}; choose from " + " | ".join(STEP_INPUTS)
    if len(set(names)) != len(names):
        return "an input is named twice"
    return None


__all__ = [
    "Rule",
    "below_one",
    "missing_keys",
    "problem",
    "show",
    "step_inputs_problem",
    "stop_rule_problem",
    "validate",
]
