# Baoding curriculum 'location_only' (tasks/baoding/curricula.py; parameters: curriculum.params.*).
name: location_only
