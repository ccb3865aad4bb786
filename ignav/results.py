"""The public results API: what a study script (experiments/) reads of finished runs.

    run = load_eval_run("outputs/evaluate/runs/<stamp>")    # IgnavError unless a finished run
    rows = episodes(run, agent="ours")                       # episodes.jsonl's records
    pool = pool_seeds([load_eval_run(d) for d in seed_dirs])  # one setting, several seeds
    pooled(pool, "success", path_type="curved")              # (mean, ci_low, ci_high)
    replay(run, hook)                                        # the recorded actions, through the env
    offline_results("outputs/train/runs/<stamp>")            # a train run's offline test rows

It reads through `ignav.report.runs` (the run's folder, config and summary) and
`ignav.eval.tables.read_jsonl` (its episodes), so there is one reader of result files.
`run_config(dir)` is any run's config (train or evaluate), e.g. its `sim` group for an env.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ignav.errors import IgnavError
from ignav.eval.tables import read_jsonl
from ignav.report.runs import Run, load_config, read_run


@dataclass(frozen=True)
class EvalRun:
    """A finished `ignav.evaluate` run folder, as the report reads it (`report`)."""

    path: Path
    report: Run

    @property
    def agents(self) -> list[str]:
        """The agents' labels, in the order of summary.json."""
        return list(self.report.online or {})

    def results(self, agent: str | None = None) -> list[dict]:
        """The agent's rows of summary.json (per category, then the overall row); `agent` may be
        left out when the run has one agent."""
        return self.report.online[self._agent(agent)]

    def overall(self, agent: str | None = None) -> dict:
        """The agent's overall row (Success, SPL, their CIs, the failure counts, n)."""
        return next(r for r in self.results(agent) if r["path_type"] == "overall")

    @property
    def settings(self) -> dict:
        """summary.json beside the agents' tables: `sampling`, `stop`, `stop_detector`,
        `overrides`, `episodes_file`, ..."""
        return self.report.extra

    @property
    def episodes_file(self) -> Path:
        """The episode file the run evaluated."""
        name = self.report.extra.get("episodes_file")
        if not name:
            raise IgnavError(f"{self.path}/summary.json does not name its episodes_file")
        return Path(name)

    @property
    def config(self):
        """The run's config (an OmegaConf DictConfig; `run_config`)."""
        return run_config(self.path)

    def _agent(self, agent: str | None) -> str:
        if agent is None:
            if len(self.agents) != 1:
                raise IgnavError(f"{self.path} holds agents {self.agents}: pass agent=<label>")
            return self.agents[0]
        if agent not in self.agents:
            raise IgnavError(f"{self.path} has no agent {agent!r}; its agents: {self.agents}")
        return agent


def run_config(run_dir):
    """The config of a train or evaluate run folder (`config.yaml`, else `.hydra/config.yaml`)."""
    found = load_config(run_dir)
    if found is None:
        raise IgnavError(f"{run_dir} holds no run config (config.yaml or .hydra/config.yaml)")
    return found[0]


def _read(run_dir, kind: str):
    """`report.runs.read_run` of a folder that must hold a run of `kind` (train | evaluate)."""
    d = Path(run_dir)
    if not d.is_dir():
        raise IgnavError(f"{d} is not a folder: pass an ignav.{kind} run folder")
    try:
        run = read_run(d)
    except IgnavError as err:
        raise IgnavError(f"{d}: {err}") from None
    if run.kind != kind:
        article = "an" if run.kind[0] in "aeiou" else "a"
        raise IgnavError(f"{d} is {article} {run.kind} run: pass an ignav.{kind} run folder")
    return run


def offline_results(run_dir) -> list[dict]:
    """A finished train run's offline test rows (test_accuracy.csv: path_type, difficulty,
    accuracy, steps; the last row is path_type "all"); IgnavError (naming it, and why) otherwise."""
    return _read(run_dir, "train").offline


def load_eval_run(run_dir) -> EvalRun:
    """Read a finished `ignav.evaluate` run folder; IgnavError (naming it, and why) otherwise."""
    d = Path(run_dir)
    run = _read(d, "evaluate")
    if not (d / "episodes.jsonl").is_file():
        raise IgnavError(f"{d} has no episodes.jsonl: interrupted, or not an ignav.evaluate run")
    return EvalRun(path=d, report=run)


def _as_run(run) -> EvalRun:
    return run if isinstance(run, EvalRun) else load_eval_run(run)


def episodes(run, agent: str | None = None) -> list[dict]:
    """The run's episode records (episodes.jsonl), of one agent's when `agent` is given.

    `run`: an `EvalRun` or its folder."""
    run = _as_run(run)
    rows = read_jsonl(run.path / "episodes.jsonl")
    if agent is None:
        return rows
    run._agent(agent)  # refuses an agent the run does not hold
    return [r for r in rows if r.get("agent") == agent]


def pool_seeds(runs: Iterable, agent: str | None = None) -> list[dict]:
    """The episode records of several runs of one setting (seeds, say), one list, in run order;
    each record names its run folder under `run`. IgnavError for no runs."""
    pool = []
    for run in runs:
        run = _as_run(run)
        pool += [{**r, "run": str(run.path)} for r in episodes(run, agent)]
    if not pool:
        raise IgnavError("no episodes to pool: pass at least one finished ignav.evaluate run")
    return pool


def pooled(records: list[dict], key: str, path_type: str | None = None) -> tuple[float, ...]:
    """(mean, ci_low, ci_high) of `key` over the records (of one path type), with the tables'
    bootstrap interval (`ignav.eval.metrics.bootstrap_ci`); nans for none."""
    import math

    from ignav.eval.metrics import bootstrap_ci

    values = [float(r[key]) for r in records if path_type in (None, r["path_type"])]
    lo, hi = bootstrap_ci(values)
    return (sum(values) / len(values) if values else math.nan), lo, hi


def replay(
    run,
    hook: Callable[[dict, int, Any, Any], Any],
    agent: str | None = None,
    select: Callable[[dict], bool] | None = None,
    episodes_file=None,
) -> list[dict]:
    """Step each recorded episode's actions through the run's env again (its config's `sim`).

    Per step `t` of an episode, before its action `record["actions"][t]` is taken,
    `hook(record, t, obs, env)` sees the observation the agent acted on and the env (its state,
    scene, `stop_would_succeed`, ...). `select(record)` keeps only some episodes; `episodes_file`
    replaces the run's own (summary.json's `episodes_file`). IgnavError where an episode ends
    elsewhere than recorded (not the same env or episodes). Returns the replayed records.
    """
    from ignav.eval.episodes import load_eval_episodes
    from ignav.eval.rollout import make_env_factory

    run = _as_run(run)
    records = [r for r in episodes(run, agent) if select is None or select(r)]
    by_id = {e.episode_id: e for e in load_eval_episodes(episodes_file or run.episodes_file)}
    env = make_env_factory(run.config.sim)()
    for rec in records:
        if rec["episode_id"] not in by_id:
            raise IgnavError(f"episode {rec['episode_id']} of {run.path} is not in the episodes")
        obs, info = env.reset(options={"episode": by_id[rec["episode_id"]]})
        for t, action in enumerate(rec["actions"]):
            hook(rec, t, obs, env)
            obs, _, _, _, info = env.step(action)
        if abs(info["distance_to_goal"] - rec["distance_to_goal"]) > 1e-6:
            raise IgnavError(
                f"episode {rec['episode_id']} of {run.path} does not replay: it ends "
                f"{info['distance_to_goal']:.3f} m from the goal, recorded "
                f"{rec['distance_to_goal']:.3f} m"
            )
    return records
