# @package _global_
# The inverted double pendulum balanced for a small survival bonus, with PPO settings that learn it in
# minutes on 2 CPU cores.
task:
  name: double_pendulum
  env: {}
algo:
  lr: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_epsilon: 0.2
  entropy_coeff: 0.0
  critic_coeff: 0.5
  max_grad_norm: 0.5
  epochs: 10
  steps_per_env: 128
  minibatch_size: 512
  sequence_length: 32
  lstm_hidden: 64
  mlp_hidden: [64, 64]
  log_std_init: -0.5
collector:
  num_envs: 16
  rollout_length: 128
eval:
  every_frames: 20480
  episodes: 32
  num_envs: 16
  final_task: true
checkpoint:
  every_frames: 204800
total_frames: 1000000
