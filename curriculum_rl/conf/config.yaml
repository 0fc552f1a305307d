# curriculum-rl: the run config. Pick a task (task=<name>) and a curriculum (curriculum=<name>);
# every field is typed (curriculum_rl/config/schema.py) and overridable from the command line.
defaults:
  - config_schema
  - algo: default
  - collector: default
  - eval: default
  - logger: csv
  - checkpoint: default
  - task: ???
  - curriculum: default
  - optional task_curriculum: ${task}_${curriculum}
  - _self_

hydra:
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [logger.progress, logger.plot, run_dir]
  run:
    dir: runs/${task.name}/${curriculum.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
