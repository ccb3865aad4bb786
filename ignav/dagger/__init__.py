"""DAgger for ignav: the policy's own rollouts on train scenes, relabelled by the expert, aggregated.

`python -m ignav.dagger` (this package's `__main__`) runs the rounds; `rounds` holds the plan (β
schedule, run-folder layout, fingerprint, each round's episodes), `rollout` the labelling rollouts
and the shard writer, `loop` the rounds themselves (train with ignav.training, measure), `table` the
per-round table and plot.
"""
