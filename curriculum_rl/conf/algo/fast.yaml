# @package _global_
# Wall-clock preset: Table 2's learning per frame at ~4x its frames per second.
# Table 2's 2,048-frame PPO batch, 32-step sequences and clip, collected from 64 envs x 32 steps
# instead of 16 x 128, updated on minibatches of 16 whole sequences (512 frames) instead of one,
# at 8x the learning rate (chosen so that the clip fraction of the first batches follows Table
# 2's; 1e-4 and 4e-4 were below and above), for 5 epochs instead of 10: 20 Adam steps a batch
# instead of 640. Advantages are standardised per sequence, as in Table 2's one-sequence
# minibatches. Measured on Baoding's stage 01 from scratch (Baoding README, "A preset for
# hours"): with advantages standardised over the whole minibatch the training episode length
# fell behind Table 2's from ~400k frames on; per sequence, with 10 or 5 epochs, it follows
# Table 2's within the seed-to-seed spread, and with 5 epochs it reached an episode length of
# 100 in 0.18-0.22x Table 2's wall-clock (two seeds against one, back to back).
algo:
  lr: 2.0e-4
  epochs: 5
  steps_per_env: 32
  minibatch_size: 512
  sequence_length: 32
  advantage_norm: sequence
collector:
  num_envs: 64
  rollout_length: 32
