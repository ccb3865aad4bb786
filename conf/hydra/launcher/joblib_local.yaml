# @package hydra.launcher
# Parallel sweep jobs on one machine (hydra-joblib-launcher), e.g.
#   python -m ignav.train -m +experiment=ablate_context hydra/launcher=joblib_local
defaults:
  - joblib
n_jobs: 2
