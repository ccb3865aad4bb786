"""The research wing: tools that read what the core pipeline wrote and measure it, never part of a
run. Each tool is `python -m ignav.analysis.<tool>` (argparse; one `error:` line on bad input):
`lookalike`, `predictability`, `in_view_probe`, `measure`, `demo`; `turn_split` is a library.

Nothing in the core imports this package. Importing it loads nothing (`demo` and `measure` stay
free of torch).
"""
