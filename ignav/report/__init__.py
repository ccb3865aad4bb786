"""Result dashboards: one self-contained HTML report for runs, sweeps and studies, and W&B panels.

`python -m ignav.report <dirs...>` reads train runs, evaluate runs, multirun sweep directories and
study folders (`experiments/`) and writes one HTML file that opens from disk (inline CSS, JS and
base64 images). Modules: `runs` (the only code that reads run directories: discovery by file
markers, config keys, results), `plots` (matplotlib figures), `page` (the HTML), `wandb_panels`
(the same tables and plots logged to a W&B run), `hint` (the one-line report command the apps print).
This package imports nothing heavy at import time, so the apps can import `hint` cheaply.
"""
