# Curriculum 'sds' of the task (its curricula.py; parameters: curriculum.params.*).
name: sds
