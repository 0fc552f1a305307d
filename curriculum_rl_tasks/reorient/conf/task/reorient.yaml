# @package _global_
# Die reorientation with the project's PPO settings (the algo/collector defaults). Evaluation
# every 100k frames on 20 episodes feeds promotion; episodes are 150 steps (1.5 s at 100 Hz).
task:
  name: reorient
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
total_frames: 20000000
