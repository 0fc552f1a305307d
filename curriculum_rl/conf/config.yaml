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
        # a grid run again with resume=auto continues in the same job folders
        exclude_keys: [logger.progress, logger.plot, run_dir, resume]
  run:
    dir: runs/${task.name}/${curriculum.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    # every override, or past 120 characters task, curriculum, seed and a hash of the rest
    subdir: ${hydra.job.num}_${job_dirname:${hydra.job.override_dirname}}
