# Baoding curriculum 'location_only' (curriculum_rl_tasks/baoding/curricula.py; parameters: curriculum.params.*).
name: location_only
