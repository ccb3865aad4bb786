# Where things live. root_dir is the directory the command was started from.
root_dir: ${oc.env:IGNAV_ROOT,${hydra:runtime.cwd}}
data_dir: ${paths.root_dir}/data
log_dir: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}
