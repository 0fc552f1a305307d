task:
  name: hand_pose
  env:
    observation: joints
    action_mapping: sigmoid
    physics_threads: 2
curriculum:
  name: none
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
seed: 1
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
