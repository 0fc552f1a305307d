# Baoding curriculum 'speed_only' (curriculum_rl_tasks/baoding/curricula.py; parameters: curriculum.params.*).
name: speed_only
