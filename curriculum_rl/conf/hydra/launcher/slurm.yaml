# Multirun jobs as SLURM jobs (hydra-submitit-launcher; pip install 'curriculum-rl[launchers]').
# With resume=auto a job that hits its time limit or is preempted is requeued and continues
# from its run directory's latest checkpoint.
defaults:
  - submitit_slurm
timeout_min: 2880
cpus_per_task: 16
mem_gb: 32
tasks_per_node: 1
nodes: 1
max_num_timeout: 10
