# @package hydra.launcher
# SLURM via hydra-submitit-launcher (the [slurm] extra: `pip install -e ".[slurm]"`), a multirun only:
#   python -m ignav.train -m +experiment=ablate_context hydra/launcher=slurm trainer=ddp \
#     trainer.accelerator=gpu trainer.devices=4 trainer.num_nodes=2 hydra.launcher.partition=gpu
# Each job is one Lightning run on `nodes` × `tasks_per_node` SLURM tasks, one per device: nodes
# follows trainer.num_nodes, tasks and GPUs per node follow trainer.devices (no GPUs for
# trainer.accelerator=cpu), and Lightning's DDP takes its ranks from SLURM.
# (`hydra/launcher=submitit_slurm` is the plugin's own config: one task, no GPUs, one node.)
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 240
cpus_per_task: 8
gpus_per_node: ${ignav_slurm_gpus:${trainer.accelerator},${trainer.devices}}
tasks_per_node: ${trainer.devices}
mem_gb: 64
nodes: ${oc.select:trainer.num_nodes,1}
name: ${hydra.job.name}
stderr_to_stdout: true
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 256
setup: null
srun_args: null
