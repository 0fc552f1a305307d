# Baoding curriculum 'sds' (tasks/baoding/curricula.py; parameters: curriculum.params.*).
name: sds
