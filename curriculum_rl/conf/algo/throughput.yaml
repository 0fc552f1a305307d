# @package _global_
# Throughput preset: 64 envs (per-step costs of policy, TorchRL and env bookkeeping are shared by
# four times the frames of the 16-env Table 2 layout) and minibatches of whole env rows (8 rows x
# 128 steps = 1,024 frames, so each LSTM call covers long sequences); otherwise the reference's
# settings (same epochs: the gradient steps per frame do not depend on the env count).
# `collector.num_envs=16` keeps the 16-env layout.
algo:
  minibatch_size: 1024
  sequence_length: 128
collector:
  num_envs: 64
