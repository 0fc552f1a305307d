# Hand-reach curriculum 'target_region' (curriculum_rl_tasks/hand_reach/curricula.py; parameters:
# curriculum.params.*, e.g. regions, threshold, min_frames, max_frames).
name: target_region
