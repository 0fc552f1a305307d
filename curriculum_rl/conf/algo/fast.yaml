# @package _global_
# Wall-clock preset (a first candidate, still being tuned): Table 2's batches at 2.8-4.5x the
# frames per second.
# The same 2,048-frame PPO batch, 10 epochs, 32-step sequences and clip as Table 2 (Table 2's
# updates run at clip fractions of 0.3-0.7: the clip, more than the step count, bounds how far
# the policy moves per batch, so the batch's frames are kept), collected from 64 envs x 32 steps instead of
# 16 x 128, and minibatches of 16 whole sequences (512 frames) instead of one: 40 Adam steps a
# batch instead of 640, each over 16x the frames, at 8x the learning rate (chosen so that the
# clip fraction of the first batches follows Table 2's; 1e-4 and 4e-4 were below and above).
# Measured on Baoding's stage 01 from scratch (bench/time_to_skill.py, Baoding README): the
# training episode length follows Table 2's per frame up to ~400k frames, then falls behind
# (78 against 107 steps at 750k frames; its per-batch KL runs ~1.5x Table 2's), so it does not
# yet learn as much per frame.
algo:
  lr: 2.0e-4
  steps_per_env: 32
  minibatch_size: 512
  sequence_length: 32
collector:
  num_envs: 64
  rollout_length: 32
