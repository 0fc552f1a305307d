# The task's default curriculum.
name: default
