# Baoding curriculum 'speed_only' (tasks/baoding/curricula.py; parameters: curriculum.params.*).
name: speed_only
