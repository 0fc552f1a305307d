# @package _global_
# Hand reach (MyoSuite myoHandReachRandom-v0) with the reference's PPO settings (the
# algo/collector defaults). Evaluation every 100k frames on 20 episodes feeds promotion; the
# reference trained it for 15M frames.
task:
  name: hand_reach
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
total_frames: 15000000
