# Hand-pose curriculum 'half_range' (curriculum_rl_tasks/hand_pose/curricula.py): the paper's control task
# (targets in half of each range around rest) from the start, as the reference trained it.
name: half_range
