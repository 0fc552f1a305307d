# Hand-pose curriculum 'target_distance' (curriculum_rl_tasks/hand_pose/curricula.py; parameters:
# curriculum.params.*, e.g. distances, final=paper, threshold, min_frames, max_frames).
name: target_distance
