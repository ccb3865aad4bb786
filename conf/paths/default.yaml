# Where things live. Relative paths resolve against the directory the command was started from
# (Hydra 1.3 does not change the working directory); set IGNAV_ROOT to put data and outputs elsewhere.
root_dir: ${oc.env:IGNAV_ROOT,.}
data_dir: ${paths.root_dir}/data
log_dir: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}
