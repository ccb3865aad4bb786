# python -m ignav.analysis.localize: a goal localiser on held-out (goal image, view) pairs around the
# goals of a split's episodes (ignav.localize.pairs); thresholds chosen on `choose_on`'s pairs.
defaults:
  - _self_
  - paths: default
  - sim: default
  - data: study
  - localizer: geometric
  - hydra: default

task_name: localize
split: test                 # the pairs the table reports (the study's 10 unseen test scenes)
views_per_goal: 3           # 240 test goals x 3 = 720 pairs
choose_on: val              # the split whose pairs choose the in-view and confidence thresholds
choose_views_per_goal: 6    # 48 val goals x 6 = 288 pairs
seed: 0                     # the views drawn around each goal
progress: true
