# @package _global_
# The point-mass task with settings that learn in minutes on 2 CPU cores (small networks,
# larger learning rate and minibatches than the Baoding reference).
task:
  name: pointmass
  env: {}
algo:
  lr: 1.0e-3
  gamma: 0.97
  gae_lambda: 0.95
  clip_epsilon: 0.2
  entropy_coeff: 0.0
  critic_coeff: 0.5
  max_grad_norm: 0.5
  epochs: 4
  steps_per_env: 50
  minibatch_size: 400
  sequence_length: 50
  lstm_hidden: 64
  mlp_hidden: [64, 64]
  log_std_init: -0.5
collector:
  num_envs: 32
  rollout_length: 50
eval:
  every_frames: 8000
  episodes: 32
  num_envs: 32
checkpoint:
  every_frames: 48000
total_frames: 1000000
