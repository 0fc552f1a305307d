hydra:
  run:
    dir: runs/${task.name}/${curriculum.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: /work/runs/hp_init
    subdir: ${hydra.job.num}_${job_dirname:${hydra.job.override_dirname}}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.sweep.dir=/work/runs/hp_init
    - hydra.mode=MULTIRUN
    task:
    - task=hand_pose
    - curriculum=init_distance,none
    - seed=0,1,2
    - algo=fast
    - algo.action_mean_init=-1
    - total_frames=2000000
    - eval.every_frames=51200
    - eval.final_task=true
    - logger.progress=false
    - ++curriculum.params.final=paper
    - ++curriculum.params_for.init_distance.min_frames=100000
    - ++curriculum.params_for.init_distance.max_frames=300000
  job:
    name: cli
    chdir: false
    override_dirname: ++curriculum.params.final=paper,++curriculum.params_for.init_distance.max_frames=300000,++curriculum.params_for.init_distance.min_frames=100000,algo.action_mean_init=-1,algo=fast,curriculum=init_distance,none,eval.every_frames=51200,eval.final_task=true,seed=0,1,2,task=hand_pose,total_frames=2000000
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - logger.progress
        - logger.plot
        - run_dir
        - resume
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/runs
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: curriculum_rl.conf
      schema: pkg
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      curriculum: default
      task: hand_pose
      checkpoint: default
      logger: csv
      eval: default
      collector: default
      algo: fast
      task_curriculum: hand_pose_default
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
task:
  name: hand_pose
  env:
    observation: joints
    action_mapping: sigmoid
    physics_threads: 2
curriculum:
  name: default
  params:
    final: paper
  params_for:
    init_distance:
      min_frames: 100000
      max_frames: 300000
  stages: null
  after_last: continue
  reset_optimizer: false
  reset_normalizer: false
  handoff: best
  start_stage: null
algo:
  lr: 0.0002
  target_kl: null
  lr_min: 1.0e-06
  adam_eps: 1.0e-05
  gamma: 0.99
  gae_lambda: 0.9
  clip_epsilon: 0.3
  entropy_coeff: 3.62109e-06
  critic_coeff: 0.835671
  max_grad_norm: 0.7
  epochs: 5
  steps_per_env: 32
  minibatch_size: 512
  sequence_length: 32
  normalize_advantage: true
  advantage_norm: sequence
  update_threads: 2
  recurrent_core: auto
  normalize_observations: true
  normalize_rewards: true
  obs_clip: 10.0
  reward_clip: 10.0
  lstm_hidden: 256
  lstm_layers: 1
  mlp_hidden:
  - 256
  - 256
  log_std_init: -2.0
  action_mean_init: -1.0
collector:
  num_envs: 64
  workers: 1
  rollout_length: 32
  torch_threads: 1
eval:
  every_frames: 51200
  episodes: 20
  num_envs: 10
  final_task: true
  seed: 1000003
logger:
  backend: csv
  project: curriculum-rl
  offline: false
  tracking_uri: null
  progress: false
  plot: true
checkpoint:
  every_frames: 500000
  keep_last: 3
  on_transition: true
mode: train
seed: 0
total_frames: 2000000
run_dir: null
resume: null
init_from: null
device: cpu
evaluate:
  checkpoint: null
  'on': current
  episodes: 100
  num_envs: 10
  seed: 2000003
  video: false
  out_dir: null
