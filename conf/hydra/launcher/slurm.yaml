# @package hydra.launcher
# SLURM via hydra-submitit-launcher (`pip install -e ".[slurm]"`), e.g.
#   python -m ignav.train -m +experiment=ablate_context hydra/launcher=slurm trainer=ddp \
#     trainer.devices=4 hydra.launcher.partition=gpu
# Each job is one Lightning run; DDP inside a job uses the allocation's tasks (one per GPU).
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 240
cpus_per_task: 8
gpus_per_node: ${trainer.devices}
tasks_per_node: ${trainer.devices}
mem_gb: 64
nodes: 1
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
