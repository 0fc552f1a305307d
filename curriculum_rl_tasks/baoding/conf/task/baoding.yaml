# @package _global_
# Baoding balls with the reference's PPO settings (the algo/collector defaults: Table 2, first
# column). Evaluation every 100k frames on 20 episodes feeds promotion.
task:
  name: baoding
  env:
    observation: joints
    action_mapping: sigmoid
    physics_threads: 2
eval:
  every_frames: 100000
  episodes: 20
  num_envs: 10
  final_task: true
checkpoint:
  every_frames: 500000
total_frames: 300000000
