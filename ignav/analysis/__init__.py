"""The research wing: tools that read what the core pipeline wrote and measure it, never part of a
run. Each tool is `python -m ignav.analysis.<tool>` (one `error:` line on bad input): argparse
for `lookalike`, `predictability`, `in_view_probe`, `measure`, `demo`; `localize` (a goal
localiser's benchmark) is a Hydra app over conf/localize.yaml; `turn_split` is a library.

Nothing in the core imports this package. Importing it loads nothing (`demo` and `measure` stay
free of torch).
"""
