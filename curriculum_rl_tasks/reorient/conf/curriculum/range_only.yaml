# Curriculum 'range_only' of the task (its curricula.py; parameters: curriculum.params.*).
name: range_only
