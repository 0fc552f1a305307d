# Baoding curriculum 'sds' (curriculum_rl_tasks/baoding/curricula.py; parameters: curriculum.params.*).
name: sds
