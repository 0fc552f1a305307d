# @package _global_
# The SDS generator's parameters for the pen (defaults of curricula.sds; override any of them,
# e.g. curriculum.params.threshold=0.5).
curriculum:
  params:
    rotation_ranges: [0.5, 1.0]
    threshold: 0.6
    window: 3
    min_frames: 200000
    max_frames: 3000000
    rsi_probability: 1.0
