# @package _global_
# The SDS generator's parameters for Baoding (defaults of curricula.sds; override any of them,
# e.g. curriculum.params.phase=1 for the Phase I curriculum).
curriculum:
  params:
    phase: 2
    threshold_scale: 0.9
    window: 3
    min_frames: 1000000
    max_frames_scale: 1.0
