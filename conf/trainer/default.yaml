_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
min_epochs: 1
max_epochs: 20
max_steps: -1               # -1: no step limit
limit_train_batches: null   # null: all batches (an int or fraction shortens an epoch)
limit_val_batches: null
limit_test_batches: null
accelerator: auto
devices: 1
precision: 32-true
gradient_clip_val: 1.0
check_val_every_n_epoch: 1
log_every_n_steps: 5
num_sanity_val_steps: 2
enable_progress_bar: true
enable_model_summary: ${oc.select:verbose,false}   # the layer table: with verbose=true
deterministic: false
# windows.WindowSampler shards windows across processes itself (and seeds each epoch), so Lightning
# must not wrap it in a DistributedSampler.
use_distributed_sampler: false
